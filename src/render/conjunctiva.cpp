// The conjunctiva's vessels and the limbal band (see conjunctiva.hpp for the model). The
// network is grown on the eyeball sphere by a seeded random walk of headings in its tangent
// planes; a grid of cells near the sphere lists the segments that can reach each cell.
#include "eyeray/render/conjunctiva.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "eyeray/core/rng.hpp"

namespace eyeray::render {
namespace {

using core::Vec3;

/// Distance from p to the line through a and b where p's foot on it falls in [a, b) (one
/// segment of a chain owns each foot, so the joints are not counted twice); infinity else.
double distance_across_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (!(len2 > 0.0)) return INFINITY;
  const double t = (p - a).dot(ab) / len2;
  if (t < 0.0 || t >= 1.0) return INFINITY;
  return (p - (a + t * ab)).norm();
}

/// The unit tangent at the unit point u that points towards the optical axis (+z): the
/// direction of falling polar angle, towards the limbus.
Vec3 towards_axis(const Vec3& u) {
  const Vec3 t = Vec3::UnitZ() - u.z() * u;
  const double n = t.norm();
  return n > 1e-12 ? Vec3(t / n) : Vec3::UnitX();
}

/// The heading h turned by angle a about the unit normal u (Rodrigues, h tangent).
Vec3 turn(const Vec3& h, const Vec3& u, double a) { return std::cos(a) * h + std::sin(a) * u.cross(h); }

double normal_variate(core::Pcg32& rng) {
  // Box-Muller on two uniforms (1 - u keeps the logarithm finite).
  const double u1 = 1.0 - rng.next_double(), u2 = rng.next_double();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * core::pi * u2);
}

struct Tip {
  Vec3 u;        // unit position on the sphere
  Vec3 heading;  // unit tangent
  double radius_mm;
  int generation;
};

}  // namespace

Conjunctiva::Conjunctiva(const ConjunctivaParameters& params, const model::EyeGeometry& geometry,
                         std::vector<VesselSegment> segments)
    : eyeball_radius_mm_(geometry.eyeball_radius_mm),
      limbus_polar_rad_(std::atan2(geometry.limbus_radius_mm(), geometry.limbus_plane_z_mm())),
      band_mm_(params.limbal_band_mm),
      darkening_(params.limbal_ring_darkening),
      mu_a_(params.blood_absorption_per_mm),
      blur_mm_(params.vessel_blur_mm),
      segments_(std::move(segments)) {
  if (!(band_mm_ >= 0.0) || !(darkening_ >= 0.0 && darkening_ <= 1.0) || !(mu_a_ >= 0.0) || !(blur_mm_ >= 0.0))
    throw std::invalid_argument("Conjunctiva: a negative band, absorption or blur, or a darkening outside [0, 1]");
  build_grid();
}

Conjunctiva::Conjunctiva(const ConjunctivaParameters& params, const model::EyeGeometry& geometry)
    : Conjunctiva(params, geometry, {}) {
  if (!params.vessels || !(params.vessel_density > 0.0)) return;
  const double R = eyeball_radius_mm_;
  // Trunks start at the fornix, 80 degrees from the axis (behind the lids); they stop 0.3 mm
  // short of the limbus (the limbal arcades are finer than this model resolves).
  const double start_polar = 80.0 * core::pi / 180.0;
  const double stop_polar = limbus_polar_rad_ + 0.3 / R;
  const double step_mm = 0.25;
  const int trunks = std::max(1, static_cast<int>(std::lround(24.0 * params.vessel_density)));
  core::Pcg32 rng(params.vessel_seed, 0xc0417u, 0, 0);
  std::vector<Tip> tips;
  for (int i = 0; i < trunks; ++i) {
    // Two in three towards a canthus (the eye frame's +-x), the rest anywhere.
    double azimuth;
    if (rng.next_double() < 2.0 / 3.0) {
      azimuth = (rng.next_double() < 0.5 ? 0.0 : core::pi) + 0.6 * normal_variate(rng);
    } else {
      azimuth = 2.0 * core::pi * rng.next_double();
    }
    const Vec3 u(std::sin(start_polar) * std::cos(azimuth), std::sin(start_polar) * std::sin(azimuth),
                 std::cos(start_polar));
    const double radius = 0.5 * params.vessel_diameter_mm * (0.6 + 0.4 * rng.next_double());
    tips.push_back({u, towards_axis(u), radius, 0});
  }
  const double min_radius_mm = 0.006;
  const std::size_t most_segments = 20000;
  while (!tips.empty() && segments_.size() < most_segments) {
    Tip tip = tips.back();
    tips.pop_back();
    for (int step = 0; step < 400 && segments_.size() < most_segments; ++step) {
      // Meander: a random turn, pulled back towards the limbus.
      tip.heading = turn(tip.heading, tip.u, 0.3 * normal_variate(rng));
      tip.heading = (tip.heading + 0.2 * towards_axis(tip.u)).normalized();
      const Vec3 next_u = (tip.u + (step_mm / R) * tip.heading).normalized();
      segments_.push_back({R * tip.u, R * next_u, tip.radius_mm});
      // Keep the heading tangent at the new point.
      tip.heading = (tip.heading - tip.heading.dot(next_u) * next_u).normalized();
      tip.u = next_u;
      tip.radius_mm *= 0.992;
      if (std::acos(std::clamp(tip.u.z(), -1.0, 1.0)) < stop_polar || tip.radius_mm < min_radius_mm) break;
      // Branch: a thinner child leaves at 25-60 degrees; the parent thins.
      if (tip.generation < 4 && rng.next_double() < 0.07) {
        const double side = rng.next_double() < 0.5 ? -1.0 : 1.0;
        const double angle = side * (0.45 + 0.6 * rng.next_double());
        tips.push_back({tip.u, turn(tip.heading, tip.u, angle), 0.7 * tip.radius_mm, tip.generation + 1});
        tip.radius_mm *= 0.85;
      }
    }
  }
  build_grid();
}

void Conjunctiva::build_grid() {
  grid_.clear();
  if (segments_.empty()) return;
  // The cube [-R - 1, R + 1]^3 mm in cells of cell_mm_; a segment is listed in every cell its
  // box, grown by its radius, touches.
  const double half = eyeball_radius_mm_ + 1.0;
  cells_per_axis_ = static_cast<int>(std::ceil(2.0 * half / cell_mm_));
  grid_.assign(static_cast<std::size_t>(cells_per_axis_) * cells_per_axis_ * cells_per_axis_, {});
  auto cell_of = [&](double x) { return std::clamp(static_cast<int>(std::floor((x + half) / cell_mm_)), 0, cells_per_axis_ - 1); };
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const VesselSegment& s = segments_[i];
    const double m = reach_mm(s.radius_mm);
    const Vec3 lo = s.a.cwiseMin(s.b) - Vec3::Constant(m), hi = s.a.cwiseMax(s.b) + Vec3::Constant(m);
    for (int x = cell_of(lo.x()); x <= cell_of(hi.x()); ++x)
      for (int y = cell_of(lo.y()); y <= cell_of(hi.y()); ++y)
        for (int z = cell_of(lo.z()); z <= cell_of(hi.z()); ++z)
          grid_[(static_cast<std::size_t>(x) * cells_per_axis_ + y) * cells_per_axis_ + z].push_back(static_cast<int>(i));
  }
}

double Conjunctiva::limbal_factor(double s_mm) const {
  if (!(band_mm_ > 0.0) || s_mm >= band_mm_) return 1.0;
  const double t = std::max(0.0, s_mm) / band_mm_;
  return 1.0 - darkening_ * (1.0 - t * t * (3.0 - 2.0 * t));
}

double Conjunctiva::reach_mm(double r) const {
  return blur_mm_ > 0.0 ? 4.0 * std::sqrt(blur_mm_ * blur_mm_ + 0.25 * r * r) : r;
}

double Conjunctiva::chord_mm(double r, double d) const {
  if (!(blur_mm_ > 0.0)) return d < r ? 2.0 * std::sqrt(r * r - d * d) : 0.0;  // also d = infinity
  // The Gaussian of the chord's area pi r^2 and variance b^2 + r^2/4, cut at 4 sigma.
  const double var = blur_mm_ * blur_mm_ + 0.25 * r * r;
  if (!(d * d < 16.0 * var)) return 0.0;
  return core::pi * r * r / std::sqrt(2.0 * core::pi * var) * std::exp(-0.5 * d * d / var);
}

double Conjunctiva::vessel_chord_sum(const Vec3& p_eye, const std::vector<int>* candidates) const {
  double chords = 0.0;
  auto add = [&](const VesselSegment& s) { chords += chord_mm(s.radius_mm, distance_across_segment(p_eye, s.a, s.b)); };
  if (candidates) {
    for (const int i : *candidates) add(segments_[static_cast<std::size_t>(i)]);
  } else {
    for (const VesselSegment& s : segments_) add(s);
  }
  return chords;
}

double Conjunctiva::relative_reflectance(const Vec3& p_eye) const {
  const double polar = std::atan2(std::hypot(p_eye.x(), p_eye.y()), p_eye.z());
  double factor = limbal_factor(eyeball_radius_mm_ * (polar - limbus_polar_rad_));
  if (!grid_.empty()) {
    const double half = eyeball_radius_mm_ + 1.0;
    auto cell_of = [&](double x) { return static_cast<int>(std::floor((x + half) / cell_mm_)); };
    const int x = cell_of(p_eye.x()), y = cell_of(p_eye.y()), z = cell_of(p_eye.z());
    if (x >= 0 && y >= 0 && z >= 0 && x < cells_per_axis_ && y < cells_per_axis_ && z < cells_per_axis_) {
      const auto& cell = grid_[(static_cast<std::size_t>(x) * cells_per_axis_ + y) * cells_per_axis_ + z];
      // Both passes through the layer: T^2 = exp(-2 mu_a sum of the chords).
      if (!cell.empty()) factor *= std::exp(-2.0 * mu_a_ * vessel_chord_sum(p_eye, &cell));
    }
  }
  return factor;
}

double Conjunctiva::relative_reflectance_brute_force(const Vec3& p_eye) const {
  const double polar = std::atan2(std::hypot(p_eye.x(), p_eye.y()), p_eye.z());
  return limbal_factor(eyeball_radius_mm_ * (polar - limbus_polar_rad_)) *
         std::exp(-2.0 * mu_a_ * vessel_chord_sum(p_eye, nullptr));
}

}  // namespace eyeray::render
