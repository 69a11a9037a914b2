// The eyelids as parametric geometry (issue 4, first part: pure geometry, not yet in the
// scene or the renderer): the lid margins across the palpebral fissure, their opening and
// closing, the upper lid following the eye's vertical rotation, and each lid as a closed
// triangle mesh (inner surface a gap off the eye, outer skin a lid thickness further out,
// joined by a rounded margin) with smooth normals.
//
// Orbit frame: origin at the eye's rotation centre, axes parallel to the head frame (the
// world's, unless the head is turned):
// +z forward out of the face, +y up, +x the subject's left. A direction is given by azimuth
// phi (from +z towards +x) and elevation theta (towards +y). Default sizes after adult
// anthropometry: palpebral fissure about 30 mm wide and 10 mm high, the outer canthus a few
// degrees above the inner one (Farkas, "Anthropometry of the Head and Face", 1994); the
// upper lid follows vertical gaze, nearly one to one in down-gaze.
#pragma once

#include <array>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/model/face_geometry.hpp"

namespace eyeray::model {

/// Direction of azimuth phi and elevation theta (orbit frame).
inline core::Vec3 orbit_direction(double phi, double theta) {
  return {std::sin(phi) * std::cos(theta), std::sin(theta), std::cos(phi) * std::cos(theta)};
}

struct EyelidParameters {
  double fissure_width_mm = 22.0;    ///< inner to outer canthus (chord on the lid shell)
  double canthal_tilt_deg = 4.0;     ///< outer canthus above the inner one
  double upper_height_mm = 4.5;      ///< open upper margin's height above the canthal line
  double lower_height_mm = 5.0;      ///< open lower margin's depth below the canthal line
  double closure_depth_mm = 2.0;     ///< where the closed lids meet, below the canthal line
  double upper_openness = 1.0;       ///< 1 open .. 0 closed
  double lower_openness = 1.0;
  double upper_gaze_gain = 0.8;      ///< upper margin moves this fraction of vertical gaze
  double lower_gaze_gain = 0.3;
  double gap_mm = 0.3;               ///< between the eye's surface and the lid's inner surface
  double thickness_mm = 1.8;         ///< lid thickness at the margin (rounded edge)
  double extent_deg = 75.0;          ///< lids reach this far from the forward direction
};

enum class Lid { upper, lower };

class Eyelids {
 public:
  Eyelids(const EyelidParameters& params, const Eye& eye);

  const EyelidParameters& parameters() const { return params_; }
  /// Azimuths (rad) of the nasal and temporal canthus (nasal is +x for a right eye).
  double nasal_canthus_azimuth() const { return phi_nasal_; }
  double temporal_canthus_azimuth() const { return phi_temporal_; }
  /// Elevation (rad) of a lid's margin at azimuth phi between the canthi; at the canthi both
  /// margins meet the canthal line.
  double margin_elevation(Lid lid, double phi) const;
  /// Distance from the rotation centre, along the direction (unit, world frame), to the
  /// outside of the eye (eyeball sphere or cornea, whichever is farther).
  double eye_extent_mm(const core::Vec3& direction) const;
  /// The orbit frame's direction (phi, theta) in the world: turned with the head.
  core::Vec3 direction_world(double phi, double theta) const {
    return eye_->rotation_world_from_head() * orbit_direction(phi, theta);
  }
  /// The margin's point (on the lid's inner surface) at azimuth phi, world frame.
  core::Vec3 margin_point_world(Lid lid, double phi) const;
  /// A point of the rounded margin at azimuth phi, psi from 0 (where it meets the outer skin)
  /// to pi (the inner surface), exactly as the mesh lays it; with the unit radial direction,
  /// the unit direction of rising elevation, and the margin's outward normal there (of the
  /// half circle in the column plane).
  struct MarginPoint {
    core::Vec3 point, radial, up, normal;
  };
  MarginPoint margin_tube(Lid lid, double phi, double psi) const;
  /// A closed mesh of the lid: inner surface, outer surface, rounded margin (its triangles
  /// marked MeshPart::lid_margin) and the far rim.
  TriangleMesh mesh(Lid lid, int columns = 96, int rows = 32) const;

 private:
  double baseline(double s) const;  // canthal line's elevation at s in [-1, 1]
  double s_of(double phi) const;    // -1 at the nasal canthus, +1 at the temporal one
  EyelidParameters params_;
  const Eye* eye_;
  double reference_radius_mm_;
  double phi_nasal_, phi_temporal_, half_tilt_rad_;
  double upper_open_rad_, lower_open_rad_, closure_rad_;
};


}  // namespace eyeray::model
