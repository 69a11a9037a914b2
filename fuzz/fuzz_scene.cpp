// Fuzz target: a scene file, as `eyeray validate` reads it (docs/fuzzing.md): parsed with
// every rule checked, and built where that is cheap. The input is the file's text; it may
// name the scratch directory's head mesh "mesh.obj" and iris image "iris.png". Bad input must
// be refused by core::ValidationError (or core::GeometryError, which the program also reports
// as an invalid scene).
#include <cstdint>
#include <vector>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/scene/scene.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using namespace eyeray;
  fuzz::put_file("mesh.obj", fuzz::plate_obj);
  std::vector<std::uint16_t> iris(16 * 4);
  for (std::size_t i = 0; i < iris.size(); ++i) iris[i] = static_cast<std::uint16_t>(1 + (i * 37) % 255);
  io::write_png_gray(fuzz::scratch() / "iris.png", 16, 4, 8, iris);
  fuzz::contain_importer_child();  // a scene's head mesh is read in a child (fuzz_support.hpp)
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const auto file = fuzz::put_file("scene.json", fuzz::as_text(data, size));
  try {
    const auto description = scene::load_scene_file(file);
    // The build's own checks (the gaze target, ...) too, where the build is cheap: not the
    // meshes of lids, skin and head (up to seconds an input under the sanitizers), nor a
    // motion's checks over its span (thousands of poses).
    if (!description.eyelids && !description.face && !description.head_shape && !description.motion)
      scene::build_scene(description);
  } catch (const core::ValidationError& e) {
    fuzz::note_refusal(e);
  } catch (const core::GeometryError& e) {
    fuzz::note_refusal(e);
  }
  fuzz::check_importer_child();
  return 0;
}
