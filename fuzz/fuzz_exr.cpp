// Fuzz target: an EXR radiance file (`eyeray expose`), read by io::read_exr
// (docs/fuzzing.md). The input is the file. The limits are lowered (at most 64 K pixels and 16
// planes) so that a header claiming a large image costs the fuzzer little; they are checked
// the same way at any size. Bad input must be refused by std::runtime_error.
#include <cstdint>
#include <stdexcept>

#include "eyeray/io/exr.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const auto file = fuzz::put_file("image.exr", fuzz::as_text(data, size));
  io::ExrReadLimits limits;
  limits.max_side_px = 4096;
  limits.max_pixels = std::uint64_t{1} << 16;
  limits.max_planes = 16;
  try {
    const io::ExrImage image = io::read_exr(file, limits);
    for (const auto& [name, values] : image.planes)
      if (values.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
        fuzz::finding("read_exr returned a plane of the wrong size");
  } catch (const std::runtime_error& e) {
    fuzz::check_refusal(e, "read_exr");
  }
  return 0;
}
