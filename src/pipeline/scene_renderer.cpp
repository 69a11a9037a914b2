// A scene's radiance renderer, still or in motion (scene_renderer.hpp, docs/motion.md).
#include "eyeray/pipeline/scene_renderer.hpp"

#include <array>
#include <map>
#include <type_traits>

#include "eyeray/core/errors.hpp"
#include "eyeray/exchange/truth_json.hpp"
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
/// `scenes`: the keys at `key_times`, then any others (the mid-point's).
void share_triangles(const std::vector<scene::Scene*>& scenes, const std::vector<double>& key_times) {
  if (scenes.size() < 2) return;
  for (std::size_t m = 0; m < scenes.front()->face.meshes.size(); ++m) {
    const auto& first = scenes.front()->face.meshes[m];
    bool same = true;
    for (std::size_t k = 1; k < scenes.size(); ++k) {
      const auto& mesh = scenes[k]->face.meshes[m];
      if (mesh.positions.size() != first.positions.size())
        throw core::ValidationError({"motion: the face's mesh " + std::to_string(m) + " has " +
                                     std::to_string(mesh.positions.size()) + " vertices at t = " +
                                     (k < key_times.size() ? scene::show_number(key_times[k]) : std::string("the mid-point")) +
                                     " ms and " + std::to_string(first.positions.size()) +
                                     " at t = 0; a mesh that changes its vertices cannot move"});
      same = same && mesh.triangles == first.triangles;
    }
    if (same) continue;
    using Triangle = std::decay_t<decltype(first.triangles.front())>;
    auto key_of = [](const Triangle& t) { return std::array<long long, 3>{t[0], t[1], t[2]}; };
    std::map<std::array<long long, 3>, std::size_t> count;
    for (const scene::Scene* key : scenes)
      for (const auto& t : key->face.meshes[m].triangles) ++count[key_of(t)];
    for (scene::Scene* key : scenes) {
      auto& mesh = key->face.meshes[m];
      model::TriangleMesh shared = mesh;
      shared.triangles.clear();
      shared.parts.clear();
      for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        if (count[key_of(mesh.triangles[i])] == scenes.size()) {
          shared.triangles.push_back(mesh.triangles[i]);
          shared.parts.push_back(mesh.part(i));
        }
      mesh = std::move(shared);
    }
  }
}
}  // namespace

std::vector<scene::Scene> build_motion_keys(const scene::SceneMotion& motion) {
  const scene::SceneDescription& d = motion.description();
  std::vector<std::string> problems;
  bool angle_reported = false, camera_reported = false, led_reported = false, extent_reported = false;
  const int steps = 2048;
  for (int i = 0; i <= steps; ++i) {
    const double t = motion.span_ms() * i / steps;
    const auto eyes = motion.eye_parameters_at(t);
    for (const auto& e : eyes) {
      const auto& g = e.geometry;
      const double reach = std::max(g.eyeball_radius_mm, g.apex_z_mm());
      const std::string at = "motion: at t = " + scene::show_number(t) + " ms: ";
      if (e.gaze.kind == model::GazeParameters::Kind::fick && !angle_reported &&
          !(std::abs(e.gaze.horizontal_deg) < 90.0 && std::abs(e.gaze.vertical_deg) < 90.0)) {
        problems.push_back(at + "the eye's Fick angles reach (" + scene::show_number(e.gaze.horizontal_deg) + ", " +
                           scene::show_number(e.gaze.vertical_deg) + ") deg; they must stay inside (-90, 90)");
        angle_reported = true;
      }
      // The moving head stays within the world's coordinates, as every position must.
      if (!extent_reported && !(e.position_mm.cwiseAbs().maxCoeff() <= scene::max_coordinate_mm)) {
        problems.push_back(at + "the eye's centre reaches " + scene::show_vec3(e.position_mm) +
                           " mm, beyond [-100000, 100000] mm in a coordinate (motion.head's velocities over the span)");
        extent_reported = true;
      }
      if (!camera_reported && (d.camera.position_mm - e.position_mm).norm() <= reach) {
        problems.push_back(at + "the eye reaches the camera (camera.position_mm = " + scene::show_vec3(d.camera.position_mm) + ")");
        camera_reported = true;
      }
      for (std::size_t k = 0; k < d.leds.size() && !led_reported; ++k)
        if ((d.leds[k].position_mm - e.position_mm).norm() <= reach + d.leds[k].radius_mm) {
          problems.push_back(at + "the eye reaches leds[" + std::to_string(k) + "]");
          led_reported = true;
        }
    }
  }
  if (!problems.empty()) throw core::ValidationError(problems);
  std::vector<scene::Scene> keys;
  for (const double t : motion.key_times_ms()) keys.push_back(build_scene_at(motion, t));
  return keys;
}

void validate_motion(const scene::SceneDescription& description) {
  if (!description.motion) return;
  build_motion_keys(scene::SceneMotion(description));
}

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
  keys_ = build_motion_keys(motion);
  mid_.emplace(build_scene_at(motion, motion.frame_mid_ms()));
  // The truth's scene shares the keys' triangles too, so that what the truth and the still
  // images see of the face is the mesh rendered.
  std::vector<scene::Scene*> sharing;
  for (auto& key : keys_) sharing.push_back(&key);
  sharing.push_back(&*mid_);
  share_triangles(sharing, key_times);
  std::vector<std::vector<const model::Eye*>> key_eyes;
  std::vector<const model::Face*> key_faces;
  for (const auto& key : keys_) {
    key_eyes.push_back(scene::scene_eyes(key));
    key_faces.push_back(&key.face);
  }
  // The eyes at 513 times over the span, for their bounds: an eye may move between keys
  // even where its poses at the keys agree.
  const int sweep_steps = 512;
  std::vector<std::vector<model::Eye>> sweep_eyes(sweep_steps + 1);
  std::vector<std::vector<const model::Eye*>> sweep(sweep_steps + 1);
  for (int i = 0; i <= sweep_steps; ++i) {
    motion.eyes_at(motion.span_ms() * i / sweep_steps, sweep_eyes[static_cast<std::size_t>(i)]);
    for (const auto& e : sweep_eyes[static_cast<std::size_t>(i)]) sweep[static_cast<std::size_t>(i)].push_back(&e);
  }
  tracer_ = std::make_unique<render::RayTracer>(key_eyes, scene.leds, key_faces, &sweep);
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
  return exchange::motion_truth_to_json(motion.motion(),
                                  scene::motion_truth(motion, truth_scene.camera, truth_scene.truth.pupil_contour_points),
                                  static_cast<int>(motion.key_times_ms().size()));
}

nlohmann::json truth_document(const scene::SceneDescription& description, const scene::Scene& scene) {
  std::optional<scene::SceneMotion> motion;
  std::optional<scene::Scene> mid;
  if (description.motion) {
    // The truth of a motion that could not be rendered is refused as the render would be; its
    // keys share their triangles with the mid-point's scene, as the render's do.
    motion.emplace(description);
    std::vector<scene::Scene> keys = build_motion_keys(*motion);
    mid.emplace(build_scene_at(*motion, motion->frame_mid_ms()));
    std::vector<scene::Scene*> sharing;
    for (auto& key : keys) sharing.push_back(&key);
    sharing.push_back(&*mid);
    share_triangles(sharing, motion->key_times_ms());
  }
  const scene::Scene& truth_scene = mid ? *mid : scene;
  const truth::GroundTruth truth = scene::scene_ground_truth(truth_scene);
  std::optional<truth::GroundTruth> second;
  if (truth_scene.second_eye) second = scene::scene_ground_truth(truth_scene, 1);
  nlohmann::json document = exchange::truth_to_json(truth_scene, description.eye_preset, truth, second ? &*second : nullptr);
  if (motion) document["motion"] = motion_truth_document(*motion, truth_scene);
  return document;
}

}  // namespace eyeray::pipeline
