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
  /// True when a cell held more balls than disjoint balls of its level can fill (so the list
  /// overlaps somewhere) and the search stopped at the overlaps found there: `pairs` is then a
  /// non-empty subset. This bounds the work for lists where everything overlaps everything.
  bool truncated = false;
};

/// The touching or overlapping pairs of `balls` (radii > 0, finite centres).
BallOverlaps overlapping_balls(const std::vector<Ball>& balls);

}  // namespace eyeray::core
