// Eyelashes (issue 4): hairs rooted along the anterior edge of each lid margin, each a
// planar arc of constant curvature with a linear taper, randomised deterministically from
// the scene seed. Sizes after the anatomy texts: upper lid 90-160 lashes of 8-12 mm, lower
// lid 75-80 lashes of 6-8 mm, in two to three rows, longest at the middle of the lid and
// shortest at the inner canthus, curling away from the fissure (the upper ones upwards);
// a lash is about 0.1 mm thick at the root (see docs/eyelids.md). Appearance parameters,
// not measurements of a population.
#pragma once

#include <cstdint>
#include <vector>

#include "eyeray/model/eyelids.hpp"
#include "eyeray/model/face_geometry.hpp"

namespace eyeray::model {

struct EyelashRow {
  int count = 0;
  double length_mm = 0.0;      ///< mean length at the lid's middle
  double curl_deg = 0.0;       ///< total turn of the arc from root to tip, away from the fissure
  double root_angle_deg = 0.0; ///< at the root, from the outward radial towards the fissure
  double root_radius_mm = 0.05; ///< half the thickness at the root
};

struct EyelashParameters {
  EyelashRow upper{110, 9.0, 45.0, 5.0, 0.05};
  EyelashRow lower{45, 5.5, 25.0, 0.0, 0.035};
  double length_spread = 0.15;       ///< relative standard deviation of the length
  double tip_fraction = 0.3;         ///< tip radius / root radius (the taper)
  double thickness_spread = 0.15;    ///< relative standard deviation of both radii
  double curl_spread = 0.3;          ///< relative standard deviation of the curl
  double angle_spread_deg = 6.0;     ///< standard deviation of the root angle and of the fan
  double fan_deg = 25.0;             ///< lashes lean towards the nearer canthus by up to this
  int segments = 6;                  ///< round linear segments per lash
};

struct Eyelash {
  Lid lid = Lid::upper;
  Hair hair;
};

/// The lashes of both lids. Lash k of a lid draws its random numbers from its own PCG32
/// stream keyed by (seed, lid, k), so the same seed gives the same lashes and another seed
/// other ones, whatever else changes.
std::vector<Eyelash> make_eyelashes(const EyelashParameters& params, const Eyelids& lids,
                                    std::uint64_t seed);

}  // namespace eyeray::model
