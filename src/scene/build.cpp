// From a validated SceneDescription to model objects, in one step.
#include <stdexcept>

#include "eyeray/core/errors.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/scene/json_reader.hpp"
#include "eyeray/scene/scene.hpp"

namespace eyeray::scene {

namespace {
model::Eye build_eye(const model::EyeParameters& params) {
  try {
    return model::Eye::build(params);
  } catch (const core::GeometryError& e) {
    // The only way building the eye fails is a target it cannot fixate.
    throw core::ValidationError(
        {"eye.gaze.target_mm = " + show_vec3(params.gaze.target_mm) + ": " + e.what()});
  }
}
}  // namespace

/// The face around one eye: its lids [upper, lower], then its skin and caruncle, and its
/// lashes; every check of the camera and the LEDs against them (ValidationError).
model::Face build_face_of(const SceneDescription& d, const model::Eye& eye, const Scene& scene,
                          std::uint64_t lash_seed, bool clip_at_midline, const model::HeadShape* head) {
  model::Face face;
  std::optional<model::PeriocularParameters> face_params = d.face;
  if (face_params) face_params->clip_at_midline = clip_at_midline;
  const model::Eyelids lids(*d.eyelids, eye);
  face.meshes.push_back(lids.mesh(model::Lid::upper));
  face.meshes.push_back(lids.mesh(model::Lid::lower));
  if (d.eyelashes)
    for (auto& lash : model::make_eyelashes(*d.eyelashes, lids, lash_seed))
      face.hairs.push_back(std::move(lash.hair));
  std::vector<std::string> skin_problems;
  if (face_params) {
    const core::Vec3 eye_in_head =
        d.head ? core::Vec3(d.head->rotation_world_from_head.transpose() * (eye.eyeball_centre_world() - d.head->position_mm))
               : core::Vec3::Zero();
    const model::PeriocularSkin skin(*face_params, lids, eye, head, eye_in_head);
    face.meshes.push_back(skin.mesh());
    if (face_params->caruncle) face.meshes.push_back(skin.caruncle_mesh());
  }
  // The tear menisci after the lids and the skin (the lids stay the first two meshes): one
  // mesh per lid that carries one.
  for (const model::Lid lid : {model::Lid::upper, model::Lid::lower})
    if (lids.has_meniscus(lid)) face.meshes.push_back(lids.meniscus_mesh(lid));
  if (face_params) {
    const core::Vec3 eye_in_head =
        d.head ? core::Vec3(d.head->rotation_world_from_head.transpose() * (eye.eyeball_centre_world() - d.head->position_mm))
               : core::Vec3::Zero();
    const model::PeriocularSkin skin(*face_params, lids, eye, head, eye_in_head);
    // The camera and the LEDs in front of the skin; the skin behind the open fissure (the
    // margins' inner points, where the eye shows, lie inside the socket).
    auto behind_skin = [&](const core::Vec3& p) { return skin.behind(p); };
    if (behind_skin(scene.camera.position_world()))
      skin_problems.push_back("camera.position_mm = " + show_vec3(scene.camera.position_world()) +
                              ": behind the face's skin (see face)");
    // An LED's sphere: its centre and 26 points on it (the axes, the face and the corner
    // diagonals), so that a sphere on the skin's slope is caught too.
    auto sphere_behind = [&](const model::Led& led) {
      if (behind_skin(led.position_world())) return true;
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c) {
            if (a == 0 && b == 0 && c == 0) continue;
            const core::Vec3 dir = core::Vec3(a, b, c).normalized();
            if (behind_skin(led.position_world() + led.parameters().radius_mm * dir)) return true;
          }
      return false;
    };
    for (std::size_t i = 0; i < scene.leds.size(); ++i)
      if (sphere_behind(scene.leds[i]))
        skin_problems.push_back("leds[" + std::to_string(i) + "].position_mm = " +
                                show_vec3(scene.leds[i].position_world()) + ": the LED's sphere reaches behind the face's skin");
    // The skin's blend onto the face must end inside the lid shell's reach (where the lids'
    // far rims stay under it): the junction ellipse times 1.15 within the shell radius.
    const double shell = eye.geometry().eyeball_radius_mm + d.eyelids->gap_mm + d.eyelids->thickness_mm;
    for (const auto& [name, value] : {std::pair{"junction_up_mm", face_params->junction_up_mm},
                                      std::pair{"junction_down_mm", face_params->junction_down_mm},
                                      std::pair{"junction_nasal_mm", face_params->junction_nasal_mm},
                                      std::pair{"junction_temporal_mm", face_params->junction_temporal_mm}})
      if (1.15 * value > shell * std::sin(core::deg_to_rad(d.eyelids->extent_deg)))
        skin_problems.push_back(std::string("face.") + name + " = " + show_number(value) +
                                ": the skin's blend (1.15 times it) must end within the lids' reach, " +
                                show_number(shell * std::sin(core::deg_to_rad(d.eyelids->extent_deg))) +
                                " mm from the eye's axis (raise eyelids.extent_deg or lower it)");
  }
  // Nothing may sit inside a lid: the camera, an LED's centre or the ends of its three
  // diameters.
  std::vector<std::string> problems;
  const char* names[] = {"upper", "lower"};
  const double extent = core::deg_to_rad(d.eyelids->extent_deg);
  for (int l = 0; l < 2; ++l) {
    const auto& mesh = face.meshes[l];
    if (model::point_inside_mesh(mesh, scene.camera.position_world()))
      problems.push_back("camera.position_mm = " + show_vec3(scene.camera.position_world()) +
                         ": inside the " + names[l] + " eyelid");
    for (std::size_t i = 0; i < scene.leds.size(); ++i) {
      const auto& led = scene.leds[i];
      bool inside = model::point_inside_mesh(mesh, led.position_world());
      for (int a = 0; a < 3 && !inside; ++a)
        for (const double sign : {-1.0, 1.0})
          inside = inside || model::point_inside_mesh(
                                 mesh, led.position_world() + sign * led.parameters().radius_mm * core::Vec3::Unit(a));
      if (inside)
        problems.push_back("leds[" + std::to_string(i) + "].position_mm = " + show_vec3(led.position_world()) +
                           ": the LED's sphere reaches inside the " + names[l] + " eyelid");
    }
    // The margins must stay within the lids' extent (strong gaze or tall margins fold them).
    for (int k = 0; k <= 64; ++k) {
      const double phi = lids.nasal_canthus_azimuth() +
                         (lids.temporal_canthus_azimuth() - lids.nasal_canthus_azimuth()) * k / 64.0;
      const double theta = lids.margin_elevation(l == 0 ? model::Lid::upper : model::Lid::lower, phi);
      if (std::abs(theta) > extent - core::deg_to_rad(5.0)) {
        problems.push_back("eyelids.extent_deg = " + show_number(d.eyelids->extent_deg) + ": the " + names[l] +
                           " margin reaches " + show_number(core::rad_to_deg(std::abs(theta))) +
                           " deg of elevation; the extent must exceed it by 5 deg");
        break;
      }
    }
  }
  // Every lash outside the eye and its gap, and each of its segments longer than its taper
  // (else Embree drops the cone between the end spheres, while the truth keeps it).
  for (std::size_t k = 0; k < face.hairs.size(); ++k) {
    const auto& hair = face.hairs[k];
    bool inside = false, stubby = false;
    for (std::size_t i = 0; i < hair.points.size(); ++i) {
      const core::Vec3 to_point = hair.points[i] - eye.eyeball_centre_world();
      inside = inside || to_point.norm() - hair.radii_mm[i] < lids.eye_extent_mm(to_point.normalized()) + d.eyelids->gap_mm;
      if (i + 1 < hair.points.size()) {
        const core::Vec3 mid = 0.5 * (hair.points[i] + hair.points[i + 1]) - eye.eyeball_centre_world();
        inside = inside || mid.norm() - std::max(hair.radii_mm[i], hair.radii_mm[i + 1]) <
                               lids.eye_extent_mm(mid.normalized()) + d.eyelids->gap_mm;
        stubby = stubby || (hair.points[i + 1] - hair.points[i]).norm() <= std::abs(hair.radii_mm[i + 1] - hair.radii_mm[i]);
      }
    }
    if (inside || stubby) {
      problems.push_back("eyelids.eyelashes: " + std::string(inside ? "a lash reaches into the eye" : "a lash is shorter than its taper") +
                         " (lash " + std::to_string(k) + "); change root_angle_deg, curl_deg, length_mm or the radii");
      break;
    }
  }
  // Nor inside or touching a lash.
  for (const auto& hair : face.hairs) {
    if (model::hair_signed_distance(hair, scene.camera.position_world()) <= 0.0) {
      problems.push_back("camera.position_mm = " + show_vec3(scene.camera.position_world()) +
                         ": inside an eyelash (see eyelids.eyelashes)");
      break;
    }
  }
  for (std::size_t i = 0; i < scene.leds.size(); ++i)
    for (const auto& hair : face.hairs)
      if (model::hair_signed_distance(hair, scene.leds[i].position_world()) <= scene.leds[i].parameters().radius_mm) {
        problems.push_back("leds[" + std::to_string(i) + "].position_mm = " + show_vec3(scene.leds[i].position_world()) +
                           ": the LED's sphere touches an eyelash (see eyelids.eyelashes)");
        break;
      }
  problems.insert(problems.end(), skin_problems.begin(), skin_problems.end());
  if (!problems.empty()) throw core::ValidationError(problems);
  return face;
}

double resolved_focus_distance_mm(const SceneDescription& d, const model::Eye& eye) {
  if (!d.focus_distance_auto) return d.camera.focus_distance_mm;
  // Focus on the corneal apex: its depth along the camera's optical axis.
  const core::Vec3 forward = d.camera.rotation_world_from_camera.col(2);
  return std::max(1e-3, forward.dot(eye.apex_world() - d.camera.position_mm));
}

double resolved_white_radiance(const SceneDescription& d, const model::Eye& eye, const std::vector<model::Led>& leds) {
  if (d.white_radiance) return *d.white_radiance;
  // The radiance of a white Lambertian surface at the corneal apex that every LED lights
  // head-on (sum of I / (pi d^2)), in the scene's environment.
  // (The environment's mean radiance: what a white sphere there reflects of it on average.)
  double white = d.render.environment.mean_radiance();
  for (const auto& led : leds) {
    const core::Vec3 to_apex = eye.apex_world() - led.position_world();
    white += led.parameters().radiant_intensity_mw_sr * led.relative_intensity(to_apex) /
             (core::pi * to_apex.squaredNorm());
  }
  return white > 0.0 ? white : 1.0;
}

Scene build_scene(const SceneDescription& d) {
  model::Eye eye = build_eye(d.eye);
  model::CameraParameters camera = d.camera;
  camera.focus_distance_mm = resolved_focus_distance_mm(d, eye);
  std::vector<model::Led> leds;
  leds.reserve(d.leds.size());
  for (const auto& l : d.leds) leds.emplace_back(l);
  const double white = resolved_white_radiance(d, eye, leds);
  Scene scene{model::Camera(camera), std::move(eye), std::move(leds), d.truth, d.render, d.materials,
              white, d.eyelids, d.eyelashes, d.face, d.head_shape, {}, 0, {}};
  if (d.second_eye) scene.second_eye = build_eye(*d.second_eye);
  // The face's meshes: the first eye's lids (indices 0 and 1), the second eye's lids (2, 3),
  // then the skins and caruncles, or the user's head.
  // A procedural head (needs both eyes, checked when parsed): its shape, in the head frame.
  std::optional<model::HeadShape> head_shape;
  if (d.head_shape && d.head && scene.second_eye) {
    const core::Mat3 Rt = d.head->rotation_world_from_head.transpose();
    head_shape.emplace(*d.head_shape,
                       std::vector<core::Vec3>{Rt * (scene.eye.eyeball_centre_world() - d.head->position_mm),
                                               Rt * (scene.second_eye->eyeball_centre_world() - d.head->position_mm)},
                       scene.eye.geometry().eyeball_radius_mm);
  }
  const model::HeadShape* head = head_shape ? &*head_shape : nullptr;
  if (d.eyelids) {
    const bool two = scene.second_eye.has_value();
    model::Face first = build_face_of(d, scene.eye, scene, d.render.seed, two, head);
    model::Face second;
    if (two) second = build_face_of(d, *scene.second_eye, scene, core::mix64(d.render.seed ^ 0x2ull), two, head);
    for (int k = 0; k < 2; ++k) scene.face.meshes.push_back(std::move(first.meshes[k]));
    for (int k = 0; k < 2 && two; ++k) scene.face.meshes.push_back(std::move(second.meshes[k]));
    for (std::size_t k = 2; k < first.meshes.size(); ++k) scene.face.meshes.push_back(std::move(first.meshes[k]));
    for (std::size_t k = 2; k < second.meshes.size(); ++k) scene.face.meshes.push_back(std::move(second.meshes[k]));
    scene.face.hairs = std::move(first.hairs);
    scene.first_eye_hairs = scene.face.hairs.size();
    for (auto& h : second.hairs) scene.face.hairs.push_back(std::move(h));
  }
  if (head) {
    // The head's body, closed: nothing may sit inside it, and it must leave the eyes free.
    model::TriangleMesh body = head->body_mesh(d.head->rotation_world_from_head, d.head->position_mm);
    const model::MeshIndex body_index({body});
    std::vector<std::string> problems;
    if (body_index.inside(scene.camera.position_world()))
      problems.push_back("camera.position_mm = " + show_vec3(scene.camera.position_world()) + ": inside the head (face.head)");
    const core::Mat3 Rt = d.head->rotation_world_from_head.transpose();
    auto to_head = [&](const core::Vec3& p) { return core::Vec3(Rt * (p - d.head->position_mm)); };
    for (std::size_t i = 0; i < scene.leds.size(); ++i) {
      // The sphere clear of the body: its centre's distance to it (the body's signed
      // distance, within a mesh's chord of the mesh's) at least the radius plus 0.2 mm.
      const auto& led = scene.leds[i];
      if (body_index.inside(led.position_world()) ||
          head->body_signed_distance(to_head(led.position_world())) < led.parameters().radius_mm + 0.2)
        problems.push_back("leds[" + std::to_string(i) + "].position_mm = " + show_vec3(led.position_world()) +
                           ": the LED's sphere reaches inside the head (face.head)");
    }
    // Each eye in an orbit open to the front: the lid shell's sphere clear of the body (162
    // points on it outside it), and nothing of the body in front of the eye's surface within
    // the canthi's reach (the lines along the head's +z from 145 points of the eyeball's
    // sphere within 63 degrees of +z meet none of it).
    const double eyeball = scene.eye.geometry().eyeball_radius_mm;
    const double shell = eyeball + d.eyelids->gap_mm + d.eyelids->thickness_mm;
    const core::Vec3 forward = d.head->rotation_world_from_head.col(2);
    const core::Vec3 side = d.head->rotation_world_from_head.col(0), up = d.head->rotation_world_from_head.col(1);
    for (const model::Eye* e : {&scene.eye, &*scene.second_eye}) {
      bool clear = true;
      for (int i = 0; i <= 8 && clear; ++i)
        for (int j = 0; j < 18 && clear; ++j) {
          const double theta = core::pi * i / 8.0, phi = 2.0 * core::pi * j / 18.0;
          const core::Vec3 dir(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
          clear = !body_index.inside(e->eyeball_centre_world() + shell * dir);
        }
      for (int i = 0; i <= 8 && clear; ++i)
        for (int j = 0; j < (i == 0 ? 1 : 18) && clear; ++j) {
          const double theta = core::deg_to_rad(63.0) * i / 8.0, phi = 2.0 * core::pi * j / 18.0;
          const core::Vec3 dir = std::cos(theta) * forward + std::sin(theta) * (std::cos(phi) * side + std::sin(phi) * up);
          clear = body_index.count_hits(e->eyeball_centre_world() + eyeball * dir, forward, 0.0, 1e4) == 0;
        }
      if (!clear) {
        problems.push_back("face.head: the head's body closes over the " +
                           std::string(e == &scene.eye ? "first" : "second") +
                           " eye (move the eyes forward with head.eye_offset_mm, or change the head's size)");
      }
    }
    if (!problems.empty()) throw core::ValidationError(problems);
    scene.face.meshes.push_back(std::move(body));
  }
  if (d.head_mesh) {
    // The mesh placed so that its eye centre falls on the eye's: p = c + R_head R_mesh u (p_mesh - e).
    model::TriangleMesh m = d.head_mesh->mesh;
    const core::Mat3 R = scene.eye.rotation_world_from_head() * d.head_mesh->rotation_world_from_mesh;
    for (auto& p : m.positions)
      p = scene.eye.eyeball_centre_world() + R * (d.head_mesh->unit_mm * (p - d.head_mesh->eye_centre));
    // Placed, the mesh stays within the world's coordinates, as every position must.
    for (std::size_t i = 0; i < m.positions.size(); ++i)
      if (!(m.positions[i].cwiseAbs().maxCoeff() <= max_coordinate_mm))
        throw core::ValidationError({"head_mesh.unit_mm = " + show_number(d.head_mesh->unit_mm) + ": vertex " +
                                     std::to_string(i) + " of the mesh, placed, lies at " + show_vec3(m.positions[i]) +
                                     " mm, beyond [-100000, 100000] mm in a coordinate (a mesh in other units, or "
                                     "one too large)"});
    for (auto& n : m.normals) n = R * n;
    scene.face.meshes.push_back(std::move(m));
  }
  return scene;
}

std::vector<const model::Eye*> scene_eyes(const Scene& scene) {
  std::vector<const model::Eye*> eyes{&scene.eye};
  if (scene.second_eye) eyes.push_back(&*scene.second_eye);
  return eyes;
}

truth::GroundTruth scene_ground_truth(const Scene& scene, int eye_index) {
  const auto eyes = scene_eyes(scene);
  if (eye_index < 0 || eye_index >= static_cast<int>(eyes.size()))
    throw std::invalid_argument("scene_ground_truth: no eye " + std::to_string(eye_index));
  const model::Eye& eye = *eyes[eye_index];
  std::vector<const model::Eye*> others;
  for (int k = 0; k < static_cast<int>(eyes.size()); ++k)
    if (k != eye_index) others.push_back(eyes[k]);
  if (!scene.eyelids)
    return truth::compute_ground_truth(scene.camera, eye, scene.leds, scene.truth, scene.face, nullptr, others);
  const model::Eyelids lids(*scene.eyelids, eye);
  if (eye_index == 0)
    return truth::compute_ground_truth(scene.camera, eye, scene.leds, scene.truth, scene.face, &lids, others);
  // The second eye's lids are meshes 2 and 3: put them first for its margins.
  model::Face face;
  face.hairs = scene.face.hairs;
  face.meshes.push_back(scene.face.meshes[2]);
  face.meshes.push_back(scene.face.meshes[3]);
  for (std::size_t k = 0; k < scene.face.meshes.size(); ++k)
    if (k != 2 && k != 3) face.meshes.push_back(scene.face.meshes[k]);
  return truth::compute_ground_truth(scene.camera, eye, scene.leds, scene.truth, face, &lids, others);
}

}  // namespace eyeray::scene
