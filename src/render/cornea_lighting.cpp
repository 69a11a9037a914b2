// Manifold next-event estimation through the cornea (see cornea_lighting.hpp).
//
// Etendue is conserved along the refracted path (n^2 dA cos dw), so the radiance inside the
// aqueous is n^2 T L_led, and the irradiance at x from a patch dA_y of the LED is
//   dE = n^2 T L_led(w_y) cos(theta_x) |d w_x / d A_y| dA_y,
// where |d w_x / d A_y| (sr per mm^2, the generalised geometry term) already contains the
// foreshortening of the patch; it is computed by ray differentials. With y drawn from the
// density pdf(y) per mm^2 of the LED's surface, the estimate is dE / dA_y / pdf(y).
#include "eyeray/render/cornea_lighting.hpp"

#include <cmath>

#include "eyeray/model/sphere_paths.hpp"
#include "eyeray/render/sampling.hpp"

namespace eyeray::render {

double led_radiance(const model::Led& led, const Vec3& direction) {
  const double a = led.parameters().radius_mm;
  return led.parameters().radiant_intensity_mw_sr * led.relative_intensity(direction) /
         (core::pi * a * a);
}

double refraction_jacobian(const Vec3& x, const Vec3& p, const Vec3& y, const Vec3& k, double r,
                           double n, const Vec3& c, double a) {
  const Vec3 w = (p - x).normalized();
  const double t = (p - x).norm();
  const Vec3 n_p = (p - k) / r;
  const double cos_w = w.dot(n_p);  // > 0: leaving the sphere
  const double eta = n;             // n_from / n_to
  const double cos_t = std::sqrt(std::max(0.0, 1.0 - eta * eta * (1.0 - cos_w * cos_w)));
  const double mu = cos_t - eta * cos_w;
  const Vec3 w_out = (eta * w + mu * n_p).normalized();
  const double s = (y - p).norm();
  const Vec3 n_y = (y - c) / a;
  Vec3 d1, d2;
  orthonormal_basis(w, d1, d2);
  Vec3 dy[2];
  for (int i = 0; i < 2; ++i) {
    const Vec3& dw = i == 0 ? d1 : d2;
    const double dt = -t * n_p.dot(dw) / cos_w;
    const Vec3 dp = t * dw + dt * w;
    const Vec3 dn = dp / r;
    const double dcos = dw.dot(n_p) + w.dot(dn);
    const double dmu = (eta * eta * cos_w / cos_t - eta) * dcos;
    const Vec3 dw_out = eta * dw + mu * dn + dmu * n_p;
    const Vec3 q = dp + s * dw_out;
    const double ds = -n_y.dot(q) / n_y.dot(w_out);
    dy[i] = q + ds * w_out;
  }
  return 1.0 / dy[0].cross(dy[1]).norm();
}


std::optional<LedPoint> sample_led_point(const Vec3& c, double a, const Vec3& k, double r, const Vec3* p0,
                                         const core::Vec2& u) {
  // A defensive mixture (Hesterberg 1995) of
  //  (1) with probability 1 - q: uniform in the solid angle of the LED seen from p0, and
  //      projected onto the sphere;
  //  (2) with probability q (1 without p0): uniform on the cap of the LED sphere that can face
  //      any point of the sphere (k, r), max over p of n_y . (p - y) > 0 <=> n_y . e >
  //      (a - r) / D (e: unit vector from c to k at distance D), which covers every LED point
  //      that can light a point inside through the sphere (points seen from the true
  //      refraction point but not from p0 too).
  constexpr double q = 0.01;
  const bool have_cone = p0 != nullptr;
  const Vec3 to_k = k - c;
  const double dist_k = to_k.norm();
  const double cos_cap = std::max(-1.0, (a - r) / dist_k);
  const double cap_pdf = 1.0 / (2.0 * core::pi * a * a * (1.0 - cos_cap));
  Vec3 n_y;
  if (!have_cone || u.x() < q) {
    const double ux = have_cone ? u.x() / q : u.x();
    const double z = 1.0 - ux * (1.0 - cos_cap), phi = 2.0 * core::pi * u.y();
    const double sz = std::sqrt(std::max(0.0, 1.0 - z * z));
    Vec3 e1, e2;
    const Vec3 e = to_k / dist_k;
    orthonormal_basis(e, e1, e2);
    n_y = (sz * std::cos(phi)) * e1 + (sz * std::sin(phi)) * e2 + z * e;
  } else {
    const SphereDirection dir = sample_sphere_solid_angle(*p0, c, a, {(u.x() - q) / (1.0 - q), u.y()});
    const auto t = core::first_sphere_hit(*p0, dir.direction, c, a);
    if (!t) return std::nullopt;  // grazing the silhouette, in rounding
    n_y = ((*p0 + *t * dir.direction) - c).normalized();
  }
  const Vec3 y = c + a * n_y;
  // The mixture's density at y (per mm^2 of the LED's surface).
  double pdf = have_cone ? q * cap_pdf : cap_pdf;
  if (have_cone) {
    const Vec3 to_p0 = *p0 - y;
    const double dist2 = to_p0.squaredNorm();
    const double cos_y0 = n_y.dot(to_p0) / std::sqrt(dist2);
    if (cos_y0 > 0.0) {
      const double sin_max = a / (c - *p0).norm();
      const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
      pdf += (1.0 - q) * uniform_cone_pdf(1.0, cos_max) * cos_y0 / dist2;
    }
  }
  return LedPoint{y, n_y, pdf};
}

double irradiance_through_cornea(const model::Eye& eye, const model::Led& led, int led_index,
                                 const RayTracer& tracer, const Vec3& x, const Vec3& n_x,
                                 const core::Vec2& u, double surface_index,
                                 CorneaSamplingPoint* sampling_point, const Instant* at,
                                 Vec3* arrival_direction) {
  const auto& g = eye.geometry();
  const double n = g.cornea_refractive_index, r = g.cornea_radius_mm;
  const Vec3 k = eye.cornea_centre_world();
  const model::SphereCap cap{eye.optical_axis_world(),
                             (g.limbus_plane_z_mm() - g.cornea_centre_offset_mm) / r};
  const Vec3 c = led.position_world();
  const double a = led.parameters().radius_mm;
  auto solve = [&](const Vec3& led_point, const Vec3* start = nullptr) {
    return model::solve_refraction(led_point, x, k, r, n, cap, start);
  };
  auto connects = [](const model::SpherePath& path) {
    return path.found && path.front_facing && path.in_cap;
  };

  // The LED point y: sample_led_point's defensive mixture, its cone from p0, the refraction
  // point of the LED's centre, so that the density follows the LED's projected area as the
  // cornea sees it (nearly constant weights: this is what keeps the iris free of noise).
  // p0: given by the caller (from a nearby shading point), or solved here; any point on the
  // cornea keeps the mixture unbiased, a near one keeps its variance low.
  if (!sampling_point || !sampling_point->known) {
    const model::SpherePath centre_path = solve(c);
    CorneaSamplingPoint solved{true, connects(centre_path), centre_path.point};
    // Shared only when the centre connects: otherwise the next shading point solves again
    // rather than inherit the (noisier) cap-only sampling.
    if (sampling_point && solved.connects) *sampling_point = solved;
    return irradiance_through_cornea(eye, led, led_index, tracer, x, n_x, u, surface_index, &solved, at, arrival_direction);
  }
  const bool have_cone = sampling_point->connects;
  const Vec3 p0 = sampling_point->point;

  const auto led_point = sample_led_point(c, a, k, r, have_cone ? &p0 : nullptr, u);
  if (!led_point) return 0.0;  // grazing the silhouette, in rounding
  const Vec3& y = led_point->point;
  const Vec3& n_y = led_point->normal;
  const double pdf = led_point->pdf_per_mm2;

  // From the centre's refraction point, within ~a |p - x| / |y - p| of the root.
  const model::SpherePath path = solve(y, have_cone ? &p0 : nullptr);
  if (!connects(path)) return 0.0;
  const Vec3 p = path.point;
  const Vec3 w_x = (p - x).normalized();
  const double cos_x = n_x.dot(w_x);
  const Vec3 to_cornea = p - y;
  const double cos_y = n_y.dot(to_cornea.normalized());
  if (cos_x <= 0.0 || cos_y <= 0.0) return 0.0;  // behind the surface, or the LED's far side

  // Occlusion between the cornea and the LED, where the LED must be the first thing met.
  // Inside the eye nothing can block the segment x -> p: x lies in the iris plane inside both
  // the corneal and the eyeball sphere, p on the corneal cap in front of that plane, so the
  // segment stays inside both (convex) balls, where no surface of the eye lies, and leaves
  // the iris plane at once.
  const Vec3 out_dir = (y - p).normalized();
  const auto hit = tracer.intersect(p, out_dir, 1e-6, 1e30, at);
  if (!hit || hit->surface != Surface::led || hit->led_index != led_index) return 0.0;

  // Fresnel transmission where the light enters the cornea, at the outside angle.
  const Vec3 normal_p = (p - k) / r;
  // The light travels y -> p, arriving against the outward normal: cos_i = out_dir . normal.
  const double cos_i = out_dir.dot(normal_p);
  if (cos_i <= 0.0) return 0.0;
  const double transmission = 1.0 - fresnel_dielectric(cos_i, 1.0, surface_index);

  const double jacobian = refraction_jacobian(x, p, y, k, r, n, c, a);
  const double radiance_inside = n * n * transmission * led_radiance(led, to_cornea.normalized());
  if (arrival_direction) *arrival_direction = w_x;
  return radiance_inside * cos_x * jacobian / pdf;
}

}  // namespace eyeray::render
