// Light reaching the inside of the eye through the cornea: manifold next-event estimation
// (Hanika, Droske & Fascione, "Manifold Next Event Estimation", EGSR 2015; Zeltner, Georgiev
// & Jakob, "Specular Manifold Sampling", SIGGRAPH 2020) for the single spherical interface.
// Ordinary shadow rays cannot reach an LED from the iris, since the connecting path must
// refract at the cornea; here the refraction point is solved exactly (model/sphere_paths)
// and the generalised geometry term is the Jacobian of the map from LED surface points to
// directions at the shading point, by ray differentials through the refraction.
#pragma once

#include <optional>

#include "eyeray/core/math.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/render/ray_tracer.hpp"

namespace eyeray::render {

/// Radiance (mW / (sr mm^2)) of an LED's emitting sphere towards `direction` (unit, away
/// from the LED): I(direction) / (pi a^2), so that the sphere's radiant intensity in any
/// direction is the profile's.
double led_radiance(const model::Led& led, const Vec3& direction);

/// Jacobian |d w_x / d A_y| (sr per mm^2) of the refracted path x -> p -> y by ray
/// differentials (Igehy, "Tracing ray differentials", SIGGRAPH 1999): x inside the sphere
/// (centre k, radius r) of index n, p the refraction point on it, y on the LED sphere (centre
/// c, radius a). Two orthonormal perturbations dw of the direction at x are carried to p,
/// through Snell's law (n -> 1) and on to the LED sphere; the solid angle they span (1 sr per
/// unit) over the area they span on the LED is the Jacobian, exact to first order (it holds
/// the LED patch's foreshortening).
double refraction_jacobian(const Vec3& x, const Vec3& p, const Vec3& y, const Vec3& k, double r, double n,
                           const Vec3& c, double a);

/// A point y = c + a n_y of an LED's sphere (centre c, radius a) from which light can reach
/// a point inside the sphere (k, r) through it, drawn from u by a defensive mixture: with
/// probability 0.99 uniformly in the LED's solid angle seen from `p0` (a point of the sphere
/// near the expected refraction point), with 0.01 (1 without p0) uniformly on the LED's cap
/// that can face any point of the sphere (k, r). `pdf_per_mm2`: the mixture's density at y.
/// nullopt for a cone sample that grazes the silhouette in rounding.
struct LedPoint {
  Vec3 point, normal;
  double pdf_per_mm2;
};
std::optional<LedPoint> sample_led_point(const Vec3& c, double a, const Vec3& k, double r, const Vec3* p0,
                                         const core::Vec2& u);

/// One-sample estimate of the irradiance (mW / mm^2) at a point x inside the anterior
/// chamber, on a surface with unit normal n_x, from `led`, through the cornea (inside the
/// limbus). The LED point is sampled from u in [0, 1)^2 by its solid angle seen from the
/// refraction point of the LED's centre, mixed defensively with a uniform density on all of
/// the sphere that can face the cornea (so the estimate is unbiased); the connection from the cornea to the LED is tested
/// for occlusion with `tracer`. The refraction follows the eye's geometric index; the
/// transmission is 1 - F at the outside angle with the surface (tear-film) index.
///
/// `sampling_point` (optional, in/out) is the corneal point p0 from which the LED is sampled by
/// its solid angle: when unknown it is solved (the refraction point of the LED's centre for
/// x) and stored, so that shading points close to x (the samples of one pixel) can reuse it;
/// any p0 gives an unbiased estimate, a near one a low variance. `at`: the moment, in a scene in
/// motion (the tracer's occlusion query is traced at it; `eye` must be the eye at it).
/// `arrival_direction` (optional, out): where the estimate is not 0, the unit world direction
/// from x towards the refraction point (along which the light arrives at x).
struct CorneaSamplingPoint {
  bool known = false;
  bool connects = false;  ///< the LED's centre connects to x through the cornea at `point`
  Vec3 point = Vec3::Zero();
};
double irradiance_through_cornea(const model::Eye& eye, const model::Led& led, int led_index,
                                 const RayTracer& tracer, const Vec3& x, const Vec3& n_x,
                                 const core::Vec2& u, double surface_index,
                                 CorneaSamplingPoint* sampling_point = nullptr, const Instant* at = nullptr,
                                 Vec3* arrival_direction = nullptr);

}  // namespace eyeray::render
