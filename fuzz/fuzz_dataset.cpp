// Fuzz target: a dataset spec file, as `eyeray dataset` reads it before rendering anything
// (docs/fuzzing.md): its keys and distributions, the ties between parameters, the base scene
// at every parameter's extremes and sample 0 built; then the values of a few samples. The
// input is the spec's text; its base scene may be the scratch directory's "scene.json" (the
// smallest scene) or "face.json" (lids, a face and a sensor). Bad input must be refused by
// core::ValidationError.
#include <cstdint>

#include "eyeray/core/errors.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/scene/scene.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  eyeray::fuzz::put_base_scenes();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace eyeray;
  const auto file = fuzz::put_file("dataset.json", fuzz::as_text(data, size));
  try {
    const auto spec = pipeline::load_dataset_file(file);
    const auto base = scene::read_json_file(spec.scene_file);
    for (const std::uint64_t i : {std::uint64_t{1}, spec.count / 2, spec.count - 1})
      (void)pipeline::sample_parameters(spec, base, i);
  } catch (const core::ValidationError& e) {
    fuzz::note_refusal(e);
  }
  return 0;
}
