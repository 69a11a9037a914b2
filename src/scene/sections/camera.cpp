// Scene section `camera` (docs/scene-format.md#camera): the pinhole's pose (look-at or an explicit
// rotation), the intrinsics by one of three methods, the Brown-Conrady distortion (OpenCV's
// order and convention) with its fold check, and the thin lens's aperture and focus.
#include <Eigen/SVD>
#include <cmath>

#include "sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

namespace {

/// fx_px and fy_px, given or derived (px).
constexpr Range focal_length_px_range{1.0, 1e7};

/// The resolution and the intrinsics by one of the three methods, with the distortion; true when
/// they were given in pixels (fx_px, fy_px).
bool parse_intrinsics(ObjectReader& r, SceneDescription& scene) {
  const SceneDescription defaults;
  model::CameraParameters& cam = scene.camera;
  CameraInputs& inputs = scene.camera_inputs;
  int width = defaults.camera.intrinsics.width_px, height = defaults.camera.intrinsics.height_px;
  if (const auto res = r.optional_numbers("resolution_px", 2, {1.0, 16384.0})) {
    width = static_cast<int>((*res)[0]);
    height = static_cast<int>((*res)[1]);
    if ((*res)[0] != width || (*res)[1] != height) {
      r.problems().add(r.path_of("resolution_px") + " = " + show(*r.get("resolution_px")) +
                       ": must be two integers in [1, 16384]");
    }
  }
  auto& in = cam.intrinsics;
  in.width_px = width;
  in.height_px = height;
  // Lower bounds that keep the lens and the pixel physical (docs/scene-format.md#camera): the
  // smallest camera modules have focal lengths of a few tenths of a millimetre, no pixel is
  // finer than 0.1 um (below the near infrared's wavelength), no sensor narrower than 10 um.
  const auto focal = r.optional_number("focal_length_mm", {0.1, 1e4});
  const auto pitch = r.optional_number("pixel_pitch_um", {0.1, 1e3});
  inputs.focal_length_mm = focal.value_or(defaults.camera_inputs.focal_length_mm);
  inputs.pixel_pitch_um = pitch.value_or(defaults.camera_inputs.pixel_pitch_um);
  const auto sensor = r.optional_numbers("sensor_size_mm", 2, {0.01, 1e3});
  // At least 1 px (a pixel spanning at most 45 deg): the normalised image coordinates
  // (u - cx) / fx stay below 1e6 and the rays finite and normalisable (a denormal fx made them
  // infinite, and Embree refused them).
  const auto fx = r.optional_number("fx_px", focal_length_px_range);
  const auto fy = r.optional_number("fy_px", focal_length_px_range);
  const auto cx = r.optional_number("cx_px", {-1e6, 1e6});
  const auto cy = r.optional_number("cy_px", {-1e6, 1e6});
  const bool direct = r.has("fx_px") || r.has("fy_px");
  const bool physical = r.has("focal_length_mm") || r.has("pixel_pitch_um") || r.has("sensor_size_mm");
  if (direct && physical) {
    r.problems().add(r.path_of("fx_px") + ": give either fx_px/fy_px or focal_length_mm with "
                     "pixel_pitch_um or sensor_size_mm, not both");
  }
  if (r.has("pixel_pitch_um") && r.has("sensor_size_mm")) {
    r.problems().add(r.path_of("sensor_size_mm") +
                     ": give either pixel_pitch_um or sensor_size_mm, not both");
  }
  if (direct) {
    if (!r.has("fx_px")) r.problems().add(r.path_of("fx_px") + ": required with fy_px");
    in.fx_px = fx.value_or(in.fx_px);
    in.fy_px = fy.value_or(in.fx_px);
  } else {
    const double f_mm = inputs.focal_length_mm;
    cam.focal_length_mm = f_mm;
    if (sensor) {
      in.fx_px = f_mm * width / (*sensor)[0];
      in.fy_px = f_mm * height / (*sensor)[1];
    } else {
      const double pitch_mm = inputs.pixel_pitch_um * 1e-3;
      in.fx_px = in.fy_px = f_mm / pitch_mm;
    }
  }
  // However they were derived, the focal lengths must be in the range of fx_px.
  if (!direct) {
    for (const auto& [name, value] : {std::pair{"fx_px", in.fx_px}, std::pair{"fy_px", in.fy_px}}) {
      if (!focal_length_px_range.contains(value)) {
        r.problems().add(r.path_of(name) + " = " + num(value) +
                         " (derived from focal_length_mm and pixel_pitch_um or sensor_size_mm): must be in "
                         "[1, 1e7] px");
      }
    }
  }
  in.cx_px = cx.value_or(0.5 * (width - 1));
  in.cy_px = cy.value_or(0.5 * (height - 1));
  if (const auto k = r.optional_numbers("distortion", 5, {-1e3, 1e3})) {
    for (int i = 0; i < 5; ++i) in.distortion[i] = (*k)[i];
    // The lens model must be one-to-one over the image: the radial distortion may not fold
    // back before the image corners (tangential terms, small, are not part of this check).
    const model::Camera probe(cam);
    const double r_fold = probe.distortion_fold_radius();
    if (std::isfinite(r_fold)) {
      const auto& d = in.distortion;
      const double s = r_fold * r_fold;
      const double reach = r_fold * (1.0 + s * (d[0] + s * (d[1] + s * d[4])));
      double corner = 0.0;
      for (const double u : {-0.5, width - 0.5})
        for (const double v : {-0.5, height - 0.5})
          corner = std::max(corner, std::hypot((u - in.cx_px) / in.fx_px, (v - in.cy_px) / in.fy_px));
      if (!(corner < reach)) {
        r.problems().add(r.path_of("distortion") + " = " + show(*r.get("distortion")) +
                         ": the radial distortion folds back at normalised radius " +
                         num(r_fold) + " (distorted radius " + num(reach) +
                         "), inside the image (its corners reach " + num(corner) +
                         "): the lens model would not be one-to-one");
      }
    }
  }
  return direct;
}

/// The thin lens: its f-number (which needs the physical focal length) and focus distance.
void parse_lens(ObjectReader& r, bool direct, SceneDescription& scene) {
  model::CameraParameters& cam = scene.camera;
  if (const Json* f_number = r.get("f_number")) {
    const bool ok = f_number->is_number() &&
                    (f_number->get<double>() == 0.0 ||
                     (f_number->get<double>() >= 0.5 && f_number->get<double>() <= 64.0));
    if (ok) {
      cam.f_number = f_number->get<double>();
    } else {
      r.problems().add(r.path_of("f_number") + " = " + show(*f_number) +
                       ": must be 0 (ideal pinhole) or in [0.5, 64]");
    }
  }
  if (cam.f_number > 0.0 && direct) {
    r.problems().add(r.path_of("f_number") + " = " + num(cam.f_number) +
                     ": depth of field needs the physical focal length (the aperture is f / N); "
                     "give focal_length_mm with pixel_pitch_um or sensor_size_mm instead of fx_px");
  }
  // The automatic focus distance's floor, 1 um, is the given one's too.
  const auto focus = r.optional_number("focus_distance_mm", {1e-3, 1e7});
  scene.focus_distance_auto = !focus.has_value();
  cam.focus_distance_mm = focus.value_or(0.0);

}

/// The pose: an explicit rotation, or look-at (by default at the eye's centre) with an up direction.
void parse_pose(ObjectReader& r, const std::optional<Vec3>& look_at, const std::optional<Vec3>& up,
                const Json* rotation, const Vec3& eye_position, SceneDescription& scene) {
  model::CameraParameters& cam = scene.camera;
  if (rotation != nullptr) {
    if (look_at || up) {
      r.problems().add(r.path_of("rotation_world_from_camera") +
                       ": give either rotation_world_from_camera or look_at_mm/up, not both");
    }
    bool ok = rotation->is_array() && rotation->size() == 3;
    core::Mat3 m;
    for (int i = 0; ok && i < 3; ++i) {
      const Json& row = (*rotation)[i];
      ok = row.is_array() && row.size() == 3;
      for (int j = 0; ok && j < 3; ++j) {
        ok = row[j].is_number();
        if (ok) m(i, j) = row[j].get<double>();
      }
    }
    if (!ok) {
      r.problems().add(r.path_of("rotation_world_from_camera") + " = " + show(*rotation) +
                       ": must be a 3x3 array of numbers (rows)");
    } else {
      const double orth = (m.transpose() * m - core::Mat3::Identity()).norm();
      if (!(orth < 1e-6) || !(m.determinant() > 0.0)) {
        r.problems().add(r.path_of("rotation_world_from_camera") + " = " + show(*rotation) +
                         ": must be a rotation (orthonormal to 1e-6, determinant +1)");
      } else {
        // Snap to the nearest rotation so that round-off does not accumulate.
        Eigen::JacobiSVD<core::Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
        cam.rotation_world_from_camera = svd.matrixU() * svd.matrixV().transpose();
      }
    }
  } else {
    const Vec3 target = look_at.value_or(eye_position);
    const Vec3& up_dir = scene.camera_inputs.up;  // as given, or the default
    const Vec3 forward = target - cam.position_mm;
    if (forward.norm() < 1e-9 && look_at) {
      r.problems().add(r.path_of("look_at_mm") + " = " + show_vec3(target) +
                       ": must differ from camera.position_mm");
    } else if (forward.norm() < 1e-9) {
      r.problems().add(r.path_of("position_mm") + " = " + show_vec3(cam.position_mm) +
                       ": must differ from the point the camera looks at (camera.look_at_mm, "
                       "by default eye.position_mm = " + show_vec3(eye_position) + ")");
    } else if (up_dir.norm() < 1e-12 || forward.normalized().cross(up_dir.normalized()).norm() < 1e-6) {
      r.problems().add(r.path_of("up") + " = " + show_vec3(up_dir) +
                       ": must be a non-zero direction not parallel to the viewing direction");
    } else {
      cam.rotation_world_from_camera = model::look_at_rotation(cam.position_mm, target, up_dir);
    }
  }
}

}  // namespace

void parse_camera(ObjectReader r, const Vec3& eye_position, SceneDescription& scene) {
  const SceneDescription defaults;
  CameraInputs& inputs = scene.camera_inputs;
  scene.camera.position_mm = r.vec3("position_mm", defaults.camera.position_mm);
  const auto look_at = r.optional_vec3("look_at_mm");
  const auto up = r.optional_vec3("up");
  const Json* rotation = r.get("rotation_world_from_camera");
  inputs.up = up.value_or(defaults.camera_inputs.up);
  const bool direct = parse_intrinsics(r, scene);
  parse_lens(r, direct, scene);
  parse_pose(r, look_at, up, rotation, eye_position, scene);
  r.finish();
}

}  // namespace eyeray::scene::sections
