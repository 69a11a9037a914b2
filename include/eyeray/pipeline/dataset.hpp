// Dataset generation behind `eyeray dataset`: a base scene and distributions over any of its
// fields; sample i's scene is a function of (seed, i) alone, never of how the work is split.
// Each sample's files are written under a temporary name and renamed, its manifest record last
// (the mark of a complete sample), so a run resumes after a crash or kill by redoing only what
// is missing; shards (--shard K/N) into one directory or several (then merged) give the same
// files and manifest as one run. Format: docs/datasets.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "eyeray/pipeline/render_memory.hpp"
#include "eyeray/scene/json_reader.hpp"

namespace eyeray::pipeline {

inline constexpr const char* dataset_schema = "eyeray.dataset/1";
inline constexpr const char* dataset_output_schema = "eyeray.dataset-output/1";

/// How one scene field is drawn (all of a vector's elements alike, element by element).
struct Distribution {
  enum class Kind { uniform, normal, truncated_normal, choice, grid, list, relative };
  Kind kind = Kind::uniform;
  bool vector = false;                  ///< the field is an array of numbers (low, high, mean, sigma per element)
  std::vector<double> low, high, mean, sigma;
  std::vector<scene::Json> values;      ///< choice, grid, list
  std::vector<double> weights;          ///< choice: normalised to sum 1 (empty: equal)
  std::string relative_to;              ///< relative: the field it is tied to
  scene::Json offset;                   ///< relative: added to that field's value (number or array)
};

struct DatasetParameter {
  std::string path;  ///< dotted scene path, e.g. eye.gaze.horizontal_deg or leds.0.position_mm
  Distribution distribution;
};

struct DatasetSpec {
  std::filesystem::path scene_file;  ///< resolved against the spec's directory
  scene::Json document;              ///< the spec as given (kept in the output's dataset.json)
  std::uint64_t count = 1, seed = 0;  ///< count is required in a spec (1 only stands for the absent key)
  /// The files of each sample: of "image", "image16", "radiance", "labels", "truth", "sensor".
  /// Default: these three, and "sensor" when the base scene has a sensor (added by the parser).
  std::vector<std::string> files{"image", "labels", "truth"};
  /// In the order they are drawn: every parameter after the ones it is tied to.
  std::vector<DatasetParameter> parameters;
};

/// Parses and validates a spec (every problem named, core::ValidationError): its keys, each
/// distribution's arguments, ties (to a parameter or to a field the base scene gives, without
/// cycles), and the base scene with the parameters at their extremes and sample 0's values.
DatasetSpec parse_dataset(const scene::Json& document, const std::filesystem::path& base_directory);
DatasetSpec load_dataset_file(const std::filesystem::path& path);

/// Sample i's values (path -> value), from its own random streams keyed by (seed, i, path).
scene::Json sample_parameters(const DatasetSpec& spec, const scene::Json& base_scene, std::uint64_t index);

struct Shard {
  std::uint64_t index = 0, count = 1;  ///< this shard renders the samples i with i mod count = index
};
/// "K/N" with 0 <= K < N (ValidationError otherwise).
Shard parse_shard(const std::string& text);

struct DatasetProgress {
  std::uint64_t done = 0, total = 0;  ///< samples of this run (this shard, not yet complete)
  double seconds = 0.0;               ///< since the first sample
};

struct DatasetOptions {
  std::filesystem::path output_directory;
  Shard shard;
  std::function<void(const DatasetProgress&)> progress;
  /// The memory a sample's render may use; absent: the machine's (available_memory()). The
  /// shard's first sample is checked before the directory is claimed, every sample before it
  /// renders.
  std::optional<AvailableMemory> available_memory;
};

struct DatasetReport {
  std::uint64_t rendered = 0;          ///< samples rendered by this run
  std::uint64_t already_complete = 0;  ///< of this shard, found complete and left alone
  std::uint64_t busy = 0;              ///< of this shard, being rendered by another run: left to it
  std::uint64_t missing = 0;           ///< of the whole dataset, still incomplete after this run
  bool manifest_written = false;       ///< manifest.jsonl written (every sample complete)
  double seconds = 0.0;
};

/// Renders the shard's incomplete samples into the directory (created; refused when it holds
/// another dataset), then writes manifest.jsonl when every sample of the dataset is complete.
/// Runs on one directory coordinate: each sample is rendered under a lock of its own (an
/// open-file-description record lock on dataset.json, at byte sample_lock_offset + index), so
/// a second run on the same samples skips those another run is rendering, and never removes
/// another's files in flight.
inline constexpr std::uint64_t sample_lock_offset = std::uint64_t{1} << 40;
DatasetReport run_dataset(const DatasetSpec& spec, const DatasetOptions& options);

/// Gathers the complete samples of several directories of one dataset (the same
/// dataset.json; a sample in several must be the same bytes) into `output`, and writes its
/// manifest when it is complete. Returns how many samples are still missing.
std::uint64_t merge_datasets(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& output);

}  // namespace eyeray::pipeline
