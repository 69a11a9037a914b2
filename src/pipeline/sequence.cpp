// Sequences of frames from key-framed scene fields (see sequence.hpp).
#include "eyeray/pipeline/sequence.hpp"

#include <cmath>
#include <cstdio>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/atomic_file.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/scene/scene.hpp"

namespace eyeray::pipeline {

using scene::Json;

namespace {

/// A track's value: a number, or a non-empty array of numbers, each in `track_value_range`:
/// beyond every scene field's range (the widest, a seed's, ends at 2^31 - 1), and small enough
/// that the interpolation between two keys stays finite.
constexpr scene::Range track_value_range{-1e15, 1e15};
bool numeric(const Json& v) {
  auto in_range = [](const Json& x) { return x.is_number() && track_value_range.contains(x.get<double>()); };
  if (v.is_number()) return in_range(v);
  if (!v.is_array() || v.empty()) return false;
  for (const auto& e : v)
    if (!in_range(e)) return false;
  return true;
}

std::string frame_name(int k) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%04d", k);
  return name;
}

}  // namespace

SequenceSpec parse_sequence(const Json& document, const std::filesystem::path& base_directory) {
  scene::Problems problems;
  scene::ObjectReader root(&document, "", problems);
  const SequenceSpec defaults;
  SequenceSpec spec;
  const auto schema = root.optional_string("schema");
  if (!schema || *schema != sequence_schema)
    problems.add(root.path_of("schema") + ": must be \"" + std::string(sequence_schema) + "\"");
  if (const auto scene_file = root.optional_string("scene")) {
    spec.scene_file = base_directory / *scene_file;
  } else {
    problems.add(root.path_of("scene") + ": required (the base scene file, relative to this file)");
  }
  spec.frames = root.integer("frames", defaults.frames, 1, 100000);
  if (const Json* tracks = root.get("tracks")) {
    if (!tracks->is_object()) {
      problems.add("tracks = " + scene::show(*tracks) + ": must be an object of scene paths to key lists");
    } else {
      for (const auto& [path, keys] : tracks->items()) {
        const std::string where = "tracks." + path;
        if (path == "render.image_index") {
          problems.add(where + ": the sequence sets render.image_index to the frame number itself");
          continue;
        }
        SequenceTrack track{path, {}};
        if (!keys.is_array() || keys.empty()) {
          problems.add(where + " = " + scene::show(keys) + ": must be a non-empty list of [frame, value] keys");
          continue;
        }
        for (std::size_t i = 0; i < keys.size(); ++i) {
          const auto& key = keys[i];
          const std::string at = where + "[" + std::to_string(i) + "]";
          if (!key.is_array() || key.size() != 2 || !key[0].is_number_integer() || !numeric(key[1])) {
            problems.add(at + " = " + scene::show(key) + ": must be [frame, value], value a number or an array of numbers, each in " +
                         track_value_range.text());
            continue;
          }
          const long long frame = key[0].get<long long>();
          if (frame < 0 || frame >= spec.frames) {
            problems.add(at + " = " + scene::show(key) + ": the frame must be in [0, " + std::to_string(spec.frames - 1) + "]");
            continue;
          }
          if (!track.keys.empty() && frame <= track.keys.back().first) {
            problems.add(at + " = " + scene::show(key) + ": frames must increase along the track");
            continue;
          }
          if (!track.keys.empty() && key[1].is_array() != track.keys.back().second.is_array()) {
            problems.add(at + " = " + scene::show(key) + ": every value of a track must be a number, or every one an array");
            continue;
          }
          if (!track.keys.empty() && key[1].is_array() && key[1].size() != track.keys.back().second.size()) {
            problems.add(at + " = " + scene::show(key) + ": arrays of a track must have the same length");
            continue;
          }
          track.keys.emplace_back(static_cast<int>(frame), key[1]);
        }
        spec.tracks.push_back(std::move(track));
      }
    }
  }
  root.finish();
  if (!problems.empty()) throw core::ValidationError(problems.messages());
  return spec;
}

SequenceSpec load_sequence_file(const std::filesystem::path& path) {
  return parse_sequence(scene::read_json_file(path),
                        path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path());
}

Json track_value(const SequenceTrack& track, int frame) {
  const auto& keys = track.keys;
  if (frame <= keys.front().first) return keys.front().second;
  if (frame >= keys.back().first) return keys.back().second;
  std::size_t i = 1;
  while (keys[i].first < frame) ++i;
  const auto& [f0, v0] = keys[i - 1];
  const auto& [f1, v1] = keys[i];
  const double w = static_cast<double>(frame - f0) / (f1 - f0);
  // Integers stay integers (rounded), so that integer fields (a lash count) can be keyed.
  auto lerp = [w](const Json& a, const Json& b) -> Json {
    const double v = a.get<double>() + w * (b.get<double>() - a.get<double>());
    if (a.is_number_integer() && b.is_number_integer()) return static_cast<long long>(std::llround(v));
    return v;
  };
  if (!v0.is_array()) return lerp(v0, v1);
  Json out = Json::array();
  for (std::size_t k = 0; k < v0.size(); ++k) out.push_back(lerp(v0[k], v1[k]));
  return out;
}

void run_sequence(const SequenceSpec& spec, const SequenceOptions& options) {
  const Json base = scene::read_json_file(spec.scene_file);
  const auto base_directory = spec.scene_file.parent_path().empty() ? std::filesystem::path(".") : spec.scene_file.parent_path();
  // Every frame's scene first, so that a bad track value stops the run before any output.
  const AvailableMemory available = options.available_memory.value_or(available_memory());
  std::vector<scene::SceneDescription> descriptions;
  Json listing = Json::array();
  for (int k = 0; k < spec.frames; ++k) {
    Json document = base;
    Json values = Json::object();
    for (const auto& track : spec.tracks) {
      const Json v = track_value(track, k);
      scene::set_json_path(document, track.path, v, "tracks." + track.path);
      values[track.path] = v;
    }
    try {
      auto d = scene::parse_scene(document, base_directory);
      d.render.image_index = static_cast<std::uint64_t>(k);
      if (options.samples_per_pixel) d.render.samples_per_pixel = *options.samples_per_pixel;
      const scene::Scene built = scene::build_scene(d);  // the build's own checks (gaze target, lids, skin)
      validate_motion(d);                                 // and a motion's, over its whole span
      // Every frame's description is held until the frames are rendered.
      const RenderOutputs outputs = RenderOutputs::render_job(d.sensor.has_value());
      check_render_memory(estimate_render_memory(d, built, outputs, static_cast<std::size_t>(spec.frames)), outputs,
                          available);
      descriptions.push_back(std::move(d));
    } catch (const core::ValidationError& e) {
      std::vector<std::string> messages;
      for (const auto& m : e.messages()) messages.push_back(frame_name(k) + ": " + m);
      throw core::ValidationError(messages);
    }
    listing.push_back({{"frame", k}, {"directory", frame_name(k)}, {"values", values}});
  }
  std::filesystem::create_directories(options.output_directory);
  std::filesystem::remove(options.output_directory / "sequence.json");
  for (int k = 0; k < spec.frames; ++k) {
    if (options.progress) options.progress(k, spec.frames);
    RenderJobOptions job;
    job.output_directory = options.output_directory / frame_name(k);
    job.scene_file = spec.scene_file.string();
    job.threads = options.threads;
    job.available_memory = available;
    run_render_job(descriptions[k], scene::build_scene(descriptions[k]), job);
  }
  if (options.progress) options.progress(spec.frames, spec.frames);
  const Json summary = {{"schema", "eyeray.sequence-output/1"},
                        {"scene_file", spec.scene_file.string()},
                        {"frames", spec.frames},
                        {"listing", listing}};
  io::write_text_atomically(options.output_directory / "sequence.json", summary.dump(2) + "\n");
}

}  // namespace eyeray::pipeline
