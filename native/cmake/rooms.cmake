# The rooms of the C++ core and which may include which (docs/architecture.md).
# One place for the rule: native/CMakeLists.txt builds one library per group
# from these lists, and check_rooms.cmake fails the build when a file
# includes a header its group may not see.
#
#   mp_base     common, motion, library: errors, files, limits, skeleton and
#               motion, the library file and the hand-over types (Patch,
#               Layout, PropInstance, PropLinks). Includes only itself.
#   mp_runtime  runtime: worlds, crowds, synthesis. Includes base only.
#   mp_offline  io, similarity, retarget, tiles, props: reading capture and
#               building and joining patches. Includes base and offline.
# Bindings, tests, benchmarks and fuzz targets sit above all three.
set(MP_BASE_ROOMS common motion library)
set(MP_RUNTIME_ROOMS runtime)
set(MP_OFFLINE_ROOMS io similarity retarget tiles props)
set(MP_TOP_ROOMS bindings tests bench fuzz)

# The rooms a file of `room` may include, into `out`.
function(mp_rooms_visible_from room out)
  if(room IN_LIST MP_BASE_ROOMS)
    set(${out} ${MP_BASE_ROOMS} PARENT_SCOPE)
  elseif(room IN_LIST MP_RUNTIME_ROOMS)
    set(${out} ${MP_BASE_ROOMS} ${MP_RUNTIME_ROOMS} PARENT_SCOPE)
  elseif(room IN_LIST MP_OFFLINE_ROOMS)
    set(${out} ${MP_BASE_ROOMS} ${MP_OFFLINE_ROOMS} PARENT_SCOPE)
  else()
    set(${out} ${MP_BASE_ROOMS} ${MP_RUNTIME_ROOMS} ${MP_OFFLINE_ROOMS} ${MP_TOP_ROOMS} PARENT_SCOPE)
  endif()
endfunction()
