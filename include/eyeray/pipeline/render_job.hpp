// The render job behind `eyeray render`: ground truth, radiance image, auxiliary images and
// the overlay of the truth on the render, written side by side into one directory (each
// file atomically; render.json, written last, marks a complete set). Files: docs/rendering.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eyeray/io/atomic_file.hpp"
#include "eyeray/pipeline/render_memory.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::pipeline {

struct RenderJobOptions {
  std::filesystem::path output_directory;
  std::string scene_file;  ///< recorded in render.json
  int threads = 0;         ///< recorded in render.json (the caller sets up the thread pool)
  /// Called with (rows done, rows total) while the radiance image renders.
  std::function<void(int, int)> progress;
  /// The memory the render may use; absent: the machine's (available_memory()). A render
  /// whose estimate exceeds it is refused before anything is allocated or written.
  std::optional<AvailableMemory> available_memory;
};

struct RenderJobReport {
  double radiance_seconds = 0.0, auxiliary_seconds = 0.0, total_seconds = 0.0;
  std::vector<std::filesystem::path> files;
};

/// Refuses (core::ValidationError) a render that does not fit options.available_memory
/// (check_render_memory), then renders and writes every file.
RenderJobReport run_render_job(const scene::SceneDescription& description, const scene::Scene& scene,
                               const RenderJobOptions& options);

/// The sensor's frame of a radiance image (docs/sensor.md), written as a PNG of its digital
/// numbers (8 bits for an 8-bit ADC, else 16 bits holding the values as they are), and what
/// it was: the exposure used (auto-exposure's, or the scene's), the frame's mean digital
/// number and the fraction of pixels at saturation.
struct SensorFrameReport {
  double exposure_ms = 0.0, mean_dn = 0.0, saturated_fraction = 0.0, photons_per_radiance_centre = 0.0;
  int bits = 0;
  double working_f_number = 0.0;
  int psf_radius_px = 0;             ///< the pixel-integrated PSF's half-width (0: none)
  double psf_captured_energy = 1.0;  ///< its energy before the renormalisation
};
SensorFrameReport write_sensor_frame(const sensor::SensorParameters& params, const model::Camera& camera,
                                     const std::vector<float>& radiance, std::uint64_t image_index,
                                     const io::WriteTarget& png);
/// The sensor's parameters and a frame's report as JSON (render.json's "sensor").
nlohmann::json sensor_json(const sensor::SensorParameters& params, const SensorFrameReport& frame);

/// Radiance -> digital values: round(clamp(L / white, 0, 1) * (2^bits - 1)), linear.
std::vector<std::uint16_t> quantise(std::span<const float> radiance, double white_radiance, int bits);

/// The overlay: the 8-bit render as grey RGB with the truth drawn on it: the pupil ellipse
/// (green), the valid pupil contour points (red), the iris ellipse (blue) and each visible
/// glint (a cyan cross at its centre); of a second eye too, when given. Returns 3 bytes per
/// pixel.
std::vector<std::uint8_t> draw_overlay(std::span<const std::uint16_t> gray8, int width, int height,
                                       const truth::GroundTruth& truth,
                                       const truth::GroundTruth* second = nullptr);

}  // namespace eyeray::pipeline
