// Fuzz target: a user's head mesh, read by io::read_mesh_file (docs/fuzzing.md). The input is
// the file; its format is chosen from its start as a user's file would name it: "ply" -> .ply,
// "glTF" -> .glb, "{" -> .gltf, "solid" -> .stl, "OFF" -> .off, anything else -> .obj. A glTF
// may refer to the scratch directory's "triangle.bin" (one triangle's buffer). Bad input must
// be refused by std::runtime_error.
//
// The importer's child: see fuzz_support.hpp (contain_importer_child).
#include <cstdint>
#include <stdexcept>

#include "eyeray/io/mesh_file.hpp"
#include "fuzz_support.hpp"

namespace {

/// One triangle's positions (3 x 3 floats, little-endian), for .gltf files that refer to it.
std::string triangle_buffer() {
  const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  return std::string(reinterpret_cast<const char*>(p), sizeof p);
}

bool starts_with(std::string_view text, std::string_view prefix) { return text.substr(0, prefix.size()) == prefix; }

std::string extension_for(std::string_view text) {
  if (starts_with(text, "ply")) return ".ply";
  if (starts_with(text, "glTF")) return ".glb";
  if (starts_with(text, "{")) return ".gltf";
  if (starts_with(text, "solid")) return ".stl";
  if (starts_with(text, "OFF")) return ".off";
  return ".obj";
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using namespace eyeray;
  fuzz::put_file("triangle.bin", triangle_buffer());
  fuzz::contain_importer_child();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const std::string_view text = fuzz::as_text(data, size);
  const auto file = fuzz::put_file("mesh" + extension_for(text), text);
  io::MeshReadOptions options;
  // Lower limits than a user's: assimp loops for ever on some malformed files (a PLY header
  // without its end), which the reader refuses when the time is up, and the fuzzer would
  // spend most of its time waiting for that.
  options.max_seconds = 1;                            // a hang is the reader's refusal after this
  options.max_memory_bytes = std::uint64_t{1} << 30;  // and so is the importer's exhausted memory
  try {
    (void)io::read_mesh_file(file, options);
  } catch (const std::runtime_error& e) {
    fuzz::check_refusal(e, "read_mesh_file");
  }
  std::filesystem::remove(file);
  fuzz::check_importer_child();
  return 0;
}
