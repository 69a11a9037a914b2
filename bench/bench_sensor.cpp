// Benchmarks of the sensor's optics (docs/sensor.md "The optics"; report in docs/benchmarks.md):
// the pixel-integrated PSF's construction and its clamp-to-edge convolution of a 640 x 480
// image, for the near-eye example's lens (3 um pixels, N_w 4.4, 850 nm, sigma 2 um: a 53 x 53
// kernel) and a faster lens (f/2, N_w 2.2: smaller), and a whole frame (PSF, noise, blooming).
#include <benchmark/benchmark.h>

#include "eyeray/core/rng.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/sensor/optics.hpp"
#include "eyeray/sensor/sensor.hpp"

namespace {

namespace sensor = eyeray::sensor;

sensor::PsfSpec near_eye_lens(double working_f_number) {
  sensor::PsfSpec spec;
  spec.wavelength_um = 0.85;
  spec.working_f_number = working_f_number;
  spec.pixel_pitch_um = 3.0;
  spec.aberration_sigma_um = 2.0;
  return spec;
}

std::vector<double> test_image(int width, int height) {
  eyeray::core::Pcg32 rng(1, 2, 3, 4);
  std::vector<double> image(static_cast<std::size_t>(width) * height);
  for (auto& v : image) v = 1000.0 * rng.next_double();
  return image;
}

void BM_PsfKernel(benchmark::State& state) {
  const auto spec = near_eye_lens(0.1 * static_cast<double>(state.range(0)));
  int radius = 0;
  for (auto _ : state) {
    const auto k = sensor::make_psf_kernel(spec);
    radius = k.radius_px;
    benchmark::DoNotOptimize(k.weights.data());
  }
  state.counters["radius_px"] = radius;
}
BENCHMARK(BM_PsfKernel)->Arg(44)->Arg(22)->Unit(benchmark::kMillisecond);

void BM_PsfConvolution640x480(benchmark::State& state) {
  const auto k = sensor::make_psf_kernel(near_eye_lens(0.1 * static_cast<double>(state.range(0))));
  const auto image = test_image(640, 480);
  for (auto _ : state) {
    auto out = sensor::convolve(image, 640, 480, k);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["radius_px"] = k.radius_px;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 640 * 480);
}
BENCHMARK(BM_PsfConvolution640x480)->Arg(44)->Arg(22)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SensorFrame640x480(benchmark::State& state) {
  eyeray::model::CameraParameters c;
  c.intrinsics.width_px = 640;
  c.intrinsics.height_px = 480;
  c.intrinsics.fx_px = c.intrinsics.fy_px = 933.0;  // 2.8 mm at 3 um
  c.intrinsics.cx_px = 319.5;
  c.intrinsics.cy_px = 239.5;
  c.f_number = 4.0;
  c.focal_length_mm = 2.8;
  c.focus_distance_mm = 30.8;  // m = 0.1: N_w = 4.4
  auto p = *sensor::sensor_preset("machine_vision_nir");
  p.psf_enabled = state.range(0) != 0;
  const sensor::Sensor s(p, eyeray::model::Camera(c));
  const auto image = test_image(640, 480);
  std::vector<float> radiance(image.size());
  const double one_e = 1.0 / (p.quantum_efficiency * s.photons_per_radiance(320, 240));
  for (std::size_t k = 0; k < image.size(); ++k) radiance[k] = static_cast<float>(one_e * image[k]);
  radiance[240 * 640 + 320] = static_cast<float>(one_e * 1000.0 * p.full_well_e);  // a glint that blooms
  std::uint64_t frame = 0;
  for (auto _ : state) {
    auto dn = s.expose(radiance, p.exposure_ms, frame++);
    benchmark::DoNotOptimize(dn.data());
  }
}
BENCHMARK(BM_SensorFrame640x480)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
