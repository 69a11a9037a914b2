// Chi-square goodness-of-fit tests of every sampling routine against its stated density
// (bin probabilities integrated numerically from the density, not from the sampler's
// inversion), with fixed seeds and a Bonferroni-corrected significance level; plus the
// geometric check that every solid-angle sample of a sphere actually hits it.
#include <gtest/gtest.h>

#include <functional>

#include "eyeray/core/rng.hpp"
#include "eyeray/core/sobol.hpp"
#include "eyeray/render/sampling.hpp"
#include "statistics.hpp"

namespace {

using eyeray::core::Pcg32;
using eyeray::core::Vec2;
using eyeray::core::Vec3;
using namespace eyeray::render;
using eyeray::test_statistics::chi_square_p;

constexpr int kTests = 22;                       // chi-square tests in this file
constexpr double kAlpha = 0.01 / kTests;         // family-wise 1 % (Bonferroni)

/// Simpson's rule.
double integrate(const std::function<double(double)>& f, double a, double b, int n = 2000) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0;
}

/// Samples directions, bins them by (cos theta, phi) over cos theta in [c_lo, 1] (samples
/// below c_lo land in an extra bin whose expected probability is the density's mass there)
/// and tests them against a density that depends on cos theta only (per steradian).
double direction_test(const std::function<Vec3(const Vec2&)>& sample,
                      const std::function<double(double)>& pdf_of_cos, std::uint64_t seed,
                      double c_lo = -1.0) {
  constexpr int n_cos = 40, n_phi = 16, n = 400000;
  std::vector<double> observed(n_cos * n_phi + 1, 0.0), probability(n_cos * n_phi + 1, 0.0);
  Pcg32 rng(seed, 0, 0, 0);
  for (int i = 0; i < n; ++i) {
    const Vec3 d = sample({rng.next_double(), rng.next_double()});
    EXPECT_NEAR(d.norm(), 1.0, 1e-12);
    const double c = std::clamp(d.z(), -1.0, 1.0 - 1e-16);
    if (c < c_lo) {
      observed[n_cos * n_phi] += 1.0;
      continue;
    }
    double phi = std::atan2(d.y(), d.x());
    if (phi < 0.0) phi += 2.0 * M_PI;
    const int ic = std::min(n_cos - 1, static_cast<int>((c - c_lo) / (1.0 - c_lo) * n_cos));
    const int ip = std::min(n_phi - 1, static_cast<int>(phi / (2.0 * M_PI) * n_phi));
    observed[ic * n_phi + ip] += 1.0;
  }
  for (int ic = 0; ic < n_cos; ++ic) {
    const double c0 = c_lo + (1.0 - c_lo) * ic / n_cos, c1 = c_lo + (1.0 - c_lo) * (ic + 1) / n_cos;
    // d(omega) = d(cos) d(phi): probability of the bin = (2 pi / n_phi) * int pdf d(cos).
    const double p = (2.0 * M_PI / n_phi) * integrate(pdf_of_cos, c0, c1);
    for (int ip = 0; ip < n_phi; ++ip) probability[ic * n_phi + ip] = p;
  }
  // (up to just below c_lo: a density may jump there)
  if (c_lo > -1.0)
    probability[n_cos * n_phi] = 2.0 * M_PI * integrate(pdf_of_cos, -1.0, c_lo - 1e-12 * (1.0 + c_lo));
  double total_p = 0.0;
  for (const double p : probability) total_p += p;
  EXPECT_NEAR(total_p, 1.0, 1e-6);  // the stated density is normalised
  return chi_square_p(observed, probability, n);
}

TEST(Sampling, CosineHemisphere) {
  const double p = direction_test(sample_cosine_hemisphere,
                                  [](double c) { return cosine_hemisphere_pdf(c); }, 1);
  EXPECT_GT(p, kAlpha);
}

TEST(Sampling, UniformCone) {
  int seed = 10;
  for (const double cos_max : {0.99, 0.5, -0.3}) {
    // Binned over the cone itself, where the density is constant (its jump at cos_max is a
    // bin edge); the extra bin below must stay empty.
    const double p = direction_test(
        [&](const Vec2& u) { return sample_uniform_cone(u, cos_max); },
        [&](double c) { return uniform_cone_pdf(c, cos_max); }, ++seed, cos_max);
    EXPECT_GT(p, kAlpha) << "cos_max " << cos_max;
  }
}

TEST(Sampling, PowerCosineLedLobe) {
  int seed = 20;
  for (const double m : {1.0, 8.755, 60.0}) {
    const double p = direction_test([&](const Vec2& u) { return sample_power_cosine(u, m); },
                                    [&](double c) { return power_cosine_pdf(c, m); }, ++seed);
    EXPECT_GT(p, kAlpha) << "m " << m;
  }
}

// The Henyey-Greenstein phase function of the sclera's medium, binned over the whole sphere
// of directions (cos theta from -1 to 1), forward, backward, isotropic and strongly forward.
TEST(Sampling, HenyeyGreensteinPhaseFunction) {
  int seed = 50;
  for (const double g : {0.0, 0.5, -0.7, 0.95}) {
    const double p = direction_test([&](const Vec2& u) { return sample_henyey_greenstein(u, g); },
                                    [&](double c) { return henyey_greenstein(c, g); }, ++seed);
    EXPECT_GT(p, kAlpha) << "g " << g;
  }
  // Normalised, and isotropic at g = 0.
  EXPECT_NEAR(henyey_greenstein(0.3, 0.0), 1.0 / (4.0 * M_PI), 1e-15);
}

TEST(Sampling, ConcentricDiscIsUniform) {
  // Equal-area bins: r^2 and phi uniform.
  constexpr int n_r = 20, n_phi = 20, n = 400000;
  std::vector<double> observed(n_r * n_phi, 0.0), probability(n_r * n_phi, 1.0 / (n_r * n_phi));
  Pcg32 rng(30, 0, 0, 0);
  for (int i = 0; i < n; ++i) {
    const Vec2 d = sample_concentric_disc({rng.next_double(), rng.next_double()});
    ASSERT_LE(d.squaredNorm(), 1.0 + 1e-12);
    double phi = std::atan2(d.y(), d.x());
    if (phi < 0.0) phi += 2.0 * M_PI;
    const int ir = std::min(n_r - 1, static_cast<int>(d.squaredNorm() * n_r));
    const int ip = std::min(n_phi - 1, static_cast<int>(phi / (2.0 * M_PI) * n_phi));
    observed[ir * n_phi + ip] += 1.0;
  }
  EXPECT_GT(chi_square_p(observed, probability, n), kAlpha);
}

// The concentric mapping (Shirley & Chiu 1997) written here with libm's sin and cos: the
// renderer's series evaluation agrees to 1e-11 everywhere on a fine grid.
TEST(Sampling, ConcentricDiscMatchesTheClosedForm) {
  double worst = 0.0;
  for (int i = 0; i <= 400; ++i)
    for (int j = 0; j <= 400; ++j) {
      const double ux = std::min(i / 400.0, 1.0 - 1e-16), uy = std::min(j / 400.0, 1.0 - 1e-16);
      const double a = 2.0 * ux - 1.0, b = 2.0 * uy - 1.0;
      Vec2 expected = Vec2::Zero();
      if (a != 0.0 || b != 0.0) {
        const bool first = std::abs(a) > std::abs(b);
        const double r = first ? a : b;
        const double phi = first ? M_PI / 4.0 * (b / a) : M_PI / 2.0 - M_PI / 4.0 * (a / b);
        expected = Vec2(r * std::cos(phi), r * std::sin(phi));
      }
      worst = std::max(worst, (sample_concentric_disc({ux, uy}) - expected).norm());
    }
  EXPECT_LT(worst, 1e-11);
}

TEST(Sampling, SphereBySolidAngleHitsTheSphereUniformlyInItsCone) {
  int seed = 40;
  for (const double distance : {1.5, 10.0, 200.0}) {
    const Vec3 from(0.3, -0.2, 0.1), centre = from + distance * Vec3(0.48, 0.6, 0.64);
    const double radius = 1.0;
    const Vec3 axis = (centre - from).normalized();
    Vec3 t, b;
    orthonormal_basis(axis, t, b);
    const double cos_max = std::sqrt(1.0 - 1.0 / (distance * distance));
    const double p = direction_test(
        [&](const Vec2& u) {
          const SphereDirection s = sample_sphere_solid_angle(from, centre, radius, u);
          // Every sample hits the sphere (independent ray-sphere test)...
          const Vec3 oc = from - centre;
          const double bq = s.direction.dot(oc), disc = bq * bq - (oc.squaredNorm() - radius * radius);
          EXPECT_GE(disc, -1e-9);
          EXPECT_NEAR(s.pdf, uniform_cone_pdf(1.0, cos_max), 1e-9 * s.pdf);
          // ...and is binned in the frame of the cone's axis.
          return Vec3(s.direction.dot(t), s.direction.dot(b), s.direction.dot(axis));
        },
        [&](double c) { return uniform_cone_pdf(c, cos_max); }, ++seed, cos_max);
    EXPECT_GT(p, kAlpha) << "distance " << distance;
  }
}

TEST(Sampling, Pcg32StreamsAreUniform) {
  constexpr int bins = 256, n = 256000;
  std::vector<double> observed(bins, 0.0), probability(bins, 1.0 / bins);
  // One number from each of many streams keyed by pixel: what the renderer does.
  for (int i = 0; i < n; ++i) {
    Pcg32 rng(7, 0, static_cast<std::uint64_t>(i), 0);
    observed[static_cast<int>(rng.next_double() * bins)] += 1.0;
  }
  EXPECT_GT(chi_square_p(observed, probability, n), kAlpha);
  // Same key, same numbers; another key, other numbers.
  Pcg32 a(1, 2, 3, 4), b(1, 2, 3, 4), c(1, 2, 3, 5);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_uint();
    EXPECT_EQ(x, b.next_uint());
    EXPECT_NE(x, c.next_uint());
  }
}

TEST(Sampling, ChiSquareHarnessRejectsAWrongDensity) {
  // The harness must be able to fail: cosine-weighted samples against a uniform density.
  const double p = direction_test(sample_cosine_hemisphere,
                                  [](double c) { return c >= 0.0 ? 1.0 / (2.0 * M_PI) : 0.0; }, 99,
                                  0.0);
  EXPECT_LT(p, 1e-6);
}

// The pixel and lens samples: the table form of Sobol dimension 1 equals the bit loop; every
// power-of-two prefix of a scrambled set is a (0, k, 2)-net (each elementary interval of
// area 2^-k holds exactly one point), the property that makes the pixel filter and the lens
// stratified; and the sets are uniform over many pixels (chi-square, both dimensions).
TEST(Sampling, OwenScrambledSobolIsANetAndUniform) {
  Pcg32 rng(11, 0, 0, 0);
  for (int i = 0; i < 100000; ++i) {
    const std::uint32_t v = rng.next_uint();
    ASSERT_EQ(eyeray::core::sobol_dimension1(v), eyeray::core::sobol_dimension1_reference(v));
    ASSERT_EQ(eyeray::core::reverse_bits(v), eyeray::core::reverse_bits_reference(v));
  }
  for (std::uint64_t pixel : {0ull, 17ull, 123456ull}) {
    const eyeray::core::OwenSobol2D set(5, pixel, 1);
    for (int k = 1; k <= 8; ++k) {
      const int n = 1 << k;
      for (int a = 0; a <= k; ++a) {
        const int nx = 1 << a, ny = 1 << (k - a);
        std::vector<int> count(n, 0);
        for (int i = 0; i < n; ++i) {
          const Vec2 u = set.at(static_cast<std::uint32_t>(i));
          ASSERT_TRUE(u.x() >= 0.0 && u.x() < 1.0 && u.y() >= 0.0 && u.y() < 1.0);
          ++count[static_cast<int>(u.y() * ny) * nx + static_cast<int>(u.x() * nx)];
        }
        for (int c : count) ASSERT_EQ(c, 1) << "pixel " << pixel << ", 2^" << k << " points, " << nx << " x " << ny;
      }
    }
  }
  // Uniformity: 13 samples (not a power-of-two-aligned full set) of each of 20000 pixels.
  for (int dim = 0; dim < 2; ++dim) {
    constexpr int bins = 64;
    std::vector<double> observed(bins, 0.0), probability(bins, 1.0 / bins);
    double total = 0.0;
    for (std::uint64_t pixel = 0; pixel < 20000; ++pixel) {
      const eyeray::core::OwenSobol2D set(9, pixel, 0);
      for (std::uint32_t i = 0; i < 13; ++i) {
        const Vec2 u = set.at(i);
        observed[static_cast<int>((dim == 0 ? u.x() : u.y()) * bins)] += 1.0;
        total += 1.0;
      }
    }
    EXPECT_GT(chi_square_p(observed, probability, total), kAlpha) << "dimension " << dim;
  }
}

// Padding (the renderer's per-vertex sets, settings.padded_sobol): the sets of one pixel for
// different dimension pairs, taken at the same sample index, must be independent, so that a
// sample's lens point, bounce direction and LED points are not correlated with its pixel
// point. Joint chi-square of (pair 0's x, pair k's x) and (pair 0's y, pair k's y) over the
// first 16 samples of 4000 pixels (8 x 8 bins); and each padded pair's first 16 points are a
// (0, 4, 2)-net (one point in each 4 x 4 cell).
TEST(Sampling, PaddedOwenSobolPairsAreIndependent) {
  for (std::uint64_t pair : {2ull, 7ull}) {
    for (int dim = 0; dim < 2; ++dim) {
      constexpr int bins = 8;
      std::vector<double> observed(bins * bins, 0.0), probability(bins * bins, 1.0 / (bins * bins));
      double total = 0.0;
      for (std::uint64_t pixel = 0; pixel < 4000; ++pixel) {
        const eyeray::core::OwenSobol2D base(21, pixel, 0), padded(21, pixel, pair);
        for (std::uint32_t i = 0; i < 16; ++i) {
          const Vec2 a = base.at(i), b = padded.at(i);
          const double ua = dim == 0 ? a.x() : a.y(), ub = dim == 0 ? b.x() : b.y();
          observed[static_cast<int>(ua * bins) * bins + static_cast<int>(ub * bins)] += 1.0;
          total += 1.0;
        }
        if (pixel < 50 && dim == 0) {
          std::vector<int> count(16, 0);
          for (std::uint32_t i = 0; i < 16; ++i) {
            const Vec2 u = padded.at(i);
            ++count[static_cast<int>(u.y() * 4) * 4 + static_cast<int>(u.x() * 4)];
          }
          for (int c : count) ASSERT_EQ(c, 1) << "pair " << pair << ", pixel " << pixel;
        }
      }
      EXPECT_GT(chi_square_p(observed, probability, total), kAlpha) << "pair " << pair << ", dimension " << dim;
    }
  }
  // The harness sees a correlation of this size: pair 0's x against itself shifted by a
  // quarter (a dependent "padding") is rejected.
  std::vector<double> observed(64, 0.0), probability(64, 1.0 / 64);
  double total = 0.0;
  for (std::uint64_t pixel = 0; pixel < 4000; ++pixel) {
    const eyeray::core::OwenSobol2D base(21, pixel, 0);
    for (std::uint32_t i = 0; i < 16; ++i) {
      const double ua = base.at(i).x(), ub = std::fmod(ua + 0.25, 1.0);
      observed[static_cast<int>(ua * 8) * 8 + static_cast<int>(ub * 8)] += 1.0;
      total += 1.0;
    }
  }
  EXPECT_LT(chi_square_p(observed, probability, total), kAlpha);
}

}  // namespace
