// eyeray: the command-line front end (thin: parsing of arguments, then library calls). One
// function adds each subcommand's options and one runs it; one handler turns errors into
// messages and exit codes: 0 done, 2 bad input (the file and every problem named), 1 anything
// else (docs: README, "Bad input").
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
#include "eyeray/exchange/etsimul.hpp"
#include "eyeray/exchange/truth_json.hpp"
#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/render_memory.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

namespace pipeline = eyeray::pipeline;
namespace scene = eyeray::scene;

// ---- the one error handler ----------------------------------------------------------------

/// Runs a subcommand: a ValidationError lists its problems under "eyeray: SUBJECT: KIND:" and
/// a GeometryError (a scene that cannot be built) is named with its subject, both exit 2; any
/// other exception is an error, exit 1.
int guarded(const std::string& subject, const std::string& kind, const std::function<int()>& run) {
  try {
    return run();
  } catch (const eyeray::core::ValidationError& e) {
    std::cerr << "eyeray: " << subject << (kind.empty() ? "" : ": " + kind) << ":\n";
    for (const auto& m : e.messages()) std::cerr << "  " << m << "\n";
    return 2;
  } catch (const eyeray::core::GeometryError& e) {
    std::cerr << "eyeray: " << subject << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "eyeray: error: " << e.what() << "\n";
    return 1;
  }
}

// ---- shared pieces ------------------------------------------------------------------------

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

/// The scene file and its --set overrides, common to the subcommands that read one scene.
struct SceneArgs {
  std::string file;
  std::vector<std::string> overrides;
};

void add_scene_args(CLI::App* cmd, SceneArgs& args, const std::string& help = "scene file (JSON)") {
  cmd->add_option("scene", args.file, help)->required();
  cmd->add_option("--set", args.overrides,
                  "override a scene field before it is read: key.path=value (JSON value; repeatable)");
}

void add_threads(CLI::App* cmd, std::optional<int>& threads) {
  cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(1, 1024));
}

/// The worker threads in effect: the option, or every core.
int thread_count(const std::optional<int>& threads) { return threads.value_or(tbb::info::default_concurrency()); }

tbb::global_control thread_limit(int count) {
  return tbb::global_control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(count));
}

// ---- truth and validate -------------------------------------------------------------------

struct TruthArgs {
  SceneArgs scene;
  std::string output;
};

void add_truth(CLI::App& app, TruthArgs& args, CLI::App*& cmd) {
  cmd = app.add_subcommand("truth", "compute the analytic ground truth of a scene");
  add_scene_args(cmd, args.scene);
  cmd->add_option("-o,--output", args.output, "truth file to write (default: stdout)");
}

int run_truth(const TruthArgs& args) {
  const auto description = scene::load_scene_file(args.scene.file, args.scene.overrides);
  const auto built = scene::build_scene(description);
  const std::string text = pipeline::truth_document(description, built).dump(2) + "\n";
  if (args.output.empty() || args.output == "-") {
    std::cout << text;
  } else {
    eyeray::io::write_text_atomically(args.output, text);
    std::cerr << "eyeray: wrote " << args.output << "\n";
  }
  return 0;
}

void add_validate(CLI::App& app, SceneArgs& args, CLI::App*& cmd) {
  cmd = app.add_subcommand("validate", "check a scene file and report problems");
  add_scene_args(cmd, args);
}

int run_validate(const SceneArgs& args) {
  const auto description = scene::load_scene_file(args.file, args.overrides);
  const auto built = scene::build_scene(description);
  pipeline::validate_motion(description);  // every key of a motion, and its whole span
  std::cout << args.file << ": valid\n";
  // What `eyeray render` would need of this machine (it refuses a render that cannot fit).
  const auto outputs = pipeline::RenderOutputs::render_job(description.sensor.has_value());
  const auto estimate = pipeline::estimate_render_memory(description, built, outputs);
  const auto available = pipeline::available_memory();
  std::printf("render memory: about %s (%.1f bytes per pixel for %d x %d pixels at its peak, writing %s, and %s for "
              "the scene); %s available (%s)%s\n",
              pipeline::show_bytes(estimate.total_bytes()).c_str(), estimate.bytes_per_pixel, estimate.width_px,
              estimate.height_px, estimate.peak_phase.c_str(), pipeline::show_bytes(estimate.scene_bytes).c_str(),
              pipeline::show_bytes(available.bytes).c_str(), available.source.c_str(),
              estimate.total_bytes() > available.bytes ? ": too large to render here" : "");
  return 0;
}

// ---- render -------------------------------------------------------------------------------

struct RenderArgs {
  SceneArgs scene;
  std::string output_directory;
  std::optional<int> spp, threads;
  std::optional<long long> seed;
};

void add_render(CLI::App& app, RenderArgs& args, CLI::App*& cmd) {
  cmd = app.add_subcommand("render", "render the image, its auxiliary images and the ground truth into a directory");
  add_scene_args(cmd, args.scene);
  cmd->add_option("-o,--output", args.output_directory, "output directory")->required();
  cmd->add_option("--spp", args.spp, "samples per pixel (overrides render.samples_per_pixel)")
      ->check(CLI::Range(1, 1 << 20));
  add_threads(cmd, args.threads);
  cmd->add_option("--seed", args.seed, "random seed (overrides render.seed)")->check(CLI::Range(0LL, 2147483647LL));
}

int run_render(const RenderArgs& args) {
  auto description = scene::load_scene_file(args.scene.file, args.scene.overrides);
  // Overrides go into the description before it is built: the seed also draws the lashes.
  if (args.spp) description.render.samples_per_pixel = *args.spp;
  if (args.seed) description.render.seed = static_cast<std::uint64_t>(*args.seed);
  const auto built = scene::build_scene(description);
  const int threads = thread_count(args.threads);
  const auto limit = thread_limit(threads);
  pipeline::RenderJobOptions options;
  options.output_directory = args.output_directory;
  options.scene_file = args.scene.file;
  options.threads = threads;
  options.progress = terminal_progress();
  const auto report = pipeline::run_render_job(description, built, options);
  std::cerr << "eyeray: rendered " << args.scene.file << " at " << built.render.samples_per_pixel << " spp on "
            << threads << " threads in " << report.radiance_seconds << " s (total " << report.total_seconds
            << " s) into " << args.output_directory << "\n";
  return 0;
}

// ---- sequence -----------------------------------------------------------------------------

struct SequenceArgs {
  std::string spec_file, output_directory;
  std::optional<int> spp, threads;
};

void add_sequence(CLI::App& app, SequenceArgs& args, CLI::App*& cmd) {
  cmd = app.add_subcommand("sequence",
                           "render the frames of a sequence (key-framed scene fields) into numbered directories");
  cmd->add_option("spec", args.spec_file, "sequence file (JSON, docs/sequences.md)")->required();
  cmd->add_option("-o,--output", args.output_directory, "output directory")->required();
  cmd->add_option("--spp", args.spp, "samples per pixel for every frame")->check(CLI::Range(1, 1 << 20));
  add_threads(cmd, args.threads);
}

int run_sequence(const SequenceArgs& args) {
  const auto spec = pipeline::load_sequence_file(args.spec_file);
  const int threads = thread_count(args.threads);
  const auto limit = thread_limit(threads);
  pipeline::SequenceOptions options;
  options.output_directory = args.output_directory;
  options.threads = threads;
  options.samples_per_pixel = args.spp;
  options.progress = terminal_progress();
  const auto start = std::chrono::steady_clock::now();
  pipeline::run_sequence(spec, options);
  std::cerr << "eyeray: rendered " << spec.frames << " frames of " << args.spec_file << " in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s into "
            << args.output_directory << "\n";
  return 0;
}

// ---- expose -------------------------------------------------------------------------------

struct ExposeArgs {
  SceneArgs scene;
  std::string radiance_file, output;
  std::optional<std::int64_t> noise_seed, image_index;
};

void add_expose(CLI::App& app, ExposeArgs& args, CLI::App*& cmd) {
  cmd = app.add_subcommand("expose",
                           "re-expose a rendered radiance image through the scene's sensor (new noise, no new render)");
  add_scene_args(cmd, args.scene, "scene file (JSON) with a sensor section");
  cmd->add_option("--radiance", args.radiance_file, "radiance.exr written by eyeray render")->required();
  cmd->add_option("-o,--output", args.output, "PNG to write")->required();
  cmd->add_option("--noise-seed", args.noise_seed, "the temporal noise's seed (overrides sensor.noise_seed)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{2147483647}));
  cmd->add_option("--image-index", args.image_index, "the frame's index for the noise (overrides render.image_index)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{2147483647}));
}

/// A radiance rendered in motion holds the blur of its exposure: exposing it for another would
/// not match (render.json beside it tells the exposure it was rendered over).
void check_rendered_exposure(const std::string& radiance_file, double exposure_ms) {
  const auto render_json = std::filesystem::path(radiance_file).parent_path() / "render.json";
  if (!std::filesystem::exists(render_json)) return;
  const auto meta = scene::read_json_file(render_json);
  if (!(meta.contains("motion") && meta["motion"].is_object() && meta["motion"].contains("exposure_ms"))) return;
  const double rendered_ms = meta["motion"]["exposure_ms"].get<double>();
  if (rendered_ms != exposure_ms)
    throw eyeray::core::ValidationError({"sensor.exposure_ms = " + scene::show_number(exposure_ms) + ": " +
                                         radiance_file + " was rendered in motion over " +
                                         scene::show_number(rendered_ms) + " ms (" + render_json.string() +
                                         "); its blur fits that exposure only"});
}

int run_expose(const ExposeArgs& args) {
  const auto description = scene::load_scene_file(args.scene.file, args.scene.overrides);
  if (!description.sensor)
    throw eyeray::core::ValidationError({"sensor: the scene has no sensor section to expose through"});
  auto params = *description.sensor;
  if (args.noise_seed) params.noise_seed = static_cast<std::uint64_t>(*args.noise_seed);
  // The built scene's camera: its focus distance (the magnification) resolved as for the render.
  const auto built = scene::build_scene(description);
  const eyeray::model::Camera& camera = built.camera;
  check_rendered_exposure(args.radiance_file, params.exposure_ms);
  const auto exr = eyeray::io::read_exr(args.radiance_file);
  const std::vector<float>* y = nullptr;
  for (const auto& [name, values] : exr.planes)
    if (name == "Y") y = &values;
  if (!y) throw std::runtime_error(args.radiance_file + ": no plane Y (a radiance.exr of eyeray render)");
  const auto& in = camera.intrinsics();
  if (exr.width != in.width_px || exr.height != in.height_px)
    throw std::runtime_error(args.radiance_file + ": " + std::to_string(exr.width) + " x " +
                             std::to_string(exr.height) + " pixels, the scene's camera has " +
                             std::to_string(in.width_px) + " x " + std::to_string(in.height_px));
  const auto index = args.image_index ? static_cast<std::uint64_t>(*args.image_index) : description.render.image_index;
  const auto frame = pipeline::write_sensor_frame(params, camera, *y, index, args.output);
  std::cerr << "eyeray: exposed " << args.radiance_file << " for " << frame.exposure_ms << " ms into " << args.output
            << " (mean " << frame.mean_dn << " DN)\n";
  return 0;
}

// ---- dataset and dataset merge -------------------------------------------------------------

struct DatasetArgs {
  std::string spec_file, output_directory, shard;
  std::optional<int> threads;
  std::vector<std::string> merge_inputs;
  std::string merge_output;
};

void add_dataset(CLI::App& app, DatasetArgs& args, CLI::App*& cmd, CLI::App*& merge_cmd) {
  cmd = app.add_subcommand(
      "dataset", "generate a dataset: sampled scenes rendered with their truth and a manifest (resumable, shardable)");
  cmd->add_option("spec", args.spec_file, "dataset spec (JSON, docs/datasets.md)");
  cmd->add_option("-o,--output", args.output_directory, "output directory");
  cmd->add_option("--shard", args.shard, "render only shard K of N (K/N, 0 <= K < N; samples i with i mod N = K)");
  add_threads(cmd, args.threads);
  merge_cmd = cmd->add_subcommand("merge", "gather the shards of one dataset from several directories");
  merge_cmd->add_option("inputs", args.merge_inputs, "dataset directories")->required();
  merge_cmd->add_option("-o,--output", args.merge_output, "the merged directory")->required();
}

int run_dataset_merge(const DatasetArgs& args) {
  const std::vector<std::filesystem::path> inputs(args.merge_inputs.begin(), args.merge_inputs.end());
  const auto missing = pipeline::merge_datasets(inputs, args.merge_output);
  std::cerr << "eyeray: merged " << inputs.size() << " directories into " << args.merge_output << "; "
            << (missing == 0 ? std::string("complete, manifest.jsonl written")
                             : std::to_string(missing) + " samples still missing")
            << "\n";
  return 0;
}

void print_dataset_progress(const pipeline::DatasetProgress& p) {
  const double rate = p.seconds > 0.0 ? p.done / p.seconds : 0.0;
  const double eta = rate > 0.0 ? (p.total - p.done) / rate : 0.0;
  std::fprintf(stderr, "\r[dataset] %llu / %llu samples  %.2f img/s  ETA %.0f s   ",
               static_cast<unsigned long long>(p.done), static_cast<unsigned long long>(p.total), rate, eta);
  if (p.done == p.total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

int run_dataset(const DatasetArgs& args) {
  const auto spec = pipeline::load_dataset_file(args.spec_file);
  pipeline::DatasetOptions options;
  options.output_directory = args.output_directory;
  if (!args.shard.empty()) options.shard = pipeline::parse_shard(args.shard);
  const auto limit = thread_limit(thread_count(args.threads));
  if (isatty(STDERR_FILENO)) options.progress = print_dataset_progress;
  const auto report = pipeline::run_dataset(spec, options);
  std::cerr << "eyeray: dataset " << args.output_directory << ": shard " << options.shard.index << "/"
            << options.shard.count << ": rendered " << report.rendered << ", " << report.already_complete
            << " already complete, "
            << (report.busy > 0 ? std::to_string(report.busy) + " left to another run rendering them, " : std::string())
            << "in " << report.seconds << " s ("
            << (report.seconds > 0.0 ? report.rendered / report.seconds : 0.0) << " img/s); "
            << (report.manifest_written
                    ? std::string("all ") + std::to_string(spec.count) + " samples complete, manifest.jsonl written"
                    : std::to_string(report.missing) + " samples of the dataset still missing")
            << "\n";
  return 0;
}

// ---- export etsimul -----------------------------------------------------------------------

struct ExportArgs {
  SceneArgs scene;
  std::string output;
};

void add_export(CLI::App& app, ExportArgs& args, CLI::App*& etsimul_cmd) {
  auto* cmd = app.add_subcommand("export", "write a scene for another tool");
  cmd->require_subcommand(1);
  etsimul_cmd = cmd->add_subcommand(
      "etsimul", "a MATLAB/Octave script building the scene in et_simul (Boehme et al. 2008), docs/etsimul.md");
  add_scene_args(etsimul_cmd, args.scene);
  etsimul_cmd->add_option("-o,--output", args.output, "the .m script to write")->required();
}

int run_export_etsimul(const ExportArgs& args) {
  const auto description = scene::load_scene_file(args.scene.file, args.scene.overrides);
  const auto built = scene::build_scene(description);
  // A scene in motion: et_simul has no motion; the still scene at the frame's mid-point, the
  // moment eyeray's truth describes.
  std::optional<scene::Scene> mid;
  if (description.motion) {
    const scene::SceneMotion motion(description);
    mid.emplace(pipeline::build_scene_at(motion, motion.frame_mid_ms()));
    std::cerr << "eyeray: note: et_simul has no motion; exporting the still scene at the frame's mid-point, t = "
              << motion.frame_mid_ms() << " ms\n";
  }
  eyeray::io::write_text_atomically(args.output, eyeray::exchange::etsimul::script(mid ? *mid : built, args.scene.file));
  if (!built.face.meshes.empty() || !built.face.hairs.empty())
    std::cerr << "eyeray: note: et_simul has no eyelids or face; " << args.output << " holds the bare eye\n";
  std::cerr << "eyeray: wrote " << args.output << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"eyeray: near-infrared eye images with exact analytic ground truth"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(EYERAY_VERSION));

  TruthArgs truth;
  SceneArgs validate;
  RenderArgs render;
  SequenceArgs sequence;
  ExposeArgs expose;
  DatasetArgs dataset;
  ExportArgs export_args;
  CLI::App *truth_cmd, *validate_cmd, *render_cmd, *sequence_cmd, *expose_cmd, *dataset_cmd, *merge_cmd, *etsimul_cmd;
  add_truth(app, truth, truth_cmd);
  add_validate(app, validate, validate_cmd);
  add_render(app, render, render_cmd);
  add_sequence(app, sequence, sequence_cmd);
  add_expose(app, expose, expose_cmd);
  add_dataset(app, dataset, dataset_cmd, merge_cmd);
  add_export(app, export_args, etsimul_cmd);

  // CLI11's own exit codes (105 for a value out of range, 106 ...) are not eyeray's: a usage
  // error is bad input, exit 2, with CLI11's message; --help and --version exit 0.
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  if (merge_cmd->parsed()) return guarded("dataset merge", "", [&] { return run_dataset_merge(dataset); });
  if (dataset_cmd->parsed()) {
    if (dataset.spec_file.empty() || dataset.output_directory.empty()) {
      std::cerr << "eyeray dataset: give the spec and -o DIR (or: eyeray dataset merge DIR... -o OUT)\n";
      return 2;
    }
    return guarded(dataset.spec_file, "invalid dataset", [&] { return run_dataset(dataset); });
  }
  if (sequence_cmd->parsed())
    return guarded(sequence.spec_file, "invalid sequence", [&] { return run_sequence(sequence); });
  if (truth_cmd->parsed()) return guarded(truth.scene.file, "invalid scene", [&] { return run_truth(truth); });
  if (validate_cmd->parsed()) return guarded(validate.file, "invalid scene", [&] { return run_validate(validate); });
  if (render_cmd->parsed()) return guarded(render.scene.file, "invalid scene", [&] { return run_render(render); });
  if (expose_cmd->parsed()) return guarded(expose.scene.file, "invalid scene", [&] { return run_expose(expose); });
  if (etsimul_cmd->parsed())
    return guarded(export_args.scene.file, "invalid scene", [&] { return run_export_etsimul(export_args); });
  return 1;  // CLI11 requires one subcommand: not reached
}
