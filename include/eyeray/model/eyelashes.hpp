// Eyelashes as they grow (issues 4 and 16): hairs rooted along the anterior edge of each lid
// margin in two to three irregular rows, each a planar curve whose direction turns from root
// to tip as a power of the arc length (it leaves the lid nearly straight, then bends: "rises
// then curls"), with a linear taper, gathered into clumps whose tips converge; randomised
// deterministically from the scene seed. Sizes after the anatomy texts (nir-optics.md §6:
// upper lid 90-160 lashes of 8-12 mm, lower lid 70-80 of 6-8 mm, in two to three rows,
// longest and densest at the middle of the lid, shortest at the inner canthus, curling away
// from the fissure); a lash is about 0.1 mm thick at the root (docs/eyelids.md). Curl shape,
// clumping and mascara are appearance parameters (no measured statistics were found).
#pragma once

#include <cstdint>
#include <vector>

#include "eyeray/model/eyelids.hpp"
#include "eyeray/model/face_geometry.hpp"

namespace eyeray::model {

struct EyelashRow {
  int count = 0;
  double length_mm = 0.0;       ///< mean length at the lid's middle
  double curl_deg = 0.0;        ///< total turn of the curve from root to tip, away from the fissure
  double root_angle_deg = 0.0;  ///< at the root, from the outward radial towards the fissure
  double root_radius_mm = 0.05; ///< half the thickness at the root
  int rows = 2;                 ///< rows of roots across the anterior margin
  double clump_size = 1.0;      ///< mean lashes per clump (1: no clumps)
  double clumping = 0.0;        ///< how far a lash's tip moves to its clump's mean tip (0..1)
};

struct EyelashParameters {
  EyelashRow upper{110, 8.5, 50.0, 5.0, 0.05, 3, 5.0, 0.65};
  EyelashRow lower{75, 6.0, 30.0, 0.0, 0.035, 2, 3.0, 0.5};
  double length_spread = 0.15;       ///< relative standard deviation of the length
  double tip_fraction = 0.3;         ///< tip radius / root radius (the taper)
  double thickness_spread = 0.15;    ///< relative standard deviation of both radii
  double curl_spread = 0.3;          ///< relative standard deviation of the curl
  double angle_spread_deg = 8.0;     ///< standard deviation of the root angle and of the fan
  double fan_deg = 25.0;             ///< lashes lean towards the nearer canthus by up to this
  /// The turn grows as (l / length)^curl_onset along the arc length l: 1 is a circular arc,
  /// larger values keep the root straighter and bend the outer part more.
  double curl_onset = 1.6;
  /// Roots are denser at the lid's middle: density along the margin proportional to
  /// 1 - middle_density s^2 (s from -1 at the nasal to 1 at the temporal canthus).
  double middle_density = 0.5;
  /// Mascara: every radius x mascara_thickening and the taper no finer than 0.6, clumps
  /// 1.5 x larger and their pull 0.35 stronger (at most 1).
  bool mascara = false;
  int segments = 8;                  ///< round linear segments per lash
};

/// How much thicker mascara makes a lash (by appearance: a coat about a quarter of the lash's
/// thickness on each side).
inline constexpr double mascara_thickening = 1.5;

/// What was drawn for one lash (its geometry follows from these and the lid; tests use them).
struct EyelashDraw {
  double s = 0.0;              ///< position along the margin, -1 nasal .. 1 temporal
  int row = 0;                 ///< its row across the margin (0: nearest the outer skin)
  int clump = 0;               ///< index of its clump on the lid
  double length_mm = 0.0;      ///< arc length of the unclumped curve
  double length_factor = 1.0;  ///< the drawn spread factor of the length
  double curl_rad = 0.0;       ///< total turn
  double curl_factor = 1.0;    ///< the drawn spread factor of the curl
  double root_angle_rad = 0.0;
  double fan_rad = 0.0;
  double root_radius_mm = 0.0;
  double tip_radius_mm = 0.0;
};

struct Eyelash {
  Lid lid = Lid::upper;
  Hair hair;
  EyelashDraw draw;
};

/// A standard normal deviate (Box-Muller on two PCG32 numbers).
double eyelash_normal_deviate(std::uint32_t a, std::uint32_t b);

/// The root's position s in [-0.95, 0.95] for the fraction u in [0, 1] of the lashes before
/// it: the inverse of the cumulative density proportional to 1 - d s^2 on that interval.
double eyelash_position(double u, double middle_density);

/// The unclumped curve in its plane: (x along the outward radial, y along the lift) at arc
/// length l of a lash of length L whose direction is -root_angle + curl (l / L)^onset from the
/// radial; by composite Simpson quadrature of (cos, sin) of the direction (error about
/// 1e-12 mm for lashes of a few mm).
core::Vec2 eyelash_curve_point(double l_mm, double length_mm, double root_angle_rad, double curl_rad,
                               double onset);

/// The lashes of both lids. Lash k of a lid draws its random numbers from its own PCG32
/// stream keyed by (seed, lid, k), the lid's clumps from another keyed by (seed, lid), so the
/// same seed gives the same lashes and another seed other ones, whatever else changes.
std::vector<Eyelash> make_eyelashes(const EyelashParameters& params, const Eyelids& lids,
                                    std::uint64_t seed);

}  // namespace eyeray::model
