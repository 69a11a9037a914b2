// Scene file parsing and validation (docs/scene-format.md). Order: read every key with its
// type and range, then check the rules that tie fields together, then report everything.
#include <Eigen/SVD>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/mesh_file.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/scene/scene.hpp"

namespace eyeray::scene {
namespace {

using core::Vec3;

std::string num(double v) { return show_number(v); }

// ---- eye ----------------------------------------------------------------------------------
model::EyeParameters parse_eye(ObjectReader r, std::string& preset_name) {
  model::EyeParameters eye;
  preset_name = r.choice("preset", "legrand", {"legrand", "boehme2008"});
  model::EyeGeometry& g = eye.geometry;
  g = (preset_name == "boehme2008") ? model::boehme2008_geometry() : model::legrand_geometry();
  eye.side = r.choice("side", "right", {"right", "left"}) == "left" ? model::EyeSide::left
                                                                   : model::EyeSide::right;
  eye.position_mm = r.vec3("position_mm", Vec3::Zero());
  g.eyeball_radius_mm = r.number("eyeball_radius_mm", g.eyeball_radius_mm, {5.0, 20.0});
  g.cornea_radius_mm = r.number("cornea_radius_mm", g.cornea_radius_mm, {4.0, 15.0});
  g.cornea_centre_offset_mm =
      r.number("cornea_centre_offset_mm", g.cornea_centre_offset_mm, {0.0, 15.0, true});
  g.iris_depth_mm = r.number("iris_depth_mm", g.iris_depth_mm, {0.0, 10.0, true});
  g.iris_radius_mm = r.number("iris_radius_mm", g.iris_radius_mm, {1.0, 10.0});
  g.pupil_radius_mm = r.number("pupil_radius_mm", g.pupil_radius_mm, {0.05, 10.0});
  g.cornea_refractive_index =
      r.number("cornea_refractive_index", g.cornea_refractive_index, {1.0, 2.0, true});
  eye.kappa_horizontal_deg = r.number("kappa_horizontal_deg", 5.0, {-20.0, 20.0});
  eye.kappa_vertical_deg = r.number("kappa_vertical_deg", 1.5, {-20.0, 20.0});

  ObjectReader gaze = r.object("gaze");
  const auto h = gaze.optional_number("horizontal_deg", {-90.0, 90.0, true, true});
  const auto v = gaze.optional_number("vertical_deg", {-90.0, 90.0, true, true});
  eye.gaze.torsion_deg = gaze.number("torsion_deg", 0.0, {-90.0, 90.0});
  const auto target = gaze.optional_vec3("target_mm");
  const bool aim_given = gaze.has("aim_axis");
  eye.gaze.aim_axis = gaze.choice("aim_axis", "visual", {"visual", "optical"}) == "optical"
                          ? model::GazeAxis::optical
                          : model::GazeAxis::visual;
  gaze.finish();
  if (target) {
    if (gaze.has("horizontal_deg") || gaze.has("vertical_deg")) {
      r.problems().add(gaze.path_of("target_mm") +
                       ": give either target_mm or horizontal_deg/vertical_deg, not both");
    }
    eye.gaze.kind = model::GazeParameters::Kind::target;
    eye.gaze.target_mm = *target;
  } else {
    if (aim_given) {
      r.problems().add(gaze.path_of("aim_axis") + ": only applies with " +
                       gaze.path_of("target_mm"));
    }
    eye.gaze.horizontal_deg = h.value_or(0.0);
    eye.gaze.vertical_deg = v.value_or(0.0);
  }
  r.finish();
  return eye;
}

void check_eye(const model::EyeParameters& eye, Problems& problems) {
  const auto& g = eye.geometry;
  const double big_r = g.eyeball_radius_mm, rc = g.cornea_radius_mm, d = g.cornea_centre_offset_mm;
  if (!(g.pupil_radius_mm < g.iris_radius_mm)) {
    problems.add("eye.pupil_radius_mm = " + num(g.pupil_radius_mm) +
                 ": must be less than eye.iris_radius_mm = " + num(g.iris_radius_mm));
  }
  if (!(d + rc > big_r)) {
    problems.add("eye.cornea_centre_offset_mm = " + num(d) +
                 ": the cornea must bulge out of the eyeball: cornea_centre_offset_mm + "
                 "cornea_radius_mm (" + num(d + rc) + ") must exceed eye.eyeball_radius_mm = " +
                 num(big_r));
    return;
  }
  if (!(d > std::abs(big_r - rc))) {
    problems.add("eye.cornea_centre_offset_mm = " + num(d) +
                 ": the corneal and eyeball spheres must intersect in a limbus: it must exceed "
                 "|eyeball_radius_mm - cornea_radius_mm| = " + num(std::abs(big_r - rc)));
    return;
  }
  if (!(g.iris_depth_mm < rc + d)) {
    problems.add("eye.iris_depth_mm = " + num(g.iris_depth_mm) +
                 ": the iris plane must lie in front of the rotation centre: less than " +
                 num(rc + d) + " mm (cornea_centre_offset_mm + cornea_radius_mm)");
    return;
  }
  const double z_iris = g.iris_plane_z_mm();
  const double rho = g.iris_radius_mm;
  // The iris disc lies inside a sphere exactly when its rim does (the disc is centred on the
  // axis through both sphere centres).
  const double max_in_cornea2 = rc * rc - (z_iris - d) * (z_iris - d);
  const double max_in_cornea = max_in_cornea2 > 0.0 ? std::sqrt(max_in_cornea2) : 0.0;
  const double max_in_eyeball2 = big_r * big_r - z_iris * z_iris;
  const double max_in_eyeball = max_in_eyeball2 > 0.0 ? std::sqrt(max_in_eyeball2) : 0.0;
  const double limbus = g.limbus_radius_mm();
  if (!(rho < max_in_cornea)) {
    problems.add("eye.iris_radius_mm = " + num(rho) +
                 ": the iris must lie under the cornea: at eye.iris_depth_mm = " +
                 num(g.iris_depth_mm) + " it must be less than " + num(max_in_cornea) + " mm");
  } else if (!(max_in_eyeball2 > 0.0)) {
    problems.add("eye.iris_depth_mm = " + num(g.iris_depth_mm) + ": puts the iris plane " +
                 num(z_iris) + " mm in front of the rotation centre, outside the eyeball "
                 "(eye.eyeball_radius_mm = " + num(big_r) + ")");
  } else if (!(rho < max_in_eyeball)) {
    problems.add("eye.iris_radius_mm = " + num(rho) +
                 ": the iris must lie inside the eyeball: at eye.iris_depth_mm = " +
                 num(g.iris_depth_mm) + " it must be less than " + num(max_in_eyeball) + " mm");
  } else if (!(rho <= limbus)) {
    problems.add("eye.iris_radius_mm = " + num(rho) + ": must be at most the limbus radius " +
                 num(limbus) +
                 " mm (from eyeball_radius_mm, cornea_radius_mm, cornea_centre_offset_mm)");
  }
}

// ---- camera -------------------------------------------------------------------------------
void parse_camera(ObjectReader r, const Vec3& eye_position, SceneDescription& scene) {
  model::CameraParameters& cam = scene.camera;
  cam.position_mm = r.vec3("position_mm", Vec3(0.0, 0.0, 50.0));
  const auto look_at = r.optional_vec3("look_at_mm");
  const auto up = r.optional_vec3("up");
  const Json* rotation = r.get("rotation_world_from_camera");

  // Resolution and intrinsics.
  int width = 640, height = 480;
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
  const auto focal = r.optional_number("focal_length_mm", {0.0, 1e4, true});
  const auto pitch = r.optional_number("pixel_pitch_um", {0.0, 1e3, true});
  const auto sensor = r.optional_numbers("sensor_size_mm", 2, {0.0, 1e3, true});
  const auto fx = r.optional_number("fx_px", {0.0, 1e7, true});
  const auto fy = r.optional_number("fy_px", {0.0, 1e7, true});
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
    const double f_mm = focal.value_or(4.0);
    cam.focal_length_mm = f_mm;
    if (sensor) {
      in.fx_px = f_mm * width / (*sensor)[0];
      in.fy_px = f_mm * height / (*sensor)[1];
    } else {
      const double pitch_mm = pitch.value_or(3.0) * 1e-3;
      in.fx_px = in.fy_px = f_mm / pitch_mm;
    }
  }
  // However they were derived, the focal lengths must be usable numbers.
  for (const auto& [name, value] : {std::pair{"fx_px", in.fx_px}, std::pair{"fy_px", in.fy_px}}) {
    if (!(value > 0.0 && value <= 1e7)) {
      r.problems().add(r.path_of(name) + " = " + num(value) +
                       " (derived from focal_length_mm and pixel_pitch_um or sensor_size_mm): must be in "
                       "(0, 1e7] px");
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
  const auto focus = r.optional_number("focus_distance_mm", {0.0, 1e7, true});
  scene.focus_distance_auto = !focus.has_value();
  cam.focus_distance_mm = focus.value_or(0.0);

  // Pose.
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
    const Vec3 up_dir = up.value_or(Vec3::UnitY());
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
  r.finish();
}

// ---- LEDs ---------------------------------------------------------------------------------
model::LedParameters parse_led(ObjectReader r, const model::CameraParameters& camera,
                               const Vec3& eye_position) {
  model::LedParameters led;
  // Default: 10 mm beside the lens, to the image's right (camera +x): a near-axis LED.
  led.position_mm = r.vec3("position_mm", camera.position_mm +
                                              10.0 * camera.rotation_world_from_camera.col(0));
  const auto direction = r.optional_vec3("aim_direction");
  const auto target = r.optional_vec3("aim_target_mm");
  led.viewing_angle_deg = r.number("viewing_angle_deg", 45.0, {0.5, 179.0});
  led.radius_mm = r.number("radius_mm", 1.0, {0.0, 50.0, true});
  led.radiant_intensity_mw_sr = r.number("radiant_intensity_mw_sr", 5.0, {0.0, 1e6});
  led.wavelength_nm = r.number("wavelength_nm", 850.0, {700.0, 1100.0});
  if (direction && target) {
    r.problems().add(r.path_of("aim_direction") +
                     ": give either aim_direction or aim_target_mm, not both");
  }
  Vec3 aim = direction ? *direction : target.value_or(eye_position) - led.position_mm;
  // Scale by the largest component first, so that tiny non-zero directions do not underflow.
  if (direction && aim.cwiseAbs().maxCoeff() > 0.0) aim /= aim.cwiseAbs().maxCoeff();
  // A direction only has to be non-zero; a target has to be away from the LED.
  if (direction ? !(aim.norm() > 0.0) : !(aim.norm() > 1e-9)) {
    r.problems().add((direction ? r.path_of("aim_direction") : r.path_of("aim_target_mm")) +
                     " = " + show_vec3(direction ? *direction : target.value_or(eye_position)) +
                     ": the aim must be a non-zero direction (a target away from the LED)");
    aim = Vec3::UnitZ();
  }
  led.aim_direction = aim.normalized();
  r.finish();
  return led;
}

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

void parse_eyelash_row(ObjectReader r, model::EyelashRow& row, double max_length_mm) {
  row.count = r.integer("count", row.count, 0, 400);
  row.length_mm = r.number("length_mm", row.length_mm, {0.5, max_length_mm});
  row.curl_deg = r.number("curl_deg", row.curl_deg, {-90.0, 180.0});
  row.root_angle_deg = r.number("root_angle_deg", row.root_angle_deg, {-60.0, 80.0});
  row.root_radius_mm = r.number("root_radius_mm", row.root_radius_mm, {0.005, 0.2});
  r.finish();
}

model::EyelashParameters parse_eyelashes(ObjectReader r) {
  model::EyelashParameters p;
  parse_eyelash_row(r.object("upper"), p.upper, 20.0);
  parse_eyelash_row(r.object("lower"), p.lower, 20.0);
  p.length_spread = r.number("length_spread", p.length_spread, {0.0, 0.5});
  p.tip_fraction = r.number("tip_fraction", p.tip_fraction, {0.05, 1.0});
  p.thickness_spread = r.number("thickness_spread", p.thickness_spread, {0.0, 0.5});
  p.curl_spread = r.number("curl_spread", p.curl_spread, {0.0, 1.0});
  p.angle_spread_deg = r.number("angle_spread_deg", p.angle_spread_deg, {0.0, 30.0});
  p.fan_deg = r.number("fan_deg", p.fan_deg, {0.0, 60.0});
  p.segments = r.integer("segments", p.segments, 1, 32);
  r.finish();
  return p;
}

model::EyelidParameters parse_eyelids(ObjectReader r, const model::EyeParameters& eye, SceneDescription& scene) {
  model::EyelidParameters p;
  scene.eyelashes = parse_eyelashes(r.object("eyelashes"));
  p.gap_mm = r.number("gap_mm", p.gap_mm, {0.0, 3.0, true});
  const double shell = eye.geometry.eyeball_radius_mm + p.gap_mm;
  p.fissure_width_mm = r.number("fissure_width_mm", p.fissure_width_mm, {0.0, 2.0 * shell, true, true});
  p.canthal_tilt_deg = r.number("canthal_tilt_deg", p.canthal_tilt_deg, {-20.0, 20.0});
  p.upper_height_mm = r.number("upper_height_mm", p.upper_height_mm, {0.0, 12.0});
  p.lower_height_mm = r.number("lower_height_mm", p.lower_height_mm, {0.0, 12.0});
  p.closure_depth_mm = r.number("closure_depth_mm", p.closure_depth_mm, {-6.0, 6.0});
  const bool per_lid = r.has("upper_openness") || r.has("lower_openness");
  p.upper_openness = r.number("upper_openness", p.upper_openness, {0.0, 1.0});
  p.lower_openness = r.number("lower_openness", p.lower_openness, {0.0, 1.0});
  if (const auto closedness = r.optional_number("closedness", {0.0, 1.0})) {
    if (per_lid) {
      r.problems().add(r.path_of("closedness") + ": give either closedness or upper_openness/lower_openness, not both");
    }
    p.upper_openness = p.lower_openness = 1.0 - *closedness;
  }
  p.upper_gaze_gain = r.number("upper_gaze_gain", p.upper_gaze_gain, {0.0, 1.5});
  p.lower_gaze_gain = r.number("lower_gaze_gain", p.lower_gaze_gain, {0.0, 1.5});
  p.thickness_mm = r.number("thickness_mm", p.thickness_mm, {0.0, 5.0, true});
  p.extent_deg = r.number("extent_deg", p.extent_deg, {30.0, 89.0});
  r.finish();
  return p;
}

sensor::SensorParameters parse_sensor(ObjectReader r, const model::CameraParameters& camera) {
  const auto names = sensor::sensor_preset_names();
  const std::string preset = r.choice("preset", names.front(), names);
  sensor::SensorParameters p = sensor::sensor_preset(preset).value_or(sensor::SensorParameters{});
  p.exposure_ms = r.number("exposure_ms", p.exposure_ms, {0.0, 1e5, true});
  p.adc_bits = r.integer("adc_bits", p.adc_bits, 8, 16);  // first: auto-exposure's default target is a quarter of its range
  if (r.has("auto_exposure")) {
    ObjectReader a = r.object("auto_exposure");
    p.auto_exposure_target_dn = a.number("target_dn", 0.25 * ((1 << p.adc_bits) - 1), {0.0, 65535.0, true});
    p.auto_exposure_min_ms = a.number("min_ms", p.auto_exposure_min_ms, {0.0, 1e5, true});
    p.auto_exposure_max_ms = a.number("max_ms", p.auto_exposure_max_ms, {0.0, 1e5, true});
    if (!(p.auto_exposure_min_ms < p.auto_exposure_max_ms))
      a.problems().add(a.path_of("min_ms") + " = " + show_number(p.auto_exposure_min_ms) + ": must be below max_ms (" +
                       show_number(p.auto_exposure_max_ms) + ")");
    a.finish();
  }
  p.wavelength_nm = r.number("wavelength_nm", p.wavelength_nm, {380.0, 1100.0});
  p.quantum_efficiency = r.number("quantum_efficiency", p.quantum_efficiency, {0.0, 1.0, true});
  p.lens_transmittance = r.number("lens_transmittance", p.lens_transmittance, {0.0, 1.0, true});
  p.pixel_pitch_um = r.number("pixel_pitch_um", p.pixel_pitch_um, {0.0, 100.0});
  p.dark_current_e_per_s = r.number("dark_current_e_per_s", p.dark_current_e_per_s, {0.0, 1e7});
  p.read_noise_e = r.number("read_noise_e", p.read_noise_e, {0.0, 1e4});
  p.dsnu_e = r.number("dsnu_e", p.dsnu_e, {0.0, 1e4});
  p.prnu = r.number("prnu", p.prnu, {0.0, 0.5});
  p.row_noise_e = r.number("row_noise_e", p.row_noise_e, {0.0, 1e4});
  p.full_well_e = r.number("full_well_e", p.full_well_e, {1.0, 1e8});
  p.gain_dn_per_e = r.number("gain_dn_per_e", p.gain_dn_per_e, {0.0, 1e3, true});
  p.black_level_dn = r.number("black_level_dn", p.black_level_dn, {0.0, static_cast<double>((1 << p.adc_bits) - 2)});
  p.vignetting = r.boolean("vignetting", p.vignetting);
  p.camera_seed = static_cast<std::uint64_t>(r.integer("camera_seed", static_cast<int>(p.camera_seed), 0, 2147483647));
  p.noise_seed = static_cast<std::uint64_t>(r.integer("noise_seed", static_cast<int>(p.noise_seed), 0, 2147483647));
  // What the chain needs of the camera: a lens that collects light, and the pixel's size.
  if (!(camera.f_number > 0.0))
    r.problems().add("camera.f_number = " + show_number(camera.f_number) +
                     ": the sensor needs the lens's f-number (a pinhole collects no light); set camera.f_number "
                     "(render.depth_of_field = false keeps the image sharp)");
  if (p.pixel_pitch_um == 0.0 && !(camera.focal_length_mm > 0.0))
    r.problems().add(r.path_of("pixel_pitch_um") + " = 0: the camera's pixel pitch is unknown (intrinsics in pixels); "
                     "give sensor.pixel_pitch_um in (0, 100]");
  r.finish();
  return p;
}

MotionDescription parse_motion(ObjectReader r, const std::optional<sensor::SensorParameters>& sensor) {
  MotionDescription m;
  // One exposure time: the sensor's when there is a sensor, else the motion's own.
  if (sensor) {
    if (r.has("exposure_ms"))
      r.problems().add(r.path_of("exposure_ms") + " = " + show(*r.get("exposure_ms")) +
                       ": with a sensor the exposure is sensor.exposure_ms; leave it out here");
    m.exposure_ms = sensor->exposure_ms;
    if (sensor->auto_exposure_target_dn)
      r.problems().add("sensor.auto_exposure: with motion the exposure decides the blur, so it cannot be chosen after "
                       "rendering; give sensor.exposure_ms instead");
  } else if (!r.has("exposure_ms")) {
    r.problems().add(r.path_of("exposure_ms") + ": required without a sensor (a number in (0, 10000] ms)");
  } else {
    m.exposure_ms = r.number("exposure_ms", 0.0, {0.0, 1e4, true});
  }
  m.face_keys = r.integer("face_keys", m.face_keys, 0, 64, "an integer, 0 (automatic) or in [2, 64]");
  if (m.face_keys == 1) r.problems().add(r.path_of("face_keys") + " = 1: must be 0 (automatic) or in [2, 64]");
  if (r.has("rolling_shutter")) {
    ObjectReader rs = r.object("rolling_shutter");
    m.row_time_us = rs.number("row_time_us", 0.0, {0.0, 1e4, true});
    if (!rs.has("row_time_us")) rs.problems().add(rs.path_of("row_time_us") + ": required (a number in (0, 10000] us)");
    rs.finish();
  }
  {
    ObjectReader e = r.object("eye");
    m.eye.horizontal_deg_s = e.number("horizontal_deg_s", 0.0, {-2000.0, 2000.0});
    m.eye.vertical_deg_s = e.number("vertical_deg_s", 0.0, {-2000.0, 2000.0});
    if (e.has("saccade")) {
      ObjectReader sc = e.object("saccade");
      model::SaccadeParameters p;
      p.amplitude_deg = sc.number("amplitude_deg", p.amplitude_deg, {0.0, 90.0, true});
      p.direction_deg = sc.number("direction_deg", p.direction_deg, {-360.0, 360.0});
      p.onset_ms = sc.number("onset_ms", p.onset_ms, {-1e4, 1e4});
      // Absent: the main sequence's duration.
      if (sc.has("duration_ms")) p.duration_ms = sc.number("duration_ms", 0.0, {0.0, 1000.0, true});
      sc.finish();
      m.eye.saccade = p;
    }
    e.finish();
  }
  {
    ObjectReader h = r.object("head");
    const Range rate{-1e4, 1e4};
    if (const auto v = h.optional_numbers("velocity_mm_s", 3, rate)) m.head.velocity_mm_s = Vec3((*v)[0], (*v)[1], (*v)[2]);
    if (const auto w = h.optional_numbers("angular_velocity_deg_s", 3, {-1000.0, 1000.0}))
      m.head.angular_velocity_deg_s = Vec3((*w)[0], (*w)[1], (*w)[2]);
    h.finish();
  }
  r.finish();
  return m;
}

model::HeadShapeParameters parse_head_shape(ObjectReader r) {
  model::HeadShapeParameters p;
  p.breadth_mm = r.number("breadth_mm", p.breadth_mm, {120.0, 180.0});
  p.length_mm = r.number("length_mm", p.length_mm, {160.0, 230.0});
  p.vertex_mm = r.number("vertex_mm", p.vertex_mm, {90.0, 140.0});
  p.chin_mm = r.number("chin_mm", p.chin_mm, {95.0, 145.0});
  p.nose_tip_mm = r.number("nose_tip_mm", p.nose_tip_mm, {30.0, 60.0});
  p.nose_length_mm = r.number("nose_length_mm", p.nose_length_mm, {35.0, 60.0});
  p.alar_width_mm = r.number("alar_width_mm", p.alar_width_mm, {25.0, 45.0});
  p.mouth_width_mm = r.number("mouth_width_mm", p.mouth_width_mm, {35.0, 65.0});
  p.neck_radius_mm = r.number("neck_radius_mm", p.neck_radius_mm, {40.0, 70.0});
  p.resolution_mm = r.number("resolution_mm", p.resolution_mm, {1.0, 5.0});
  r.finish();
  return p;
}

model::PeriocularParameters parse_face(ObjectReader r, std::optional<model::HeadShapeParameters>& head_shape) {
  model::PeriocularParameters p;
  if (r.has("head")) head_shape = parse_head_shape(r.object("head"));
  p.base_depth_mm = r.number("base_depth_mm", p.base_depth_mm, {0.0, 20.0});
  p.brow_height_mm = r.number("brow_height_mm", p.brow_height_mm, {8.0, 30.0});
  p.brow_prominence_mm = r.number("brow_prominence_mm", p.brow_prominence_mm, {-5.0, 15.0});
  p.midline_mm = r.number("midline_mm", p.midline_mm, {20.0, 45.0});
  p.nose_bridge_mm = r.number("nose_bridge_mm", p.nose_bridge_mm, {0.0, 30.0});
  p.cheek_prominence_mm = r.number("cheek_prominence_mm", p.cheek_prominence_mm, {-5.0, 10.0});
  p.temple_recess_mm = r.number("temple_recess_mm", p.temple_recess_mm, {0.0, 30.0});
  p.junction_up_mm = r.number("junction_up_mm", p.junction_up_mm, {3.0, 14.0});
  p.junction_down_mm = r.number("junction_down_mm", p.junction_down_mm, {3.0, 14.0});
  p.junction_nasal_mm = r.number("junction_nasal_mm", p.junction_nasal_mm, {3.0, 14.0});
  p.junction_temporal_mm = r.number("junction_temporal_mm", p.junction_temporal_mm, {3.0, 14.0});
  p.half_width_mm = r.number("half_width_mm", p.half_width_mm, {15.0, 200.0});
  p.resolution_mm = r.number("resolution_mm", p.resolution_mm, {0.1, 5.0});
  p.caruncle = r.boolean("caruncle", p.caruncle);
  r.finish();
  return p;
}

/// The scene files' rotation from angles (x, y, z) in degrees: R = Rz Ry Rx (about the
/// fixed axes, x first).
core::Mat3 rotation_zyx_deg(const Vec3& angles_deg) {
  return core::rotation_z(core::deg_to_rad(angles_deg.z())) * core::rotation_y(core::deg_to_rad(angles_deg.y())) *
         core::rotation_x(core::deg_to_rad(angles_deg.x()));
}

std::optional<HeadMeshDescription> parse_head_mesh(ObjectReader r, const std::filesystem::path& base_directory) {
  HeadMeshDescription h;
  const auto file = r.optional_string("file");
  h.unit_mm = r.number("unit_mm", h.unit_mm, {0.0, 1e6, true});
  h.eye_centre = r.vec3("eye_centre", h.eye_centre);
  const auto angles = r.optional_numbers("rotation_deg", 3, {-360.0, 360.0});
  if (angles) h.rotation_world_from_mesh = rotation_zyx_deg({(*angles)[0], (*angles)[1], (*angles)[2]});
  bool ok = true;
  if (!file) {
    r.problems().add(r.path_of("file") + ": required (an OBJ, PLY, glTF or other mesh file, relative to the scene file)");
    ok = false;
  } else {
    h.file = std::filesystem::path(*file).is_absolute() ? std::filesystem::path(*file) : base_directory / *file;
    try {
      h.mesh = io::read_mesh_file(h.file);
    } catch (const std::exception& e) {
      r.problems().add(r.path_of("file") + " = \"" + *file + "\": cannot be read as a mesh: " + e.what());
      ok = false;
    }
  }
  r.finish();
  if (!ok) return std::nullopt;
  return h;
}

void parse_render(ObjectReader r, const std::filesystem::path& base_directory, SceneDescription& scene) {
  render::RenderSettings& rs = scene.render;
  rs.samples_per_pixel = r.integer("samples_per_pixel", rs.samples_per_pixel, 1, 1 << 20);
  rs.shading_samples_per_pixel =
      r.integer("shading_samples_per_pixel", rs.shading_samples_per_pixel, 0, 1 << 20);
  rs.seed = static_cast<std::uint64_t>(r.integer("seed", 0, 0, 2147483647));
  rs.image_index = static_cast<std::uint64_t>(r.integer("image_index", 0, 0, 2147483647));
  rs.max_bounces = r.integer("max_bounces", rs.max_bounces, 0, 64);
  rs.depth_of_field = r.boolean("depth_of_field", rs.depth_of_field);
  rs.background_radiance = r.number("background_radiance", rs.background_radiance, {0.0, 1e6});
  rs.coverage_samples_per_axis = r.integer("coverage_samples_per_axis", rs.coverage_samples_per_axis, 1, 64);
  scene.white_radiance = r.optional_number("white_radiance", {0.0, 1e9, true});

  ObjectReader m = r.object("materials");
  render::MaterialParameters& mp = scene.materials;
  mp.tear_film_index = m.number("tear_film_index", mp.tear_film_index, {1.0, 3.0});
  mp.sclera_albedo = m.number("sclera_albedo", mp.sclera_albedo, {0.0, 1.0});
  mp.iris_albedo = m.number("iris_albedo", mp.iris_albedo, {0.0, 1.0});
  mp.pupil_albedo = m.number("pupil_albedo", mp.pupil_albedo, {0.0, 1.0});
  mp.skin_albedo = m.number("skin_albedo", mp.skin_albedo, {0.0, 1.0});
  mp.eyelash_albedo = m.number("eyelash_albedo", mp.eyelash_albedo, {0.0, 1.0});
  {
    ObjectReader sd = m.object("skin_detail");
    auto& d = mp.skin_detail;
    d.pore_depth_mm = sd.number("pore_depth_mm", d.pore_depth_mm, {0.0, 0.1});
    d.pore_size_mm = sd.number("pore_size_mm", d.pore_size_mm, {0.01, 10.0});
    d.line_depth_mm = sd.number("line_depth_mm", d.line_depth_mm, {0.0, 0.1});
    d.line_spacing_mm = sd.number("line_spacing_mm", d.line_spacing_mm, {0.05, 20.0});
    d.seed = static_cast<std::uint64_t>(sd.integer("seed", static_cast<int>(d.seed), 0, 2147483647));
    sd.finish();
  }
  mp.iris_texture = m.choice("iris_texture", mp.iris_texture, {"light", "dark", "image"});
  mp.iris_texture_seed = static_cast<std::uint64_t>(m.integer("iris_texture_seed", 1, 0, 2147483647));
  const auto image = m.optional_string("iris_image");
  if (mp.iris_texture == "image" && !image) {
    m.problems().add(m.path_of("iris_image") + ": required when iris_texture is \"image\"");
  } else if (image && mp.iris_texture != "image") {
    m.problems().add(m.path_of("iris_image") + " = \"" + *image +
                     "\": only allowed with iris_texture = \"image\"");
  } else if (image) {
    const std::filesystem::path file = std::filesystem::path(*image).is_absolute()
                                           ? std::filesystem::path(*image)
                                           : base_directory / *image;
    try {
      const io::GrayImage png = io::read_png_gray(file);
      const double full = (1 << png.bits) - 1;
      mp.iris_image_width = png.width;
      mp.iris_image_height = png.height;
      mp.iris_image.clear();
      double sum = 0.0;
      for (const auto v : png.pixels) {
        mp.iris_image.push_back(static_cast<float>(v / full));
        sum += v;
      }
      if (!(sum > 0.0))
        m.problems().add(m.path_of("iris_image") + " = \"" + *image + "\": the image is black");
    } catch (const std::exception& e) {
      m.problems().add(m.path_of("iris_image") + " = \"" + *image + "\": cannot be read: " + e.what());
    }
  }
  m.finish();
  r.finish();
}

}  // namespace

SceneDescription parse_scene(const Json& document, const std::filesystem::path& base_directory) {
  Problems problems;
  SceneDescription scene;
  ObjectReader root(&document, "", problems);
  if (const auto schema = root.optional_string("schema"); schema && *schema != scene_schema) {
    problems.add("schema = \"" + *schema + "\": must be \"" + scene_schema + "\"");
  }
  scene.eye = parse_eye(root.object("eye"), scene.eye_preset);
  if (root.has("head")) {
    // The head's pose places and turns the eye: position = head + R offset.
    ObjectReader h = root.object("head");
    HeadPose pose;
    pose.position_mm = h.vec3("position_mm", pose.position_mm);
    if (const auto angles = h.optional_numbers("rotation_deg", 3, {-360.0, 360.0})) {
      pose.rotation_deg = Vec3((*angles)[0], (*angles)[1], (*angles)[2]);
      pose.rotation_world_from_head = rotation_zyx_deg(pose.rotation_deg);
    }
    // The right eye sits on the subject's right (-x of the head), the left eye on +x.
    const double side = scene.eye.side == model::EyeSide::right ? -1.0 : 1.0;
    pose.eye_offset_mm = h.vec3("eye_offset_mm", Vec3(side * 31.0, 0.0, 0.0));
    pose.both_eyes = h.choice("eyes", "one", {"one", "both"}) == "both";
    h.finish();
    const Json* eye_json = document.is_object() && document.contains("eye") ? &document["eye"] : nullptr;
    if (eye_json && eye_json->is_object() && eye_json->contains("position_mm"))
      problems.add("eye.position_mm: with a head section the head places the eye; give head.position_mm and "
                   "head.eye_offset_mm instead");
    scene.eye.position_mm = pose.position_mm + pose.rotation_world_from_head * pose.eye_offset_mm;
    scene.eye.rotation_world_from_head = pose.rotation_world_from_head;
    scene.head = pose;
    if (pose.both_eyes) {
      // The other eye: mirrored across the head's midline (x = 0 of the head frame).
      model::EyeParameters other = scene.eye;
      other.side = scene.eye.side == model::EyeSide::right ? model::EyeSide::left : model::EyeSide::right;
      const Vec3 mirrored(-pose.eye_offset_mm.x(), pose.eye_offset_mm.y(), pose.eye_offset_mm.z());
      other.position_mm = pose.position_mm + pose.rotation_world_from_head * mirrored;
      scene.second_eye = other;
    }
  }
  parse_camera(root.object("camera"), scene.eye.position_mm, scene);
  const auto leds = root.array("leds");
  for (std::size_t i = 0; i < leds.size(); ++i) {
    scene.leds.push_back(parse_led(ObjectReader(leds[i], "leds[" + std::to_string(i) + "]", problems),
                                   scene.camera, scene.eye.position_mm));
  }
  ObjectReader truth = root.object("truth");
  scene.truth.pupil_contour_points = truth.integer("pupil_contour_points", 64, 8, 100000);
  // The iris and limbus contours can be switched off with 0 (for speed).
  const std::string off_or_range = "an integer, 0 (off) or in [8, 100000]";
  scene.truth.iris_contour_points = truth.integer("iris_contour_points", 64, 0, 100000, off_or_range);
  scene.truth.limbus_contour_points =
      truth.integer("limbus_contour_points", 64, 0, 100000, off_or_range);
  for (const auto& [key, value] : {std::pair{"iris_contour_points", scene.truth.iris_contour_points},
                                   std::pair{"limbus_contour_points", scene.truth.limbus_contour_points}}) {
    if (value > 0 && value < 8)
      problems.add(truth.path_of(key) + " = " + std::to_string(value) + ": must be " + off_or_range);
  }
  scene.truth.eyelid_margin_points = truth.integer("eyelid_margin_points", 64, 2, 100000);
  scene.truth.pupil_area_tolerance = truth.number("pupil_area_tolerance", scene.truth.pupil_area_tolerance, {1e-6, 0.1});
  scene.truth.pupil_area_rings = truth.integer("pupil_area_rings", 48, 0, 4096, "an integer, 0 (off) or in [1, 4096]");
  scene.truth.pupil_area_sectors = truth.integer("pupil_area_sectors", 256, 3, 65536);
  if (static_cast<long long>(scene.truth.pupil_area_rings) * scene.truth.pupil_area_sectors > 1000000)
    problems.add(truth.path_of("pupil_area_rings") + " x pupil_area_sectors = " +
                 std::to_string(static_cast<long long>(scene.truth.pupil_area_rings) * scene.truth.pupil_area_sectors) +
                 ": must be at most 1000000 cells");
  truth.finish();
  parse_render(root.object("render"), base_directory, scene);
  if (root.has("sensor")) scene.sensor = parse_sensor(root.object("sensor"), scene.camera);
  if (root.has("motion")) scene.motion = parse_motion(root.object("motion"), scene.sensor);
  if (root.has("eyelids")) scene.eyelids = parse_eyelids(root.object("eyelids"), scene.eye, scene);
  if (root.has("face")) {
    scene.face = parse_face(root.object("face"), scene.head_shape);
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
  if (root.has("head_mesh")) {
    scene.head_mesh = parse_head_mesh(root.object("head_mesh"), base_directory);
    if (root.has("face")) problems.add("head_mesh: give either face (the procedural skin) or head_mesh, not both");
  }
  root.finish();

  if (problems.empty()) {
    check_eye(scene.eye, problems);
    check_outside_eye("camera.position_mm", scene.camera.position_mm, scene.eye, problems);
    for (std::size_t i = 0; i < scene.leds.size(); ++i) {
      // The LED's emitting sphere must not touch the eye.
      check_outside_eye("leds[" + std::to_string(i) + "].position_mm", scene.leds[i].position_mm,
                        scene.eye, problems, scene.leds[i].radius_mm);
    }
    if (scene.eye.gaze.kind == model::GazeParameters::Kind::target) {
      check_outside_eye("eye.gaze.target_mm", scene.eye.gaze.target_mm, scene.eye, problems, 10.0);
    }
    if (scene.second_eye) {
      // The second eye: the camera, the LEDs and the target outside it too; the eyes apart,
      // each on its own side of the head.
      const auto& other = *scene.second_eye;
      check_outside_eye("camera.position_mm", scene.camera.position_mm, other, problems);
      for (std::size_t i = 0; i < scene.leds.size(); ++i)
        check_outside_eye("leds[" + std::to_string(i) + "].position_mm", scene.leds[i].position_mm, other, problems,
                          scene.leds[i].radius_mm);
      if (scene.eye.gaze.kind == model::GazeParameters::Kind::target)
        check_outside_eye("eye.gaze.target_mm", scene.eye.gaze.target_mm, other, problems, 10.0);
      const double x = scene.head->eye_offset_mm.x();
      const double side = scene.eye.side == model::EyeSide::right ? -1.0 : 1.0;
      const double reach = std::max(scene.eye.geometry.apex_z_mm(), scene.eye.geometry.eyeball_radius_mm) +
                           (scene.eyelids ? scene.eyelids->gap_mm + scene.eyelids->thickness_mm : 0.0);
      if (!(side * x > reach))
        problems.add("head.eye_offset_mm = " + show_vec3(scene.head->eye_offset_mm) + ": with two eyes the " +
                     (side < 0 ? std::string("right eye's x must be below -") : std::string("left eye's x must exceed ")) +
                     num(reach) + " mm (each eye on its own side, the eyes apart)");
      // Each eye's skin ends at the midline, half way between the eyes.
      if (scene.face) scene.face->midline_mm = std::abs(x);
    }
    // C4: the camera outside every LED's sphere; C5: no two LED spheres overlap.
    for (std::size_t i = 0; i < scene.leds.size(); ++i) {
      const auto& led = scene.leds[i];
      const std::string name = "leds[" + std::to_string(i) + "]";
      const double to_camera = (led.position_mm - scene.camera.position_mm).norm();
      if (!(to_camera > led.radius_mm)) {
        problems.add(name + ".position_mm = " + show_vec3(led.position_mm) + ": the camera (" +
                     show_vec3(scene.camera.position_mm) + ") lies inside this LED's sphere of radius " +
                     num(led.radius_mm) + " mm");
      }
      for (std::size_t j = 0; j < i; ++j) {
        const auto& other = scene.leds[j];
        const double gap = (led.position_mm - other.position_mm).norm();
        if (!(gap > led.radius_mm + other.radius_mm)) {
          problems.add(name + ".position_mm = " + show_vec3(led.position_mm) + ": its sphere overlaps that of leds[" +
                       std::to_string(j) + "] (centres " + num(gap) + " mm apart, radii " + num(led.radius_mm) +
                       " + " + num(other.radius_mm) + " mm)");
        }
      }
    }
  }
  problems.throw_if_any();
  return scene;
}

Json read_json_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw core::ValidationError({path.string() + ": cannot open the file"});
  Json document;
  // Refuse repeated keys (JSON leaves them undefined; nlohmann keeps the last silently) and
  // absurd nesting (no scene needs more than a few levels).
  std::vector<std::set<std::string>> keys_by_level;
  std::string duplicate;
  constexpr int max_depth = 32;
  const Json::parser_callback_t check = [&](int depth, Json::parse_event_t event, Json& parsed) {
    if (depth > max_depth)
      throw core::ValidationError({path.string() + ": nested more than " +
                                   std::to_string(max_depth) + " levels deep"});
    if (event == Json::parse_event_t::object_start) keys_by_level.emplace_back();
    if (event == Json::parse_event_t::object_end && !keys_by_level.empty()) keys_by_level.pop_back();
    if (event == Json::parse_event_t::key && !keys_by_level.empty()) {
      const auto key = parsed.get<std::string>();
      if (!keys_by_level.back().insert(key).second)
        throw core::ValidationError({path.string() + ": the key \"" + key +
                                     "\" appears twice in one object"});
    }
    return true;
  };
  try {
    document = Json::parse(in, check);
  } catch (const Json::exception& e) {
    // parse_error, and out_of_range for numbers beyond double's range (1e400).
    throw core::ValidationError({path.string() + ": not valid JSON: " + e.what()});
  }
  return document;
}

void set_json_path(Json& document, const std::string& dotted_path, const Json& value, const std::string& origin) {
  if (!document.is_object()) throw core::ValidationError({origin + ": the scene is not a JSON object"});
  Json* node = &document;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted_path.find('.', start);
    const std::string key = dotted_path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) throw core::ValidationError({origin + ": \"" + dotted_path + "\" has an empty key"});
    Json* next = nullptr;
    if (node->is_array()) {
      // An element of an array by its index.
      if (key.find_first_not_of("0123456789") != std::string::npos || key.size() > 9)
        throw core::ValidationError({origin + ": \"" + key + "\" must be an index into the array at \"" +
                                     dotted_path.substr(0, start > 0 ? start - 1 : 0) + "\""});
      const std::size_t index = std::stoul(key);
      if (index >= node->size())
        throw core::ValidationError({origin + ": index " + key + " is beyond the array's " +
                                     std::to_string(node->size()) + " elements"});
      next = &(*node)[index];
    } else if (node->is_object() || node->is_null()) {
      next = &(*node)[key];  // creates the key (a misspelt one is refused by the scene's parser)
    } else {
      throw core::ValidationError({origin + ": \"" + dotted_path.substr(0, start > 0 ? start - 1 : 0) +
                                   "\" is not an object or array"});
    }
    if (dot == std::string::npos) {
      *next = value;
      return;
    }
    node = next;
    start = dot + 1;
  }
}

void apply_override(Json& document, const std::string& assignment) {
  const std::string origin = "--set " + assignment;
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw core::ValidationError({origin + ": expected key.path=value (a JSON value; a bare word is a string)"});
  const std::string path = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  Json value;
  try {
    value = Json::parse(text);
  } catch (const Json::exception&) {
    value = text;  // not JSON: a string
  }
  set_json_path(document, path, value, origin);
}

SceneDescription load_scene_file(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  Json document = read_json_file(path);
  for (const auto& o : overrides) apply_override(document, o);
  return parse_scene(document, path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path());
}

}  // namespace eyeray::scene
