// The renderer's inert settings (scene file section `render`, overridable on the command
// line): plain values, so that scene descriptions can hold them without the renderer.
#pragma once

#include <cstdint>

namespace eyeray::render {

/// Inert render settings (scene file `render`, overridable on the command line).
struct RenderSettings {
  int samples_per_pixel = 64;
  /// Of a pixel's camera samples, the first this many shade diffuse surfaces (next-event
  /// estimation, MNEE, bounces), weighted spp / this; every sample follows the specular
  /// chain to the LEDs. 0 or more than samples_per_pixel: all of them.
  int shading_samples_per_pixel = 16;
  std::uint64_t seed = 0;
  std::uint64_t image_index = 0;         ///< frame number of a sequence (a key of the streams)
  int max_bounces = 8;                   ///< diffuse bounces after the camera's specular chain
  bool depth_of_field = true;            ///< false: pinhole even when f_number > 0
  double background_radiance = 0.0;      ///< constant environment, mW / (sr mm^2)
  int coverage_samples_per_axis = 8;     ///< for the label and coverage images
  /// Pixels whose whole bundle of camera rays misses the scene's bounding balls are set to
  /// the background without tracing; and with a black background, a pixel whose bundle
  /// misses the eye and the LEDs (it sees only the diffuse face) traces only its shading
  /// samples, since the others add exactly 0; and with a face and a black background, the
  /// samples that shade nothing diffuse search the eyes and LEDs first and the face only for
  /// whether it lies before them (any-hit). All exact: the same sum, bit for bit. Off only
  /// to test exactly that.
  bool skip_empty_pixels = true;
  /// Russian roulette (on faint branches, bounces and the pupil's faint MNEE). Off only to
  /// test that it is unbiased.
  bool russian_roulette = true;
};

}  // namespace eyeray::render
