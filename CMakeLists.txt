cmake_minimum_required(VERSION 3.18)
# Builds live out of the source tree: scripts/install and pip in build/,
# scripts/dev-build in build-dev/NAME (both ignored by git), or wherever -B
# points. Configuring in the sources would scatter CMakeCache.txt, CMakeFiles/
# and objects among them, so it is refused before anything else runs.
if(CMAKE_BINARY_DIR STREQUAL CMAKE_SOURCE_DIR)
  message(FATAL_ERROR "motionpatch: configure out of the source tree, e.g. `cmake -S . -B build/manual` "
          "(or scripts/dev-build, scripts/install). This in-source configure left "
          "${CMAKE_SOURCE_DIR}/CMakeCache.txt and CMakeFiles/: delete both.")
endif()
project(motionpatch VERSION 0.1.0 LANGUAGES CXX)

# One version for the C++ core, the Python package and the Blender extension.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MP_BUILD_PYTHON "Build the pybind11 module motionpatch._core" ON)
option(MP_BUILD_TESTS "Build the C++ unit tests (CTest)" OFF)
option(MP_BUILD_BENCH "Build the C++ benchmarks" OFF)
option(MP_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(MP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

if(MP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

# CTest from the top of the build tree (ctest --test-dir build/...).
if(MP_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(native)
