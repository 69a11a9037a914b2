// Touching balls by a hierarchical hash grid (see sphere_overlaps.hpp; Ericson 2005, 7.2.3).
//
// Why the work is bounded. A ball of radius r lives on level k, cell side s = 2^k, with
// s/4 < r <= s/2. Two disjoint balls of one level have centres more than s/2 apart; a cell split
// into 4 x 4 x 4 sub-cubes of side s/4 (diagonal 0.43 s < s/2) holds at most one such centre
// in each, so a cell of a list without overlaps holds at most 64 balls of its level. A ball
// tested against a level at least as coarse as its own (s_k >= 2r) can touch only balls whose
// centres lie within r + s_k/2 <= s_k of its own per axis: at most 3 cells per axis. Each ball
// therefore costs at most (levels) x 27 x 64 tests, and a cell holding more than 64 balls is
// itself the proof of an overlap, found among its first 65 balls.
#include "eyeray/core/sphere_overlaps.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <unordered_map>

namespace eyeray::core {

namespace {

constexpr std::size_t most_disjoint_per_cell = 64;

struct CellKey {
  int level;
  std::int64_t x, y, z;
  bool operator==(const CellKey& o) const { return level == o.level && x == o.x && y == o.y && z == o.z; }
};

struct CellKeyHash {
  std::size_t operator()(const CellKey& k) const {
    // Large odd multipliers (from splitmix64 / xxhash) mix the four integers.
    std::uint64_t h = static_cast<std::uint64_t>(k.level) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(k.x) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.y) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x27D4EB2F165667C5ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 31));
  }
};

/// The level k with 2^k / 4 < r <= 2^k / 2.
int level_of(double radius) {
  int e = 0;
  const double m = std::frexp(radius, &e);  // radius = m 2^e, m in [0.5, 1)
  return m == 0.5 ? e : e + 1;
}

bool touch(const Ball& a, const Ball& b) { return !((a.centre - b.centre).norm() > a.radius + b.radius); }

}  // namespace

BallOverlaps overlapping_balls(const std::vector<Ball>& balls, std::size_t most_pairs) {
  BallOverlaps result;
  for (const Ball& b : balls)
    if (!(b.radius > 0.0) || !std::isfinite(b.radius) || !b.centre.allFinite())
      throw std::invalid_argument("overlapping_balls: every radius must be positive and finite, every centre finite");
  if (balls.size() < 2) return result;

  // Cell indices must fit in 64 bits: levels finer than (extent / 2^60) are merged into that
  // level. Such a level loses the 64-per-cell bound (its balls may be far smaller than its
  // cells), so the crowded-cell shortcut is not taken there; the result stays exact.
  double extent = 0.0;
  for (const Ball& b : balls) extent = std::max({extent, b.centre.cwiseAbs().maxCoeff() + b.radius});
  const int finest_level = level_of(std::max(extent, 1e-300)) - 60;

  std::vector<int> level(balls.size());
  std::map<int, bool> level_packed;  // level -> no ball merged into it from a finer level
  for (std::size_t i = 0; i < balls.size(); ++i) {
    const int natural = level_of(balls[i].radius);
    level[i] = std::max(natural, finest_level);
    auto [it, inserted] = level_packed.emplace(level[i], true);
    if (natural < finest_level) it->second = false;
  }

  auto cell_of = [](const Vec3& p, int k, int axis) {
    return static_cast<std::int64_t>(std::floor(std::ldexp(p[axis], -k)));
  };
  std::unordered_map<CellKey, std::vector<std::size_t>, CellKeyHash> cells;
  cells.reserve(balls.size());
  for (std::size_t i = 0; i < balls.size(); ++i) {
    const int k = level[i];
    cells[{k, cell_of(balls[i].centre, k, 0), cell_of(balls[i].centre, k, 1), cell_of(balls[i].centre, k, 2)}]
        .push_back(i);
  }

  // Each pair is found once (below), so the count of pairs found is exact until the cap.
  auto add = [&](std::size_t a, std::size_t b) {
    result.pairs.emplace_back(std::max(a, b), std::min(a, b));
    if (result.pairs.size() >= most_pairs) result.truncated = true;
  };
  auto sorted = [&]() {
    std::sort(result.pairs.begin(), result.pairs.end());
    result.pairs.erase(std::unique(result.pairs.begin(), result.pairs.end()), result.pairs.end());
    return result;
  };

  // A crowded cell proves an overlap: report those among its first 65 balls and stop.
  for (const auto& [key, members] : cells) {
    if (members.size() <= most_disjoint_per_cell || !level_packed.at(key.level)) continue;
    for (std::size_t u = 0; u <= most_disjoint_per_cell && result.pairs.size() < most_pairs; ++u)
      for (std::size_t v = 0; v < u && result.pairs.size() < most_pairs; ++v)
        if (touch(balls[members[u]], balls[members[v]])) add(members[u], members[v]);
    result.truncated = true;
    if (result.pairs.size() >= most_pairs) break;
  }
  if (result.truncated) return sorted();

  // Every pair from its finer ball (or, on one level, from its lower index), so once.
  for (std::size_t a = 0; a < balls.size() && !result.truncated; ++a) {
    const Ball& ball = balls[a];
    for (auto it = level_packed.lower_bound(level[a]); it != level_packed.end(); ++it) {
      const int k = it->first;
      const double side = std::ldexp(1.0, k);
      // Slack against round-off in the cell bounds; a wider search only costs tests.
      const double reach = (ball.radius + 0.5 * side) * (1.0 + 1e-9);
      std::int64_t lo[3], hi[3];
      for (int axis = 0; axis < 3; ++axis) {
        lo[axis] = static_cast<std::int64_t>(std::floor(std::ldexp(ball.centre[axis] - reach, -k)));
        hi[axis] = static_cast<std::int64_t>(std::floor(std::ldexp(ball.centre[axis] + reach, -k)));
      }
      for (std::int64_t x = lo[0]; x <= hi[0]; ++x)
        for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
          for (std::int64_t z = lo[2]; z <= hi[2]; ++z) {
            const auto found = cells.find({k, x, y, z});
            if (found == cells.end()) continue;
            for (const std::size_t b : found->second) {
              if (b == a || (k == level[a] && b < a)) continue;
              if (touch(ball, balls[b])) add(a, b);
              if (result.truncated) return sorted();
            }
          }
    }
  }
  return sorted();
}

}  // namespace eyeray::core
