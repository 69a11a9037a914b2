// Skin detail (bump map): the value noise's closed-form gradient against central finite
// differences, its range and mean; the bumped normal is unit, and the input normal itself
// when the depths are 0; in a render, the detail adds pixel-to-pixel texture to the skin
// while its mean stays within a few per cent, and with depth 0 the render is bit-identical
// to smooth skin.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>

#include "eyeray/core/rng.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/render/skin_detail.hpp"
#include "eyeray/scene/scene.hpp"

namespace {

using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;

TEST(SkinDetail, GradientMatchesFiniteDifferences) {
  const render::SkinDetail detail(render::SkinDetailParameters{}, eyeray::core::rotation_y(0.4));
  eyeray::core::Pcg32 rng(3, 1, 4, 1);
  double mean = 0.0;
  for (int trial = 0; trial < 500; ++trial) {
    const Vec3 p(20 * rng.next_double() - 10, 20 * rng.next_double() - 10, 20 * rng.next_double() - 10);
    Vec3 g_noise;
    const double n = detail.noise(p, &g_noise);
    EXPECT_LE(std::abs(n), 1.0);
    mean += n / 500.0;
    const double h = 1e-6;
    for (int a = 0; a < 3; ++a) {
      const Vec3 e = h * Vec3::Unit(a);
      EXPECT_NEAR(g_noise[a], (detail.noise(p + e) - detail.noise(p - e)) / (2 * h), 1e-5) << trial;
      EXPECT_NEAR(detail.gradient(p)[a], (detail.height(p + e) - detail.height(p - e)) / (2 * h), 1e-5) << trial;
    }
    const Vec3 normal = Vec3(rng.next_double() - 0.5, rng.next_double() - 0.5, rng.next_double() - 0.5).normalized();
    const Vec3 bumped = detail.perturb(normal, p);
    EXPECT_NEAR(bumped.norm(), 1.0, 1e-12);
    EXPECT_GT(bumped.dot(normal), 0.9);  // shallow: a few degrees
  }
  EXPECT_LT(std::abs(mean), 0.1);  // lattice values uniform on [-1, 1]
  render::SkinDetailParameters flat;
  flat.pore_depth_mm = flat.line_depth_mm = 0.0;
  const render::SkinDetail smooth(flat, eyeray::core::Mat3::Identity());
  EXPECT_FALSE(smooth.enabled());
  const Vec3 n(0.0, 0.6, 0.8);
  EXPECT_EQ(smooth.perturb(n, Vec3(1, 2, 3)), n);
}

std::vector<float> render_cheek(const std::string& detail) {
  const auto s = scene::build_scene(scene::parse_scene(scene::Json::parse(R"({"camera": {"position_mm": [0, -18, 45],
      "look_at_mm": [0, -18, 9], "focal_length_mm": 2, "pixel_pitch_um": 3, "resolution_px": [48, 48]},
    "leds": [{"position_mm": [-20, -5, 45], "radius_mm": 1}], "eyelids": {}, "face": {},
    "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 64, "max_bounces": 0,
               "materials": {"skin_detail": )" + detail + "}}}")));
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  return render::Integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render).render();
}

TEST(SkinDetail, AddsTextureToTheSkinAndKeepsItsMean) {
  const auto smooth = render_cheek(R"({"pore_depth_mm": 0, "line_depth_mm": 0})");
  const auto detailed = render_cheek(R"({"pore_depth_mm": 0.01, "line_depth_mm": 0.01})");
  // Texture: the mean squared difference between horizontally neighbouring pixels. Direct
  // light only (no bounce), so that the sampling noise (about 1 %) stays below the detail.
  auto roughness = [](const std::vector<float>& img) {
    double sum = 0.0, mean = 0.0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x + 1 < 48; ++x) {
        const double d = img[y * 48 + x + 1] - img[y * 48 + x];
        sum += d * d;
      }
    for (const float v : img) mean += v / img.size();
    return std::pair{sum / (48 * 47), mean};
  };
  const auto [r_smooth, m_smooth] = roughness(smooth);
  const auto [r_detail, m_detail] = roughness(detailed);
  std::cout << "neighbour difference rms: smooth " << std::sqrt(r_smooth) / m_smooth << ", detailed "
            << std::sqrt(r_detail) / m_detail << " (relative); means " << m_smooth << " " << m_detail << "\n";
  EXPECT_GT(r_detail, 1.5 * r_smooth);
  EXPECT_NEAR(m_detail, m_smooth, 0.05 * m_smooth);
  // Depth 0 is smooth skin, bit for bit, whatever the other detail parameters.
  const auto zero = render_cheek(R"({"pore_depth_mm": 0, "line_depth_mm": 0, "pore_size_mm": 3, "seed": 99})");
  EXPECT_EQ(0, std::memcmp(zero.data(), smooth.data(), zero.size() * sizeof(float)));
}

}  // namespace
