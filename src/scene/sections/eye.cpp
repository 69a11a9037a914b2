// Scene section `eye` and its `gaze` (docs/scene-format.md#eye): the preset, the geometry, kappa
// and the gaze; and the eye's own geometric rules E1-E8. Presets: Le Grand (Le Grand & El Hage
// 1980), Boehme et al. 2008 (et_simul); the defaults are model::EyeParameters' and the preset's.
#include <cmath>

#include "sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

namespace {
std::string side_name(model::EyeSide side) { return side == model::EyeSide::left ? "left" : "right"; }
std::string axis_name(model::GazeAxis axis) { return axis == model::GazeAxis::optical ? "optical" : "visual"; }
}  // namespace

model::EyeParameters parse_eye(ObjectReader r, std::string& preset_name) {
  const SceneDescription scene_defaults;
  const model::EyeParameters defaults;
  model::EyeParameters eye;
  preset_name = r.choice("preset", scene_defaults.eye_preset, {"legrand", "boehme2008"});
  model::EyeGeometry& g = eye.geometry;
  g = (preset_name == "boehme2008") ? model::boehme2008_geometry() : model::legrand_geometry();
  eye.side = r.choice("side", side_name(defaults.side), {"right", "left"}) == "left" ? model::EyeSide::left
                                                                                    : model::EyeSide::right;
  eye.position_mm = r.vec3("position_mm", defaults.position_mm);
  g.eyeball_radius_mm = r.number("eyeball_radius_mm", g.eyeball_radius_mm, {5.0, 20.0});
  g.cornea_radius_mm = r.number("cornea_radius_mm", g.cornea_radius_mm, {4.0, 15.0});
  // Lower bounds of a real eye, well below every model's (offset 4.35-5.6 mm, anterior
  // chamber 2.5-4 mm): an offset near 0 puts the two spheres on one centre, their limbus an
  // ill-conditioned near-tangent circle.
  g.cornea_centre_offset_mm = r.number("cornea_centre_offset_mm", g.cornea_centre_offset_mm, {1.0, 15.0});
  g.iris_depth_mm = r.number("iris_depth_mm", g.iris_depth_mm, {0.5, 10.0});
  g.iris_radius_mm = r.number("iris_radius_mm", g.iris_radius_mm, {1.0, 10.0});
  g.pupil_radius_mm = r.number("pupil_radius_mm", g.pupil_radius_mm, {0.05, 10.0});
  g.cornea_refractive_index =
      r.number("cornea_refractive_index", g.cornea_refractive_index, {1.0, 2.0, true});
  eye.kappa_horizontal_deg = r.number("kappa_horizontal_deg", defaults.kappa_horizontal_deg, {-20.0, 20.0});
  eye.kappa_vertical_deg = r.number("kappa_vertical_deg", defaults.kappa_vertical_deg, {-20.0, 20.0});

  ObjectReader gaze = r.object("gaze");
  const auto h = gaze.optional_number("horizontal_deg", {-90.0, 90.0, true, true});
  const auto v = gaze.optional_number("vertical_deg", {-90.0, 90.0, true, true});
  eye.gaze.torsion_deg = gaze.number("torsion_deg", defaults.gaze.torsion_deg, {-90.0, 90.0});
  const auto target = gaze.optional_vec3("target_mm");
  const bool aim_given = gaze.has("aim_axis");
  eye.gaze.aim_axis = gaze.choice("aim_axis", axis_name(defaults.gaze.aim_axis), {"visual", "optical"}) == "optical"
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
    eye.gaze.horizontal_deg = h.value_or(defaults.gaze.horizontal_deg);
    eye.gaze.vertical_deg = v.value_or(defaults.gaze.vertical_deg);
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

}  // namespace eyeray::scene::sections
