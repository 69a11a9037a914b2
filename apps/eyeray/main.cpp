// eyeray: the command-line front end (thin: parsing of arguments, then library calls).
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/atomic_file.hpp"
#include "eyeray/exchange/etsimul.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/exchange/truth_json.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

int report_validation(const std::string& file, const eyeray::core::ValidationError& e) {
  std::cerr << "eyeray: " << file << ": invalid scene:\n";
  for (const auto& m : e.messages()) std::cerr << "  " << m << "\n";
  return 2;
}

/// A progress bar with ETA on stderr (only when stderr is a terminal).
class ProgressBar {
 public:
  ProgressBar() : start_(std::chrono::steady_clock::now()) {}
  void operator()(int done, int total) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double fraction = static_cast<double>(done) / total;
    const double eta = fraction > 0.0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
    constexpr int width = 40;
    const int filled = static_cast<int>(fraction * width);
    std::fprintf(stderr, "\r[%.*s%*s] %5.1f %%  %6.1f s elapsed, ETA %6.1f s", filled,
                 "########################################", width - filled, "", 100.0 * fraction,
                 elapsed, eta);
    if (done == total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// A progress callback drawing the bar on a terminal, or none.
std::function<void(int, int)> terminal_progress() {
  if (!isatty(STDERR_FILENO)) return {};
  auto bar = std::make_shared<ProgressBar>();
  return [bar](int done, int total) { (*bar)(done, total); };
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"eyeray: near-infrared eye images with exact analytic ground truth"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(EYERAY_VERSION));

  std::string scene_file;
  std::string output_file;
  auto* truth_cmd = app.add_subcommand("truth", "compute the analytic ground truth of a scene");
  truth_cmd->add_option("scene", scene_file, "scene file (JSON)")->required();
  truth_cmd->add_option("-o,--output", output_file, "truth file to write (default: stdout)");

  auto* validate_cmd = app.add_subcommand("validate", "check a scene file and report problems");
  validate_cmd->add_option("scene", scene_file, "scene file (JSON)")->required();
  std::vector<std::string> overrides;
  const char* set_help = "override a scene field before it is read: key.path=value (JSON value; repeatable)";
  truth_cmd->add_option("--set", overrides, set_help);
  validate_cmd->add_option("--set", overrides, set_help);

  std::string output_directory;
  std::optional<int> spp, threads;
  std::optional<long long> seed;
  auto* render_cmd = app.add_subcommand(
      "render", "render the image, its auxiliary images and the ground truth into a directory");
  render_cmd->add_option("scene", scene_file, "scene file (JSON)")->required();
  render_cmd->add_option("-o,--output", output_directory, "output directory")->required();
  render_cmd->add_option("--spp", spp, "samples per pixel (overrides render.samples_per_pixel)")
      ->check(CLI::Range(1, 1 << 20));
  render_cmd->add_option("--threads", threads, "worker threads (default: all cores)")
      ->check(CLI::Range(1, 1024));
  render_cmd->add_option("--seed", seed, "random seed (overrides render.seed)")
      ->check(CLI::Range(0LL, 2147483647LL));
  render_cmd->add_option("--set", overrides, set_help);

  std::string sequence_file;
  auto* sequence_cmd = app.add_subcommand(
      "sequence", "render the frames of a sequence (key-framed scene fields) into numbered directories");
  sequence_cmd->add_option("spec", sequence_file, "sequence file (JSON, docs/sequences.md)")->required();
  sequence_cmd->add_option("-o,--output", output_directory, "output directory")->required();
  sequence_cmd->add_option("--spp", spp, "samples per pixel for every frame")->check(CLI::Range(1, 1 << 20));
  sequence_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(1, 1024));

  std::string radiance_file, sensor_output;
  std::optional<std::int64_t> noise_seed, image_index;
  auto* expose_cmd = app.add_subcommand(
      "expose", "re-expose a rendered radiance image through the scene's sensor (new noise, no new render)");
  expose_cmd->add_option("scene", scene_file, "scene file (JSON) with a sensor section")->required();
  expose_cmd->add_option("--radiance", radiance_file, "radiance.exr written by eyeray render")->required();
  expose_cmd->add_option("-o,--output", sensor_output, "PNG to write")->required();
  expose_cmd->add_option("--noise-seed", noise_seed, "the temporal noise's seed (overrides sensor.noise_seed)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{2147483647}));
  expose_cmd->add_option("--image-index", image_index, "the frame's index for the noise (overrides render.image_index)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{2147483647}));
  expose_cmd->add_option("--set", overrides, set_help);

  std::string dataset_file, shard_text;
  auto* dataset_cmd = app.add_subcommand(
      "dataset", "generate a dataset: sampled scenes rendered with their truth and a manifest (resumable, shardable)");
  dataset_cmd->add_option("spec", dataset_file, "dataset spec (JSON, docs/datasets.md)");
  dataset_cmd->add_option("-o,--output", output_directory, "output directory");
  dataset_cmd->add_option("--shard", shard_text, "render only shard K of N (K/N, 0 <= K < N; samples i with i mod N = K)");
  dataset_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  std::vector<std::string> merge_inputs;
  std::string merge_output;
  auto* merge_cmd = dataset_cmd->add_subcommand("merge", "gather the shards of one dataset from several directories");
  merge_cmd->add_option("inputs", merge_inputs, "dataset directories")->required();
  merge_cmd->add_option("-o,--output", merge_output, "the merged directory")->required();

  auto* export_cmd = app.add_subcommand("export", "write a scene for another tool");
  export_cmd->require_subcommand(1);
  std::string export_output;
  auto* etsimul_cmd = export_cmd->add_subcommand(
      "etsimul", "a MATLAB/Octave script building the scene in et_simul (Boehme et al. 2008), docs/etsimul.md");
  etsimul_cmd->add_option("scene", scene_file, "scene file (JSON)")->required();
  etsimul_cmd->add_option("-o,--output", export_output, "the .m script to write")->required();
  etsimul_cmd->add_option("--set", overrides, set_help);

  CLI11_PARSE(app, argc, argv);

  if (merge_cmd->parsed()) {
    try {
      std::vector<std::filesystem::path> inputs(merge_inputs.begin(), merge_inputs.end());
      const auto missing = eyeray::pipeline::merge_datasets(inputs, merge_output);
      std::cerr << "eyeray: merged " << inputs.size() << " directories into " << merge_output << "; "
                << (missing == 0 ? std::string("complete, manifest.jsonl written")
                                 : std::to_string(missing) + " samples still missing")
                << "\n";
      return 0;
    } catch (const eyeray::core::ValidationError& e) {
      std::cerr << "eyeray: dataset merge:\n";
      for (const auto& m : e.messages()) std::cerr << "  " << m << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "eyeray: error: " << e.what() << "\n";
      return 1;
    }
  }
  if (dataset_cmd->parsed()) {
    if (dataset_file.empty() || output_directory.empty()) {
      std::cerr << "eyeray dataset: give the spec and -o DIR (or: eyeray dataset merge DIR... -o OUT)\n";
      return 2;
    }
    try {
      const auto spec = eyeray::pipeline::load_dataset_file(dataset_file);
      eyeray::pipeline::DatasetOptions options;
      options.output_directory = output_directory;
      if (!shard_text.empty()) options.shard = eyeray::pipeline::parse_shard(shard_text);
      const int thread_count = threads.value_or(tbb::info::default_concurrency());
      tbb::global_control pool(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(thread_count));
      if (isatty(STDERR_FILENO))
        options.progress = [](const eyeray::pipeline::DatasetProgress& p) {
          const double rate = p.seconds > 0.0 ? p.done / p.seconds : 0.0;
          const double eta = rate > 0.0 ? (p.total - p.done) / rate : 0.0;
          std::fprintf(stderr, "\r[dataset] %llu / %llu samples  %.2f img/s  ETA %.0f s   ",
                       static_cast<unsigned long long>(p.done), static_cast<unsigned long long>(p.total), rate, eta);
          if (p.done == p.total) std::fprintf(stderr, "\n");
          std::fflush(stderr);
        };
      const auto report = eyeray::pipeline::run_dataset(spec, options);
      std::cerr << "eyeray: dataset " << output_directory << ": shard " << options.shard.index << "/" << options.shard.count
                << ": rendered " << report.rendered << ", " << report.already_complete << " already complete, in "
                << report.seconds << " s (" << (report.seconds > 0.0 ? report.rendered / report.seconds : 0.0)
                << " img/s); "
                << (report.manifest_written ? std::string("all ") + std::to_string(spec.count) +
                                                  " samples complete, manifest.jsonl written"
                                            : std::to_string(report.missing) + " samples of the dataset still missing")
                << "\n";
      return 0;
    } catch (const eyeray::core::ValidationError& e) {
      std::cerr << "eyeray: " << dataset_file << ": invalid dataset:\n";
      for (const auto& m : e.messages()) std::cerr << "  " << m << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "eyeray: error: " << e.what() << "\n";
      return 1;
    }
  }

  if (sequence_cmd->parsed()) {
    try {
      const auto spec = eyeray::pipeline::load_sequence_file(sequence_file);
      const int thread_count = threads.value_or(tbb::info::default_concurrency());
      tbb::global_control pool(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(thread_count));
      eyeray::pipeline::SequenceOptions options;
      options.output_directory = output_directory;
      options.threads = thread_count;
      options.samples_per_pixel = spp;
      options.progress = terminal_progress();
      const auto start = std::chrono::steady_clock::now();
      eyeray::pipeline::run_sequence(spec, options);
      std::cerr << "eyeray: rendered " << spec.frames << " frames of " << sequence_file << " in "
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s into "
                << output_directory << "\n";
      return 0;
    } catch (const eyeray::core::ValidationError& e) {
      std::cerr << "eyeray: " << sequence_file << ": invalid sequence:\n";
      for (const auto& m : e.messages()) std::cerr << "  " << m << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "eyeray: error: " << e.what() << "\n";
      return 1;
    }
  }

  try {
    auto description = eyeray::scene::load_scene_file(scene_file, overrides);
    // Overrides go into the description before it is built: the seed also draws the lashes.
    if (render_cmd->parsed()) {
      if (spp) description.render.samples_per_pixel = *spp;
      if (seed) description.render.seed = static_cast<std::uint64_t>(*seed);
    }
    if (expose_cmd->parsed()) {
      if (!description.sensor)
        throw eyeray::core::ValidationError({"sensor: the scene has no sensor section to expose through"});
      auto params = *description.sensor;
      if (noise_seed) params.noise_seed = static_cast<std::uint64_t>(*noise_seed);
      // The built scene's camera: its focus distance (the magnification) resolved as for the render.
      const auto built = eyeray::scene::build_scene(description);
      const eyeray::model::Camera& camera = built.camera;
      // A radiance rendered in motion holds the blur of its exposure: exposing it for another
      // would not match (render.json beside it tells the exposure it was rendered over).
      const auto render_json = std::filesystem::path(radiance_file).parent_path() / "render.json";
      if (std::filesystem::exists(render_json)) {
        const auto meta = eyeray::scene::read_json_file(render_json);
        if (meta.contains("motion") && meta["motion"].is_object() && meta["motion"].contains("exposure_ms")) {
          const double rendered_ms = meta["motion"]["exposure_ms"].get<double>();
          if (rendered_ms != params.exposure_ms)
            throw eyeray::core::ValidationError(
                {"sensor.exposure_ms = " + eyeray::scene::show_number(params.exposure_ms) + ": " + radiance_file +
                 " was rendered in motion over " + eyeray::scene::show_number(rendered_ms) +
                 " ms (" + render_json.string() + "); its blur fits that exposure only"});
        }
      }
      const auto exr = eyeray::io::read_exr(radiance_file);
      const std::vector<float>* y = nullptr;
      for (const auto& [name, values] : exr.planes)
        if (name == "Y") y = &values;
      if (!y) throw std::runtime_error(radiance_file + ": no plane Y (a radiance.exr of eyeray render)");
      if (exr.width != camera.intrinsics().width_px || exr.height != camera.intrinsics().height_px)
        throw std::runtime_error(radiance_file + ": " + std::to_string(exr.width) + " x " + std::to_string(exr.height) +
                                 " pixels, the scene's camera has " + std::to_string(camera.intrinsics().width_px) +
                                 " x " + std::to_string(camera.intrinsics().height_px));
      const auto frame = eyeray::pipeline::write_sensor_frame(
          params, camera, *y, image_index ? static_cast<std::uint64_t>(*image_index) : description.render.image_index,
          sensor_output);
      std::cerr << "eyeray: exposed " << radiance_file << " for " << frame.exposure_ms << " ms into " << sensor_output
                << " (mean " << frame.mean_dn << " DN)\n";
      return 0;
    }
    const auto scene = eyeray::scene::build_scene(description);
    if (etsimul_cmd->parsed()) {
      // A scene in motion: et_simul has no motion; the still scene at the frame's mid-point,
      // the moment eyeray's truth describes.
      std::optional<eyeray::scene::Scene> mid;
      if (description.motion) {
        const eyeray::scene::SceneMotion motion(description);
        mid.emplace(eyeray::pipeline::build_scene_at(motion, motion.frame_mid_ms()));
        std::cerr << "eyeray: note: et_simul has no motion; exporting the still scene at the frame's mid-point, t = "
                  << motion.frame_mid_ms() << " ms\n";
      }
      eyeray::io::write_text_atomically(export_output, eyeray::exchange::etsimul::script(mid ? *mid : scene, scene_file));
      if (!scene.face.meshes.empty() || !scene.face.hairs.empty())
        std::cerr << "eyeray: note: et_simul has no eyelids or face; " << export_output << " holds the bare eye\n";
      std::cerr << "eyeray: wrote " << export_output << "\n";
      return 0;
    }
    if (validate_cmd->parsed()) {
      eyeray::pipeline::validate_motion(description);  // every key of a motion, and its whole span
      std::cout << scene_file << ": valid\n";
      return 0;
    }
    if (render_cmd->parsed()) {
      const auto& render_description = description;
      const auto& render_scene = scene;
      const int thread_count = threads.value_or(tbb::info::default_concurrency());
      tbb::global_control pool(tbb::global_control::max_allowed_parallelism,
                               static_cast<std::size_t>(thread_count));
      eyeray::pipeline::RenderJobOptions options;
      options.output_directory = output_directory;
      options.scene_file = scene_file;
      options.threads = thread_count;
      options.progress = terminal_progress();
      const auto report = eyeray::pipeline::run_render_job(render_description, render_scene, options);
      std::cerr << "eyeray: rendered " << scene_file << " at " << render_scene.render.samples_per_pixel
                << " spp on " << thread_count << " threads in " << report.radiance_seconds
                << " s (total " << report.total_seconds << " s) into " << output_directory << "\n";
      return 0;
    }
    const std::string text = eyeray::pipeline::truth_document(description, scene).dump(2) + "\n";
    if (output_file.empty() || output_file == "-") {
      std::cout << text;
    } else {
      eyeray::io::write_text_atomically(output_file, text);
      std::cerr << "eyeray: wrote " << output_file << "\n";
    }
    return 0;
  } catch (const eyeray::core::ValidationError& e) {
    return report_validation(scene_file, e);
  } catch (const eyeray::core::GeometryError& e) {
    std::cerr << "eyeray: " << scene_file << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "eyeray: error: " << e.what() << "\n";
    return 1;
  }
}
