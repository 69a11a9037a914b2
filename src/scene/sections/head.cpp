// Scene section `head` (docs/scene-format.md#head): the head's pose in 6 degrees of freedom,
// which places and turns the eye, and with head.eyes = "both" the second eye mirrored across the
// head's midline; the defaults are HeadPose's.
#include "sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

core::Mat3 rotation_zyx_deg(const Vec3& angles_deg) {
  return core::rotation_z(core::deg_to_rad(angles_deg.z())) * core::rotation_y(core::deg_to_rad(angles_deg.y())) *
         core::rotation_x(core::deg_to_rad(angles_deg.x()));
}

void parse_head(ObjectReader h, SceneDescription& scene) {
  const HeadPose defaults;
  HeadPose pose;
  pose.position_mm = h.vec3("position_mm", defaults.position_mm);
  if (const auto angles = h.optional_numbers("rotation_deg", 3, {-360.0, 360.0})) {
    pose.rotation_deg = Vec3((*angles)[0], (*angles)[1], (*angles)[2]);
    pose.rotation_world_from_head = rotation_zyx_deg(pose.rotation_deg);
  }
  // The default offset is a right eye's (on the subject's right, -x of the head); a left eye's
  // is mirrored to +x.
  Vec3 offset = defaults.eye_offset_mm;
  if (scene.eye.side == model::EyeSide::left) offset.x() = -offset.x();
  pose.eye_offset_mm = h.vec3("eye_offset_mm", offset);
  pose.both_eyes = h.choice("eyes", defaults.both_eyes ? "both" : "one", {"one", "both"}) == "both";
  h.finish();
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

}  // namespace eyeray::scene::sections
