// Serialisation of the ground truth to JSON (schema "eyeray.truth/1", docs/ground-truth.md).
#include "eyeray/exchange/truth_json.hpp"

#include <cmath>

namespace eyeray::exchange {
namespace {

using nlohmann::json;
using core::Vec2;
using core::Vec3;

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json vec(const Vec2& v) { return json::array({v.x(), v.y()}); }
const char* pupil_area_method_name(truth::PupilAreaMethod m) {
  switch (m) {
    case truth::PupilAreaMethod::none: return "none";
    case truth::PupilAreaMethod::contour: return "contour";
    case truth::PupilAreaMethod::cells: return "cells";
    case truth::PupilAreaMethod::grid: return "grid";
  }
  return "none";
}

json opt(const std::optional<Vec2>& v) { return v ? vec(*v) : json(nullptr); }
json mat(const core::Mat3& m) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) rows.push_back(json::array({m(i, 0), m(i, 1), m(i, 2)}));
  return rows;
}

json point_json(const truth::ProjectedPoint& p) {
  return {{"p_world_mm", vec(p.p_world)}, {"p_cam_mm", vec(p.p_cam)}, {"p_img_px", opt(p.p_img)}};
}

json axis_json(const truth::Axis& a) {
  return {{"origin_world_mm", vec(a.origin_world)},
          {"direction_world", vec(a.direction_world)},
          {"direction_cam", vec(a.direction_cam)},
          {"origin_img_px", opt(a.origin_img)},
          {"vanishing_point_img_px", opt(a.vanishing_point_img)}};
}

json contour_point_json(const truth::ContourPoint& p) {
  return {{"angle_deg", p.angle_deg},
          {"p_world_mm", vec(p.p_world)},
          {"p_surface_world_mm", vec(p.surface_world)},
          {"p_img_px", opt(p.p_img)},
          {"valid", p.valid},
          {"through_cornea", p.through_cornea},
          {"in_image", p.in_image},
          {"path_found", p.path_found},
          {"front_facing", p.front_facing},
          {"inside_limbus", p.inside_limbus},
          {"unoccluded", p.unoccluded},
          {"unoccluded_by_face", p.unoccluded_by_face},
          {"in_front_of_camera", p.in_front_of_camera}};
}

json fit_json(const std::optional<truth::EllipseFit>& fit) {
  if (!fit) return nullptr;
  json e = ellipse_to_json(fit->ellipse);
  const auto& q = fit->conic;
  e["conic"] = json::array({q.a, q.b, q.c, q.d, q.e, q.f});
  e["fit"] = {{"method", "direct least squares (Fitzgibbon 1999; Halir & Flusser 1998)"},
              {"point_count", fit->point_count},
              {"rms_distance_px", fit->rms_distance_px},
              {"max_distance_px", fit->max_distance_px}};
  return e;
}

json contour_json(const truth::Contour& c, double radius_mm) {
  json points = json::array();
  for (const auto& p : c.points) points.push_back(contour_point_json(p));
  return {{"radius_mm", radius_mm},
          {"valid_count", c.valid_count},
          {"ellipse", fit_json(c.ellipse)},
          {"contour", points}};
}

}  // namespace

json ellipse_to_json(const truth::Ellipse& e) {
  return {{"centre_px", vec(e.centre)},
          {"semi_axes_px", json::array({e.semi_major, e.semi_minor})},
          {"angle_deg", e.angle_deg},
          {"rotated_rect",
           {{"center", vec(e.centre)},
            {"size", json::array({2.0 * e.semi_major, 2.0 * e.semi_minor})},
            {"angle", e.angle_deg}}}};
}

json truth_to_json(const scene::Scene& scene, const std::string& eye_preset,
                   const truth::GroundTruth& t, const truth::GroundTruth* second) {
  const auto& cam = scene.camera.parameters();
  const auto& in = cam.intrinsics;
  const auto& eye = scene.eye;
  const auto& g = eye.geometry();
  json j;
  j["schema"] = truth_schema;
  j["generator"] = {{"name", "eyeray"}, {"version", EYERAY_VERSION}};
  j["units"] = {{"length", "mm"}, {"angle", "deg"}, {"image", "px"},
                {"pixel_origin", "centre of the top-left pixel is (0, 0), x right, y down"}};
  const double fold = scene.camera.distortion_fold_radius();
  j["camera"] = {
      {"position_mm", vec(cam.position_mm)},
      {"rotation_world_from_camera", mat(cam.rotation_world_from_camera)},
      {"resolution_px", json::array({in.width_px, in.height_px})},
      {"fx_px", in.fx_px}, {"fy_px", in.fy_px}, {"cx_px", in.cx_px}, {"cy_px", in.cy_px},
      {"camera_matrix", json::array({json::array({in.fx_px, 0.0, in.cx_px}),
                                     json::array({0.0, in.fy_px, in.cy_px}),
                                     json::array({0.0, 0.0, 1.0})})},
      {"distortion", json::array({in.distortion[0], in.distortion[1], in.distortion[2],
                                  in.distortion[3], in.distortion[4]})},
      {"distortion_order", "k1 k2 p1 p2 k3 (OpenCV)"},
      {"distortion_fold_radius", std::isfinite(fold) ? json(fold) : json(nullptr)},
      {"f_number", cam.f_number},
      {"focus_distance_mm", cam.focus_distance_mm}};
  j["eye"] = {
      {"preset", eye_preset},
      {"side", eye.parameters().side == model::EyeSide::right ? "right" : "left"},
      {"position_mm", vec(eye.eyeball_centre_world())},
      {"eyeball_radius_mm", g.eyeball_radius_mm},
      {"cornea_radius_mm", g.cornea_radius_mm},
      {"cornea_centre_offset_mm", g.cornea_centre_offset_mm},
      {"iris_depth_mm", g.iris_depth_mm},
      {"iris_radius_mm", g.iris_radius_mm},
      {"pupil_radius_mm", g.pupil_radius_mm},
      {"cornea_refractive_index", g.cornea_refractive_index},
      {"apex_z_eye_mm", g.apex_z_mm()},
      {"iris_plane_z_eye_mm", g.iris_plane_z_mm()},
      {"limbus_plane_z_eye_mm", g.limbus_plane_z_mm()},
      {"limbus_radius_mm", g.limbus_radius_mm()},
      {"kappa_horizontal_deg", eye.parameters().kappa_horizontal_deg},
      {"kappa_vertical_deg", eye.parameters().kappa_vertical_deg},
      {"horizontal_deg", eye.horizontal_deg()},
      {"vertical_deg", eye.vertical_deg()},
      {"torsion_deg", eye.torsion_deg()},
      {"rotation_world_from_eye", mat(eye.rotation_world_from_eye())},
      {"rotation_world_from_head", mat(eye.rotation_world_from_head())},
      {"visual_axis_eye", vec(eye.visual_axis_eye())}};
  json leds = json::array();
  for (const auto& led : scene.leds) {
    const auto& p = led.parameters();
    leds.push_back({{"position_mm", vec(p.position_mm)},
                    {"aim_direction", vec(p.aim_direction)},
                    {"viewing_angle_deg", p.viewing_angle_deg},
                    {"radius_mm", p.radius_mm},
                    {"radiant_intensity_mw_sr", p.radiant_intensity_mw_sr},
                    {"wavelength_nm", p.wavelength_nm},
                    {"profile_exponent", led.profile_exponent()}});
  }
  j["leds"] = leds;
  // The eyelids' state (null for a bare eye); contour points and glints they hide carry
  // unoccluded_by_face = false and are not valid / visible.
  if (scene.eyelids) {
    const auto& e = *scene.eyelids;
    j["eyelids"] = {{"upper_openness", e.upper_openness},
                    {"lower_openness", e.lower_openness},
                    {"fissure_width_mm", e.fissure_width_mm},
                    {"canthal_tilt_deg", e.canthal_tilt_deg},
                    {"eyelash_count", scene.first_eye_hairs}};
    if (t.eyelids) {
      const auto& lt = *t.eyelids;
      auto margin = [](const std::vector<truth::MarginPoint>& points) {
        json a = json::array();
        for (const auto& m : points)
          a.push_back({{"s", m.s},
                       {"valid", m.valid},
                       {"through_tear_meniscus", m.through_tear_meniscus},
                       {"p_img_px", m.valid ? vec(m.p_img) : json(nullptr)},
                       {"p_world_mm", m.valid ? vec(m.p_world) : json(nullptr)}});
        return a;
      };
      j["eyelids"]["fissure_height_mm"] = lt.fissure_height_mm;
      j["eyelids"]["upper_margin"] = margin(lt.upper_margin);
      j["eyelids"]["lower_margin"] = margin(lt.lower_margin);
      j["eyelids"]["nasal_canthus"] = point_json(lt.nasal_canthus);
      j["eyelids"]["temporal_canthus"] = point_json(lt.temporal_canthus);
    }
  } else {
    j["eyelids"] = nullptr;
  }
  j["points"] = {{"eyeball_centre", point_json(t.eyeball_centre)},
                 {"cornea_centre", point_json(t.cornea_centre)},
                 {"corneal_apex", point_json(t.corneal_apex)},
                 {"pupil_centre", point_json(t.pupil_centre)},
                 {"limbus_centre", point_json(t.limbus_centre)}};
  j["axes"] = {{"optical", axis_json(t.optical_axis)}, {"visual", axis_json(t.visual_axis)}};
  j["pupil"] = contour_json(t.pupil, g.pupil_radius_mm);
  j["pupil"]["centre_refracted"] = contour_point_json(t.pupil_centre_refracted);
  j["pupil"]["centre_refracted"].erase("angle_deg");
  j["pupil"]["area"] = {{"area_px2", t.pupil_area.area_px2},
                        {"visible_area_px2", t.pupil_area.visible_area_px2},
                        {"visible_fraction", t.pupil_area.visible_fraction},
                        {"visible_area_error_px2", t.pupil_area.visible_area_error_px2},
                        {"method", pupil_area_method_name(t.pupil_area.method)},
                        {"cells", t.pupil_area.cells}};
  j["iris"] = contour_json(t.iris, g.iris_radius_mm);
  j["limbus"] = contour_json(t.limbus, g.limbus_radius_mm());
  json glints = json::array();
  for (const auto& gl : t.glints) {
    glints.push_back({{"led", gl.led_index},
                      {"p_img_px", opt(gl.p_img)},
                      {"p_cornea_world_mm", vec(gl.surface_world)},
                      {"normal_world", vec(gl.normal_world)},
                      {"visible", gl.visible},
                      {"in_image", gl.in_image},
                      {"path_found", gl.path_found},
                      {"front_facing", gl.front_facing},
                      {"inside_limbus", gl.inside_limbus},
                      {"unoccluded", gl.unoccluded},
                      {"unoccluded_by_face", gl.unoccluded_by_face},
                      {"in_front_of_camera", gl.in_front_of_camera},
                      {"within_viewing_cone", gl.within_viewing_cone},
                      {"off_axis_angle_deg", gl.off_axis_angle_deg},
                      {"relative_intensity", gl.relative_intensity},
                      {"incidence_angle_deg", gl.incidence_angle_deg},
                      {"image_ellipse", gl.image_ellipse ? ellipse_to_json(*gl.image_ellipse)
                                                         : json(nullptr)}});
  }
  j["glints"] = glints;
  json spurious = json::array();
  for (const auto& r : t.spurious_reflections)
    spurious.push_back({{"led", r.led_index},
                        {"surface", r.surface},
                        {"p_img_px", opt(r.p_img)},
                        {"p_world_mm", vec(r.p_world)},
                        {"normal_world", vec(r.normal_world)},
                        {"phi_rad", r.phi_rad},
                        {"arc_v", r.arc_v},
                        {"visible", r.visible},
                        {"in_image", r.in_image},
                        {"path_found", r.path_found},
                        {"on_surface", r.on_surface},
                        {"front_facing", r.front_facing},
                        {"unoccluded", r.unoccluded},
                        {"unoccluded_by_face", r.unoccluded_by_face},
                        {"in_front_of_camera", r.in_front_of_camera},
                        {"relative_intensity", r.relative_intensity},
                        {"incidence_angle_deg", r.incidence_angle_deg}});
  j["spurious_reflections"] = spurious;
  j["second_eye"] = nullptr;
  if (second && scene.second_eye) {
    // The same sections, for the second eye.
    scene::Scene other = scene;
    other.eye = *scene.second_eye;
    other.second_eye.reset();
    other.first_eye_hairs = scene.face.hairs.size() - scene.first_eye_hairs;
    const json k = truth_to_json(other, eye_preset, *second);
    json part = json::object();
    for (const char* key : {"eye", "eyelids", "points", "axes", "pupil", "iris", "limbus", "glints", "spurious_reflections"}) part[key] = k[key];
    j["second_eye"] = part;
  }
  return j;
}

json motion_truth_to_json(const scene::MotionDescription& motion, const scene::MotionTruth& t, int face_keys) {
  auto ellipse_or_null = [](const std::optional<truth::EllipseFit>& fit) -> json {
    return fit ? ellipse_to_json(fit->ellipse) : json(nullptr);
  };
  json eyes = json::array();
  for (std::size_t k = 0; k < t.start.ellipse.size(); ++k) {
    json rows = json::array();
    for (const auto& r : t.rows)
      rows.push_back({{"y_px", r.y_px}, {"time_ms", r.t_ms}, {"pupil_ellipse", ellipse_or_null(r.ellipse[k])}});
    eyes.push_back({{"fick_deg", vec(t.fick_deg[k])},
                    {"angular_speed_deg_s", t.angular_speed_deg_s[k]},
                    {"pupil_ellipse_start", ellipse_or_null(t.start.ellipse[k])},
                    {"pupil_ellipse_end", ellipse_or_null(t.end.ellipse[k])},
                    {"mean_pupil_centre_px", t.mean_centre_px[k] ? vec(*t.mean_centre_px[k]) : json(nullptr)},
                    {"rows", rows}});
  }
  json saccade = nullptr;
  if (motion.eye.saccade) {
    const auto& s = *motion.eye.saccade;
    saccade = {{"amplitude_deg", s.amplitude_deg},
               {"direction_deg", s.direction_deg},
               {"onset_ms", s.onset_ms},
               {"duration_ms", s.resolved_duration_ms()},
               {"peak_velocity_deg_s", s.peak_velocity_deg_s()},
               {"profile", "minimum jerk (Flash & Hogan 1985)"}};
  }
  return {{"shutter", t.row_time_ms > 0.0 ? "rolling" : "global"},
          {"exposure_ms", t.exposure_ms},
          {"row_time_ms", t.row_time_ms},
          {"span_ms", t.span_ms},
          {"truth_time_ms", t.truth_time_ms},
          {"start_time_ms", t.start.t_ms},
          {"end_time_ms", t.end.t_ms},
          {"face_keys", face_keys},
          {"saccade", saccade},
          {"eye_rate_deg_s", json::array({motion.eye.horizontal_deg_s, motion.eye.vertical_deg_s})},
          {"head", {{"velocity_mm_s", vec(motion.head.velocity_mm_s)},
                    {"angular_velocity_deg_s", vec(motion.head.angular_velocity_deg_s)}}},
          {"eyes", eyes}};
}

}  // namespace eyeray::exchange
