# Fails when a file of the core includes a header its room may not see
# (rooms.cmake has the rule). Run as a script:
#   cmake -DMP_NATIVE_DIR=<native folder> [-DMP_STAMP=<file>] -P check_rooms.cmake
# The build runs it before compiling the libraries (native/CMakeLists.txt),
# again whenever a source file changes; MP_STAMP is touched when it passes.
# Every violation is listed as file:line, then the script stops with an error.
cmake_minimum_required(VERSION 3.18)
include("${CMAKE_CURRENT_LIST_DIR}/rooms.cmake")

if(NOT MP_NATIVE_DIR OR NOT IS_DIRECTORY "${MP_NATIVE_DIR}")
  message(FATAL_ERROR "check_rooms: pass -DMP_NATIVE_DIR=<the native/ folder>, got '${MP_NATIVE_DIR}'")
endif()
get_filename_component(native "${MP_NATIVE_DIR}" ABSOLUTE)

# The room an #include names, or "" when it is not a header of the core
# (system, Eigen, pybind11...). `spelled` as written, `dir` the including
# file's folder: relative spellings ("../props/x.h", "x.h") resolve from there.
function(mp_included_room spelled dir out)
  set(${out} "" PARENT_SCOPE)
  set(path "")
  if(spelled MATCHES "^\\.\\.?/" OR NOT spelled MATCHES "/")
    if(EXISTS "${dir}/${spelled}")
      get_filename_component(abs "${dir}/${spelled}" ABSOLUTE)
      file(RELATIVE_PATH path "${native}" "${abs}")
    endif()
  else()
    set(path "${spelled}")
  endif()
  if(path MATCHES "^([^/.][^/]*)/")
    set(room "${CMAKE_MATCH_1}")
    set(all ${MP_BASE_ROOMS} ${MP_RUNTIME_ROOMS} ${MP_OFFLINE_ROOMS} ${MP_TOP_ROOMS})
    if(room IN_LIST all)
      set(${out} "${room}" PARENT_SCOPE)
    endif()
  endif()
endfunction()

# Line number (1-based) of the first occurrence of `text` in `content`.
function(mp_line_of content text out)
  string(FIND "${content}" "${text}" pos)
  string(SUBSTRING "${content}" 0 ${pos} before)
  string(REGEX REPLACE "[^\n]" "" newlines "${before}")
  string(LENGTH "${newlines}" n)
  math(EXPR line "${n} + 1")
  set(${out} ${line} PARENT_SCOPE)
endfunction()

set(violations "")
set(checked 0)
foreach(room ${MP_BASE_ROOMS} ${MP_RUNTIME_ROOMS} ${MP_OFFLINE_ROOMS})
  mp_rooms_visible_from(${room} visible)
  file(GLOB_RECURSE files "${native}/${room}/*.h" "${native}/${room}/*.hpp" "${native}/${room}/*.cpp")
  foreach(file ${files})
    math(EXPR checked "${checked} + 1")
    get_filename_component(dir "${file}" DIRECTORY)
    file(RELATIVE_PATH shown "${native}" "${file}")
    file(STRINGS "${file}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<][^\">]+[\">]")
    foreach(line ${includes})
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[\"<]([^\">]+)[\">].*$" "\\1" spelled "${line}")
      mp_included_room("${spelled}" "${dir}" target)
      if(target AND NOT target IN_LIST visible)
        file(READ "${file}" content)
        mp_line_of("${content}" "${line}" at)
        string(REPLACE ";" " " allowed "${visible}")
        string(APPEND violations "  native/${shown}:${at}: includes \"${spelled}\" (room ${target}); "
               "a ${room}/ file may include only: ${allowed}\n")
      endif()
    endforeach()
  endforeach()
endforeach()

if(violations)
  message(FATAL_ERROR "room includes: a file includes a header its room may not see\n${violations}"
          "The rule (native/cmake/rooms.cmake, docs/architecture.md): base (common, motion, library) "
          "includes only base; runtime includes base and runtime; offline (io, similarity, retarget, "
          "tiles, props) includes base and offline. Move what both sides need into the base (library/), "
          "or hand the behaviour in from above (as the bindings hand the props connector to World).")
endif()
if(checked EQUAL 0)
  message(FATAL_ERROR "check_rooms: no source files under ${native} (wrong MP_NATIVE_DIR?)")
endif()
if(MP_STAMP)
  file(WRITE "${MP_STAMP}" "${checked} files checked\n")
endif()
