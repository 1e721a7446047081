# libFuzzer targets (clang only). Configure a separate build with
#   CC=clang-14 CXX=clang++-14 cmake -DMP_BUILD_FUZZ=ON -DMP_SANITIZE=ON ...
# and run e.g.  fuzz_parse_bvh -max_total_time=30 corpus/ seeds/
# (scripts/test does exactly this with tests/data as the seed corpus).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MP_BUILD_FUZZ needs clang (libFuzzer); set CMAKE_CXX_COMPILER=clang++")
endif()

add_executable(fuzz_parse_bvh fuzz_parse_bvh.cpp)
target_link_libraries(fuzz_parse_bvh PRIVATE mp_core)
# -fsanitize=fuzzer links libFuzzer's main; the core itself is instrumented
# for coverage through fuzzer-no-link (below) so the fuzzer sees its branches.
target_compile_options(fuzz_parse_bvh PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_parse_bvh PRIVATE -fsanitize=fuzzer)
target_compile_options(mp_core PRIVATE -fsanitize=fuzzer-no-link)
