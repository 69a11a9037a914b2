// A scene's radiance renderer, still or in motion over its exposure (docs/motion.md): for a
// scene in motion it builds the still scene at each of the face's key times and at the
// frame's mid-point (the time of the ground truth), one tracer over the keys and an
// integrator that samples a time per camera path.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "eyeray/render/integrator.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"

namespace eyeray::pipeline {

class SceneRenderer {
 public:
  /// `scene` is `description` built; both must outlive the renderer. A key scene that is not
  /// valid (a lid folded by the gaze, an eye that reaches the camera) is a
  /// core::ValidationError naming the time.
  SceneRenderer(const scene::SceneDescription& description, const scene::Scene& scene);
  ~SceneRenderer();

  std::vector<float> render(const std::function<void(int, int)>& progress = {}) const;
  const render::Integrator& integrator() const { return *integrator_; }
  const render::RayTracer& tracer() const { return *tracer_; }
  /// The motion, or nullptr for a still scene.
  const scene::SceneMotion* motion() const { return motion_ ? &*motion_ : nullptr; }
  /// What the ground truth and the label, coverage, depth and normal images show: the scene
  /// itself, or in motion the still scene at the frame's mid-point.
  const scene::Scene& truth_scene() const { return mid_ ? *mid_ : scene_; }

 private:
  const scene::Scene& scene_;
  std::optional<scene::SceneMotion> motion_;
  std::vector<scene::Scene> keys_;
  std::optional<scene::Scene> mid_;
  std::unique_ptr<render::RayTracer> tracer_;
  render::ExposureMotion exposure_;
  std::unique_ptr<render::Integrator> integrator_;
};

/// The still scene at time t of a scene in motion, built (a problem is a ValidationError
/// whose messages name the time).
scene::Scene build_scene_at(const scene::SceneMotion& motion, double t_ms);

/// Checks the whole motion (a ValidationError naming the time of each kind of problem): at
/// 2049 times over the span, every eye's Fick angles inside (-90, 90) deg and its reach clear
/// of the camera and of every LED; and builds the still scene at every key time (each checked
/// as a still scene is). Returns the key scenes.
std::vector<scene::Scene> build_motion_keys(const scene::SceneMotion& motion);
/// The same checks, for `eyeray validate` and `eyeray truth` (nothing for a still scene).
void validate_motion(const scene::SceneDescription& description);

/// truth.json's document for a scene (docs/ground-truth.md): of the scene itself, or in
/// motion of the still scene at the frame's mid-point, with the motion's own truth under
/// "motion" (docs/motion.md).
nlohmann::json truth_document(const scene::SceneDescription& description, const scene::Scene& scene);
/// truth.json's "motion" of a scene in motion (`truth_scene`: the still scene at its mid-point).
nlohmann::json motion_truth_document(const scene::SceneMotion& motion, const scene::Scene& truth_scene);

}  // namespace eyeray::pipeline
