// The sclera's subsurface scattering: the diffusion inversion of the defaults, the boundaries'
// crossings and the LEDs' manifold next-event estimation through the eyeball sphere (see
// subsurface.hpp for the model and its references).
#include "eyeray/render/subsurface.hpp"

#include <algorithm>
#include <cmath>

#include "eyeray/model/sphere_paths.hpp"
#include "eyeray/render/cornea_lighting.hpp"

namespace eyeray::render {

double internal_diffuse_reflectance(double medium_index, double coat_index) {
  return 1.0 - (1.0 - fresnel_hemispherical_average(coat_index)) / (medium_index * medium_index);
}

double diffusion_reflectance(double reduced_albedo, double internal_reflectance) {
  const double a = (1.0 + internal_reflectance) / (1.0 - internal_reflectance);
  const double s = std::sqrt(3.0 * (1.0 - reduced_albedo));
  return 0.5 * reduced_albedo * (1.0 + std::exp(-4.0 / 3.0 * a * s)) * std::exp(-s);
}

double reduced_albedo_for_reflectance(double target, double internal_reflectance) {
  // diffusion_reflectance rises monotonically from 0 (a' = 0) to 1 (a' = 1).
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (diffusion_reflectance(mid, internal_reflectance) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ScatteringMedium sclera_medium(const MaterialParameters& materials) {
  const ScleraScatteringParameters& p = materials.sclera_scattering;
  ScatteringMedium m;
  m.anisotropy = p.anisotropy;
  m.index = p.index;
  m.scattering_per_mm = p.reduced_scattering_per_mm / (1.0 - p.anisotropy);
  if (p.absorption_per_mm) {
    m.absorption_per_mm = *p.absorption_per_mm;
  } else {
    const double f_dr = internal_diffuse_reflectance(p.index, materials.tear_film_index);
    const double a = std::max(1e-9, reduced_albedo_for_reflectance(materials.sclera_albedo, f_dr));
    m.absorption_per_mm = p.reduced_scattering_per_mm * (1.0 / a - 1.0);
  }
  return m;
}

BoundaryCrossing SlabBoundary::crossing(const Vec3& p, const Vec3& w) const {
  if (w.z() > 0.0) return {std::max(0.0, -p.z()) / w.z(), true, Vec3::UnitZ()};
  if (w.z() < 0.0 && std::isfinite(thickness_mm)) return {std::max(0.0, p.z() + thickness_mm) / -w.z(), false, Vec3::Zero()};
  return {INFINITY, false, Vec3::Zero()};
}

namespace {

/// Distance along unit w from p to the near root of the sphere (centre, radius) when p lies
/// outside it (nullopt if missed or behind); 0 when p lies inside (absorbed at once).
std::optional<double> entry_distance(const Vec3& p, const Vec3& w, const Vec3& centre, double radius) {
  const Vec3 o = p - centre;
  const double c = o.squaredNorm() - radius * radius;
  if (c <= 0.0) return 0.0;
  const double b = w.dot(o);
  if (b >= 0.0) return std::nullopt;
  const double disc = b * b - c;
  if (disc <= 0.0) return std::nullopt;
  return c / (-b + std::sqrt(disc));  // = -b - sqrt(disc), without cancellation
}

}  // namespace

BoundaryCrossing ScleraShell::crossing(const Vec3& p, const Vec3& w) const {
  // The outer sphere's far root (p is inside it, up to rounding).
  const Vec3 o = p - centre;
  const double b = w.dot(o), c = o.squaredNorm() - radius_mm * radius_mm;
  const double q = std::sqrt(std::max(0.0, b * b - c));
  const double t_out = b > 0.0 ? std::max(0.0, -c) / (b + q) : q - b;
  BoundaryCrossing out{t_out, true, Vec3::Zero()};
  if (inner_radius_mm > 0.0)
    if (const auto t = entry_distance(p, w, centre, inner_radius_mm); t && *t < out.distance_mm) out = {*t, false, Vec3::Zero()};
  if (const auto t = entry_distance(p, w, cornea_centre, cornea_radius_mm); t && *t < out.distance_mm) out = {*t, false, Vec3::Zero()};
  if (out.surface) out.normal = (p + out.distance_mm * w - centre).normalized();
  return out;
}

double led_through_sclera(const ScleraShell& shell, const ScatteringMedium& m, double coat_index,
                          const model::Led& led, int led_index, const RayTracer& tracer, const Vec3& v,
                          const Vec3& w_in, const core::Vec2& u, const Instant* at) {
  const Vec3& k = shell.centre;
  const double r = shell.radius_mm;
  const Vec3 c = led.position_world();
  const double a = led.parameters().radius_mm;
  // p0: the surface point above v, from which the LED is sampled by its solid angle.
  const Vec3 p0 = k + r * (v - k).normalized();
  const auto led_point = sample_led_point(c, a, k, r, &p0, u);
  if (!led_point) return 0.0;
  const Vec3& y = led_point->point;
  const Vec3& n_y = led_point->normal;
  const double pdf = led_point->pdf_per_mm2;
  const model::SpherePath path = model::solve_refraction(y, v, k, r, m.index, std::nullopt, &p0);
  if (!path.found || !path.front_facing) return 0.0;
  const Vec3 p = path.point;
  // The sclera's surface exists only outside the corneal ball.
  if ((p - shell.cornea_centre).squaredNorm() <= shell.cornea_radius_mm * shell.cornea_radius_mm) return 0.0;
  const Vec3 to_p = p - v;
  const double d = to_p.norm();
  const Vec3 w = to_p / d;
  // The segment v -> p must stay in the medium: its first crossing is the surface (at p).
  if (!shell.crossing(v, w).surface) return 0.0;
  const Vec3 to_surface = p - y;
  const double cos_y = n_y.dot(to_surface.normalized());
  if (cos_y <= 0.0) return 0.0;
  const Vec3 out_dir = (y - p).normalized();
  const Vec3 normal_p = (p - k) / r;
  const double cos_out = out_dir.dot(normal_p);
  if (cos_out <= 0.0) return 0.0;
  const auto hit = tracer.intersect(p, out_dir, 1e-6, 1e30, at);
  if (!hit || hit->surface != Surface::led || hit->led_index != led_index) return 0.0;
  const double transmission = 1.0 - fresnel_dielectric(cos_out, 1.0, coat_index);
  const double jacobian = refraction_jacobian(v, p, y, k, r, m.index, c, a);
  return henyey_greenstein(w_in.dot(w), m.anisotropy) * std::exp(-m.extinction_per_mm() * d) * transmission *
         led_radiance(led, -out_dir) * jacobian / pdf;
}

}  // namespace eyeray::render
