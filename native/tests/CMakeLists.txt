# C++ tests: see native/tests/README
