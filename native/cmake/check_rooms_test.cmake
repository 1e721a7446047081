# CTest check_rooms_rejects_bad_includes: check_rooms.cmake must fail, naming
# file and line, on a runtime file that includes an offline header (plain and
# relative spelling), on an offline file that includes a runtime header and
# on a base file that includes a runtime header, and must pass a tree that
# keeps the rule. Fixture trees are written under
# -DWORK=<scratch folder>.
#   cmake -DWORK=<dir> -P check_rooms_test.cmake
cmake_minimum_required(VERSION 3.18)
set(check "${CMAKE_CURRENT_LIST_DIR}/check_rooms.cmake")
if(NOT WORK)
  message(FATAL_ERROR "check_rooms_test: pass -DWORK=<scratch folder>")
endif()

# A fixture core: one file per room of each group, then `extra` (a file name
# relative to native/ and its text), checked; `expect` is "pass" or a regex
# the failure output must match.
function(run_case name extra_file extra_text expect)
  set(native "${WORK}/${name}/native")
  file(REMOVE_RECURSE "${WORK}/${name}")
  file(WRITE "${native}/common/error.h" "#pragma once\n#include <string>\n")
  file(WRITE "${native}/library/patch.h" "#pragma once\n#include \"common/error.h\"\n#include <Eigen/Core>\n")
  file(WRITE "${native}/runtime/world.h" "#pragma once\n#include \"library/patch.h\"\n")
  file(WRITE "${native}/runtime/world.cpp" "#include \"world.h\"\n#include \"runtime/world.h\"\n")
  file(WRITE "${native}/props/connect.h" "#pragma once\n#include \"library/patch.h\"\n")
  file(WRITE "${native}/bindings/bind.cpp" "#include \"props/connect.h\"\n")
  if(extra_file)
    file(WRITE "${native}/${extra_file}" "${extra_text}")
  endif()
  execute_process(COMMAND "${CMAKE_COMMAND}" -DMP_NATIVE_DIR=${native} -P "${check}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(expect STREQUAL "pass")
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR "case ${name}: the check rejected a tree that keeps the rule:\n${err}")
    endif()
  else()
    if(rc EQUAL 0)
      message(FATAL_ERROR "case ${name}: the check passed a bad include (${extra_file})")
    endif()
    if(NOT err MATCHES "${expect}")
      message(FATAL_ERROR "case ${name}: failure does not name the include (want /${expect}/):\n${err}")
    endif()
  endif()
  message(STATUS "case ${name}: ok")
endfunction()

run_case(clean "" "" pass)
run_case(runtime_includes_offline "runtime/crowd.cpp"
         "// crowd\n\n#include \"runtime/world.h\"\n#include \"props/connect.h\"\n"
         "native/runtime/crowd.cpp:4: includes \"props/connect.h\" \\(room props\\)")
run_case(runtime_includes_offline_relatively "runtime/crowd.cpp"
         "#include <vector>\n#  include \"../props/connect.h\"\n"
         "native/runtime/crowd.cpp:2: includes \"../props/connect.h\" \\(room props\\)")
run_case(offline_includes_runtime "tiles/library_motion.cpp"
         "#include \"library/patch.h\"\n#include \"runtime/crowd.h\"\n"
         "native/tiles/library_motion.cpp:2: includes \"runtime/crowd.h\" \\(room runtime\\)")
run_case(base_includes_runtime "library/layout.h"
         "#pragma once\n#include \"library/patch.h\"\n#include <runtime/world.h>\n"
         "native/library/layout.h:3: includes \"runtime/world.h\" \\(room runtime\\)")
run_case(offline_includes_bindings "props/connect.cpp"
         "#include \"props/connect.h\"\n#include \"bindings/registry.h\"\n"
         "native/props/connect.cpp:2: includes \"bindings/registry.h\" \\(room bindings\\)")
