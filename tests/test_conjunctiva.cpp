// The conjunctiva's layer (render/conjunctiva.hpp) against independent computations: a sharp
// vessel's transmittance against the chord of its circular section; the blurred shadow keeps
// the absorbed cross-section pi r^2 (a transect's integral); the grid's answer against the
// sum over every segment; the network denser towards the canthi, seeded; the limbal band's
// profile at points placed by the test's own geometry; and in a render, the sclera's pixels
// against the flat sclera times the layer's factor at the test's own ray-sphere hit.
#include <gtest/gtest.h>

#include <cmath>

#include "eyeray/core/math.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/render/camera_rays.hpp"
#include "eyeray/render/conjunctiva.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
using eyeray::render::Conjunctiva;
using eyeray::render::ConjunctivaParameters;
using eyeray::render::VesselSegment;

const eyeray::model::EyeGeometry geometry = eyeray::model::legrand_geometry();

/// A point on the eyeball sphere at polar angle `polar` from the axis and azimuth `azimuth`.
Vec3 on_sphere(double polar, double azimuth) {
  const double R = geometry.eyeball_radius_mm;
  return R * Vec3(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth), std::cos(polar));
}

/// A vessel along the meridian at azimuth 0, from polar 50 to 70 degrees, in 0.25 mm steps.
std::vector<VesselSegment> meridian_vessel(double radius_mm) {
  std::vector<VesselSegment> segments;
  const double R = geometry.eyeball_radius_mm, step = 0.25 / R;
  for (double p = 50.0 * eyeray::core::pi / 180.0; p < 70.0 * eyeray::core::pi / 180.0; p += step)
    segments.push_back({on_sphere(p, 0.0), on_sphere(p + step, 0.0), radius_mm});
  return segments;
}

ConjunctivaParameters no_band(double blur_mm) {
  ConjunctivaParameters p;
  p.limbal_band_mm = 0.0;
  p.vessel_blur_mm = blur_mm;
  return p;
}

TEST(Conjunctiva, SharpVesselFollowsTheChordOfItsSection) {
  const double r = 0.06, mu_a = no_band(0.0).blood_absorption_per_mm;
  const Conjunctiva layer(no_band(0.0), geometry, meridian_vessel(r));
  const double R = geometry.eyeball_radius_mm, polar = 60.0 * eyeray::core::pi / 180.0;
  for (const double d : {0.0, 0.01, 0.03, 0.05, 0.059, 0.061, 0.2}) {
    // d mm sideways (along the azimuth) from the vessel's axis, on the sphere.
    const Vec3 p = on_sphere(polar, d / (R * std::sin(polar)));
    // The distance to the axis's chord of the sphere, by the test's own geometry.
    const Vec3 axis_point = on_sphere(polar, 0.0);
    const Vec3 tangent = Vec3(std::cos(polar), 0.0, -std::sin(polar));
    const double lateral = (p - axis_point - (p - axis_point).dot(tangent) * tangent).norm();
    const double chord = lateral < r ? 2.0 * std::sqrt(r * r - lateral * lateral) : 0.0;
    EXPECT_NEAR(layer.relative_reflectance(p), std::exp(-2.0 * mu_a * chord), 2e-5) << d;
  }
  // Whole blood at 850 nm: a 0.12 mm vessel darkens the sclera by 1 - exp(-2 mu_a 2 r) (to
  // the sagitta of the segments' chords of the sphere, 0.7 um).
  EXPECT_NEAR(1.0 - layer.relative_reflectance(on_sphere(polar, 0.0)), 1.0 - std::exp(-4.0 * mu_a * r), 1e-5);
}

TEST(Conjunctiva, BlurKeepsTheAbsorbedCrossSection) {
  const double r = 0.075, mu_a = no_band(0.08).blood_absorption_per_mm;
  const Conjunctiva sharp(no_band(0.0), geometry, meridian_vessel(r));
  const Conjunctiva soft(no_band(0.08), geometry, meridian_vessel(r));
  const double R = geometry.eyeball_radius_mm, polar = 60.0 * eyeray::core::pi / 180.0;
  // Integral of the chord across the vessel, -ln(T^2) / (2 mu_a), by the midpoint rule.
  auto cross_section = [&](const Conjunctiva& layer) {
    const double half = 0.6, h = 1e-4;
    double sum = 0.0;
    for (double d = -half + 0.5 * h; d < half; d += h)
      sum += -std::log(layer.relative_reflectance(on_sphere(polar, d / (R * std::sin(polar))))) / (2.0 * mu_a) * h;
    return sum;
  };
  const double area = eyeray::core::pi * r * r;
  EXPECT_NEAR(cross_section(sharp), area, 2e-3 * area);
  EXPECT_NEAR(cross_section(soft), area, 2e-3 * area);
  // Softer and lower on the axis, wider beside it.
  const Vec3 on_axis = on_sphere(polar, 0.0), beside = on_sphere(polar, 0.1 / (R * std::sin(polar)));
  EXPECT_GT(soft.relative_reflectance(on_axis), sharp.relative_reflectance(on_axis));
  EXPECT_LT(soft.relative_reflectance(beside), 1.0);
  EXPECT_EQ(sharp.relative_reflectance(beside), 1.0);
}

TEST(Conjunctiva, GridAgreesWithEverySegment) {
  const Conjunctiva layer(ConjunctivaParameters{}, geometry);
  ASSERT_GT(layer.segments().size(), 500u);
  eyeray::core::Pcg32 rng(5, 1, 0, 0);
  int darkened = 0;
  for (int i = 0; i < 5000; ++i) {
    const double polar = std::acos(rng.next_double()), azimuth = 2.0 * eyeray::core::pi * rng.next_double();
    const Vec3 p = on_sphere(polar, azimuth);
    const double fast = layer.relative_reflectance(p), brute = layer.relative_reflectance_brute_force(p);
    ASSERT_NEAR(fast, brute, 1e-12) << polar << " " << azimuth;
    if (fast < 0.999) ++darkened;
  }
  // Some of the sphere's front, not all of it, lies on a vessel or in the band.
  EXPECT_GT(darkened, 50);
  EXPECT_LT(darkened, 3500);
}

TEST(Conjunctiva, NetworkIsSeededAndDenserTowardsTheCanthi) {
  // The absorbed cross-section per region: sum over segments of length x pi r^2.
  auto absorbed = [](const Conjunctiva& layer, bool canthal) {
    double sum = 0.0;
    for (const VesselSegment& s : layer.segments()) {
      const Vec3 m = 0.5 * (s.a + s.b);
      if ((std::abs(m.x()) > std::abs(m.y())) == canthal) sum += (s.b - s.a).norm() * s.radius_mm * s.radius_mm;
    }
    return sum;
  };
  double canthal = 0.0, vertical = 0.0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    ConjunctivaParameters p;
    p.vessel_seed = seed;
    const Conjunctiva layer(p, geometry);
    canthal += absorbed(layer, true);
    vertical += absorbed(layer, false);
  }
  EXPECT_GT(canthal, 1.5 * vertical);
  // The same seed gives the same network; another seed another.
  ConjunctivaParameters p;
  const Conjunctiva a(p, geometry), b(p, geometry);
  p.vessel_seed = 2;
  const Conjunctiva c(p, geometry);
  ASSERT_EQ(a.segments().size(), b.segments().size());
  for (std::size_t i = 0; i < a.segments().size(); ++i) ASSERT_EQ(a.segments()[i].a, b.segments()[i].a);
  EXPECT_NE(a.segments().front().a, c.segments().front().a);
  // Denser: twice the trunks.
  ConjunctivaParameters dense;
  dense.vessel_density = 2.0;
  EXPECT_GT(Conjunctiva(dense, geometry).segments().size(), 1.5 * a.segments().size());
}

TEST(Conjunctiva, LimbalBandFallsSmoothlyToTheLimbus) {
  ConjunctivaParameters p;
  p.vessels = false;
  p.limbal_band_mm = 1.0;
  p.limbal_ring_darkening = 0.3;
  const Conjunctiva layer(p, geometry);
  EXPECT_FALSE(layer.clear());
  const double R = geometry.eyeball_radius_mm;
  const double limbus_polar = std::asin(geometry.limbus_radius_mm() / R);
  ASSERT_NEAR(R * std::cos(limbus_polar), geometry.limbus_plane_z_mm(), 1e-9);
  double previous = 0.0;
  for (double s = 0.0; s <= 1.5; s += 0.05) {
    const double expected = s >= 1.0 ? 1.0 : 1.0 - 0.3 * (1.0 - (3.0 * s * s - 2.0 * s * s * s));
    const double got = layer.relative_reflectance(on_sphere(limbus_polar + s / R, 1.0));
    EXPECT_NEAR(got, expected, 1e-12) << s;
    EXPECT_GE(got, previous);
    previous = got;
  }
  EXPECT_NEAR(layer.relative_reflectance(on_sphere(limbus_polar, 2.0)), 0.7, 1e-12);
  p.limbal_ring_darkening = 0.0;
  EXPECT_TRUE(Conjunctiva(p, geometry).clear());
}

// In a render: an uncoated Lambertian sclera under a uniform environment is albedo x L, so
// with the layer each pixel is that times the factor at the surface the pixel sees (a fine
// pixel, 8 um on the sclera, so the factor is nearly constant over it); the factor is taken
// on the hit of the test's own ray-sphere intersection, by the brute-force path. Looked at
// from the temporal side, where the vessels are.
TEST(Conjunctiva, RenderedScleraIsTheFlatScleraTimesTheLayer) {
  const std::string materials = R"("materials": {"sclera_albedo": 0.7, "tear_film_index": 1.0,
        "conjunctiva": {"vessel_diameter_mm": 0.3, "blood_absorption_per_mm": 3}})";
  // The widest vessel on the temporal side, 60 to 75 degrees from the axis: the camera looks
  // at it head-on from 50 mm.
  const auto probe = eyeray::test_support::make_scene(R"({"render": {)" + materials + "}}");
  ASSERT_TRUE(probe.eye.to_eye(Vec3(1, 2, 3)).isApprox(Vec3(1, 2, 3), 1e-12));  // eye frame = world
  const Conjunctiva probe_layer(probe.materials.conjunctiva, probe.eye.geometry());
  const VesselSegment* widest = nullptr;
  for (const VesselSegment& v : probe_layer.segments()) {
    const Vec3 m = 0.5 * (v.a + v.b);
    const double polar = std::acos(m.normalized().z());
    if (m.x() > 0.0 && polar > 1.05 && polar < 1.3 && (!widest || v.radius_mm > widest->radius_mm)) widest = &v;
  }
  ASSERT_NE(widest, nullptr);
  const Vec3 target = 0.5 * (widest->a + widest->b), camera = target + 50.0 * target.normalized();
  auto vec = [](const Vec3& v) {
    return "[" + std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " + std::to_string(v.z()) + "]";
  };
  const std::string scene_json = R"({"camera": {"position_mm": )" + vec(camera) + R"(, "look_at_mm": )" + vec(target) +
                                 R"(, "resolution_px": [48, 48], "fx_px": 6000},
    "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 0, "depth_of_field": false,
      "background_radiance": 1.0, )" + materials + "}}";
  const auto s = eyeray::test_support::make_scene(scene_json);
  const Conjunctiva layer(s.materials.conjunctiva, s.eye.geometry());
  const eyeray::render::RayTracer tracer(s.eye, s.leds);
  const eyeray::render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  double sum_error = 0.0, sum_abs = 0.0, min_factor = 1.0;
  int count = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x) {
      const auto ray = eyeray::render::camera_ray(s.camera, Vec2(x, y), {0.5, 0.5}, false);
      const auto t = eyeray::core::first_sphere_hit(ray->origin, ray->direction, s.eye.eyeball_centre_world(),
                                                    s.eye.geometry().eyeball_radius_mm);
      ASSERT_TRUE(t.has_value());
      const Vec3 p_eye = s.eye.to_eye(ray->origin + *t * ray->direction);
      const double factor = layer.relative_reflectance_brute_force(p_eye);
      min_factor = std::min(min_factor, factor);
      const double error = integrator.pixel(x, y) - 0.7 * factor;
      sum_error += error;
      sum_abs += std::abs(error);
      ++count;
    }
  std::cout << "mean error " << sum_error / count << ", mean |error| " << sum_abs / count << ", darkest factor "
            << min_factor << "\n";
  // Vessels are in view (a factor well below 1), and the pixels follow them.
  EXPECT_LT(min_factor, 0.9);
  EXPECT_LT(std::abs(sum_error / count), 2e-3);
  EXPECT_LT(sum_abs / count, 6e-3);
}

TEST(Conjunctiva, SceneKeysAreReadAndBadValuesRefused) {
  const auto s = eyeray::test_support::make_scene(R"({"render": {"materials": {"conjunctiva": {"vessels": false,
      "vessel_seed": 9, "vessel_density": 2, "vessel_diameter_mm": 0.1, "vessel_blur_mm": 0, "blood_absorption_per_mm": 0.5,
      "limbal_band_mm": 0.5, "limbal_ring_darkening": 0.6}}}})");
  const ConjunctivaParameters& p = s.materials.conjunctiva;
  EXPECT_FALSE(p.vessels);
  EXPECT_EQ(p.vessel_seed, 9u);
  EXPECT_EQ(p.vessel_density, 2.0);
  EXPECT_EQ(p.vessel_diameter_mm, 0.1);
  EXPECT_EQ(p.vessel_blur_mm, 0.0);
  EXPECT_EQ(p.blood_absorption_per_mm, 0.5);
  EXPECT_EQ(p.limbal_band_mm, 0.5);
  EXPECT_EQ(p.limbal_ring_darkening, 0.6);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"vessel_density": 5})", "render.materials.conjunctiva.vessel_density = 5: must be in [0.0, 4.0]"},
      {R"({"vessel_diameter_mm": 0})", "render.materials.conjunctiva.vessel_diameter_mm = 0: must be in [0.01, 0.3]"},
      {R"({"vessel_blur_mm": -0.1})", "render.materials.conjunctiva.vessel_blur_mm = -0.1: must be in [0.0, 1.0]"},
      {R"({"blood_absorption_per_mm": 11})", "render.materials.conjunctiva.blood_absorption_per_mm = 11: must be in [0.0, 10.0]"},
      {R"({"limbal_band_mm": 4})", "render.materials.conjunctiva.limbal_band_mm = 4: must be in [0.0, 3.0]"},
      {R"({"limbal_ring_darkening": 1.5})", "render.materials.conjunctiva.limbal_ring_darkening = 1.5: must be in [0.0, 1.0]"},
      {R"({"vessels": 1})", "render.materials.conjunctiva.vessels = 1: must be true or false"},
      {R"({"vessel_seed": -1})", "render.materials.conjunctiva.vessel_seed = -1: must be an integer in [0, 2147483647]"},
      {R"({"veins": true})", "render.materials.conjunctiva.veins: unknown key"},
  };
  for (const auto& [conjunctiva, message] : cases) {
    const auto messages =
        eyeray::test_support::refusal_messages(R"({"render": {"materials": {"conjunctiva": )" + conjunctiva + "}}}");
    ASSERT_EQ(messages.size(), 1u) << conjunctiva;
    EXPECT_EQ(messages[0].rfind(message, 0), 0u) << messages[0];
  }
}

}  // namespace
