#include "io/exr_image.h"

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

ExrImage read_exr(const std::string& path) {
  ExrImage im;
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    im.width = dw.max.x - dw.min.x + 1;
    im.height = dw.max.y - dw.min.y + 1;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
      im.channels.push_back(it.name());
    const size_t C = im.channels.size();
    require(C > 0 && im.width > 0 && im.height > 0, "no channels or empty data window");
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
  } catch (const mp::Error& e) {
    fail(path + ": " + e.what());
  } catch (const std::exception& e) {
    fail(path + ": cannot read EXR: " + e.what());
  }
  return im;
}

}  // namespace mp
