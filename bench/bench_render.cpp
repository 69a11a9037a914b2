// Benchmarks of the renderer: the radiance image of the bundled near-eye example (640 x 480,
// 16 and 64 samples per pixel, all threads), Embree's raw ray throughput on the same scene,
// and labels + coverage at 4 x 4 and 8 x 8 stratified samples per pixel. Report: bench/README in docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>

#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/sensor.hpp"

namespace {

using eyeray::core::Vec3;
using namespace eyeray::model;

struct NearEye {
  Camera camera;
  Eye eye;
};

NearEye near_eye() {
  CameraParameters c;
  c.position_mm = {8.0, -24.0, 36.0};
  c.rotation_world_from_camera = look_at_rotation(c.position_mm, {0.0, 0.0, 10.0}, Vec3::UnitY());
  c.intrinsics.fx_px = c.intrinsics.fy_px = 933.0;
  c.intrinsics.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  EyeParameters e;
  e.gaze.horizontal_deg = 10.0;
  return {Camera(c), Eye::build(e)};
}

void BM_EmbreeRayQueries(benchmark::State& state) {
  const NearEye s = near_eye();
  const eyeray::render::RayTracer tracer(s.eye, {});
  // Rays from the camera through a 64 x 64 grid over the image.
  std::vector<Vec3> dirs;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      const auto m = s.camera.pixel_to_normalized({i * 10.0, j * 7.5});
      dirs.push_back(s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized());
    }
  std::size_t hits = 0;
  for (auto _ : state) {
    for (const auto& d : dirs) hits += tracer.intersect(s.camera.position_world(), d).has_value();
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * dirs.size()));
}
BENCHMARK(BM_EmbreeRayQueries)->Unit(benchmark::kMicrosecond);

void BM_CoverageNearEye640x480(benchmark::State& state) {
  const NearEye s = near_eye();
  const eyeray::render::RayTracer tracer(s.eye, {});
  const int spp_axis = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto img = eyeray::render::render_coverage(s.camera, tracer, 1.3375, {}, spp_axis);
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * spp_axis * spp_axis);
}
BENCHMARK(BM_CoverageNearEye640x480)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond)->UseRealTime();

eyeray::scene::Scene example_scene(const char* name = "near-eye.json") {
  return eyeray::scene::build_scene(
      eyeray::scene::load_scene_file(std::string(EYERAY_SOURCE_DIR) + "/examples/" + name));
}

void BM_RenderNearEyeExample640x480(benchmark::State& state) {
  auto s = example_scene();
  s.render.samples_per_pixel = static_cast<int>(state.range(0));
  const eyeray::render::RayTracer tracer(s.eye, s.leds);
  const eyeray::render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  for (auto _ : state) {
    auto img = integrator.render();
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * state.range(0));  // camera samples
}
BENCHMARK(BM_RenderNearEyeExample640x480)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The same with the sclera's subsurface scattering on (render.materials.sclera_scattering,
// its defaults): the random walk and the LEDs' manifold NEE at its vertices.
void BM_RenderNearEyeExample640x480Subsurface(benchmark::State& state) {
  auto s = example_scene();
  s.render.samples_per_pixel = static_cast<int>(state.range(0));
  s.materials.sclera_scattering.enabled = true;
  const eyeray::render::RayTracer tracer(s.eye, s.leds);
  const eyeray::render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  for (auto _ : state) {
    auto img = integrator.render();
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * state.range(0));
}
BENCHMARK(BM_RenderNearEyeExample640x480Subsurface)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The same at 64 spp with the iris's relief off (arg 0) and on at its default (arg 1): the
// relief's cost (normal, masking and shadowing marches per iris vertex).
void BM_RenderNearEyeIrisRelief640x480(benchmark::State& state) {
  auto s = example_scene();
  s.materials.iris_relief = state.range(0) == 1;
  const eyeray::render::RayTracer tracer(s.eye, s.leds);
  const eyeray::render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  for (auto _ : state) {
    auto img = integrator.render();
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * s.render.samples_per_pixel);
}
BENCHMARK(BM_RenderNearEyeIrisRelief640x480)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// Tabulating the relief (iris_relief.hpp): the height table built once per eye per render, in
// the Integrator's construction (which the render benchmarks above leave out of their loop).
void BM_IrisReliefTable(benchmark::State& state) {
  const eyeray::render::ProceduralIris iris(eyeray::render::IrisPreset::light, 1);
  for (auto _ : state) {
    eyeray::render::IrisRelief relief(iris, 0.08);
    benchmark::DoNotOptimize(relief);
  }
}
BENCHMARK(BM_IrisReliefTable)->Unit(benchmark::kMillisecond)->UseRealTime();

// The near-eye example with the whole face (lids, lashes, periocular skin, caruncle), at its
// own settings (8 shading samples, 4 bounces) and the given samples per pixel.
void BM_RenderNearEyeFaceExample640x480(benchmark::State& state) {
  auto s = example_scene("near-eye-face.json");
  s.render.samples_per_pixel = static_cast<int>(state.range(0));
  const eyeray::render::RayTracer tracer(s.eye, s.leds, s.face);
  const eyeray::render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  for (auto _ : state) {
    auto img = integrator.render();
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * state.range(0));
}
BENCHMARK(BM_RenderNearEyeFaceExample640x480)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The saccade example in motion (examples/saccade-blur.json: the near-eye face 8 ms into a
// 10-degree saccade, its keys built once outside the timing), and the same scene still: the
// cost of a time per sample, the eyes posed per sample and the face's motion blur. Arg 1: a
// rolling shutter (30 us a row) over the same exposure.
void BM_RenderSaccadeExample640x480(benchmark::State& state) {
  auto d = eyeray::scene::load_scene_file(std::string(EYERAY_SOURCE_DIR) + "/examples/saccade-blur.json");
  if (state.range(0) == 1) d.motion->row_time_us = 30.0;
  if (state.range(0) == 2) d.motion.reset();
  const auto s = eyeray::scene::build_scene(d);
  const eyeray::pipeline::SceneRenderer renderer(d, s);
  for (auto _ : state) {
    auto img = renderer.render();
    benchmark::DoNotOptimize(img);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480 * s.render.samples_per_pixel);
}
BENCHMARK(BM_RenderSaccadeExample640x480)->ArgName("rolling1_still2")->Arg(0)->Arg(1)->Arg(2)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The ground truth of the saccade example: the still scene at mid-exposure and the motion's
// own (start and end ellipses, the mean centre over 256 steps); with a rolling shutter (arg 1)
// the ellipse of each of the 480 rows instead of the mean.
void BM_MotionTruthSaccadeExample(benchmark::State& state) {
  auto d = eyeray::scene::load_scene_file(std::string(EYERAY_SOURCE_DIR) + "/examples/saccade-blur.json");
  if (state.range(0) == 1) d.motion->row_time_us = 30.0;
  const auto s = eyeray::scene::build_scene(d);
  for (auto _ : state) {
    auto document = eyeray::pipeline::truth_document(d, s);
    benchmark::DoNotOptimize(document);
  }
}
BENCHMARK(BM_MotionTruthSaccadeExample)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Dataset throughput (issue 6): `eyeray dataset` of the near-eye face example (eye with lids,
// lashes and skin; image, labels, truth and the sensor frame per sample, gaze and pupil
// sampled) into a fresh directory, 4 samples per iteration, at 320 x 240 with 16 samples per
// pixel (arg 0) and 640 x 480 with 64 (arg 1); items are images.
void BM_DatasetNearEyeFace(benchmark::State& state) {
  const bool large = state.range(0) == 1;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "eyeray-bench-dataset";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string spec_file = (dir / "spec.json").string();
  {
    std::ofstream spec(spec_file);
    spec << R"({"schema": "eyeray.dataset/1", "scene": ")" << EYERAY_SOURCE_DIR << R"(/examples/near-eye-face.json",
      "count": 4, "seed": 1, "parameters": {
        "eye.gaze.target_mm": {"uniform": [[-350, -250, 1000], [350, 300, 1000]]},
        "eye.pupil_radius_mm": {"truncated_normal": {"mean": 2.2, "sigma": 0.7, "low": 1.0, "high": 3.8}},
        "camera.resolution_px": {"list": [)" << (large ? "[640, 480]" : "[320, 240]") << R"(]},
        "render.samples_per_pixel": {"list": [)" << (large ? 64 : 16) << "]}}}";
  }
  const auto spec = eyeray::pipeline::load_dataset_file(spec_file);
  int run = 0;
  for (auto _ : state) {
    eyeray::pipeline::DatasetOptions options;
    options.output_directory = dir / ("run" + std::to_string(run++));
    auto report = eyeray::pipeline::run_dataset(spec, options);
    benchmark::DoNotOptimize(report);
  }
  state.SetItemsProcessed(state.iterations() * 4);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DatasetNearEyeFace)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// (The face example's whole ground truth, BM_GroundTruthNearEyeFace, is in bench_truth.cpp.)

// Embree's raw throughput on the example scene (eye and LEDs): one primary ray per pixel,
// single thread.
void BM_EmbreeRaysNearEyeExample(benchmark::State& state) {
  const auto s = example_scene();
  const eyeray::render::RayTracer tracer(s.eye, s.leds);
  std::vector<Vec3> dirs;
  for (int y = 0; y < 480; y += 4)
    for (int x = 0; x < 640; x += 4) {
      const auto m = s.camera.pixel_to_normalized({double(x), double(y)});
      dirs.push_back(s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized());
    }
  std::size_t hits = 0;
  for (auto _ : state)
    for (const auto& d : dirs) hits += tracer.intersect(s.camera.position_world(), d).has_value();
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * dirs.size()));
}
BENCHMARK(BM_EmbreeRaysNearEyeExample)->Unit(benchmark::kMicrosecond);

}  // namespace

// The sensor's frame of a 640 x 480 radiance image (issue 5's target: well under 10 ms):
// Poisson shot and dark noise, read and row noise, fixed patterns, quantisation, on the
// threads available; the near-eye face example's radiance (rendered at 4 spp), exposed so
// that its mean is a quarter of the range (auto-exposure).
void BM_SensorExpose640x480(benchmark::State& state) {
  auto s = example_scene("near-eye-face.json");
  s.render.samples_per_pixel = 4;
  const eyeray::render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto radiance = eyeray::render::Integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render).render();
  auto params = *eyeray::sensor::sensor_preset(state.range(0) == 0 ? "machine_vision_nir" : "webcam_nir");
  params.auto_exposure_target_dn = 0.25 * ((1 << params.adc_bits) - 1);
  params.exposure_ms = eyeray::sensor::Sensor(params, s.camera).auto_exposure_ms(radiance);
  const eyeray::sensor::Sensor sensor(params, s.camera);
  std::uint64_t frame = 0;
  for (auto _ : state) {
    auto dn = sensor.expose(radiance, params.exposure_ms, frame++);
    benchmark::DoNotOptimize(dn);
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480);
}
BENCHMARK(BM_SensorExpose640x480)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
