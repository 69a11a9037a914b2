// Scene section `face` (docs/face.md): the periocular skin and the caruncle, and `face.head`, the
// procedural head (anthropometry after Farkas 1994); the defaults are model::PeriocularParameters'
// and model::HeadShapeParameters'.
#include "sections.hpp"

namespace eyeray::scene::sections {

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

}  // namespace eyeray::scene::sections
