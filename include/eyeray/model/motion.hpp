// Motion of the eye and the head during an exposure: saccades on the main sequence, smooth
// eye rotation at a constant rate, and rigid head motion. Pure kinematics, shared by the
// renderer (which samples a time per camera path) and the ground truth (which evaluates the
// same functions at the exposure's mid-point, its ends and each row's time).
//
// Saccades: the duration follows the main sequence D = 2.2 ms/deg A + 21 ms (Carpenter,
// "Movements of the Eyes", 1988; the linear fit of Baloh et al., Neurology 1975, gives
// nearly the same), the position the minimum-jerk profile (Flash & Hogan, J. Neurosci.
// 1985), whose peak velocity 1.875 A / D then follows too (436 deg/s for 10 deg, within the
// spread of Baloh's and Bahill's data). docs/motion.md.
#pragma once

#include <optional>

#include "eyeray/core/math.hpp"

namespace eyeray::model {

/// Main-sequence duration of a saccade of the given amplitude (ms).
double main_sequence_duration_ms(double amplitude_deg);
/// The minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] (0 before, 1
/// after), and its derivative ds/dtau (30 tau^2 (1 - tau)^2; peak 1.875 at tau = 1/2).
double minimum_jerk(double tau);
double minimum_jerk_rate(double tau);

struct SaccadeParameters {
  double amplitude_deg = 10.0;
  /// In the plane of the Fick angles: 0 towards + horizontal (world +x at the primary
  /// position), 90 up.
  double direction_deg = 0.0;
  /// When it starts, from the start of the frame's exposure (ms; may be negative).
  double onset_ms = 0.0;
  /// 0: the main sequence's duration for the amplitude.
  double duration_ms = 0.0;

  double resolved_duration_ms() const {
    return duration_ms > 0.0 ? duration_ms : main_sequence_duration_ms(amplitude_deg);
  }
  double peak_velocity_deg_s() const { return 1875.0 * amplitude_deg / resolved_duration_ms(); }
};

/// How the eye turns during the exposure, relative to its gaze at the exposure's start
/// (t = 0): a saccade and a constant rate, added in the Fick angles.
struct EyeMotionParameters {
  std::optional<SaccadeParameters> saccade;
  double horizontal_deg_s = 0.0, vertical_deg_s = 0.0;

  bool moves() const { return saccade || horizontal_deg_s != 0.0 || vertical_deg_s != 0.0; }
  /// The change of the Fick angles (horizontal, vertical; deg) at time t (ms from the start).
  core::Vec2 fick_offset_deg(double t_ms) const;
};

/// Rigid motion of the head (with everything on it: eyes, lids, skin) at constant rates,
/// about the head frame's origin (the eye's centre when the scene has no head section).
/// A rigid displacement of the head from its pose at t = 0: p(t) = R (p(0) - pivot) + pivot
/// + translation.
struct RigidDisplacement {
  core::Mat3 rotation = core::Mat3::Identity();
  core::Vec3 pivot = core::Vec3::Zero(), translation = core::Vec3::Zero();

  bool identity() const { return rotation == core::Mat3::Identity() && translation.isZero(0.0); }
  core::Vec3 apply(const core::Vec3& p_start) const { return rotation * (p_start - pivot) + pivot + translation; }
  /// Where a point of the head at time t was at t = 0.
  core::Vec3 to_start(const core::Vec3& p_now) const { return rotation.transpose() * (p_now - pivot - translation) + pivot; }
};

struct HeadMotionParameters {
  core::Vec3 velocity_mm_s = core::Vec3::Zero();             ///< world frame
  core::Vec3 angular_velocity_deg_s = core::Vec3::Zero();    ///< world frame, right-handed

  bool moves() const { return !velocity_mm_s.isZero(0.0) || !angular_velocity_deg_s.isZero(0.0); }
  /// The rotation the head has turned through by time t (ms): exp([omega t]).
  core::Mat3 rotation_at(double t_ms) const;
  core::Vec3 translation_at(double t_ms) const { return velocity_mm_s * (t_ms * 1e-3); }
};

}  // namespace eyeray::model
