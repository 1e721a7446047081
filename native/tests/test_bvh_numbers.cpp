// The BVH reader's numbers against std::from_chars, brute force:
//  - hostile spellings (exponents, long mantissas, signs, denormals, leading
//    zeros, junk) through the number parser itself: the same tokens accepted,
//    the same bits;
//  - every value of every shared mocap file through parse_bvh: positions are
//    from_chars's doubles, rotations the quaternions composed from
//    from_chars's angles by euler_quat (bit for bit: the reader's rule) and
//    within rounding of Eigen's products of libm's axis_rotations.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bvh_two_joints.h"
#include "check.h"
#include "common/file_io.h"
#include "io/bvh.h"
#include "io/decimal.h"
#include "mocap_dir.h"
#include "motion/euler_quat.h"
#include "motion/quat.h"

using namespace mp;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// What the reader must do with a token: an optional '+' (not "+-"), then
// from_chars must read all of it, finite.
bool reference(const std::string& token, double& value) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') {
    ++b;
    if (b != e && *b == '-') return false;
  }
  const auto [ptr, ec] = std::from_chars(b, e, value);
  return ec == std::errc() && ptr == e && std::isfinite(value);
}

std::string random_digits(std::mt19937_64& rng, int count) {
  std::string s;
  for (int i = 0; i < count; ++i) s += static_cast<char>('0' + rng() % 10);
  return s;
}

// A random number spelling, mostly valid, sometimes hostile.
std::string hostile_number(std::mt19937_64& rng) {
  static const char* signs[] = {"", "", "-", "+", "+-", "--"};
  std::string w = signs[rng() % 6];
  const int zeros = rng() % 4 == 0 ? static_cast<int>(rng() % 25) : 0;  // leading zeros
  w += std::string(static_cast<size_t>(zeros), '0');
  const int whole = static_cast<int>(rng() % 21), fraction = rng() % 3 == 0 ? -1 : static_cast<int>(rng() % 30);
  w += random_digits(rng, whole);
  if (fraction >= 0) w += "." + random_digits(rng, fraction);
  switch (rng() % 6) {
    case 0: w += "e" + std::to_string(static_cast<int>(rng() % 60) - 30); break;
    case 1: w += std::string(rng() % 2 ? "E+" : "e-") + std::to_string(rng() % 400); break;  // overflow, denormals
    case 2: w += std::string(rng() % 2 ? "e" : "e+"); break;  // no exponent digits
    default: break;
  }
  if (rng() % 20 == 0) w += static_cast<char>("x.-e+,;"[rng() % 7]);  // junk after the number
  return w;
}

void expect_like_from_chars(const std::string& token, int& mismatches) {
  double want = 0, got = 0;
  const bool ok_want = reference(token, want);
  const bool ok_got = parse_decimal(token, got);
  if (ok_want != ok_got || (ok_want && !same_bits(want, got))) {
    if (++mismatches <= 5)
      mp_test::report(__FILE__, __LINE__, "'" + token + "': from_chars " + (ok_want ? std::to_string(want) : "rejects") +
                                              ", the reader " + (ok_got ? std::to_string(got) : "rejects"));
  }
}

// A mocap-like number: sign or not, 0 to 10 digits, a dot or not, 0 to 10
// digits after it, now and then an exponent (around the 8 + 8 digits of the
// decimal parser's 16-byte path, on both sides).
std::string mocap_number(std::mt19937_64& rng) {
  std::string w = rng() % 2 ? "-" : "";
  w += random_digits(rng, static_cast<int>(rng() % 11));
  if (rng() % 8 != 0) w += "." + random_digits(rng, static_cast<int>(rng() % 11));
  if (rng() % 10 == 0) w += "e-" + std::to_string(rng() % 20);
  return w;
}

// `tokens` joined by random whitespace into one text, then read back with
// scan_decimal from start to end: each token as from_chars reads it alone,
// and each scan ending at its token's end. Far from the text's end the
// parser takes its 16-byte path; the last tokens take the byte loop.
void expect_text_like_from_chars(const std::vector<std::string>& tokens, std::mt19937_64& rng, int& mismatches) {
  static const char* gaps[] = {" ", " ", "\t", "\n", "\r\n", "  ", " \t\v\f "};
  std::string text;
  std::vector<size_t> ends;
  for (const std::string& t : tokens) {
    text += gaps[rng() % 7];
    text += t;
    ends.push_back(text.size());
  }
  const char* p = text.data();
  const char* end = p + text.size();
  for (size_t i = 0; i < tokens.size(); ++i) {
    while (p < end && std::strchr(" \t\n\r\v\f", *p) != nullptr) ++p;
    double want = 0, got = 0;
    const bool ok_want = reference(tokens[i], want);
    const bool ok_got = scan_decimal(p, end, got);
    const bool at_end = p == text.data() + ends[i];
    if (ok_want != ok_got || (ok_want && !same_bits(want, got)) || !at_end) {
      if (++mismatches <= 5)
        mp_test::report(__FILE__, __LINE__, "'" + tokens[i] + "' in a text: from_chars " +
                                                (ok_want ? std::to_string(want) : "rejects") + ", the reader " +
                                                (ok_got ? std::to_string(got) : "rejects") +
                                                (at_end ? "" : ", and the scan ends elsewhere"));
      p = text.data() + ends[i];
    }
  }
}

}  // namespace

TEST(numbers_inside_a_text_match_from_chars) {
  std::mt19937_64 rng(17);
  std::vector<std::string> tokens = {"0", "-0", "-0.000000", "12345678.12345678", "123456789.1", "1.123456789",
                                     "-12345678.1234567", "99999999.99999999", "00000000.00000001", "5.", "-.5",
                                     ".", "-", "1e5", "4.9e-324", "-175.613831", "2.18715e-15", "1..2", "1.2.3",
                                     "--1", "+1", "1-", "12345678", "123456789", "-0.", "0.30000000000000004"};
  for (int i = 0; i < 200000; ++i) {
    std::string t = i % 2 ? mocap_number(rng) : hostile_number(rng);
    if (!t.empty()) tokens.push_back(std::move(t));  // (an empty token is no token in a text)
  }
  int mismatches = 0;
  expect_text_like_from_chars(tokens, rng, mismatches);
  CHECK(mismatches == 0);
}

TEST(hostile_numbers_match_from_chars) {
  const char* fixed[] = {"0", "-0", "+0", "0.0", "-0.000", "5.", ".5", "-.25", "+.5", ".", "-", "+", "-.", "e5", ".e5",
                         "1e", "1e+", "1e-", "1E5", "1e05", "1e+22", "1e22", "1e23", "9007199254740992",
                         "9007199254740993", "9007199254740992e-22", "9007199254740993e-3", "18446744073709551615",
                         "18446744073709551616", "99999999999999999999", "0.30000000000000004", "4.9e-324",
                         "2.4703282292062327e-324", "2.2250738585072011e-308", "1.7976931348623157e308",
                         "1.7976931348623159e308", "1e309", "-1e-400", "0e999999", "0.000000000000000000001",
                         "00000000000000000000000001.5", "123456789012345678901234567890", "inf", "-inf", "nan",
                         "infinity", "NaN", "0x1p3", "1..2", "1.2.3", "--1", "+-1", "-+1", "1-", "1e5.5", "1,5",
                         "2.18715e-15", "-175.613831", "1.2424e-17", "3.9096e-13", "-0.0", "7e-22", "7e22",
                         "123456789012345e-22", "1234567890123456e-7", "12345678901234567890e-10"};
  int mismatches = 0;
  for (const char* w : fixed) expect_like_from_chars(w, mismatches);
  std::mt19937_64 rng(16);
  for (int i = 0; i < 200000; ++i) expect_like_from_chars(hostile_number(rng), mismatches);
  CHECK(mismatches == 0);
}

TEST(scan_stops_at_whitespace_and_reports_the_token_end) {
  const std::string text = "-12.5\t3e2\r\n7 8x 9";
  const char* p = text.data();
  const char* end = p + text.size();
  double v = 0;
  CHECK(scan_decimal(p, end, v) && v == -12.5 && *p == '\t');
  ++p;
  CHECK(scan_decimal(p, end, v) && v == 300.0 && *p == '\r');
  p += 2;
  CHECK(scan_decimal(p, end, v) && v == 7.0 && *p == ' ');
  ++p;
  CHECK(!scan_decimal(p, end, v) && *p == ' ');  // "8x": rejected, p past the whole token
  ++p;
  CHECK(scan_decimal(p, end, v) && v == 9.0 && p == end);
}

// Every value of the MOTION section of `text` (named `path` in reports),
// read with from_chars, against the database parse_bvh made of it (scale 1,
// positions replacing OFFSETs).
void check_text_against_from_chars(const std::string& text, const Database& db, const std::string& path, long& values,
                                   int& mismatches, double& worst_libm) {
  const Skeleton& skel = db.skeleton;
  size_t at = text.find('\n', text.find("Frame Time:"));
  std::vector<double> angles(static_cast<size_t>(skel.size()) * 3);
  for (int f = 0; f < db.frame_count(); ++f) {
    for (int j = 0; j < skel.size(); ++j) {
      int seen = 0;
      for (Channel ch : skel.joints[j].channels) {
        at = text.find_first_not_of(" \t\r\n", at);
        const size_t stop = std::min(text.find_first_of(" \t\r\n", at), text.size());
        double v = 0;
        const bool ok = reference(text.substr(at, stop - at), v);
        at = stop;
        ++values;
        if (!ok) {
          if (++mismatches <= 5) mp_test::report(__FILE__, __LINE__, path + ": a token from_chars rejects");
          return;
        }
        if (is_position(ch)) {
          if (!same_bits(db.translation(f, j)[channel_axis(ch)], v) && ++mismatches <= 5)
            mp_test::report(__FILE__, __LINE__, path + ": frame " + std::to_string(f) + " position differs");
        } else {
          angles[static_cast<size_t>(j) * 3 + seen++] = v * (M_PI / 180.0);
        }
      }
      int axes[3];
      const int count = skel.joints[j].rotation_order(axes);
      if (count == 0) continue;
      const double* a = &angles[static_cast<size_t>(j) * 3];
      const Quat rule = euler_quat(axes, a, count);
      Quat libm = axis_rotation(axes[0], a[0]);
      for (int r = 1; r < count; ++r) libm = libm * axis_rotation(axes[r], a[r]);
      worst_libm = std::max(worst_libm, (rule.coeffs() - libm.normalized().coeffs()).cwiseAbs().maxCoeff());
      double want[4];
      store_quat(rule, want);
      if (std::memcmp(want, db.rotation(f, j), sizeof want) != 0 && ++mismatches <= 5)
        mp_test::report(__FILE__, __LINE__, path + ": frame " + std::to_string(f) + " joint " + std::to_string(j) +
                                                " rotation differs");
    }
  }
}

void check_file_against_from_chars(const std::string& path, long& values, int& mismatches, double& worst_libm) {
  check_text_against_from_chars(read_file(path), read_bvh(path), path, values, mismatches, worst_libm);
}

// A valid number of any shape the reader meets: no sign, '-' or '+'; 0 to
// 20 digits before the dot and 0 to 20 after it (or no dot), at least one
// digit; now and then an exponent. Lengths of all kinds side by side on a
// line: short ones on the fast path, long ones and far exponents on
// from_chars's, so a line's batched divisions mix both kinds of parts.
std::string any_decimal(std::mt19937_64& rng) {
  static const char* signs[] = {"", "-", "+"};
  std::string w = signs[rng() % 3];
  const int whole = static_cast<int>(rng() % 21), fraction = rng() % 5 == 0 ? -1 : static_cast<int>(rng() % 21);
  std::string digits = random_digits(rng, whole);
  if (fraction >= 0) digits += "." + random_digits(rng, fraction);
  if (whole == 0 && fraction <= 0) digits = random_digits(rng, 1 + static_cast<int>(rng() % 3));
  w += digits;
  if (rng() % 8 == 0) w += (rng() % 2 ? "e-" : "E") + std::to_string(rng() % 40);
  return w;
}

TEST(generated_frame_lines_match_from_chars_value_for_value) {
  // 9 channels a line (kTwoJointHierarchy), 20,000 lines: the default
  // 64 KB chunks on several threads, with signed zeros, the shortest and
  // the longest spellings and random ones mixed in every line.
  std::mt19937_64 rng(18);
  static const char* fixed[] = {"-0", "+0", "0", "-0.0", "-0.000000", "0.", "-.0", "7", "-9",
                                "999999999999999", "-0.999999999999999", "9999999999999999", "123456789012345678",
                                "1234567890.1234567890", "-2.18715e-15", "4.9e-324", "1e22", "-1e23"};
  const int frames = 20000;
  std::string text = mp_test::kTwoJointHierarchy + "Frames: " + std::to_string(frames) + "\nFrame Time: 0.01\n";
  static const char* gaps[] = {" ", " ", "\t", "  "};
  size_t next_fixed = 0;
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < 9; ++c) {
      if (c > 0) text += gaps[rng() % 4];
      text += rng() % 4 == 0 ? fixed[next_fixed++ % (sizeof fixed / sizeof *fixed)] : any_decimal(rng);
    }
    text += f % 3 == 0 ? "\r\n" : "\n";
  }
  long values = 0;
  int mismatches = 0;
  double worst_libm = 0.0;  // (huge angles: libm is no oracle here, euler_quat is the rule)
  check_text_against_from_chars(text, parse_bvh(text, "generated"), "generated", values, mismatches, worst_libm);
  CHECK(values == 9L * frames);
  CHECK(mismatches == 0);
}

TEST(every_shared_mocap_value_matches_from_chars) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(mocap_dir())) {
    std::fprintf(stderr, "  (skipped: no shared mocap at %s)\n", mocap_dir().c_str());
    return;
  }
  long values = 0;
  int files = 0, mismatches = 0;
  double worst_libm = 0.0;  // largest quaternion component difference to the libm rule
  for (const auto& e : fs::recursive_directory_iterator(mocap_dir())) {
    if (!e.is_regular_file() || e.path().extension() != ".bvh") continue;
    check_file_against_from_chars(e.path().string(), values, mismatches, worst_libm);
    ++files;
  }
  std::fprintf(stderr, "  %d files, %ld values compared; rotations within %.3g of libm's\n", files, values, worst_libm);
  CHECK(files > 0);
  CHECK(mismatches == 0);
  CHECK(worst_libm <= 1e-15);
}
