// Materials against independent computations: the tear film's index against its tabulated
// dispersion; the hemispherical Fresnel average against a
// Simpson quadrature and its closed-form limit; the sclera's coated diffuse BSDF is
// reciprocal, its directional albedo (by quadrature) is F + albedo (1 - F) — 1 for a white
// base (a white furnace) — and the weights of its cosine sampling average to the diffuse
// albedo (Monte Carlo within 4 standard errors); the image iris texture is normalised to
// mean 1, bilinear and periodic in angle.
#include <gtest/gtest.h>

#include <cmath>

#include "eyeray/core/rng.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/render/sampling.hpp"

namespace {

using namespace eyeray::render;

double simpson_fresnel_average(double n) {
  const int m = 20000;  // even
  double sum = 0.0;
  for (int i = 0; i <= m; ++i) {
    const double mu = static_cast<double>(i) / m;
    const double w = (i == 0 || i == m) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    sum += w * fresnel_dielectric(mu, 1.0, n) * mu;
  }
  return 2.0 * sum / (3.0 * m);
}

// The tear film's dispersion against the indices nir-optics.md section 4 tabulates from the
// same Cauchy coefficients (to 4 decimals), and against Patel & Tutchenko's measured mean of
// human tears in visible light, 1.337 (within 0.003 at the sodium line).
TEST(Materials, TearFilmIndexFollowsItsCauchyFit) {
  EXPECT_NEAR(tear_film_index_at(589.0), 1.3347, 5e-5);
  EXPECT_NEAR(tear_film_index_at(850.0), 1.3288, 5e-5);
  EXPECT_NEAR(tear_film_index_at(940.0), 1.3277, 5e-5);
  EXPECT_NEAR(tear_film_index_at(589.0), 1.337, 3e-3);
  // Normal dispersion: the index falls with the wavelength over the whole sensor range.
  for (double nm = 380.0; nm < 1100.0; nm += 10.0) EXPECT_LT(tear_film_index_at(nm + 10.0), tear_film_index_at(nm)) << nm;
  EXPECT_EQ(tear_film_index_default, tear_film_index_at(850.0));
}

TEST(Materials, FresnelHemisphericalAverage) {
  for (const double n : {1.0, 1.2, 1.337, 1.5, 2.0})
    EXPECT_NEAR(fresnel_hemispherical_average(n), simpson_fresnel_average(n), 1e-9) << n;
  EXPECT_NEAR(fresnel_hemispherical_average(1.0), 0.0, 1e-15);
  // Published value for glass, n = 1.5: 0.0918 (e.g. d'Eon & Irving 2011, Table 1 of
  // hemispherical Fresnel reflectance).
  EXPECT_NEAR(fresnel_hemispherical_average(1.5), 0.0918, 5e-4);
}

/// Directional albedo by quadrature over the outgoing hemisphere (in cos_o, azimuth is
/// trivial; k midpoints): F(cos_i) + int f_d cos_o dw.
double albedo_by_quadrature(const CoatedDiffuse& m, double ci, int k) {
  double integral = 0.0;
  for (int i = 0; i < k; ++i) {
    const double co = (i + 0.5) / k;
    integral += m.diffuse_brdf(ci, co) * co * 2.0 * M_PI / k;
  }
  return m.specular_reflectance(ci) + integral;
}

TEST(Materials, CoatedDiffuseIsReciprocalAndConservesEnergy) {
  for (const double albedo : {1.0, 0.6, 0.0}) {
    const CoatedDiffuse m(albedo, 1.337);
    for (const double ci : {1.0, 0.7, 0.3, 0.05}) {
      EXPECT_NEAR(m.diffuse_brdf(ci, 0.4), m.diffuse_brdf(0.4, ci), 1e-15);
      EXPECT_EQ(m.diffuse_brdf_from_reflectance(m.specular_reflectance(ci), 0.4), m.diffuse_brdf(ci, 0.4));
      const double total = albedo_by_quadrature(m, ci, 200000);
      EXPECT_NEAR(total, m.directional_albedo(ci), 1e-8);
      EXPECT_NEAR(total, m.specular_reflectance(ci) + albedo * (1.0 - m.specular_reflectance(ci)), 1e-8);
      if (albedo == 1.0) {
        EXPECT_NEAR(total, 1.0, 1e-8) << "white furnace, cos_i " << ci;
      }
      EXPECT_LE(total, 1.0 + 1e-12);
    }
  }
}

// A textured point (the sclera with its frontal image): albedo x texture, clamped to [0, 1],
// keeps the coat, reciprocity and energy conservation, by quadrature as above.
TEST(Materials, TexturedCoatedDiffuseStaysReciprocalAndConservesEnergy) {
  const CoatedDiffuse base(0.6, 1.337);
  for (const double texture : {0.0, 0.5, 1.0, 1.6, 2.5, 40.0}) {
    const CoatedDiffuse m = base.textured(texture);
    EXPECT_DOUBLE_EQ(m.albedo(), std::min(1.0, 0.6 * texture));
    EXPECT_EQ(m.coat_index(), base.coat_index());
    for (const double ci : {1.0, 0.5, 0.08}) {
      EXPECT_EQ(m.specular_reflectance(ci), base.specular_reflectance(ci));
      EXPECT_NEAR(m.diffuse_brdf(ci, 0.3), m.diffuse_brdf(0.3, ci), 1e-15);
      const double total = albedo_by_quadrature(m, ci, 100000);
      EXPECT_LE(total, 1.0 + 1e-7) << "texture " << texture << ", cos_i " << ci;
      if (0.6 * texture >= 1.0) EXPECT_NEAR(total, 1.0, 1e-7) << "clamped to a white base";
    }
  }
}

TEST(Materials, CosineSamplingWeightsAverageToTheDiffuseAlbedo) {
  const CoatedDiffuse m(0.8, 1.337);
  eyeray::core::Pcg32 rng(7, 0, 0, 0);
  for (const double ci : {0.9, 0.2}) {
    const int n = 400000;
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < n; ++i) {
      const auto w = sample_cosine_hemisphere({rng.next_double(), rng.next_double()});
      const double weight = m.diffuse_sample_weight(ci, w.z());
      sum += weight;
      sum2 += weight * weight;
    }
    const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
    const double expected = 0.8 * (1.0 - m.specular_reflectance(ci));
    EXPECT_LT(std::abs(mean - expected), 4.0 * se) << ci;  // two cases: 4 se is ~1e-4 false alarms
  }
}

TEST(Materials, ImageIrisTextureIsNormalisedBilinearAndPeriodic) {
  MaterialParameters p;
  p.iris_texture = "image";
  p.iris_image_width = 4;
  p.iris_image_height = 2;
  p.iris_image = {0.2f, 0.4f, 0.6f, 0.8f, 0.2f, 0.4f, 0.6f, 0.8f};  // mean 0.5
  const IrisTexture t(p);
  // Texel centres: angle (i + 0.5) / 4 of a turn, radius (j + 0.5) / 2.
  EXPECT_NEAR(t.relative_reflectance(0.25, 2.0 * M_PI * 0.125), 0.4, 1e-6);  // float texels
  EXPECT_NEAR(t.relative_reflectance(0.75, 2.0 * M_PI * 0.375), 0.8, 1e-6);  // float texels
  // Halfway between texels 1 and 2, and across the seam between texel 3 and texel 0.
  EXPECT_NEAR(t.relative_reflectance(0.25, 2.0 * M_PI * 0.5), 1.0, 1e-6);  // float texels
  EXPECT_NEAR(t.relative_reflectance(0.25, 0.0), 1.0, 1e-6);  // float texels
  EXPECT_NEAR(t.relative_reflectance(0.25, 2.0 * M_PI), 1.0, 1e-6);  // float texels
  EXPECT_NEAR(t.relative_reflectance(0.25, -2.0 * M_PI * 0.875), 0.4, 1e-6);  // float texels
  p.iris_image.assign(8, 0.0f);
  EXPECT_THROW(IrisTexture{p}, std::invalid_argument);
  p.iris_texture = "green";
  EXPECT_THROW(IrisTexture{p}, std::invalid_argument);
}

}  // namespace
