// The iris stroma's relief as a height field over the flat iris plane, shaded as a normal map
// with masking and shadowing (docs/rendering.md, "The iris's relief"): the geometry that the
// ray queries and the ground truth use stays the flat iris plane and pupil disc; the relief
// only shades. A base point (x, y) of the plane stands for the relief's point above it,
// z = h(x, y): its normal n = (-h_x, -h_y, 1) / |.| is the shading normal, and its share of
// the area seen along w_o is the projected-area weight
//   w = (n . w_o) sqrt(1 + |grad h|^2) / w_o.z = 1 - (h_x w_o.x + h_y w_o.y) / w_o.z
// times the masking V (1 when the ray from the point towards the viewer clears the relief),
// so that the mean over a patch of w V L is the patch's mean radiance as seen along w_o (the
// visible projected area over a base patch is the patch's own area; the heights are small
// beside the patch, so the parallax shift of h tan(theta) is neglected). Light arriving along
// w_i counts where the ray from the point towards it clears the relief (shadowing). Both
// tests march the height field with steps growing geometrically from 8 um. Heights from the
// procedural iris (iris_texture.hpp), in eye-frame mm, the frame's z towards the cornea.
//
// The stroma's thickness follows the pupil: the iris's volume kept as the pupil changes, its
// heights scale as (R_i^2 - R_ref^2) / (R_i^2 - R_p^2) (R_ref the default pupil radius, 2 mm),
// clamped to [0.5, 2]: thicker when the pupil dilates (the iris bunches up), thinner when it
// constricts. The pattern itself lives in the normalised radius s and stretches with it.
#pragma once

#include "eyeray/core/math.hpp"
#include "eyeray/render/iris_texture.hpp"

namespace eyeray::render {

/// Where the relief is evaluated: the eye's pupil and iris radii and the heights' scale.
struct IrisReliefFrame {
  double pupil_radius_mm = 2.0, iris_radius_mm = 6.0;
  double scale_mm = 0.0;  ///< mm per relative height unit (iris_relief_mm x the thickness factor)
};

class IrisRelief {
 public:
  /// `relief_mm`: the depth of the deepest crypt at the reference pupil (> 0).
  IrisRelief(const ProceduralIris& iris, double relief_mm);

  /// The stroma's thickness relative to that at the reference pupil radius (see the file comment).
  static double thickness_factor(double pupil_radius_mm, double iris_radius_mm);
  static constexpr double reference_pupil_radius_mm = 2.0;
  IrisReliefFrame frame(double pupil_radius_mm, double iris_radius_mm) const;

  /// Height (mm) above the iris plane at eye-frame (x, y) mm; the pupil (r < R_p) has the
  /// height of the pupil's edge, the sclera's side that of the iris's root.
  double height_mm(double x_mm, double y_mm, const IrisReliefFrame& f) const;
  /// (dh/dx, dh/dy) by forward differences (1 um) from the height h0_mm at (x, y).
  core::Vec2 gradient(double x_mm, double y_mm, double h0_mm, const IrisReliefFrame& f) const;
  /// The unit normal of the relief for a gradient (eye frame).
  static core::Vec3 normal(const core::Vec2& gradient) {
    return core::Vec3(-gradient.x(), -gradient.y(), 1.0).normalized();
  }
  /// Whether the ray from the relief's point above (x, y) (height h0_mm) along the unit
  /// eye-frame direction `w` (w.z > 0) clears the relief: marched at tangential distances
  /// 8 um x 2.5^k until it is above the highest relief or 3 mm away.
  bool clears(double x_mm, double y_mm, double h0_mm, const core::Vec3& w, const IrisReliefFrame& f) const;
  /// The projected-area weight times the masking, w V, for the outgoing direction `w_o`
  /// (unit, eye frame, w_o.z > 0): 0 where the point faces away or is hidden.
  double view_weight(double x_mm, double y_mm, double h0_mm, const core::Vec2& gradient, const core::Vec3& w_o,
                     const IrisReliefFrame& f) const;

  double max_relative_height() const { return max_relative_height_; }

 private:
  const ProceduralIris* iris_;
  double relief_mm_;
  double max_relative_height_ = 0.0;  ///< above every height (relative units): sampled, with a margin
};

}  // namespace eyeray::render
