// The touching-balls search (core/sphere_overlaps.hpp) against the pairwise test it replaces,
// on random lists of every kind a scene can hold: even radii, radii over five decades, exact
// touching, clusters, and lists where everything overlaps (the search's shortcut).
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <stdexcept>

#include "eyeray/core/sphere_overlaps.hpp"

namespace {

using eyeray::core::Ball;
using eyeray::core::overlapping_balls;
using eyeray::core::Vec3;
using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;

/// The independent reference: every pair, i > j, in order.
Pairs brute_force(const std::vector<Ball>& balls) {
  Pairs pairs;
  for (std::size_t i = 0; i < balls.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (!((balls[i].centre - balls[j].centre).norm() > balls[i].radius + balls[j].radius)) pairs.emplace_back(i, j);
  return pairs;
}

std::vector<Ball> random_balls(std::mt19937_64& rng, std::size_t n, double box_mm, double r_lo, double r_hi,
                               bool log_radii) {
  std::uniform_real_distribution<double> pos(-box_mm, box_mm);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Ball> balls;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = u(rng);
    const double r = log_radii ? r_lo * std::pow(r_hi / r_lo, t) : r_lo + (r_hi - r_lo) * t;
    balls.push_back({Vec3(pos(rng), pos(rng), pos(rng)), r});
  }
  return balls;
}

TEST(BallOverlaps, MatchesEveryPairTestOnRandomLists) {
  std::mt19937_64 rng(20261221);
  int lists_with_overlaps = 0, crowded = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 50 + 20 * trial;
    const bool log_radii = trial % 2 == 1;
    // Boxes from dense (many overlaps) to sparse (none), radii 0.001-50 mm on the odd trials.
    const double box = 20.0 + 40.0 * (trial % 5);
    auto balls = random_balls(rng, n, box, log_radii ? 1e-3 : 0.5, log_radii ? 50.0 : 3.0, log_radii);
    const auto expected = brute_force(balls);
    const auto found = overlapping_balls(balls, std::numeric_limits<std::size_t>::max());
    if (found.truncated) {
      // A crowded cell: a non-empty subset of the true pairs.
      ++crowded;
      ASSERT_FALSE(found.pairs.empty()) << "trial " << trial;
      for (const auto& pair : found.pairs)
        EXPECT_TRUE(std::binary_search(expected.begin(), expected.end(), pair)) << "trial " << trial;
      continue;
    }
    EXPECT_EQ(found.pairs, expected) << "trial " << trial << " (" << n << " balls)";
    lists_with_overlaps += !expected.empty();
  }
  EXPECT_GT(lists_with_overlaps, 10);  // the comparison saw overlaps, not only empty lists
  EXPECT_LT(crowded, 20);              // and was exact on most lists
}

TEST(BallOverlaps, ExactTouchingCountsAndNearMissesDoNot) {
  // Radii and offsets exact in binary, across cell boundaries of every level.
  std::vector<Ball> balls;
  for (int i = 0; i < 40; ++i) {
    const double r = std::ldexp(1.0, i % 7 - 3);
    const Vec3 c(8.0 * i - 0.5, 1.0 - 0.25 * i, 0.125 * i);
    balls.push_back({c, r});
    balls.push_back({c + Vec3(2.0 * r, 0, 0), r});                           // touching: |d| = r + r
    balls.push_back({c + Vec3(0, 0, 2.0 * r + std::ldexp(r, -40)), r});   // just apart
  }
  const auto found = overlapping_balls(balls);
  EXPECT_EQ(found.pairs, brute_force(balls));
  EXPECT_GE(found.pairs.size(), 40u);
}

TEST(BallOverlaps, FarCoordinatesAndTinyBalls) {
  // Centres far out (1e5 mm) with 1e-3 mm balls: the cell indices must not overflow or merge.
  std::mt19937_64 rng(7);
  auto balls = random_balls(rng, 300, 2.0, 1e-3, 1e-2, true);
  for (auto& b : balls) b.centre += Vec3(1e5, -1e5, 1e5);
  balls.push_back({Vec3(-1e5, 1e5, -1e5), 50.0});
  balls.push_back(balls.front());  // one certain overlap
  EXPECT_EQ(overlapping_balls(balls).pairs, brute_force(balls));
}

TEST(BallOverlaps, CrowdedListsStopAtTrueOverlaps) {
  // 5000 identical balls (12.5 million overlapping pairs): a non-empty subset, all real.
  std::vector<Ball> balls(5000, Ball{Vec3(1, 2, 3), 1.0});
  balls.push_back({Vec3(100, 0, 0), 1.0});
  const auto found = overlapping_balls(balls);
  EXPECT_TRUE(found.truncated);
  ASSERT_FALSE(found.pairs.empty());
  for (const auto& [i, j] : found.pairs) {
    EXPECT_GT(i, j);
    EXPECT_FALSE((balls[i].centre - balls[j].centre).norm() > balls[i].radius + balls[j].radius);
  }
}

TEST(BallOverlaps, DisjointGridIsEmpty) {
  // 100 000 balls on a 1 mm lattice with radius 0.49 mm: no pair, and a pairwise test would
  // take 5e9 tests (the old check took minutes); this runs in milliseconds.
  std::vector<Ball> balls;
  for (int x = 0; x < 50; ++x)
    for (int y = 0; y < 50; ++y)
      for (int z = 0; z < 40; ++z) balls.push_back({Vec3(x, y, z + 100.0), 0.49});
  const auto found = overlapping_balls(balls);
  EXPECT_FALSE(found.truncated);
  EXPECT_TRUE(found.pairs.empty());
}

TEST(BallOverlaps, TheCapBoundsPairsOnEveryLevel) {
  // Balls of 60 levels stacked over one point (each cell within its level's 64, so no
  // crowded-cell shortcut): every pair overlaps; the search stops at the cap.
  std::vector<Ball> balls;
  for (int k = -50; k < 10; ++k)
    for (int n = 0; n < 64; ++n) {
      const double r = 0.75 * std::ldexp(1.0, k - 1);
      balls.push_back({Vec3((n % 2 ? 0.1 : -0.1) * r, (n / 2 % 2 ? 0.1 : -0.1) * r, (n / 4 % 2 ? 0.1 : -0.1) * r), r});
    }
  const auto found = overlapping_balls(balls, 500);
  EXPECT_TRUE(found.truncated);
  EXPECT_EQ(found.pairs.size(), 500u);
  // Tiny balls merged into the finest level (radius 1e-20 beside a centre 1e5 away): the
  // same, and the pairs are real.
  std::vector<Ball> tiny(20000, Ball{Vec3(3, 4, 5), 1e-20});
  tiny.push_back({Vec3(1e5, 0, 0), 1.0});
  const auto merged = overlapping_balls(tiny);
  EXPECT_TRUE(merged.truncated);
  EXPECT_EQ(merged.pairs.size(), 1000u);
  for (const auto& [i, j] : merged.pairs) EXPECT_LT(i, 20000u);
}

TEST(BallOverlaps, InvalidBallsAreRefused) {
  const Vec3 o = Vec3::Zero();
  EXPECT_THROW(overlapping_balls({Ball{o, 0.0}, Ball{o, 1.0}}), std::invalid_argument);
  EXPECT_THROW(overlapping_balls({Ball{o, -1.0}}), std::invalid_argument);
  EXPECT_THROW(overlapping_balls({Ball{o, std::numeric_limits<double>::infinity()}}), std::invalid_argument);
  EXPECT_THROW(overlapping_balls({Ball{Vec3(std::nan(""), 0, 0), 1.0}}), std::invalid_argument);
}

TEST(BallOverlaps, ShortLists) {
  EXPECT_TRUE(overlapping_balls({}).pairs.empty());
  EXPECT_TRUE(overlapping_balls({Ball{Vec3::Zero(), 1.0}}).pairs.empty());
  EXPECT_EQ(overlapping_balls({Ball{Vec3::Zero(), 1.0}, Ball{Vec3(1, 0, 0), 1.0}}).pairs,
            (Pairs{{1, 0}}));
}

}  // namespace
