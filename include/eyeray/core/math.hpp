// Basic math types and small geometric helpers shared by every module (Eigen 3 based).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

namespace eyeray::core {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;

constexpr double pi = std::numbers::pi;

constexpr double deg_to_rad(double deg) { return deg * (pi / 180.0); }

/// Hermite smoothstep: 0 below edge0, 1 beyond edge1 (either order), 3t^2 - 2t^3 between.
inline double smoothstep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}
constexpr double rad_to_deg(double rad) { return rad * (180.0 / pi); }

/// Rotation about the x, y or z axis by `angle_rad`, right-handed.
Mat3 rotation_x(double angle_rad);
Mat3 rotation_y(double angle_rad);
Mat3 rotation_z(double angle_rad);

/// Distance along the ray `origin + s * dir_unit` (s > s_min) to the first intersection with
/// the sphere (centre, radius), or nullopt when the ray misses it. `dir_unit` must be unit.
std::optional<double> first_sphere_hit(const Vec3& origin, const Vec3& dir_unit,
                                       const Vec3& centre, double radius, double s_min = 0.0);

/// True when the segment from `a` to `b` passes through the open interior of the sphere,
/// ignoring a neighbourhood of `tolerance_mm` at either end (end points on the surface are
/// allowed).
bool segment_enters_sphere(const Vec3& a, const Vec3& b, const Vec3& centre, double radius,
                           double tolerance_mm = 1e-7);

/// Distance t along origin + t dir (dir need not be unit; t in units of |dir|) to where the
/// line meets the triangle (a, b, c), edges included, of either orientation; nullopt when it
/// misses or runs parallel to its plane (Moller & Trumbore, "Fast, minimum storage
/// ray-triangle intersection", JGT 2(1), 1997). t may be negative: callers pick the range.
std::optional<double> line_triangle_hit(const Vec3& origin, const Vec3& dir, const Vec3& a,
                                        const Vec3& b, const Vec3& c);

}  // namespace eyeray::core
