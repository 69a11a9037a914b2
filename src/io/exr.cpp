// OpenEXR writing and reading (Imf::OutputFile / Imf::InputFile with FLOAT slices), both
// through memory streams: the file is encoded in memory and written by io/atomic_file (a
// temporary created exclusively, then a rename), and read whole before it is decoded.
#include "eyeray/io/exr.hpp"

#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/input_file.hpp"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>

#include <mutex>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStdIO.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace eyeray::io {

void write_exr(const WriteTarget& path, int width, int height,
               const std::vector<ExrPlane>& planes) {
  if (width <= 0 || height <= 0 || planes.empty())
    throw std::invalid_argument("write_exr: empty image");
  for (std::size_t i = 0; i < planes.size(); ++i)
    for (std::size_t j = i + 1; j < planes.size(); ++j)
      if (planes[i].name == planes[j].name)
        throw std::invalid_argument("write_exr: plane " + planes[i].name + " given twice");
  for (const auto& p : planes)
    if (p.values.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
      throw std::invalid_argument("write_exr: plane " + p.name + " does not match the size");
  // Encoded in memory (OpenEXR's string stream), then written atomically like every file.
  Imf::StdOSStream encoded;
  {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const auto& p : planes) header.channels().insert(p.name, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer frame;
    for (const auto& p : planes) {
      frame.insert(p.name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(p.values.data())),
                                      sizeof(float), sizeof(float) * static_cast<std::size_t>(width)));
    }
    Imf::OutputFile file(encoded, header);
    file.setFrameBuffer(frame);
    file.writePixels(height);
  }
  write_text_atomically(path, encoded.str());
}

namespace {

/// An EXR file already in memory, as OpenEXR's input stream: the file was read whole (a
/// regular file of bounded size, input_file.hpp), so OpenEXR never opens anything itself.
class MemoryStream : public Imf::IStream {
 public:
  MemoryStream(const std::vector<std::uint8_t>& bytes, const std::string& name) : Imf::IStream(name.c_str()), bytes_(bytes) {}
  bool read(char c[], int n) override {
    if (n < 0 || static_cast<std::uint64_t>(n) > bytes_.size() - position_)
      throw std::runtime_error("truncated: the file ends before the EXR does");
    std::memcpy(c, bytes_.data() + position_, static_cast<std::size_t>(n));
    position_ += static_cast<std::uint64_t>(n);
    return position_ < bytes_.size();
  }
  std::uint64_t tellg() override { return position_; }
  void seekg(std::uint64_t position) override {
    if (position > bytes_.size()) throw std::runtime_error("an offset points past the end of the file");
    position_ = position;
  }

 private:
  const std::vector<std::uint8_t>& bytes_;
  std::uint64_t position_ = 0;
};

/// Every attribute of the header(s) lies inside the file; else why not. OpenEXR allocates an
/// attribute's claimed size before it reads the value (a 336-byte file claiming a 1.9 GB
/// attribute of an unknown type had 1.9 GB allocated), so the sizes are checked against the
/// bytes first: magic and version (8 bytes), then per header its attributes (name, type name,
/// each ending in a 0 byte, a 32-bit size, the value) up to an empty name; a multi-part file
/// has headers up to an empty one. What does not look like an EXR header is left to OpenEXR.
std::string attributes_outside_the_file(const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() < 8 || bytes[0] != 0x76 || bytes[1] != 0x2f || bytes[2] != 0x31 || bytes[3] != 0x01) return "";
  const bool multipart = (bytes[5] & 0x10) != 0;  // version flag bit 12
  std::size_t at = 8;
  auto zero_ended = [&](std::size_t from) -> std::size_t {  // the end of a name, or 0
    for (std::size_t i = from; i < bytes.size() && i < from + 256; ++i)
      if (bytes[i] == 0) return i;
    return 0;
  };
  while (at < bytes.size()) {
    if (bytes[at] == 0) {  // an empty name: the end of a header
      ++at;
      if (!multipart || (at < bytes.size() && bytes[at] == 0)) break;
      continue;
    }
    const std::size_t name_end = zero_ended(at);
    const std::size_t type_end = name_end ? zero_ended(name_end + 1) : 0;
    if (!type_end || bytes.size() - type_end - 1 < 4) return "";
    const std::size_t p = type_end + 1;
    const std::uint32_t size = std::uint32_t{bytes[p]} | (std::uint32_t{bytes[p + 1]} << 8) |
                               (std::uint32_t{bytes[p + 2]} << 16) | (std::uint32_t{bytes[p + 3]} << 24);
    if (size > bytes.size() - p - 4)
      return "truncated: the header's attribute at byte " + std::to_string(at) + " claims " +
             std::to_string(size) + " bytes, more than the file holds";
    at = p + 4 + size;
  }
  return "";
}

}  // namespace

ExrImage read_exr(const std::filesystem::path& path, const ExrReadLimits& limits) {
  const std::vector<std::uint8_t> bytes = read_regular_file(path, limits.max_file_bytes);
  if (const std::string why = attributes_outside_the_file(bytes); !why.empty())
    throw std::runtime_error(path.string() + ": not a readable EXR (" + why + ")");
  try {
    MemoryStream stream(bytes, path.string());
    // OpenEXR's own sanity check of the header, before it sizes its tables (the line offsets
    // of a data window claiming 2^31 lines). The setting is process-wide and applies to
    // writing too, so it is set once, to the largest side eyeray reads or writes; a smaller
    // limit of the caller's is eyeray's own check below.
    static std::once_flag library_limit;
    std::call_once(library_limit, [] {
      const int side = static_cast<int>(ExrReadLimits{}.max_side_px);
      Imf::Header::setMaxImageSize(side, side);
      Imf::Header::setMaxTileSize(side, side);
    });
    Imf::InputFile file(stream);
    // The size from the header, checked before anything is allocated or decoded.
    const auto window = file.header().dataWindow();
    const std::int64_t width = std::int64_t{window.max.x} - window.min.x + 1;
    const std::int64_t height = std::int64_t{window.max.y} - window.min.y + 1;
    if (width < 1 || height < 1 || width > limits.max_side_px || height > limits.max_side_px ||
        static_cast<std::uint64_t>(width * height) > limits.max_pixels)
      throw std::runtime_error(std::to_string(width) + " x " + std::to_string(height) +
                               " pixels: outside 1 .. " + std::to_string(limits.max_side_px) + " a side and " +
                               std::to_string(limits.max_pixels) + " pixels");
    if (window.min.x != 0 || window.min.y != 0)
      throw std::runtime_error("the data window starts at (" + std::to_string(window.min.x) + ", " +
                               std::to_string(window.min.y) + "), not (0, 0) as eyeray writes it");
    int channels = 0;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) ++channels;
    if (channels > limits.max_planes)
      throw std::runtime_error(std::to_string(channels) + " channels, more than " + std::to_string(limits.max_planes));
    ExrImage out;
    out.width = static_cast<int>(width);
    out.height = static_cast<int>(height);
    Imf::FrameBuffer frame;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
      out.planes.emplace_back(it.name(), std::vector<float>(static_cast<std::size_t>(width * height)));
    for (auto& [name, values] : out.planes)
      frame.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data()), sizeof(float),
                                    sizeof(float) * static_cast<std::size_t>(width)));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    return out;
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": not a readable EXR (" + e.what() + ")");
  }
}

}  // namespace eyeray::io
