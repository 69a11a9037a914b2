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
  double thickness_mm = 1.8;         ///< lid thickness at the margin
  /// How far the margin bulges into the fissure beyond the lid's inner surface: its profile
  /// is a half ellipse with semi-axes thickness/2 (across the lid) and this (along the eye).
  /// thickness/2 (the default) is a round margin; real margins are a flat strip between a
  /// rounded anterior and a sharp posterior edge, which a smaller value gives (the margin's
  /// shape was not found measured, nir-optics.md §7). The tear meniscus meets a flat margin
  /// at a contact angle that lets its free surface dip into the lid's mesh near the contact
  /// (docs/eyelids.md), so the default stays round.
  double margin_bulge_mm = 0.9;
  double extent_deg = 75.0;          ///< lids reach this far from the forward direction
  /// The tear meniscus along each margin (see Eyelids::meniscus_profile): its height on the
  /// eye beyond the margin's edge at the fissure's middle; mean of the literature's
  /// perpendicular-view values, 0.215 mm (range 0.163-0.350; Cont Lens Anterior Eye 25:57,
  /// 2002, doi:10.1016/s1367-0484(01)00005-4, nir-optics.md [54]).
  bool tear_meniscus = true;
  double tear_meniscus_height_mm = 0.215;
};

enum class Lid { upper, lower };

/// The margin's parameter psi (0 at the outer skin, pi at the inner surface) where the tear
/// meniscus's flat fillet meets it: the circle tangent to the eye (taken as a line) at the
/// distance b + h from the margin's inner point and externally tangent to the margin's half
/// ellipse of semi-axes a (across the lid) and b (along the eye), whose inner surface lies g
/// off the eye (docs/eyelids.md#tear-meniscus).
double meniscus_fillet_psi(double a, double b, double g, double h);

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

  // ---- The tear meniscus (docs/eyelids.md#tear-meniscus) ----
  // In each column plane (azimuth phi; the plane through the eyeball centre that holds the
  // margin's radial direction and its direction of rising elevation) the meniscus's free
  // surface is a circular arc:
  // - it meets the eye at E, on the eye's surface (eyeball or cornea) at elevation
  //   theta_E = theta_m + bulge (t/2 + h) / rho_m, i.e. h beyond the margin's edge (the tube's
  //   point furthest into the fissure, psi = pi/2) as the perpendicular view measures the
  //   meniscus height, h = height x (1 - s^2) tapering towards the canthi;
  // - it is tangent to the eye there (contact angle 0: tears wet the eye), its centre C on
  //   the eye's in-plane normal at E, on the air side (a concave surface);
  // - it meets the margin tube at M = margin_tube(lid, phi, psi_M), where psi_M is where a
  //   fillet tangent to both would touch the tube in the flat limit (a circle tangent to the
  //   eye's line at E and to the tube's circle), so that it meets the lid nearly tangentially.
  // v in [0, 1] runs along the arc from E (0) to M (1). The fluid body is closed by its
  // contact surfaces: on the tube (M to the tube's inner point) 30 um inside the lid, beyond
  // its mesh's chords, so that rays meet the lid there; on the eye (from under the lid's inner
  // point back to E) 5 um off it; and a short radial wall under the lid between them.
  struct MeniscusProfile {
    double height_mm = 0.0;         ///< h at this column
    double psi_lid = 0.0;           ///< psi_M on the margin tube
    core::Vec3 eye_contact, lid_contact, centre;  ///< E, M, C (world)
    double radius_mm = 0.0;         ///< |C - E|
    core::Vec3 a1, a2;              ///< in-plane unit vectors: E = C + r a1, arc towards a2
    double sweep_rad = 0.0;         ///< angle of M from a1 towards a2, in (0, pi)
  };
  struct MeniscusPoint {
    core::Vec3 point;   ///< on the free surface (world)
    core::Vec3 normal;  ///< unit, out of the fluid (towards the arc's centre), of the surface S(phi, v)
    core::Vec3 d_phi, d_v;  ///< partial derivatives of S
  };
  /// Whether the lid carries a meniscus (enabled, with a height).
  bool has_meniscus(Lid lid) const;
  /// The strip's azimuth range [nasal end, temporal end] (both ordered as s rises): where the
  /// clear aperture between the two margin tubes exceeds both menisci's reach by 0.1 mm
  /// (|s| from 0.02, closed lids, to 0.95).
  std::array<double, 2> meniscus_phi_range(Lid lid) const;
  MeniscusProfile meniscus_profile(Lid lid, double phi) const;
  MeniscusPoint meniscus_surface(Lid lid, double phi, double v) const;
  /// A closed, outward-oriented mesh of the fluid body (every triangle MeshPart::tear_meniscus);
  /// the free surface's vertices carry the parametric normals. Empty without a meniscus.
  TriangleMesh meniscus_mesh(Lid lid, int columns = 160, int arc_segments = 12) const;

 private:
  double meniscus_s_end(Lid lid, double sign) const;  // the strip's end towards s = sign
  double clear_aperture_mm(double phi) const;
  double baseline(double s) const;  // canthal line's elevation at s in [-1, 1]
  double s_of(double phi) const;    // -1 at the nasal canthus, +1 at the temporal one
  EyelidParameters params_;
  const Eye* eye_;
  double reference_radius_mm_;
  double phi_nasal_, phi_temporal_, half_tilt_rad_;
  double upper_open_rad_, lower_open_rad_, closure_rad_;
};


}  // namespace eyeray::model
