// The radiance renderer: unidirectional path tracing at one near-infrared wavelength with
// next-event estimation, multiple importance sampling (Veach & Guibas 1995, power
// heuristic) and, for everything inside the cornea, manifold next-event estimation through
// the refracting corneal sphere (cornea_lighting.hpp). Thin-lens camera (depth of field) with
// the ground truth's lens distortion, box pixel filter, Owen-scrambled Sobol samples for the
// pixel and the lens and PCG32 streams for the rest, all keyed by (seed, pixel, sample):
// the image is bit-identical on any number of threads. Model and estimators:
// docs/rendering.md.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "eyeray/core/rng.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/model/motion.hpp"
#include "eyeray/render/camera_rays.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/iris_relief.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/render/skin_detail.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/render/subsurface.hpp"
#include "eyeray/render/settings.hpp"

namespace eyeray::render {

/// A scene in motion during the exposure, as the integrator samples it (docs/motion.md):
/// each camera sample is traced at its own time, stratified over its row's exposure
/// [y row_time, y row_time + exposure] (the shading samples and the others each stratified
/// over it, at a random offset per pixel), with the eyes posed at that time and the face
/// between its key poses (the tracer's keys cover [0, span]).
struct ExposureMotion {
  double exposure_ms = 0.0;
  double row_time_ms = 0.0;  ///< rolling shutter: row y starts y row_time_ms after row 0 (0: global)
  double span_ms = 0.0;      ///< the time the tracer's first and last keys stand for: 0 and span_ms
  /// The eyes at time t (ms from the start of row 0's exposure; in the tracer's order), and
  /// the head's displacement since t = 0 (which carries the skin's fine detail along).
  std::function<void(double t_ms, std::vector<model::Eye>& eyes, model::RigidDisplacement& head)> pose_at;
};

/// Everything the integrator reads; the references must outlive it.
class Integrator {
 public:
  Integrator(const model::Camera& camera, const model::Eye& eye, const std::vector<model::Led>& leds,
             const RayTracer& tracer, const MaterialParameters& materials, const RenderSettings& settings);
  /// Several eyes (as the tracer holds them, in the same order), of one geometry.
  Integrator(const model::Camera& camera, const std::vector<const model::Eye*>& eyes,
             const std::vector<model::Led>& leds, const RayTracer& tracer, const MaterialParameters& materials,
             const RenderSettings& settings);
  /// A scene in motion: `eyes` as at t = 0 (for the iris textures and the skin's frame), the
  /// tracer built from the motion's keys; `motion` must outlive the integrator.
  Integrator(const model::Camera& camera, const std::vector<const model::Eye*>& eyes,
             const std::vector<model::Led>& leds, const RayTracer& tracer, const MaterialParameters& materials,
             const RenderSettings& settings, const ExposureMotion* motion);

  /// One sample's estimate of the radiance (mW / (sr mm^2)) arriving along a camera ray (of a
  /// scene in motion: at t = 0).
  double radiance(const core::Vec3& origin, const core::Vec3& direction, core::Pcg32& rng) const;
  /// The time (ms) of camera sample `sample` of a pixel in row y, given the pixel's offset
  /// u in [0, 1) (motion only; see ExposureMotion).
  double sample_time_ms(int y, int sample, double u) const;
  /// The box-filtered pixel value: the mean over settings.samples_per_pixel samples.
  double pixel(int x, int y) const;
  /// The whole image (rows top to bottom), in parallel over tiles. `progress` (may be empty)
  /// is called from worker threads with the number of finished rows, never concurrently.
  std::vector<float> render(const std::function<void(int rows_done, int rows_total)>& progress = {}) const;

  const RenderSettings& settings() const { return settings_; }
  /// The bounce directions at a first diffuse vertex (render.first_bounce_branches, at least 1).
  int first_bounce_branches_in_effect() const { return first_bounce_branches(); }
  /// The light branches of each of them (render.first_bounce_light_branches, at least 1).
  int first_bounce_light_branches_in_effect() const { return first_bounce_light_branches(); }
  /// The number of shading samples per pixel in effect.
  int shading_samples() const;
  /// The iris texture of eye `eye_index` (each eye draws its own procedural iris).
  const IrisTexture& iris_texture(int eye_index) const { return iris_textures_.at(static_cast<std::size_t>(eye_index)); }
  /// The iris relief of eye `eye_index` (null when flat: off, depth 0, or an image texture).
  const IrisRelief* iris_relief(int eye_index) const {
    const auto& r = iris_reliefs_.at(static_cast<std::size_t>(eye_index));
    return r ? &*r : nullptr;
  }

 private:
  struct PixelCache;
  struct PathState;
  double roulette_on() const { return settings_.russian_roulette ? 1.0 : 0.0; }
  int first_bounce_branches() const { return std::max(1, settings_.first_bounce_branches); }
  int first_bounce_light_branches() const { return std::max(1, settings_.first_bounce_light_branches); }
  /// The end of a light branch's direct light at its next diffuse vertex (PathState): false
  /// when the branch stops there; otherwise the continuation's weight applied to `beta`.
  static bool light_branch_goes_on(double& beta, PathState& state);
  double trace(core::Vec3 origin, core::Vec3 direction, double throughput, PathState state,
               core::Pcg32& rng) const;
  /// A diffuse surface outside the eye, with or without a smooth coat: the sclera, skin or
  /// hair (coat index 1: no coat).
  double shade_coated_diffuse(const SurfaceHit& hit, const SurfaceRow& row, const core::Vec3& direction,
                              double throughput, PathState state, core::Pcg32& rng) const;
  /// The light that the coat transmits into the sclera's medium at `hit` (from direction d,
  /// throughput `beta` already times the coat's transmission): the random walk, the LEDs by
  /// manifold NEE at its scattering vertices, and the path continued from where it leaves.
  double shade_subsurface(const SurfaceHit& hit, const core::Vec3& d, double beta, PathState state,
                          core::Pcg32& rng) const;
  /// A diffuse surface inside the cornea (iris, pupil), lit through it, met along `direction`
  /// (the iris with its relief: iris_relief.hpp).
  double shade_through_cornea(const SurfaceHit& hit, const SurfaceRow& row, const core::Vec3& direction,
                              double throughput, PathState state, core::Pcg32& rng) const;
  /// The pupil at `hit`: the fundus's reflection of the light the eye receives over the blur
  /// cone around the path's direction out of the eye (fundus.hpp, docs/rendering.md).
  double shade_pupil(const SurfaceHit& hit, double throughput, PathState state, core::Pcg32& rng) const;
  /// The path's next vertex after a cosine-weighted diffuse bounce from `point` (normal n)
  /// in the local direction `local`, carrying `throughput`; `inside`: in the eye's medium.
  double diffuse_bounce(const core::Vec3& point, const core::Vec3& n, const core::Vec3& local, double throughput,
                        const PathState& state, bool inside, core::Pcg32& rng) const;

  const model::Camera& camera_;
  std::vector<const model::Eye*> eyes_;
  const std::vector<model::Led>& leds_;
  const RayTracer& tracer_;
  MaterialParameters materials_;
  RenderSettings settings_;
  std::vector<IrisTexture> iris_textures_;  ///< per eye: the second draws its own procedural iris
  std::vector<std::optional<IrisRelief>> iris_reliefs_;  ///< per eye: the procedural iris's relief, when on
  /// Per surface: its material where it is coated diffuse (the sclera, skin, hair).
  std::array<std::optional<CoatedDiffuse>, surface_count> coated_;
  std::optional<ScatteringMedium> sclera_medium_;  ///< the sclera's medium, when its scattering is on
  /// Per eye: the sclera's image (shared) and its conjunctiva's vessels (each eye its own seed).
  std::vector<ScleraTexture> sclera_textures_;
  SkinDetail skin_detail_;
  bool face_first_test_ = false;  ///< non-shading samples search the eyes and LEDs first (see trace)
  const ExposureMotion* motion_ = nullptr;
};

/// Per-pixel first-hit geometry along the pinhole ray through the pixel centre: depth (the
/// camera-frame z of the hit, mm; +inf for background) and the world-frame unit normal
/// (0 for background).
struct GeometryImages {
  std::vector<float> depth_mm;
  std::vector<float> normal_x, normal_y, normal_z;
};
GeometryImages render_geometry(const model::Camera& camera, const RayTracer& tracer);

}  // namespace eyeray::render
