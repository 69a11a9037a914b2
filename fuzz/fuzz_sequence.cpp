// Fuzz target: a sequence spec file, as `eyeray sequence` reads it (docs/fuzzing.md): the
// spec, then each track's value at its keys and between them, set into the base scene, and
// the first, a middle and the last frame's scene parsed. The input is the spec's text; its
// base scene may be the scratch directory's "scene.json" (the smallest scene) or "face.json"
// (lids, a face and a sensor). Bad input must be refused by core::ValidationError.
#include <cstdint>
#include <set>

#include "eyeray/core/errors.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  eyeray::fuzz::put_base_scenes();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const auto file = fuzz::put_file("sequence.json", fuzz::as_text(data, size));
  try {
    const auto spec = pipeline::load_sequence_file(file);
    const auto base = scene::read_json_file(spec.scene_file);
    std::set<int> frames{0, spec.frames / 2, spec.frames - 1};
    for (const auto& track : spec.tracks)
      for (std::size_t k = 0; k < track.keys.size(); ++k) {
        (void)pipeline::track_value(track, track.keys[k].first);
        if (k + 1 < track.keys.size()) (void)pipeline::track_value(track, (track.keys[k].first + track.keys[k + 1].first) / 2);
      }
    for (const int frame : frames) {
      scene::Json document = base;
      for (const auto& track : spec.tracks)
        scene::set_json_path(document, track.path, pipeline::track_value(track, frame), "tracks." + track.path);
      (void)scene::parse_scene(document, spec.scene_file.parent_path());
    }
  } catch (const core::ValidationError& e) {
    fuzz::note_refusal(e);
  }
  return 0;
}
