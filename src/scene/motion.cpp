// A scene's motion during the exposure resolved against its eyes: the poses at any time and
// the still scene at any time (scene.hpp, docs/motion.md).
#include <algorithm>
#include <cmath>

#include "eyeray/core/errors.hpp"
#include "eyeray/scene/json_reader.hpp"
#include "eyeray/scene/scene.hpp"

namespace eyeray::scene {

SceneMotion::SceneMotion(const SceneDescription& description) : description_(description) {
  if (!description.motion) throw core::ValidationError({"motion: the scene has no motion section"});
  motion_ = *description.motion;
  height_px_ = description.camera.intrinsics.height_px;
  // Each eye's Fick angles at t = 0 (a target's solved there), from which it turns.
  std::vector<const model::EyeParameters*> eyes{&description.eye};
  if (description.second_eye) eyes.push_back(&*description.second_eye);
  for (const model::EyeParameters* p : eyes) {
    model::Eye eye;
    try {
      eye = model::Eye::build(*p);
    } catch (const core::GeometryError& e) {
      throw core::ValidationError({"eye.gaze.target_mm = " + show_vec3(p->gaze.target_mm) + ": " + e.what()});
    }
    EyeStart start{*p, eye, eye.horizontal_deg(), eye.vertical_deg(), eye.torsion_deg()};
    // In motion the eye turns in the head from its Fick angles at t = 0 (a target is not
    // followed: no vestibulo-ocular reflex); a scene whose motion moves nothing keeps its gaze
    // as given, so that its eyes are exactly the still scene's.
    if (motion_.moves()) {
      start.parameters.gaze.kind = model::GazeParameters::Kind::fick;
      start.parameters.gaze.horizontal_deg = start.horizontal_deg;
      start.parameters.gaze.vertical_deg = start.vertical_deg;
      start.parameters.gaze.torsion_deg = start.torsion_deg;
      start.eye = model::Eye::build(start.parameters);
    }
    eyes_.push_back(start);
  }
  pivot_mm_ = description.head ? description.head->position_mm : description.eye.position_mm;
  const model::Eye first = model::Eye::build(description.eye);
  focus_distance_mm_ = resolved_focus_distance_mm(description, first);
  std::vector<model::Led> leds;
  for (const auto& l : description.leds) leds.emplace_back(l);
  white_radiance_ = resolved_white_radiance(description, first, leds);
}

double SceneMotion::span_ms() const { return motion_.exposure_ms + std::max(0, height_px_ - 1) * row_time_ms(); }

model::RigidDisplacement SceneMotion::head_at(double t_ms) const {
  model::RigidDisplacement d;
  if (!motion_.head.moves()) return d;
  d.rotation = motion_.head.rotation_at(t_ms);
  d.pivot = pivot_mm_;
  d.translation = motion_.head.translation_at(t_ms);
  return d;
}

std::vector<model::EyeParameters> SceneMotion::eye_parameters_at(double t_ms) const {
  const core::Vec2 offset = motion_.eye.fick_offset_deg(t_ms);
  const model::RigidDisplacement head = head_at(t_ms);
  std::vector<model::EyeParameters> out;
  for (const EyeStart& start : eyes_) {
    model::EyeParameters p = start.parameters;  // in motion: Fick angles (see the constructor)
    if (offset.x() != 0.0 || offset.y() != 0.0) {
      p.gaze.horizontal_deg = start.horizontal_deg + offset.x();
      p.gaze.vertical_deg = start.vertical_deg + offset.y();
    }
    if (!head.identity()) {
      p.position_mm = head.apply(p.position_mm);
      p.rotation_world_from_head = head.rotation * p.rotation_world_from_head;
    }
    out.push_back(p);
  }
  return out;
}

void SceneMotion::eyes_at(double t_ms, std::vector<model::Eye>& eyes) const {
  // The renderer asks for every camera sample: unmoved eyes are the ones built at t = 0
  // (what Eye::build gives for their parameters).
  const core::Vec2 offset = motion_.eye.fick_offset_deg(t_ms);
  if (offset.x() == 0.0 && offset.y() == 0.0 && !motion_.head.moves()) {
    for (const EyeStart& start : eyes_) eyes.push_back(start.eye);
    return;
  }
  for (const auto& p : eye_parameters_at(t_ms)) eyes.push_back(model::Eye::build(p));
}

SceneDescription SceneMotion::description_at(double t_ms) const {
  SceneDescription d = description_;
  const auto eyes = eye_parameters_at(t_ms);
  d.eye = eyes[0];
  if (d.second_eye) d.second_eye = eyes[1];
  const model::RigidDisplacement head = head_at(t_ms);
  if (d.head && !head.identity()) {
    d.head->position_mm = head.apply(d.head->position_mm);
    d.head->rotation_world_from_head = head.rotation * d.head->rotation_world_from_head;
  }
  d.focus_distance_auto = false;
  d.camera.focus_distance_mm = focus_distance_mm_;
  d.white_radiance = white_radiance_;
  d.motion.reset();
  return d;
}

int SceneMotion::face_key_count() const {
  if (motion_.face_keys > 0) return motion_.face_keys;
  // Automatic: at most half a degree of the eye's turn between keys (its path in the Fick
  // angles over the span, by 1000 steps), and of the head's turn, and half a millimetre of
  // the head's travel.
  const double span = span_ms();
  double path_deg = 0.0;
  const int steps = 1000;
  for (int i = 0; i < steps; ++i)
    path_deg += (motion_.eye.fick_offset_deg(span * (i + 1) / steps) - motion_.eye.fick_offset_deg(span * i / steps)).norm();
  const double head_deg = motion_.head.angular_velocity_deg_s.norm() * span * 1e-3;
  const double head_mm = motion_.head.velocity_mm_s.norm() * span * 1e-3;
  const double segments = std::max({path_deg, head_deg, head_mm}) / 0.5;
  return static_cast<int>(std::clamp(std::ceil(segments) + 1.0, 2.0, 64.0));
}

std::vector<double> SceneMotion::key_times_ms() const {
  const double span = span_ms();
  if (!(span > 0.0)) return {0.0};
  std::vector<double> times;
  const int keys = face_key_count();
  for (int k = 0; k < keys; ++k) times.push_back(k == keys - 1 ? span : span * k / (keys - 1));
  return times;
}

}  // namespace eyeray::scene

namespace eyeray::scene {

namespace {
PupilAtTime pupil_at(const SceneMotion& motion, const model::Camera& camera, int points, double t_ms, int y) {
  PupilAtTime p;
  p.t_ms = t_ms;
  p.y_px = y;
  std::vector<model::Eye> eyes;
  motion.eyes_at(t_ms, eyes);
  for (const auto& eye : eyes) p.ellipse.push_back(truth::refracted_pupil_contour(camera, eye, points).ellipse);
  return p;
}
}  // namespace

MotionTruth motion_truth(const SceneMotion& motion, const model::Camera& camera, int contour_points,
                         int average_steps) {
  MotionTruth m;
  m.exposure_ms = motion.exposure_ms();
  m.row_time_ms = motion.row_time_ms();
  m.span_ms = motion.span_ms();
  m.truth_time_ms = motion.frame_mid_ms();
  m.start = pupil_at(motion, camera, contour_points, 0.0, -1);
  m.end = pupil_at(motion, camera, contour_points, m.span_ms, -1);
  const std::size_t eye_count = m.start.ellipse.size();
  if (m.row_time_ms == 0.0) {
    // The mean of the centre over [0, T] (midpoint rule; the centre is smooth in time).
    std::vector<core::Vec2> sum(eye_count, core::Vec2::Zero());
    std::vector<bool> seen(eye_count, true);
    for (int i = 0; i < average_steps; ++i) {
      const PupilAtTime p = pupil_at(motion, camera, contour_points, m.exposure_ms * (i + 0.5) / average_steps, -1);
      for (std::size_t k = 0; k < eye_count; ++k) {
        if (p.ellipse[k]) sum[k] += p.ellipse[k]->ellipse.centre / average_steps;
        else seen[k] = false;
      }
    }
    for (std::size_t k = 0; k < eye_count; ++k) m.mean_centre_px.push_back(seen[k] ? std::optional(sum[k]) : std::nullopt);
  } else {
    m.mean_centre_px.assign(eye_count, std::nullopt);
    const int height = camera.intrinsics().height_px;
    for (int y = 0; y < height; ++y) m.rows.push_back(pupil_at(motion, camera, contour_points, motion.row_mid_ms(y), y));
  }
  // The Fick angles at the truth's time, and the angular speed of the optical axis there
  // (by a central difference of 1 us).
  std::vector<model::Eye> now, before, after;
  const double h = 1e-3;
  motion.eyes_at(m.truth_time_ms, now);
  motion.eyes_at(m.truth_time_ms - h, before);
  motion.eyes_at(m.truth_time_ms + h, after);
  for (std::size_t k = 0; k < now.size(); ++k) {
    m.fick_deg.emplace_back(now[k].horizontal_deg(), now[k].vertical_deg());
    const core::Vec3 a = before[k].optical_axis_world(), b = after[k].optical_axis_world();
    const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
    m.angular_speed_deg_s.push_back(core::rad_to_deg(angle) / (2.0 * h * 1e-3));
  }
  return m;
}

}  // namespace eyeray::scene
