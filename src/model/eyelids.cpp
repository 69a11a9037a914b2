// Parametric eyelids (see eyelids.hpp): margin curves, opening and closing, gaze following,
// and closed lid meshes with smooth normals.
#include "eyeray/model/eyelids.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace eyeray::model {

using core::Vec3;

Eyelids::Eyelids(const EyelidParameters& params, const Eye& eye) : params_(params), eye_(&eye) {
  const auto& g = eye.geometry();
  reference_radius_mm_ = g.eyeball_radius_mm + params.gap_mm;
  if (!(params.fissure_width_mm > 0.0 && params.fissure_width_mm < 2.0 * reference_radius_mm_))
    throw std::invalid_argument("Eyelids: the fissure must be narrower than the lid sphere");
  // The canthi: a chord of the fissure's width on the lid sphere, symmetric about forward;
  // nasal is +x for a right eye (the subject's left is +x), -x for a left eye.
  const double half_angle = std::asin(params.fissure_width_mm / (2.0 * reference_radius_mm_));
  phi_nasal_ = eye.parameters().side == EyeSide::right ? half_angle : -half_angle;
  phi_temporal_ = -phi_nasal_;
  // The outer canthus higher: the canthal line rises by the tilt across the fissure.
  half_tilt_rad_ = half_angle * std::tan(core::deg_to_rad(params.canthal_tilt_deg));
  upper_open_rad_ = std::asin(std::min(1.0, params.upper_height_mm / reference_radius_mm_));
  lower_open_rad_ = std::asin(std::min(1.0, params.lower_height_mm / reference_radius_mm_));
  closure_rad_ = std::asin(std::min(1.0, params.closure_depth_mm / reference_radius_mm_));
}

double Eyelids::s_of(double phi) const {
  return 2.0 * (phi - phi_nasal_) / (phi_temporal_ - phi_nasal_) - 1.0;
}

double Eyelids::baseline(double s) const { return s * half_tilt_rad_; }

double Eyelids::margin_elevation(Lid lid, double phi) const {
  const double s = std::clamp(s_of(phi), -1.0, 1.0);
  const double bump = 1.0 - s * s;  // 0 at the canthi, 1 at the fissure's middle
  const double v = core::deg_to_rad(eye_->vertical_deg());
  const double closed = baseline(s) - closure_rad_ * bump;
  const double open_upper = baseline(s) + (upper_open_rad_ + params_.upper_gaze_gain * v) * bump;
  const double open_lower = baseline(s) - (lower_open_rad_ - params_.lower_gaze_gain * v) * bump;
  double upper = closed + params_.upper_openness * (open_upper - closed);
  double lower = closed + params_.lower_openness * (open_lower - closed);
  if (upper < lower) upper = lower = 0.5 * (upper + lower);  // lids never cross: they meet
  return lid == Lid::upper ? upper : lower;
}

double Eyelids::eye_extent_mm(const Vec3& d) const {
  const auto& g = eye_->geometry();
  // From the rotation centre (inside the corneal sphere) the ray leaves the corneal sphere
  // once; that point is the cornea where it lies outside the eyeball sphere.
  const Vec3 to_k = eye_->cornea_centre_world() - eye_->eyeball_centre_world();
  const double b = d.dot(to_k);
  const double disc = b * b - (to_k.squaredNorm() - g.cornea_radius_mm * g.cornea_radius_mm);
  double extent = g.eyeball_radius_mm;
  if (disc >= 0.0) extent = std::max(extent, b + std::sqrt(disc));
  return extent;
}

Vec3 Eyelids::margin_point_world(Lid lid, double phi) const {
  const Vec3 d = direction_world(phi, margin_elevation(lid, phi));
  return eye_->eyeball_centre_world() + (eye_extent_mm(d) + params_.gap_mm) * d;
}

Eyelids::MarginPoint Eyelids::margin_tube(Lid lid, double phi, double psi) const {
  const double bulge = lid == Lid::upper ? -1.0 : 1.0;
  const double a = 0.5 * params_.thickness_mm, b = params_.margin_bulge_mm;
  const double theta_m = margin_elevation(lid, phi);
  const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + params_.gap_mm;
  const double theta = theta_m + bulge * b * std::sin(psi) / rho_m;
  const Vec3 d = direction_world(phi, theta);
  MarginPoint m;
  m.point = eye_->eyeball_centre_world() + (eye_extent_mm(d) + params_.gap_mm + a * (1.0 + std::cos(psi))) * d;
  m.radial = d;
  m.up = eye_->rotation_world_from_head() *
         Vec3(-std::sin(phi) * std::sin(theta), std::cos(theta), -std::cos(phi) * std::sin(theta));
  // The half ellipse (b sin psi, a cos psi) has the outward normal along (a sin psi, b cos psi).
  m.normal = (b * std::cos(psi) * m.radial + bulge * a * std::sin(psi) * m.up).normalized();
  return m;
}

TriangleMesh Eyelids::mesh(Lid lid, int columns, int rows) const {
  if (columns < 2 || rows < 2) throw std::invalid_argument("Eyelids::mesh: too few columns or rows");
  const double extent = core::deg_to_rad(params_.extent_deg);
  const double far = lid == Lid::upper ? extent : -extent;  // the lid's far edge elevation
  const double bulge = lid == Lid::upper ? -1.0 : 1.0;      // the margin bulges into the fissure
  const Vec3 c = eye_->eyeball_centre_world();
  const double t = params_.thickness_mm;
  constexpr int tube = 8;  // segments of the rounded margin
  // Each column is a closed profile in its azimuth plane: the outer skin from the far edge
  // to the margin, around the rounded margin, the inner surface back to the far edge.
  TriangleMesh m;
  int profile = 0;
  for (int i = 0; i < columns; ++i) {
    const double phi = -extent + 2.0 * extent * i / (columns - 1);
    const double theta_m = margin_elevation(lid, phi);
    std::vector<Vec3> ring;
    auto at = [&](double theta, double offset) {
      const Vec3 d = direction_world(phi, theta);
      return Vec3(c + (eye_extent_mm(d) + params_.gap_mm + offset) * d);
    };
    for (int j = 0; j < rows; ++j) {  // outer, far -> margin
      const double theta = far + (theta_m - far) * j / (rows - 1);
      ring.push_back(at(theta, t));
    }
    // The margin: a half ellipse from the outer to the inner surface, bulging along the
    // elevation away from the lid, laid on the eye's own extent in each of its directions so
    // that it clears the eye like the surfaces (over the cornea's bulge too): radial offset
    // t/2 (1 + cos psi) above the inner surface, margin_bulge sin psi along it.
    const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + params_.gap_mm;
    for (int k = 1; k < tube; ++k) {
      const double psi = core::pi * k / tube;  // 0: outer, pi: inner
      const double theta = theta_m + bulge * params_.margin_bulge_mm * std::sin(psi) / rho_m;
      ring.push_back(at(theta, 0.5 * t * (1.0 + std::cos(psi))));
    }
    for (int j = rows - 1; j >= 0; --j) {  // inner, margin -> far
      const double theta = far + (theta_m - far) * j / (rows - 1);
      ring.push_back(at(theta, 0.0));
    }
    profile = static_cast<int>(ring.size());
    m.positions.insert(m.positions.end(), ring.begin(), ring.end());
  }
  // Strips between neighbouring columns, oriented so that the normals point out of the body
  // of the lid (checked below by the signed volume, and by the tests).
  for (int i = 0; i + 1 < columns; ++i)
    for (int k = 0; k < profile; ++k) {
      const int a = i * profile + k, b = i * profile + (k + 1) % profile;
      const int a2 = a + profile, b2 = b + profile;
      m.triangles.push_back({a, a2, b});
      m.triangles.push_back({b, a2, b2});
      // Profile edges rows-1 .. rows-1+tube run around the rounded margin.
      const MeshPart part = k >= rows - 1 && k < rows - 1 + tube ? MeshPart::lid_margin : MeshPart::skin;
      m.parts.push_back(part);
      m.parts.push_back(part);
    }
  // Caps at the first and last column, in the column's plane: quads between the outer and the
  // inner vertex at each elevation, and a fan over the rounded margin's half circle. Listed
  // along the profile's order for the first column (opposite to the strips' edges there),
  // reversed for the last, so that every edge is met once in each direction.
  const int margin_outer = rows - 1, margin_inner = rows - 1 + tube;  // profile indices
  auto inner_at = [&](int j) { return rows - 1 + tube + (rows - 1 - j); };
  for (const int i : {0, columns - 1}) {
    const int base = i * profile;
    std::vector<std::array<int, 3>> cap;
    for (int j = 0; j + 1 < rows; ++j) {
      cap.push_back({base + j, base + j + 1, base + inner_at(j + 1)});
      cap.push_back({base + j, base + inner_at(j + 1), base + inner_at(j)});
    }
    for (int k = margin_outer + 1; k < margin_inner; ++k)
      cap.push_back({base + margin_outer, base + k, base + k + 1});
    for (auto tri : cap) {
      if (i != 0) std::swap(tri[1], tri[2]);
      m.triangles.push_back(tri);
      m.parts.push_back(MeshPart::skin);
    }
  }
  // Orientation: flip everything if the enclosed signed volume is negative.
  double volume = 0.0;
  for (const auto& tri : m.triangles)
    volume += m.positions[tri[0]].dot(m.positions[tri[1]].cross(m.positions[tri[2]])) / 6.0;
  if (volume < 0.0)
    for (auto& tri : m.triangles) std::swap(tri[1], tri[2]);
  // Smooth normals: area-weighted face normals averaged at each vertex.
  m.normals.assign(m.positions.size(), Vec3::Zero());
  for (const auto& tri : m.triangles) {
    const Vec3 n = (m.positions[tri[1]] - m.positions[tri[0]]).cross(m.positions[tri[2]] - m.positions[tri[0]]);
    for (const int v : tri) m.normals[v] += n;
  }
  for (auto& n : m.normals) {
    const double len = n.norm();
    n = len > 0.0 ? Vec3(n / len) : Vec3::UnitZ();
  }
  return m;
}

// ---- The tear meniscus (see eyelids.hpp and docs/eyelids.md#tear-meniscus) ----

double Eyelids::clear_aperture_mm(double phi) const {
  // Between the two margins' inner points, as an arc on the lid shell, less the two
  // margins' bulges into the fissure.
  const double gap_rad = margin_elevation(Lid::upper, phi) - margin_elevation(Lid::lower, phi);
  return gap_rad * reference_radius_mm_ - 2.0 * params_.margin_bulge_mm;
}

double Eyelids::meniscus_s_end(Lid, double sign) const {
  // The largest |s| (up to 0.95) where the clear aperture exceeds both menisci's reach
  // (2 h(s)) by 0.1 mm; the aperture falls monotonically from the middle (it is the bump 1 - s^2
  // times the middle's, plus the canthal line's tilt, which is the same for both margins).
  // At least 0.02: with (nearly) closed lids the strip shrinks to a short piece at the
  // fissure's middle, hidden between the closed lids, rather than vanishing, so that a blink
  // keeps the same meshes (a scene in motion needs the same triangles at every key).
  constexpr double s_least = 0.02;
  const double h0 = params_.tear_meniscus_height_mm;
  auto fits = [&](double s) {
    const double phi = phi_nasal_ + 0.5 * (s + 1.0) * (phi_temporal_ - phi_nasal_);
    return clear_aperture_mm(phi) >= 2.0 * h0 * (1.0 - s * s) + 0.1;
  };
  if (!fits(0.0)) return s_least;
  double lo = 0.0, hi = 0.95;
  if (fits(sign * hi)) return hi;
  for (int it = 0; it < 50; ++it) {
    const double mid = 0.5 * (lo + hi);
    (fits(sign * mid) ? lo : hi) = mid;
  }
  return std::max(lo, s_least);
}

bool Eyelids::has_meniscus(Lid) const {
  return params_.tear_meniscus && params_.tear_meniscus_height_mm > 0.0;
}

std::array<double, 2> Eyelids::meniscus_phi_range(Lid lid) const {
  const double s0 = -meniscus_s_end(lid, -1.0), s1 = meniscus_s_end(lid, 1.0);
  auto phi = [&](double s) { return phi_nasal_ + 0.5 * (s + 1.0) * (phi_temporal_ - phi_nasal_); };
  return {phi(s0), phi(s1)};
}

double meniscus_fillet_psi(double a, double b, double g, double h) {
  // In the column plane, x along the eye from the margin's inner point into the fissure and
  // y up from the eye (locally a line): the margin is P(psi) = (b sin psi, g + a (1 + cos psi))
  // with the outward unit normal N(psi) along (a sin psi, b cos psi). The flat fillet is the
  // circle tangent to the eye's line at E = (b + h, 0), centre C = (b + h, rho), externally
  // tangent to the margin: C = P(psi) + rho N(psi). Its y component gives rho(psi) = (g + a
  // (1 + cos psi)) / (1 - N_y); the x component F(psi) = b sin psi + rho N_x - (b + h) falls
  // from +infinity as psi -> 0 (rho grows without bound) to -(b + h) as psi -> pi, and is
  // found by bisection. For b = a (a round margin) this is the circle's closed form.
  auto f = [&](double psi) {
    const double nx = a * std::sin(psi), ny = b * std::cos(psi), len = std::hypot(nx, ny);
    const double rho = (g + a * (1.0 + std::cos(psi))) / (1.0 - ny / len);
    return b * std::sin(psi) + rho * nx / len - (b + h);
  };
  double lo = 1e-9, hi = core::pi;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Eyelids::MeniscusProfile Eyelids::meniscus_profile(Lid lid, double phi) const {
  const double bulge = lid == Lid::upper ? -1.0 : 1.0;
  const double a = 0.5 * params_.thickness_mm, b = params_.margin_bulge_mm, g = params_.gap_mm;
  const double s = std::clamp(s_of(phi), -1.0, 1.0);
  MeniscusProfile p;
  p.height_mm = params_.tear_meniscus_height_mm * (1.0 - s * s);
  const double h = p.height_mm;
  p.psi_lid = meniscus_fillet_psi(a, b, g, h);
  const double theta_m = margin_elevation(lid, phi);
  const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + g;
  const double theta_e = theta_m + bulge * (b + h) / rho_m;
  const Vec3 c = eye_->eyeball_centre_world();
  const Vec3 d = direction_world(phi, theta_e);
  const double r_e = eye_extent_mm(d);
  p.eye_contact = c + r_e * d;
  // The eye's in-plane outward normal at E: the trace P(theta) = r(theta) d(theta) has the
  // tangent r' d + r d_theta, so the normal is (r d - r' d_theta) / |.|. r' exactly: 0 on the
  // eyeball sphere; on the cornea r = b + sqrt(b^2 - (|k|^2 - r_k^2)) with b = d . k (k the
  // corneal centre from the eyeball's), so r' = b' (1 + b / sqrt(.)) with b' = d_theta . k.
  const Vec3 d_theta = eye_->rotation_world_from_head() *
                       Vec3(-std::sin(phi) * std::sin(theta_e), std::cos(theta_e), -std::cos(phi) * std::sin(theta_e));
  double r_prime = 0.0;
  {
    const auto& geo = eye_->geometry();
    const Vec3 to_k = eye_->cornea_centre_world() - c;
    const double b = d.dot(to_k);
    const double disc = b * b - (to_k.squaredNorm() - geo.cornea_radius_mm * geo.cornea_radius_mm);
    if (disc > 0.0 && b + std::sqrt(disc) > geo.eyeball_radius_mm) r_prime = d_theta.dot(to_k) * (1.0 + b / std::sqrt(disc));
  }
  const Vec3 n_e = (r_e * d - r_prime * d_theta).normalized();
  p.lid_contact = margin_tube(lid, phi, p.psi_lid).point;
  // The circle through M tangent to the eye at E: C = E + R n_e with |C - M| = R.
  const Vec3 em = p.lid_contact - p.eye_contact;
  p.radius_mm = em.squaredNorm() / (2.0 * em.dot(n_e));
  p.centre = p.eye_contact + p.radius_mm * n_e;
  p.a1 = -n_e;
  // a2: in the column plane, perpendicular to a1, on M's side.
  const Vec3 w = d.cross(d_theta).normalized();  // the column plane's normal
  p.a2 = w.cross(p.a1).normalized();
  const Vec3 cm = p.lid_contact - p.centre;
  if (cm.dot(p.a2) < 0.0) p.a2 = -p.a2;
  p.sweep_rad = std::atan2(cm.dot(p.a2), cm.dot(p.a1));
  return p;
}

Eyelids::MeniscusPoint Eyelids::meniscus_surface(Lid lid, double phi, double v) const {
  auto at = [&](double ph) {
    const MeniscusProfile p = meniscus_profile(lid, ph);
    const double alpha = v * p.sweep_rad;
    return std::pair{p, Vec3(p.centre + p.radius_mm * (std::cos(alpha) * p.a1 + std::sin(alpha) * p.a2))};
  };
  const auto [p, point] = at(phi);
  MeniscusPoint m;
  m.point = point;
  const double alpha = v * p.sweep_rad;
  m.d_v = p.radius_mm * p.sweep_rad * (-std::sin(alpha) * p.a1 + std::cos(alpha) * p.a2);
  // d_phi: the fourth-order central difference of S (step 1e-4 rad: truncation ~1e-16
  // relative, rounding ~1e-11; S has no finite difference of its own).
  constexpr double step = 1e-4;
  m.d_phi = (8.0 * (at(phi + step).second - at(phi - step).second) - (at(phi + 2.0 * step).second - at(phi - 2.0 * step).second)) /
            (12.0 * step);
  Vec3 n = m.d_phi.cross(m.d_v);
  if (n.dot(p.centre - point) < 0.0) n = -n;  // out of the fluid: towards the arc's centre
  m.normal = n.normalized();
  return m;
}

TriangleMesh Eyelids::meniscus_mesh(Lid lid, int columns, int arc_segments) const {
  TriangleMesh m;
  if (columns < 2 || arc_segments < 2) throw std::invalid_argument("Eyelids::meniscus_mesh: too few columns or segments");
  if (!has_meniscus(lid)) return m;
  const auto range = meniscus_phi_range(lid);
  const Vec3 c = eye_->eyeball_centre_world();
  // The contact surface on the eye: 5 um off it (its chords sag 0.2 um); the one on the lid:
  // 30 um inside it.
  constexpr double lift_mm = 5e-3, sink_mm = 3e-2;
  constexpr int tube_segments = 6, eye_segments = 8;
  std::vector<bool> on_free_surface;
  int profile = 0;
  for (int i = 0; i < columns; ++i) {
    const double phi = range[0] + (range[1] - range[0]) * i / (columns - 1);
    const MeniscusProfile p = meniscus_profile(lid, phi);
    std::vector<Vec3> ring;
    std::vector<Vec3> ring_normals;
    // The free surface, E to M, with its parametric normals.
    for (int k = 0; k <= arc_segments; ++k) {
      const MeniscusPoint s = meniscus_surface(lid, phi, static_cast<double>(k) / arc_segments);
      ring.push_back(s.point);
      ring_normals.push_back(s.normal);
    }
    // On the tube, from M (excluded) to its inner point, 30 um into the lid: beyond the lid
    // mesh's chords (its 8-segment margin lies up to 17 um inside the exact tube), so that the
    // lid's own surface is what a ray meets there, never this one.
    for (int j = 1; j <= tube_segments; ++j) {
      const double psi = p.psi_lid + (core::pi - p.psi_lid) * j / tube_segments;
      const MarginPoint t = margin_tube(lid, phi, psi);
      ring.push_back(t.point - sink_mm * t.normal);
      ring_normals.push_back(Vec3::Zero());
    }
    // Down the radial wall under the lid's inner point, then along the eye back towards E
    // (excluded), 5 um off the eye.
    const double theta_m = margin_elevation(lid, phi);
    const double bulge = lid == Lid::upper ? -1.0 : 1.0;
    const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + params_.gap_mm;
    const double span = (params_.margin_bulge_mm + p.height_mm) / rho_m;  // theta_E - theta_m, in the bulge's sense
    for (int l = 0; l < eye_segments; ++l) {
      const double theta = theta_m + bulge * span * l / eye_segments;
      const Vec3 d = direction_world(phi, theta);
      ring.push_back(c + (eye_extent_mm(d) + lift_mm) * d);
      ring_normals.push_back(Vec3::Zero());
    }
    profile = static_cast<int>(ring.size());
    m.positions.insert(m.positions.end(), ring.begin(), ring.end());
    m.normals.insert(m.normals.end(), ring_normals.begin(), ring_normals.end());
  }
  for (int i = 0; i + 1 < columns; ++i)
    for (int k = 0; k < profile; ++k) {
      const int a = i * profile + k, b = i * profile + (k + 1) % profile;
      m.triangles.push_back({a, a + profile, b});
      m.triangles.push_back({b, a + profile, b + profile});
    }
  // Caps in the end columns' planes: zip the free surface (E .. M, ring 0 .. K) with the rest
  // of the ring walked backwards from E (ring 0, n - 1, .. K), both running from E to M.
  const int k_m = arc_segments;
  for (const int i : {0, columns - 1}) {
    const int base = i * profile;
    std::vector<int> upper_side, lower_side;
    for (int k = 0; k <= k_m; ++k) upper_side.push_back(base + k);
    lower_side.push_back(base);
    for (int k = profile - 1; k >= k_m; --k) lower_side.push_back(base + k);
    std::vector<std::array<int, 3>> cap;
    std::size_t ia = 0, ib = 0;
    while (ia + 1 < upper_side.size() || ib + 1 < lower_side.size()) {
      const double fa = static_cast<double>(ia + 1) / (upper_side.size() - 1);
      const double fb = static_cast<double>(ib + 1) / (lower_side.size() - 1);
      if (ib + 1 >= lower_side.size() || (ia + 1 < upper_side.size() && fa <= fb)) {
        cap.push_back({upper_side[ia], upper_side[ia + 1], lower_side[ib]});
        ++ia;
      } else {
        cap.push_back({upper_side[ia], lower_side[ib + 1], lower_side[ib]});
        ++ib;
      }
    }
    for (auto tri : cap) {
      // The zip's first and last steps meet E and M from both sides: no triangle there.
      if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
      if (i != 0) std::swap(tri[1], tri[2]);
      m.triangles.push_back(tri);
    }
  }
  double volume = 0.0;
  for (const auto& tri : m.triangles)
    volume += m.positions[tri[0]].dot(m.positions[tri[1]].cross(m.positions[tri[2]])) / 6.0;
  if (volume < 0.0)
    for (auto& tri : m.triangles) std::swap(tri[1], tri[2]);
  m.parts.assign(m.triangles.size(), MeshPart::tear_meniscus);
  // Normals: the free surface's parametric ones; elsewhere area-weighted face normals.
  std::vector<Vec3> accumulated(m.positions.size(), Vec3::Zero());
  for (const auto& tri : m.triangles) {
    const Vec3 n = (m.positions[tri[1]] - m.positions[tri[0]]).cross(m.positions[tri[2]] - m.positions[tri[0]]);
    for (const int v : tri) accumulated[v] += n;
  }
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    if (m.normals[v].squaredNorm() > 0.0) continue;
    const double len = accumulated[v].norm();
    m.normals[v] = len > 0.0 ? Vec3(accumulated[v] / len) : Vec3::UnitZ();
  }
  return m;
}

}  // namespace eyeray::model
