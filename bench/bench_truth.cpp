// Benchmark: analytic ground truth of one scene (64 pupil, 64 iris and 64 limbus contour
// points, 4 LEDs), single thread. Target (issue 2): at most 50 us. And the visible pupil
// area of the near-eye face example (lids, lashes, skin): adaptive cells against the fixed
// 48 x 256 grid it replaced. docs/benchmarks.md is written by bench/update-benchmarks-doc.sh.
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "eyeray/core/sphere_overlaps.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

eyeray::scene::Scene make_scene() {
  const auto doc = nlohmann::json::parse(R"({
    "camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
               "focal_length_mm": 2.8, "pixel_pitch_um": 3.0,
               "distortion": [-0.05, 0.01, 0, 0, 0]},
    "eye": {"gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34]}, {"position_mm": [24, -16, 30]},
             {"position_mm": [-14, 10, 36]}, {"position_mm": [20, 14, 34]}],
    "truth": {"pupil_contour_points": 64, "iris_contour_points": 64, "limbus_contour_points": 64}
  })");
  return eyeray::scene::build_scene(eyeray::scene::parse_scene(doc));
}

void BM_GroundTruth(benchmark::State& state) {
  const auto scene = make_scene();
  for (auto _ : state) {
    auto t = eyeray::truth::compute_ground_truth(scene.camera, scene.eye, scene.leds, scene.truth);
    benchmark::DoNotOptimize(t);
  }
}
BENCHMARK(BM_GroundTruth)->Unit(benchmark::kMicrosecond);

// The issue's configuration: 64 pupil contour points with their ellipse, 4 LEDs' glints,
// the refracted pupil centre and the 3-D points; iris and limbus contours off.
void pupil_and_glints(benchmark::State& state, bool with_area) {
  auto scene = make_scene();
  eyeray::truth::Options options;
  options.iris_contour_points = 0;
  options.limbus_contour_points = 0;
  if (!with_area) options.pupil_area_rings = 0;
  for (auto _ : state) {
    auto t = eyeray::truth::compute_ground_truth(scene.camera, scene.eye, scene.leds, options);
    benchmark::DoNotOptimize(t);
  }
}

void BM_PupilAndGlints(benchmark::State& state) { pupil_and_glints(state, true); }
BENCHMARK(BM_PupilAndGlints)->Unit(benchmark::kMicrosecond);

// The same without the pupil's refracted area (truth.pupil_area_rings = 0): the area's share.
void BM_PupilAndGlintsWithoutArea(benchmark::State& state) { pupil_and_glints(state, false); }
BENCHMARK(BM_PupilAndGlintsWithoutArea)->Unit(benchmark::kMicrosecond);

void BM_PupilContourOnly(benchmark::State& state) {
  auto scene = make_scene();
  for (auto _ : state) {
    const double z = scene.eye.geometry().iris_plane_z_mm();
    for (int k = 0; k < 64; ++k) {
      auto p = eyeray::truth::image_through_cornea(
          scene.camera, scene.eye, scene.eye.circle_point_eye(2.0, z, 2.0 * 3.14159265358979 * k / 64));
      benchmark::DoNotOptimize(p);
    }
  }
}
BENCHMARK(BM_PupilContourOnly)->Unit(benchmark::kMicrosecond);

void BM_SceneParseAndBuild(benchmark::State& state) {
  for (auto _ : state) {
    auto s = make_scene();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_SceneParseAndBuild)->Unit(benchmark::kMicrosecond);

eyeray::scene::Scene near_eye_face() {
  return eyeray::scene::build_scene(
      eyeray::scene::load_scene_file(std::string(EYERAY_SOURCE_DIR) + "/examples/near-eye-face.json"));
}

// The argument k: truth.pupil_area_tolerance = 10^-k (3: the default).
void BM_PupilAreaNearEyeFace(benchmark::State& state) {
  auto s = near_eye_face();
  s.truth.pupil_area_tolerance = std::pow(10.0, -static_cast<double>(state.range(0)));
  for (auto _ : state) {
    auto a = eyeray::truth::compute_pupil_area(s.camera, s.eye, s.face, s.truth);
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_PupilAreaNearEyeFace)->Arg(2)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_PupilAreaGrid48x256NearEyeFace(benchmark::State& state) {
  const auto s = near_eye_face();
  for (auto _ : state) {
    auto a = eyeray::truth::compute_pupil_area_grid(s.camera, s.eye, s.face, 48, 256);
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_PupilAreaGrid48x256NearEyeFace)->Unit(benchmark::kMillisecond);

void BM_GroundTruthNearEyeFace(benchmark::State& state) {
  const auto s = near_eye_face();
  for (auto _ : state) {
    auto t = eyeray::scene::scene_ground_truth(s);
    benchmark::DoNotOptimize(t);
  }
}
BENCHMARK(BM_GroundTruthNearEyeFace)->Unit(benchmark::kMillisecond);

}  // namespace

// The LEDs-apart rule on a user-sized list (issue 14): n balls of radius 1 mm on a 3 mm
// lattice, none touching; the pairwise test it replaced took 157 s at n = 100 000.
void BM_LedsApart(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<eyeray::core::Ball> balls;
  for (int i = 0; i < n; ++i)
    balls.push_back({eyeray::core::Vec3(3.0 * (i % 50), 3.0 * ((i / 50) % 50), 3.0 * (i / 2500)), 1.0});
  for (auto _ : state) benchmark::DoNotOptimize(eyeray::core::overlapping_balls(balls));
  state.SetComplexityN(n);
}
BENCHMARK(BM_LedsApart)->RangeMultiplier(10)->Range(1000, 100000)->Unit(benchmark::kMillisecond)->Complexity();

BENCHMARK_MAIN();
