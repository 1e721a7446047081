# The core library: no Python, no Blender. Each folder is one room of the
# pipeline (see docs/architecture.md); they are compiled into one static library.
set(MP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

file(GLOB MP_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/motion/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/similarity/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/build/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/library/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/retarget/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/props/*.cpp)

add_library(mp_core STATIC ${MP_CORE_SOURCES})
target_include_directories(mp_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mp_core PUBLIC Eigen3::Eigen Threads::Threads)
target_compile_options(mp_core PRIVATE ${MP_WARNINGS})

if(MP_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
if(MP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MP_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
