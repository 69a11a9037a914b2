// The peak memory of a render, estimated from its settings before anything is allocated, and
// the memory the process may use; a render that cannot fit is refused as bad input naming the
// fields (docs/rendering.md#memory). The estimate follows the buffers that render_job.cpp,
// dataset.cpp and the renderer allocate, in the order they live, and is checked against the
// resident memory measured of real renders (tests/test_render_job.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "eyeray/scene/scene.hpp"

namespace eyeray::pipeline {

/// The images a render makes: `eyeray render` (and each frame of a sequence) makes all of them
/// (the sensor's with a sensor); a dataset those of its `files`.
struct RenderOutputs {
  bool radiance = true, image = true, image16 = true, overlay = true, sensor = false;
  bool labels = true, eyes = true, coverage = true, depth = true, normals = true;
  /// `eyeray render`'s: every image, the sensor's when the scene has a sensor.
  static RenderOutputs render_job(bool sensor);
  /// A dataset's, from its file kinds ("image", "image16", "radiance", "labels", "truth", "sensor").
  static RenderOutputs dataset(const std::vector<std::string>& files);
  /// The enabled ones' file names, e.g. "radiance.exr", in the order they are written.
  std::vector<std::string> names() const;
};

struct MemoryEstimate {
  int width_px = 0, height_px = 0;
  /// Resident bytes per pixel of the largest phase, and the file being made then.
  double bytes_per_pixel = 0.0;
  std::string peak_phase;
  /// What does not grow with the image: the process, the scene's meshes and hairs (every key
  /// of a motion), the iris image's copies; for a sequence, every frame's description.
  std::uint64_t scene_bytes = 0;
  std::uint64_t pixels() const { return static_cast<std::uint64_t>(width_px) * static_cast<std::uint64_t>(height_px); }
  std::uint64_t total_bytes() const;
};

/// The estimate for rendering `scene` (`description` built) into `outputs`; `descriptions_held`
/// counts further descriptions kept alive meanwhile (a sequence keeps every frame's).
MemoryEstimate estimate_render_memory(const scene::SceneDescription& description, const scene::Scene& scene,
                                      const RenderOutputs& outputs, std::size_t descriptions_held = 0);

/// One phase of a render: while `file` is written ("rendering": while the radiance renders),
/// the buffers that live (the radiance and the image the file is made of) and the encoded
/// file's bytes, resident per pixel.
struct MemoryPhase {
  std::string file;
  double buffer_bytes = 0.0, encoded_bytes = 0.0;
  double bytes() const { return buffer_bytes + encoded_bytes; }
};
/// The phases of a render into `outputs`, in order; the estimate takes the largest.
std::vector<MemoryPhase> memory_phases(const RenderOutputs& outputs);

struct AvailableMemory {
  std::uint64_t bytes = 0;
  std::string source;  ///< which limit it is, e.g. "physical memory", "RLIMIT_AS"
};

/// The least of the physical memory (sysconf), the cgroup's limit (v2: memory.max of the
/// process's cgroup and each ancestor; v1: memory.limit_in_bytes) and RLIMIT_AS, when set.
AvailableMemory available_memory();

/// Refuses (core::ValidationError) a render whose estimate exceeds what is available: the
/// message names camera.resolution_px with its value, the outputs, the estimate and the limit.
void check_render_memory(const MemoryEstimate& estimate, const RenderOutputs& outputs, const AvailableMemory& available);

/// "1.5 GB", "230 MB": a byte count for a message (decimal units, 3 significant digits).
std::string show_bytes(std::uint64_t bytes);

}  // namespace eyeray::pipeline
