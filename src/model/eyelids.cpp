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
  const double t = params_.thickness_mm;
  const double theta_m = margin_elevation(lid, phi);
  const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + params_.gap_mm;
  const double theta = theta_m + bulge * 0.5 * t * std::sin(psi) / rho_m;
  const Vec3 d = direction_world(phi, theta);
  MarginPoint m;
  m.point = eye_->eyeball_centre_world() + (eye_extent_mm(d) + params_.gap_mm + 0.5 * t * (1.0 + std::cos(psi))) * d;
  m.radial = d;
  m.up = eye_->rotation_world_from_head() *
         Vec3(-std::sin(phi) * std::sin(theta), std::cos(theta), -std::cos(phi) * std::sin(theta));
  m.normal = (std::cos(psi) * m.radial + bulge * std::sin(psi) * m.up).normalized();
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
    // The rounded margin: a half circle of diameter t from the outer to the inner surface,
    // bulging along the elevation away from the lid, laid on the eye's own extent in each of
    // its directions so that it clears the eye like the surfaces (over the cornea's bulge
    // too): radial offset t/2 (1 + cos psi) above the inner surface, t/2 sin psi along it.
    const double rho_m = eye_extent_mm(direction_world(phi, theta_m)) + params_.gap_mm;
    for (int k = 1; k < tube; ++k) {
      const double psi = core::pi * k / tube;  // 0: outer, pi: inner
      const double theta = theta_m + bulge * 0.5 * t * std::sin(psi) / rho_m;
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

}  // namespace eyeray::model
