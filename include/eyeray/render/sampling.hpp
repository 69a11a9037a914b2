// Sampling routines of the renderer, each with its density, from two uniform numbers in
// [0, 1)^2 (Pharr, Jakob & Humphreys, "Physically Based Rendering", 4th ed., ch. A.5):
// the thin lens (concentric disc, Shirley & Chiu 1997), diffuse reflection (cosine-weighted
// hemisphere), an emitting sphere by the solid angle it subtends (uniform cone), an LED's
// cos^m emission lobe, and the Henyey-Greenstein phase function of a scattering medium
// (Henyey & Greenstein, "Diffuse radiation in the galaxy", ApJ 93, 1941; inverted as in Pharr
// et al. 4th ed., sec. 11.3.1). Local frames have +z along the axis of symmetry.
#pragma once

#include "eyeray/core/math.hpp"

namespace eyeray::render {

using core::Vec2;
using core::Vec3;

/// Uniform on the unit disc, area-preserving (concentric mapping).
Vec2 sample_concentric_disc(const Vec2& u);

/// Cosine-weighted direction on the +z hemisphere; pdf = cos(theta) / pi per steradian.
Vec3 sample_cosine_hemisphere(const Vec2& u);
inline double cosine_hemisphere_pdf(double cos_theta) {
  return cos_theta > 0.0 ? cos_theta / core::pi : 0.0;
}

/// Uniform direction in the cone around +z with cos(theta) >= cos_max; pdf = 1 / (2 pi (1 -
/// cos_max)) per steradian inside, 0 outside.
Vec3 sample_uniform_cone(const Vec2& u, double cos_max);
inline double uniform_cone_pdf(double cos_theta, double cos_max) {
  return cos_theta >= cos_max ? 1.0 / (2.0 * core::pi * (1.0 - cos_max)) : 0.0;
}

/// Direction of the lobe cos^m(theta) around +z (an LED's emission profile, led.hpp);
/// pdf = (m + 1) / (2 pi) cos^m(theta) per steradian on the +z hemisphere.
Vec3 sample_power_cosine(const Vec2& u, double exponent);
inline double power_cosine_pdf(double cos_theta, double exponent) {
  return cos_theta > 0.0 ? (exponent + 1.0) / (2.0 * core::pi) * std::pow(cos_theta, exponent) : 0.0;
}

/// The Henyey-Greenstein phase function (per steradian) of the cosine between the direction
/// of propagation before and after scattering, anisotropy g in (-1, 1): (1 - g^2) / (4 pi
/// (1 + g^2 - 2 g cos)^1.5); g = 0 is isotropic, g > 0 forward scattering.
double henyey_greenstein(double cos_theta, double g);
/// A direction scattered from propagation along +z, drawn with density henyey_greenstein
/// (exactly: the inverse of its cumulative distribution in cos theta, uniform azimuth).
Vec3 sample_henyey_greenstein(const Vec2& u, double g);

/// A direction from `from` towards the sphere (centre, radius), uniform in the solid angle
/// the sphere subtends there (the cone of its silhouette), as a world-frame unit vector; the
/// pdf is uniform_cone_pdf with cos_max = sqrt(1 - (r / d)^2). `from` must be outside.
struct SphereDirection {
  Vec3 direction;
  double pdf;  ///< per steradian
};
SphereDirection sample_sphere_solid_angle(const Vec3& from, const Vec3& centre, double radius,
                                          const Vec2& u);

/// An orthonormal frame (t, b, n) around the unit vector n (Duff et al. 2017).
void orthonormal_basis(const Vec3& n, Vec3& t, Vec3& b);

}  // namespace eyeray::render
