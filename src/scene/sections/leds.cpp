// Scene section `leds[i]` (docs/scene-format.md#ledsi): each near-infrared LED's emitting
// sphere, aim and emission profile (I = I0 cos^m theta, m from the datasheet's viewing angle).
#include "sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

model::LedParameters parse_led(ObjectReader r, const model::CameraParameters& camera,
                               const Vec3& eye_position, double default_wavelength_nm) {
  const model::LedParameters defaults;
  model::LedParameters led;
  // Default: 10 mm beside the lens, to the image's right (camera +x): a near-axis LED.
  led.position_mm = r.vec3("position_mm", camera.position_mm +
                                              10.0 * camera.rotation_world_from_camera.col(0));
  const auto direction = r.optional_vec3("aim_direction");
  const auto target = r.optional_vec3("aim_target_mm");
  led.viewing_angle_deg = r.number("viewing_angle_deg", defaults.viewing_angle_deg, {0.5, 179.0});
  // At least 10 um (a die is some 0.2 mm across): the emitter's radiance I / (pi r^2) stays
  // below 3.2e9 mW/(sr mm^2) for every allowed intensity, finite in the float images.
  led.radius_mm = r.number("radius_mm", defaults.radius_mm, {0.01, 50.0});
  led.radiant_intensity_mw_sr = r.number("radiant_intensity_mw_sr", defaults.radiant_intensity_mw_sr, {0.0, 1e6});
  led.wavelength_nm = r.number("wavelength_nm", default_wavelength_nm, {700.0, 1100.0});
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

}  // namespace eyeray::scene::sections
