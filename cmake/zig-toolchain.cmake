# Compiles the native code with zig (the `ziglang` PyPI package) for an old
# glibc, so the Linux wheel loads on any distribution since glibc 2.28
# (manylinux_2_28: Rocky/Alma 8, Debian 10, Ubuntu 18.10 and later) whatever
# this machine's glibc is. zig links its own libc++ statically, so the module
# needs no libstdc++ either. Used by scripts/install and
# scripts/build_extension.py (docs/packaging.md says why zig):
#   cmake -DCMAKE_TOOLCHAIN_FILE=cmake/zig-toolchain.cmake ...
# The wrappers in cmake/zig/ run `$MP_ZIG_PYTHON -m ziglang` (default python3)
# for target $MP_ZIG_TARGET (default x86_64-linux-gnu.2.28).
set(CMAKE_C_COMPILER "${CMAKE_CURRENT_LIST_DIR}/zig/cc")
set(CMAKE_CXX_COMPILER "${CMAKE_CURRENT_LIST_DIR}/zig/c++")
set(CMAKE_AR "${CMAKE_CURRENT_LIST_DIR}/zig/ar" CACHE FILEPATH "zig's archiver")
set(CMAKE_RANLIB "${CMAKE_CURRENT_LIST_DIR}/zig/ranlib" CACHE FILEPATH "zig's ranlib")
