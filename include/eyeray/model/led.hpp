// A near-infrared LED: an emitting sphere with a directional emission profile.
//
// Profile: I(theta) = I0 cos^m(theta) for theta < 90 deg, 0 behind, where theta is the angle
// from the aim direction and m is chosen so that I falls to I0/2 at half the viewing angle
// (a datasheet's "viewing angle" is the full angle at half intensity):
// m = ln(1/2) / ln(cos(viewing_angle / 2)). A Lambertian emitter has m = 1 (120 deg).
#pragma once

#include "eyeray/core/math.hpp"

namespace eyeray::model {

using core::Vec3;

struct LedParameters {
  /// Centre of the emitting sphere. A scene's default is derived from the camera: 10 mm beside
  /// the lens, camera.position_mm + 10 camera +x (image right).
  Vec3 position_mm = Vec3::Zero();
  /// Unit, world frame. A scene's default is derived: towards the eye's centre.
  Vec3 aim_direction = Vec3::UnitZ();
  double viewing_angle_deg = 45.0;     ///< full angle at half intensity
  double radius_mm = 1.0;              ///< radius of the emitting sphere
  double radiant_intensity_mw_sr = 5.0;///< on the aim axis
  double wavelength_nm = 850.0;
};

class Led {
 public:
  explicit Led(const LedParameters& params);
  const LedParameters& parameters() const { return params_; }
  const Vec3& position_world() const { return params_.position_mm; }
  double profile_exponent() const { return exponent_; }
  /// I(theta)/I0 for a direction (not necessarily unit) leaving the LED.
  double relative_intensity(const Vec3& direction) const;
  /// Angle in degrees between the aim and a direction leaving the LED.
  double off_axis_angle_deg(const Vec3& direction) const;

 private:
  LedParameters params_;
  double exponent_;
};

}  // namespace eyeray::model
