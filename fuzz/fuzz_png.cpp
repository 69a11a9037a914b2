// Fuzz target: a user's grayscale PNG (a scene's iris image), read by io::read_png_gray
// (docs/fuzzing.md). The input is the file. The limits are lowered (at most 1 M pixels) so
// that a header claiming a large image costs the fuzzer little; they are checked the same way
// at any size. Bad input must be refused by std::runtime_error.
#include <cstdint>
#include <stdexcept>

#include "eyeray/io/png.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const auto file = fuzz::put_file("image.png", fuzz::as_text(data, size));
  io::PngReadLimits limits;
  limits.max_side_px = 4096;
  limits.max_pixels = std::uint64_t{1} << 20;
  try {
    const io::GrayImage image = io::read_png_gray(file, limits);
    if (image.width < 1 || image.height < 1 || (image.bits != 8 && image.bits != 16) ||
        image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
      fuzz::finding("read_png_gray returned an inconsistent image");
    for (const std::uint16_t v : image.pixels)
      if (image.bits == 8 && v > 255) fuzz::finding("read_png_gray returned an 8-bit pixel above 255");
  } catch (const std::runtime_error& e) {
    fuzz::check_refusal(e, "read_png_gray");
  }
  return 0;
}
