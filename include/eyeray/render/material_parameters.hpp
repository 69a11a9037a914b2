// The materials' inert parameters (scene file section `materials`): albedos, the tear film's
// index, the skin's fine detail and the iris texture's source. The physics and the sources
// of the values: materials.hpp and docs/rendering.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "eyeray/render/skin_detail.hpp"

namespace eyeray::render {

/// Index of the tear film (air side of the cornea and sclera), after Patel & Tutchenko 2019.
inline constexpr double tear_film_index_default = 1.337;

struct MaterialParameters {
  double tear_film_index = tear_film_index_default;
  double sclera_albedo = 0.42;  ///< a quarter darker than the skin, as in NIR images (appearance parameter)
  double iris_albedo = 0.35;
  double pupil_albedo = 0.01;
  double skin_albedo = 0.55;  ///< the eyelids' skin, Lambertian (appearance parameter)
  double eyelash_albedo = 0.12;  ///< the lashes' hair, Lambertian (appearance parameter)
  SkinDetailParameters skin_detail;  ///< pores and fine lines (bump map; depths 0: smooth skin)
  /// The iris texture: "light", "dark" (procedural, with texture_seed) or "image".
  std::string iris_texture = "light";
  std::uint64_t iris_texture_seed = 1;
  /// For "image": an unwrapped (rubber-sheet) iris, columns = angle from the eye frame's +x
  /// towards +y over [0, 2 pi), rows = normalised radius from the pupil edge (top row) to
  /// the iris edge (bottom row); values relative, normalised to mean 1.
  int iris_image_width = 0, iris_image_height = 0;
  std::vector<float> iris_image;
};

}  // namespace eyeray::render
