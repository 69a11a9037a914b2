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
// tests march the height field with steps growing geometrically from 8 um.
//
// The height field is a table: the procedural iris's relative heights (iris_texture.hpp)
// sampled once, at construction, on a polar grid over the normalised radius s in [0, 1]
// (radial_intervals + 1 rings) and the angle phi (angular_samples around), and interpolated
// bilinearly in (s, phi). The table *is* the relief's definition: the heights, their
// gradient (the interpolant's exact derivative, so that the normals are those of the surface
// the marches see) and the marches all read it. Heights in eye-frame mm, the frame's z towards
// the cornea.
//
// The stroma's thickness follows the pupil: the iris's volume kept as the pupil changes, its
// heights scale as (R_i^2 - R_ref^2) / (R_i^2 - R_p^2) (R_ref the default pupil radius, 2 mm),
// clamped to [0.5, 2]: thicker when the pupil dilates (the iris bunches up), thinner when it
// constricts. The pattern itself lives in the normalised radius s and stretches with it, so
// one table serves every pupil radius (a motion's dilation within a frame included).
#pragma once

#include <cstddef>
#include <vector>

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
  /// The table's grid: rings at s = i / radial_intervals (i = 0 .. radial_intervals) and
  /// angles phi = 2 pi j / angular_samples: at a 6 mm iris radius and a 2 mm pupil, 7.8 um
  /// radially and 9.2 um around at the iris's edge, 16 samples across the finest fibres'
  /// noise cell (256 around) and 7 across a furrow's width.
  static constexpr int radial_intervals = 512, angular_samples = 4096;
  static constexpr std::size_t table_bytes =
      sizeof(float) * static_cast<std::size_t>(radial_intervals + 1) * angular_samples;

  /// Tabulates the relief of `iris` (in parallel; the values do not depend on the threads).
  /// `relief_mm`: the depth of the deepest crypt at the reference pupil (> 0).
  IrisRelief(const ProceduralIris& iris, double relief_mm);

  /// The stroma's thickness relative to that at the reference pupil radius (see the file comment).
  static double thickness_factor(double pupil_radius_mm, double iris_radius_mm);
  static constexpr double reference_pupil_radius_mm = 2.0;
  IrisReliefFrame frame(double pupil_radius_mm, double iris_radius_mm) const;

  /// The tabulated relative height at (s, phi), bilinear (s clamped to [0, 1]).
  double relative_height(double s, double phi) const;
  /// Height (mm) above the iris plane at eye-frame (x, y) mm; the pupil (r < R_p) has the
  /// height of the pupil's edge, the sclera's side that of the iris's root.
  double height_mm(double x_mm, double y_mm, const IrisReliefFrame& f) const;
  /// The height (mm) and its gradient (dh/dx, dh/dy) at (x, y): the exact derivative of the
  /// bilinear interpolant (in s, where s is clamped its s-part is 0).
  struct Sample {
    double height_mm;
    core::Vec2 gradient;
  };
  Sample sample(double x_mm, double y_mm, const IrisReliefFrame& f) const;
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

  /// The highest relative height of the table (the interpolant's maximum: a node's value).
  double max_relative_height() const { return max_relative_height_; }

 private:
  /// The table's cell at (s, phi): the four corner values and the fractions within the cell.
  struct Cell {
    float h00, h01, h10, h11;  // [ring][angle]: (i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)
    double fs, fphi;
  };
  Cell cell(double s, double phi) const;
  double relief_mm_;
  std::vector<float> heights_;  ///< [ring i][angle j], ring-major: relative heights
  double max_relative_height_ = 0.0;
};

}  // namespace eyeray::render
