// Fine detail of the skin for the renderer: pores and fine lines as a bump map (a height field
// along the surface normal that bends only the shading normal; silhouettes, labels and the
// ground truth are untouched). The height is
//   h(p) = pore_depth * N(p / pore_size) + line_depth * sin(2 pi y_head / line_spacing + 3 N(p / 4 line_spacing))
// with N a 3-D value noise in [-1, 1] (hashed lattice values, quintic fade, its gradient in
// closed form), y_head the head frame's height, so the fine lines run across the face like
// the lids' folds, wavering. The shading normal becomes normalize(n - (grad h - (grad h . n) n))
// (Blinn, "Simulation of wrinkled surfaces", SIGGRAPH 1978). Under near-infrared light the
// skin's subsurface scattering blurs such detail, so the defaults are shallow: appearance
// parameters, not measurements.
#pragma once

#include <cstdint>

#include "eyeray/core/math.hpp"

namespace eyeray::render {

struct SkinDetailParameters {
  double pore_depth_mm = 0.004;
  double pore_size_mm = 0.25;
  double line_depth_mm = 0.006;
  double line_spacing_mm = 0.9;
  std::uint64_t seed = 7;
};

class SkinDetail {
 public:
  SkinDetail(const SkinDetailParameters& params, const core::Mat3& rotation_world_from_head);
  bool enabled() const { return params_.pore_depth_mm > 0.0 || params_.line_depth_mm > 0.0; }
  double height(const core::Vec3& p_world) const;
  core::Vec3 gradient(const core::Vec3& p_world) const;
  /// The bumped shading normal at p for the unit normal n.
  core::Vec3 perturb(const core::Vec3& n, const core::Vec3& p_world) const;

  /// The value noise and its gradient (exposed for the tests).
  double noise(const core::Vec3& q, core::Vec3* gradient = nullptr) const;

 private:
  SkinDetailParameters params_;
  core::Vec3 head_up_;
};

}  // namespace eyeray::render
