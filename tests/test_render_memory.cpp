// The render's memory estimate (render_memory.hpp) against independent measures: the buffers
// the renderer really allocates for a small image (their bytes per pixel are the estimate's
// phases'); the peak resident memory of `eyeray render` as the kernel counts it (getrusage of
// the child), within a fifth; the refusal before anything is written, with the memory to
// compare against injected (the library) or set by RLIMIT_AS (the CLI); and the limits read
// from the system.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>

#include "eyeray/core/errors.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/render_memory.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/sensor.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace pipeline = eyeray::pipeline;
namespace scene = eyeray::scene;
using eyeray::core::ValidationError;
using eyeray::test_support::read_text;
using eyeray::test_support::TempDir;

const fs::path source_dir = EYERAY_SOURCE_DIR;

double phase_buffers(const std::vector<pipeline::MemoryPhase>& phases, const std::string& file) {
  const auto it = std::find_if(phases.begin(), phases.end(), [&](const auto& p) { return p.file == file; });
  EXPECT_NE(it, phases.end()) << file;
  return it == phases.end() ? 0.0 : it->buffer_bytes;
}

template <typename T>
double bytes_of(const std::vector<T>& v) {
  return static_cast<double>(v.size() * sizeof(T));
}

TEST(RenderMemory, ThePhasesHoldTheBuffersTheRendererAllocates) {
  const auto d = scene::parse_scene(scene::Json::parse(R"({"camera": {"resolution_px": [48, 36], "f_number": 2,
      "focal_length_mm": 4, "pixel_pitch_um": 30},
      "leds": [{}], "sensor": {}, "render": {"samples_per_pixel": 1, "coverage_samples_per_axis": 1}})"));
  const auto s = scene::build_scene(d);
  const double pixels = 48.0 * 36.0;
  const pipeline::SceneRenderer renderer(d, s);
  const std::vector<float> radiance = renderer.render();
  const auto coverage = eyeray::render::render_coverage(s.camera, renderer.tracer(), s.eye.geometry().cornea_refractive_index,
                                                        {}, 1);
  const auto geometry = eyeray::render::render_geometry(s.camera, renderer.tracer());
  const eyeray::sensor::Sensor sensor(*d.sensor, s.camera);
  const auto dn = sensor.expose(radiance, d.sensor->exposure_ms, 0);
  const auto dn8 = pipeline::quantise(radiance, s.white_radiance, 8);
  const auto overlay = pipeline::draw_overlay(dn8, 48, 36, scene::scene_ground_truth(s));

  const double r = bytes_of(radiance) / pixels;
  double cov = bytes_of(coverage.glint) + bytes_of(coverage.label) + bytes_of(coverage.eye);
  for (const auto& plane : coverage.coverage) cov += bytes_of(plane);
  cov /= pixels;
  const double geo = (bytes_of(geometry.depth_mm) + bytes_of(geometry.normal_x) + bytes_of(geometry.normal_y) +
                      bytes_of(geometry.normal_z)) / pixels;
  // The sensor's maps: PRNU and DSNU (measured), photons per radiance (one double per pixel).
  const double maps = (bytes_of(sensor.prnu_pattern()) + bytes_of(sensor.dsnu_pattern())) / pixels + sizeof(double);
  const double values = bytes_of(dn8) / pixels;  // quantise's 16-bit values, as the labels' widened copy

  const auto phases = pipeline::memory_phases(pipeline::RenderOutputs::render_job(true));
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "rendering"), r);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "coverage.exr"), r + cov);
  // The labels and eye ids widened to 16 bits, then the PNG's rows of bytes.
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "labels.png"), r + cov + values + 1.0);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "depth.exr"), r + geo);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "normals.exr"), r + geo);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "image.png"), r + values + 1.0);
  // The overlay and io's copy of it.
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "overlay.png"), r + values + 2.0 * static_cast<double>(overlay.size()) / pixels);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "image16.png"), r + values + 2.0);
  // The exposure's peak: the mean photons, their padded copy and their blur (doubles), above the
  // charge and the read noise (doubles) with the digital numbers and the PNG's rows.
  EXPECT_GT(3.0 * sizeof(double), 2.0 * sizeof(double) + bytes_of(dn) / pixels + 2.0);
  EXPECT_DOUBLE_EQ(phase_buffers(phases, "sensor.png"), r + maps + 3.0 * sizeof(double));
  // A dataset writes only its files: no overlay, eye ids, coverage, depth or normals.
  const auto dataset = pipeline::memory_phases(pipeline::RenderOutputs::dataset({"image", "labels", "truth"}));
  std::vector<std::string> files;
  for (const auto& p : dataset) files.push_back(p.file);
  EXPECT_EQ(files, (std::vector<std::string>{"rendering", "image.png", "labels.png"}));
}

/// The peak resident memory (bytes) of `eyeray render` on `scene_file`, as the kernel counts
/// it: getrusage of a child process that runs it (in a fork of its own, so that no other run
/// of this test counts).
double measured_peak_bytes(const fs::path& scene_file, const fs::path& output) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return -1.0;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipe_fds[0]);
    const std::string command = std::string("'") + EYERAY_CLI + "' render '" + scene_file.string() + "' -o '" +
                                output.string() + "' --threads 1 >/dev/null 2>&1";
    const int status = std::system(command.c_str());
    struct rusage usage {};
    ::getrusage(RUSAGE_CHILDREN, &usage);
    const double bytes = status == 0 ? 1024.0 * static_cast<double>(usage.ru_maxrss) : -1.0;
    (void)!::write(pipe_fds[1], &bytes, sizeof bytes);
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  double bytes = -1.0;
  (void)!::read(pipe_fds[0], &bytes, sizeof bytes);
  ::close(pipe_fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return bytes;
}

// The estimate against the kernel's count of a real render's peak: a bare eye filling the
// image (its normals compress least), and the face (its meshes in the scene's share).
TEST(RenderMemory, TheEstimateIsWithinAFifthOfTheMeasuredPeak) {
  const TempDir dir;
  const std::vector<std::pair<std::string, scene::Json>> cases = {
      {"bare eye",
       scene::Json::parse(R"({"camera": {"resolution_px": [1024, 768], "fx_px": 2400}, "leds": [{}],
           "render": {"samples_per_pixel": 1, "coverage_samples_per_axis": 1}})")},
      {"face", [] {
         scene::Json d = scene::read_json_file(source_dir / "examples" / "near-eye-face.json");
         d["camera"]["resolution_px"] = {1024, 768};
         d["camera"]["pixel_pitch_um"] = 3.0 * 640.0 / 1024.0;
         d["render"] = {{"samples_per_pixel", 1}, {"coverage_samples_per_axis", 1}};
         return d;
       }()}};
  for (const auto& [name, document] : cases) {
    const fs::path file = dir / (name + ".json");
    std::ofstream(file) << document.dump();
    const auto d = scene::load_scene_file(file);
    const auto estimate = pipeline::estimate_render_memory(d, scene::build_scene(d),
                                                           pipeline::RenderOutputs::render_job(d.sensor.has_value()));
    const double measured = measured_peak_bytes(file, dir / name);
    ASSERT_GT(measured, 0.0) << name << ": the render failed";
    const double ratio = static_cast<double>(estimate.total_bytes()) / measured;
    EXPECT_GT(ratio, 0.8) << name << ": estimate " << pipeline::show_bytes(estimate.total_bytes()) << ", measured "
                          << pipeline::show_bytes(static_cast<std::uint64_t>(measured));
    EXPECT_LT(ratio, 1.2) << name << ": estimate " << pipeline::show_bytes(estimate.total_bytes()) << ", measured "
                          << pipeline::show_bytes(static_cast<std::uint64_t>(measured));
  }
}

/// The one message of the ValidationError that `run` throws ("" when it throws none, or more).
std::string refusal(const std::function<void()>& run) {
  try {
    run();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.messages().size(), 1u);
    return e.messages().size() == 1 ? e.messages()[0] : "";
  }
  ADD_FAILURE() << "not refused";
  return "";
}

TEST(RenderMemory, ARenderThatCannotFitIsRefusedBeforeAnythingIsWritten) {
  const auto d = scene::parse_scene(scene::Json::parse(R"({"camera": {"resolution_px": [16, 12], "fx_px": 40},
      "render": {"samples_per_pixel": 1, "coverage_samples_per_axis": 1}})"));
  const auto s = scene::build_scene(d);
  const auto outputs = pipeline::RenderOutputs::render_job(false);
  const auto estimate = pipeline::estimate_render_memory(d, s, outputs);
  // 16 MB for the process, the iris relief's table (4-byte floats on 513 rings x 4096 angles,
  // 8.4 MB: the relief is on by default) and 53.6 bytes per pixel (while normals.exr is written).
  EXPECT_EQ(estimate.peak_phase, "normals.exr");
  EXPECT_NEAR(estimate.bytes_per_pixel, 4.0 + 16.0 + 4.0 * 0.7 * 12.0, 1e-12);
  EXPECT_EQ(estimate.total_bytes(), 16000000u + 4u * 513u * 4096u + static_cast<std::uint64_t>(std::ceil(53.6 * 192)));

  const TempDir dir;
  pipeline::RenderJobOptions options;
  options.output_directory = dir / "out";
  options.available_memory = pipeline::AvailableMemory{estimate.total_bytes() - 1, "a test's limit"};
  EXPECT_EQ(refusal([&] { pipeline::run_render_job(d, s, options); }),
            "camera.resolution_px = [16, 12]: the render needs about 24.4 MB (53.6 bytes per pixel at its peak, writing "
            "normals.exr, and 24.4 MB for the scene), more than the 24.4 MB available (a test's limit); outputs: "
            "radiance.exr, image.png, overlay.png, image16.png, labels.png, eyes.png, coverage.exr, depth.exr, "
            "normals.exr. Render fewer pixels (camera.resolution_px, with the intrinsics scaled)");
  EXPECT_FALSE(fs::exists(dir / "out"));
  // Exactly what it needs: rendered.
  options.available_memory = pipeline::AvailableMemory{estimate.total_bytes(), "a test's limit"};
  pipeline::run_render_job(d, s, options);
  EXPECT_TRUE(fs::exists(dir / "out" / "render.json"));
}

TEST(RenderMemory, DatasetsAndSequencesAreRefusedBeforeAnythingIsWritten) {
  const TempDir dir;
  const fs::path examples = source_dir / "examples";
  const pipeline::AvailableMemory tiny{1000000, "a test's limit"};
  const auto spec = pipeline::parse_dataset(
      scene::Json::parse(R"({"schema": "eyeray.dataset/1", "scene": "minimal.json", "count": 2})"), examples);
  pipeline::DatasetOptions options;
  options.output_directory = dir / "dataset";
  options.available_memory = tiny;
  const std::string dataset = refusal([&] { pipeline::run_dataset(spec, options); });
  EXPECT_EQ(dataset.rfind("sample 0: camera.resolution_px = [640, 480]: the render needs about 40.7 MB", 0), 0u) << dataset;  // with the relief's table
  // The dataset's files only: the image, the labels (the truth is no image).
  EXPECT_NE(dataset.find("writing labels.png"), std::string::npos) << dataset;
  EXPECT_NE(dataset.find("outputs: image.png, labels.png."), std::string::npos) << dataset;
  EXPECT_FALSE(fs::exists(dir / "dataset"));

  const auto sequence = pipeline::parse_sequence(
      scene::Json::parse(R"({"schema": "eyeray.sequence/1", "scene": "minimal.json", "frames": 2})"), examples);
  pipeline::SequenceOptions sequence_options;
  sequence_options.output_directory = dir / "sequence";
  sequence_options.available_memory = tiny;
  const std::string frame = refusal([&] { pipeline::run_sequence(sequence, sequence_options); });
  EXPECT_EQ(frame.rfind("frame_0000: camera.resolution_px = [640, 480]: the render needs about", 0), 0u) << frame;
  EXPECT_FALSE(fs::exists(dir / "sequence"));
}

TEST(RenderMemory, TheLimitIsTheLeastOfTheSystemsLimits) {
  const auto a = pipeline::available_memory();
  const double physical = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGE_SIZE));
  EXPECT_GT(a.bytes, 0u);
  EXPECT_LE(static_cast<double>(a.bytes), physical);
  // Under an address-space limit below the rest (set in a child, which reports by its status).
  const std::uint64_t limit = std::min<std::uint64_t>(a.bytes / 2, std::uint64_t{3} << 30);
  const pid_t pid = ::fork();
  if (pid == 0) {
    struct rlimit r {limit, limit};
    if (::setrlimit(RLIMIT_AS, &r) != 0) ::_exit(3);
    const auto b = pipeline::available_memory();
    ::_exit(b.bytes == limit && b.source == "RLIMIT_AS" ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "available_memory() under RLIMIT_AS = " << limit;
}

// The CLI: the allowed 16384 x 16384 needs some 14.4 GB; under a 2 GB address space it is
// refused as bad input (exit 2), naming the field, the estimate and the limit, and nothing is
// written. `validate` tells the estimate.
TEST(RenderMemory, TheCliRefusesARenderThatCannotFit) {
  const TempDir dir;
  std::ofstream(dir / "big.json") << R"({"camera": {"resolution_px": [16384, 16384], "fx_px": 30000}})";
  const std::string cli = std::string("'") + EYERAY_CLI + "'";
  const std::string run = "ulimit -v 2000000 && exec " + cli + " render '" + (dir / "big.json").string() + "' -o '" +
                          (dir / "out").string() + "' 2>'" + (dir / "err").string() + "'";
  const int status = std::system(("bash -c \"" + run + "\"").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = read_text(dir / "err");
  EXPECT_NE(err.find("camera.resolution_px = [16384, 16384]: the render needs about 14.4 GB (53.6 bytes per pixel at "
                     "its peak, writing normals.exr, and 24.4 MB for the scene), more than the 2.05 GB available (RLIMIT_AS)"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(dir / "out"));
  const int validated = std::system((cli + " validate '" + (dir / "big.json").string() + "' >'" + (dir / "out.txt").string() + "'").c_str());
  EXPECT_EQ(validated, 0);
  EXPECT_NE(read_text(dir / "out.txt").find("render memory: about 14.4 GB (53.6 bytes per pixel for 16384 x 16384 pixels"),
            std::string::npos)
      << read_text(dir / "out.txt");
}

}  // namespace
