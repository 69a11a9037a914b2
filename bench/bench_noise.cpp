// Monte Carlo noise of the radiance against the sensor's temporal noise (issue 15, item 6):
// per label region (skin, sclera, iris) of a set-up, the renderer's per-pixel noise at the
// scene's own sample counts, converted to digital numbers at the set-up's exposure and gain,
// beside the EMVA 1288 temporal noise of the sensor at that signal (docs/sensor.md,
// sigma_y^2 = K^2 (read^2 + row^2 + mu_d + mu_e) + 1/12 DN^2). Report: docs/benchmarks.md,
// "Monte Carlo noise against the sensor's noise".
//
// The noise measure: two renders of the same crop that differ only in the renderer's seed
// (independent scrambles of every Owen-Sobol set and independent PCG32 streams) are two
// independent unbiased estimates of each pixel, so E[(a - b)^2] / 2 is the per-pixel Monte
// Carlo variance, with no reference image whose own noise would have to be subtracted. The
// relative RMSE is sqrt(mean over the region of (a - b)^2 / 2) / mean of (a + b) / 2; the
// DN figures are the same with each pixel's radiance-to-DN factor (exposure, gain, QE,
// vignetting), before the lens PSF (the stricter figure); beside it the same noise after the
// PSF (the difference image convolved with sensor.psf, as the sensor blurs the mean photons
// before adding its own noise: what sensor.png holds), and the median pixel's noise (robust
// to the few very noisy pixels at the LEDs' highlights and the lashes' shadows). Regions: pixels whose 4 x 4 label coverage is all one label and whose 8
// neighbours carry the same label (no edges, no glints), inside a crop around the eye(s): the
// bounding box of the sclera and iris labels, grown by a quarter of its size each side. The
// exposure is the set-up's auto-exposure on a full frame rendered at 4 samples per pixel (a
// mean over the image, insensitive to that render's noise). Scenes without a sensor section
// get the machine_vision_nir preset, auto-exposed to a quarter of its range.
//
// Each set-up runs with the first diffuse vertices' padded Owen-Sobol sets off (/padded:0, the
// renderer before them: PCG32 streams) and on (/padded:1, render.padded_sobol's default).
// Usage: build/bench/eyeray_bench_noise [--benchmark_filter=REGEX]; every figure is a counter
// (and a table on stderr). EYERAY_NOISE_SPP / EYERAY_NOISE_SHADING override the scene's
// samples_per_pixel / shading_samples_per_pixel, EYERAY_NOISE_BRANCHES the first bounce's
// branches (render.first_bounce_branches), EYERAY_NOISE_LIGHT_BRANCHES its light branches
// (render.first_bounce_light_branches), EYERAY_NOISE_DIRECT_ALL (0 or 1)
// render.direct_light_every_sample; for diagnosis, EYERAY_NOISE_BOUNCES the
// max_bounces, and EYERAY_NOISE_SMOOTH_SKIN (any value) turns the skin's pores and lines off.
// Deterministic (fixed seeds), so valid on a loaded machine; only the times vary.
#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/sensor.hpp"

namespace {

namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace sensor = eyeray::sensor;

struct RegionNoise {
  long pixels = 0;
  double signal_dn = 0.0;        // mean signal above black
  double mc_noise_dn = 0.0;      // RMS Monte Carlo noise
  double sensor_noise_dn = 0.0;  // RMS temporal noise at the pixels' signals
  double relative_rmse = 0.0;    // of the radiance
  // The typical pixel's Monte Carlo noise, robust to a few very noisy ones (the edges of the
  // LEDs' highlights on the sclera's coat): median |a - b| / sqrt 2 over the region, divided
  // by 0.6745 (the median of a half-normal of unit sigma).
  double mc_noise_median_dn = 0.0;
  // The RMS Monte Carlo noise in the sensor's frame: the difference image convolved with the
  // lens PSF (sensor.psf, as the sensor applies it to the mean photons, before its own noise).
  double mc_noise_psf_dn = 0.0;
};

constexpr std::array<render::Label, 3> regions = {render::Label::skin, render::Label::sclera, render::Label::iris};

std::vector<float> render_crop(const render::Integrator& integrator, const render::PixelRegion& crop) {
  std::vector<float> out(static_cast<std::size_t>(crop.width) * crop.height);
  tbb::parallel_for(0, crop.height, [&](int j) {
    for (int i = 0; i < crop.width; ++i)
      out[static_cast<std::size_t>(j) * crop.width + i] = static_cast<float>(integrator.pixel(crop.x0 + i, crop.y0 + j));
  });
  return out;
}

std::array<RegionNoise, regions.size()> measure(const std::string& name, bool padded, double& seconds_per_render,
                                               double& cpu_seconds_per_render) {
  auto d = scene::load_scene_file(std::string(EYERAY_SOURCE_DIR) + "/examples/" + name);
  scene::Scene s = scene::build_scene(d);
  // Optional overrides of the sample counts, for noise at other settings (equal-noise runs).
  if (const char* v = std::getenv("EYERAY_NOISE_SPP")) s.render.samples_per_pixel = std::atoi(v);
  if (const char* v = std::getenv("EYERAY_NOISE_SHADING")) s.render.shading_samples_per_pixel = std::atoi(v);
  // Diagnostics: which part of the light the noise is in.
  if (const char* v = std::getenv("EYERAY_NOISE_BRANCHES")) s.render.first_bounce_branches = std::atoi(v);
  if (const char* v = std::getenv("EYERAY_NOISE_LIGHT_BRANCHES")) s.render.first_bounce_light_branches = std::atoi(v);
  if (const char* v = std::getenv("EYERAY_NOISE_DIRECT_ALL")) s.render.direct_light_every_sample = std::atoi(v) != 0;
  if (const char* v = std::getenv("EYERAY_NOISE_IRIS_DIRECT_ALL")) s.render.iris_direct_light_every_sample = std::atoi(v) != 0;
  if (const char* v = std::getenv("EYERAY_NOISE_BOUNCES")) s.render.max_bounces = std::atoi(v);
  if (std::getenv("EYERAY_NOISE_SMOOTH_SKIN")) s.materials.skin_detail.pore_depth_mm = s.materials.skin_detail.line_depth_mm = 0.0;
  const eyeray::pipeline::SceneRenderer renderer(d, s);
  const auto eyes = scene::scene_eyes(s);
  const auto& in = s.camera.intrinsics();
  const int width = in.width_px, height = in.height_px;

  sensor::SensorParameters params;
  if (d.sensor) {
    params = *d.sensor;
  } else {
    params = *sensor::sensor_preset("machine_vision_nir");
    params.auto_exposure_target_dn = 0.25 * ((1 << params.adc_bits) - 1);
  }
  const sensor::Sensor sensor_model(params, s.camera);
  double exposure_ms = params.exposure_ms;
  if (params.auto_exposure_target_dn) {
    render::RenderSettings cheap = s.render;
    cheap.samples_per_pixel = cheap.shading_samples_per_pixel = 4;
    const render::Integrator quick(s.camera, eyes, s.leds, renderer.tracer(), s.materials, cheap);
    exposure_ms = sensor_model.auto_exposure_ms(quick.render());
  }
  const double time_scale = exposure_ms / params.exposure_ms;

  // The crop around the eye(s), and the regions' interior pixels in it.
  const double n_eye = s.eye.geometry().cornea_refractive_index;
  const render::CoverageImage overview = render::render_coverage(s.camera, renderer.tracer(), n_eye, {}, 1);
  int x_lo = width, x_hi = -1, y_lo = height, y_hi = -1;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const auto l = static_cast<render::Label>(overview.label[static_cast<std::size_t>(y) * width + x]);
      if (l != render::Label::sclera && l != render::Label::iris) continue;
      x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x), y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
    }
  if (x_hi < 0) throw std::runtime_error(name + ": no eye in view");
  const int grow_x = (x_hi - x_lo + 1) / 4, grow_y = (y_hi - y_lo + 1) / 4;
  render::PixelRegion crop;
  crop.x0 = std::max(0, x_lo - grow_x);
  crop.y0 = std::max(0, y_lo - grow_y);
  crop.width = std::min(width, x_hi + 1 + grow_x) - crop.x0;
  crop.height = std::min(height, y_hi + 1 + grow_y) - crop.y0;
  const render::CoverageImage coverage = render::render_coverage(s.camera, renderer.tracer(), n_eye, crop, 4);

  // Two renders at the scene's own sample counts, seeds s and s + 1.
  render::RenderSettings settings_a = s.render;
  settings_a.padded_sobol = padded;
  render::RenderSettings settings_b = settings_a;
  settings_b.seed = settings_a.seed + 1;
  const render::Integrator integrator_a(s.camera, eyes, s.leds, renderer.tracer(), s.materials, settings_a);
  const render::Integrator integrator_b(s.camera, eyes, s.leds, renderer.tracer(), s.materials, settings_b);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();  // the process's CPU time (all threads)
  const std::vector<float> a = render_crop(integrator_a, crop);
  seconds_per_render = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  cpu_seconds_per_render = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const std::vector<float> b = render_crop(integrator_b, crop);

  const double k_dn = params.gain_dn_per_e;
  // (a - b) in DN, and the same through the PSF (clamped to the crop's edge).
  std::vector<double> diff_dn(a.size()), diff_psf_dn(a.size(), 0.0);
  for (int j = 0; j < crop.height; ++j)
    for (int i = 0; i < crop.width; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * crop.width + i;
      diff_dn[k] = k_dn * params.quantum_efficiency * sensor_model.photons_per_radiance(crop.x0 + i, crop.y0 + j) *
                   time_scale * (double(a[k]) - b[k]);
    }
  const sensor::PsfKernel& psf = sensor_model.psf();
  tbb::parallel_for(0, crop.height, [&](int j) {
    for (int i = 0; i < crop.width; ++i) {
      double sum = 0.0;
      for (int dy = -psf.radius_px; dy <= psf.radius_px; ++dy)
        for (int dx = -psf.radius_px; dx <= psf.radius_px; ++dx) {
          const int ii = std::clamp(i - dx, 0, crop.width - 1), jj = std::clamp(j - dy, 0, crop.height - 1);
          sum += psf.at(dx, dy) * diff_dn[static_cast<std::size_t>(jj) * crop.width + ii];
        }
      diff_psf_dn[static_cast<std::size_t>(j) * crop.width + i] = sum;
    }
  });
  const double dark_e = params.dark_current_e_per_s * 1e-3 * exposure_ms;
  const double temporal_dark_e2 = params.read_noise_e * params.read_noise_e + params.row_noise_e * params.row_noise_e + dark_e;
  std::array<RegionNoise, regions.size()> out{};
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const render::Label label = regions[r];
    double sum_psf_var_dn2 = 0.0;
    double sum_mean = 0.0, sum_var = 0.0, sum_signal_dn = 0.0, sum_mc_dn2 = 0.0, sum_sensor_dn2 = 0.0;
    long count = 0;
    std::vector<double> abs_diff_dn;
    for (int j = 1; j + 1 < crop.height; ++j)
      for (int i = 1; i + 1 < crop.width; ++i) {
        const int x = crop.x0 + i, y = crop.y0 + j;
        if (coverage.at(label, x, y) < 1.0f || coverage.glint[static_cast<std::size_t>(j) * crop.width + i] > 0.0f) continue;
        bool interior = true;
        for (int dj = -1; dj <= 1 && interior; ++dj)
          for (int di = -1; di <= 1; ++di)
            if (coverage.label[static_cast<std::size_t>(j + dj) * crop.width + i + di] != static_cast<std::uint8_t>(label)) {
              interior = false;
              break;
            }
        if (!interior) continue;
        const std::size_t k = static_cast<std::size_t>(j) * crop.width + i;
        const double mean = 0.5 * (double(a[k]) + b[k]);
        const double var = 0.5 * (double(a[k]) - b[k]) * (double(a[k]) - b[k]);
        const double e_per_radiance = params.quantum_efficiency * sensor_model.photons_per_radiance(x, y) * time_scale;
        const double mu_e = e_per_radiance * mean;
        sum_mean += mean;
        sum_var += var;
        sum_signal_dn += k_dn * mu_e;
        sum_mc_dn2 += k_dn * k_dn * e_per_radiance * e_per_radiance * var;
        sum_sensor_dn2 += k_dn * k_dn * (temporal_dark_e2 + mu_e) + 1.0 / 12.0;
        sum_psf_var_dn2 += 0.5 * diff_psf_dn[k] * diff_psf_dn[k];
        abs_diff_dn.push_back(k_dn * e_per_radiance * std::abs(double(a[k]) - b[k]) / std::sqrt(2.0));
        ++count;
      }
    RegionNoise& o = out[r];
    o.pixels = count;
    if (count == 0) continue;
    o.signal_dn = sum_signal_dn / count;
    o.mc_noise_dn = std::sqrt(sum_mc_dn2 / count);
    o.sensor_noise_dn = std::sqrt(sum_sensor_dn2 / count);
    o.relative_rmse = std::sqrt(sum_var / count) / (sum_mean / count);
    const auto middle = abs_diff_dn.begin() + static_cast<long>(abs_diff_dn.size() / 2);
    std::nth_element(abs_diff_dn.begin(), middle, abs_diff_dn.end());
    o.mc_noise_median_dn = *middle / 0.6745;
    o.mc_noise_psf_dn = std::sqrt(sum_psf_var_dn2 / count);
  }
  std::fprintf(stderr,
               "%s, padded Sobol %s: crop %d,%d %dx%d, exposure %.4g ms, spp %d (shading %d), branches %d x %d light, "
               "direct light at every sample %d; crop render %.2f s (CPU %.2f s)\n",
               name.c_str(), padded ? "on" : "off", crop.x0, crop.y0, crop.width, crop.height, exposure_ms,
               s.render.samples_per_pixel, renderer.integrator().shading_samples(), s.render.first_bounce_branches,
               s.render.first_bounce_light_branches, s.render.direct_light_every_sample ? 1 : 0, seconds_per_render,
               cpu_seconds_per_render);
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const RegionNoise& o = out[r];
    std::fprintf(stderr,
                 "  %-7s %6ld px  signal %8.2f DN  MC %7.3f DN (median pixel %7.3f)  sensor %7.3f DN  ratio %6.3f "
                 "(median pixel %6.3f)  rel.RMSE %.4f  MC after PSF %7.3f DN (ratio %6.3f)\n",
                 render::label_name(regions[r]), o.pixels, o.signal_dn, o.mc_noise_dn, o.mc_noise_median_dn,
                 o.sensor_noise_dn, o.sensor_noise_dn > 0 ? o.mc_noise_dn / o.sensor_noise_dn : 0.0,
                 o.sensor_noise_dn > 0 ? o.mc_noise_median_dn / o.sensor_noise_dn : 0.0, o.relative_rmse,
                 o.mc_noise_psf_dn, o.sensor_noise_dn > 0 ? o.mc_noise_psf_dn / o.sensor_noise_dn : 0.0);
  }
  return out;
}

void BM_NoiseSkinScleraIris(benchmark::State& state, const std::string& name) {
  std::array<RegionNoise, regions.size()> noise{};
  double seconds = 0.0, cpu_seconds = 0.0;
  for (auto _ : state) noise = measure(name, state.range(0) == 1, seconds, cpu_seconds);
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const std::string label = render::label_name(regions[r]);
    const RegionNoise& o = noise[r];
    state.counters[label + "_px"] = static_cast<double>(o.pixels);
    state.counters[label + "_signal_dn"] = o.signal_dn;
    state.counters[label + "_mc_noise_dn"] = o.mc_noise_dn;
    state.counters[label + "_sensor_noise_dn"] = o.sensor_noise_dn;
    state.counters[label + "_ratio"] = o.sensor_noise_dn > 0 ? o.mc_noise_dn / o.sensor_noise_dn : 0.0;
    state.counters[label + "_rel_rmse"] = o.relative_rmse;
    state.counters[label + "_mc_noise_median_dn"] = o.mc_noise_median_dn;
    state.counters[label + "_mc_noise_psf_dn"] = o.mc_noise_psf_dn;
    state.counters[label + "_ratio_psf"] = o.sensor_noise_dn > 0 ? o.mc_noise_psf_dn / o.sensor_noise_dn : 0.0;
    state.counters[label + "_ratio_median"] = o.sensor_noise_dn > 0 ? o.mc_noise_median_dn / o.sensor_noise_dn : 0.0;
  }
  state.counters["crop_render_s"] = seconds;
  state.counters["crop_render_cpu_s"] = cpu_seconds;
}
BENCHMARK_CAPTURE(BM_NoiseSkinScleraIris, head_mounted, std::string("setups/head-mounted.json"))
    ->ArgName("padded")->Arg(0)->Arg(1)
    ->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);
BENCHMARK_CAPTURE(BM_NoiseSkinScleraIris, vr_headset, std::string("setups/vr-headset.json"))
    ->ArgName("padded")->Arg(0)->Arg(1)
    ->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);
BENCHMARK_CAPTURE(BM_NoiseSkinScleraIris, remote_tracker, std::string("setups/remote-tracker.json"))
    ->ArgName("padded")->Arg(0)->Arg(1)
    ->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);
BENCHMARK_CAPTURE(BM_NoiseSkinScleraIris, near_eye_face, std::string("near-eye-face.json"))
    ->ArgName("padded")->Arg(0)->Arg(1)
    ->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);
BENCHMARK_CAPTURE(BM_NoiseSkinScleraIris, near_eye, std::string("near-eye.json"))
    ->ArgName("padded")->Arg(0)->Arg(1)
    ->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
