// Eye and head kinematics during an exposure (see motion.hpp).
#include "eyeray/model/motion.hpp"

#include <algorithm>
#include <cmath>

namespace eyeray::model {

double main_sequence_duration_ms(double amplitude_deg) { return 2.2 * amplitude_deg + 21.0; }

double minimum_jerk(double tau) {
  if (tau <= 0.0) return 0.0;
  if (tau >= 1.0) return 1.0;
  const double t3 = tau * tau * tau;
  return t3 * (10.0 + tau * (-15.0 + 6.0 * tau));
}

double minimum_jerk_rate(double tau) {
  if (tau <= 0.0 || tau >= 1.0) return 0.0;
  const double a = tau * (1.0 - tau);
  return 30.0 * a * a;
}

core::Vec2 EyeMotionParameters::fick_offset_deg(double t_ms) const {
  core::Vec2 offset(horizontal_deg_s * t_ms * 1e-3, vertical_deg_s * t_ms * 1e-3);
  if (saccade) {
    const double s = saccade->amplitude_deg * minimum_jerk((t_ms - saccade->onset_ms) / saccade->resolved_duration_ms());
    const double direction = core::deg_to_rad(saccade->direction_deg);
    offset += s * core::Vec2(std::cos(direction), std::sin(direction));
  }
  return offset;
}

core::Mat3 HeadMotionParameters::rotation_at(double t_ms) const {
  const core::Vec3 omega_rad = angular_velocity_deg_s * (core::pi / 180.0) * (t_ms * 1e-3);
  const double angle = omega_rad.norm();
  if (angle == 0.0) return core::Mat3::Identity();
  return Eigen::AngleAxisd(angle, omega_rad / angle).toRotationMatrix();
}

}  // namespace eyeray::model
