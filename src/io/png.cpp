// Grayscale PNG writing and reading with libpng's low-level API, and reading gray + alpha, RGB
// and RGBA PNGs as luminance (Rec. 709 weights of the stored values; ITU-R BT.709-6). No
// colour-space chunk (sRGB, gAMA, cHRM) is written, for 8 and 16 bits alike: the stored values
// are the values given, and a reader applies no transfer function to them.
#include "eyeray/io/png.hpp"

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/input_file.hpp"

namespace eyeray::io {
namespace {

void append_bytes(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + length);
}
void flush_nothing(png_structp) {}

/// Encodes rows (PNG byte order, bytes_per_pixel each) and writes the file atomically.
void encode_and_write(const WriteTarget& target, int width, int height, int bits,
                      int color_type, const std::vector<std::uint8_t>& rows, int bytes_per_pixel) {
  const std::filesystem::path& path = target.path();
  std::vector<std::uint8_t> encoded;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error(path.string() + ": cannot start PNG encoding");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error(path.string() + ": PNG encoding failed");
  }
  png_set_write_fn(png, &encoded, append_bytes, flush_nothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bits,
               color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y)
    png_write_row(png, rows.data() + static_cast<std::size_t>(y) * width * bytes_per_pixel);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  write_file_atomically(target, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(encoded.data()), static_cast<std::streamsize>(encoded.size()));
  });
}

}  // namespace

void write_png_gray(const WriteTarget& path, int width, int height, int bits,
                    std::span<const std::uint16_t> pixels) {
  if (bits != 8 && bits != 16) throw std::invalid_argument("write_png_gray: bits must be 8 or 16");
  if (width <= 0 || height <= 0 ||
      pixels.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("write_png_gray: pixel count does not match the size");
  const std::uint16_t max_value = static_cast<std::uint16_t>((1u << bits) - 1u);
  for (const auto v : pixels)
    if (v > max_value)
      throw std::invalid_argument("write_png_gray: value " + std::to_string(v) + " exceeds " +
                                  std::to_string(max_value) + " for " + std::to_string(bits) + " bits");
  // Rows in PNG byte order (16-bit samples are big-endian).
  const int bytes_per_sample = bits / 8;
  std::vector<std::uint8_t> rows(static_cast<std::size_t>(width) * height * bytes_per_sample);
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    if (bits == 8) {
      rows[i] = static_cast<std::uint8_t>(pixels[i]);
    } else {
      rows[2 * i] = static_cast<std::uint8_t>(pixels[i] >> 8);
      rows[2 * i + 1] = static_cast<std::uint8_t>(pixels[i] & 0xFF);
    }
  }
  encode_and_write(path, width, height, bits, PNG_COLOR_TYPE_GRAY, rows, bytes_per_sample);
}

void write_png_samples(const WriteTarget& path, int width, int height, int bits, int channels,
                       std::span<const std::uint16_t> samples) {
  if (bits != 8 && bits != 16) throw std::invalid_argument("write_png_samples: bits must be 8 or 16");
  if (channels < 1 || channels > 4) throw std::invalid_argument("write_png_samples: 1 to 4 channels");
  if (width <= 0 || height <= 0 ||
      samples.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * channels)
    throw std::invalid_argument("write_png_samples: sample count does not match the size");
  const std::uint16_t max_value = static_cast<std::uint16_t>((1u << bits) - 1u);
  const int bytes_per_sample = bits / 8;
  std::vector<std::uint8_t> rows(samples.size() * bytes_per_sample);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (samples[i] > max_value)
      throw std::invalid_argument("write_png_samples: value " + std::to_string(samples[i]) + " exceeds " +
                                  std::to_string(max_value) + " for " + std::to_string(bits) + " bits");
    if (bits == 8) {
      rows[i] = static_cast<std::uint8_t>(samples[i]);
    } else {
      rows[2 * i] = static_cast<std::uint8_t>(samples[i] >> 8);
      rows[2 * i + 1] = static_cast<std::uint8_t>(samples[i] & 0xFF);
    }
  }
  const int types[4] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGB_ALPHA};
  encode_and_write(path, width, height, bits, types[channels - 1], rows, bytes_per_sample * channels);
}

void write_png_rgb(const WriteTarget& path, int width, int height,
                   std::span<const std::uint8_t> rgb) {
  if (width <= 0 || height <= 0 ||
      rgb.size() != 3 * static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("write_png_rgb: byte count does not match 3 x the size");
  encode_and_write(path, width, height, 8, PNG_COLOR_TYPE_RGB,
                   std::vector<std::uint8_t>(rgb.begin(), rgb.end()), 3);
}

namespace {

/// The decoder's state, on the heap: libpng reports errors by longjmp, which must not cross a
/// live C++ object of the decoding frame (their destructors would be skipped). So the
/// function that calls setjmp holds no such object: everything it touches lives here, behind
/// a pointer that it never changes, and the caller, a plain C++ frame, cleans up.
struct PngDecode {
  const std::vector<std::uint8_t>* file = nullptr;  ///< the whole file, read before decoding
  std::size_t position = 0;
  PngReadLimits limits;
  png_structp png = nullptr;
  png_infop info = nullptr;
  char error[256] = {};  ///< libpng's message, or ours
  bool colour = false;  ///< gray + alpha, RGB and RGBA allowed too
  int channels = 1;
  GrayImage image;
  std::vector<std::uint8_t> data;
  std::vector<png_bytep> rows;
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp message) {
  auto* d = static_cast<PngDecode*>(png_get_error_ptr(png));
  std::snprintf(d->error, sizeof d->error, "not a readable PNG (%s)", message);
  png_longjmp(png, 1);
}
/// Our own refusal, by the same way out.
[[noreturn]] void refuse(PngDecode* d, const char* message) {
  std::snprintf(d->error, sizeof d->error, "%s", message);
  png_longjmp(d->png, 1);
}
void on_png_warning(png_structp, png_const_charp) {}

void read_from_memory(png_structp png, png_bytep out, png_size_t length) {
  auto* d = static_cast<PngDecode*>(png_get_io_ptr(png));
  if (length > d->file->size() - d->position) refuse(d, "truncated: the file ends before the PNG does");
  std::memcpy(out, d->file->data() + d->position, length);
  d->position += length;
}

/// Every chunk up to IEND lies inside the file; else why not. libpng allocates a chunk's
/// claimed length before it reads the chunk (and png_set_chunk_malloc_max does not hold it
/// for every chunk: a 133-byte file claiming a 2 GB tEXt chunk had 2 GB allocated), so the
/// lengths are checked against the bytes first. A file that does not begin as a PNG is left
/// to libpng to refuse.
std::string chunks_outside_the_file(const std::vector<std::uint8_t>& bytes) {
  static constexpr std::uint8_t signature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (bytes.size() < 8 || std::memcmp(bytes.data(), signature, 8) != 0) return "";
  std::size_t at = 8;
  while (bytes.size() - at >= 8) {
    const std::uint64_t length = (std::uint64_t{bytes[at]} << 24) | (std::uint64_t{bytes[at + 1]} << 16) |
                                 (std::uint64_t{bytes[at + 2]} << 8) | bytes[at + 3];
    const std::uint64_t left = bytes.size() - at - 8;  // after the chunk's length and type
    if (length + 4 > left)
      return "truncated: the chunk at byte " + std::to_string(at) + " claims " + std::to_string(length) +
             " bytes, more than the file holds";
    if (std::memcmp(bytes.data() + at + 4, "IEND", 4) == 0) break;
    at += static_cast<std::size_t>(length) + 12;
  }
  return "";
}

/// Decodes d->file into d->image (its size and depth) and d->data (the rows, d->channels samples
/// a pixel); false with d->error set when libpng or a check refuses it. No C++ object lives in
/// this frame (see PngDecode).
bool decode(PngDecode* d) {
  if (setjmp(png_jmpbuf(d->png))) return false;
  png_set_read_fn(d->png, d, read_from_memory);
  // libpng's own limits too: on the header's size and on ancillary chunks' memory.
  png_set_user_limits(d->png, static_cast<png_uint_32>(d->limits.max_side_px),
                      static_cast<png_uint_32>(d->limits.max_side_px));
  png_set_chunk_malloc_max(d->png, 1u << 20);
  png_read_info(d->png, d->info);
  const int colour_type = png_get_color_type(d->png, d->info);
  if (!d->colour && colour_type != PNG_COLOR_TYPE_GRAY) refuse(d, "not a grayscale PNG");
  if (d->colour && colour_type != PNG_COLOR_TYPE_GRAY && colour_type != PNG_COLOR_TYPE_GRAY_ALPHA &&
      colour_type != PNG_COLOR_TYPE_RGB && colour_type != PNG_COLOR_TYPE_RGB_ALPHA)
    refuse(d, "not a gray, gray + alpha, RGB or RGBA PNG (a palette image: convert it)");
  d->channels = png_get_channels(d->png, d->info);
  if (d->channels < 1 || d->channels > 4) refuse(d, "an unexpected number of channels");
  const png_uint_32 width = png_get_image_width(d->png, d->info), height = png_get_image_height(d->png, d->info);
  const int bits = png_get_bit_depth(d->png, d->info);
  if (bits != 8 && bits != 16)
    refuse(d, d->colour ? "only 8- and 16-bit samples are read" : "only 8- and 16-bit grayscale is read");
  // The size, checked from the header before anything is decoded.
  if (static_cast<std::uint64_t>(width) * height > d->limits.max_pixels) {
    std::snprintf(d->error, sizeof d->error, "%u x %u pixels: more than the %llu pixels a PNG may have here", width,
                  height, static_cast<unsigned long long>(d->limits.max_pixels));
    return false;
  }
  const std::uint64_t decoded_bytes = static_cast<std::uint64_t>(width) * height * (bits / 8) * d->channels;
  if (decoded_bytes > d->limits.max_decoded_bytes) {
    std::snprintf(d->error, sizeof d->error, "%u x %u pixels of %d channels at %d bits: more than the %llu decoded bytes a PNG may have here",
                  width, height, d->channels, bits, static_cast<unsigned long long>(d->limits.max_decoded_bytes));
    return false;
  }
  d->image.width = static_cast<int>(width);
  d->image.height = static_cast<int>(height);
  d->image.bits = bits;
  // The whole image at once, so that interlaced files (Adam7) are assembled by libpng.
  png_set_interlace_handling(d->png);
  png_read_update_info(d->png, d->info);
  const std::size_t stride =
      static_cast<std::size_t>(width) * static_cast<std::size_t>(bits / 8) * static_cast<std::size_t>(d->channels);
  d->data.resize(stride * height);
  d->rows.resize(height);
  for (png_uint_32 y = 0; y < height; ++y) d->rows[y] = d->data.data() + y * stride;
  png_read_image(d->png, d->rows.data());
  png_read_end(d->png, nullptr);
  return true;
}

}  // namespace

namespace {

/// Reads and decodes a whole file into `d` (see decode); throws with the file's name and why.
void read_and_decode(const std::filesystem::path& path, const PngReadLimits& limits, PngDecode& d) {
  // The whole file first (a regular file only, of bounded size: no FIFO, device or directory).
  const std::vector<std::uint8_t> bytes = read_regular_file(path, limits.max_file_bytes);
  if (const std::string why = chunks_outside_the_file(bytes); !why.empty())
    throw std::runtime_error(path.string() + ": " + why);
  d.file = &bytes;
  d.limits = limits;
  d.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &d, on_png_error, on_png_warning);
  d.info = d.png ? png_create_info_struct(d.png) : nullptr;
  if (!d.png || !d.info) {
    png_destroy_read_struct(&d.png, &d.info, nullptr);
    throw std::runtime_error(path.string() + ": cannot start PNG decoding");
  }
  // libpng's structures go however decoding ends (also by bad_alloc from a resize).
  struct Release {
    PngDecode& d;
    ~Release() { png_destroy_read_struct(&d.png, &d.info, nullptr); }
  };
  bool ok = false;
  {
    const Release release{d};
    ok = decode(&d);
  }
  d.file = nullptr;
  if (!ok) throw std::runtime_error(path.string() + ": " + d.error);
}

/// Sample c of pixel x of a decoded row.
unsigned sample(const PngDecode& d, const std::uint8_t* row, int x, int c) {
  const std::size_t i = static_cast<std::size_t>(x) * d.channels + c;
  return d.image.bits == 8 ? row[i] : static_cast<unsigned>((row[2 * i] << 8) | row[2 * i + 1]);
}

}  // namespace

GrayImage read_png_gray(const std::filesystem::path& path, const PngReadLimits& limits) {
  PngDecode d;
  read_and_decode(path, limits, d);
  GrayImage out = std::move(d.image);
  const std::size_t count = static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height);
  out.pixels.resize(count);
  for (int y = 0; y < out.height; ++y) {
    const std::uint8_t* row = d.rows[static_cast<std::size_t>(y)];
    for (int x = 0; x < out.width; ++x)
      out.pixels[static_cast<std::size_t>(y) * out.width + x] = static_cast<std::uint16_t>(sample(d, row, x, 0));
  }
  return out;
}

LuminanceImage read_png_luminance(const std::filesystem::path& path, const PngReadLimits& limits) {
  PngDecode d;
  d.colour = true;
  read_and_decode(path, limits, d);
  LuminanceImage out;
  out.width = d.image.width;
  out.height = d.image.height;
  out.bits = d.image.bits;
  out.channels = d.channels;
  const double full = (1u << out.bits) - 1u;
  const bool rgb = d.channels >= 3;  // RGB or RGBA; else gray or gray + alpha (alpha ignored)
  out.pixels.resize(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height));
  for (int y = 0; y < out.height; ++y) {
    const std::uint8_t* row = d.rows[static_cast<std::size_t>(y)];
    for (int x = 0; x < out.width; ++x) {
      const double value = rgb ? luminance_weights[0] * sample(d, row, x, 0) + luminance_weights[1] * sample(d, row, x, 1) +
                                     luminance_weights[2] * sample(d, row, x, 2)
                               : static_cast<double>(sample(d, row, x, 0));
      out.pixels[static_cast<std::size_t>(y) * out.width + x] = static_cast<float>(std::min(1.0, value / full));
    }
  }
  return out;
}

}  // namespace eyeray::io
