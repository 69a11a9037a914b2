// Sampling routines (see sampling.hpp for the references and densities).
#include "eyeray/render/sampling.hpp"

#include <algorithm>
#include <cmath>

namespace eyeray::render {

namespace {

/// sin and cos of x in [-pi/4, pi/4] by their Taylor series to x^13 and x^14: the remainders
/// are below the first omitted terms, (pi/4)^15 / 15! = 2.3e-14 and (pi/4)^16 / 16! = 1e-15
/// (cheaper than libm's sincos on the renderer's hottest path, the lens sample of every
/// camera sample).
void sin_cos_quarter(double x, double& s, double& c) {
  const double x2 = x * x;
  s = x * (1.0 + x2 * (-1.0 / 6 + x2 * (1.0 / 120 + x2 * (-1.0 / 5040 + x2 * (1.0 / 362880 +
          x2 * (-1.0 / 39916800 + x2 * (1.0 / 6227020800.0)))))));
  c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24 + x2 * (-1.0 / 720 + x2 * (1.0 / 40320 + x2 * (-1.0 / 3628800 +
          x2 * (1.0 / 479001600.0 + x2 * (-1.0 / 87178291200.0)))))));
}

}  // namespace

Vec2 sample_concentric_disc(const Vec2& u) {
  const double a = 2.0 * u.x() - 1.0, b = 2.0 * u.y() - 1.0;
  if (a == 0.0 && b == 0.0) return Vec2::Zero();
  double s, c;
  if (std::abs(a) > std::abs(b)) {
    // phi = (pi / 4) (b / a), radius a.
    sin_cos_quarter((core::pi / 4.0) * (b / a), s, c);
    return {a * c, a * s};
  }
  // phi = pi / 2 - (pi / 4) (a / b), radius b: cos phi = sin x, sin phi = cos x.
  sin_cos_quarter((core::pi / 4.0) * (a / b), s, c);
  return {b * s, b * c};
}

Vec3 sample_cosine_hemisphere(const Vec2& u) {
  // Malley's method: project the uniform disc up onto the hemisphere.
  const Vec2 d = sample_concentric_disc(u);
  const double z = std::sqrt(std::max(0.0, 1.0 - d.squaredNorm()));
  return {d.x(), d.y(), z};
}

Vec3 sample_uniform_cone(const Vec2& u, double cos_max) {
  const double cos_theta = 1.0 - u.x() * (1.0 - cos_max);
  const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  const double phi = 2.0 * core::pi * u.y();
  return {sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
}

Vec3 sample_power_cosine(const Vec2& u, double exponent) {
  // CDF of cos(theta) under (m + 1) cos^m: P(cos <= c) = 1 - c^(m+1), inverted.
  const double cos_theta = std::pow(1.0 - u.x(), 1.0 / (exponent + 1.0));
  const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  const double phi = 2.0 * core::pi * u.y();
  return {sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
}

double henyey_greenstein(double cos_theta, double g) {
  const double denom = 1.0 + g * g - 2.0 * g * cos_theta;
  return (1.0 - g * g) / (4.0 * core::pi * denom * std::sqrt(denom));
}

Vec3 sample_henyey_greenstein(const Vec2& u, double g) {
  // P(cos <= c) = (1 - g^2) / (2 g) (1 / sqrt(1 + g^2 - 2 g c) - 1 / (1 + g)), inverted:
  //   c = (1 + g^2 - ((1 - g^2) / (1 + g - 2 g xi))^2) / (2 g),  xi uniform;
  // for |g| < 1e-9 the isotropic c = 1 - 2 xi (the formula divides by g; the densities
  // differ there by less than 3 |g| relative).
  double cos_theta;
  if (std::abs(g) < 1e-9) {
    cos_theta = 1.0 - 2.0 * u.x();
  } else {
    const double s = (1.0 - g * g) / (1.0 + g - 2.0 * g * u.x());
    cos_theta = (1.0 + g * g - s * s) / (2.0 * g);
  }
  cos_theta = std::clamp(cos_theta, -1.0, 1.0);
  const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  const double phi = 2.0 * core::pi * u.y();
  return {sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
}

void orthonormal_basis(const Vec3& n, Vec3& t, Vec3& b) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double c = n.x() * n.y() * a;
  t = Vec3(1.0 + sign * n.x() * n.x() * a, sign * c, -sign * n.x());
  b = Vec3(c, sign + n.y() * n.y() * a, -n.y());
}

SphereDirection sample_sphere_solid_angle(const Vec3& from, const Vec3& centre, double radius,
                                          const Vec2& u) {
  const Vec3 axis_vec = centre - from;
  const double dist = axis_vec.norm();
  const Vec3 axis = axis_vec / dist;
  const double sin_max = radius / dist;
  const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
  const Vec3 local = sample_uniform_cone(u, cos_max);
  Vec3 t, b;
  orthonormal_basis(axis, t, b);
  return {(local.x() * t + local.y() * b + local.z() * axis).normalized(),
          uniform_cone_pdf(local.z(), cos_max)};
}

}  // namespace eyeray::render
