// Eyelashes as they grow (issue 16, item 2): the lash curve against its definition (the
// closed-form circular arc at curl_onset 1, an independent fine quadrature otherwise); every
// generated lash's shape against the curve of its draws (all pairwise vertex distances:
// the shape up to a rigid motion) and its root's place along the margin against the draw;
// the draws against the distributions they were drawn from (Kolmogorov-Smirnov: position
// along the margin, length, curl, root angle and fan; chi-square: rows and clump sizes);
// clumping gathers each clump's tips by exactly (1 - clumping) about their mean; mascara.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "eyeray/model/eyelashes.hpp"
#include "eyeray/scene/scene.hpp"
#include "statistics.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace model = eyeray::model;
namespace scene = eyeray::scene;
namespace stats = eyeray::test_statistics;
constexpr double pi = 3.14159265358979323846;

scene::Scene make_default_face() {
  return eyeray::test_support::make_scene(R"({"camera": {"position_mm": [0, -20, 45], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 4, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": [0, 0, 1000]}},
    "leds": [{"position_mm": [-12, -20, 40], "radius_mm": 0.5}],
    "eyelids": {}})");
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Independent of eyelash_curve_point: the midpoint rule on 200 000 steps.
Vec2 curve_by_midpoints(double l, double length, double a0, double curl, double onset) {
  constexpr int steps = 200000;
  Vec2 p = Vec2::Zero();
  const double h = l / steps;
  for (int i = 0; i < steps; ++i) {
    const double a = -a0 + curl * std::pow((i + 0.5) * h / length, onset);
    p += h * Vec2(std::cos(a), std::sin(a));
  }
  return p;
}

TEST(EyelashGrowth, CurveAgainstItsDefinition) {
  // curl_onset 1: a circular arc of curvature curl / length, in closed form.
  for (const double curl : {0.3, 1.2, -0.8, 3.0}) {
    const double length = 9.0, a0 = 0.1;
    const double kappa = curl / length;
    for (const double l : {0.7, 4.5, 9.0}) {
      const double a1 = -a0 + kappa * l;
      const Vec2 exact((std::sin(a1) - std::sin(-a0)) / kappa, (std::cos(-a0) - std::cos(a1)) / kappa);
      EXPECT_LT((model::eyelash_curve_point(l, length, a0, curl, 1.0) - exact).norm(), 1e-10) << curl << " " << l;
    }
  }
  // Other onsets: against the fine midpoint rule (its own error is about 1e-11 mm here).
  for (const double onset : {1.3, 1.6, 2.5, 4.0})
    for (const double l : {1.0, 6.0, 9.0}) {
      const Vec2 a = model::eyelash_curve_point(l, 9.0, 0.08, 0.9, onset);
      const Vec2 b = curve_by_midpoints(l, 9.0, 0.08, 0.9, onset);
      EXPECT_LT((a - b).norm(), 1e-9) << onset << " " << l;
    }
  // The arc length of the curve is l: the direction is a unit vector (a fine polyline).
  double polyline = 0.0;
  Vec2 prev = Vec2::Zero();
  for (int i = 1; i <= 20000; ++i) {
    const Vec2 p = model::eyelash_curve_point(9.0 * i / 20000, 9.0, 0.08, 1.4, 1.6);
    polyline += (p - prev).norm();
    prev = p;
  }
  EXPECT_NEAR(polyline, 9.0, 1e-6);
}

// Each generated lash (clumping off) against its draws: the pairwise distances of its
// vertices are those of the curve at l_i = length i / segments (so its shape is the curve's,
// up to a rigid motion), it is planar, its radii taper linearly, and its root lies at the
// margin's azimuth of its drawn position s.
TEST(EyelashGrowth, GeneratedLashesFollowTheirDraws) {
  const auto s = make_default_face();
  model::EyelashParameters p = *s.eyelashes;
  p.upper.clumping = p.lower.clumping = 0.0;
  const model::Eyelids lids(*s.eyelids, s.eye);
  const auto lashes = model::make_eyelashes(p, lids, 3);
  ASSERT_EQ(lashes.size(), static_cast<std::size_t>(p.upper.count + p.lower.count));
  const double phi_n = lids.nasal_canthus_azimuth(), phi_t = lids.temporal_canthus_azimuth();
  double worst_distance = 0.0, worst_plane = 0.0, worst_s = 0.0;
  for (const auto& lash : lashes) {
    const auto& d = lash.draw;
    const auto& v = lash.hair.points;
    ASSERT_EQ(v.size(), static_cast<std::size_t>(p.segments + 1));
    std::vector<Vec2> c;
    for (int i = 0; i <= p.segments; ++i)
      c.push_back(model::eyelash_curve_point(d.length_mm * i / p.segments, d.length_mm, d.root_angle_rad, d.curl_rad,
                                             p.curl_onset));
    for (std::size_t i = 0; i < v.size(); ++i)
      for (std::size_t j = i + 1; j < v.size(); ++j)
        worst_distance = std::max(worst_distance, std::abs((v[i] - v[j]).norm() - (c[i] - c[j]).norm()));
    const Vec3 normal = (v[1] - v[0]).cross(v.back() - v[0]).normalized();
    for (const auto& q : v) worst_plane = std::max(worst_plane, std::abs((q - v[0]).dot(normal)));
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double t = static_cast<double>(i) / p.segments;
      EXPECT_NEAR(lash.hair.radii_mm[i], d.root_radius_mm + t * (d.tip_radius_mm - d.root_radius_mm), 1e-15);
    }
    EXPECT_NEAR(d.tip_radius_mm, p.tip_fraction * d.root_radius_mm, 1e-15);
    const Vec3 r = v[0] - s.eye.eyeball_centre_world();
    const double phi = std::atan2(r.x(), r.z());
    worst_s = std::max(worst_s, std::abs(2.0 * (phi - phi_n) / (phi_t - phi_n) - 1.0 - d.s));
    // The length as drawn: the row's, shortened towards the canthi, times its factor.
    const auto& row = lash.lid == model::Lid::upper ? p.upper : p.lower;
    const double taper = d.s < 0.0 ? 0.45 : 0.3;
    EXPECT_NEAR(d.length_mm, row.length_mm * (1.0 - taper * d.s * d.s) * d.length_factor, 1e-12);
  }
  std::cout << "worst pairwise distance error " << worst_distance << " mm, out of plane " << worst_plane
            << " mm, root position error " << worst_s << "\n";
  EXPECT_LT(worst_distance, 1e-9);
  EXPECT_LT(worst_plane, 1e-9);
  EXPECT_LT(worst_s, 1e-9);
}

// The draws of 12 seeds against the distributions they come from. 16 tests at p > 1e-4 each:
// a false failure with probability below 0.2 %.
TEST(EyelashGrowth, DrawsFollowTheirDistributions) {
  const auto sc = make_default_face();
  const model::EyelashParameters p = *sc.eyelashes;
  const model::Eyelids lids(*sc.eyelids, sc.eye);
  struct Pool {
    std::vector<double> s, length, curl, root, fan;
    std::vector<double> rows;
  };
  std::map<model::Lid, Pool> pool;
  for (std::uint64_t seed = 100; seed < 112; ++seed) {
    std::map<model::Lid, int> count;
    for (const auto& lash : model::make_eyelashes(p, lids, seed)) {
      auto& q = pool[lash.lid];
      const auto& row = lash.lid == model::Lid::upper ? p.upper : p.lower;
      ++count[lash.lid];
      q.s.push_back(lash.draw.s);
      q.length.push_back(lash.draw.length_factor);
      q.curl.push_back(lash.draw.curl_factor);
      q.root.push_back(lash.draw.root_angle_rad * 180.0 / pi - row.root_angle_deg);
      q.fan.push_back(lash.draw.fan_rad * 180.0 / pi - p.fan_deg * lash.draw.s);
      q.rows.resize(static_cast<std::size_t>(row.rows), 0.0);
      q.rows[static_cast<std::size_t>(lash.draw.row)] += 1.0;
      EXPECT_NEAR(lash.draw.curl_rad, row.curl_deg * pi / 180.0 * lash.draw.curl_factor, 1e-12);
    }
    EXPECT_EQ(count[model::Lid::upper], p.upper.count);
    EXPECT_EQ(count[model::Lid::lower], p.lower.count);
  }
  // Position: density proportional to 1 - d s^2 on [-0.95, 0.95].
  const double a = 0.95, d = p.middle_density;
  auto position_cdf = [&](double s) {
    auto f = [&](double x) { return (x + a) - d * (x * x * x + a * a * a) / 3.0; };
    return std::clamp(f(s) / f(a), 0.0, 1.0);
  };
  // A factor 1 + spread N(0, 1) clamped to [0.4, 1.6]: atoms at both ends.
  auto clamped = [](double spread) {
    auto below = [spread](double x) { return x <= 0.4 ? 0.0 : x > 1.6 ? 1.0 : normal_cdf((x - 1.0) / spread); };
    auto at_or_below = [spread](double x) { return x < 0.4 ? 0.0 : x >= 1.6 ? 1.0 : normal_cdf((x - 1.0) / spread); };
    return std::make_pair(std::function<double(double)>(at_or_below), std::function<double(double)>(below));
  };
  const auto [length_cdf, length_below] = clamped(p.length_spread);
  const auto [curl_cdf, curl_below] = clamped(p.curl_spread);
  auto angle_cdf = [&](double x) { return normal_cdf(x / p.angle_spread_deg); };
  for (auto& [lid, q] : pool) {
    const char* name = lid == model::Lid::upper ? "upper" : "lower";
    const double ps = stats::ks_p(q.s, position_cdf), pl = stats::ks_p(q.length, length_cdf, length_below),
                 pc = stats::ks_p(q.curl, curl_cdf, curl_below), pr = stats::ks_p(q.root, angle_cdf),
                 pf = stats::ks_p(q.fan, angle_cdf);
    const double n = static_cast<double>(q.s.size());
    const double prow = stats::chi_square_p(q.rows, std::vector<double>(q.rows.size(), 1.0 / q.rows.size()), n);
    std::cout << name << ": KS p position " << ps << ", length " << pl << ", curl " << pc << ", root angle " << pr
              << ", fan " << pf << "; rows chi-square p " << prow << "\n";
    for (const double pv : {ps, pl, pc, pr, pf}) EXPECT_GT(pv, 1e-4) << name;
    if (q.rows.size() > 1) {
      EXPECT_GT(prow, 1e-4) << name;
    }
    // The stratified positions are denser at the middle: the middle third holds more lashes.
    const auto middle = std::count_if(q.s.begin(), q.s.end(), [](double s) { return std::abs(s) < 1.0 / 3.0; });
    EXPECT_GT(middle, n / 3.0 * 1.05) << name;
  }
}

// Clumps: runs of 1 + Poisson(clump_size - 1) neighbouring lashes (chi-square over 40 seeds;
// the last, truncated clump of each lid left out); clumping moves each vertex at t = i /
// segments by clumping t^2 towards its clump's mean tip, so the tips end (1 - clumping) as
// far from that mean (which stays), and the roots stay.
TEST(EyelashGrowth, ClumpsFollowTheirDistributionAndGatherTheTips) {
  const auto sc = make_default_face();
  const model::Eyelids lids(*sc.eyelids, sc.eye);
  model::EyelashParameters loose = *sc.eyelashes;
  loose.upper.clumping = loose.lower.clumping = 0.0;
  std::map<model::Lid, std::vector<double>> size_counts;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const auto tight = model::make_eyelashes(*sc.eyelashes, lids, seed);
    const auto free = model::make_eyelashes(loose, lids, seed);
    ASSERT_EQ(tight.size(), free.size());
    std::map<std::pair<int, int>, std::pair<Vec3, int>> mean_tip;  // (lid, clump) -> sum, members
    for (const auto& l : free) {
      auto [it, inserted] = mean_tip.try_emplace({static_cast<int>(l.lid), l.draw.clump}, Vec3::Zero(), 0);
      auto& m = it->second;
      m.first += l.hair.points.back();
      ++m.second;
    }
    for (int lid = 0; lid < 2; ++lid) {
      int last = -1;
      for (const auto& [key, m] : mean_tip)
        if (key.first == lid) last = std::max(last, key.second);
      auto& counts = size_counts[lid == 0 ? model::Lid::upper : model::Lid::lower];
      for (const auto& [key, m] : mean_tip) {
        if (key.first != lid || key.second == last) continue;
        if (counts.size() < 40) counts.resize(40, 0.0);
        counts[static_cast<std::size_t>(std::min(m.second, 39))] += 1.0;
      }
    }
    for (std::size_t k = 0; k < free.size(); ++k) {
      const auto& a = free[k];
      const auto& b = tight[k];
      ASSERT_EQ(a.draw.clump, b.draw.clump);
      const double c = a.lid == model::Lid::upper ? sc.eyelashes->upper.clumping : sc.eyelashes->lower.clumping;
      const auto& m = mean_tip[{static_cast<int>(a.lid), a.draw.clump}];
      const Vec3 centre = m.first / m.second;
      EXPECT_EQ(a.hair.points.front(), b.hair.points.front());
      EXPECT_LT(((b.hair.points.back() - centre) - (1.0 - c) * (a.hair.points.back() - centre)).norm(), 1e-12);
    }
  }
  for (auto& [lid, counts] : size_counts) {
    const double mean = (lid == model::Lid::upper ? sc.eyelashes->upper.clump_size : sc.eyelashes->lower.clump_size) - 1.0;
    std::vector<double> prob(counts.size(), 0.0);
    double total = 0.0;
    for (std::size_t k = 1; k < counts.size(); ++k) {
      prob[k] = std::exp(-mean + (k - 1) * std::log(mean) - std::lgamma(static_cast<double>(k)));
      total += counts[k];
    }
    const double pv = stats::chi_square_p(counts, prob, total);
    std::cout << (lid == model::Lid::upper ? "upper" : "lower") << ": " << total << " clumps, chi-square p " << pv << "\n";
    EXPECT_GT(pv, 1e-4);
  }
}

// Mascara: the same lashes (same draws), every radius 1.5 x, the taper no finer than 0.6,
// and larger clumps whose tips gather more.
TEST(EyelashGrowth, MascaraThickensAndGathers) {
  const auto sc = make_default_face();
  const model::Eyelids lids(*sc.eyelids, sc.eye);
  model::EyelashParameters coated = *sc.eyelashes;
  coated.mascara = true;
  double spread_bare = 0.0, spread_coated = 0.0;
  std::size_t clumps_bare = 0, clumps_coated = 0;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    const auto bare = model::make_eyelashes(*sc.eyelashes, lids, seed);
    const auto with = model::make_eyelashes(coated, lids, seed);
    ASSERT_EQ(bare.size(), with.size());
    for (std::size_t k = 0; k < bare.size(); ++k) {
      EXPECT_NEAR(with[k].draw.root_radius_mm, model::mascara_thickening * bare[k].draw.root_radius_mm, 1e-15);
      EXPECT_NEAR(with[k].draw.tip_radius_mm, 0.6 * with[k].draw.root_radius_mm, 1e-15);
      EXPECT_EQ(with[k].draw.length_mm, bare[k].draw.length_mm);
      spread_bare += (bare[k].hair.points.back() - bare[(k + 1) % bare.size()].hair.points.back()).norm();
      spread_coated += (with[k].hair.points.back() - with[(k + 1) % with.size()].hair.points.back()).norm();
    }
    clumps_bare += static_cast<std::size_t>(bare.back().draw.clump + 1);
    clumps_coated += static_cast<std::size_t>(with.back().draw.clump + 1);
  }
  EXPECT_LT(clumps_coated, clumps_bare);   // fewer, larger clumps
  EXPECT_LT(spread_coated, spread_bare);   // neighbouring tips closer together
}

}  // namespace
