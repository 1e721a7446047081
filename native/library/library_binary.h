#pragma once
// Little-endian byte writing/reading for the library file (library_file.h):
// every value is serialised field by field (no struct dumps), and every read
// is bounds-checked so a short or corrupt file gives a clear mp::Error.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "common/error.h"

namespace mp::libfile {

std::uint32_t crc32(const void* data, size_t size, std::uint32_t crc = 0);

inline constexpr bool host_is_little_endian() {
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__)
  return __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
#else
  return false;  // portable slow path
#endif
}

class Writer {
 public:
  std::string bytes;

  void u8(std::uint8_t v) { bytes.push_back(static_cast<char>(v)); }
  void u16(std::uint16_t v) { put(v, 2); }
  void u32(std::uint32_t v) { put(v, 4); }
  void i32(std::int32_t v) { put(static_cast<std::uint32_t>(v), 4); }
  void u64(std::uint64_t v) { put(v, 8); }
  void f32(float v) {
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    put(u, 4);
  }
  void f64(double v) {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    put(u, 8);
  }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    bytes += s;
  }
  void f32_array(const float* data, size_t n) {
    if (host_is_little_endian()) {
      bytes.append(reinterpret_cast<const char*>(data), n * 4);
    } else {
      for (size_t i = 0; i < n; ++i) f32(data[i]);
    }
  }
  void pad_to(size_t alignment) {
    while (bytes.size() % alignment) bytes.push_back('\0');
  }
  // Overwrite a u32 at `pos` (for sizes known only later).
  void patch_u32(size_t pos, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes[pos + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
  }

 private:
  void put(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  }
};

// Reads [begin, end) of a buffer; `where` prefixes every error message.
class Reader {
 public:
  Reader(const char* data, size_t size, std::string where) : data_(data), size_(size), where_(std::move(where)) {}

  size_t position() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  const std::string& where() const { return where_; }
  [[noreturn]] void fail_here(const std::string& what) const {
    fail(where_ + ": " + what + " (at byte " + std::to_string(pos_) + " of " + std::to_string(size_) + ")");
  }
  void need(size_t n, const char* what) const {
    if (n > remaining())
      fail_here(std::string("truncated: ") + what + " needs " + std::to_string(n) + " bytes, " +
                std::to_string(remaining()) + " left");
  }

  std::uint8_t u8(const char* what) {
    need(1, what);
    return static_cast<std::uint8_t>(data_[pos_++]);
  }
  std::uint16_t u16(const char* what) { return static_cast<std::uint16_t>(get(2, what)); }
  std::uint32_t u32(const char* what) { return static_cast<std::uint32_t>(get(4, what)); }
  std::int32_t i32(const char* what) { return static_cast<std::int32_t>(static_cast<std::uint32_t>(get(4, what))); }
  std::uint64_t u64(const char* what) { return get(8, what); }
  float f32(const char* what) {
    const auto u = static_cast<std::uint32_t>(get(4, what));
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  double f64(const char* what) {
    const std::uint64_t u = get(8, what);
    double v;
    std::memcpy(&v, &u, 8);
    return v;
  }
  std::string str(const char* what) {
    const std::uint32_t n = u32(what);
    need(n, what);
    std::string s(data_ + pos_, n);
    pos_ += n;
    return s;
  }
  void f32_array(std::vector<float>& out, size_t n, const char* what) {
    if (n > remaining() / 4) need(n * 4, what);  // (n * 4 may overflow: compare by division first)
    out.resize(n);
    if (host_is_little_endian()) {
      std::memcpy(out.data(), data_ + pos_, n * 4);
      pos_ += n * 4;
    } else {
      for (size_t i = 0; i < n; ++i) out[i] = f32(what);
    }
  }
  void skip(size_t n, const char* what) {
    need(n, what);
    pos_ += n;
  }
  // A sub-reader over the next n bytes (advances past them).
  Reader sub(size_t n, const std::string& where) {
    need(n, where.c_str());
    Reader r(data_ + pos_, n, where);
    pos_ += n;
    return r;
  }

 private:
  std::uint64_t get(int n, const char* what) {
    need(static_cast<size_t>(n), what);
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(data_[pos_ + i])) << (8 * i);
    pos_ += static_cast<size_t>(n);
    return v;
  }

  const char* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string where_;
};

}  // namespace mp::libfile
