// The parametric eye (see eye.hpp): derived geometry, Fick rotation, kappa, and fixation of
// a target by the visual or optical axis.
#include "eyeray/model/eye.hpp"

#include <Eigen/LU>
#include <cmath>
#include <cstdio>

#include "eyeray/core/errors.hpp"

namespace eyeray::model {

using core::deg_to_rad;
using core::rad_to_deg;

double EyeGeometry::limbus_plane_z_mm() const {
  // Intersection of |p| = R and |p - d e_z| = r:  z = (R^2 - r^2 + d^2) / (2 d).
  const double big_r = eyeball_radius_mm, r = cornea_radius_mm, d = cornea_centre_offset_mm;
  return (big_r * big_r - r * r + d * d) / (2.0 * d);
}

double EyeGeometry::limbus_radius_mm() const {
  const double z = limbus_plane_z_mm();
  const double rho2 = eyeball_radius_mm * eyeball_radius_mm - z * z;
  return rho2 > 0.0 ? std::sqrt(rho2) : 0.0;
}

EyeGeometry legrand_geometry() { return EyeGeometry{}; }

EyeGeometry boehme2008_geometry() {
  EyeGeometry g;
  g.cornea_radius_mm = 7.98;
  g.cornea_centre_offset_mm = 4.35;
  g.iris_depth_mm = 3.54;
  // et_simul has no sclera: its cornea is a sphere cut off at the pupil plane. The eyeball
  // radius is chosen so that the limbus lies in that plane: R^2 = rho^2 + z^2 with
  // z = apex - 3.54 mm and rho^2 = r^2 - (z - d)^2 (R = 11.0105 mm, limbus radius 6.63 mm).
  const double z = g.cornea_centre_offset_mm + g.cornea_radius_mm - g.iris_depth_mm;
  const double dz = z - g.cornea_centre_offset_mm;
  g.eyeball_radius_mm = std::sqrt(g.cornea_radius_mm * g.cornea_radius_mm - dz * dz + z * z);
  g.iris_radius_mm = 6.0;
  g.pupil_radius_mm = 3.0;
  g.cornea_refractive_index = 1.376;
  return g;
}

Mat3 fick_rotation(double horizontal_rad, double vertical_rad, double torsion_rad) {
  return core::rotation_y(horizontal_rad) * core::rotation_x(-vertical_rad) *
         core::rotation_z(torsion_rad);
}

Vec3 visual_axis_in_eye_frame(EyeSide side, double kappa_horizontal_deg,
                              double kappa_vertical_deg) {
  const double nasal_sign = (side == EyeSide::right) ? 1.0 : -1.0;
  const double h = deg_to_rad(kappa_horizontal_deg) * nasal_sign;
  const double v = deg_to_rad(kappa_vertical_deg);
  // Same angle convention as Fick: the direction fick_rotation(h, v, 0) * e_z.
  return {std::sin(h) * std::cos(v), std::sin(v), std::cos(h) * std::cos(v)};
}

namespace {

/// Fick (horizontal, vertical) angles of a direction: d = (sin h cos v, sin v, cos h cos v).
Eigen::Vector2d direction_angles(const Vec3& d) {
  const Vec3 u = d.normalized();
  return {std::atan2(u.x(), u.z()), std::asin(std::clamp(u.y(), -1.0, 1.0))};
}

}  // namespace

Eye Eye::build(const EyeParameters& params) {
  Eye eye;
  eye.params_ = params;
  eye.visual_axis_eye_ =
      visual_axis_in_eye_frame(params.side, params.kappa_horizontal_deg, params.kappa_vertical_deg);
  const double torsion = deg_to_rad(params.gaze.torsion_deg);
  double h = deg_to_rad(params.gaze.horizontal_deg);
  double v = deg_to_rad(params.gaze.vertical_deg);

  const Mat3& head = params.rotation_world_from_head;
  if (params.gaze.kind == GazeParameters::Kind::target) {
    // Solved in the head frame (about the rotation centre), where the Fick angles live.
    const Vec3 target = params.position_mm + head.transpose() * (params.gaze.target_mm - params.position_mm);
    if (params.gaze.aim_axis == GazeAxis::optical) {
      // The optical axis passes through the rotation centre: closed form.
      const Eigen::Vector2d a = direction_angles(target - params.position_mm);
      h = a.x();
      v = a.y();
    } else {
      // The visual axis leaves the corneal centre of curvature (Guestrin & Eizenman 2006),
      // which moves with the rotation: Newton on the 2-D angle residual
      // r(h, v) = angles(R(h, v, t) * visual_axis) - angles(target - cornea_centre(h, v)).
      const Vec3 c_eye(0.0, 0.0, params.geometry.cornea_centre_offset_mm);
      auto residual = [&](double hh, double vv) {
        const Mat3 r = fick_rotation(hh, vv, torsion);
        const Vec3 centre = r * c_eye + params.position_mm;
        Eigen::Vector2d res = direction_angles(r * eye.visual_axis_eye_) -
                              direction_angles(target - centre);
        res.x() = std::remainder(res.x(), 2.0 * core::pi);
        return res;
      };
      const Eigen::Vector2d start = direction_angles(target - params.position_mm);
      h = start.x();
      v = start.y();
      bool converged = false;
      for (int iteration = 0; iteration < 60 && !converged; ++iteration) {
        const Eigen::Vector2d r0 = residual(h, v);
        if (r0.norm() < 1e-14) {
          converged = true;
          break;
        }
        constexpr double step = 1e-7;
        Eigen::Matrix2d jac;
        jac.col(0) = (residual(h + step, v) - residual(h - step, v)) / (2.0 * step);
        jac.col(1) = (residual(h, v + step) - residual(h, v - step)) / (2.0 * step);
        const Eigen::Vector2d delta = jac.fullPivLu().solve(r0);
        if (!delta.allFinite()) break;
        h -= delta.x();
        v -= delta.y();
        if (delta.norm() < 1e-15) converged = residual(h, v).norm() < 1e-10;
      }
      if (!converged && residual(h, v).norm() > 1e-10) {
        throw core::GeometryError("no eye rotation puts the visual axis through the target");
      }
    }
    // Fick angles beyond +-90 degrees would turn the eye backwards in its orbit.
    if (!(std::abs(h) < 0.5 * core::pi) || !(std::abs(v) < 0.5 * core::pi - 1e-9)) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "fixating it needs Fick angles (%.1f, %.1f) deg, beyond (-90, 90): the "
                    "target must lie in front of the eye",
                    rad_to_deg(h), rad_to_deg(v));
      throw core::GeometryError(text);
    }
  }
  eye.horizontal_deg_ = rad_to_deg(h);
  eye.vertical_deg_ = rad_to_deg(v);
  eye.torsion_deg_ = params.gaze.torsion_deg;
  eye.rotation_world_from_eye_ = head * fick_rotation(h, v, torsion);
  return eye;
}

}  // namespace eyeray::model
