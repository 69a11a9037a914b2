// The pupil as the eye's optics and fundus (render/fundus.hpp, docs/rendering.md "The
// pupil") against independent computations: the overlap of two spherical caps against a
// quadrature over one cap; the entrance pupil's magnification against exact rays refracted
// by the corneal sphere; the rendered pupil in a uniform environment against the closed form
// rho_f (r_ent / f)^2 T_out T_in L_env; a coaxial LED's bright pupil against the LED's
// radiance times the share of the blur cone it covers, and the dark pupil when it moves
// out of the cone; the scene keys' refusals.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <iostream>

#include "eyeray/render/camera_rays.hpp"
#include "eyeray/render/fundus.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
using eyeray::test_support::make_scene;
using eyeray::test_support::refusal_messages;
constexpr double pi = 3.14159265358979323846;

// The overlap of caps (a around axis A, b around axis B, c apart) as a quadrature over cap b
// in polar coordinates about B: a ring at polar angle t lies in cap a over the azimuths where
// cos t cos c + sin t sin c cos phi >= cos a.
double overlap_by_quadrature(double a, double b, double c, int n = 400000) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double t = (i + 0.5) * b / n;
    double width;
    if (c == 0.0 || t == 0.0) {
      width = t <= a ? 2.0 * pi : 0.0;
    } else {
      const double x = (std::cos(a) - std::cos(t) * std::cos(c)) / (std::sin(t) * std::sin(c));
      width = x <= -1.0 ? 2.0 * pi : x >= 1.0 ? 0.0 : 2.0 * std::acos(x);
    }
    sum += width * std::sin(t);
  }
  return sum * b / n;
}

TEST(Fundus, CapOverlapMatchesAQuadrature) {
  double worst = 0.0;
  struct Case { double a, b, c; };
  for (const Case& k : {Case{0.5, 0.3, 0.4}, Case{0.3, 0.5, 0.6}, Case{0.035, 0.0017, 0.036},
                        Case{0.035, 0.0017, 0.0345}, Case{0.035, 0.0017, 0.01}, Case{1.2, 0.9, 1.5},
                        Case{0.2, 0.2, 0.1}, Case{0.05, 0.02, 0.08}, Case{0.4, 0.1, 0.0}}) {
    const double got = render::cap_overlap_solid_angle(k.a, k.b, k.c);
    const double want = overlap_by_quadrature(k.a, k.b, k.c);
    EXPECT_NEAR(got, want, 2e-6 * render::cap_solid_angle(std::min(k.a, k.b)) + 1e-15)
        << k.a << " " << k.b << " " << k.c;
    // Symmetric in the two caps (to the formula's cancellation for small caps, ~1e-11).
    EXPECT_NEAR(got, render::cap_overlap_solid_angle(k.b, k.a, k.c), 1e-9 * (got + 1e-12));
    worst = std::max(worst, std::abs(got - want) / render::cap_solid_angle(std::min(k.a, k.b)));
  }
  std::cout << "worst difference from the quadrature: " << worst << " of the smaller cap\n";
  EXPECT_NEAR(render::cap_solid_angle(0.3), 2.0 * pi * (1.0 - std::cos(0.3)), 1e-15);
}

// Snell's law at a sphere (unit vectors; n faces the incoming ray); nullopt for TIR.
std::optional<Vec3> snell(const Vec3& d, const Vec3& n, double eta) {
  const double c = -d.dot(n), k = 1.0 - eta * eta * (1.0 - c * c);
  if (k < 0.0) return std::nullopt;
  return (eta * d + (eta * c - std::sqrt(k)) * n).normalized();
}

// The entrance pupil's radius by exact rays: two rays from a pupil edge point at height h
// (eye frame, the apex on +z) refracted out of the corneal sphere, their outside extensions
// met; the image's height / h as h -> 0 is the magnification.
double magnification_by_rays(const eyeray::model::EyeGeometry& g) {
  const double h = 1e-3;
  const Vec3 centre(0, 0, g.cornea_centre_offset_mm);
  const Vec3 p(h, 0, g.iris_plane_z_mm());
  Vec3 q[2], w[2];
  for (int k = 0; k < 2; ++k) {
    const Vec3 d = Vec3(k == 0 ? 0.0 : -2e-3, 0, 1).normalized();
    // Inside the corneal sphere: the exit point.
    const Vec3 o = p - centre;
    const double b = o.dot(d), cc = o.squaredNorm() - g.cornea_radius_mm * g.cornea_radius_mm;
    const double t = -b + std::sqrt(b * b - cc);
    q[k] = p + t * d;
    const Vec3 n = (q[k] - centre).normalized();
    w[k] = *snell(d, -n, g.cornea_refractive_index);
  }
  // The extensions q_k + s_k w_k meet (in the x-z plane): solve for s_0, s_1.
  const double det = w[0].x() * (-w[1].z()) - w[0].z() * (-w[1].x());
  const Vec3 r = q[1] - q[0];
  const double s0 = (r.x() * (-w[1].z()) - r.z() * (-w[1].x())) / det;
  return (q[0] + s0 * w[0]).x() / h;
}

// The blur cone's half-angle: the defocus r_ent |1/d - A/1000| and the fundus's spread in
// quadrature (closed form), and in the limit of a perfectly focused eye without spread a
// floor of 1 urad, so that an LED whose cap holds the axis still covers the whole cone (its
// share 1, the limit of the bright pupil) instead of none.
TEST(Fundus, BlurConeHalfAngleAndItsFocusedLimit) {
  const double r = 1.2, d = 400.0;
  EXPECT_NEAR(render::fundus_blur_half_angle(r, d, 0.0, 0.0), r / d, 1e-15);
  EXPECT_NEAR(render::fundus_blur_half_angle(r, d, 1.0, 0.03), std::hypot(r * (1.0 / d - 1e-3), 0.03), 1e-15);
  const double focused = render::fundus_blur_half_angle(r, d, 1000.0 / d, 0.0);
  EXPECT_EQ(focused, 1e-6);
  const double led_cap = 0.002;  // an LED 2 mrad in radius, 0.5 mrad off the axis
  EXPECT_NEAR(render::cap_overlap_solid_angle(focused, led_cap, 5e-4) / render::cap_solid_angle(focused), 1.0, 1e-9);
  EXPECT_EQ(render::cap_overlap_solid_angle(focused, led_cap, 3e-3), 0.0);
}

TEST(Fundus, EntrancePupilMagnificationMatchesRefractedRays) {
  for (const double depth : {3.6, 3.0, 4.2}) {
    eyeray::model::EyeGeometry g;
    g.iris_depth_mm = depth;
    const double m = render::entrance_pupil_magnification(g), want = magnification_by_rays(g);
    std::cout << "depth " << depth << ": magnification " << m << ", by rays " << want << "\n";
    EXPECT_NEAR(m, want, 2e-4);
  }
}

// Unpolarised Fresnel reflectance from the air (index 1) onto index n at incidence cos_i.
double fresnel(double cos_i, double n) {
  const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i)) / n;
  const double cos_t = std::sqrt(1.0 - sin_t * sin_t);
  const double rs = (cos_i - n * cos_t) / (cos_i + n * cos_t), rp = (n * cos_i - cos_t) / (n * cos_i + cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

struct PupilPixel {
  int x, y;
  Vec3 entry;     // where the pixel centre's ray enters the cornea
  Vec3 outward;   // towards the camera from there
  double cos_i;   // its incidence there
  double camera_distance_mm;
};

// The pixels whose centre ray reaches the pupil within 0.6 of its radius (by the test's own
// sphere hit and Snell's law): well inside, so the whole pixel shows the pupil.
std::vector<PupilPixel> inner_pupil_pixels(const scene::Scene& s) {
  const auto& g = s.eye.geometry();
  std::vector<PupilPixel> out;
  const auto& in = s.camera.intrinsics();
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x) {
      const auto ray = render::camera_ray(s.camera, Vec2(x, y), {0.5, 0.5}, false);
      if (!ray) continue;
      const Vec3 k = s.eye.cornea_centre_world(), o = ray->origin - k;
      const double b = o.dot(ray->direction), c = o.squaredNorm() - g.cornea_radius_mm * g.cornea_radius_mm;
      if (b * b - c <= 0.0) continue;
      const double t = -b - std::sqrt(b * b - c);
      const Vec3 p = ray->origin + t * ray->direction, n = (p - k).normalized();
      const auto d_in = snell(ray->direction, n, 1.0 / g.cornea_refractive_index);
      if (!d_in) continue;
      const Vec3 axis = s.eye.optical_axis_world(), centre = s.eye.pupil_centre_world();
      const double t_plane = (centre - p).dot(axis) / d_in->dot(axis);
      const Vec3 q = p + t_plane * *d_in;
      if ((q - centre).norm() > 0.6 * g.pupil_radius_mm) continue;
      out.push_back({x, y, p, -ray->direction, -ray->direction.dot(n), t});
    }
  return out;
}

// The pupil's own radiance per pixel: the render with the given fundus reflectance minus the
// render with 0, the same seeds (the same camera paths: the cornea's reflections cancel).
std::vector<double> pupil_term(const std::string& json_with_rho, const std::string& json_with_zero,
                               const std::vector<PupilPixel>& pixels) {
  const auto a = make_scene(json_with_rho), b = make_scene(json_with_zero);
  const render::RayTracer ta(a.eye, a.leds), tb(b.eye, b.leds);
  const render::Integrator ia(a.camera, a.eye, a.leds, ta, a.materials, a.render);
  const render::Integrator ib(b.camera, b.eye, b.leds, tb, b.materials, b.render);
  std::vector<double> out(pixels.size());
  tbb::parallel_for(std::size_t{0}, pixels.size(), [&](std::size_t i) {
    out[i] = ia.pixel(pixels[i].x, pixels[i].y) - ib.pixel(pixels[i].x, pixels[i].y);
  });
  return out;
}

std::string eye_scene(const std::string& leds, double rho, double environment) {
  return R"({"camera": {"position_mm": [0, 0, 300], "look_at_mm": [0, 0, 12], "resolution_px": [48, 48],
      "fx_px": 2400, "f_number": 0},
    "eye": {"pupil_radius_mm": 2.0, "gaze": {"target_mm": [0, 0, 1000]}},
    "leds": )" + leds + R"(,
    "render": {"samples_per_pixel": 16, "shading_samples_per_pixel": 0, "max_bounces": 1,
               "background_radiance": )" + std::to_string(environment) + R"(,
               "materials": {"iris_albedo": 0, "sclera_albedo": 0, "fundus_reflectance": )" +
         std::to_string(rho) + R"(, "accommodation_dioptres": 0, "fundus_blur_deg": 2}}})";
}

// rho_f (r_ent / f)^2 by the test's own numbers: the ray-traced magnification and the Le
// Grand eye's equivalent power 59.94 D.
double gain(double rho, const scene::Scene& s) {
  const double r_ent = magnification_by_rays(s.eye.geometry()) * s.eye.geometry().pupil_radius_mm;
  const double x = r_ent * 59.94 / 1000.0;
  return rho * x * x;
}

TEST(Fundus, UniformEnvironmentGivesTheClosedForm) {
  const double rho = 0.5, env = 2.0;
  const auto s = make_scene(eye_scene("[]", rho, env));
  const auto pixels = inner_pupil_pixels(s);
  ASSERT_GT(pixels.size(), 40u);
  const auto got = pupil_term(eye_scene("[]", rho, env), eye_scene("[]", 0.0, env), pixels);
  double worst = 0.0, mean_got = 0.0, mean_want = 0.0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const double t = 1.0 - fresnel(pixels[i].cos_i, s.materials.tear_film_index);
    const double want = gain(rho, s) * t * t * env;
    worst = std::max(worst, std::abs(got[i] / want - 1.0));
    mean_got += got[i];
    mean_want += want;
  }
  std::cout << pixels.size() << " pixels: mean " << mean_got / pixels.size() << " vs closed form "
            << mean_want / pixels.size() << ", worst relative error " << worst << "\n";
  // A uniform environment: every cone sample sees L_env; only T_in varies (by < 1e-5).
  EXPECT_LT(worst, 1e-3);
}

// An LED 3 mm beside the camera, 300 mm away (0.6 degrees from the camera as the eye sees it),
// inside the blur cone (2 degrees, and the defocus): the bright pupil,
//   rho_f (r_ent / f)^2 T_out T_in L_LED (1 - cos beta) / (1 - cos alpha),
// beta the LED's angular radius, alpha the cone's; 10.3 mm aside (2.05 degrees) on the cone's
// edge, the share by a quadrature; moved 30 mm aside (5.7 degrees), the pupil has only the
// environment's term.
TEST(Fundus, CoaxialLedGivesABrightPupilAndAnOffAxisOneADarkPupil) {
  const double rho = 0.12, env = 1e-4, a = 0.5, i0 = 5.0;
  auto leds = [&](double x) {
    return R"([{"position_mm": [)" + std::to_string(x) + R"(, 0, 300], "radius_mm": 0.5, "viewing_angle_deg": 60,
               "radiant_intensity_mw_sr": 5, "aim_target_mm": [0, 0, 12]}])";
  };
  for (const double x : {3.0, 10.3, 30.0}) {
    const auto s = make_scene(eye_scene(leds(x), rho, env));
    const auto pixels = inner_pupil_pixels(s);
    ASSERT_GT(pixels.size(), 40u);
    const auto got = pupil_term(eye_scene(leds(x), rho, env), eye_scene(leds(x), 0.0, env), pixels);
    const Vec3 led(x, 0, 300), aim_from = led, aim = (Vec3(0, 0, 12) - aim_from).normalized();
    const double m = std::log(0.5) / std::log(std::cos(30.0 * pi / 180.0));
    const double r_ent = magnification_by_rays(s.eye.geometry()) * s.eye.geometry().pupil_radius_mm;
    double worst = 0.0, mean_got = 0.0, mean_want = 0.0;
    int on_edge = 0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const PupilPixel& p = pixels[i];
      const double n = s.materials.tear_film_index;
      const double t_out = 1.0 - fresnel(p.cos_i, n);
      const Vec3 to_led = led - p.entry;
      const double dist = to_led.norm();
      const double beta = std::asin(a / dist);
      const double defocus = r_ent / p.camera_distance_mm, blur = 2.0 * pi / 180.0;
      const double alpha = std::sqrt(defocus * defocus + blur * blur);
      const double gamma = std::acos(std::clamp(to_led.normalized().dot(p.outward), -1.0, 1.0));
      const Vec3 normal = (p.entry - s.eye.cornea_centre_world()).normalized();
      const double t_in_led = 1.0 - fresnel(to_led.normalized().dot(normal), n);
      const double l_led = i0 * std::pow((-to_led.normalized()).dot(aim), m) / (pi * a * a);
      double want = gain(rho, s) * t_out * t_out * env;
      if (gamma + beta < alpha) {
        // The LED covers its share of the cone, and hides the environment there.
        const double share = (1.0 - std::cos(beta)) / (1.0 - std::cos(alpha));
        want += gain(rho, s) * t_out * (t_in_led * l_led - t_out * env) * share;
      } else if (gamma < alpha + beta) {
        // On the cone's edge: the share by the quadrature over the LED's cap.
        const double share = overlap_by_quadrature(alpha, beta, gamma, 20000) / (2.0 * pi * (1.0 - std::cos(alpha)));
        ASSERT_GT(share, 0.0);
        want += gain(rho, s) * t_out * (t_in_led * l_led - t_out * env) * share;
        ++on_edge;
      }
      worst = std::max(worst, std::abs(got[i] / want - 1.0));
      mean_got += got[i];
      mean_want += want;
    }
    mean_got /= pixels.size();
    mean_want /= pixels.size();
    std::cout << "LED " << x << " mm beside the camera: pupil " << mean_got << " vs closed form " << mean_want
              << " (environment's term " << gain(rho, s) * env << "), worst relative error " << worst << "\n";
    EXPECT_LT(worst, 2e-3);
    // The three cases: inside the cone, on its edge (the LED partly in it), clear of it.
    EXPECT_EQ(on_edge > 0, x == 10.3) << on_edge;
    if (x == 3.0) {
      // A bright pupil: brighter than an iris of albedo 0.35 facing the same LED, 0.35 I / (pi d^2).
      const double iris = 0.35 * i0 / (pi * 288.0 * 288.0);
      std::cout << "  bright pupil / iris lit head-on by the LED: " << mean_got / iris << "\n";
      EXPECT_GT(mean_got, 2.0 * iris);
    }
  }
}

TEST(Fundus, SceneKeysAreReadAndBadValuesRefused) {
  const auto s = make_scene(R"({"render": {"materials": {"fundus_reflectance": 0.2, "accommodation_dioptres": 2.5,
      "fundus_blur_deg": 1.5}}})");
  EXPECT_EQ(s.materials.fundus_reflectance, 0.2);
  EXPECT_EQ(s.materials.accommodation_dioptres, 2.5);
  EXPECT_EQ(s.materials.fundus_blur_deg, 1.5);
  auto one = [](const std::string& materials) {
    const auto m = refusal_messages(R"({"render": {"materials": {)" + materials + "}}}");
    EXPECT_EQ(m.size(), 1u) << materials;
    return m.empty() ? std::string() : m[0];
  };
  EXPECT_EQ(one(R"("fundus_reflectance": 1.5)"), "render.materials.fundus_reflectance = 1.5: must be in [0.0, 1.0]");
  EXPECT_EQ(one(R"("accommodation_dioptres": -1)"), "render.materials.accommodation_dioptres = -1: must be in [0.0, 20.0]");
  EXPECT_EQ(one(R"("fundus_blur_deg": 45)"), "render.materials.fundus_blur_deg = 45: must be in [0.0, 20.0]");
  const std::string removed = one(R"("pupil_albedo": 0.01)");
  EXPECT_NE(removed.find("render.materials.pupil_albedo = 0.01: "), std::string::npos) << removed;
  EXPECT_NE(removed.find("fundus_reflectance"), std::string::npos) << removed;
  // Not offered among the keys allowed here.
  const std::string unknown = one(R"("pupil_albedoo": 0.01)");
  EXPECT_NE(unknown.find("unknown key (allowed here: "), std::string::npos) << unknown;
  EXPECT_EQ(unknown.find("pupil_albedo,"), std::string::npos) << unknown;
  EXPECT_EQ(unknown.find("pupil_albedo)"), std::string::npos) << unknown;
}

}  // namespace
