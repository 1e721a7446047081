# Each test_*.cpp is one executable and one CTest test. Tests that read the
# shared mocap get MOTIONPATCH_MOCAP (default ../shared/mocap next to the repo).
set(MP_MOCAP_DIR "${PROJECT_SOURCE_DIR}/../shared/mocap" CACHE PATH "shared mocap folder for C++ tests")
# Tests link the offline and runtime libraries, except those listed in
# MP_RUNTIME_ONLY_TESTS: they link mp_runtime alone, so the runtime is shown
# to work (props included) without any offline code.
set(MP_RUNTIME_ONLY_TESTS test_runtime test_runtime_props)
# The embedded sample stores its takes gzip-compressed and the core reads BVH
# text only, so tests that need real walks without the full set read plain
# copies of the sample's first 12 normal walk takes, made here
# (plain_sample_takes.py; Python is needed for the bindings anyway).
set(MP_PLAIN_SAMPLE_DIR "${CMAKE_CURRENT_BINARY_DIR}/sample-plain")
if(Python_EXECUTABLE)
  set(MP_TEST_PYTHON "${Python_EXECUTABLE}")
else()
  find_program(MP_TEST_PYTHON NAMES python3 python REQUIRED)
endif()
execute_process(
  COMMAND ${MP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plain_sample_takes.py
          ${PROJECT_SOURCE_DIR}/data/sample ${MP_PLAIN_SAMPLE_DIR} 12
  RESULT_VARIABLE mp_plain_sample_result)
if(NOT mp_plain_sample_result EQUAL 0)
  message(FATAL_ERROR "native/tests/plain_sample_takes.py could not copy the sample's walk takes")
endif()
file(GLOB MP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${MP_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  if(name IN_LIST MP_RUNTIME_ONLY_TESTS)
    target_link_libraries(${name} PRIVATE mp_runtime)
  else()
    target_link_libraries(${name} PRIVATE mp_offline mp_runtime)
  endif()
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_compile_definitions(${name} PRIVATE MP_TEST_MAIN MP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             MP_PLAIN_SAMPLE_DIR="${MP_PLAIN_SAMPLE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "MOTIONPATCH_MOCAP=$ENV{MOTIONPATCH_MOCAP}"
    TIMEOUT 600)
endforeach()

# The include rule's own test: check_rooms.cmake must reject bad includes.
add_test(NAME check_rooms_rejects_bad_includes
  COMMAND ${CMAKE_COMMAND} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/check_rooms_cases
          -P ${PROJECT_SOURCE_DIR}/native/cmake/check_rooms_test.cmake)
