// The procedural head (issue 4): a closed head with two eyes for remote set-ups with a wide
// view. Pure geometry, in the head frame (origin midway between the eyes' rotation centres,
// +x towards the head's left, +y up, +z out of the face; docs/coordinate-frames.md).
//
// Two surfaces make it, and together they bound one solid:
// - the body: an implicit solid, the smooth union (Quilez's polynomial smooth minimum) of the
//   cranium, the face's block (cheek bones, temples, maxilla) and the jaw (ellipsoids) and the
//   neck (a vertical capsule), with a
//   spherical orbit cut out around each eye (4 mm wider than the eyeball). It is meshed by
//   marching tetrahedra on a cubic grid (closed; vertices moved onto the surface by Newton
//   steps, the distance's gradient as normals).
// - the face: a height field z(x, y) over the front, the periocular skins of the two eyes
//   (periocular.hpp) continued into the forehead, the nose (a dorsum profile with a parabolic
//   cross-section and the alae), the lips and the chin (a profile with the lips' relief) and
//   the cheeks, blended with soft maxima. Towards the face's outline (an ellipse in x, y) it
//   is blended into a surface 1 mm inside the body's front, so that it sinks through the
//   body's surface at a shallow angle; and it never lies deeper than about 0.6 mm inside the
//   body, so that beyond the outline it runs hidden just under it. So the face's edges never show
//   and the two surfaces meet without a gap.
// Sizes after adult anthropometry (Farkas 1994; head breadth ~150 mm, head length ~195 mm,
// vertex ~115 mm and menton ~120 mm from the eyes' level, nasal tip protrusion ~20 mm from the
// subnasale, alar width ~34 mm, mouth width ~50 mm). An appearance model, not a population
// model; the ears are left out.
#pragma once

#include <optional>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/model/face_geometry.hpp"

namespace eyeray::model {

struct HeadShapeParameters {
  double breadth_mm = 150.0;      ///< the cranium's greatest breadth (euryon to euryon)
  double length_mm = 195.0;       ///< the cranium's length, front to back
  double vertex_mm = 115.0;       ///< top of the head above the eyes' centres
  double chin_mm = 120.0;         ///< menton (the chin's lowest point) below the eyes' centres
  double nose_tip_mm = 40.0;      ///< pronasale (the nose's tip) in front of the eyes' centres
  double nose_length_mm = 42.0;   ///< pronasale below the eyes' centres
  double alar_width_mm = 34.0;    ///< the nose's width across the alae
  double mouth_width_mm = 50.0;   ///< corner to corner
  double neck_radius_mm = 55.0;
  double resolution_mm = 4.0;     ///< the body mesh's grid
};

class HeadShape {
 public:
  /// `eye_centres_head`: the eyes' rotation centres (head frame, mm); `eyeball_radius_mm`
  /// sizes the orbits.
  HeadShape(const HeadShapeParameters& params, std::vector<core::Vec3> eye_centres_head, double eyeball_radius_mm);
  const HeadShapeParameters& parameters() const { return params_; }

  /// Approximate signed distance (mm, negative inside) to the body; a lower bound good
  /// enough for sphere tracing, exact in sign.
  double body_signed_distance(const core::Vec3& p_head) const;
  /// The body's front: the largest z where the line through (x, y) along z meets the body;
  /// nullopt where it misses it.
  std::optional<double> body_front_z(double x_mm, double y_mm) const;
  /// The face's height field at (x, y), head frame: `periocular_z` is the periocular skin's
  /// face shape there (the brow, the nose bridge, the cheek and the temple around the eye on
  /// that side). nullopt where the body does not reach (there is no face there either).
  std::optional<double> face_z(double x_mm, double y_mm, double periocular_z) const;
  /// The height field's extent: |x| <= x_extent_mm, y in [y_min_mm, y_max_mm].
  static double x_extent_mm(const HeadShapeParameters& params) { return 0.45 * params.breadth_mm; }
  double x_extent_mm() const { return x_extent_mm(params_); }
  double y_min_mm() const { return -params_.chin_mm - 12.0; }
  double y_max_mm() const { return params_.vertex_mm - 20.0; }

  /// The body as a closed triangle mesh, placed in the world: p_world = origin + R p_head.
  TriangleMesh body_mesh(const core::Mat3& rotation_world_from_head, const core::Vec3& origin_world) const;

 private:
  /// The face's shape before it is set on the body.
  double face_features_z(double x_mm, double y_mm, double periocular_z) const;
  /// The weight of the face's own shape against the body's: 1 within 0.65 of the way to the
  /// face's outline (an ellipse), falling smoothly to 0 on it.
  double face_weight(double x_mm, double y_mm) const;
  double signed_distance(const core::Vec3& p_head, bool orbits) const;
  std::optional<double> front_z(double x_mm, double y_mm, bool orbits, double level) const;
  HeadShapeParameters params_;
  std::vector<core::Vec3> eyes_;
  double orbit_radius_mm_, orbit_fillet_mm_;
  core::Vec3 skull_centre_, skull_axes_, jaw_centre_, jaw_axes_, face_block_centre_, face_block_axes_, neck_top_;
  double neck_length_mm_;
};

}  // namespace eyeray::model
