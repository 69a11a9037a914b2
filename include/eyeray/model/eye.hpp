// The parametric eye: spherical eyeball (sclera), spherical cornea, flat iris annulus and
// pupil, a single refracting corneal surface; its orientation (Fick angles or a fixation
// target) and kappa. Pure geometry, shared by the renderer and the ground truth.
//
// Eye frame: origin at the centre of rotation (= eyeball sphere centre), +z along the
// optical axis out of the cornea, +y up, +x = y cross z. At Fick angles (0, 0, 0) the eye
// frame is parallel to the head frame (the world frame unless the head is turned). Defaults after Le Grand's theoretical eye
// (Le Grand & El Hage, "Physiological Optics", 1980); preset `boehme2008` after Böhme et al.,
// "A software framework for simulating eye trackers", ETRA 2008 (et_simul).
#pragma once

#include <string>

#include "eyeray/core/math.hpp"

namespace eyeray::model {

using core::Mat3;
using core::Vec3;

enum class EyeSide { right, left };
enum class GazeAxis { visual, optical };

/// Sizes and optics of the eye, all in the eye frame, millimetres.
struct EyeGeometry {
  double eyeball_radius_mm = 12.0;         ///< sclera sphere, centred on the rotation centre
  double cornea_radius_mm = 7.8;           ///< anterior corneal surface
  double cornea_centre_offset_mm = 5.6;    ///< corneal centre of curvature, +z of the rotation centre
  double iris_depth_mm = 3.6;              ///< iris/pupil plane, behind the corneal apex
  double iris_radius_mm = 6.0;
  double pupil_radius_mm = 2.0;
  double cornea_refractive_index = 1.3375; ///< single-surface (keratometric) index

  // Derived quantities (eye frame, mm).
  double apex_z_mm() const { return cornea_centre_offset_mm + cornea_radius_mm; }
  double iris_plane_z_mm() const { return apex_z_mm() - iris_depth_mm; }
  /// Plane of the circle where the corneal sphere meets the eyeball sphere.
  double limbus_plane_z_mm() const;
  double limbus_radius_mm() const;
};

EyeGeometry legrand_geometry();
/// et_simul's eye. et_simul has no sclera (its cornea ends at the pupil plane); the eyeball
/// radius, 11.0105 mm, is chosen so that the limbus lies in the pupil plane, 3.54 mm behind
/// the apex (limbus radius 6.63 mm, around the 6 mm iris).
EyeGeometry boehme2008_geometry();

/// How the eye is turned: Fick angles of the optical axis, or a fixation target.
struct GazeParameters {
  enum class Kind { fick, target };
  Kind kind = Kind::fick;
  double horizontal_deg = 0.0;  ///< Fick: + turns the optical axis towards world +x
  double vertical_deg = 0.0;    ///< Fick: + turns it up (+y)
  double torsion_deg = 0.0;     ///< right-handed about the optical axis (also with a target)
  Vec3 target_mm = Vec3::Zero();
  GazeAxis aim_axis = GazeAxis::visual;  ///< which axis passes through the target
};

struct EyeParameters {
  EyeGeometry geometry;
  EyeSide side = EyeSide::right;
  Vec3 position_mm = Vec3::Zero();     ///< rotation centre in the world
  double kappa_horizontal_deg = 5.0;   ///< visual axis nasal (+) of the optical axis
  double kappa_vertical_deg = 1.5;     ///< visual axis above (+) the optical axis
  GazeParameters gaze;
  /// The head's orientation in the world. The Fick angles, the primary position (Fick 0, 0,
  /// 0: the eye frame parallel to the head frame) and the orbit frame of the face are
  /// relative to it; identity: the head frame is the world frame.
  Mat3 rotation_world_from_head = Mat3::Identity();
};

/// Fick rotation (horizontal about the head's vertical axis, then vertical about the turned
/// horizontal axis, then torsion about the line of sight): R = Ry(h) Rx(-v) Rz(t).
Mat3 fick_rotation(double horizontal_rad, double vertical_rad, double torsion_rad);

/// Direction of the visual axis in the eye frame for the given kappa; nasal is +x for a
/// right eye and -x for a left eye (mirrored).
Vec3 visual_axis_in_eye_frame(EyeSide side, double kappa_horizontal_deg,
                              double kappa_vertical_deg);

/// An eye placed and turned in the world. Build with `Eye::build`.
class Eye {
 public:
  /// Resolves the orientation (solving for the Fick angles when a target is given).
  /// Throws core::GeometryError when the target cannot be fixated.
  static Eye build(const EyeParameters& params);

  const EyeParameters& parameters() const { return params_; }
  const EyeGeometry& geometry() const { return params_.geometry; }

  double horizontal_deg() const { return horizontal_deg_; }
  double vertical_deg() const { return vertical_deg_; }
  double torsion_deg() const { return torsion_deg_; }
  const Mat3& rotation_world_from_eye() const { return rotation_world_from_eye_; }
  const Mat3& rotation_world_from_head() const { return params_.rotation_world_from_head; }

  Vec3 to_world(const Vec3& p_eye) const {
    return rotation_world_from_eye_ * p_eye + params_.position_mm;
  }
  Vec3 direction_to_world(const Vec3& d_eye) const { return rotation_world_from_eye_ * d_eye; }
  Vec3 to_eye(const Vec3& p_world) const {
    return rotation_world_from_eye_.transpose() * (p_world - params_.position_mm);
  }

  Vec3 eyeball_centre_world() const { return params_.position_mm; }
  Vec3 cornea_centre_eye() const { return {0.0, 0.0, geometry().cornea_centre_offset_mm}; }
  Vec3 cornea_centre_world() const { return to_world(cornea_centre_eye()); }
  Vec3 apex_world() const { return to_world({0.0, 0.0, geometry().apex_z_mm()}); }
  Vec3 pupil_centre_eye() const { return {0.0, 0.0, geometry().iris_plane_z_mm()}; }
  Vec3 pupil_centre_world() const { return to_world(pupil_centre_eye()); }
  Vec3 limbus_centre_world() const { return to_world({0.0, 0.0, geometry().limbus_plane_z_mm()}); }
  Vec3 optical_axis_world() const { return rotation_world_from_eye_.col(2); }
  Vec3 visual_axis_eye() const { return visual_axis_eye_; }
  Vec3 visual_axis_world() const { return rotation_world_from_eye_ * visual_axis_eye_; }

  /// A point on the circle of radius `radius_mm` in the plane z = `plane_z_mm` (eye frame),
  /// at `angle_rad` from the eye frame's +x towards +y.
  Vec3 circle_point_eye(double radius_mm, double plane_z_mm, double angle_rad) const {
    return {radius_mm * std::cos(angle_rad), radius_mm * std::sin(angle_rad), plane_z_mm};
  }

 private:
  EyeParameters params_;
  double horizontal_deg_ = 0.0, vertical_deg_ = 0.0, torsion_deg_ = 0.0;
  Mat3 rotation_world_from_eye_ = Mat3::Identity();
  Vec3 visual_axis_eye_ = Vec3::UnitZ();
};

}  // namespace eyeray::model
