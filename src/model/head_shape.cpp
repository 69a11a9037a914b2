// The procedural head's body and face shape (see head_shape.hpp). Smooth minimum and the
// ellipsoid's distance bound after I. Quilez ("smooth minimum", "ellipsoid SDF"), sphere
// tracing after Hart 1996.
#include "eyeray/model/head_shape.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

namespace eyeray::model {

using core::smoothstep;
using core::Vec3;

namespace {

/// Soft maximum with rounding k: max(a, b) where they differ by more than k, above both by
/// k/2 where they meet; smooth (C-infinity) everywhere.
double soft_max(double a, double b, double k) { return 0.5 * (a + b + std::sqrt((a - b) * (a - b) + k * k)); }
double soft_min(double a, double b, double k) { return -soft_max(-a, -b, k); }

/// Polynomial smooth minimum of two signed distances (Quilez): the union's distance with a
/// fillet of width k; below min(a, b), so sphere tracing on it stays safe.
double smooth_union(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - 0.25 * h * h * k;
}
double smooth_subtract(double a, double b, double k) { return -smooth_union(-a, b, k); }  // a minus b

/// Quilez's bound for an ellipsoid's signed distance (exact on the surface and at the centre's
/// axes, close elsewhere).
double ellipsoid_distance(const Vec3& p, const Vec3& axes) {
  const double k0 = p.cwiseQuotient(axes).norm();
  const double k1 = p.cwiseQuotient(axes.cwiseProduct(axes)).norm();
  if (k1 == 0.0) return -axes.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

/// A profile z(y) through control points (y descending), Catmull-Rom between them and
/// linear beyond the ends.
double profile(const std::vector<std::array<double, 2>>& pts, double y) {
  const std::size_t n = pts.size();
  if (y >= pts.front()[0]) {
    const double slope = (pts[1][1] - pts[0][1]) / (pts[1][0] - pts[0][0]);
    return pts[0][1] + slope * (y - pts[0][0]);
  }
  if (y <= pts.back()[0]) {
    const double slope = (pts[n - 1][1] - pts[n - 2][1]) / (pts[n - 1][0] - pts[n - 2][0]);
    return pts[n - 1][1] + slope * (y - pts[n - 1][0]);
  }
  std::size_t i = 0;
  while (!(y <= pts[i][0] && y >= pts[i + 1][0])) ++i;
  const double y0 = pts[i][0], y1 = pts[i + 1][0];
  const double t = (y - y0) / (y1 - y0);
  // Tangents in z per unit t, from the neighbours (one-sided at the ends).
  auto slope = [&](std::size_t j) {
    const std::size_t a = j == 0 ? 0 : j - 1, b = j + 1 < n ? j + 1 : n - 1;
    return (pts[b][1] - pts[a][1]) / (pts[b][0] - pts[a][0]);
  };
  const double m0 = slope(i) * (y1 - y0), m1 = slope(i + 1) * (y1 - y0);
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * pts[i][1] + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * pts[i + 1][1] +
         (t3 - t2) * m1;
}

}  // namespace

HeadShape::HeadShape(const HeadShapeParameters& params, std::vector<Vec3> eye_centres_head, double eyeball_radius_mm)
    : params_(params),
      eyes_(std::move(eye_centres_head)),
      orbit_radius_mm_(eyeball_radius_mm + 4.0),
      // The orbits' rims rounded over at least two grid steps, so that the mesh resolves them.
      orbit_fillet_mm_(std::max(4.0, 2.0 * params.resolution_mm)) {
  const auto& p = params_;
  // The cranium: its front 5 mm before the eyes' centres, level with y = 20 mm; its top at
  // the vertex.
  skull_axes_ = Vec3(0.5 * p.breadth_mm, 0.5 * (p.vertex_mm + 75.0), 0.5 * p.length_mm);
  skull_centre_ = Vec3(0.0, p.vertex_mm - skull_axes_.y(), 5.0 - skull_axes_.z());
  // The jaw: down to the menton, its front 20 mm before the eyes' centres.
  jaw_axes_ = Vec3(0.36 * p.breadth_mm, 0.45 * p.chin_mm, 60.0);
  jaw_centre_ = Vec3(0.0, -p.chin_mm + jaw_axes_.y(), 20.0 - jaw_axes_.z());
  // The face's block (cheek bones, temples, maxilla): an ellipsoid the face's sides sink onto.
  face_block_axes_ = Vec3(0.5 * p.breadth_mm, 95.0, 50.0);
  face_block_centre_ = Vec3(0.0, -10.0, -38.0);
  neck_top_ = Vec3(0.0, -p.chin_mm + 20.0, -70.0);
  neck_length_mm_ = 180.0;
}

double HeadShape::body_signed_distance(const Vec3& p) const { return signed_distance(p, true); }

double HeadShape::signed_distance(const Vec3& p, bool orbits) const {
  const double skull = ellipsoid_distance(p - skull_centre_, skull_axes_);
  const double jaw = smooth_union(ellipsoid_distance(p - jaw_centre_, jaw_axes_),
                                  ellipsoid_distance(p - face_block_centre_, face_block_axes_), 10.0);
  const double t = std::clamp(neck_top_.y() - p.y(), 0.0, neck_length_mm_);
  const double neck = (p - (neck_top_ - Vec3(0.0, t, 0.0))).norm() - params_.neck_radius_mm;
  double d = smooth_union(smooth_union(skull, jaw, 20.0), neck, 25.0);
  if (orbits)
    for (const Vec3& e : eyes_) d = smooth_subtract(d, (p - e).norm() - orbit_radius_mm_, orbit_fillet_mm_);
  return d;
}

std::optional<double> HeadShape::body_front_z(double x, double y) const { return front_z(x, y, true, 0.0); }

std::optional<double> HeadShape::front_z(double x, double y, bool orbits, double level) const {
  // Sphere tracing from in front of everything along -z, then bisection on the sign of the
  // distance minus the level.
  const double z_front = std::max({skull_centre_.z() + skull_axes_.z(), jaw_centre_.z() + jaw_axes_.z(),
                                   face_block_centre_.z() + face_block_axes_.z(),
                                   neck_top_.z() + params_.neck_radius_mm}) + 5.0;
  const double z_back = std::min(skull_centre_.z() - skull_axes_.z(), neck_top_.z() - params_.neck_radius_mm) - 5.0;
  double z = z_front, d = signed_distance(Vec3(x, y, z), orbits) - level;
  double z_out = z;
  while (d > 0.0) {
    z_out = z;
    z -= std::max(0.7 * d, 0.05);
    if (z < z_back) return std::nullopt;
    d = signed_distance(Vec3(x, y, z), orbits) - level;
  }
  double lo = z, hi = z_out;  // inside at lo, outside at hi
  for (int i = 0; i < 40 && hi - lo > 1e-9; ++i) {
    const double mid = 0.5 * (lo + hi);
    (signed_distance(Vec3(x, y, mid), orbits) - level < 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double HeadShape::face_weight(double x, double y) const {
  // rho: 1 on the face's outline, an ellipse from the hairline (35 mm below the vertex) to
  // the menton, 0.413 breadths wide; the face's own shape counts fully within 0.65 of it.
  const auto& p = params_;
  const double top = p.vertex_mm - 35.0, bottom = -p.chin_mm;
  const double rho = std::hypot(x / (0.413 * p.breadth_mm), (y - 0.5 * (top + bottom)) / (0.5 * (top - bottom)));
  return 1.0 - smoothstep(0.65, 1.0, rho);
}

double HeadShape::face_features_z(double x, double y, double periocular_z) const {
  const auto& p = params_;
  const double a = std::abs(x);
  // Around the eyes: the periocular shape, the forehead receding above the brow, bounded
  // towards the temples and below the cheeks.
  const double forehead = -0.01 * std::pow(std::max(0.0, y - 25.0), 2);
  const double bound = 14.0 - 0.05 * std::pow(std::max(0.0, a - 38.0), 2) - 0.03 * std::pow(std::max(0.0, -y - 28.0), 2);
  const double around_eyes = soft_min(periocular_z + forehead, bound, 3.0);
  // The cheeks: a broad, rounded surface below and beside the eyes.
  const double cheeks = 11.0 - 0.012 * std::pow(std::max(0.0, a - 25.0), 2) - 0.01 * (y + 35.0) * (y + 35.0);
  // The nose: a dorsum from the bridge straight to the tip, rounding under it into the
  // columella; a parabolic cross-section that widens towards the tip.
  const double yt = -p.nose_length_mm, zt = p.nose_tip_mm;
  const double z_dorsum = 20.5;  // where it leaves the bridge (y = 0)
  const std::vector<std::array<double, 2>> nose_profile = {
      {12.0, 14.0},       {0.0, z_dorsum}, {0.35 * (yt + 5.0), z_dorsum + 0.35 * (zt - 1.5 - z_dorsum)},
      {yt + 5.0, zt - 1.5}, {yt, zt},       {yt - 4.0, zt - 5.0},
      {yt - 8.0, zt - 18.0}, {yt - 12.0, zt - 32.0}, {yt - 20.0, zt - 60.0}};
  const double towards_tip = std::clamp(y / yt, 0.0, 1.0);
  const double nose = profile(nose_profile, y) - (0.3 + (0.1 - 0.3) * towards_tip) * a * a;
  // The alae: a paraboloid on each side of the tip's base.
  const double ala_x = 0.5 * p.alar_width_mm - 5.0, ala_y = yt - 4.0;
  const double alae = zt - 14.0 - 0.25 * (a - ala_x) * (a - ala_x) - 0.35 * (y - ala_y) * (y - ala_y);
  // The mouth and the chin: a profile from the subnasale to the menton (rescaled between
  // them), the lips' relief within the mouth's width, rounded sideways.
  const double ys = yt - 9.0, ym = -p.chin_mm;
  auto at = [&](double s) { return ys + s * (ym - ys); };
  const std::vector<std::array<double, 2>> mouth_profile = {
      {at(-0.85), -10.0}, {at(-0.46), 6.0},  {at(-0.15), 19.0}, {at(0.0), 24.0},   {at(0.12), 24.5},
      {at(0.23), 23.5},   {at(0.32), 23.0},  {at(0.51), 17.0},  {at(0.74), 20.5},  {at(0.89), 14.0},
      {at(1.0), 0.0},     {at(1.12), -22.0}, {at(1.3), -50.0}};
  // The lips: a lens between the mouth's corners, the lines of the lips curving towards them.
  const double lips_fade = 1.0 - smoothstep(0.4, 1.0, a / (0.5 * p.mouth_width_mm));
  const double relief = 2.5 * std::exp(-std::pow((y - at(0.12) + 0.002 * a * a) / 3.0, 2)) -
                        2.2 * std::exp(-std::pow((y - at(0.225) - 0.0015 * a * a) / 1.0, 2)) +
                        2.8 * std::exp(-std::pow((y - at(0.32) - 0.006 * a * a) / 3.0, 2));
  const double mouth = profile(mouth_profile, y) + lips_fade * relief - 0.011 * a * a;
  return soft_max(soft_max(soft_max(soft_max(around_eyes, cheeks, 4.0), nose, 2.5), alae, 2.0), mouth, 3.0);
}

std::optional<double> HeadShape::face_z(double x, double y, double periocular_z) const {
  // The body's front, and the level 0.6 mm inside it (the distance's -0.6 level, found along
  // z: 0.6 mm deep however steep the surface).
  constexpr double depth = 0.6;
  const auto z_smooth = front_z(x, y, false, 0.0), z_floor = front_z(x, y, true, -depth);
  // No face where the body is thinner than that along z plus 3 mm (near its silhouette seen
  // from the front), so that the face's edges stay inside it between grid points.
  if (!z_smooth || !z_floor || body_signed_distance(Vec3(x, y, *z_floor - 3.0)) >= 0.0) return std::nullopt;
  // The face's shape blended (weight w) into a surface 1 mm inside the body's front (without
  // the orbits: smooth), so that it sinks through the body's surface at a shallow angle
  // towards the outline; and never below the level (a soft maximum, which stays within
  // 0.2 mm of it where the face is deeper), so that beyond the outline it runs hidden under
  // the body's surface.
  constexpr double sunk = 1.0;
  const double base = *z_smooth - sunk;
  const double blended = base + face_weight(x, y) * (face_features_z(x, y, periocular_z) - base);
  return soft_max(blended, *z_floor, 0.4);
}

TriangleMesh HeadShape::body_mesh(const core::Mat3& R, const Vec3& origin) const {
  // Marching tetrahedra on a cubic grid over the body's box: each cube split into the six
  // tetrahedra of Freudenthal's triangulation about its main diagonal (which agree on the
  // faces shared by neighbouring cubes), each tetrahedron cut by the plane of the linearly
  // interpolated signed distance: one triangle or two. Vertices on grid edges are shared, so
  // the mesh is closed; normals are the distance's gradient (central differences).
  const double h = params_.resolution_mm;
  // The box: every component's, widened by the most the smooth unions can add (k / 4 for
  // each of the fillets of 20, 25 and 10 mm) and two grid steps; the grid's outer layer is
  // then outside the body (checked below), so the surface closes inside it.
  Vec3 lo = skull_centre_ - skull_axes_, hi = skull_centre_ + skull_axes_;
  for (const auto& [c, a] : {std::pair{jaw_centre_, jaw_axes_}, std::pair{face_block_centre_, face_block_axes_}}) {
    lo = lo.cwiseMin(c - a);
    hi = hi.cwiseMax(c + a);
  }
  const double r = params_.neck_radius_mm;
  lo = lo.cwiseMin(neck_top_ - Vec3(r, neck_length_mm_ + r, r));
  hi = hi.cwiseMax(neck_top_ + Vec3(r, r, r));
  const double margin = (20.0 + 25.0 + 10.0) / 4.0 + 2.0 * h;
  lo -= Vec3::Constant(margin);
  hi += Vec3::Constant(margin);
  // (The grid is offset by irrational fractions of a step, so that no grid point falls on
  // the surface of a component with round sizes, where the cut would degenerate.)
  const Vec3 lo_grid = lo - h * Vec3(0.1234567, 0.2345678, 0.3456789);
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / h)) + 2;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / h)) + 2;
  const int nz = static_cast<int>(std::ceil((hi.z() - lo.z()) / h)) + 2;
  auto index = [&](int i, int j, int k) { return (static_cast<std::int64_t>(k) * ny + j) * nx + i; };
  auto point = [&](std::int64_t g) {
    const int i = static_cast<int>(g % nx), j = static_cast<int>((g / nx) % ny), k = static_cast<int>(g / (static_cast<std::int64_t>(nx) * ny));
    return Vec3(lo_grid.x() + h * i, lo_grid.y() + h * j, lo_grid.z() + h * k);
  };
  std::vector<float> f(static_cast<std::size_t>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        // Zero counts as outside; a value of exactly zero is moved off it.
        const float d = static_cast<float>(body_signed_distance(point(index(i, j, k))));
        f[index(i, j, k)] = d == 0.0f ? 1e-6f : d;
        const bool outer = i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
        if (outer && d <= 0.0f) throw std::logic_error("HeadShape::body_mesh: the body reaches its box");
      }
  TriangleMesh m;
  std::unordered_map<std::uint64_t, int> edge_vertex;
  auto vertex_on = [&](std::int64_t a, std::int64_t b) {
    if (a > b) std::swap(a, b);
    const std::uint64_t key = static_cast<std::uint64_t>(a) * static_cast<std::uint64_t>(f.size()) + static_cast<std::uint64_t>(b);
    const auto [it, fresh] = edge_vertex.try_emplace(key, static_cast<int>(m.positions.size()));
    if (fresh) {
      const double fa = f[a], fb = f[b];
      const double t = fa / (fa - fb);
      m.positions.push_back(point(a) + t * (point(b) - point(a)));
    }
    return it->second;
  };
  static constexpr int corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  static constexpr int tets[6][4] = {{0, 5, 1, 6}, {0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}};
  auto emit = [&](int a, int b, int c, const Vec3& towards_outside) {
    const Vec3 n = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
    if (n.dot(towards_outside) < 0.0) std::swap(b, c);
    m.triangles.push_back({a, b, c});
  };
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        std::int64_t g[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          g[c] = index(i + corner[c][0], j + corner[c][1], k + corner[c][2]);
          (f[g[c]] < 0.0f ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (const auto& tet : tets) {
          std::int64_t in[4], out[4];
          int n_in = 0, n_out = 0;
          for (const int c : tet) (f[g[c]] < 0.0f ? in[n_in++] : out[n_out++]) = g[c];
          if (n_in == 0 || n_out == 0) continue;
          Vec3 c_in = Vec3::Zero(), c_out = Vec3::Zero();
          for (int q = 0; q < n_in; ++q) c_in += point(in[q]) / n_in;
          for (int q = 0; q < n_out; ++q) c_out += point(out[q]) / n_out;
          const Vec3 outwards = c_out - c_in;
          if (n_in == 1 || n_out == 1) {
            // One corner apart from the other three: a triangle across its three edges.
            const std::int64_t apex = n_in == 1 ? in[0] : out[0];
            const std::int64_t* rest = n_in == 1 ? out : in;
            emit(vertex_on(apex, rest[0]), vertex_on(apex, rest[1]), vertex_on(apex, rest[2]), outwards);
          } else {
            // Two and two: a quadrilateral across the four mixed edges, in cyclic order.
            const int a = vertex_on(in[0], out[0]), b = vertex_on(in[0], out[1]);
            const int c = vertex_on(in[1], out[1]), d = vertex_on(in[1], out[0]);
            emit(a, b, c, outwards);
            emit(a, c, d, outwards);
          }
        }
      }
  if (m.triangles.empty()) throw std::logic_error("HeadShape::body_mesh: no surface");
  // Each vertex moved onto the surface (Newton steps along the gradient, each at most a tenth
  // of the grid, in all at most 0.3 of it: the linear interpolation misses the surface where
  // the distance bends). A vertex whose move would turn one of its triangles over (where a
  // fillet is finer than the grid) keeps its interpolated place. Normals: the gradient.
  auto gradient = [&](const Vec3& p) {
    constexpr double e = 1e-3;
    Vec3 g;
    for (int a = 0; a < 3; ++a) g[a] = (body_signed_distance(p + e * Vec3::Unit(a)) - body_signed_distance(p - e * Vec3::Unit(a))) / (2 * e);
    return g;
  };
  const std::vector<Vec3> interpolated = m.positions;
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    Vec3 p = interpolated[v];
    for (int it = 0; it < 8; ++it) {
      const Vec3 g = gradient(p);
      const double step = std::clamp(body_signed_distance(p) / std::max(g.squaredNorm(), 1e-6), -0.1 * h, 0.1 * h);
      p -= step * g;
    }
    const Vec3 move = p - interpolated[v];
    m.positions[v] = interpolated[v] + (move.norm() > 0.3 * h ? Vec3(0.3 * h * move.normalized()) : move);
  }
  auto normal_of = [](const std::vector<Vec3>& q, const std::array<int, 3>& t) {
    return Vec3((q[t[1]] - q[t[0]]).cross(q[t[2]] - q[t[0]]));
  };
  for (int pass = 0; pass < 4; ++pass) {
    bool reverted = false;
    for (const auto& t : m.triangles)
      if (normal_of(m.positions, t).dot(normal_of(interpolated, t)) <= 0.0)
        for (const int v : t)
          if (m.positions[v] != interpolated[v]) {
            m.positions[v] = interpolated[v];
            reverted = true;
          }
    if (!reverted) break;
  }
  m.normals.resize(m.positions.size());
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    m.normals[v] = R * gradient(m.positions[v]).normalized();
    m.positions[v] = origin + R * m.positions[v];
  }
  m.parts.assign(m.triangles.size(), MeshPart::skin);
  return m;
}

}  // namespace eyeray::model
