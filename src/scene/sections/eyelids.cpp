// Scene section `eyelids` (docs/scene-format.md#eyelids, docs/eyelids.md): the lid shells a gap
// off the eye, their fissure, openness and gaze coupling; the defaults are model::EyelidParameters'.
#include "sections.hpp"

namespace eyeray::scene::sections {

model::EyelidParameters parse_eyelids(ObjectReader r, const model::EyeParameters& eye, SceneDescription& scene) {
  model::EyelidParameters p;
  scene.eyelashes = parse_eyelashes(r.object("eyelashes"));
  // The gap at least 0.05 mm, four times the lid mesh's chord sagitta (some 0.012 mm for its
  // 96 x 32 grid on a 23 mm shell), so that no triangle cuts into the eye; the fissure
  // at least 10 mm (a newborn's is some 18 mm), the lid at least 0.2 mm thick.
  p.gap_mm = r.number("gap_mm", p.gap_mm, {0.05, 3.0});
  const double shell = eye.geometry.eyeball_radius_mm + p.gap_mm;
  p.fissure_width_mm = r.number("fissure_width_mm", p.fissure_width_mm, {10.0, 2.0 * shell, false, true});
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
  p.thickness_mm = r.number("thickness_mm", p.thickness_mm, {0.2, 5.0});
  // The margin's bulge: from a flat strip (0.05 mm) to a round margin (half the thickness).
  p.margin_bulge_mm = r.number("margin_bulge_mm", std::min(p.margin_bulge_mm, 0.5 * p.thickness_mm),
                               {0.05, 0.5 * p.thickness_mm});
  p.extent_deg = r.number("extent_deg", p.extent_deg, {30.0, 89.0});
  {
    // The tear meniscus (docs/eyelids.md#tear-meniscus): its height from 0.05 mm (below the
    // literature's least, 0.163 mm, for a thin film) to 0.6 mm (above its greatest, 0.350 mm).
    ObjectReader m = r.object("tear_meniscus");
    p.tear_meniscus = m.boolean("enabled", p.tear_meniscus);
    p.tear_meniscus_height_mm = m.number("height_mm", p.tear_meniscus_height_mm, {0.05, 0.6});
    m.finish();
  }
  r.finish();
  return p;
}

}  // namespace eyeray::scene::sections
