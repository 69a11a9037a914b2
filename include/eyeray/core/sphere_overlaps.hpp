// Which balls of a list touch or overlap, found in O(n log r) with a hierarchical grid instead
// of testing every pair (a scene may list 10^5 LEDs; the pairwise test took minutes).
// Method: each ball goes to the grid level whose cell side s is the power of two with
// s/4 < r <= s/2 (Mirtich's hierarchical hash grid, as in Ericson, Real-Time Collision
// Detection, 2005, sec. 7.2.3); a pair is tested from its smaller ball, in the 3 x 3 x 3 cells
// of each coarser level that can hold a ball touching it.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "eyeray/core/math.hpp"

namespace eyeray::core {

struct Ball {
  Vec3 centre;
  double radius;
};

struct BallOverlaps {
  /// Pairs (i, j) with i > j whose balls touch or overlap (|c_i - c_j| <= r_i + r_j), sorted by
  /// i, then j. Complete unless `truncated`.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  /// True when `pairs` is a non-empty subset: the search stopped at `most_pairs` pairs, or when
  /// a cell held more balls than disjoint balls of its level can fill (so the list overlaps
  /// there), at the overlaps found in that cell. This bounds the work and the memory for lists
  /// where everything overlaps everything.
  bool truncated = false;
};

/// The touching or overlapping pairs of `balls`, at most `most_pairs` of them. Throws
/// std::invalid_argument for a radius that is not positive and finite or a centre that is
/// not finite.
BallOverlaps overlapping_balls(const std::vector<Ball>& balls, std::size_t most_pairs = 1000);

}  // namespace eyeray::core
