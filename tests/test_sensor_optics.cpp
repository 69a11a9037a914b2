// The camera's optics in the sensor chain (issue 15, item 6; docs/sensor.md "The optics"),
// against independent computations: the pixel-integrated PSF sums to 1 and holds the Airy
// pattern's encircled energy of the closed form 1 - J0(v)^2 - J1(v)^2 (Born & Wolf, sec.
// 8.5.2) at its dark rings; the Gaussian-only kernel's variance is sigma^2 + pitch^2 / 12
// (the box's, Sheppard's correction); a symmetric kernel keeps an image's centroid (the truth's
// glint positions stay right); the convolution equals a brute-force sum; blooming conserves
// charge, leaves no pixel above the full well and spills symmetrically; frames are the same on
// any number of threads; and a rendered glint saturates a bigger blob with the PSF and blooming.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <iostream>
#include <numeric>

#include "eyeray/core/rng.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/optics.hpp"
#include "eyeray/sensor/sensor.hpp"
#include "test_support.hpp"

namespace {

using eyeray::test_support::flat_camera;

namespace sensor = eyeray::sensor;
namespace model = eyeray::model;
using eyeray::core::Pcg32;

constexpr double pi = 3.14159265358979323846;

/// The closed form of the Airy pattern's encircled energy (written out here, not the code's).
double airy_ee(double v) {
  const double j0 = std::cyl_bessel_j(0.0, v), j1 = std::cyl_bessel_j(1.0, v);
  return 1.0 - j0 * j0 - j1 * j1;
}

/// The kernel's energy (before the renormalisation) on the pixels whose centres lie within
/// `radius_px` of the centre.
double kernel_energy_within(const sensor::PsfKernel& k, double radius_px) {
  double sum = 0.0;
  for (int dy = -k.radius_px; dy <= k.radius_px; ++dy)
    for (int dx = -k.radius_px; dx <= k.radius_px; ++dx)
      if (std::hypot(dx, dy) <= radius_px) sum += k.at(dx, dy);
  return sum * k.captured_energy;
}

TEST(SensorOptics, KernelSumsToOneAndHoldsTheAiryEncircledEnergy) {
  // Pixels a twelfth of lambda N: the pixel grid resolves the rings.
  sensor::PsfSpec spec;
  spec.wavelength_um = 0.85;
  spec.working_f_number = 2.8;
  spec.pixel_pitch_um = 0.2;
  spec.aberration_sigma_um = 0.0;
  spec.encircled_energy = 0.99;
  spec.max_radius_px = 300;
  const auto k = sensor::make_psf_kernel(spec);
  const double lambda_n = spec.wavelength_um * spec.working_f_number;
  EXPECT_NEAR(std::accumulate(k.weights.begin(), k.weights.end(), 0.0), 1.0, 1e-12);
  // The support holds the requested energy, and no more than the Airy pattern within the
  // square's circumscribed circle.
  const double half_width_um = (k.radius_px + 0.5) * spec.pixel_pitch_um;
  EXPECT_GE(k.captured_energy, 0.99);
  EXPECT_LE(k.captured_energy, airy_ee(pi * std::sqrt(2.0) * half_width_um / lambda_n));
  // The first dark ring (J1's first zero, v = 3.8317, r = 1.22 lambda N): 83.8 %; the second
  // (v = 7.0156): 91.0 %. At a dark ring the pattern is ~0, so the pixels' edge hardly counts.
  for (const double v : {3.8317059702075125, 7.0155866698156188}) {
    const double r_px = v * lambda_n / pi / spec.pixel_pitch_um;
    const double expected = airy_ee(v), got = kernel_energy_within(k, r_px);
    std::cout << "encircled energy at v = " << v << " (r = " << r_px << " px): kernel " << got << ", closed form " << expected
              << "\n";
    EXPECT_NEAR(got, expected, 5e-4) << "v = " << v;
  }
  EXPECT_NEAR(airy_ee(3.8317059702075125), 0.838, 1e-3);
  // The truncation radius: where the closed form reaches the requested energy.
  const double v99 = sensor::airy_v_for_encircled_energy(0.99);
  EXPECT_NEAR(airy_ee(v99), 0.99, 1e-9);
  EXPECT_EQ(k.radius_px, static_cast<int>(std::ceil(v99 * lambda_n / pi / spec.pixel_pitch_um)));
}

TEST(SensorOptics, GaussianKernelVarianceIsSigmaSquaredPlusThePixelBox) {
  for (const double sigma : {2.0, 3.5}) {
    sensor::PsfSpec spec;
    spec.pixel_pitch_um = 3.0;
    spec.aberration_sigma_um = sigma;
    spec.diffraction = false;
    spec.encircled_energy = 0.9999;
    const auto k = sensor::make_psf_kernel(spec);
    double sum = 0.0, var_x = 0.0, var_y = 0.0, mean_x = 0.0;
    for (int dy = -k.radius_px; dy <= k.radius_px; ++dy)
      for (int dx = -k.radius_px; dx <= k.radius_px; ++dx) {
        const double w = k.at(dx, dy);
        sum += w;
        mean_x += w * dx;
        var_x += w * dx * dx * spec.pixel_pitch_um * spec.pixel_pitch_um;
        var_y += w * dy * dy * spec.pixel_pitch_um * spec.pixel_pitch_um;
      }
    const double expected = sigma * sigma + spec.pixel_pitch_um * spec.pixel_pitch_um / 12.0;
    std::cout << "sigma " << sigma << " um: kernel variance " << var_x << " um^2, sigma^2 + p^2/12 = " << expected << "\n";
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR(mean_x, 0.0, 1e-12);
    EXPECT_NEAR(var_x / expected, 1.0, 3e-3) << sigma;
    EXPECT_NEAR(var_y / expected, 1.0, 3e-3) << sigma;
  }
}

/// The default lens of the near-eye example: 3 um pixels, f/4 at m = 0.1, 850 nm, sigma 2 um.
sensor::PsfKernel default_kernel() {
  sensor::PsfSpec spec;
  spec.wavelength_um = 0.85;
  spec.working_f_number = 4.4;
  spec.pixel_pitch_um = 3.0;
  spec.aberration_sigma_um = 2.0;
  return sensor::make_psf_kernel(spec);
}

double centroid(const std::vector<double>& image, int width, bool x_axis) {
  double sum = 0.0, moment = 0.0;
  for (std::size_t k = 0; k < image.size(); ++k) {
    sum += image[k];
    moment += image[k] * static_cast<double>(x_axis ? k % width : k / width);
  }
  return moment / sum;
}

TEST(SensorOptics, SymmetricKernelKeepsTheCentroid) {
  const auto k = default_kernel();
  // The kernel is symmetric under both mirrors and the swap of the axes.
  for (int dy = -k.radius_px; dy <= k.radius_px; ++dy)
    for (int dx = -k.radius_px; dx <= k.radius_px; ++dx) {
      ASSERT_NEAR(k.at(dx, dy), k.at(-dx, dy), 1e-15);
      ASSERT_NEAR(k.at(dx, dy), k.at(dx, -dy), 1e-15);
      ASSERT_NEAR(k.at(dx, dy), k.at(dy, dx), 1e-15);
    }
  // A glint of 1.5 px sigma off the pixel grid, far enough from the edges for the whole blur.
  const int w = 2 * k.radius_px + 41, h = 2 * k.radius_px + 37;
  const double cx = 0.5 * w + 0.37, cy = 0.5 * h - 0.19;
  std::vector<double> glint(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      glint[static_cast<std::size_t>(y) * w + x] = 1e6 * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * 1.5 * 1.5));
  const auto blurred = sensor::convolve(glint, w, h, k);
  const double before_x = centroid(glint, w, true), before_y = centroid(glint, w, false);
  const double after_x = centroid(blurred, w, true), after_y = centroid(blurred, w, false);
  std::cout << "kernel radius " << k.radius_px << " px, captured energy " << k.captured_energy << "; centroid moved by ("
            << after_x - before_x << ", " << after_y - before_y << ") px\n";
  EXPECT_NEAR(after_x, before_x, 1e-9);
  EXPECT_NEAR(after_y, before_y, 1e-9);
  // And it is blurred: the peak falls.
  EXPECT_LT(*std::max_element(blurred.begin(), blurred.end()), 0.8 * *std::max_element(glint.begin(), glint.end()));
}

TEST(SensorOptics, ConvolutionEqualsTheBruteForceSum) {
  // An asymmetric random kernel on a random image, smaller than the kernel in one direction:
  // every tap's direction and the clamp-to-edge are held.
  Pcg32 rng(3, 1, 4, 1);
  sensor::PsfKernel k;
  k.radius_px = 4;
  k.weights.resize(81);
  for (auto& v : k.weights) v = rng.next_double();
  const int w = 23, h = 6;
  std::vector<double> image(static_cast<std::size_t>(w) * h);
  for (auto& v : image) v = 100.0 * rng.next_double();
  const auto out = sensor::convolve(image, w, h, k);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0.0;
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx)
          sum += k.at(dx, dy) * image[static_cast<std::size_t>(std::clamp(y - dy, 0, h - 1)) * w + std::clamp(x - dx, 0, w - 1)];
      ASSERT_NEAR(out[static_cast<std::size_t>(y) * w + x], sum, 1e-12 * sum) << x << ", " << y;
    }
}

TEST(SensorOptics, BloomingConservesChargeAndLeavesNoPixelAboveTheFullWell) {
  const int w = 40, h = 30;
  const double full_well = 1000.0;
  Pcg32 rng(7, 7, 7, 7);
  std::vector<double> charge(static_cast<std::size_t>(w) * h);
  for (auto& v : charge) v = 900.0 * rng.next_double();
  // Saturated spots: in the middle, at an edge and in a corner, from just over to far over.
  charge[15 * w + 20] = 300.0 * full_well;
  charge[15 * w + 21] = 2.0 * full_well;
  charge[0 * w + 10] = 40.0 * full_well;
  charge[(h - 1) * w + (w - 1)] = 1.0001 * full_well;
  for (const double fraction : {0.0, 0.04, 0.5, 0.9}) {
    auto q = charge;
    const double before = std::accumulate(q.begin(), q.end(), 0.0);
    const auto report = sensor::bloom(q, w, h, full_well, fraction);
    const double after = std::accumulate(q.begin(), q.end(), 0.0);
    EXPECT_NEAR(before, after + report.drained_e, 1e-12 * before) << fraction;
    EXPECT_LE(*std::max_element(q.begin(), q.end()), full_well) << fraction;
    EXPECT_EQ(report.overflowing_pixels, 4u);
    // The drain takes at least (1 - f) of the excess.
    double excess = 0.0;
    for (const double v : charge) excess += std::max(0.0, v - full_well);
    EXPECT_GE(report.drained_e, (1.0 - fraction) * excess * (1.0 - 1e-12)) << fraction;
    if (fraction == 0.0) {
      for (std::size_t k = 0; k < q.size(); ++k) ASSERT_EQ(q[k], std::min(charge[k], full_well));
    }
  }
}

TEST(SensorOptics, SingleSaturatedPixelSpillsSymmetrically) {
  const int w = 31, h = 31, c = 15;
  const double full_well = 1000.0;
  std::vector<double> q(static_cast<std::size_t>(w) * h, 0.0);
  q[c * w + c] = 500.0 * full_well;
  const auto report = sensor::bloom(q, w, h, full_well, 0.2);
  auto at = [&](int x, int y) { return q[static_cast<std::size_t>(y) * w + x]; };
  int bloomed = 0;
  for (int dy = -c; dy <= c; ++dy)
    for (int dx = -c; dx <= c; ++dx) {
      const double v = at(c + dx, c + dy);
      EXPECT_DOUBLE_EQ(v, at(c - dx, c + dy)) << dx << ", " << dy;
      EXPECT_DOUBLE_EQ(v, at(c + dx, c - dy)) << dx << ", " << dy;
      EXPECT_DOUBLE_EQ(v, at(c + dy, c + dx)) << dx << ", " << dy;
      bloomed += v >= full_well;
    }
  // 500 full wells at 20 % spill: 100 full wells spill out; the neighbours fill, and theirs on.
  std::cout << "a pixel at 500 full wells, 20 % spill: " << bloomed << " full pixels, " << report.sweeps << " rounds\n";
  EXPECT_GT(bloomed, 5);
  EXPECT_EQ(at(c, c), full_well);
}


TEST(SensorOptics, FramesWithPsfAndBloomingAreTheSameOnAnyNumberOfThreads) {
  const auto p = *sensor::sensor_preset("machine_vision_nir");
  const int w = 200, h = 150;
  const sensor::Sensor s(p, flat_camera(w, h));
  ASSERT_GT(s.psf().radius_px, 2);
  // A textured field with two glints far beyond saturation (so blooming has work).
  std::vector<float> field(static_cast<std::size_t>(w) * h);
  const double one_e = 1.0 / (p.quantum_efficiency * s.photons_per_radiance(w / 2, h / 2));
  for (std::size_t k = 0; k < field.size(); ++k) field[k] = static_cast<float>(one_e * 300.0 * (k % 97));
  field[70 * w + 90] = static_cast<float>(one_e * 5000.0 * p.full_well_e);
  field[20 * w + 3] = static_cast<float>(one_e * 500.0 * p.full_well_e);
  std::vector<std::uint16_t> one;
  {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, 1);
    one = sensor::Sensor(p, flat_camera(w, h)).expose(field, p.exposure_ms, 7);
  }
  const auto many = s.expose(field, p.exposure_ms, 7);
  EXPECT_EQ(one, many);
  std::size_t saturated = 0;
  for (const auto v : many) saturated += v >= s.saturation_dn();
  EXPECT_GT(saturated, 9u);
}

// End to end: the near-eye example's centre (240 x 180 of its 3 um pixels, one sample), exposed
// so that its brightest glint pixel holds 50 full wells without the PSF: the glint's saturated
// blob is bigger with the PSF and blooming than without, and centred on the truth's glint.
TEST(SensorOptics, RenderedGlintSaturatesABiggerBlobWithThePsfAndBlooming) {
  auto document = eyeray::scene::read_json_file(std::filesystem::path(EYERAY_SOURCE_DIR) / "examples" / "near-eye.json");
  document["camera"]["resolution_px"] = {240, 180};
  document["render"] = {{"samples_per_pixel", 2}, {"max_bounces", 2}};
  document["sensor"] = eyeray::scene::Json::object();
  const auto d = eyeray::scene::parse_scene(document);
  const auto scene = eyeray::scene::build_scene(d);
  const eyeray::pipeline::SceneRenderer renderer(d, scene);
  const auto radiance = renderer.render();
  const auto truth = eyeray::scene::scene_ground_truth(scene);
  const int w = 240, h = 180;

  // The brightest pixel, and the visible glint nearest to it.
  const auto peak = static_cast<std::size_t>(std::max_element(radiance.begin(), radiance.end()) - radiance.begin());
  const double px = static_cast<double>(peak % w), py = static_cast<double>(peak / w);
  double nearest = 1e9;
  eyeray::core::Vec2 glint(0.0, 0.0);
  for (const auto& g : truth.glints)
    if (g.visible && g.p_img && (g.p_img->x() - px) * (g.p_img->x() - px) + (g.p_img->y() - py) * (g.p_img->y() - py) < nearest) {
      nearest = (g.p_img->x() - px) * (g.p_img->x() - px) + (g.p_img->y() - py) * (g.p_img->y() - py);
      glint = *g.p_img;
    }
  ASSERT_LT(std::sqrt(nearest), 3.0) << "the brightest pixel is a glint's";

  auto blob = [&](sensor::SensorParameters p) {
    const sensor::Sensor probe(p, scene.camera);
    p.exposure_ms *= 50.0 * p.full_well_e /
                     (p.quantum_efficiency * probe.photons_per_radiance(static_cast<int>(px), static_cast<int>(py)) * radiance[peak]);
    const sensor::Sensor s(p, scene.camera);
    const auto frame = s.expose(radiance, p.exposure_ms, 0);
    // The saturated pixels within 12 px of the glint, and their centroid.
    int count = 0;
    double sx = 0.0, sy = 0.0;
    for (int y = std::max(0, static_cast<int>(py) - 12); y <= std::min(h - 1, static_cast<int>(py) + 12); ++y)
      for (int x = std::max(0, static_cast<int>(px) - 12); x <= std::min(w - 1, static_cast<int>(px) + 12); ++x)
        if (frame[static_cast<std::size_t>(y) * w + x] >= s.saturation_dn()) {
          ++count;
          sx += x;
          sy += y;
        }
    return std::tuple{count, sx / std::max(1, count), sy / std::max(1, count)};
  };
  auto sharp = *d.sensor;
  sharp.psf_enabled = false;
  sharp.bloom_fraction = 0.0;
  const auto [plain, plain_x, plain_y] = blob(sharp);
  const auto [blurred, blurred_x, blurred_y] = blob(*d.sensor);
  std::cout << "glint at (" << glint.x() << ", " << glint.y() << "): " << plain << " saturated pixels without the PSF and blooming, "
            << blurred << " with; the blob's centre (" << blurred_x << ", " << blurred_y << ")\n";
  EXPECT_GE(plain, 1);
  EXPECT_GT(blurred, plain + 2);
  EXPECT_NEAR(blurred_x, glint.x(), 1.5);
  EXPECT_NEAR(blurred_y, glint.y(), 1.5);
}

// The scene section's keys: read, defaulted, and refused out of range with the field named.
TEST(SensorOptics, SceneKeysAreReadAndBadValuesRefused) {
  const std::string camera = R"("camera": {"position_mm": [0, -20, 60], "look_at_mm": [0, 0, 10],
      "resolution_px": [64, 48], "focal_length_mm": 8, "pixel_pitch_um": 5, "f_number": 2.8})";
  auto scene_with = [&](const std::string& s) { return "{" + camera + R"(, "sensor": )" + s + "}"; };
  const auto defaults = eyeray::scene::parse_scene(eyeray::scene::Json::parse(scene_with("{}")));
  EXPECT_TRUE(defaults.sensor->psf_enabled);
  EXPECT_EQ(defaults.sensor->psf_aberration_sigma_um, 2.0);
  EXPECT_EQ(defaults.sensor->bloom_fraction, 0.04);
  const auto d = eyeray::scene::parse_scene(eyeray::scene::Json::parse(scene_with(
      R"({"psf": {"enabled": false, "aberration_sigma_um": 3.5, "encircled_energy": 0.995}, "bloom_fraction": 0.2})")));
  EXPECT_FALSE(d.sensor->psf_enabled);
  EXPECT_EQ(d.sensor->psf_aberration_sigma_um, 3.5);
  EXPECT_EQ(d.sensor->psf_encircled_energy, 0.995);
  EXPECT_EQ(d.sensor->bloom_fraction, 0.2);
  auto refused = [&](const std::string& s, const std::string& expected) {
    const auto m = eyeray::test_support::refusal_messages(scene_with(s));
    bool found = false;
    for (const auto& x : m) found = found || x.find(expected) != std::string::npos;
    EXPECT_TRUE(found) << s << ": " << (m.empty() ? "accepted" : m.front());
  };
  refused(R"({"psf": {"aberration_sigma_um": 60}})", "sensor.psf.aberration_sigma_um = 60");
  refused(R"({"psf": {"encircled_energy": 1}})", "sensor.psf.encircled_energy = 1");
  refused(R"({"psf": {"enabled": 1}})", "sensor.psf.enabled");
  refused(R"({"psf": {"sigma": 1}})", "sensor.psf.sigma");
  refused(R"({"psf": true})", "sensor.psf");
  refused(R"({"bloom_fraction": 1})", "sensor.bloom_fraction = 1");
  refused(R"({"bloom_fraction": -0.1})", "sensor.bloom_fraction = -0.1");
}

}  // namespace
