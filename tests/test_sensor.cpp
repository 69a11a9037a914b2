// The sensor model (issue 5), against independent computations: the noise variates by
// chi-square tests against the Poisson and normal distributions (fixed seeds, Bonferroni-
// corrected); EMVA 1288's own photon transfer method (mean against temporal variance of
// flat-field frame pairs) recovers the model's gain and dark noise; the fixed patterns are
// the same in every frame, found again in the frames' means, and change with the camera's
// seed; saturation clips at the full well; the radiometric chain equals the camera equation
// written out here, with the cos^4 law off the axis; frames are the same on any number of
// threads; auto-exposure reaches its target.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <numeric>

#include "eyeray/core/rng.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/sensor/random_variates.hpp"
#include "eyeray/sensor/sensor.hpp"
#include "statistics.hpp"
#include "test_support.hpp"

namespace {

using eyeray::test_support::flat_camera;

using eyeray::core::Pcg32;
namespace model = eyeray::model;
namespace sensor = eyeray::sensor;
using eyeray::test_statistics::chi_square_p;

constexpr int kTests = 8;                 // chi-square tests in this file
constexpr double kAlpha = 0.01 / kTests;  // family-wise 1 % (Bonferroni)

TEST(SensorNoise, PoissonVariatesFollowThePoissonDistribution) {
  for (const double mean : {0.3, 4.0, 9.99, 10.0, 37.5, 900.0}) {
    const int n = 200000;
    const int bins = static_cast<int>(mean + 10.0 * std::sqrt(mean) + 20.0);
    std::vector<double> observed(bins + 1, 0.0), probability(bins + 1, 0.0);
    Pcg32 rng(11, static_cast<std::uint64_t>(mean * 100), 0, 0);
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      const auto k = sensor::poisson(mean, rng);
      sum += static_cast<double>(k);
      ++observed[std::min<std::uint64_t>(k, bins)];
    }
    // The pmf, and the tail beyond the last bin in it.
    double cumulative = 0.0;
    for (int k = 0; k < bins; ++k) {
      probability[k] = std::exp(k * std::log(mean) - mean - std::lgamma(k + 1.0));
      cumulative += probability[k];
    }
    probability[bins] = std::max(0.0, 1.0 - cumulative);
    EXPECT_GT(chi_square_p(observed, probability, n), kAlpha) << "mean " << mean;
    EXPECT_NEAR(sum / n, mean, 5.0 * std::sqrt(mean / n)) << "mean " << mean;
  }
  Pcg32 rng(1, 2, 3, 4);
  EXPECT_EQ(sensor::poisson(0.0, rng), 0u);
}

TEST(SensorNoise, NormalVariatesFollowTheNormalDistribution) {
  const int n = 400000, bins = 64;
  std::vector<double> observed(bins + 2, 0.0), probability(bins + 2, 0.0);
  auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  const double lo = -4.0, hi = 4.0, w = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) probability[b + 1] = cdf(lo + (b + 1) * w) - cdf(lo + b * w);
  probability[0] = cdf(lo);
  probability[bins + 1] = 1.0 - cdf(hi);
  Pcg32 rng(5, 6, 7, 8);
  for (int i = 0; i < n; ++i) {
    const double z = sensor::standard_normal(rng);
    const int b = z < lo ? 0 : z >= hi ? bins + 1 : 1 + static_cast<int>((z - lo) / w);
    ++observed[b];
  }
  EXPECT_GT(chi_square_p(observed, probability, n), kAlpha);
}


/// A flat radiance field that gives `electrons` mean photo-electrons per pixel.
std::vector<float> flat_field(const sensor::Sensor& s, double electrons) {
  const double radiance = electrons / (s.parameters().quantum_efficiency * s.photons_per_radiance(0, 0));
  return std::vector<float>(static_cast<std::size_t>(s.width()) * s.height(), static_cast<float>(radiance));
}

double mean_of(const std::vector<std::uint16_t>& a) {
  return std::accumulate(a.begin(), a.end(), 0.0) / static_cast<double>(a.size());
}

// EMVA 1288 (release 4.0, sec. 6): for each flat-field level, the mean of two frames and the
// temporal variance var(A - B) / 2 (free of the fixed patterns); the gain K is the slope of
// the variance over the mean, both above the dark frames', fitted up to 70 % of saturation;
// the dark temporal noise is sqrt(var_dark - 1/12) / K.
TEST(Sensor, PhotonTransferCurveGivesTheGainAndTheDarkNoise) {
  for (const char* preset : {"machine_vision_nir", "webcam_nir"}) {
    auto p = *sensor::sensor_preset(preset);
    p.vignetting = false;
    const sensor::Sensor s(p, flat_camera());
    auto measure = [&](double electrons, std::uint64_t frame) {
      const auto field = flat_field(s, electrons);
      const auto a = s.expose(field, p.exposure_ms, frame), b = s.expose(field, p.exposure_ms, frame + 1);
      double mean = 0.0, var = 0.0;
      for (std::size_t k = 0; k < a.size(); ++k) mean += 0.5 * (a[k] + b[k]);
      mean /= static_cast<double>(a.size());
      double dmean = 0.0;
      for (std::size_t k = 0; k < a.size(); ++k) dmean += static_cast<double>(a[k]) - b[k];
      dmean /= static_cast<double>(a.size());
      for (std::size_t k = 0; k < a.size(); ++k) {
        const double d = static_cast<double>(a[k]) - b[k] - dmean;
        var += d * d;
      }
      var /= 2.0 * (static_cast<double>(a.size()) - 1.0);
      return std::pair{mean, var};
    };
    const auto [dark_mean, dark_var] = measure(0.0, 100);
    // Least squares through the origin of (var - var_dark) over (mean - mean_dark).
    double sxy = 0.0, sxx = 0.0;
    for (int i = 1; i <= 12; ++i) {
      const double electrons = 0.7 * p.full_well_e * i / 12.0;
      const auto [mean, var] = measure(electrons, 2 * i);
      sxy += (mean - dark_mean) * (var - dark_var);
      sxx += (mean - dark_mean) * (mean - dark_mean);
    }
    const double k_measured = sxy / sxx;
    const double dark_e = p.dark_current_e_per_s * 1e-3 * p.exposure_ms;
    const double sigma_d = std::sqrt(std::max(0.0, dark_var - 1.0 / 12.0)) / k_measured;
    const double sigma_d_model = std::sqrt(p.read_noise_e * p.read_noise_e + p.row_noise_e * p.row_noise_e + dark_e);
    std::cout << preset << ": K " << k_measured << " DN/e- (model " << p.gain_dn_per_e << "), dark noise " << sigma_d
              << " e- (model " << sigma_d_model << ")\n";
    EXPECT_NEAR(k_measured / p.gain_dn_per_e, 1.0, 0.03) << preset;
    // EMVA 1288 measures the dark noise only where it is at least about 0.5 DN (else the
    // quantisation is not the uniform 1/12 DN^2). The machine-vision preset's is 0.9 DN; the
    // 8-bit webcam's is 0.2 DN, so for it only the gain is measured.
    if (std::sqrt(dark_var) >= 0.5) {
      EXPECT_NEAR(sigma_d / sigma_d_model, 1.0, 0.05) << preset;
    }
    if (std::string(preset) == "machine_vision_nir") {
      EXPECT_GE(std::sqrt(dark_var), 0.5);
    }
  }
}

// The correlation of two patterns over the pixels.
double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    sab += (a[k] - ma) * (b[k] - mb);
    saa += (a[k] - ma) * (a[k] - ma);
    sbb += (b[k] - mb) * (b[k] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

TEST(Sensor, FixedPatternsAreStableAcrossFramesAndChangeWithTheCameraSeed) {
  auto p = *sensor::sensor_preset("webcam_nir");  // large DSNU and PRNU
  p.vignetting = false;
  p.exposure_ms = 200.0;  // dark signal well above the quantisation
  const auto camera = flat_camera(128, 96);
  const sensor::Sensor s(p, camera);
  // The same camera seed: the same patterns, bit for bit.
  EXPECT_EQ(sensor::Sensor(p, camera).dsnu_pattern(), s.dsnu_pattern());
  EXPECT_EQ(sensor::Sensor(p, camera).prnu_pattern(), s.prnu_pattern());
  // The patterns in the frames: the mean of 32 dark frames against DSNU, of 32 bright ones
  // (relative to their mean) against PRNU.
  const auto dark = flat_field(s, 0.0), bright = flat_field(s, 2500.0);
  std::vector<double> dark_mean(dark.size(), 0.0), bright_mean(dark.size(), 0.0);
  for (std::uint64_t f = 0; f < 32; ++f) {
    const auto d = s.expose(dark, p.exposure_ms, f), b = s.expose(bright, p.exposure_ms, f);
    for (std::size_t k = 0; k < d.size(); ++k) {
      dark_mean[k] += d[k] / 32.0;
      bright_mean[k] += b[k] / 32.0;
    }
  }
  const std::vector<double> dsnu(s.dsnu_pattern().begin(), s.dsnu_pattern().end());
  const std::vector<double> prnu(s.prnu_pattern().begin(), s.prnu_pattern().end());
  const double r_dark = correlation(dark_mean, dsnu), r_bright = correlation(bright_mean, prnu);
  std::cout << "pattern correlations: dark frames vs DSNU " << r_dark << ", bright frames vs PRNU " << r_bright << "\n";
  EXPECT_GT(r_dark, 0.8);
  EXPECT_GT(r_bright, 0.6);
  // Another camera: other patterns (uncorrelated), and its frames do not show the first's.
  auto q = p;
  q.camera_seed = 2;
  const sensor::Sensor other(q, camera);
  const std::vector<double> dsnu2(other.dsnu_pattern().begin(), other.dsnu_pattern().end());
  EXPECT_LT(std::abs(correlation(dsnu, dsnu2)), 0.05);
  std::vector<double> other_dark(dark.size(), 0.0);
  for (std::uint64_t f = 0; f < 32; ++f) {
    const auto d = other.expose(dark, p.exposure_ms, f);
    for (std::size_t k = 0; k < d.size(); ++k) other_dark[k] += d[k] / 32.0;
  }
  EXPECT_LT(std::abs(correlation(other_dark, dsnu)), 0.05);
  // The temporal noise: the same frame again is the same; another frame, or another noise
  // seed, differs.
  EXPECT_EQ(s.expose(bright, p.exposure_ms, 3), s.expose(bright, p.exposure_ms, 3));
  EXPECT_NE(s.expose(bright, p.exposure_ms, 3), s.expose(bright, p.exposure_ms, 4));
  auto r = p;
  r.noise_seed = 9;
  const sensor::Sensor renoised(r, camera);
  EXPECT_EQ(renoised.dsnu_pattern(), s.dsnu_pattern());
  EXPECT_NE(renoised.expose(bright, p.exposure_ms, 3), s.expose(bright, p.exposure_ms, 3));
}

// The dark signal: with a 16-bit ADC at 1 DN/e- (no quantisation to speak of), the mean over
// 64 dark frames is I t plus the pixel's DSNU; over the pixels, its mean is I t and its spread
// the DSNU's sigma (once the temporal noise averaged over the frames is taken out).
TEST(Sensor, DarkSignalHasItsStatedMeanAndNonUniformity) {
  sensor::SensorParameters p;
  p.adc_bits = 16;
  p.gain_dn_per_e = 1.0;
  p.black_level_dn = 1000.0;
  p.full_well_e = 60000.0;
  p.dark_current_e_per_s = 400.0;
  p.exposure_ms = 50.0;  // 20 e- of dark signal
  p.dsnu_e = 6.0;
  p.vignetting = false;
  const sensor::Sensor s(p, flat_camera(128, 128));
  const auto dark = flat_field(s, 0.0);
  constexpr int frames = 64;
  std::vector<double> mean(dark.size(), 0.0);
  for (int f = 0; f < frames; ++f) {
    const auto d = s.expose(dark, p.exposure_ms, static_cast<std::uint64_t>(f));
    for (std::size_t k = 0; k < d.size(); ++k) mean[k] += (d[k] - p.black_level_dn) / frames;
  }
  const double n = static_cast<double>(mean.size());
  const double m = std::accumulate(mean.begin(), mean.end(), 0.0) / n;
  double var = 0.0;
  for (const double v : mean) var += (v - m) * (v - m) / (n - 1.0);
  const double dark_e = p.dark_current_e_per_s * 1e-3 * p.exposure_ms;
  const double temporal = p.read_noise_e * p.read_noise_e + p.row_noise_e * p.row_noise_e + dark_e + 1.0 / 12.0;
  const double dsnu = std::sqrt(var - temporal / frames);
  std::cout << "dark mean " << m << " e- (model " << dark_e << "), DSNU " << dsnu << " e- (model " << p.dsnu_e << ")\n";
  EXPECT_NEAR(m, dark_e, 5.0 * std::sqrt(var / n) + 0.1);
  EXPECT_NEAR(dsnu / p.dsnu_e, 1.0, 0.05);
}

TEST(Sensor, SaturationClipsAtTheFullWell) {
  for (const char* preset : {"machine_vision_nir", "webcam_nir"}) {
    const auto p = *sensor::sensor_preset(preset);
    const sensor::Sensor s(p, flat_camera(64, 48));
    const double expected = std::min((1 << p.adc_bits) - 1.0, std::round(p.gain_dn_per_e * p.full_well_e + p.black_level_dn));
    EXPECT_EQ(s.saturation_dn(), expected);
    // A hundred times the full well (and well above it at the corners, after vignetting).
    const auto frame = s.expose(flat_field(s, 100.0 * p.full_well_e), p.exposure_ms, 0);
    for (const auto dn : frame) ASSERT_EQ(dn, expected) << preset;
    // At half the full well nothing saturates.
    const auto below = s.expose(flat_field(s, 0.5 * p.full_well_e), p.exposure_ms, 0);
    EXPECT_LT(*std::max_element(below.begin(), below.end()), expected) << preset;
    // Infinite and absurd radiance saturate too; negative and NaN count as none (dark). The
    // dark ones sit in the far corner, beyond the reach of the lens's PSF (10 px here) and of
    // the blooming around the infinite ones (capped at 10^4 full wells: some 15 px).
    std::vector<float> odd(64 * 48, 0.0f);
    const std::size_t far = 47 * 64 + 63;
    odd[0] = std::numeric_limits<float>::infinity();
    odd[1] = 1e30f;
    odd[far] = -1.0f;
    odd[far - 1] = std::numeric_limits<float>::quiet_NaN();
    const auto frame_odd = s.expose(odd, p.exposure_ms, 0);
    EXPECT_EQ(frame_odd[0], expected);
    EXPECT_EQ(frame_odd[1], expected);
    EXPECT_LT(frame_odd[far], p.black_level_dn + 10.0);
    EXPECT_LT(frame_odd[far - 1], p.black_level_dn + 10.0);
  }
  // A saturation value that ends in .5 rounds the same way in the frame and in saturation_dn().
  auto half = *sensor::sensor_preset("machine_vision_nir");
  half.full_well_e = 32004.0;  // 0.125 * 32004 + 64 = 4064.5
  const sensor::Sensor h(half, flat_camera(16, 16));
  const auto frame = h.expose(flat_field(h, 10.0 * half.full_well_e), half.exposure_ms, 0);
  for (const auto dn : frame) ASSERT_EQ(dn, h.saturation_dn());
  EXPECT_EQ(h.saturation_dn(), 4065.0);
  // And the wrong size is refused, not read past.
  EXPECT_THROW(h.auto_exposure_ms(std::vector<float>(10, 1.0f)), std::invalid_argument);
  EXPECT_THROW(h.expose(std::vector<float>(10, 1.0f), 1.0, 0), std::invalid_argument);
}

// The chain against the camera equation written out here: E = pi tau L / (4 N^2 (1 + m)^2),
// photons = E A t lambda / (h c), and the cos^4 law at a pixel off the axis (undistorted).
TEST(Sensor, RadiometryFollowsTheCameraEquation) {
  const auto p = *sensor::sensor_preset("machine_vision_nir");
  const auto camera = flat_camera(640, 480, 4.0);
  const sensor::Sensor s(p, camera);
  const double f = 8.0, focus = 600.0, m = f / (focus - f), n = 4.0;
  const double pitch_m = 5e-6, t = 1e-3 * p.exposure_ms;
  // L = 1 mW / (sr mm^2) = 1e3 W / (sr m^2).
  const double irradiance_w_m2 = eyeray::core::pi * p.lens_transmittance * 1e3 / (4.0 * n * n * (1 + m) * (1 + m));
  const double photons = irradiance_w_m2 * pitch_m * pitch_m * t / (6.62607015e-34 * 299792458.0 / 850e-9);
  EXPECT_NEAR(s.pixel_pitch_um(), 5.0, 1e-12);
  // The centre pixel lies half a pixel off the axis (cx = 319.5 between pixels 319 and 320).
  const double x = 600.0, y = 50.0;
  const double r_px = std::hypot(x - 319.5, y - 239.5), cos_theta = std::cos(std::atan(r_px / 1600.0));
  EXPECT_NEAR(s.photons_per_radiance(320, 240) / photons, std::pow(std::cos(std::atan(std::hypot(0.5, 0.5) / 1600.0)), 4), 1e-9);
  EXPECT_NEAR(s.photons_per_radiance(600, 50) / photons, std::pow(cos_theta, 4), 1e-9);
  // Pixels that are not square (fx != fy): the area is f^2 / (fx fy).
  model::CameraParameters c = camera.parameters();
  c.intrinsics.fy_px = 1200.0;
  const sensor::Sensor oblong(p, model::Camera(c));
  EXPECT_NEAR(oblong.photons_per_radiance(320, 240) / s.photons_per_radiance(320, 240), 1600.0 / 1200.0, 1e-3);
  // Plausible numbers: skin of albedo 0.5 lit by a 50 mW/sr LED at 600 mm, seen at f/4 for
  // 4 ms, gives some hundreds of electrons, tens of digital numbers above black.
  const double skin_radiance = 0.5 * 50.0 / (600.0 * 600.0) / eyeray::core::pi;
  const double electrons = p.quantum_efficiency * s.photons_per_radiance(320, 240) * skin_radiance;
  std::cout << "skin at 600 mm: " << electrons << " e-, " << s.mean_dn(skin_radiance, 320, 240, p.exposure_ms) - p.black_level_dn
            << " DN above black\n";
  EXPECT_GT(electrons, 30.0);
  EXPECT_LT(electrons, 0.2 * p.full_well_e);
}

TEST(Sensor, FramesAreTheSameOnAnyNumberOfThreads) {
  const auto p = *sensor::sensor_preset("webcam_nir");
  const sensor::Sensor s(p, flat_camera(200, 150));
  std::vector<float> field(200 * 150);
  for (std::size_t k = 0; k < field.size(); ++k) field[k] = static_cast<float>(1e-4 * (k % 97));
  std::vector<std::uint16_t> one, many;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = sensor::Sensor(p, flat_camera(200, 150)).expose(field, p.exposure_ms, 7);
  }
  many = s.expose(field, p.exposure_ms, 7);
  EXPECT_EQ(one, many);
}

TEST(Sensor, AutoExposureReachesItsTarget) {
  auto p = *sensor::sensor_preset("machine_vision_nir");
  p.auto_exposure_target_dn = 1000.0;
  const sensor::Sensor s(p, flat_camera(160, 120));
  const auto field = flat_field(s, 2000.0);  // at exposure_ms: 2000 e-, 250 DN
  const double t = s.auto_exposure_ms(field);
  double level = 0.0;
  for (int y = 0; y < s.height(); ++y)
    for (int x = 0; x < s.width(); ++x) level += s.mean_dn(field[0], x, y, t) - p.black_level_dn;
  level /= static_cast<double>(field.size());
  EXPECT_NEAR(level, 1000.0, 0.01);
  // The noisy frame's mean at that exposure agrees (within 5 standard errors).
  const auto frame = s.expose(field, t, 0);
  // (Per pixel about 12 DN of shot noise and PRNU: the mean of 19200 pixels has a standard
  // error of 0.1 DN; 1 DN allows for that and the rounding.)
  EXPECT_NEAR(mean_of(frame) - p.black_level_dn, level, 1.0);
  // Too dark to reach: the longest exposure allowed.
  EXPECT_EQ(s.auto_exposure_ms(flat_field(s, 1e-4)), p.auto_exposure_max_ms);
}

// The scene's sensor section: presets and overrides read as given; bad values refused with
// the field, the value and the rule named; a pinhole camera, or one without a pixel pitch,
// refused for the sensor.
TEST(Sensor, SceneSectionIsReadAndBadValuesAreRefused) {
  const std::string camera = R"("camera": {"position_mm": [0, -20, 60], "look_at_mm": [0, 0, 10],
      "resolution_px": [64, 48], "focal_length_mm": 8, "pixel_pitch_um": 5, "f_number": 2.8})";
  auto scene_with = [&](const std::string& sensor) { return "{" + camera + R"(, "sensor": )" + sensor + "}"; };
  const auto d = eyeray::scene::parse_scene(eyeray::scene::Json::parse(
      scene_with(R"({"preset": "webcam_nir", "exposure_ms": 5, "read_noise_e": 4.5, "auto_exposure": {"target_dn": 100}})")));
  ASSERT_TRUE(d.sensor.has_value());
  EXPECT_EQ(d.sensor->preset, "webcam_nir");
  EXPECT_EQ(d.sensor->adc_bits, 8);
  EXPECT_EQ(d.sensor->read_noise_e, 4.5);
  EXPECT_EQ(d.sensor->exposure_ms, 5.0);
  EXPECT_EQ(d.sensor->auto_exposure_target_dn, 100.0);
  // The default target is a quarter of the range of the ADC as given.
  const auto wide = eyeray::scene::parse_scene(
      eyeray::scene::Json::parse(scene_with(R"({"auto_exposure": {}, "adc_bits": 16})")));
  EXPECT_EQ(wide.sensor->auto_exposure_target_dn, 0.25 * 65535.0);
  auto has = [](const std::vector<std::string>& messages, const std::string& part) {
    for (const auto& m : messages)
      if (m.find(part) != std::string::npos) return true;
    return false;
  };
  using eyeray::test_support::refusal_messages;
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"preset": "phone"})")), "sensor.preset"));
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"gain": 2})")), "sensor.gain"));
  const auto zero = refusal_messages(scene_with(R"({"exposure_ms": 0})"));
  EXPECT_TRUE(has(zero, "sensor.exposure_ms") && has(zero, "0"));
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"adc_bits": 20})")), "sensor.adc_bits"));
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"quantum_efficiency": 1.5})")), "sensor.quantum_efficiency"));
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"auto_exposure": {"min_ms": 5, "max_ms": 1}})")),
                  "sensor.auto_exposure.min_ms"));
  EXPECT_TRUE(has(refusal_messages(scene_with(R"({"black_level_dn": 300, "adc_bits": 8})")), "sensor.black_level_dn"));
  // A pinhole: no f-number; intrinsics in pixels: no pitch unless given.
  const std::string pinhole = R"({"camera": {"position_mm": [0, -20, 60], "look_at_mm": [0, 0, 10],
      "resolution_px": [64, 48], "fx_px": 800, "fy_px": 800}, "sensor": {}})";
  const auto refused = refusal_messages(pinhole);
  EXPECT_TRUE(has(refused, "camera.f_number")) << (refused.empty() ? "" : refused[0]);
  EXPECT_TRUE(has(refused, "sensor.pixel_pitch_um"));
}

}  // namespace
