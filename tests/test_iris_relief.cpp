// The iris's relief (iris_relief.hpp) against independent computations: the normal-map,
// masking and shadowing model on the flat iris plane against brute force on the height field
// itself (parallel rays cast along the view, intersected with the height field by fine
// marching and bisection, shaded with the normal at the hit and a finely marched shadow ray),
// a patch's mean reflected radiance at several view and light directions; the relief agreeing
// with the texture (bright fibres and collarette raised, dark crypts pits); the thickness's
// volume conservation as the pupil changes; the scene keys and their refusals.
#include <gtest/gtest.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <iostream>
#include <string>
#include <vector>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/render/iris_relief.hpp"
#include "eyeray/render/iris_texture.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"

namespace {

namespace render = eyeray::render;
namespace scene = eyeray::scene;
using eyeray::core::Vec2;
using eyeray::core::Vec3;
constexpr double pi = 3.14159265358979323846;

Vec3 direction(double theta_deg, double phi_deg) {
  const double t = theta_deg * pi / 180.0, p = phi_deg * pi / 180.0;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

/// The brute-force side: the height field as a surface, with nothing of the model's code but
/// the heights.
struct HeightField {
  const render::IrisRelief& relief;
  const render::IrisReliefFrame& frame;
  double top_mm, bottom_mm;  // bounds of the heights (found by sampling, with a margin)
  double h(double x, double y) const { return relief.height_mm(x, y, frame); }
  Vec3 normal(double x, double y) const {
    constexpr double e = 2e-4;  // mm: finer than the model's 1 um
    return Vec3(-(h(x + e, y) - h(x - e, y)) / (2 * e), -(h(x, y + e) - h(x, y - e)) / (2 * e), 1.0).normalized();
  }
  /// The first point where the ray o + t d (d.z < 0) meets the surface: 2 um steps, then 40
  /// bisections.
  std::optional<Vec3> intersect(const Vec3& o, const Vec3& d) const {
    constexpr double step = 2e-3;
    double t0 = 0.0;
    for (double t = step;; t += step) {
      const Vec3 p = o + t * d;
      if (p.z() < bottom_mm) return std::nullopt;
      if (p.z() <= h(p.x(), p.y())) {
        double lo = t0, hi = t;
        for (int i = 0; i < 40; ++i) {
          const double mid = 0.5 * (lo + hi);
          const Vec3 q = o + mid * d;
          (q.z() <= h(q.x(), q.y()) ? hi : lo) = mid;
        }
        return o + hi * d;
      }
      t0 = t;
    }
  }
  /// Whether the ray from p along w (w.z > 0) leaves the slab without meeting the surface
  /// (2 um steps, starting 2 um off).
  bool free(const Vec3& p, const Vec3& w) const {
    constexpr double step = 2e-3;
    for (double t = step;; t += step) {
      const Vec3 q = p + t * w;
      if (q.z() > top_mm) return true;
      if (q.z() < h(q.x(), q.y())) return false;
    }
  }
};

struct PatchMeans {
  double model = 0.0, brute_force = 0.0, normal_map_only = 0.0, flat = 0.0;
};

/// The mean reflected radiance (per unit irradiance at normal incidence, albedo from the
/// texture) of the base patch [cx +- half] x [cy +- half] seen along v and lit along l.
PatchMeans patch_means(const render::ProceduralIris& iris, const render::IrisRelief& relief,
                       const render::IrisReliefFrame& frame, double cx, double cy, double half, const Vec3& v,
                       const Vec3& l) {
  auto albedo = [&](double x, double y) {
    const double s = render::iris_texture_radius(std::hypot(x, y), frame.pupil_radius_mm, frame.iris_radius_mm);
    return std::min(1.0, 0.35 * iris.relative_reflectance(s, std::atan2(y, x)));
  };
  // Bounds of the heights near the patch.
  double top = -1e9, bottom = 1e9;
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) {
      const double z = relief.height_mm(cx - 3 * half + 6 * half * i / 400.0, cy - 3 * half + 6 * half * j / 400.0, frame);
      top = std::max(top, z), bottom = std::min(bottom, z);
    }
  const HeightField field{relief, frame, top + 0.01, bottom - 0.01};
  constexpr double spacing = 0.006;  // mm between base points and between rays
  // Each sample jittered in its cell (stratified, independent for the two sides), so that
  // neither quadrature aliases with the fibres; a hash of the cell and the side.
  auto jitter = [](int i, int j, int side, int axis) {
    std::uint64_t z = (static_cast<std::uint64_t>(i) * 73856093u) ^ (static_cast<std::uint64_t>(j) * 19349663u) ^
                      (static_cast<std::uint64_t>(side * 2 + axis) * 83492791u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return ((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  const int n = static_cast<int>(std::round(2 * half / spacing));
  const double cell = 2 * half / n;  // the model's n x n cells tile the patch exactly
  // The model: every base point of the patch.
  struct Sums {
    double model = 0.0, naive = 0.0, flat = 0.0, brute = 0.0;
  };
  auto add = [](Sums a, const Sums& b) {
    a.model += b.model, a.naive += b.naive, a.flat += b.flat, a.brute += b.brute;
    return a;
  };
  const Sums model = tbb::parallel_reduce(
      tbb::blocked_range<int>(0, n), Sums{},
      [&](const tbb::blocked_range<int>& rows, Sums sums) {
        for (int i = rows.begin(); i != rows.end(); ++i)
          for (int j = 0; j < n; ++j) {
            const double x = cx - half + (i + jitter(i, j, 0, 0)) * cell, y = cy - half + (j + jitter(i, j, 0, 1)) * cell;
            const double a = albedo(x, y) / pi;
            const auto at = relief.sample(x, y, frame);
            const double h0 = at.height_mm;
            const Vec2 g = at.gradient;
            const Vec3 nrm = render::IrisRelief::normal(g);
            const double w = relief.view_weight(x, y, h0, g, v, frame);
            const double lit = relief.clears(x, y, h0, l, frame) ? 1.0 : 0.0;
            sums.model += w * a * std::max(0.0, nrm.dot(l)) * lit;
            sums.naive += a * std::max(0.0, nrm.dot(l));
            sums.flat += a * l.z();
          }
        return sums;
      },
      add);
  // Brute force: parallel rays along -v on a grid of the same spacing over a larger region,
  // started above the relief; those whose hit lies over the patch count.
  const double margin = (top - bottom + 0.02) * std::sqrt(1.0 - v.z() * v.z()) / v.z() + 0.02;
  const int m = static_cast<int>(std::round((2 * half + 2 * margin) / spacing));
  const Sums brute = tbb::parallel_reduce(
      tbb::blocked_range<int>(0, m), Sums{},
      [&](const tbb::blocked_range<int>& rows, Sums sums) {
        for (int i = rows.begin(); i != rows.end(); ++i)
          for (int j = 0; j < m; ++j) {
            // The ray through (x, y) at the height `top` (a horizontal grid: one ray per spacing^2).
            const Vec3 o(cx - half - margin + (i + jitter(i, j, 1, 0)) * spacing,
                         cy - half - margin + (j + jitter(i, j, 1, 1)) * spacing, field.top_mm);
            const auto hit = field.intersect(o, -v);
            if (!hit || std::abs(hit->x() - cx) > half || std::abs(hit->y() - cy) > half) continue;
            const Vec3 nrm = field.normal(hit->x(), hit->y());
            const double cos_l = nrm.dot(l);
            if (cos_l <= 0.0 || !field.free(*hit, l)) continue;
            sums.brute += albedo(hit->x(), hit->y()) / pi * cos_l;
          }
        return sums;
      },
      add);
  // The model's mean over its n^2 cells; the brute force's rays each stand for spacing^2 of
  // the patch's (2 half)^2.
  const double count = static_cast<double>(n) * n, rays = 4 * half * half / (spacing * spacing);
  return {model.model / count, brute.brute / rays, model.naive / count, model.flat / count};
}

TEST(IrisRelief, NormalMapWithMaskingAndShadowingMatchesTheHeightFieldTraced) {
  const render::ProceduralIris iris(render::IrisPreset::light, 1);
  const render::IrisRelief relief(iris, 0.15);
  const auto frame = relief.frame(2.0, 6.0);
  struct Patch {
    double x, y;
    const char* what;
  };
  // Crypts and fibres beyond the collarette, the collarette, the furrows near the edge.
  const Patch patches[] = {{2.6, 2.2, "crypt zone"}, {-3.2, 0.4, "collarette"}, {0.9, -5.0, "furrows"}};
  struct Light {
    double theta_v, phi_v, theta_l, phi_l;
  };
  // Inside the eye the rays arrive refracted: up to ~40 degrees off the iris's normal.
  const Light lights[] = {{0, 0, 0, 0}, {30, 0, 25, 10}, {40, 0, 30, 180}, {35, 60, 40, 150}};
  double worst = 0.0, worst_naive = 0.0;
  for (const Patch& p : patches)
    for (const Light& c : lights) {
      const Vec3 v = direction(c.theta_v, c.phi_v), l = direction(c.theta_l, c.phi_l);
      const PatchMeans means = patch_means(iris, relief, frame, p.x, p.y, 0.4, v, l);
      const double error = means.model / means.brute_force - 1.0;
      const double naive = means.normal_map_only / means.brute_force - 1.0;
      std::cout << p.what << " view " << c.theta_v << "/" << c.phi_v << " light " << c.theta_l << "/" << c.phi_l
                << ": brute force " << means.brute_force << ", model " << means.model << " (" << 100 * error
                << " %), normal map alone " << 100 * naive << " %, flat " << 100 * (means.flat / means.brute_force - 1.0)
                << " %\n";
      EXPECT_LT(std::abs(error), 0.01) << p.what << " view " << c.theta_v << " light " << c.theta_l;
      worst = std::max(worst, std::abs(error));
      worst_naive = std::max(worst_naive, std::abs(naive));
    }
  std::cout << "worst: model " << 100 * worst << " %, normal map alone " << 100 * worst_naive << " %\n";
  // The masking and shadowing matter: without them the error is several times larger.
  EXPECT_GT(worst_naive, 2.0 * worst);
}

TEST(IrisRelief, AgreesWithTheTexture) {
  // Bright features raised, dark ones sunk: the correlation of reflectance and height over the
  // iris is positive, and the darkest 3 % (crypts, furrows, the ruff's pigment) lie low on
  // average, except the ruff's rim (s < 0.06), which is dark and raised.
  for (const auto preset : {render::IrisPreset::light, render::IrisPreset::dark}) {
    const render::ProceduralIris iris(preset, 7);
    std::vector<std::pair<double, double>> samples;  // (reflectance, height)
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 2000; ++j) {
        const double s = 0.06 + 0.88 * (i + 0.5) / 200.0, phi = 2 * pi * (j + 0.5) / 2000.0;
        samples.emplace_back(iris.relative_reflectance(s, phi), iris.relative_height(s, phi));
      }
    double ma = 0, mh = 0;
    for (const auto& [a, h] : samples) ma += a, mh += h;
    ma /= samples.size(), mh /= samples.size();
    double sah = 0, saa = 0, shh = 0;
    for (const auto& [a, h] : samples) sah += (a - ma) * (h - mh), saa += (a - ma) * (a - ma), shh += (h - mh) * (h - mh);
    const double correlation = sah / std::sqrt(saa * shh);
    std::sort(samples.begin(), samples.end());
    double dark_height = 0;
    const std::size_t dark = samples.size() * 3 / 100;
    for (std::size_t k = 0; k < dark; ++k) dark_height += samples[k].second;
    dark_height /= dark;
    std::cout << (preset == render::IrisPreset::light ? "light" : "dark") << ": correlation " << correlation
              << ", darkest 3 % at height " << dark_height << " (mean " << mh << ")\n";
    EXPECT_GT(correlation, 0.3);
    EXPECT_LT(dark_height, mh - 0.2);
    // The ruff: raised at the pupil's edge.
    double ruff = 0;
    for (int j = 0; j < 360; ++j) ruff += iris.relative_height(0.0, 2 * pi * j / 360.0) / 360.0;
    EXPECT_GT(ruff, mh + 0.2);
  }
}

TEST(IrisRelief, TheStromaKeepsItsVolumeAsThePupilChanges) {
  const render::ProceduralIris iris(render::IrisPreset::light, 3);
  const render::IrisRelief relief(iris, 0.15);
  const double ri = 6.0;
  for (const double rp : {1.5, 2.0, 3.0, 4.0}) {
    // The annulus's area times the thickness is the reference's (volume), within the clamp.
    const double factor = render::IrisRelief::thickness_factor(rp, ri);
    EXPECT_NEAR(factor * (ri * ri - rp * rp), ri * ri - 4.0, 1e-9) << rp;
    // The pattern follows s: the same (s, phi) has the same relative height, scaled.
    const auto frame = relief.frame(rp, ri);
    for (const double s : {0.1, 0.4, 0.8}) {
      const double r = rp + s * (ri - rp), phi = 1.3;
      EXPECT_NEAR(relief.height_mm(r * std::cos(phi), r * std::sin(phi), frame),
                  0.15 * factor * relief.relative_height(s, phi), 1e-12);
    }
  }
  EXPECT_EQ(render::IrisRelief::thickness_factor(5.9, 6.0), 2.0);  // clamped
}

TEST(IrisRelief, TheTableReproducesTheProceduralHeights) {
  // The table (the relief's definition) against the generator it samples, at random (s, phi)
  // off the grid, and exactly (to a float's rounding) at its nodes.
  for (const auto preset : {render::IrisPreset::light, render::IrisPreset::dark}) {
    const render::ProceduralIris iris(preset, 11);
    const render::IrisRelief relief(iris, 0.08);
    std::uint64_t state = 0x853c49e6748fea9bull;
    auto uniform = [&state] {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      return static_cast<double>(state >> 11) * 0x1.0p-53;
    };
    double sum2 = 0.0, range2 = 0.0;
    constexpr int n = 200000;
    std::vector<double> errors;
    for (int k = 0; k < n; ++k) {
      const double s = uniform(), phi = 2 * pi * uniform();
      const double exact = iris.relative_height(s, phi), error = relief.relative_height(s, phi) - exact;
      sum2 += error * error, range2 += exact * exact;
      errors.push_back(std::abs(error));
    }
    std::sort(errors.begin(), errors.end());
    const double rms = std::sqrt(sum2 / n), rms_height = std::sqrt(range2 / n);
    const double p99 = errors[n * 99 / 100], p999 = errors[n * 999 / 1000];
    std::cout << (preset == render::IrisPreset::light ? "light" : "dark") << ": table against the generator, rms "
              << rms << " (of heights of rms " << rms_height << "), 99 % within " << p99 << ", 99.9 % within " << p999
              << ", worst " << errors.back() << " (relative units; a crypt 1)\n";
    EXPECT_LT(rms, 0.003);
    EXPECT_LT(p99, 0.01);
    EXPECT_LT(p999, 0.03);
    for (int k = 0; k < 1000; ++k) {
      const int i = static_cast<int>(uniform() * (render::IrisRelief::radial_intervals + 1));
      const int j = static_cast<int>(uniform() * render::IrisRelief::angular_samples);
      const double s = static_cast<double>(i) / render::IrisRelief::radial_intervals;
      const double phi = 2 * pi * j / render::IrisRelief::angular_samples;
      EXPECT_NEAR(relief.relative_height(s, phi), iris.relative_height(s, phi), 1e-6) << s << " " << phi;
    }
  }
}

TEST(IrisRelief, TheGradientIsTheHeightsDerivative) {
  // The analytic gradient of the interpolant against central differences of the heights
  // (0.1 nm: within one cell but at a few cell edges), at random points over the iris, for
  // two pupils.
  const render::ProceduralIris iris(render::IrisPreset::light, 5);
  const render::IrisRelief relief(iris, 0.08);
  std::uint64_t state = 0xda3e39cb94b95bdbull;
  auto uniform = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  for (const double rp : {2.0, 3.5}) {
    const auto frame = relief.frame(rp, 6.0);
    int far = 0;
    constexpr int n = 20000;
    double worst_slope = 0.0;
    for (int k = 0; k < n; ++k) {
      const double r = rp + (6.0 - rp) * uniform(), phi = 2 * pi * uniform();
      const double x = r * std::cos(phi), y = r * std::sin(phi);
      const auto at = relief.sample(x, y, frame);
      EXPECT_EQ(at.height_mm, relief.height_mm(x, y, frame));
      constexpr double e = 1e-7;
      const Vec2 g((relief.height_mm(x + e, y, frame) - relief.height_mm(x - e, y, frame)) / (2 * e),
                   (relief.height_mm(x, y + e, frame) - relief.height_mm(x, y - e, frame)) / (2 * e));
      worst_slope = std::max(worst_slope, at.gradient.norm());
      if ((g - at.gradient).norm() > 1e-3 * (1.0 + at.gradient.norm())) ++far;
    }
    std::cout << "pupil " << rp << " mm: " << far << " of " << n << " gradients off the differences (cell edges), steepest slope "
              << worst_slope << "\n";
    EXPECT_LT(far, n / 1000) << rp;
  }
}

TEST(IrisRelief, SceneKeys) {
  eyeray::test_support::TempDir dir;
  // The image's path absolute: the scenes are parsed from text.
  auto messages = [&](std::string materials) {
    for (std::size_t at; (at = materials.find("iris.png")) != std::string::npos && materials[at - 1] == '"';)
      materials.replace(at, 8, (dir / "iris.png").string());
    return eyeray::test_support::refusal_messages(R"({"render": {"materials": )" + materials + "}}");
  };
  {
    eyeray::test_support::write_text(dir / "scene.json", R"({"render": {"materials": {"iris_relief_mm": 0.3}}})");
    const auto d = scene::load_scene_file(dir / "scene.json");
    EXPECT_TRUE(d.materials.iris_relief);
    EXPECT_EQ(d.materials.iris_relief_mm, 0.3);
  }
  auto m = messages(R"({"iris_relief_mm": 0.6})");
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m[0], "render.materials.iris_relief_mm = 0.6: must be in [0.0, 0.5]");
  m = messages(R"({"iris_relief": 1})");
  ASSERT_FALSE(m.empty());
  EXPECT_NE(m[0].find("render.materials.iris_relief = 1"), std::string::npos) << m[0];
  // An image texture has no relief: asking for it is refused, turning it off is not.
  std::vector<std::uint16_t> pixels(64 * 8, 1000);
  eyeray::io::write_png_gray(dir / "iris.png", 64, 8, 16, pixels);
  m = messages(R"({"iris_texture": "image", "iris_image": "iris.png", "iris_relief": true})");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], "render.materials.iris_relief = true: only allowed with a procedural iris_texture (\"light\" or \"dark\"), not \"image\"");
  m = messages(R"({"iris_texture": "image", "iris_image": "iris.png", "iris_relief_mm": 0.2})");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_TRUE(messages(R"({"iris_texture": "image", "iris_image": "iris.png", "iris_relief": false})").empty());
}

}  // namespace
