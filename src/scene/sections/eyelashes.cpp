// Scene section `eyelids.eyelashes` (docs/scene-format.md#eyelidseyelashes, docs/eyelids.md#eyelashes):
// each lid's row of lashes and the spreads shared by both; the defaults are model::EyelashParameters'.
#include "sections.hpp"

namespace eyeray::scene::sections {

namespace {
void parse_eyelash_row(ObjectReader r, model::EyelashRow& row, double max_length_mm) {
  row.count = r.integer("count", row.count, 0, 400);
  row.length_mm = r.number("length_mm", row.length_mm, {0.5, max_length_mm});
  row.curl_deg = r.number("curl_deg", row.curl_deg, {-90.0, 180.0});
  row.root_angle_deg = r.number("root_angle_deg", row.root_angle_deg, {-60.0, 80.0});
  row.root_radius_mm = r.number("root_radius_mm", row.root_radius_mm, {0.005, 0.2});
  row.rows = r.integer("rows", row.rows, 1, 4);
  row.clump_size = r.number("clump_size", row.clump_size, {1.0, 12.0});
  row.clumping = r.number("clumping", row.clumping, {0.0, 1.0});
  r.finish();
}
}  // namespace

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
  p.curl_onset = r.number("curl_onset", p.curl_onset, {1.0, 4.0});
  p.middle_density = r.number("middle_density", p.middle_density, {0.0, 0.9});
  p.mascara = r.boolean("mascara", p.mascara);
  p.segments = r.integer("segments", p.segments, 1, 32);
  r.finish();
  return p;
}

}  // namespace eyeray::scene::sections
