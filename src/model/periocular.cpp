// The periocular skin's height field and the caruncle (see periocular.hpp).
#include "eyeray/model/periocular.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace eyeray::model {

using core::smoothstep;
using core::Vec3;

PeriocularSkin::PeriocularSkin(const PeriocularParameters& params, const Eyelids& lids, const Eye& eye,
                               const HeadShape* head, const Vec3& eye_in_head_mm)
    : params_(params), lids_(&lids), eye_(&eye), head_(head), eye_in_head_(eye_in_head_mm) {
  nasal_sign_ = eye.parameters().side == EyeSide::right ? 1.0 : -1.0;
  centre_ = eye.eyeball_centre_world();
  shell_radius_mm_ = eye.geometry().eyeball_radius_mm + lids.parameters().gap_mm + lids.parameters().thickness_mm;
}

double PeriocularSkin::fissure_distance_mm(double u, double v, double* opening_mm) const {
  // Signed distance (mm, on the sphere of the margins: the lids' inner surface over the
  // eyeball, where the margins and canthi lie) of the point below (u, v) into the open
  // fissure: positive between the margins, negative under the lids; beyond the canthi, minus
  // the distance to the nearer canthus. `opening_mm`: the fissure's height there (0 beyond
  // the canthi).
  const double R = eye_->geometry().eyeball_radius_mm + lids_->parameters().gap_mm;
  if (opening_mm) *opening_mm = 0.0;
  const double x = nasal_sign_ * u;
  const double rho = std::hypot(x, v);
  if (rho >= R) return -R;
  const double phi = std::atan2(x, std::sqrt(R * R - rho * rho));
  const double theta = std::asin(v / R);
  const double phi_n = lids_->nasal_canthus_azimuth(), phi_t = lids_->temporal_canthus_azimuth();
  const double lo = std::min(phi_n, phi_t), hi = std::max(phi_n, phi_t);
  if (phi < lo || phi > hi) {
    const double phi_c = phi < lo ? lo : hi;
    const double theta_c = lids_->margin_elevation(Lid::upper, phi_c);
    return -R * std::hypot(phi - phi_c, theta - theta_c);
  }
  const double up = lids_->margin_elevation(Lid::upper, phi), down = lids_->margin_elevation(Lid::lower, phi);
  if (opening_mm) *opening_mm = R * (up - down);
  return R * std::min(theta - down, up - theta);
}

PeriocularSkin::Extent PeriocularSkin::extent() const {
  const double h = params_.half_width_mm;
  if (head_) {
    // The head's height field on this side: from the midline to the head's side.
    return {params_.midline_mm - head_->x_extent_mm(), params_.midline_mm, head_->y_min_mm() - eye_in_head_.y(),
            head_->y_max_mm() - eye_in_head_.y()};
  }
  return {-h, params_.clip_at_midline ? params_.midline_mm : std::max(h, params_.midline_mm + 10.0), -h, h};
}

double PeriocularSkin::face_shape(double u, double v) const {
  const auto& p = params_;
  const double brow = p.brow_prominence_mm * std::exp(-std::pow((v - p.brow_height_mm) / 5.0, 2)) *
                      (1.0 - 0.5 * smoothstep(-5.0, -30.0, u));
  const double nose = p.nose_bridge_mm * smoothstep(10.0, p.midline_mm, u) * (1.0 - smoothstep(15.0, 30.0, v));
  const double cheek = p.cheek_prominence_mm * std::exp(-std::pow((v + 22.0) / 9.0, 2) - std::pow((u + 2.0) / 16.0, 2));
  const double temple = p.temple_recess_mm * smoothstep(-10.0, -38.0, u);
  const double face = p.base_depth_mm + brow + nose + cheek - temple;
  if (!head_) return face;
  // With a head: its face shape there, from this one (head frame, then back to the eye's).
  const auto z = head_->face_z(eye_in_head_.x() + nasal_sign_ * u, eye_in_head_.y() + v, eye_in_head_.z() + face);
  return z ? *z - eye_in_head_.z() : std::numeric_limits<double>::quiet_NaN();
}

double PeriocularSkin::depth(double u, double v) const {
  const auto& p = params_;
  const double face = face_shape(u, v);
  if (std::isnan(face)) return face;
  // The lid shell, and the face raised smoothly above it (a soft maximum with 1 mm of
  // rounding). Beyond the shell's equator the raise falls away steeply (continuously), so
  // that the face far from the eye keeps its own shape.
  const double R = shell_radius_mm_;
  const double rho = std::hypot(u, v);
  const double shell = std::sqrt(std::max(0.0, R * R - rho * rho));
  const double a = face, b = (rho < R ? shell : -10.0 * (rho - R)) + 0.3;
  const double raised = 0.5 * (a + b + std::sqrt((a - b) * (a - b) + 1.0));
  // Blends: out of the fissure onto the shell, then from the shell to the face.
  const double au = u >= 0.0 ? p.junction_nasal_mm : p.junction_temporal_mm;
  const double av = v >= 0.0 ? p.junction_up_mm : p.junction_down_mm;
  const double e = std::hypot(u / au, v / av);
  // Near the hole over the fissure (see mesh()) the skin stays under the shell whatever the
  // junction says, so that the hole's rim always lies inside the lids: the face's blend is
  // held off until 2 mm beyond the rim (the rim itself being one grid cell wide).
  double opening = 0.0;
  const double into = fissure_distance_mm(u, v, &opening);
  const double rim = (opening > 0.0 ? -1.5 : -0.5) - p.resolution_mm;
  const double w_face = smoothstep(1.0, 1.15, e) * smoothstep(rim, rim - 2.0, into);
  return (1.0 - w_face) * (shell - 0.15) + w_face * raised;
}

bool PeriocularSkin::behind(const Vec3& p_world) const {
  const Vec3 local = eye_->rotation_world_from_head().transpose() * (p_world - centre_);
  const double u = nasal_sign_ * local.x(), v = local.y();
  const Extent e = extent();
  if (u < e.u_min || u > e.u_max || v < e.v_min || v > e.v_max) return false;
  const double z = depth(u, v);
  if (std::isnan(z) || local.z() > z) return false;
  // With a head: behind the face but in front of the body (inside the body is the body's
  // own test); a point behind the body's front is not behind the skin.
  if (!head_) return true;
  const auto body = head_->body_front_z(eye_in_head_.x() + nasal_sign_ * u, eye_in_head_.y() + v);
  return !body || eye_in_head_.z() + local.z() >= *body;
}

TriangleMesh PeriocularSkin::mesh() const {
  const double step = params_.resolution_mm;
  const Extent e = extent();
  const double u_min = e.u_min, u_max = e.u_max, v_min = e.v_min, v_max = e.v_max;
  // The grid's lines: uniform; with a head, the spacing grows from the resolution within
  // 20 mm of the eye by 5 % of the distance beyond, to at most 2.5 times it (the face far
  // from the eye is smooth and seen from afar).
  auto lines = [&](double lo, double hi) {
    std::vector<double> t;
    if (!head_) {
      const int n = std::max(2, static_cast<int>(std::ceil((hi - lo) / step)) + 1);
      for (int i = 0; i < n; ++i) t.push_back(lo + (hi - lo) * i / (n - 1));
      return t;
    }
    auto spacing = [&](double x) { return std::min(2.5 * step, step + 0.05 * std::max(0.0, std::abs(x) - 20.0)); };
    std::vector<double> up{0.0}, down;
    while (up.back() < hi) up.push_back(std::min(hi, up.back() + spacing(up.back())));
    down.push_back(0.0);
    while (down.back() > lo) down.push_back(std::max(lo, down.back() - spacing(down.back())));
    for (auto it = down.rbegin(); it != down.rend(); ++it)
      if (*it >= lo && *it < 0.0) t.push_back(*it);
    for (const double x : up)
      if (x >= lo && x <= hi) t.push_back(x);
    if (t.front() > lo) t.insert(t.begin(), lo);
    if (t.back() < hi) t.push_back(hi);
    return t;
  };
  const std::vector<double> us = lines(u_min, u_max), vs = lines(v_min, v_max);
  const int nu = static_cast<int>(us.size()), nv = static_cast<int>(vs.size());
  TriangleMesh m;
  m.positions.reserve(static_cast<std::size_t>(nu) * nv);
  std::vector<char> keep(static_cast<std::size_t>(nu) * nv);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double u = us[i], v = vs[j];
      const double z = depth(u, v);
      // No skin where a head's body does not reach (beyond its outline, hidden in it).
      keep[j * nu + i] = !std::isnan(z);
      m.positions.push_back(centre_ + eye_->rotation_world_from_head() * Vec3(nasal_sign_ * u, v, keep[j * nu + i] ? z : 0.0));
    }
  // Vertices over the open fissure and within 1.5 mm of it (on the sphere of the margins)
  // are left out with their triangles: skin there would stand in front of the eye. Under the
  // lids the skin lies 0.15 mm inside the shell, so the hole's rim lies inside the lids'
  // bodies and does not show.
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double u = us[i], v = vs[j];
      double opening = 0.0;
      const double into = fissure_distance_mm(u, v, &opening);
      // Beyond the canthi (opening 0) the hole reaches only 0.5 mm: there the lids' margins
      // meet, and a wider hole would reach the junction, where the skin rises out of the lid
      // shell, and open a window onto the space between shell and skin.
      keep[j * nu + i] = keep[j * nu + i] && into <= (opening > 0.0 ? -1.5 : -0.5);
    }
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i + 1 < nu; ++i) {
      const int a = j * nu + i, b = a + 1, c = a + nu, d = c + 1;
      if (!(keep[a] && keep[b] && keep[c] && keep[d])) continue;
      m.triangles.push_back({a, b, d});
      m.triangles.push_back({a, d, c});
    }
  // Facing the head's +z (out of the face); u runs along -x for a left eye, which flips the
  // winding.
  if (m.triangles.empty()) throw std::invalid_argument("PeriocularSkin::mesh: no skin outside the fissure");
  const Vec3 n0 = (m.positions[m.triangles[0][1]] - m.positions[m.triangles[0][0]])
                      .cross(m.positions[m.triangles[0][2]] - m.positions[m.triangles[0][0]]);
  if (n0.dot(eye_->rotation_world_from_head().col(2)) < 0.0)
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  m.normals.assign(m.positions.size(), Vec3::Zero());
  for (const auto& t : m.triangles) {
    const Vec3 n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
    for (const int v : t) m.normals[v] += n;
  }
  for (auto& n : m.normals) n = n.norm() > 0.0 ? Vec3(n.normalized()) : Vec3::UnitZ();  // unused vertices: any unit
  m.parts.assign(m.triangles.size(), MeshPart::skin);
  return m;
}

TriangleMesh PeriocularSkin::caruncle_mesh() const {
  TriangleMesh m;
  if (!params_.caruncle) return m;
  // In the fissure, 6 % of its length from the inner canthus, midway between the margins,
  // its centre 0.4 mm outside the eye's surface: an ellipsoid of semi-axes 1.6 mm along the
  // fissure, 1.1 mm across it and 0.8 mm radially.
  const double phi_n = lids_->nasal_canthus_azimuth(), phi_t = lids_->temporal_canthus_azimuth();
  const double phi = phi_n + 0.06 * (phi_t - phi_n);
  const double theta = 0.5 * (lids_->margin_elevation(Lid::upper, phi) + lids_->margin_elevation(Lid::lower, phi));
  const Vec3 radial = lids_->direction_world(phi, theta);
  const Vec3 up = eye_->rotation_world_from_head() *
                  Vec3(-std::sin(phi) * std::sin(theta), std::cos(theta), -std::cos(phi) * std::sin(theta));
  const Vec3 along = radial.cross(up);
  const Vec3 centre = centre_ + (lids_->eye_extent_mm(radial) + 0.4) * radial;
  constexpr int rings = 12, sectors = 24;
  const double a = 1.6, b = 1.1, c = 0.8;
  for (int i = 0; i <= rings; ++i) {
    const double t = core::pi * i / rings;  // from the +radial pole
    for (int j = 0; j < sectors; ++j) {
      const double s = 2.0 * core::pi * j / sectors;
      const Vec3 unit(std::sin(t) * std::cos(s), std::sin(t) * std::sin(s), std::cos(t));
      m.positions.push_back(centre + a * unit.x() * along + b * unit.y() * up + c * unit.z() * radial);
      // The ellipsoid's normal: the gradient of the implicit form.
      m.normals.push_back((unit.x() / a * along + unit.y() / b * up + unit.z() / c * radial).normalized());
    }
  }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < sectors; ++j) {
      const int j1 = (j + 1) % sectors;
      const int p = i * sectors + j, q = i * sectors + j1, r = (i + 1) * sectors + j, s = (i + 1) * sectors + j1;
      if (i > 0) m.triangles.push_back({p, r, q});
      if (i + 1 < rings) m.triangles.push_back({q, r, s});
    }
  // Outward: flip when the first triangle's normal points to the centre.
  const auto& t0 = m.triangles.front();
  const Vec3 n0 = (m.positions[t0[1]] - m.positions[t0[0]]).cross(m.positions[t0[2]] - m.positions[t0[0]]);
  if (n0.dot(m.positions[t0[0]] - centre) < 0.0)
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  m.parts.assign(m.triangles.size(), MeshPart::skin);
  return m;
}

}  // namespace eyeray::model
