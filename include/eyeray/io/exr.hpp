// Float image output in OpenEXR (scanline, ZIP compression), one 32-bit float channel per
// named plane (e.g. "Y" for radiance, "coverage.pupil"), written atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "eyeray/io/atomic_file.hpp"

namespace eyeray::io {

struct ExrPlane {
  std::string name;
  std::span<const float> values;  ///< width x height, rows top to bottom
};

void write_exr(const WriteTarget& path, int width, int height,
               const std::vector<ExrPlane>& planes);

/// What an EXR read from a user may be: checked from the file's size and the header before
/// anything is decoded.
struct ExrReadLimits {
  std::uint64_t max_file_bytes = std::uint64_t{4} << 30;  ///< 4 GiB on disk
  std::int64_t max_side_px = 16384;                       ///< width and height each
  std::uint64_t max_pixels = std::uint64_t{1} << 26;      ///< 67 M pixels
  int max_planes = 64;
};

/// Reads every channel of a scanline EXR as eyeray writes it (data window from (0, 0)), as
/// floats. Refused with the file's name and the reason: not a regular file, beyond the
/// limits, truncated or otherwise not readable by OpenEXR.
struct ExrImage {
  int width = 0, height = 0;
  std::vector<std::pair<std::string, std::vector<float>>> planes;
};
ExrImage read_exr(const std::filesystem::path& path, const ExrReadLimits& limits = {});

}  // namespace eyeray::io
