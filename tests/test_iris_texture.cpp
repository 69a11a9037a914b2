// Tests of the procedural iris textures: mean 1 (checked on a grid independent of the one
// that normalises it), non-negative and periodic, deterministic per seed, more contrast for
// `light` than for `dark`, and the radial stretch with pupil dilation; the pigmentation
// (render.materials.iris_melanin): the albedo it sets, the darker pigmented features, and the
// refusal of an albedo given besides it.
#include <gtest/gtest.h>

#include <cmath>

#include "eyeray/render/iris_texture.hpp"
#include "eyeray/render/material_parameters.hpp"
#include "test_support.hpp"

namespace {

using namespace eyeray::render;

struct Stats {
  double mean, sd;
};

Stats stats(const ProceduralIris& iris) {
  // A grid unrelated to the normaliser's (offset, other counts).
  constexpr int ns = 333, nphi = 3001;
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < ns; ++i)
    for (int j = 0; j < nphi; ++j) {
      const double v = iris.relative_reflectance((i + 0.37) / ns, 2.0 * M_PI * (j + 0.61) / nphi);
      EXPECT_TRUE(std::isfinite(v) && v >= 0.0);
      sum += v;
      sum2 += v * v;
    }
  const double n = static_cast<double>(ns) * nphi, mean = sum / n;
  return {mean, std::sqrt(sum2 / n - mean * mean)};
}

TEST(IrisTexture, MeanOneAndLightHasMoreContrast) {
  const Stats light = stats(ProceduralIris(IrisPreset::light, 1));
  const Stats dark = stats(ProceduralIris(IrisPreset::dark, 1));
  EXPECT_NEAR(light.mean, 1.0, 2e-3);
  EXPECT_NEAR(dark.mean, 1.0, 2e-3);
  EXPECT_GT(light.sd, 0.1);  // there is texture at all
  EXPECT_GT(light.sd, 1.2 * dark.sd);
}

TEST(IrisTexture, PeriodicInAngleAndDeterministicPerSeed) {
  const ProceduralIris a(IrisPreset::light, 7), b(IrisPreset::light, 7), c(IrisPreset::light, 8);
  double diff_c = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double s = (i + 0.5) / 200.0;
    // Continuous across phi = 0 = 2 pi.
    EXPECT_NEAR(a.relative_reflectance(s, 1e-9), a.relative_reflectance(s, 2.0 * M_PI - 1e-9), 1e-6);
    for (int j = 0; j < 50; ++j) {
      const double phi = 2.0 * M_PI * j / 50.0;
      EXPECT_EQ(a.relative_reflectance(s, phi), b.relative_reflectance(s, phi));
      diff_c += std::abs(a.relative_reflectance(s, phi) - c.relative_reflectance(s, phi));
    }
  }
  EXPECT_GT(diff_c / (200 * 50), 0.05);  // another seed, another iris
}

TEST(IrisTexture, StretchesRadiallyBetweenPupilAndIrisEdge) {
  // The mapping is linear from the pupil edge (0) to the iris edge (1).
  for (const double p : {1.5, 2.0, 3.5}) {
    EXPECT_DOUBLE_EQ(iris_texture_radius(p, p, 6.0), 0.0);
    EXPECT_DOUBLE_EQ(iris_texture_radius(6.0, p, 6.0), 1.0);
    EXPECT_NEAR(iris_texture_radius(p + 0.3 * (6.0 - p), p, 6.0), 0.3, 1e-15);
  }
  // Seen in millimetres, the pattern moves outwards as the pupil dilates: the radius of the
  // brightest ridge along a ray (the collarette) follows p + s_ridge (R - p).
  const ProceduralIris iris(IrisPreset::light, 3);
  auto ridge_radius_mm = [&](double pupil_mm, double phi) {
    double best_r = 0.0, best_v = -1.0;
    for (double r = pupil_mm; r < pupil_mm + 0.6 * (6.0 - pupil_mm); r += 1e-3) {
      const double v = iris.relative_reflectance(iris_texture_radius(r, pupil_mm, 6.0), phi);
      if (v > best_v) {
        best_v = v;
        best_r = r;
      }
    }
    return best_r;
  };
  for (const double phi : {0.4, 2.0, 4.1}) {
    const double small = ridge_radius_mm(1.5, phi), large = ridge_radius_mm(3.5, phi);
    EXPECT_GT(large, small + 0.5);  // a 2 mm dilation moves the collarette out
    // Same texture coordinate: (r - p) / (R - p) agrees to the scan step.
    EXPECT_NEAR((small - 1.5) / 4.5, (large - 3.5) / 2.5, 2e-3);
  }
}

TEST(IrisPigmentation, MelaninSetsTheAlbedoAndDarkensThePigmentedFeatures) {
  using eyeray::test_support::make_scene;
  using eyeray::test_support::refusal_messages;
  // The documented mapping, 0.45 - 0.15 m, through the parser.
  for (const double m : {0.0, 0.25, 0.67, 1.0}) {
    const auto s = make_scene(R"({"render": {"materials": {"iris_melanin": )" + std::to_string(m) + "}}}");
    EXPECT_NEAR(s.materials.iris_albedo, 0.45 - 0.15 * m, 1e-12) << m;
  }
  EXPECT_EQ(make_scene("{}").materials.iris_albedo, 0.35);  // absent: iris_albedo's default
  const auto refused = refusal_messages(R"({"render": {"materials": {"iris_melanin": 0.5, "iris_albedo": 0.3}}})");
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0], "render.materials.iris_albedo = 0.3: not allowed with render.materials.iris_melanin = 0.5, "
                        "which sets it (to 0.375); give one of them");
  // The pigmented features: the limbal ring (s > 0.9) and the pupillary zone (s < 0.2) are
  // darker against the mid-iris with more melanin; the mean stays 1.
  auto band = [](const ProceduralIris& iris, double lo, double hi) {
    double sum = 0.0;
    int n = 0;
    for (double s = lo + 0.0025; s < hi; s += 0.005)
      for (int j = 0; j < 720; ++j, ++n) sum += iris.relative_reflectance(s, 2.0 * M_PI * (j + 0.5) / 720.0);
    return sum / n;
  };
  for (const auto preset : {IrisPreset::light, IrisPreset::dark}) {
    const ProceduralIris light(preset, 5, iris_pigment_contrast(0.0)), dark(preset, 5, iris_pigment_contrast(1.0));
    EXPECT_NEAR(stats(light).mean, 1.0, 2e-3);
    EXPECT_NEAR(stats(dark).mean, 1.0, 2e-3);
    const double ring_light = band(light, 0.9, 1.0) / band(light, 0.45, 0.85);
    const double ring_dark = band(dark, 0.9, 1.0) / band(dark, 0.45, 0.85);
    const double zone_light = band(light, 0.0, 0.2) / band(light, 0.45, 0.85);
    const double zone_dark = band(dark, 0.0, 0.2) / band(dark, 0.45, 0.85);
    EXPECT_LT(ring_dark, ring_light - 0.05);
    EXPECT_LT(zone_dark, zone_light - 0.02);
  }
}

}  // namespace
