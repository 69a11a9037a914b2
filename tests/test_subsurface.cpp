// The sclera's random walk (render/subsurface.hpp) against independent references:
// - the total diffuse reflectance of an index-matched semi-infinite medium with isotropic
//   scattering at normal incidence, R = 1 - H(1) sqrt(1 - albedo), Chandrasekhar's H-function
//   solved here from its integral equation (Chandrasekhar, "Radiative Transfer", 1950, ch. V);
// - the singly scattered reflectance of the same medium with Henyey-Greenstein anisotropy,
//   R_1 = 2 pi albedo int_0^1 p(-mu) mu / (1 + mu) dmu, a closed integral (exact for any g);
// - energy balance in a slab with absorption, a coat and a dark floor: reflected + absorbed
//   weight = 1;
// - reciprocity of the coated slab's BRDF: f(i, o) = f(o, i), each estimated by walks
//   started from one side with next-event estimation of the other direction through the flat
//   surface;
// - the diffusion inversion of the defaults (round trip) and the default medium's measured
//   diffuse albedo against sclera_albedo.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "eyeray/core/rng.hpp"
#include "eyeray/render/subsurface.hpp"

namespace {

using eyeray::core::Pcg32;
using eyeray::core::Vec3;
using namespace eyeray::render;

struct Estimate {
  double mean = 0.0, se = 0.0;
};
struct Tally {
  double sum = 0.0, sum2 = 0.0;
  long n = 0;
  void add(double v) {
    sum += v;
    sum2 += v * v;
    ++n;
  }
  Estimate estimate() const {
    const double mean = sum / n;
    return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean) / (n - 1))};
  }
};

/// Gauss-Legendre nodes and weights on [0, 1] (Newton on P_n).
void gauss_legendre01(int n, std::vector<double>& x, std::vector<double>& w) {
  x.resize(n);
  w.resize(n);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = 0.0;
      for (int k = 1; k <= n; ++k) {
        const double p2 = p1;
        p1 = p0;
        p0 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p2) / k;
      }
      dp = n * (z * p0 - p1) / (z * z - 1.0);
      const double dz = p0 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[i] = 0.5 * (1.0 - z);
    w[i] = 1.0 / ((1.0 - z * z) * dp * dp);  // 2 / ((1 - z^2) P'^2), halved for [0, 1]
  }
}

/// Chandrasekhar's H-function for isotropic scattering of albedo a < 1, from
///   1 / H(mu) = sqrt(1 - a) + (a / 2) int_0^1 mu' H(mu') / (mu + mu') dmu'
/// iterated to convergence on 200 Gauss-Legendre nodes.
struct HFunction {
  double a;
  std::vector<double> x, w, h;
  explicit HFunction(double albedo) : a(albedo) {
    gauss_legendre01(200, x, w);
    h.assign(x.size(), 1.0);
    for (int it = 0; it < 20000; ++it) {
      std::vector<double> next(x.size());
      double change = 0.0;
      for (std::size_t i = 0; i < x.size(); ++i) {
        next[i] = at(x[i]);
        change = std::max(change, std::abs(next[i] - h[i]));
      }
      h = next;
      if (change < 1e-15) break;
    }
  }
  double at(double mu) const {
    double s = 0.0;
    for (std::size_t j = 0; j < x.size(); ++j) s += w[j] * x[j] * h[j] / (mu + x[j]);
    return 1.0 / (std::sqrt(1.0 - a) + 0.5 * a * s);
  }
  double moment0() const {
    double s = 0.0;
    for (std::size_t j = 0; j < x.size(); ++j) s += w[j] * h[j];
    return s;
  }
};

/// Walks into a slab from its surface at normal incidence (coat index 1: no Fresnel).
template <class Score>
Estimate slab_walks(const ScatteringMedium& m, double coat_index, double thickness, long n, std::uint64_t seed,
                    Score&& score) {
  Tally t;
  const SlabBoundary slab{thickness};
  for (long i = 0; i < n; ++i) {
    Pcg32 rng(seed, 0, static_cast<std::uint64_t>(i), 0);
    const WalkEnd end = random_walk(m, coat_index, slab, Vec3::Zero(), Vec3(0, 0, -1), rng, [](auto&&...) {});
    t.add(score(end));
  }
  return t.estimate();
}

// The H solver against Chandrasekhar's exact zeroth moment, int_0^1 H dmu = 2 (1 - sqrt(1 - a)) / a.
TEST(Subsurface, ChandrasekharHFunctionHasItsExactMoment) {
  for (const double a : {0.5, 0.9, 0.99})
    EXPECT_NEAR(HFunction(a).moment0(), 2.0 * (1.0 - std::sqrt(1.0 - a)) / a, 1e-9) << a;
}

TEST(Subsurface, SemiInfiniteIsotropicReflectanceMatchesChandrasekhar) {
  for (const double a : {0.5, 0.9, 0.99}) {
    const ScatteringMedium m{1.0 - a, a, 0.0, 1.0};  // mu_t = 1 per mm
    const double expected = 1.0 - HFunction(a).at(1.0) * std::sqrt(1.0 - a);
    const Estimate r = slab_walks(m, 1.0, INFINITY, 400000, 11, [](const WalkEnd& e) { return e.exited ? e.weight : 0.0; });
    std::cout << "albedo " << a << ": walk " << r.mean << " +- " << r.se << ", Chandrasekhar " << expected << "\n";
    EXPECT_LT(std::abs(r.mean - expected), 4.0 * r.se + 1e-4) << a;
  }
}

TEST(Subsurface, SinglyScatteredReflectanceWithAnisotropyMatchesTheIntegral) {
  for (const double g : {0.6, -0.3, 0.0}) {
    const double a = 0.8;
    const ScatteringMedium m{1.0 - a, a, g, 1.0};
    double expected = 0.0;
    constexpr int k = 200000;
    for (int i = 0; i < k; ++i) {
      const double mu = (i + 0.5) / k;
      expected += 2.0 * M_PI * a * henyey_greenstein(-mu, g) * mu / (1.0 + mu) / k;
    }
    const Estimate r = slab_walks(m, 1.0, INFINITY, 400000, 21,
                                  [](const WalkEnd& e) { return e.exited && e.scatterings == 1 ? e.weight : 0.0; });
    std::cout << "g " << g << ": single scattering " << r.mean << " +- " << r.se << ", integral " << expected << "\n";
    EXPECT_LT(std::abs(r.mean - expected), 4.0 * r.se + 1e-5) << g;
  }
}

TEST(Subsurface, ReflectedPlusAbsorbedIsOneInACoatedSlab) {
  // A 0.5 mm slab of albedo 0.95 (mu_t 10 per mm, g 0.5), index 1.38 under the tear film,
  // over an absorbing floor; the walk starts inside, just past the coat.
  const ScatteringMedium m{0.5, 9.5, 0.5, 1.38};
  const Estimate total = slab_walks(m, 1.337, 0.5, 200000, 31,
                                    [](const WalkEnd& e) { return (e.exited ? e.weight : 0.0) + e.absorbed; });
  const Estimate reflected = slab_walks(m, 1.337, 0.5, 200000, 31, [](const WalkEnd& e) { return e.exited ? e.weight : 0.0; });
  std::cout << "reflected " << reflected.mean << ", reflected + absorbed " << total.mean << " +- " << total.se << "\n";
  EXPECT_LT(std::abs(total.mean - 1.0), 4.0 * total.se + 1e-6);
  EXPECT_GT(reflected.mean, 0.2);
}

/// The coated slab's BRDF f(i, o) (per sr) by walks entering along the refraction of the
/// direction towards o, with next-event estimation at each vertex of a directional light
/// from i through the flat surface:
///   f = (1 - F_o)(1 - F_i) / (n^2 cos_i') E[sum_v W_v p(w_in . w_i') exp(-mu_t z_v / cos_i')],
/// w_i' the refracted direction of i inside (cos_i' its cosine), z_v the vertex's depth.
Estimate slab_brdf(const ScatteringMedium& m, double coat, double thickness, const Vec3& i, const Vec3& o, long n,
                   std::uint64_t seed) {
  const auto inside_of = [&](const Vec3& w) { return *refract(-w, Vec3::UnitZ(), 1.0 / m.index); };
  const Vec3 w_i = -inside_of(i);  // pointing up, towards the light
  const Vec3 start = inside_of(o);
  const double ti = 1.0 - fresnel_dielectric(i.z(), 1.0, coat), to = 1.0 - fresnel_dielectric(o.z(), 1.0, coat);
  const double scale = ti * to / (m.index * m.index * w_i.z());
  const SlabBoundary slab{thickness};
  Tally t;
  for (long k = 0; k < n; ++k) {
    Pcg32 rng(seed, 1, static_cast<std::uint64_t>(k), 0);
    double sum = 0.0;
    random_walk(m, coat, slab, Vec3::Zero(), start, rng, [&](const Vec3& v, const Vec3& w_in, double weight) {
      sum += weight * henyey_greenstein(w_in.dot(w_i), m.anisotropy) * std::exp(-m.extinction_per_mm() * -v.z() / w_i.z());
    });
    t.add(scale * sum);
  }
  return t.estimate();
}

TEST(Subsurface, CoatedSlabBrdfIsReciprocal) {
  const ScatteringMedium m{0.3, 6.0, 0.4, 1.38};
  const Vec3 i = Vec3(0.8, 0.0, 0.6), o = Vec3(-0.1, 0.3, std::sqrt(1.0 - 0.1));
  for (const double thickness : {0.4, static_cast<double>(INFINITY)}) {
    const Estimate a = slab_brdf(m, 1.337, thickness, i, o, 200000, 41);
    const Estimate b = slab_brdf(m, 1.337, thickness, o, i, 200000, 42);
    std::cout << "thickness " << thickness << ": f(i, o) " << a.mean << " +- " << a.se << ", f(o, i) " << b.mean
              << " +- " << b.se << "\n";
    EXPECT_LT(std::abs(a.mean - b.mean), 4.0 * std::hypot(a.se, b.se)) << thickness;
  }
}

TEST(Subsurface, DiffusionInversionRoundTripsAndTheDefaultAlbedo) {
  const double f_dr = internal_diffuse_reflectance(1.38, 1.337);
  EXPECT_GT(f_dr, 0.4);  // mostly total internal reflection: 1 - (1 - F_avg) / n^2
  for (const double target : {0.05, 0.42, 0.8, 0.99}) {
    const double a = reduced_albedo_for_reflectance(target, f_dr);
    EXPECT_NEAR(diffusion_reflectance(a, f_dr), target, 1e-12);
  }
  // The default medium: its diffuse albedo at normal incidence (after the coat's entry),
  // measured by the walk, thick and at the default thickness over the dark floor.
  const MaterialParameters defaults;
  const ScatteringMedium m = sclera_medium(defaults);
  const double thickness = defaults.sclera_scattering.thickness_mm;
  const Estimate thick = slab_walks(m, 1.337, INFINITY, 200000, 51, [](const WalkEnd& e) { return e.exited ? e.weight : 0.0; });
  const Estimate thin = slab_walks(m, 1.337, thickness, 200000, 52, [](const WalkEnd& e) { return e.exited ? e.weight : 0.0; });
  std::cout << "default medium: mu_a " << m.absorption_per_mm << ", mu_s " << m.scattering_per_mm
            << " per mm; diffuse albedo thick " << thick.mean << " +- " << thick.se << ", " << thickness << " mm "
            << thin.mean << " +- " << thin.se << " (sclera_albedo " << defaults.sclera_albedo << ")\n";
  EXPECT_NEAR(thick.mean, defaults.sclera_albedo, 0.05);
  EXPECT_NEAR(thin.mean, defaults.sclera_albedo, 0.08);
  EXPECT_LT(thin.mean, thick.mean);
}

}  // namespace

namespace {
// The sclera's shell as thick as the eyeball and without absorption: with the corneal ball
// moved far away every walk entering at the back leaves it again (energy conservation of the
// shell's walk), and with the dark uvea 0.6 mm down many are absorbed. (With the eye's own
// corneal ball 1.8 % of these conservative walks wander into it and are absorbed.)
TEST(Subsurface, ConservativeShellReturnsEveryWalk) {
  const ScatteringMedium m{0.0, 5.0, 0.0, 1.38};
  for (const double inner : {0.0, 11.4}) {
    const ScleraShell shell{Vec3::Zero(), 12.0, inner, Vec3(0, 0, 500), 1.0};
    Tally exited, steps;
    for (long k = 0; k < 20000; ++k) {
      Pcg32 rng(61, 0, static_cast<std::uint64_t>(k), 0);
      const Vec3 p(0, 0, -12.0), w = Vec3(0.3, 0.1, 1.0).normalized();
      const WalkEnd e = random_walk(m, 1.337, shell, p, w, rng, [](auto&&...) {});
      exited.add(e.exited ? e.weight : 0.0);
      steps.add(e.scatterings);
      if (e.exited) {
        EXPECT_NEAR(e.point.norm(), 12.0, 1e-9);
        EXPECT_GT(e.direction.dot(e.normal), 0.0);
      }
    }
    std::cout << "inner radius " << inner << ": exited " << exited.estimate().mean << ", scatterings "
              << steps.estimate().mean << "\n";
    if (inner == 0.0) EXPECT_GT(exited.estimate().mean, 0.999);
    else EXPECT_LT(exited.estimate().mean, 0.95);
  }
}
}  // namespace
