# Benchmarks are built with every MP_BUILD_BENCH build (scripts/test builds
# and runs them briefly, so they cannot rot).
add_executable(bench_bvh bench_bvh.cpp)
target_link_libraries(bench_bvh PRIVATE mp_offline)
target_compile_options(bench_bvh PRIVATE -Wall -Wextra)
add_executable(bench_tile_build bench_tile_build.cpp)
target_link_libraries(bench_tile_build PRIVATE mp_offline)
target_compile_options(bench_tile_build PRIVATE -Wall -Wextra)
