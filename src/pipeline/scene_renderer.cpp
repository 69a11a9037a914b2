// A scene's radiance renderer, still or in motion (scene_renderer.hpp, docs/motion.md).
#include "eyeray/pipeline/scene_renderer.hpp"

#include <array>
#include <map>
#include <type_traits>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/truth_json.hpp"
#include "eyeray/scene/json_reader.hpp"

namespace eyeray::pipeline {

scene::Scene build_scene_at(const scene::SceneMotion& motion, double t_ms) {
  const scene::SceneDescription d = motion.description_at(t_ms);
  std::vector<std::string> problems;
  auto at = [&](const std::string& message) {
    return "motion: at t = " + scene::show_number(t_ms) + " ms: " + message;
  };
  // What the parser checks of the still scene's eyes, at this time too: the camera and the
  // LEDs clear of each eye's reach.
  std::vector<const model::EyeParameters*> eyes{&d.eye};
  if (d.second_eye) eyes.push_back(&*d.second_eye);
  for (const auto* e : eyes) {
    const auto& g = e->geometry;
    const double reach = std::max(g.eyeball_radius_mm, g.apex_z_mm());
    if ((d.camera.position_mm - e->position_mm).norm() <= reach)
      problems.push_back(at("the eye reaches the camera (camera.position_mm = " + scene::show_vec3(d.camera.position_mm) + ")"));
    for (std::size_t i = 0; i < d.leds.size(); ++i)
      if ((d.leds[i].position_mm - e->position_mm).norm() <= reach + d.leds[i].radius_mm)
        problems.push_back(at("the eye reaches leds[" + std::to_string(i) + "]"));
  }
  if (!problems.empty()) throw core::ValidationError(problems);
  try {
    return scene::build_scene(d);
  } catch (const core::ValidationError& e) {
    for (const auto& m : e.messages()) problems.push_back(at(m));
    throw core::ValidationError(problems);
  }
}

namespace {
/// Embree interpolates a mesh's vertices between keys, so every key must have the same
/// triangles. The skin's hole over the fissure follows the lids (its rim 1.5 mm beyond the
/// margins, under the lids): where the lids move, the keys keep the triangles they all share,
/// so that the hole is the union of the keys' holes, its rim still under the lids. A mesh whose
/// vertices change in number cannot move (refused).
void share_triangles(std::vector<scene::Scene>& keys, const std::vector<double>& key_times) {
  if (keys.size() < 2) return;
  for (std::size_t m = 0; m < keys.front().face.meshes.size(); ++m) {
    const auto& first = keys.front().face.meshes[m];
    bool same = true;
    for (std::size_t k = 1; k < keys.size(); ++k) {
      const auto& mesh = keys[k].face.meshes[m];
      if (mesh.positions.size() != first.positions.size())
        throw core::ValidationError({"motion: the face's mesh " + std::to_string(m) + " has " +
                                     std::to_string(mesh.positions.size()) + " vertices at t = " +
                                     scene::show_number(key_times[k]) + " ms and " + std::to_string(first.positions.size()) +
                                     " at t = 0; a mesh that changes its vertices cannot move"});
      same = same && mesh.triangles == first.triangles;
    }
    if (same) continue;
    using Triangle = std::decay_t<decltype(first.triangles.front())>;
    auto key_of = [](const Triangle& t) { return std::array<long long, 3>{t[0], t[1], t[2]}; };
    std::map<std::array<long long, 3>, std::size_t> count;
    for (const auto& key : keys)
      for (const auto& t : key.face.meshes[m].triangles) ++count[key_of(t)];
    for (auto& key : keys) {
      auto& mesh = key.face.meshes[m];
      model::TriangleMesh shared = mesh;
      shared.triangles.clear();
      shared.parts.clear();
      for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        if (count[key_of(mesh.triangles[i])] == keys.size()) {
          shared.triangles.push_back(mesh.triangles[i]);
          shared.parts.push_back(mesh.part(i));
        }
      mesh = std::move(shared);
    }
  }
}
}  // namespace

SceneRenderer::SceneRenderer(const scene::SceneDescription& description, const scene::Scene& scene) : scene_(scene) {
  const auto eyes = scene::scene_eyes(scene);
  if (!description.motion) {
    tracer_ = std::make_unique<render::RayTracer>(eyes, scene.leds, scene.face);
    integrator_ = std::make_unique<render::Integrator>(scene.camera, eyes, scene.leds, *tracer_, scene.materials, scene.render);
    return;
  }
  motion_.emplace(description);
  const scene::SceneMotion& motion = *motion_;
  const std::vector<double> key_times = motion.key_times_ms();
  for (const double t : key_times) keys_.push_back(build_scene_at(motion, t));
  share_triangles(keys_, key_times);
  mid_.emplace(build_scene_at(motion, motion.frame_mid_ms()));
  std::vector<std::vector<const model::Eye*>> key_eyes;
  std::vector<const model::Face*> key_faces;
  for (const auto& key : keys_) {
    key_eyes.push_back(scene::scene_eyes(key));
    key_faces.push_back(&key.face);
  }
  tracer_ = std::make_unique<render::RayTracer>(key_eyes, scene.leds, key_faces);
  exposure_.exposure_ms = motion.exposure_ms();
  exposure_.row_time_ms = motion.row_time_ms();
  exposure_.span_ms = motion.span_ms();
  exposure_.pose_at = [&motion](double t_ms, std::vector<model::Eye>& eyes_now, model::RigidDisplacement& head) {
    motion.eyes_at(t_ms, eyes_now);
    head = motion.head_at(t_ms);
  };
  // The camera and the LEDs do not move; the eyes at t = 0 give the iris textures and the
  // skin's frame.
  integrator_ = std::make_unique<render::Integrator>(scene.camera, eyes, scene.leds, *tracer_, scene.materials,
                                                     scene.render, &exposure_);
}

SceneRenderer::~SceneRenderer() = default;

std::vector<float> SceneRenderer::render(const std::function<void(int, int)>& progress) const {
  return integrator_->render(progress);
}

nlohmann::json motion_truth_document(const scene::SceneMotion& motion, const scene::Scene& truth_scene) {
  return io::motion_truth_to_json(motion.motion(),
                                  scene::motion_truth(motion, truth_scene.camera, truth_scene.truth.pupil_contour_points),
                                  static_cast<int>(motion.key_times_ms().size()));
}

nlohmann::json truth_document(const scene::SceneDescription& description, const scene::Scene& scene) {
  std::optional<scene::SceneMotion> motion;
  std::optional<scene::Scene> mid;
  if (description.motion) {
    motion.emplace(description);
    mid.emplace(build_scene_at(*motion, motion->frame_mid_ms()));
  }
  const scene::Scene& truth_scene = mid ? *mid : scene;
  const truth::GroundTruth truth = scene::scene_ground_truth(truth_scene);
  std::optional<truth::GroundTruth> second;
  if (truth_scene.second_eye) second = scene::scene_ground_truth(truth_scene, 1);
  nlohmann::json document = io::truth_to_json(truth_scene, description.eye_preset, truth, second ? &*second : nullptr);
  if (motion) document["motion"] = motion_truth_document(*motion, truth_scene);
  return document;
}

}  // namespace eyeray::pipeline
