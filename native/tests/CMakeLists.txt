# Each test_*.cpp is one executable and one CTest test. Tests that read the
# shared mocap get MOTIONPATCH_MOCAP (default ../shared/mocap next to the repo).
set(MP_MOCAP_DIR "${PROJECT_SOURCE_DIR}/../shared/mocap" CACHE PATH "shared mocap folder for C++ tests")
file(GLOB MP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${MP_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE mp_core)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_compile_definitions(${name} PRIVATE MP_TEST_MAIN MP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "MOTIONPATCH_MOCAP=$ENV{MOTIONPATCH_MOCAP}"
    TIMEOUT 600)
endforeach()
