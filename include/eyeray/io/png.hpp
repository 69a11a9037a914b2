// Grayscale (and RGB, for overlays) PNG output (libpng), 8 or 16 bits per pixel, written atomically;
// grayscale input, and gray + alpha, RGB and RGBA input read as luminance.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "eyeray/io/atomic_file.hpp"

namespace eyeray::io {

/// Writes a width x height grayscale image, rows top to bottom. `bits` is 8 or 16; values
/// are taken from `pixels` (one per pixel, already quantised to [0, 2^bits - 1]).
void write_png_gray(const WriteTarget& path, int width, int height, int bits,
                    std::span<const std::uint16_t> pixels);

/// Writes an 8-bit RGB image (3 bytes per pixel, rows top to bottom), e.g. an overlay.
void write_png_rgb(const WriteTarget& path, int width, int height,
                   std::span<const std::uint8_t> rgb);

/// Writes a PNG of 1 (gray), 2 (gray + alpha), 3 (RGB) or 4 (RGBA) channels, `bits` 8 or 16,
/// `samples` interleaved per pixel (channels per pixel, rows top to bottom).
void write_png_samples(const WriteTarget& path, int width, int height, int bits, int channels,
                       std::span<const std::uint16_t> samples);

/// What a PNG read from a user may be: checked from the file's size and the header, before
/// anything is decoded (a small file can claim a huge image: a decompression bomb).
struct PngReadLimits {
  std::uint64_t max_file_bytes = std::uint64_t{256} << 20;  ///< 256 MiB on disk
  std::uint32_t max_side_px = 16384;                         ///< width and height each
  std::uint64_t max_pixels = std::uint64_t{1} << 26;          ///< 67 M pixels (128 MiB at 16 bits)
  std::uint64_t max_decoded_bytes = std::uint64_t{1} << 28;   ///< 256 MiB of decoded samples (all channels)
};

/// Reads an 8- or 16-bit grayscale PNG (as write_png_gray writes, or any other, interlaced or
/// not). Refused with the file's name and the reason: not a regular file, larger than the
/// limits, not a grayscale PNG of 8 or 16 bits, truncated or corrupt data (CRC, zlib; a chunk
/// that claims more bytes than the file holds is refused before anything is allocated for it).
struct GrayImage {
  int width = 0, height = 0, bits = 0;
  std::vector<std::uint16_t> pixels;
};
GrayImage read_png_gray(const std::filesystem::path& path, const PngReadLimits& limits = {});

/// The Rec. 709 luminance weights of R, G and B (ITU-R BT.709-6), applied to the stored values
/// as they are (no transfer function: in near-infrared textures the channels are usually equal,
/// and any weights summing to 1 then give the same value).
inline constexpr double luminance_weights[3] = {0.2126, 0.7152, 0.0722};

/// An image read as luminance: values in [0, 1] (stored value / (2^bits - 1)), rows top first.
struct LuminanceImage {
  int width = 0, height = 0, bits = 0;
  int channels = 0;  ///< as stored: 1 gray, 2 gray + alpha, 3 RGB, 4 RGBA
  std::vector<float> pixels;
};
/// Reads an 8- or 16-bit gray, gray + alpha, RGB or RGBA PNG as luminance: gray as stored, RGB
/// by `luminance_weights`; alpha is ignored (not composited). The same limits and checks as
/// read_png_gray; palette images and depths below 8 bits are refused.
LuminanceImage read_png_luminance(const std::filesystem::path& path, const PngReadLimits& limits = {});

}  // namespace eyeray::io
