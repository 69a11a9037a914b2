// Eyelashes as curling, tapering, clumping hairs on the lid margins (see eyelashes.hpp and
// docs/eyelids.md#eyelashes).
#include "eyeray/model/eyelashes.hpp"

#include <algorithm>
#include <cmath>

#include "eyeray/core/rng.hpp"

namespace eyeray::model {

using core::Vec3;

namespace {

/// A factor 1 + spread N(0, 1), kept within [0.4, 1.6].
double spread_factor(double deviate, double spread) { return std::clamp(1.0 + spread * deviate, 0.4, 1.6); }

double normal_deviate(core::Pcg32& rng) {
  const std::uint32_t a = rng.next_uint();
  return eyelash_normal_deviate(a, rng.next_uint());
}

/// A Poisson deviate of mean `mean` (< 30) by inversion of its cumulative distribution.
int poisson_deviate(core::Pcg32& rng, double mean) {
  const double u = rng.next_double();
  double p = std::exp(-mean), cumulative = p;
  int k = 0;
  while (u >= cumulative && k < 200) {
    ++k;
    p *= mean / k;
    cumulative += p;
  }
  return k;
}

constexpr std::uint64_t lash_stream_tag = 0x6c61736865730000ull;   // "lashes"
constexpr std::uint64_t clump_stream_tag = 0x636c756d70730000ull;  // "clumps"
constexpr double s_max = 0.95;                                     // roots end short of the canthi

}  // namespace

double eyelash_normal_deviate(std::uint32_t a, std::uint32_t b) {
  const double u1 = 1.0 - a * 0x1.0p-32;  // in (0, 1]
  const double u2 = b * 0x1.0p-32;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * core::pi * u2);
}

double eyelash_position(double u, double d) {
  // F(s) = (s + a) - d (s^3 + a^3) / 3, over its total; increasing since 1 - d s^2 > 0.
  auto cumulative = [d](double s) { return (s + s_max) - d * (s * s * s + s_max * s_max * s_max) / 3.0; };
  const double target = std::clamp(u, 0.0, 1.0) * cumulative(s_max);
  double lo = -s_max, hi = s_max;
  for (int i = 0; i < 64; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cumulative(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

namespace {

/// The unit direction of the curve at arc length l (eyelash_curve_point).
core::Vec2 curve_direction(double l, double length_mm, double root_angle_rad, double curl_rad, double onset) {
  const double t = std::clamp(l / length_mm, 0.0, 1.0);
  const double a = -root_angle_rad + curl_rad * std::pow(t, onset);
  return {std::cos(a), std::sin(a)};
}

/// The integral of the direction over [a, b] by composite Simpson on `panels` (even) panels;
/// from a = 0 with l = b tau^2 (dl = 2 b tau dtau), which turns the turn's power
/// (l/L)^onset into tau^(2 onset), smooth enough at the root for Simpson's order.
core::Vec2 curve_piece(double a, double b, double length_mm, double root_angle_rad, double curl_rad, double onset,
                       int panels) {
  auto integrand = [&](double x) -> core::Vec2 {
    if (a > 0.0) return curve_direction(x, length_mm, root_angle_rad, curl_rad, onset);
    return curve_direction(b * x * x, length_mm, root_angle_rad, curl_rad, onset) * (2.0 * b * x);
  };
  const double lo = a > 0.0 ? a : 0.0, hi = a > 0.0 ? b : 1.0;
  const double h = (hi - lo) / panels;
  core::Vec2 sum = integrand(lo) + integrand(hi);
  for (int i = 1; i < panels; ++i) sum += (i % 2 ? 4.0 : 2.0) * integrand(lo + i * h);
  return sum * (h / 3.0);
}

}  // namespace

core::Vec2 eyelash_curve_point(double l_mm, double length_mm, double root_angle_rad, double curl_rad, double onset) {
  // One piece from the root on 1024 panels: accurate to about 1e-12 mm (tested against a
  // fine midpoint rule and the circular arc's closed form).
  if (l_mm <= 0.0) return core::Vec2::Zero();
  return curve_piece(0.0, l_mm, length_mm, root_angle_rad, curl_rad, onset, 1024);
}

std::vector<Eyelash> make_eyelashes(const EyelashParameters& p, const Eyelids& lids, std::uint64_t seed) {
  std::vector<Eyelash> lashes;
  const double phi_n = lids.nasal_canthus_azimuth(), phi_t = lids.temporal_canthus_azimuth();
  const int n_seg = std::max(1, p.segments);
  for (const Lid lid : {Lid::upper, Lid::lower}) {
    const EyelashRow& row = lid == Lid::upper ? p.upper : p.lower;
    const std::uint64_t lid_key = lid == Lid::upper ? 0 : 1;
    // Away from the fissure: up for the upper lid, down for the lower.
    const double away = lid == Lid::upper ? 1.0 : -1.0;
    const double thickening = p.mascara ? mascara_thickening : 1.0;
    const double tip_fraction = p.mascara ? std::max(p.tip_fraction, 0.6) : p.tip_fraction;
    const double clump_size = p.mascara ? 1.5 * row.clump_size : row.clump_size;
    const double clumping = p.mascara ? std::min(1.0, row.clumping + 0.35) : row.clumping;
    // The clumps: runs of neighbouring lashes, 1 + Poisson(clump_size - 1) each.
    std::vector<int> clump_of(static_cast<std::size_t>(row.count));
    {
      core::Pcg32 rng(seed, clump_stream_tag + lid_key, 0, 0);
      int k = 0, clump = 0;
      while (k < row.count) {
        const int size = 1 + poisson_deviate(rng, std::max(0.0, clump_size - 1.0));
        for (int i = 0; i < size && k < row.count; ++i) clump_of[static_cast<std::size_t>(k++)] = clump;
        ++clump;
      }
    }
    const std::size_t first = lashes.size();
    for (int k = 0; k < row.count; ++k) {
      core::Pcg32 rng(seed, lash_stream_tag + lid_key, static_cast<std::uint64_t>(k), 0);
      EyelashDraw draw;
      // Position along the margin: stratified in the cumulative density (denser at the
      // middle), jittered within its stratum; the root in one of the rows across the
      // anterior margin (psi from 0.18 pi at the outer skin to 0.42 pi), jittered within it.
      draw.s = eyelash_position((k + rng.next_double()) / row.count, p.middle_density);
      const double phi = phi_n + 0.5 * (draw.s + 1.0) * (phi_t - phi_n);
      const int rows = std::max(1, row.rows);
      draw.row = std::min(rows - 1, static_cast<int>(rng.next_double() * rows));
      const double psi = core::pi * (0.18 + 0.24 * (draw.row + 0.25 + 0.5 * rng.next_double()) / rows);
      const Eyelids::MarginPoint m = lids.margin_tube(lid, phi, psi);
      // Shorter towards the canthi (most at the inner one).
      const double taper_to_canthus = draw.s < 0.0 ? 0.45 : 0.3;
      draw.length_factor = spread_factor(normal_deviate(rng), p.length_spread);
      draw.length_mm = row.length_mm * (1.0 - taper_to_canthus * draw.s * draw.s) * draw.length_factor;
      const double thickness = spread_factor(normal_deviate(rng), p.thickness_spread);
      draw.root_radius_mm = row.root_radius_mm * thickness * thickening;
      draw.tip_radius_mm = draw.root_radius_mm * tip_fraction;
      draw.curl_factor = spread_factor(normal_deviate(rng), p.curl_spread);
      draw.curl_rad = core::deg_to_rad(row.curl_deg) * draw.curl_factor;
      draw.root_angle_rad = core::deg_to_rad(row.root_angle_deg + p.angle_spread_deg * normal_deviate(rng));
      // The curve's plane: the radial direction and the lid's "away" direction, leaned about
      // the radial towards the nearer canthus (a fan) with some scatter.
      draw.fan_rad = core::deg_to_rad(p.fan_deg * draw.s + p.angle_spread_deg * normal_deviate(rng));
      draw.clump = clump_of[static_cast<std::size_t>(k)];
      const Vec3 along = m.radial.cross(m.up).normalized();  // along the margin
      // `along` (radial x up) points to -x: towards the temporal canthus (+s) of a right eye,
      // whose nasal canthus is at +x, and towards the nasal one of a left eye.
      const double side = lids.nasal_canthus_azimuth() > 0.0 ? 1.0 : -1.0;
      const Vec3 lift = (away * std::cos(draw.fan_rad) * m.up + side * std::sin(draw.fan_rad) * along).normalized();
      // Root buried 1.5 root radii under the margin's surface, so its end sphere is hidden.
      const Vec3 root = m.point - 1.5 * draw.root_radius_mm * m.normal;
      Eyelash lash;
      lash.lid = lid;
      lash.draw = draw;
      // The vertices at l_i = length i / segments, integrated piece by piece (64 Simpson
      // panels each; the first from the root by the substitution of curve_piece).
      core::Vec2 xy = core::Vec2::Zero();
      for (int i = 0; i <= n_seg; ++i) {
        if (i > 0)
          xy += curve_piece(draw.length_mm * (i - 1) / n_seg, draw.length_mm * i / n_seg, draw.length_mm,
                            draw.root_angle_rad, draw.curl_rad, p.curl_onset, 64);
        lash.hair.points.push_back(root + xy.x() * m.radial + xy.y() * lift);
        lash.hair.radii_mm.push_back(draw.root_radius_mm + (draw.tip_radius_mm - draw.root_radius_mm) * i / n_seg);
      }
      lashes.push_back(std::move(lash));
    }
    // Clumping: each lash's vertex at t = i / segments moves by clumping t^2 towards its
    // clump's mean tip (the roots stay; the tips gather as wet or coated lashes do).
    if (clumping > 0.0) {
      const int clumps = row.count > 0 ? clump_of.back() + 1 : 0;
      std::vector<Vec3> tip_sum(static_cast<std::size_t>(clumps), Vec3::Zero());
      std::vector<int> members(static_cast<std::size_t>(clumps), 0);
      for (std::size_t k = first; k < lashes.size(); ++k) {
        tip_sum[static_cast<std::size_t>(lashes[k].draw.clump)] += lashes[k].hair.points.back();
        ++members[static_cast<std::size_t>(lashes[k].draw.clump)];
      }
      for (std::size_t k = first; k < lashes.size(); ++k) {
        const auto c = static_cast<std::size_t>(lashes[k].draw.clump);
        const Vec3 pull = tip_sum[c] / members[c] - lashes[k].hair.points.back();
        for (int i = 1; i <= n_seg; ++i) {
          const double t = static_cast<double>(i) / n_seg;
          lashes[k].hair.points[static_cast<std::size_t>(i)] += clumping * t * t * pull;
        }
      }
    }
  }
  return lashes;
}

}  // namespace eyeray::model
