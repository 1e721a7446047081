# The core: no Python, no Blender. Each folder is one room of the pipeline;
# the rooms are compiled into three static libraries (docs/architecture.md,
# the rule in cmake/rooms.cmake):
#   mp_base     common, motion, library (incl. the hand-over types)
#   mp_runtime  runtime; links mp_base only
#   mp_offline  io, similarity, retarget, tiles, props; links mp_base only
# The bindings join them (they hand the props connector to the runtime).
set(MP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/rooms.cmake)

# The sources of a group of rooms, into `out`.
function(mp_room_sources out)
  set(globs "")
  foreach(room ${ARGN})
    list(APPEND globs ${CMAKE_CURRENT_SOURCE_DIR}/${room}/*.cpp)
  endforeach()
  file(GLOB sources CONFIGURE_DEPENDS ${globs})
  set(${out} ${sources} PARENT_SCOPE)
endfunction()

# Include check: before the libraries compile, and again whenever a file of
# a room changes, check_rooms.cmake scans every #include and stops the
# build on one that crosses the rule.
set(room_globs "")
foreach(room ${MP_BASE_ROOMS} ${MP_RUNTIME_ROOMS} ${MP_OFFLINE_ROOMS})
  list(APPEND room_globs ${CMAKE_CURRENT_SOURCE_DIR}/${room}/*.h ${CMAKE_CURRENT_SOURCE_DIR}/${room}/*.cpp)
endforeach()
file(GLOB MP_ROOM_FILES CONFIGURE_DEPENDS ${room_globs})
set(MP_ROOM_STAMP ${CMAKE_CURRENT_BINARY_DIR}/room_includes.checked)
add_custom_command(OUTPUT ${MP_ROOM_STAMP}
  COMMAND ${CMAKE_COMMAND} -DMP_NATIVE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DMP_STAMP=${MP_ROOM_STAMP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_rooms.cmake
  DEPENDS ${MP_ROOM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_rooms.cmake
          ${CMAKE_CURRENT_SOURCE_DIR}/cmake/rooms.cmake
  COMMENT "Checking which rooms include which (native/cmake/rooms.cmake)"
  VERBATIM)
add_custom_target(mp_room_includes DEPENDS ${MP_ROOM_STAMP})

function(mp_core_library name)
  mp_room_sources(sources ${ARGN})
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${MP_WARNINGS})
  add_dependencies(${name} mp_room_includes)
endfunction()

mp_core_library(mp_base ${MP_BASE_ROOMS})
target_link_libraries(mp_base PUBLIC Eigen3::Eigen Threads::Threads)

mp_core_library(mp_runtime ${MP_RUNTIME_ROOMS})
target_link_libraries(mp_runtime PUBLIC mp_base)

mp_core_library(mp_offline ${MP_OFFLINE_ROOMS})
target_link_libraries(mp_offline PUBLIC mp_base)

# The link graph checks itself: each of these shared objects holds every
# object file of its libraries and may leave no symbol undefined, so base
# code that calls into the runtime or offline rooms, or runtime or offline
# code that calls the other, fails to link even when no include betrays it.
# (Skipped under the sanitizers, whose runtime symbols resolve only in the
# final executable. --whole-archive is spelled out: CMake's WHOLE_ARCHIVE
# wraps it in --push-state, which zig's linker lacks.)
if(NOT MP_SANITIZE AND NOT MP_BUILD_FUZZ AND CMAKE_SYSTEM_NAME STREQUAL "Linux")
  foreach(check base runtime offline)
    add_library(mp_${check}_link_check SHARED ${CMAKE_CURRENT_SOURCE_DIR}/cmake/link_check.cpp)
    target_link_options(mp_${check}_link_check PRIVATE -Wl,--no-undefined)
  endforeach()
  target_link_libraries(mp_base_link_check PRIVATE
    -Wl,--whole-archive $<TARGET_FILE:mp_base> -Wl,--no-whole-archive Threads::Threads)
  add_dependencies(mp_base_link_check mp_base)
  target_link_libraries(mp_runtime_link_check PRIVATE
    -Wl,--whole-archive $<TARGET_FILE:mp_runtime> $<TARGET_FILE:mp_base> -Wl,--no-whole-archive Threads::Threads)
  add_dependencies(mp_runtime_link_check mp_runtime mp_base)
  target_link_libraries(mp_offline_link_check PRIVATE
    -Wl,--whole-archive $<TARGET_FILE:mp_offline> $<TARGET_FILE:mp_base> -Wl,--no-whole-archive Threads::Threads)
  add_dependencies(mp_offline_link_check mp_offline mp_base)
endif()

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
