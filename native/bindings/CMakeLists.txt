find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB MP_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${MP_BINDING_SOURCES})
# The module joins the rooms: it hands mp_offline's props connector to
# mp_runtime (bind_runtime.cpp make_connector).
target_link_libraries(_core PRIVATE mp_offline mp_runtime)
target_compile_options(_core PRIVATE -Wall -Wextra)
target_compile_definitions(_core PRIVATE MP_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION motionpatch)

# The source checkout this package is built from, so an installed package
# still finds the repository's embedded mocap sample and ../shared/mocap
# (python/motionpatch/mocap_paths.py; ignored once the checkout is gone).
# Off for wheels meant for other machines (scripts/build_extension.py).
option(MP_RECORD_SOURCE_ROOT "Record the source checkout in the installed package" ON)
if(MP_RECORD_SOURCE_ROOT)
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/_source_root.txt" "${PROJECT_SOURCE_DIR}\n")
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_source_root.txt" DESTINATION motionpatch)
endif()
