find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB MP_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${MP_BINDING_SOURCES})
target_link_libraries(_core PRIVATE mp_core)
target_compile_options(_core PRIVATE -Wall -Wextra)
target_compile_definitions(_core PRIVATE MP_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION motionpatch)
