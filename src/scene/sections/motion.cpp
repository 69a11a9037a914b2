// Scene section `motion` (docs/scene-format.md#motion, docs/motion.md): the exposure, a rolling
// shutter, the eye's saccade (main sequence) and smooth rates, the head's velocities; the
// defaults are MotionDescription's and the model's motion parameters'.
#include "sections.hpp"

namespace eyeray::scene::sections {

using core::Vec3;

MotionDescription parse_motion(ObjectReader r, const std::optional<sensor::SensorParameters>& sensor) {
  const MotionDescription defaults;
  MotionDescription m;
  // One exposure time: the sensor's when there is a sensor, else the motion's own.
  if (sensor) {
    if (r.has("exposure_ms"))
      r.problems().add(r.path_of("exposure_ms") + " = " + show(*r.get("exposure_ms")) +
                       ": with a sensor the exposure is sensor.exposure_ms; leave it out here");
    m.exposure_ms = sensor->exposure_ms;
  } else if (!r.has("exposure_ms")) {
    r.problems().add(r.path_of("exposure_ms") + ": required without a sensor (a number in [0.001, 10000] ms)");
  } else {
    m.exposure_ms = r.number("exposure_ms", defaults.exposure_ms, {1e-3, 1e4});
  }
  m.face_keys = r.integer("face_keys", m.face_keys, 0, 64, "an integer, 0 (automatic) or in [2, 64]");
  if (m.face_keys == 1) r.problems().add(r.path_of("face_keys") + " = 1: must be 0 (automatic) or in [2, 64]");
  if (r.has("rolling_shutter")) {
    ObjectReader rs = r.object("rolling_shutter");
    // From 0.1 us, ten times below the fastest sensors' line times.
    m.row_time_us = rs.number("row_time_us", defaults.row_time_us, {0.1, 1e4});
    if (!rs.has("row_time_us")) rs.problems().add(rs.path_of("row_time_us") + ": required (a number in [0.1, 10000] us)");
    rs.finish();
  }
  {
    ObjectReader e = r.object("eye");
    m.eye.horizontal_deg_s = e.number("horizontal_deg_s", defaults.eye.horizontal_deg_s, {-2000.0, 2000.0});
    m.eye.vertical_deg_s = e.number("vertical_deg_s", defaults.eye.vertical_deg_s, {-2000.0, 2000.0});
    if (e.has("saccade")) {
      ObjectReader sc = e.object("saccade");
      model::SaccadeParameters p;
      // Down to microsaccades (some 0.1 deg), over at least 1 ms (the main sequence gives 21 ms
      // and more): the profile's peak velocity stays finite and meaningful.
      p.amplitude_deg = sc.number("amplitude_deg", p.amplitude_deg, {0.01, 90.0});
      p.direction_deg = sc.number("direction_deg", p.direction_deg, {-360.0, 360.0});
      p.onset_ms = sc.number("onset_ms", p.onset_ms, {-1e4, 1e4});
      // Absent: 0, the main sequence's duration (model::SaccadeParameters::resolved_duration_ms).
      p.duration_ms = sc.number("duration_ms", p.duration_ms, {1.0, 1000.0});
      sc.finish();
      m.eye.saccade = p;
    }
    e.finish();
  }
  {
    ObjectReader h = r.object("head");
    const Range rate{-1e4, 1e4};
    if (const auto v = h.optional_numbers("velocity_mm_s", 3, rate)) m.head.velocity_mm_s = Vec3((*v)[0], (*v)[1], (*v)[2]);
    if (const auto w = h.optional_numbers("angular_velocity_deg_s", 3, {-1000.0, 1000.0}))
      m.head.angular_velocity_deg_s = Vec3((*w)[0], (*w)[1], (*w)[2]);
    h.finish();
  }
  r.finish();
  return m;
}

}  // namespace eyeray::scene::sections
