#pragma once
// A minimal test harness for the C++ unit tests (no external dependency):
//   TEST(name) { CHECK(cond); CHECK_NEAR(a, b, tol); CHECK_THROWS(expr, "substring"); }
//   int main() { return mp_test::run_all(); }   // or #define MP_TEST_MAIN before including
// Each test_*.cpp file is one executable registered with CTest.
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace mp_test {

struct Case {
  const char* name;
  std::function<void()> body;
};
inline std::vector<Case>& cases() {
  static std::vector<Case> list;
  return list;
}
inline int& failures() {
  static int n = 0;
  return n;
}
struct Register {
  Register(const char* name, std::function<void()> body) { cases().push_back({name, std::move(body)}); }
};

inline void report(const char* file, int line, const std::string& what) {
  std::fprintf(stderr, "%s:%d: FAILED: %s\n", file, line, what.c_str());
  ++failures();
}

inline int run_all() {
  for (auto& c : cases()) {
    const int before = failures();
    try {
      c.body();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: unexpected exception: %s\n", c.name, e.what());
      ++failures();
    }
    std::fprintf(stderr, "[%s] %s\n", failures() == before ? " ok " : "FAIL", c.name);
  }
  std::fprintf(stderr, "%zu tests, %d failures\n", cases().size(), failures());
  return failures() == 0 ? 0 : 1;
}

}  // namespace mp_test

#define MP_CAT2(a, b) a##b
#define MP_CAT(a, b) MP_CAT2(a, b)
#define TEST(NAME)                                                            \
  static void MP_CAT(test_, NAME)();                                          \
  static const mp_test::Register MP_CAT(reg_, NAME)(#NAME, &MP_CAT(test_, NAME)); \
  static void MP_CAT(test_, NAME)()

#define CHECK(cond) \
  do { if (!(cond)) mp_test::report(__FILE__, __LINE__, #cond); } while (0)
#define CHECK_NEAR(a, b, tol)                                                              \
  do {                                                                                     \
    const double mp_a = (a), mp_b = (b);                                                   \
    if (!(std::abs(mp_a - mp_b) <= (tol)))                                                 \
      mp_test::report(__FILE__, __LINE__, std::string(#a " ~= " #b ": ") + std::to_string(mp_a) + " vs " + std::to_string(mp_b)); \
  } while (0)
#define CHECK_THROWS(expr, substring)                                                    \
  do {                                                                                   \
    bool mp_thrown = false;                                                              \
    try { (void)(expr); } catch (const std::exception& mp_e) {                           \
      mp_thrown = true;                                                                  \
      if (std::string(mp_e.what()).find(substring) == std::string::npos)                 \
        mp_test::report(__FILE__, __LINE__, std::string("message '") + mp_e.what() + "' lacks '" + substring + "'"); \
    }                                                                                    \
    if (!mp_thrown) mp_test::report(__FILE__, __LINE__, "expected an exception from " #expr); \
  } while (0)

#ifdef MP_TEST_MAIN
int main() { return mp_test::run_all(); }
#endif
