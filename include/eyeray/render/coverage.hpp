// Semantic labels and per-label pixel coverage, decided along the specular chain from the
// camera: a pixel that sees the pupil through the cornea is `pupil`; one whose corneal
// reflection meets an LED also has glint coverage. Coverage is the exact fraction of the
// pixel's area (box filter) approximated by a stratified S x S grid of pinhole rays.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "eyeray/model/camera.hpp"
#include "eyeray/render/ray_tracer.hpp"

namespace eyeray::render {

/// The labels (Label, label_count) are listed with the surfaces (surfaces.hpp).
const char* label_name(Label label);

struct ChainResult {
  Label label = Label::background;
  bool glint = false;  ///< the corneal reflection of this ray meets an LED
  int eye = -1;        ///< for the eye's labels (sclera .. cornea_other, and the glint): which eye
};

/// Follows a camera ray: the first surface, and at the cornea both the refracted ray (for
/// the label) and the reflected ray (for glints).
ChainResult trace_chain(const RayTracer& tracer, double cornea_index, const core::Vec3& origin,
                        const core::Vec3& dir);

struct PixelRegion {
  int x0 = 0, y0 = 0, width = 0, height = 0;
};

struct CoverageImage {
  PixelRegion region;
  int samples_per_axis = 0;
  /// coverage[label][y * width + x] in [0, 1]; the labels of a pixel sum to 1.
  std::array<std::vector<float>, label_count> coverage;
  std::vector<float> glint;          ///< fraction of the pixel whose reflection meets an LED
  /// The label of largest coverage, or Label::glint where the glint coverage is >= 0.5.
  std::vector<std::uint8_t> label;
  /// Which eye the pixel shows where its label is one of the eye's (sclera, iris, pupil,
  /// cornea_other, glint): 1 + the index of the eye (0 the first, 1 the second) that most of
  /// its samples on an eye meet; 0 elsewhere.
  std::vector<std::uint8_t> eye;
  float at(Label l, int x, int y) const {
    return coverage[static_cast<int>(l)][(y - region.y0) * region.width + (x - region.x0)];
  }
};

/// Coverage over a region of the image (the whole image when the region is empty), in
/// parallel over rows. Deterministic: no random numbers are involved.
CoverageImage render_coverage(const model::Camera& camera, const RayTracer& tracer,
                              double cornea_index, PixelRegion region, int samples_per_axis);

}  // namespace eyeray::render
