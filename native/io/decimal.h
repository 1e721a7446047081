#pragma once
// The BVH reader's number parser: a strict, locale-free reader of decimal
// numbers that gives, bit for bit, what std::from_chars gives, and accepts
// exactly the tokens from_chars reads completely (plus a leading '+').
//
// Mocap files are made of short plain decimals ("-175.613831", "2.18715e-15").
// Those take a fast path: the digits are read into an integer m; when
// m <= 2^53 and the decimal exponent e is within +-22, both m and 10^|e| are
// exact doubles and m * 10^e (or m / 10^-e) is one correctly rounded IEEE
// operation: Clinger's fast path, the same double from_chars returns.
// Everything else (more than 19 digits, m > 2^53, far exponents, inf, nan,
// junk) goes to std::from_chars itself, so the two can never differ.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace mp {
namespace decimal_detail {

// Whitespace ends a token; so does '\n' (the reader's line end).
inline bool ends_token(const char* p, const char* end) {
  if (p >= end) return true;
  const unsigned c = static_cast<unsigned char>(*p);
  // ' ', '\t', '\n', '\v', '\f', '\r'
  return c <= 32u && ((std::uint64_t{1} << c) & ((std::uint64_t{1} << 32) | 0x3E00u)) != 0;
}

inline bool is_digit(char c) { return static_cast<unsigned>(c - '0') < 10u; }

// m (<= 2^53) as a double, exactly: through the signed conversion, one
// instruction on x86-64 (the unsigned one takes four without AVX-512).
inline double exact_double(std::uint64_t m) { return static_cast<double>(static_cast<std::int64_t>(m)); }

constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                             1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// A run of digits from p into m (wrapping past 19 digits: the caller
// counts); returns its end. Byte by byte: on real files the lengths repeat
// from number to number, so the branches are predicted and the loop runs
// ahead of the loads (faster, measured, than eight-byte SWAR or SSE masks,
// whose next token waits for the masks of this one). The pointer and the
// digits are locals, so the loop keeps them in registers (through the
// caller's `const char*&` it stored p on every digit) and the count is
// the pointer difference.
template <bool kNewlineEnd>
inline const char* digit_run(const char* p, const char* end, std::uint64_t& m) {
  std::uint64_t v = m;
  while ((kNewlineEnd || p < end) && is_digit(*p)) {
    v = v * 10 + static_cast<unsigned>(*p - '0');
    ++p;
  }
  m = v;
  return p;
}

// The exponent after 'e'/'E' (p past the letter); false without digits.
inline bool exponent(const char*& p, const char* end, int& e) {
  const bool negative = p < end && *p == '-';
  if (p < end && (*p == '-' || *p == '+')) ++p;
  if (p >= end || !is_digit(*p)) return false;
  int v = 0;
  while (p < end && is_digit(*p)) {
    if (v < 100000) v = v * 10 + (*p - '0');  // beyond this only from_chars decides
    ++p;
  }
  e = negative ? -v : v;
  return true;
}

// from_chars on a whole token: an optional '+' (not "+-"), then all of it
// consumed and finite.
#if defined(__GNUC__)
__attribute__((noinline))
#endif
inline bool parse_slow(const char* b, const char* e, double& value) {
  if (b != e && *b == '+') {
    ++b;
    if (b != e && *b == '-') return false;
  }
  const auto [ptr, ec] = std::from_chars(b, e, value);
  return ec == std::errc() && ptr == e && std::isfinite(value);
}

// scan_decimal past the mantissa (p after it), when it is not the usual
// short decimal: an exponent, up to 19 digits, or from_chars.
inline bool scan_decimal_rest(const char* b, const char*& p, const char* end, bool negative, std::uint64_t m,
                              std::int64_t digits, std::int64_t fraction, double& value) {
  int exp10 = 0;
  bool plain = digits > 0;
  if (plain && p < end && (*p == 'e' || *p == 'E')) {
    ++p;
    plain = exponent(p, end, exp10);
  }
  if (plain && ends_token(p, end) && digits <= 19 && m <= (std::uint64_t{1} << 53)) {
    const std::int64_t e = exp10 - fraction;
    if (e >= -22 && e <= 22) {
      const double mf = exact_double(m);
      const double v = e < 0 ? mf / kPow10[-e] : mf * kPow10[e];
      value = negative ? -v : v;
      return true;
    }
  }
  while (!ends_token(p, end)) ++p;
  return parse_slow(b, p, value);
}

}  // namespace decimal_detail

// Parse the number token starting at p (not at whitespace) and move p to the
// token's end (whitespace, '\n' or `end`). True iff the token is a number:
// an optional '+' (not followed by '-'), then what std::from_chars reads
// completely, finite; `value` is then exactly from_chars's result.
// kNewlineEnd: the caller knows end[-1] is '\n' (a line-aligned chunk), so
// a scan from p < end always stops at a byte before end (at that '\n' at
// the latest) and the digit loops skip their compare with end.
// The one division stays here, per number: dividing a line's numbers two
// at a time with SSE2 after scanning them all measured 3-5 % slower (the
// division is not on the chain from one number to the next, so the
// processor already overlaps it with the next numbers' digits).
template <bool kNewlineEnd = false>
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline bool scan_decimal(const char*& p, const char* end, double& value) {
  using namespace decimal_detail;
  const char* b = p;
  const bool negative = (kNewlineEnd || p < end) && *p == '-';
  if (negative) ++p;
  std::uint64_t m = 0;
  const char* q = digit_run<kNewlineEnd>(p, end, m);
  std::int64_t digits = q - p, fraction = 0;
  if ((kNewlineEnd || q < end) && *q == '.') {
    const char* f = q + 1;
    q = digit_run<kNewlineEnd>(f, end, m);
    fraction = q - f;
    digits += fraction;
  }
  p = q;
  if (digits > 0 && digits <= 15 && ends_token(p, end)) {  // the usual case: m < 10^15, fraction <= 15
    const double v = exact_double(m) / kPow10[fraction];
    value = negative ? -v : v;
    return true;
  }
  return scan_decimal_rest(b, p, end, negative, m, digits, fraction, value);
}

// The same for a whole token (no whitespace inside): true iff all of it is
// one number.
inline bool parse_decimal(std::string_view token, double& value) {
  const char* p = token.data();
  const char* end = p + token.size();
  if (p == end) return false;
  return scan_decimal(p, end, value) && p == end;
}

}  // namespace mp
