// Sequences behind `eyeray sequence`: a base scene and tracks of key frames for any scene
// field (piecewise linear between keys, held before the first and after the last), rendered
// frame by frame into numbered directories (frame_0000, ...), each a complete render job with
// its own ground truth; sequence.json, written last, lists the frames and their values.
// Format: docs/sequences.md. Frame k renders with render.image_index = k, so its noise is its
// own while the seed's eyelashes stay the same across frames.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "eyeray/pipeline/render_memory.hpp"
#include "eyeray/scene/json_reader.hpp"

namespace eyeray::pipeline {

inline constexpr const char* sequence_schema = "eyeray.sequence/1";

struct SequenceTrack {
  std::string path;                           ///< dotted scene path, e.g. eyelids.closedness
  std::vector<std::pair<int, scene::Json>> keys;  ///< (frame, number or array of numbers), ascending
};

struct SequenceSpec {
  std::filesystem::path scene_file;  ///< resolved against the spec's directory
  int frames = 1;
  std::vector<SequenceTrack> tracks;
};

/// Parses and validates a sequence document; every problem is named (core::ValidationError).
SequenceSpec parse_sequence(const scene::Json& document, const std::filesystem::path& base_directory);
SequenceSpec load_sequence_file(const std::filesystem::path& path);

/// A track's value at a frame: linear between its keys, element-wise for arrays.
scene::Json track_value(const SequenceTrack& track, int frame);

struct SequenceOptions {
  std::filesystem::path output_directory;
  int threads = 0;                 ///< recorded (the caller sets up the thread pool)
  std::optional<int> samples_per_pixel;
  std::function<void(int frame, int frames)> progress;
  /// The memory the render may use; absent: the machine's (available_memory()). Every frame
  /// whose estimate exceeds it is refused with the rest of the validation.
  std::optional<AvailableMemory> available_memory;
};

/// Renders every frame (each scene validated first, before anything is written).
void run_sequence(const SequenceSpec& spec, const SequenceOptions& options);

}  // namespace eyeray::pipeline
