#include "io/exr_image.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/limits.h"
#include "common/text.h"

namespace mp {

namespace {

// OpenEXR output stream into a string, so the file can be written atomically.
class MemoryOStream : public Imf::OStream {
 public:
  MemoryOStream() : Imf::OStream("memory") {}
  void write(const char c[], int n) override {
    const size_t end = static_cast<size_t>(pos_) + static_cast<size_t>(n);
    if (end > bytes_.size()) bytes_.resize(end);
    std::memcpy(&bytes_[static_cast<size_t>(pos_)], c, static_cast<size_t>(n));
    pos_ = end;
  }
  uint64_t tellp() override { return pos_; }
  void seekp(uint64_t pos) override { pos_ = pos; }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
  uint64_t pos_ = 0;
};

}  // namespace

void write_exr(const std::string& path, const ExrImage& im,
               const std::vector<std::pair<std::string, std::string>>& attributes) {
  const size_t C = im.channels.size();
  require(im.width > 0 && im.height > 0 && C > 0, path + ": EXR image needs a positive size and channels");
  require(im.pixels.size() == static_cast<size_t>(im.width) * static_cast<size_t>(im.height) * C,
          path + ": EXR pixel buffer does not match width x height x channels");
  MemoryOStream stream;
  try {
    Imf::Header header(im.width, im.height);
    header.compression() = Imf::NO_COMPRESSION;
    for (const auto& name : im.channels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    for (const auto& a : attributes) header.insert(a.first, Imf::StringAttribute(a.second));
    Imf::FrameBuffer fb;
    const size_t xs = sizeof(float) * C, ys = xs * static_cast<size_t>(im.width);
    for (size_t c = 0; c < C; ++c)
      fb.insert(im.channels[c], Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(im.pixels.data() + c)), xs, ys));
    Imf::OutputFile file(stream, header);
    file.setFrameBuffer(fb);
    file.writePixels(im.height);
  } catch (const std::exception& e) {
    fail(path + ": cannot encode EXR: " + e.what());
  }
  write_file_atomically(path, stream.bytes());
}

namespace {

// OpenEXR input stream over bytes in memory: the file is read whole first,
// so its size bounds what the header may claim.
class MemoryIStream : public Imf::IStream {
 public:
  MemoryIStream(const std::string& bytes, const std::string& name) : Imf::IStream(name.c_str()), bytes_(bytes) {}
  bool read(char c[], int n) override {
    if (n < 0 || static_cast<uint64_t>(n) > bytes_.size() - pos_) throw Error("unexpected end of file");
    std::memcpy(c, bytes_.data() + pos_, static_cast<size_t>(n));
    pos_ += static_cast<uint64_t>(n);
    return pos_ < bytes_.size();
  }
  uint64_t tellg() override { return pos_; }
  void seekg(uint64_t pos) override {
    if (pos > bytes_.size()) throw Error("seek past the end of the file");
    pos_ = pos;
  }

 private:
  const std::string& bytes_;
  uint64_t pos_ = 0;
};

// Bytes one pixel of every channel takes when uncompressed.
std::int64_t pixel_bytes(const Imf::ChannelList& channels) {
  std::int64_t n = 0;
  for (auto it = channels.begin(); it != channels.end(); ++it) n += it.channel().type == Imf::HALF ? 2 : 4;
  return n;
}

// The data window checked against limits::kMaxExrSide, kMaxExrValues and the
// file's size before a pixel is allocated (a 600-byte file must not claim a
// gigapixel image).
// `table_end`: where the scanline offset table ends (the stream's position
// once the header and table are read). An uncompressed scanline file is
// exactly that plus one (y, size) pair and one line of pixels per row, so a
// flipped bit in the data window (4 x 4 read as 8 x 4 or 4 x 3) is caught.
void check_exr_size(const Imf::Header& header, std::int64_t width, std::int64_t height, size_t file_bytes,
                    std::int64_t table_end) {
  std::int64_t C = 0;
  for (auto it = header.channels().begin(); it != header.channels().end(); ++it) ++C;
  require(C > 0 && width > 0 && height > 0, "no channels or empty data window");
  if (width > limits::kMaxExrSide || height > limits::kMaxExrSide || width * height * C > limits::kMaxExrValues)
    fail("data window " + std::to_string(width) + " x " + std::to_string(height) + " pixels x " + std::to_string(C) +
         " channels is more than the limit of " + std::to_string(limits::kMaxExrSide) + " pixels a side and " +
         std::to_string(limits::kMaxExrValues) + " values");
  const std::int64_t data = width * height * pixel_bytes(header.channels());
  const bool raw = header.compression() == Imf::NO_COMPRESSION;
  if (raw && !header.hasTileDescription() && file_bytes != static_cast<size_t>(table_end + height * 8 + data))
    fail("the header describes " + std::to_string(width) + " x " + std::to_string(height) +
         " uncompressed pixels, which take " + std::to_string(table_end + height * 8 + data) +
         " bytes, but the file has " + std::to_string(file_bytes) + ": corrupt header or truncated file");
  const std::int64_t room = static_cast<std::int64_t>(file_bytes) * (raw ? 1 : limits::kMaxExrCompressionRatio);
  if (data > room)
    fail("the header claims " + std::to_string(width) + " x " + std::to_string(height) + " pixels (" +
         std::to_string(data) + " bytes of pixel data) but the file has only " + std::to_string(file_bytes) +
         " bytes (" + (raw ? "uncompressed" : "compressed") + "): corrupt or truncated header");
}

// NaN or infinite values are refused: a map or texture value must mean something.
void check_finite_pixels(const ExrImage& im) {
  const size_t C = im.channels.size();
  for (size_t i = 0; i < im.pixels.size(); ++i) {
    if (std::isfinite(im.pixels[i])) continue;
    const size_t pixel = i / C;
    fail("pixel (" + std::to_string(pixel % static_cast<size_t>(im.width)) + ", " +
         std::to_string(pixel / static_cast<size_t>(im.width)) + ") channel '" + im.channels[i % C] +
         "' is not a finite number (NaN or infinity)");
  }
}

void read_pixels(Imf::InputFile& file, ExrImage& im) {
  const Imath::Box2i dw = file.header().dataWindow();
  const size_t C = im.channels.size();
  im.pixels.assign(static_cast<size_t>(im.width) * static_cast<size_t>(im.height) * C, 0.f);
  Imf::FrameBuffer fb;
  const size_t xs = sizeof(float) * C, ys = xs * static_cast<size_t>(im.width);
  char* base = reinterpret_cast<char*>(im.pixels.data()) -
               (static_cast<std::ptrdiff_t>(dw.min.x) * static_cast<std::ptrdiff_t>(xs) +
                static_cast<std::ptrdiff_t>(dw.min.y) * static_cast<std::ptrdiff_t>(ys));
  for (size_t c = 0; c < C; ++c)
    fb.insert(im.channels[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
}

}  // namespace

ExrImage read_exr_bytes(const std::string& bytes, const std::string& source) {
  ExrImage im;
  try {
    MemoryIStream stream(bytes, source);
    Imf::InputFile file(stream);
    const Imath::Box2i dw = file.header().dataWindow();
    // 64-bit: max - min + 1 of two ints overflows an int.
    const std::int64_t width = static_cast<std::int64_t>(dw.max.x) - dw.min.x + 1;
    const std::int64_t height = static_cast<std::int64_t>(dw.max.y) - dw.min.y + 1;
    check_exr_size(file.header(), width, height, bytes.size(), static_cast<std::int64_t>(stream.tellg()));
    im.width = static_cast<int>(width);
    im.height = static_cast<int>(height);
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) {
      if (!valid_utf8(it.name())) fail("channel name '" + printable(it.name()) + "' is not UTF-8 text");
      im.channels.push_back(it.name());
    }
    read_pixels(file, im);
    check_finite_pixels(im);
  } catch (const mp::Error& e) {
    fail(source + ": " + e.what());
  } catch (const std::exception& e) {
    fail(source + ": cannot read EXR: " + printable(e.what(), 400));  // (OpenEXR quotes file bytes)
  }
  return im;
}

ExrImage read_exr(const std::string& path) { return read_exr_bytes(read_file(path), path); }

}  // namespace mp
