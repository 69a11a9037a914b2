// Eyelashes as curling, tapering hairs on the lid margins (see eyelashes.hpp).
#include "eyeray/model/eyelashes.hpp"

#include <algorithm>
#include <cmath>

#include "eyeray/core/rng.hpp"

namespace eyeray::model {

using core::Vec3;

namespace {

/// A standard normal deviate (Box-Muller; u1 in (0, 1]).
double normal_deviate(core::Pcg32& rng) {
  const double u1 = 1.0 - rng.next_double();
  const double u2 = rng.next_double();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * core::pi * u2);
}

/// A factor 1 + spread N(0, 1), kept within [0.4, 1.6].
double spread_factor(core::Pcg32& rng, double spread) {
  return std::clamp(1.0 + spread * normal_deviate(rng), 0.4, 1.6);
}

constexpr std::uint64_t lash_stream_tag = 0x6c61736865730000ull;  // "lashes"

}  // namespace

std::vector<Eyelash> make_eyelashes(const EyelashParameters& p, const Eyelids& lids,
                                    std::uint64_t seed) {
  std::vector<Eyelash> lashes;
  const double phi_n = lids.nasal_canthus_azimuth(), phi_t = lids.temporal_canthus_azimuth();
  for (const Lid lid : {Lid::upper, Lid::lower}) {
    const EyelashRow& row = lid == Lid::upper ? p.upper : p.lower;
    // Away from the fissure: up for the upper lid, down for the lower.
    const double away = lid == Lid::upper ? 1.0 : -1.0;
    for (int k = 0; k < row.count; ++k) {
      core::Pcg32 rng(seed, lash_stream_tag + (lid == Lid::upper ? 0 : 1), static_cast<std::uint64_t>(k), 0);
      // Position along the margin: evenly spaced in s in [-0.95, 0.95], jittered by half a
      // spacing; root in one of the rows across the anterior margin.
      const double spacing = 1.9 / row.count;
      const double s = std::clamp(-0.95 + spacing * (k + 0.5) + spacing * (rng.next_double() - 0.5), -0.95, 0.95);
      const double phi = phi_n + 0.5 * (s + 1.0) * (phi_t - phi_n);
      const double psi = core::pi * (0.2 + 0.2 * rng.next_double());
      const Eyelids::MarginPoint m = lids.margin_tube(lid, phi, psi);
      // Shorter towards the canthi (most at the inner one).
      const double taper_to_canthus = s < 0.0 ? 0.45 : 0.3;
      const double length = row.length_mm * (1.0 - taper_to_canthus * s * s) * spread_factor(rng, p.length_spread);
      const double thickness = spread_factor(rng, p.thickness_spread);
      const double r_root = row.root_radius_mm * thickness, r_tip = r_root * p.tip_fraction;
      const double curl = core::deg_to_rad(row.curl_deg) * spread_factor(rng, p.curl_spread);
      const double root_angle = core::deg_to_rad(row.root_angle_deg + p.angle_spread_deg * normal_deviate(rng));
      // The arc's plane: the radial direction and the lid's "away" direction, leaned about
      // the radial towards the nearer canthus (a fan) with some scatter.
      const double fan = core::deg_to_rad(p.fan_deg * s + p.angle_spread_deg * normal_deviate(rng));
      const Vec3 along = m.radial.cross(m.up).normalized();  // along the margin
      // `along` (radial x up) points to -x: towards the temporal canthus (+s) of a right eye,
      // whose nasal canthus is at +x, and towards the nasal one of a left eye.
      const double side = lids.nasal_canthus_azimuth() > 0.0 ? 1.0 : -1.0;
      const Vec3 lift = (away * std::cos(fan) * m.up + side * std::sin(fan) * along).normalized();
      // Root buried 1.5 root radii under the margin's surface, so its end sphere is hidden.
      const Vec3 root = m.point - 1.5 * r_root * m.normal;
      // Direction angle alpha(l) = -root_angle + kappa l from the radial towards `lift`
      // (the root leans towards the fissure, the arc turns away from it); the position is the
      // integral of (cos alpha, sin alpha).
      const double kappa = curl / length;
      Eyelash lash;
      lash.lid = lid;
      const int n = std::max(1, p.segments);
      for (int i = 0; i <= n; ++i) {
        const double l = length * i / n;
        const double a0 = -root_angle, a1 = -root_angle + kappa * l;
        double x, y;
        if (std::abs(kappa * l) < 1e-9) {
          x = l * std::cos(a0);
          y = l * std::sin(a0);
        } else {
          x = (std::sin(a1) - std::sin(a0)) / kappa;
          y = (std::cos(a0) - std::cos(a1)) / kappa;
        }
        lash.hair.points.push_back(root + x * m.radial + y * lift);
        lash.hair.radii_mm.push_back(r_root + (r_tip - r_root) * static_cast<double>(i) / n);
      }
      lashes.push_back(std::move(lash));
    }
  }
  return lashes;
}

}  // namespace eyeray::model
