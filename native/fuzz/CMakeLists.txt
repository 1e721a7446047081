# libFuzzer targets (clang only). Configure a separate build with
#   CC=clang-14 CXX=clang++-14 cmake -DMP_BUILD_FUZZ=ON -DMP_SANITIZE=ON ...
# and run e.g.  fuzz_parse_bvh -max_total_time=30 corpus/ seeds/
# (scripts/test runs every target for a share of $MP_FUZZ_SECONDS, seeded
# with native/fuzz/corpus/<target>/ and tests/data; docs/limits.md has the
# longer run).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MP_BUILD_FUZZ needs clang (libFuzzer); set CMAKE_CXX_COMPILER=clang++")
endif()

# Each target links only the libraries it needs (docs/architecture.md).
set(fuzz_parse_bvh_libs mp_offline)
set(fuzz_library_libs mp_base)
set(fuzz_layout_libs mp_runtime)
foreach(target fuzz_parse_bvh fuzz_library fuzz_layout)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE ${${target}_libs})
  # -fsanitize=fuzzer links libFuzzer's main; the core itself is instrumented
  # for coverage through fuzzer-no-link (below) so the fuzzer sees its branches.
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The layout target borrows the runtime tests' synthetic library.
target_include_directories(fuzz_layout PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tests)
foreach(lib mp_base mp_runtime mp_offline)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
