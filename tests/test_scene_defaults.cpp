// The documented defaults against the parser's (docs/scene-format.md, and the sections documented
// on their own pages: docs/face.md, docs/sensor.md): every row of every table with a default
// column is read from the markdown, and each default is compared with the value parse_scene
// resolves for a scene that omits the field, so that the docs and the code cannot drift. The doc is the independent source; a row the test cannot
// compare is listed here with its reason, and a documented key the test does not know fails.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>
#include <unistd.h>

#include "doc_tables.hpp"
#include "eyeray/scene/scene.hpp"

namespace {

namespace fs = std::filesystem;
using eyeray::core::Vec3;
using eyeray::scene::Json;
using eyeray::scene::SceneDescription;
using eyeray::test_support::comma_parts;
using eyeray::test_support::read_doc_tables;
using eyeray::test_support::scene_for;
using eyeray::test_support::split_row;
using eyeray::test_support::triangle_file;

// ---- the doc's tables ----------------------------------------------------------------------

/// One documented default: the key's full path in the scene ("camera.position_mm", the first
/// LED for `leds[i]`) and the default cell's text as written.
struct DocumentedDefault {
  std::string path;
  std::string text;
  std::string type;  ///< the type column ("" when the table has none)
  int line = 0;
};

/// The documented defaults of the doc's key tables (doc_tables.hpp): a table counts when its
/// header has a column starting with `column` ("default"). A header "default (upper, lower)"
/// gives each key twice, as upper.key and lower.key; a row naming several keys gives one
/// default per key ("4.5, 5.0") or one for all. Empty cells are left out.
std::vector<DocumentedDefault> read_documented_defaults(const fs::path& file, const std::string& column = "default",
                                                        const std::map<std::string, std::string>& headings = {}) {
  std::vector<DocumentedDefault> out;
  for (const auto& row : read_doc_tables(file, headings)) {
    const auto cell = row.cell(column);
    if (!cell || cell->empty()) continue;
    const std::string& text = *cell;
    const bool per_lid = row.column(column) == "default (upper, lower)";
    const std::string type = row.cell("type").value_or("");
    const std::string prefix = row.section.empty() ? "" : row.section + ".";
    const auto& keys = row.keys;
    if (per_lid) {
      const auto parts = comma_parts(text);
      EXPECT_EQ(parts.size(), 2u) << file << ":" << row.line;
      for (const auto& key : keys)
        for (std::size_t k = 0; k < parts.size() && k < 2; ++k)
          out.push_back({prefix + (k == 0 ? "upper." : "lower.") + key, parts[k], type, row.line});
    } else if (keys.size() > 1 && comma_parts(text).size() == keys.size()) {
      const auto parts = comma_parts(text);
      for (std::size_t k = 0; k < keys.size(); ++k) out.push_back({prefix + keys[k], parts[k], type, row.line});
    } else {
      for (const auto& key : keys) out.push_back({prefix + key, text, type, row.line});
    }
  }
  return out;
}

/// A documented default as JSON, when the cell is a plain value: a JSON value, bare or in
/// backticks, optionally followed by a parenthesised remark ("0 (the camera's)"); "absent" or
/// "auto" (null). The doc's minus sign (U+2212) is read as '-'.
std::optional<Json> literal(const std::string& cell) {
  const std::string text = std::regex_replace(cell, std::regex("\xE2\x88\x92"), "-");
  if (text.rfind("absent", 0) == 0 || text == "auto") return Json(nullptr);
  std::smatch m;
  std::string value = text;
  if (std::regex_match(text, m, std::regex("`([^`]*)`( \\(.*\\))?"))) value = m[1];
  else if (std::regex_match(text, m, std::regex("([^ ]+) \\(.*\\)"))) value = m[1];
  try {
    return Json::parse(value);
  } catch (const Json::exception&) {
    return std::nullopt;
  }
}

// ---- the parser's values -------------------------------------------------------------------

Json vec(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }
template <typename T>
Json opt(const std::optional<T>& v) {
  return v ? Json("present") : Json(nullptr);
}

using Value = std::function<Json(const SceneDescription&)>;

/// The resolved value of each documented key, read from the SceneDescription.
const std::map<std::string, Value>& values() {
  using D = SceneDescription;
  static const std::map<std::string, Value> table = {
      // top level: the optional sections
      {"leds", [](const D& d) { return Json(std::vector<Json>(d.leds.size(), Json::object())); }},
      {"eyelids", [](const D& d) { return opt(d.eyelids); }},
      {"face", [](const D& d) { return opt(d.face); }},
      {"head", [](const D& d) { return opt(d.head); }},
      {"head_mesh", [](const D& d) { return opt(d.head_mesh); }},
      {"sensor", [](const D& d) { return opt(d.sensor); }},
      {"motion", [](const D& d) { return opt(d.motion); }},
      // head
      {"head.position_mm", [](const D& d) { return vec(d.head->position_mm); }},
      {"head.rotation_deg", [](const D& d) { return vec(d.head->rotation_deg); }},
      {"head.eye_offset_mm", [](const D& d) { return vec(d.head->eye_offset_mm); }},
      {"head.eyes", [](const D& d) { return Json(d.head->both_eyes ? "both" : "one"); }},
      // camera
      {"camera.position_mm", [](const D& d) { return vec(d.camera.position_mm); }},
      {"camera.look_at_mm",
       [](const D& d) {
         // The point on the optical axis (camera +z) as far from the camera as the eye.
         const auto& c = d.camera;
         return vec(c.position_mm + (d.eye.position_mm - c.position_mm).norm() * c.rotation_world_from_camera.col(2));
       }},
      {"camera.up", [](const D& d) { return vec(d.camera_inputs.up); }},
      {"camera.resolution_px",
       [](const D& d) { return Json::array({d.camera.intrinsics.width_px, d.camera.intrinsics.height_px}); }},
      {"camera.fy_px", [](const D& d) { return Json(d.camera.intrinsics.fy_px); }},
      {"camera.focal_length_mm", [](const D& d) { return Json(d.camera_inputs.focal_length_mm); }},
      {"camera.pixel_pitch_um", [](const D& d) { return Json(d.camera_inputs.pixel_pitch_um); }},
      {"camera.cx_px", [](const D& d) { return Json(d.camera.intrinsics.cx_px); }},
      {"camera.cy_px", [](const D& d) { return Json(d.camera.intrinsics.cy_px); }},
      {"camera.distortion", [](const D& d) { return Json(d.camera.intrinsics.distortion); }},
      {"camera.f_number", [](const D& d) { return Json(d.camera.f_number); }},
      {"camera.focus_distance_mm",
       [](const D& d) { return d.focus_distance_auto ? Json(nullptr) : Json(d.camera.focus_distance_mm); }},
      // eye
      {"eye.preset", [](const D& d) { return Json(d.eye_preset); }},
      {"eye.side", [](const D& d) { return Json(d.eye.side == eyeray::model::EyeSide::left ? "left" : "right"); }},
      {"eye.position_mm", [](const D& d) { return vec(d.eye.position_mm); }},
      {"eye.eyeball_radius_mm", [](const D& d) { return Json(d.eye.geometry.eyeball_radius_mm); }},
      {"eye.cornea_radius_mm", [](const D& d) { return Json(d.eye.geometry.cornea_radius_mm); }},
      {"eye.cornea_centre_offset_mm", [](const D& d) { return Json(d.eye.geometry.cornea_centre_offset_mm); }},
      {"eye.iris_depth_mm", [](const D& d) { return Json(d.eye.geometry.iris_depth_mm); }},
      {"eye.iris_radius_mm", [](const D& d) { return Json(d.eye.geometry.iris_radius_mm); }},
      {"eye.pupil_radius_mm", [](const D& d) { return Json(d.eye.geometry.pupil_radius_mm); }},
      {"eye.cornea_refractive_index", [](const D& d) { return Json(d.eye.geometry.cornea_refractive_index); }},
      {"eye.kappa_horizontal_deg", [](const D& d) { return Json(d.eye.kappa_horizontal_deg); }},
      {"eye.kappa_vertical_deg", [](const D& d) { return Json(d.eye.kappa_vertical_deg); }},
      {"eye.gaze.horizontal_deg", [](const D& d) { return Json(d.eye.gaze.horizontal_deg); }},
      {"eye.gaze.vertical_deg", [](const D& d) { return Json(d.eye.gaze.vertical_deg); }},
      {"eye.gaze.torsion_deg", [](const D& d) { return Json(d.eye.gaze.torsion_deg); }},
      {"eye.gaze.aim_axis",
       [](const D& d) { return Json(d.eye.gaze.aim_axis == eyeray::model::GazeAxis::optical ? "optical" : "visual"); }},
      // leds[0]
      {"leds[0].position_mm", [](const D& d) { return vec(d.leds.at(0).position_mm); }},
      {"leds[0].aim_target_mm",
       [](const D& d) {
         // The point on the aim axis as far from the LED as the eye.
         const auto& led = d.leds.at(0);
         return vec(led.position_mm + (d.eye.position_mm - led.position_mm).norm() * led.aim_direction);
       }},
      {"leds[0].viewing_angle_deg", [](const D& d) { return Json(d.leds.at(0).viewing_angle_deg); }},
      {"leds[0].radius_mm", [](const D& d) { return Json(d.leds.at(0).radius_mm); }},
      {"leds[0].radiant_intensity_mw_sr", [](const D& d) { return Json(d.leds.at(0).radiant_intensity_mw_sr); }},
      {"leds[0].wavelength_nm", [](const D& d) { return Json(d.leds.at(0).wavelength_nm); }},
      // truth
      {"truth.pupil_contour_points", [](const D& d) { return Json(d.truth.pupil_contour_points); }},
      {"truth.iris_contour_points", [](const D& d) { return Json(d.truth.iris_contour_points); }},
      {"truth.limbus_contour_points", [](const D& d) { return Json(d.truth.limbus_contour_points); }},
      {"truth.eyelid_margin_points", [](const D& d) { return Json(d.truth.eyelid_margin_points); }},
      {"truth.pupil_area_tolerance", [](const D& d) { return Json(d.truth.pupil_area_tolerance); }},
      {"truth.pupil_area_rings", [](const D& d) { return Json(d.truth.pupil_area_rings); }},
      {"truth.pupil_area_sectors", [](const D& d) { return Json(d.truth.pupil_area_sectors); }},
      // render
      {"render.samples_per_pixel", [](const D& d) { return Json(d.render.samples_per_pixel); }},
      {"render.shading_samples_per_pixel", [](const D& d) { return Json(d.render.shading_samples_per_pixel); }},
      {"render.first_bounce_branches", [](const D& d) { return Json(d.render.first_bounce_branches); }},
      {"render.first_bounce_light_branches", [](const D& d) { return Json(d.render.first_bounce_light_branches); }},
      {"render.direct_light_every_sample", [](const D& d) { return Json(d.render.direct_light_every_sample); }},
      {"render.iris_direct_light_every_sample", [](const D& d) { return Json(d.render.iris_direct_light_every_sample); }},
      {"render.seed", [](const D& d) { return Json(d.render.seed); }},
      {"render.image_index", [](const D& d) { return Json(d.render.image_index); }},
      {"render.max_bounces", [](const D& d) { return Json(d.render.max_bounces); }},
      {"render.depth_of_field", [](const D& d) { return Json(d.render.depth_of_field); }},
      {"render.background_radiance", [](const D& d) { return Json(d.render.environment.zenith_radiance); }},
      // Absent: black (the same as a uniform 0).
      {"render.environment", [](const D& d) { return d.render.environment.black() ? Json(nullptr) : Json::object(); }},
      {"render.environment.zenith_radiance", [](const D& d) { return Json(d.render.environment.zenith_radiance); }},
      {"render.environment.nadir_radiance", [](const D& d) { return Json(d.render.environment.nadir_radiance); }},
      {"render.environment.up", [](const D& d) { return Json(d.render.environment.up_world); }},
      {"render.white_radiance", [](const D& d) { return d.white_radiance ? Json(*d.white_radiance) : Json(nullptr); }},
      {"render.coverage_samples_per_axis", [](const D& d) { return Json(d.render.coverage_samples_per_axis); }},
      {"render.materials.tear_film_index", [](const D& d) { return Json(d.materials.tear_film_index); }},
      {"render.materials.sclera_albedo", [](const D& d) { return Json(d.materials.sclera_albedo); }},
      {"render.materials.conjunctiva.vessels", [](const D& d) { return Json(d.materials.conjunctiva.vessels); }},
      {"render.materials.conjunctiva.vessel_seed", [](const D& d) { return Json(d.materials.conjunctiva.vessel_seed); }},
      {"render.materials.conjunctiva.vessel_density", [](const D& d) { return Json(d.materials.conjunctiva.vessel_density); }},
      {"render.materials.conjunctiva.vessel_diameter_mm",
       [](const D& d) { return Json(d.materials.conjunctiva.vessel_diameter_mm); }},
      {"render.materials.conjunctiva.vessel_blur_mm", [](const D& d) { return Json(d.materials.conjunctiva.vessel_blur_mm); }},
      {"render.materials.conjunctiva.blood_absorption_per_mm",
       [](const D& d) { return Json(d.materials.conjunctiva.blood_absorption_per_mm); }},
      {"render.materials.conjunctiva.limbal_band_mm", [](const D& d) { return Json(d.materials.conjunctiva.limbal_band_mm); }},
      {"render.materials.conjunctiva.limbal_ring_darkening",
       [](const D& d) { return Json(d.materials.conjunctiva.limbal_ring_darkening); }},
      {"render.materials.iris_albedo", [](const D& d) { return Json(d.materials.iris_albedo); }},
      {"render.materials.fundus_reflectance", [](const D& d) { return Json(d.materials.fundus_reflectance); }},
      {"render.materials.accommodation_dioptres", [](const D& d) { return Json(d.materials.accommodation_dioptres); }},
      {"render.materials.fundus_blur_deg", [](const D& d) { return Json(d.materials.fundus_blur_deg); }},
      {"render.materials.skin_albedo", [](const D& d) { return Json(d.materials.skin_albedo); }},
      {"render.materials.eyelash_albedo", [](const D& d) { return Json(d.materials.eyelash_albedo); }},
      {"render.materials.iris_melanin",
       [](const D& d) { return d.materials.iris_melanin ? Json(*d.materials.iris_melanin) : Json(nullptr); }},
      {"render.materials.iris_texture", [](const D& d) { return Json(d.materials.iris_texture); }},
      {"render.materials.iris_image_layout", [](const D& d) { return Json(d.materials.iris_image_layout); }},
      {"render.materials.iris_texture_seed", [](const D& d) { return Json(d.materials.iris_texture_seed); }},
      {"render.materials.iris_relief", [](const D& d) { return Json(d.materials.iris_relief); }},
      {"render.materials.iris_relief_mm", [](const D& d) { return Json(d.materials.iris_relief_mm); }},
      {"render.materials.skin_detail.pore_depth_mm", [](const D& d) { return Json(d.materials.skin_detail.pore_depth_mm); }},
      {"render.materials.skin_detail.pore_size_mm", [](const D& d) { return Json(d.materials.skin_detail.pore_size_mm); }},
      {"render.materials.skin_detail.line_depth_mm", [](const D& d) { return Json(d.materials.skin_detail.line_depth_mm); }},
      {"render.materials.skin_detail.line_spacing_mm",
       [](const D& d) { return Json(d.materials.skin_detail.line_spacing_mm); }},
      {"render.materials.skin_detail.seed", [](const D& d) { return Json(d.materials.skin_detail.seed); }},
      {"render.materials.sclera_scattering.enabled", [](const D& d) { return Json(d.materials.sclera_scattering.enabled); }},
      {"render.materials.sclera_scattering.reduced_scattering_per_mm",
       [](const D& d) { return Json(d.materials.sclera_scattering.reduced_scattering_per_mm); }},
      {"render.materials.sclera_scattering.absorption_per_mm",
       [](const D& d) {
         const auto& a = d.materials.sclera_scattering.absorption_per_mm;
         return a ? Json(*a) : Json(nullptr);
       }},
      {"render.materials.sclera_scattering.anisotropy", [](const D& d) { return Json(d.materials.sclera_scattering.anisotropy); }},
      {"render.materials.sclera_scattering.index", [](const D& d) { return Json(d.materials.sclera_scattering.index); }},
      {"render.materials.sclera_scattering.thickness_mm",
       [](const D& d) { return Json(d.materials.sclera_scattering.thickness_mm); }},
      // eyelids
      {"eyelids.closedness", [](const D& d) { return Json(1.0 - d.eyelids->upper_openness); }},
      {"eyelids.upper_openness", [](const D& d) { return Json(d.eyelids->upper_openness); }},
      {"eyelids.lower_openness", [](const D& d) { return Json(d.eyelids->lower_openness); }},
      {"eyelids.fissure_width_mm", [](const D& d) { return Json(d.eyelids->fissure_width_mm); }},
      {"eyelids.canthal_tilt_deg", [](const D& d) { return Json(d.eyelids->canthal_tilt_deg); }},
      {"eyelids.upper_height_mm", [](const D& d) { return Json(d.eyelids->upper_height_mm); }},
      {"eyelids.lower_height_mm", [](const D& d) { return Json(d.eyelids->lower_height_mm); }},
      {"eyelids.closure_depth_mm", [](const D& d) { return Json(d.eyelids->closure_depth_mm); }},
      {"eyelids.upper_gaze_gain", [](const D& d) { return Json(d.eyelids->upper_gaze_gain); }},
      {"eyelids.lower_gaze_gain", [](const D& d) { return Json(d.eyelids->lower_gaze_gain); }},
      {"eyelids.gap_mm", [](const D& d) { return Json(d.eyelids->gap_mm); }},
      {"eyelids.thickness_mm", [](const D& d) { return Json(d.eyelids->thickness_mm); }},
      {"eyelids.margin_bulge_mm", [](const D& d) { return Json(d.eyelids->margin_bulge_mm); }},
      {"eyelids.extent_deg", [](const D& d) { return Json(d.eyelids->extent_deg); }},
      // eyelids.tear_meniscus
      {"eyelids.tear_meniscus.enabled", [](const D& d) { return Json(d.eyelids->tear_meniscus); }},
      {"eyelids.tear_meniscus.height_mm", [](const D& d) { return Json(d.eyelids->tear_meniscus_height_mm); }},
      // eyelids.eyelashes
      {"eyelids.eyelashes.upper.count", [](const D& d) { return Json(d.eyelashes->upper.count); }},
      {"eyelids.eyelashes.lower.count", [](const D& d) { return Json(d.eyelashes->lower.count); }},
      {"eyelids.eyelashes.upper.length_mm", [](const D& d) { return Json(d.eyelashes->upper.length_mm); }},
      {"eyelids.eyelashes.lower.length_mm", [](const D& d) { return Json(d.eyelashes->lower.length_mm); }},
      {"eyelids.eyelashes.upper.curl_deg", [](const D& d) { return Json(d.eyelashes->upper.curl_deg); }},
      {"eyelids.eyelashes.lower.curl_deg", [](const D& d) { return Json(d.eyelashes->lower.curl_deg); }},
      {"eyelids.eyelashes.upper.root_angle_deg", [](const D& d) { return Json(d.eyelashes->upper.root_angle_deg); }},
      {"eyelids.eyelashes.lower.root_angle_deg", [](const D& d) { return Json(d.eyelashes->lower.root_angle_deg); }},
      {"eyelids.eyelashes.upper.root_radius_mm", [](const D& d) { return Json(d.eyelashes->upper.root_radius_mm); }},
      {"eyelids.eyelashes.lower.root_radius_mm", [](const D& d) { return Json(d.eyelashes->lower.root_radius_mm); }},
      {"eyelids.eyelashes.length_spread", [](const D& d) { return Json(d.eyelashes->length_spread); }},
      {"eyelids.eyelashes.thickness_spread", [](const D& d) { return Json(d.eyelashes->thickness_spread); }},
      {"eyelids.eyelashes.curl_spread", [](const D& d) { return Json(d.eyelashes->curl_spread); }},
      {"eyelids.eyelashes.tip_fraction", [](const D& d) { return Json(d.eyelashes->tip_fraction); }},
      {"eyelids.eyelashes.angle_spread_deg", [](const D& d) { return Json(d.eyelashes->angle_spread_deg); }},
      {"eyelids.eyelashes.fan_deg", [](const D& d) { return Json(d.eyelashes->fan_deg); }},
      {"eyelids.eyelashes.upper.rows", [](const D& d) { return Json(d.eyelashes->upper.rows); }},
      {"eyelids.eyelashes.lower.rows", [](const D& d) { return Json(d.eyelashes->lower.rows); }},
      {"eyelids.eyelashes.upper.clump_size", [](const D& d) { return Json(d.eyelashes->upper.clump_size); }},
      {"eyelids.eyelashes.lower.clump_size", [](const D& d) { return Json(d.eyelashes->lower.clump_size); }},
      {"eyelids.eyelashes.upper.clumping", [](const D& d) { return Json(d.eyelashes->upper.clumping); }},
      {"eyelids.eyelashes.lower.clumping", [](const D& d) { return Json(d.eyelashes->lower.clumping); }},
      {"eyelids.eyelashes.curl_onset", [](const D& d) { return Json(d.eyelashes->curl_onset); }},
      {"eyelids.eyelashes.middle_density", [](const D& d) { return Json(d.eyelashes->middle_density); }},
      {"eyelids.eyelashes.mascara", [](const D& d) { return Json(d.eyelashes->mascara); }},
      {"eyelids.eyelashes.segments", [](const D& d) { return Json(d.eyelashes->segments); }},
      // face (docs/face.md)
      {"face.base_depth_mm", [](const D& d) { return Json(d.face->base_depth_mm); }},
      {"face.brow_height_mm", [](const D& d) { return Json(d.face->brow_height_mm); }},
      {"face.brow_prominence_mm", [](const D& d) { return Json(d.face->brow_prominence_mm); }},
      {"face.midline_mm", [](const D& d) { return Json(d.face->midline_mm); }},
      {"face.nose_bridge_mm", [](const D& d) { return Json(d.face->nose_bridge_mm); }},
      {"face.cheek_prominence_mm", [](const D& d) { return Json(d.face->cheek_prominence_mm); }},
      {"face.temple_recess_mm", [](const D& d) { return Json(d.face->temple_recess_mm); }},
      {"face.junction_up_mm", [](const D& d) { return Json(d.face->junction_up_mm); }},
      {"face.junction_down_mm", [](const D& d) { return Json(d.face->junction_down_mm); }},
      {"face.junction_nasal_mm", [](const D& d) { return Json(d.face->junction_nasal_mm); }},
      {"face.junction_temporal_mm", [](const D& d) { return Json(d.face->junction_temporal_mm); }},
      {"face.half_width_mm", [](const D& d) { return Json(d.face->half_width_mm); }},
      {"face.resolution_mm", [](const D& d) { return Json(d.face->resolution_mm); }},
      {"face.caruncle", [](const D& d) { return Json(d.face->caruncle); }},
      {"face.head.breadth_mm", [](const D& d) { return Json(d.head_shape->breadth_mm); }},
      {"face.head.length_mm", [](const D& d) { return Json(d.head_shape->length_mm); }},
      {"face.head.vertex_mm", [](const D& d) { return Json(d.head_shape->vertex_mm); }},
      {"face.head.chin_mm", [](const D& d) { return Json(d.head_shape->chin_mm); }},
      {"face.head.nose_tip_mm", [](const D& d) { return Json(d.head_shape->nose_tip_mm); }},
      {"face.head.nose_length_mm", [](const D& d) { return Json(d.head_shape->nose_length_mm); }},
      {"face.head.alar_width_mm", [](const D& d) { return Json(d.head_shape->alar_width_mm); }},
      {"face.head.mouth_width_mm", [](const D& d) { return Json(d.head_shape->mouth_width_mm); }},
      {"face.head.neck_radius_mm", [](const D& d) { return Json(d.head_shape->neck_radius_mm); }},
      {"face.head.resolution_mm", [](const D& d) { return Json(d.head_shape->resolution_mm); }},
      {"head_mesh.unit_mm", [](const D& d) { return Json(d.head_mesh->unit_mm); }},
      {"head_mesh.eye_centre", [](const D& d) { return vec(d.head_mesh->eye_centre); }},
      {"head_mesh.allow_references_outside_folder",
       [](const D& d) { return Json(d.head_mesh->allow_references_outside_folder); }},
      {"head_mesh.rotation_deg",
       [](const D& d) {
         // Angles of R = Rz Ry Rx, read back for a rotation near the identity.
         const auto& r = d.head_mesh->rotation_world_from_mesh;
         constexpr double deg = 180.0 / 3.14159265358979323846;
         return Json::array({std::atan2(r(2, 1), r(2, 2)) * deg, std::asin(-r(2, 0)) * deg, std::atan2(r(1, 0), r(0, 0)) * deg});
       }},
      // sensor (docs/sensor.md)
      {"sensor.preset", [](const D& d) { return Json(d.sensor->preset); }},
      {"sensor.exposure_ms", [](const D& d) { return Json(d.sensor->exposure_ms); }},
      {"sensor.auto_exposure",
       [](const D& d) { return d.sensor->auto_exposure_target_dn ? Json(*d.sensor->auto_exposure_target_dn) : Json(nullptr); }},
      {"sensor.wavelength_nm", [](const D& d) { return Json(d.sensor->wavelength_nm); }},
      {"sensor.quantum_efficiency", [](const D& d) { return Json(d.sensor->quantum_efficiency); }},
      {"sensor.lens_transmittance", [](const D& d) { return Json(d.sensor->lens_transmittance); }},
      {"sensor.pixel_pitch_um", [](const D& d) { return Json(d.sensor->pixel_pitch_um); }},
      {"sensor.dark_current_e_per_s", [](const D& d) { return Json(d.sensor->dark_current_e_per_s); }},
      {"sensor.read_noise_e", [](const D& d) { return Json(d.sensor->read_noise_e); }},
      {"sensor.dsnu_e", [](const D& d) { return Json(d.sensor->dsnu_e); }},
      {"sensor.prnu", [](const D& d) { return Json(d.sensor->prnu); }},
      {"sensor.row_noise_e", [](const D& d) { return Json(d.sensor->row_noise_e); }},
      {"sensor.full_well_e", [](const D& d) { return Json(d.sensor->full_well_e); }},
      {"sensor.gain_dn_per_e", [](const D& d) { return Json(d.sensor->gain_dn_per_e); }},
      {"sensor.black_level_dn", [](const D& d) { return Json(d.sensor->black_level_dn); }},
      {"sensor.adc_bits", [](const D& d) { return Json(d.sensor->adc_bits); }},
      {"sensor.vignetting", [](const D& d) { return Json(d.sensor->vignetting); }},
      {"sensor.camera_seed", [](const D& d) { return Json(d.sensor->camera_seed); }},
      {"sensor.noise_seed", [](const D& d) { return Json(d.sensor->noise_seed); }},
      {"sensor.psf.enabled", [](const D& d) { return Json(d.sensor->psf_enabled); }},
      {"sensor.psf.aberration_sigma_um", [](const D& d) { return Json(d.sensor->psf_aberration_sigma_um); }},
      {"sensor.psf.encircled_energy", [](const D& d) { return Json(d.sensor->psf_encircled_energy); }},
      {"sensor.bloom_fraction", [](const D& d) { return Json(d.sensor->bloom_fraction); }},
      // motion
      {"motion.face_keys", [](const D& d) { return Json(d.motion->face_keys); }},
      {"motion.eye.saccade.amplitude_deg", [](const D& d) { return Json(d.motion->eye.saccade->amplitude_deg); }},
      {"motion.eye.saccade.direction_deg", [](const D& d) { return Json(d.motion->eye.saccade->direction_deg); }},
      {"motion.eye.saccade.onset_ms", [](const D& d) { return Json(d.motion->eye.saccade->onset_ms); }},
      {"motion.eye.saccade.duration_ms",
       [](const D& d) { return Json(d.motion->eye.saccade->resolved_duration_ms()); }},
      {"motion.eye.horizontal_deg_s", [](const D& d) { return Json(d.motion->eye.horizontal_deg_s); }},
      {"motion.eye.vertical_deg_s", [](const D& d) { return Json(d.motion->eye.vertical_deg_s); }},
      {"motion.head.velocity_mm_s", [](const D& d) { return vec(d.motion->head.velocity_mm_s); }},
      {"motion.head.angular_velocity_deg_s", [](const D& d) { return vec(d.motion->head.angular_velocity_deg_s); }},
  };
  return table;
}

/// Defaults that depend on other fields: the doc's text as written, and per case a scene and
/// the value the doc's rule gives there (worked out here, not by the code).
struct Derived {
  std::string text;
  std::vector<std::pair<std::string, Json>> cases;  ///< scene (JSON text), expected value
};

using DerivedTable = std::map<std::string, Derived>;

/// The documented rule, with the coefficients as docs/rendering.md prints them.
double cauchy_tear_index(double nm) {
  return 1.321631 + 6.070796e3 / std::pow(nm, 2) - 7.062305e8 / std::pow(nm, 4) + 6.147861e13 / std::pow(nm, 6);
}

const DerivedTable& derived() {
  static const DerivedTable table = {
      {"head.eye_offset_mm",
       {"`[−31, 0, 0]` for a right eye, `[31, 0, 0]` for a left one",
        {{R"({"head": {}})", Json::array({-31.0, 0.0, 0.0})},
         {R"({"head": {}, "eye": {"side": "left"}})", Json::array({31.0, 0.0, 0.0})}}}},
      {"camera.look_at_mm",
       {"`eye.position_mm`", {{R"({"eye": {"position_mm": [3, -2, 1]}})", Json::array({3.0, -2.0, 1.0})}}}},
      {"camera.fy_px", {"`fx_px`", {{R"({"camera": {"fx_px": 1500}})", 1500.0}}}},
      // The tear film's index at the render's wavelength, by the Cauchy fit (Campbell 2010).
      {"render.materials.tear_film_index",
       {"the Cauchy fit at the render's wavelength: 1.3288 at 850 nm",
        {{R"({})", cauchy_tear_index(850.0)},
         {R"({"leds": [{"wavelength_nm": 940}]})", cauchy_tear_index(940.0)},
         {R"({"camera": {"f_number": 4, "pixel_pitch_um": 3}, "sensor": {"wavelength_nm": 780}})", cauchy_tear_index(780.0)}}}},
      {"leds[0].wavelength_nm",
       {"`sensor.wavelength_nm`, else 850",
        {{R"({"leds": [{}]})", 850.0},
         {R"({"leds": [{}], "camera": {"f_number": 4, "pixel_pitch_um": 3}, "sensor": {"wavelength_nm": 940}})", 940.0}}}},
      // Without a sclera image (with one, tests/test_conjunctiva.cpp).
      {"render.materials.conjunctiva.vessels", {"true (false with `sclera_image`)", {{R"({})", true}}}},
      {"render.materials.conjunctiva.limbal_ring_darkening", {"0.3 (0 with `sclera_image`)", {{R"({})", 0.3}}}},
      {"render.environment.nadir_radiance",
       {"`zenith_radiance`", {{R"({"render": {"environment": {"zenith_radiance": 0.25}}})", 0.25}}}},
      // (W - 1)/2, (H - 1)/2 of a 101 x 51 image.
      {"camera.cx_px", {"(width − 1)/2", {{R"({"camera": {"resolution_px": [101, 51]}})", 50.0}}}},
      {"camera.cy_px", {"(height − 1)/2", {{R"({"camera": {"resolution_px": [101, 51]}})", 25.0}}}},
      // The default camera at (0, 0, 50) looks down -z with +y up: its +x (image right) is world +x.
      {"leds[0].position_mm",
       {"10 mm beside the lens: `camera.position_mm` + 10 × camera +x (image right)",
        {{R"({"leds": [{}]})", Json::array({10.0, 0.0, 50.0})},
         {R"({"leds": [{}], "camera": {"position_mm": [0, 0, -60], "up": [0, 1, 0]}})", Json::array({-10.0, 0.0, -60.0})}}}},
      {"leds[0].aim_target_mm",
       {"`eye.position_mm`", {{R"({"leds": [{}], "eye": {"position_mm": [3, -2, 1]}})", Json::array({3.0, -2.0, 1.0})}}}},
      // 2.2 A + 21 ms for the default amplitude of 10 deg and for 20 deg.
      {"motion.eye.saccade.duration_ms",
       {"main sequence, 2.2 A + 21",
        {{R"({"motion": {"exposure_ms": 4, "eye": {"saccade": {}}}})", 43.0},
         {R"({"motion": {"exposure_ms": 4, "eye": {"saccade": {"amplitude_deg": 20}}}})", 65.0}}}},
  };
  return table;
}

/// The webcam preset's column of docs/sensor.md: its gain is rounded there.
const DerivedTable& derived_webcam() {
  static const DerivedTable table = {
      {"sensor.gain_dn_per_e",
       {"0.0567 (255/4500)", {{R"({"camera": {"f_number": 2}, "sensor": {"preset": "webcam_nir"}})", 255.0 / 4500.0}}}},
  };
  return table;
}

/// Documented defaults that cannot be compared, with the reason.
const std::map<std::string, std::string>& not_checkable() {
  static const std::map<std::string, std::string> table = {
      {"schema", "the format tag is checked, not kept in the description"},
      {"camera.rotation_world_from_camera", "its default is the look-at pose, checked by camera.look_at_mm and camera.up"},
  };
  return table;
}

bool same(const Json& a, const Json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return std::abs(x - y) <= 1e-12 * std::max(1.0, std::abs(y));
  }
  if (a.is_array() && b.is_array()) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!same(a[i], b[i])) return false;
    return true;
  }
  return a == b;
}

Json resolved(const std::string& path, const Json& document) {
  return values().at(path)(eyeray::scene::parse_scene(document));
}

/// Compares each row with the parser's value (in the row's scene, merged with `patch`); the
/// rows compared go to `compared`, the sections seen to `sections`.
void check_rows(const fs::path& doc, const std::vector<DocumentedDefault>& rows, const Json& patch,
                const DerivedTable& derived_rows, std::set<std::string>& compared, std::set<std::string>& sections) {
  for (const auto& row : rows) {
    const std::string where = doc.string() + ":" + std::to_string(row.line) + ": " + row.path + " (" + row.text + ")";
    sections.insert(row.path.substr(0, row.path.find('.')));
    if (not_checkable().contains(row.path)) continue;
    // An object's keys have their own rows; a key without a default (required, or optional
    // with no value) has nothing to compare.
    if ((row.type == "object" || row.type.empty()) && row.text != "absent" && !values().contains(row.path)) {
      EXPECT_NE(row.type, "") << where << ": the test does not know this key";
      continue;
    }
    if (row.text.rfind("–", 0) == 0 || row.text == "required") {
      EXPECT_FALSE(values().contains(row.path)) << where << ": documented without a default";
      continue;
    }
    if (const auto d = derived_rows.find(row.path); d != derived_rows.end()) {
      EXPECT_EQ(row.text, d->second.text) << where << ": the derived default's doc changed; update the test's rule";
      for (const auto& [scene, expected] : d->second.cases) {
        const Json value = resolved(row.path, Json::parse(scene));
        EXPECT_TRUE(same(value, expected)) << where << " in " << scene << ": the parser gives " << value.dump()
                                           << ", the doc's rule " << expected.dump();
      }
      compared.insert(row.path);
      continue;
    }
    const auto expected = literal(row.text);
    ASSERT_TRUE(expected) << where << ": not a value; list it in derived() or not_checkable() with its rule";
    ASSERT_TRUE(values().contains(row.path)) << where << ": the test does not know this key";
    Json scene = scene_for(row.path);
    scene.merge_patch(patch);
    const Json value = resolved(row.path, scene);
    EXPECT_TRUE(same(value, *expected)) << where << " in " << scene.dump() << ": the parser gives " << value.dump();
    compared.insert(row.path);
  }
}

TEST(SceneDefaults, EveryDocumentedDefaultIsTheParsers) {
  const fs::path docs = fs::path(EYERAY_SOURCE_DIR) / "docs";
  std::set<std::string> sections, compared, webcam, unused;
  check_rows(docs / "scene-format.md", read_documented_defaults(docs / "scene-format.md"), Json::object(), derived(),
             compared, sections);
  // face.md and sensor.md name their sections in prose headings.
  check_rows(docs / "face.md",
             read_documented_defaults(docs / "face.md", "default",
                                      {{"The height field", "face"},
                                       {"The procedural head", "face.head"},
                                       {"A user's head mesh", "head_mesh"}}),
             Json::object(), derived(), compared, sections);
  const std::map<std::string, std::string> sensor_keys = {{"Keys", "sensor"}};
  check_rows(docs / "sensor.md", read_documented_defaults(docs / "sensor.md", "default", sensor_keys), Json::object(),
             derived(), compared, sections);
  // The second preset's column, in a scene that picks it.
  check_rows(docs / "sensor.md", read_documented_defaults(docs / "sensor.md", "`webcam_nir`", sensor_keys),
             {{"sensor", {{"preset", "webcam_nir"}}}}, derived_webcam(), webcam, unused);
  EXPECT_GE(webcam.size(), 15u) << "webcam_nir defaults compared";

  // The docs were read: every section's table, and most of the keys.
  for (const std::string s : {"schema", "camera", "eye", "leds[0]", "truth", "render", "eyelids", "head", "motion", "face",
                              "head_mesh", "sensor"})
    EXPECT_TRUE(sections.contains(s)) << "no documented defaults of " << s << " found";
  EXPECT_GE(compared.size(), 150u) << "defaults compared";
  // Every key the test knows was found in the docs (a key dropped from the docs is noticed).
  for (const auto& [path, value] : values())
    EXPECT_TRUE(compared.contains(path)) << path << ": known to the test but no documented default compared";
  fs::remove(triangle_file());
}

TEST(SceneDefaults, DocTableReaderSplitsRowsAndValues) {
  EXPECT_EQ(split_row("| `a` | \\|x\\| ≤ 1 | 4.5, 5.0 |"),
            (std::vector<std::string>{"`a`", "\\|x\\| ≤ 1", "4.5, 5.0"}));
  EXPECT_EQ(*literal("`[−31, 0, 0]`"), Json::array({-31, 0, 0}));
  EXPECT_EQ(*literal("`[]` (no LEDs, no glints)"), Json::array());
  EXPECT_EQ(*literal("absent (a bare eye)"), Json(nullptr));
  EXPECT_EQ(*literal("`\"legrand\"`"), Json("legrand"));
  EXPECT_EQ(*literal("1.3375"), Json(1.3375));
  EXPECT_FALSE(literal("(width − 1)/2"));
}

}  // namespace
