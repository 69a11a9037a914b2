// The rules that tie the scene's sections together (docs/scene-format.md#consistency-rules, and
// the sections' pages: face.md, sensor.md, motion.md): the camera, the LEDs and the gaze target
// outside the eyes (C1-C3), the camera outside every LED and the LEDs apart (C4, C5), the two
// eyes apart, the face's needs, the sensor against the camera, the motion against the sensor.
#include <algorithm>
#include <cmath>

#include "eyeray/core/sphere_overlaps.hpp"
#include "sections/sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

namespace {

void check_outside_eye(const std::string& field, const Vec3& p, const model::EyeParameters& eye,
                       Problems& problems, double margin_mm = 0.0) {
  // The whole eye lies within the ball of radius (apex distance) around its centre.
  const double reach = std::max(eye.geometry.apex_z_mm(), eye.geometry.eyeball_radius_mm);
  const double dist = (p - eye.position_mm).norm();
  if (!(dist > reach + margin_mm)) {
    problems.add(field + " = " + show_vec3(p) + ": must be more than " + num(reach + margin_mm) +
                 " mm from eye.position_mm (it is " + num(dist) + " mm away)");
  }
}

/// C1-C3 against one eye: the camera, each LED's sphere and the gaze target (10 mm margin).
void check_outside(const SceneDescription& scene, const model::EyeParameters& eye, Problems& problems) {
  check_outside_eye("camera.position_mm", scene.camera.position_mm, eye, problems);
  for (std::size_t i = 0; i < scene.leds.size(); ++i) {
    // The LED's emitting sphere must not touch the eye.
    check_outside_eye("leds[" + std::to_string(i) + "].position_mm", scene.leds[i].position_mm, eye, problems,
                      scene.leds[i].radius_mm);
  }
  if (scene.eye.gaze.kind == model::GazeParameters::Kind::target)
    check_outside_eye("eye.gaze.target_mm", scene.eye.gaze.target_mm, eye, problems, 10.0);
}

/// C5: no two LED spheres touch. A scene may list very many LEDs, so the pairs come from a
/// spatial grid, not a test of every pair; the first 20 are reported.
void check_leds_apart(const std::vector<model::LedParameters>& leds, Problems& problems) {
  std::vector<core::Ball> balls;
  balls.reserve(leds.size());
  for (const auto& led : leds) balls.push_back({led.position_mm, led.radius_mm});
  const core::BallOverlaps overlaps = core::overlapping_balls(balls);
  constexpr std::size_t most_reported = 20;
  for (std::size_t n = 0; n < std::min(overlaps.pairs.size(), most_reported); ++n) {
    const auto [i, j] = overlaps.pairs[n];
    const auto& led = leds[i];
    const auto& other = leds[j];
    problems.add("leds[" + std::to_string(i) + "].position_mm = " + show_vec3(led.position_mm) +
                 ": its sphere overlaps that of leds[" + std::to_string(j) + "] (centres " +
                 num((led.position_mm - other.position_mm).norm()) + " mm apart, radii " + num(led.radius_mm) +
                 " + " + num(other.radius_mm) + " mm)");
  }
  if (overlaps.truncated)
    problems.add("leds: at least " + std::to_string(overlaps.pairs.size()) +
                 " pairs of LED spheres overlap (the check stops at 1000 pairs, or at a small region holding more "
                 "LEDs than fit there apart); no two LED spheres may touch");
  else if (overlaps.pairs.size() > most_reported)
    problems.add("leds: " + std::to_string(overlaps.pairs.size() - most_reported) +
                 " more pairs of LED spheres overlap; no two LED spheres may touch");
}

}  // namespace

void check_head_places_eye(const Json& document, Problems& problems) {
  const Json* eye_json = document.is_object() && document.contains("eye") ? &document["eye"] : nullptr;
  if (eye_json && eye_json->is_object() && eye_json->contains("position_mm"))
    problems.add("eye.position_mm: with a head section the head places the eye; give head.position_mm and "
                 "head.eye_offset_mm instead");
}

void check_sensor_against_camera(const sensor::SensorParameters& sensor, const model::CameraParameters& camera,
                                 Problems& problems) {
  if (!(camera.f_number > 0.0))
    problems.add("camera.f_number = " + show_number(camera.f_number) +
                 ": the sensor needs the lens's f-number (a pinhole collects no light); set camera.f_number "
                 "(render.depth_of_field = false keeps the image sharp)");
  if (sensor.pixel_pitch_um == 0.0 && !(camera.focal_length_mm > 0.0))
    problems.add("sensor.pixel_pitch_um = 0: the camera's pixel pitch is unknown (intrinsics in pixels); "
                 "give sensor.pixel_pitch_um in [0.1, 100]");
}

double check_render_wavelength(const SceneDescription& scene, Problems& problems) {
  const bool from_sensor = scene.sensor.has_value();
  if (!from_sensor && scene.leds.empty()) return model::LedParameters{}.wavelength_nm;
  const double wavelength_nm = from_sensor ? scene.sensor->wavelength_nm : scene.leds.front().wavelength_nm;
  const std::string source = from_sensor ? "sensor.wavelength_nm" : "leds[0].wavelength_nm";
  for (std::size_t i = 0; i < scene.leds.size(); ++i)
    if (scene.leds[i].wavelength_nm != wavelength_nm)
      problems.add("leds[" + std::to_string(i) + "].wavelength_nm = " + show_number(scene.leds[i].wavelength_nm) +
                   ": must equal " + source + " = " + show_number(wavelength_nm) +
                   " (the render is monochrome: one wavelength for every LED" + (from_sensor ? " and the sensor" : "") + ")");
  return wavelength_nm;
}

void check_motion_against_sensor(const std::optional<sensor::SensorParameters>& sensor, Problems& problems) {
  if (sensor && sensor->auto_exposure_target_dn)
    problems.add("sensor.auto_exposure: with motion the exposure decides the blur, so it cannot be chosen after "
                 "rendering; give sensor.exposure_ms instead");
}

void check_face_against_head_and_lids(const SceneDescription& scene, Problems& problems) {
  if (scene.head_shape && !(scene.head && scene.head->both_eyes))
    problems.add("face.head: the procedural head needs both eyes; set head.eyes = \"both\"");
  if (scene.head_shape && scene.head) {
    // The eyes where the head's face is made for them: beside the nose, inside the face's
    // sides (20 mm of skin beyond each eye's centre), level with the head's origin.
    const Vec3 o = scene.head->eye_offset_mm;
    const double x_max = model::HeadShape::x_extent_mm(*scene.head_shape) - 20.0;
    if (!(std::abs(o.x()) >= 20.0 && std::abs(o.x()) <= x_max && std::abs(o.y()) <= 10.0 && std::abs(o.z()) <= 5.0))
      problems.add("head.eye_offset_mm = " + show_vec3(o) + ": with face.head, |x| must lie in [20, " + num(x_max) +
                   "] (0.45 face.head.breadth_mm - 20), |y| <= 10 and |z| <= 5");
  }
  if (!scene.eyelids) problems.add("face: needs eyelids (the skin is set around them); add an \"eyelids\" section");
}

void check_head_mesh_against_face(bool face_given, Problems& problems) {
  if (face_given) problems.add("head_mesh: give either face (the procedural skin) or head_mesh, not both");
}

void check_scene(const SceneDescription& scene, Problems& problems) {
  check_eye(scene.eye, problems);
  check_outside(scene, scene.eye, problems);
  if (scene.second_eye) {
    // The second eye: the camera, the LEDs and the target outside it too; the eyes apart,
    // each on its own side of the head.
    check_outside(scene, *scene.second_eye, problems);
    const double x = scene.head->eye_offset_mm.x();
    const double side = scene.eye.side == model::EyeSide::right ? -1.0 : 1.0;
    const double reach = std::max(scene.eye.geometry.apex_z_mm(), scene.eye.geometry.eyeball_radius_mm) +
                         (scene.eyelids ? scene.eyelids->gap_mm + scene.eyelids->thickness_mm : 0.0);
    if (!(side * x > reach))
      problems.add("head.eye_offset_mm = " + show_vec3(scene.head->eye_offset_mm) + ": with two eyes the " +
                   (side < 0 ? std::string("right eye's x must be below -") : std::string("left eye's x must exceed ")) +
                   num(reach) + " mm (each eye on its own side, the eyes apart)");
  }
  // C4: the camera outside every LED's sphere.
  for (std::size_t i = 0; i < scene.leds.size(); ++i) {
    const auto& led = scene.leds[i];
    const double to_camera = (led.position_mm - scene.camera.position_mm).norm();
    if (!(to_camera > led.radius_mm)) {
      problems.add("leds[" + std::to_string(i) + "].position_mm = " + show_vec3(led.position_mm) + ": the camera (" +
                   show_vec3(scene.camera.position_mm) + ") lies inside this LED's sphere of radius " +
                   num(led.radius_mm) + " mm");
    }
  }
  check_leds_apart(scene.leds, problems);
}

}  // namespace eyeray::scene::sections
