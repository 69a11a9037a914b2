// The refracted pupil's image area and its visible part (see PupilArea in ground_truth.hpp):
// the contour's area from its Fourier series, the hidden part from cells refined only where
// an occluder's outline can cross them, and the fixed polar grid kept as fallback/reference.
// References: Green's theorem for the area of a closed curve, A = 1/2 oint (x dy - y dx);
// the trapezoidal rule's exponential convergence for smooth periodic integrands (Trefethen &
// Weideman, SIAM Review 56(3), 2014); Archimedes' parabolic segment (4/3 of its triangle).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <tuple>
#include <vector>

#include "eyeray/truth/ground_truth.hpp"
#include "indexed_face.hpp"

namespace eyeray::truth {
namespace {

using detail::IndexedFace;

double cross(const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); }

/// A point of the pupil disc seen through the cornea.
struct Sample {
  bool valid = false;              ///< the eye's own checks (ContourPoint::valid without the face)
  Vec2 p_img = Vec2::Zero();       ///< pixel (distorted)
  Vec2 m_cam = Vec2::Zero();       ///< the camera ray's pinhole coordinates (x / z, y / z), undistorted
  Vec3 surface_world = Vec3::Zero();  ///< where the ray crosses the cornea
  // Caches, inherited by the cells that share the sample: its exact hidden state (-1: not
  // yet known) and one outline's side function (see adaptive_area).
  signed char hidden = -1;
  int side_outline = -1;
  double side_value = 0.0;
};

Sample sample_disc(const model::Camera& camera, const model::Eye& eye, double r_mm, double angle_rad) {
  const auto& g = eye.geometry();
  const ContourPoint cp = image_through_cornea(camera, eye, eye.circle_point_eye(r_mm, g.iris_plane_z_mm(), angle_rad));
  Sample s;
  s.valid = cp.valid;
  if (!s.valid) return s;
  s.p_img = *cp.p_img;
  s.surface_world = cp.surface_world;
  const Vec3 p_cam = camera.to_camera(cp.surface_world);  // z > 0: valid points are in front
  s.m_cam = Vec2(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
  return s;
}

/// The area enclosed by a smooth closed curve sampled at N equal steps of its parameter:
/// x = a0 + sum_k (a_k cos k t + b_k sin k t), y likewise with c_k, d_k, gives
/// A = 1/2 int_0^2pi (x y' - y x') dt = pi sum_k k (a_k d_k - b_k c_k), the discrete Fourier
/// coefficients standing for the exact ones. This is the trapezoidal rule of Green's formula
/// with spectrally differentiated samples; its error falls like rho^-N for a curve analytic in
/// a strip of the complex parameter plane, whereas the shoelace of the same N vertices (the
/// polygon's area) errs by O(N^-2) (~0.16 % at N = 64 for a 2 mm pupil). The Nyquist mode
/// (k = N/2) contributes nothing: its sine coefficients vanish at the samples.
double fourier_area(const std::vector<Vec2>& p) {
  const int n = static_cast<int>(p.size());
  std::vector<double> cos_t(n), sin_t(n);
  for (int j = 0; j < n; ++j) {
    cos_t[j] = std::cos(2.0 * core::pi * j / n);
    sin_t[j] = std::sin(2.0 * core::pi * j / n);
  }
  double sum = 0.0;
  for (int k = 1; 2 * k < n; ++k) {
    double a = 0.0, b = 0.0, c = 0.0, d = 0.0;
    for (int j = 0; j < n; ++j) {
      const int jk = (j * k) % n;
      a += p[j].x() * cos_t[jk];
      b += p[j].x() * sin_t[jk];
      c += p[j].y() * cos_t[jk];
      d += p[j].y() * sin_t[jk];
    }
    sum += k * (a * d - b * c);
  }
  return std::abs(core::pi * sum * 4.0 / (static_cast<double>(n) * n));  // (2/N)^2 per product
}

/// The refracted contour's area (Fourier) and its samples, doubling N from 16 until two
/// successive areas agree to 1e-9 relative (their difference bounds the finer one's error, the
/// convergence being geometric); none when a sample has no valid image.
struct ContourArea {
  double area_px2 = 0.0, error_px2 = 0.0;
  std::vector<Sample> samples;
};
std::optional<ContourArea> contour_area(const model::Camera& camera, const model::Eye& eye, const Contour* pupil) {
  const double r = eye.geometry().pupil_radius_mm;
  ContourArea out;
  std::vector<Vec2> p_img;
  double previous = -1.0;
  int first = 16;
  // The truth's own pupil contour, when it has an even count >= 16 (its points are at angles
  // 2 pi k / N from 0, as here): its samples with the eye's own checks (the face's are
  // applied to `valid` later), so the bare eye's area costs no further refraction.
  const int given = pupil ? static_cast<int>(pupil->points.size()) : 0;
  std::vector<Sample> given_samples;
  if (given >= 16 && given % 2 == 0 && given <= 4096) {
    for (const ContourPoint& cp : pupil->points) {
      Sample s;
      s.valid = cp.path_found && cp.front_facing && cp.inside_limbus && cp.unoccluded && cp.in_front_of_camera &&
                cp.p_img.has_value();
      if (!s.valid) return std::nullopt;
      s.p_img = *cp.p_img;
      s.surface_world = cp.surface_world;
      const Vec3 p_cam = camera.to_camera(cp.surface_world);
      s.m_cam = Vec2(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
      out.samples.push_back(s);
    }
    // Its even half first, for the error estimate.
    std::vector<Sample> half;
    for (int j = 0; j < given; j += 2) half.push_back(out.samples[j]);
    for (const auto& s : half) p_img.push_back(s.p_img);
    previous = fourier_area(p_img);
    given_samples = std::move(out.samples);
    out.samples = std::move(half);
    first = given;
  }
  for (int n = first; n <= 4096; n *= 2) {
    // Keep the samples already taken (the even ones of the finer set, or all given).
    std::vector<Sample> finer(n);
    for (int j = 0; j < n; ++j) {
      finer[j] = n == given && !given_samples.empty() ? given_samples[j]
                 : (j % 2 == 0 && !out.samples.empty()) ? out.samples[j / 2]
                                                        : sample_disc(camera, eye, r, 2.0 * core::pi * j / n);
      if (!finer[j].valid) return std::nullopt;
    }
    out.samples = std::move(finer);
    p_img.resize(n);
    for (int j = 0; j < n; ++j) p_img[j] = out.samples[j].p_img;
    out.area_px2 = fourier_area(p_img);
    if (previous >= 0.0) {
      out.error_px2 = std::abs(out.area_px2 - previous);
      if (out.error_px2 <= 1e-9 * out.area_px2) break;
    }
    previous = out.area_px2;
  }
  return out;
}

/// The occluders' outlines that may cross the pupil's image, in the camera's pinhole plane
/// (m = (x / z, y / z) of camera-frame points; straight lines stay straight there).
/// Why outlines suffice: a ray's hidden state (its segment from the cornea to the camera meets
/// an occluder) can change, as the ray sweeps the pupil, only where the number of crossings
/// changes: across a mesh edge that is open (one triangle) or a silhouette (its two triangles
/// on the same side of the plane through the camera and the edge), across a hair's rim, or
/// across the rim of another eye's ball. A crossing cannot slide off the segment's cornea end
/// as long as no occluder touches the cornea (the lids keep a gap), nor off its camera end.
struct Outlines {
  struct Segment {
    Vec2 a, b;                 ///< pinhole-plane end points
    double inflate = 0.0;      ///< half-width around the segment (hairs), pinhole units
  };
  struct Cone {
    Vec3 axis_cam;             ///< unit, camera frame, towards a ball's centre
    double half_angle_rad;     ///< the ball's apparent radius
  };
  /// One round linear segment of a hair, with its image's bounds.
  struct HairPiece {
    Segment image;             ///< a segment inflated to hold its whole image
    model::Hair axis;          ///< the piece alone (two points)
    double reach_mm = 0.0;     ///< its farthest point from the camera
    double inner_half_angle_rad = 0.0;  ///< min(r0, r1) / reach: its image is at least twice this wide
    int hair = 0;              ///< which of the face's hairs
  };
  std::vector<Segment> segments;
  std::vector<HairPiece> hairs;
  std::vector<double> hair_reach_mm;  ///< per face hair: its farthest point from the camera
  std::vector<Cone> cones;
};

/// A cell's image, bounded for the outline tests: a disc in the pinhole plane and a cone of
/// directions, both from its 3 x 3 samples with a 25 % margin for the image's curvature
/// between samples (the map is smooth; its second-order term over a cell is a small fraction
/// of the first-order extent the samples already span).
struct Bounds {
  Vec2 centre = Vec2::Zero();
  double radius = 0.0;
  Vec3 axis = Vec3::UnitZ();
  double half_angle_rad = 0.0;
};

Bounds bounds_of(const Sample* samples, int count, const Vec2& centre) {
  Bounds b;
  b.centre = centre;
  b.axis = Vec3(centre.x(), centre.y(), 1.0).normalized();
  for (int i = 0; i < count; ++i) {
    b.radius = std::max(b.radius, (samples[i].m_cam - centre).norm());
    const Vec3 d = Vec3(samples[i].m_cam.x(), samples[i].m_cam.y(), 1.0).normalized();
    b.half_angle_rad = std::max(b.half_angle_rad, std::acos(std::clamp(d.dot(b.axis), -1.0, 1.0)));
  }
  b.radius = 1.25 * b.radius + 1e-12;
  b.half_angle_rad = 1.25 * b.half_angle_rad + 1e-12;
  return b;
}

double point_segment_distance_2d(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

bool crosses(const Outlines::Segment& s, const Bounds& b) {
  return point_segment_distance_2d(b.centre, s.a, s.b) <= b.radius + s.inflate;
}
bool crosses(const Outlines::Cone& c, const Bounds& b) {
  // The rim of the ball's cone meets the cell's cone when the angle between their axes is
  // within the cell's half-angle of the ball's.
  const double gamma = std::acos(std::clamp(c.axis_cam.dot(b.axis), -1.0, 1.0));
  return std::abs(gamma - c.half_angle_rad) <= b.half_angle_rad;
}

/// The outlines that may cross the pupil (bounds `pupil`), or none when a hair or another
/// eye's ball reaches the camera's plane (then its pinhole image is unbounded: use the grid).
/// `z_far`: no pupil ray ends deeper (camera z) than this, so occluders wholly beyond it are
/// behind every pupil ray's end.
std::optional<Outlines> outlines_near(const model::Camera& camera, const IndexedFace& indexed, const Bounds& pupil,
                                      double z_far) {
  Outlines out;
  constexpr double z_near = 1e-3;  // mm: nearer the camera's plane is unbounded in the image
  const Vec3 c = camera.position_world();
  auto pinhole = [](const Vec3& p_cam) { return Vec2(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z()); };
  const Vec2 lo = pupil.centre - Vec2::Constant(pupil.radius), hi = pupil.centre + Vec2::Constant(pupil.radius);
  for (const auto& mesh : indexed.face.meshes) {
    // Triangles whose image box meets the pupil's, welded by exact position (an edge shared
    // by two triangles meets the pupil's box only if both triangles do, so the adjacency
    // among the kept triangles is the mesh's own there).
    std::map<std::tuple<double, double, double>, int> vertex_id;
    std::vector<Vec3> cam;
    auto id_of = [&](const Vec3& p_world) {
      const auto [it, added] = vertex_id.try_emplace({p_world.x(), p_world.y(), p_world.z()}, static_cast<int>(cam.size()));
      if (added) cam.push_back(camera.to_camera(p_world));
      return it->second;
    };
    struct Edge {
      int lo, hi, opposite;
      bool operator<(const Edge& o) const { return std::tie(lo, hi) < std::tie(o.lo, o.hi); }
    };
    std::vector<Edge> edges;
    for (const auto& tri : mesh.triangles) {
      std::array<Vec3, 3> v;
      for (int k = 0; k < 3; ++k) v[k] = camera.to_camera(mesh.positions[tri[k]]);
      const double z_min = std::min({v[0].z(), v[1].z(), v[2].z()});
      if (z_min > z_far) continue;
      if (z_min <= z_near) {
        // Reaching the camera's plane: only its part at z >= z_near can hide a pupil ray
        // (less would be within a micrometre of the pinhole); every edge of that part counts
        // as an outline (and its neighbours' shared edges, now open, too).
        std::vector<Vec3> part;
        for (int k = 0; k < 3; ++k) {
          const Vec3 &p = v[k], &q = v[(k + 1) % 3];
          if (p.z() >= z_near) part.push_back(p);
          if ((p.z() < z_near) != (q.z() < z_near)) part.push_back(p + (z_near - p.z()) / (q.z() - p.z()) * (q - p));
        }
        for (std::size_t k = 0; k < part.size(); ++k) {
          const Outlines::Segment s{pinhole(part[k]), pinhole(part[(k + 1) % part.size()]), 0.0};
          if (crosses(s, pupil)) out.segments.push_back(s);
        }
        continue;
      }
      Vec2 t_lo = pinhole(v[0]), t_hi = t_lo;
      for (int k = 1; k < 3; ++k) {
        t_lo = t_lo.cwiseMin(pinhole(v[k]));
        t_hi = t_hi.cwiseMax(pinhole(v[k]));
      }
      if (t_lo.x() > hi.x() || t_lo.y() > hi.y() || t_hi.x() < lo.x() || t_hi.y() < lo.y()) continue;
      const std::array<int, 3> id = {id_of(mesh.positions[tri[0]]), id_of(mesh.positions[tri[1]]), id_of(mesh.positions[tri[2]])};
      for (int k = 0; k < 3; ++k) {
        const int a = id[k], b = id[(k + 1) % 3];
        edges.push_back({std::min(a, b), std::max(a, b), id[(k + 2) % 3]});
      }
    }
    std::sort(edges.begin(), edges.end());
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i;
      while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
      const Vec3 &a = cam[edges[i].lo], &b = cam[edges[i].hi];
      bool outline = j - i != 2;  // open (1) or non-manifold (3+)
      if (!outline) {
        // The camera is the frame's origin: the plane through it and the edge has normal a x b.
        const Vec3 n = a.cross(b);
        outline = n.dot(cam[edges[i].opposite]) * n.dot(cam[edges[i + 1].opposite]) >= 0.0;
      }
      if (outline) {
        const Outlines::Segment s{pinhole(a), pinhole(b), 0.0};
        if (crosses(s, pupil)) out.segments.push_back(s);
      }
      i = j;
    }
  }
  for (std::size_t h = 0; h < indexed.face.hairs.size(); ++h) {
    const auto& hair = indexed.face.hairs[h];
    double reach_mm = 0.0;
    for (std::size_t i = 0; i < hair.points.size(); ++i) reach_mm = std::max(reach_mm, (hair.points[i] - c).norm() + hair.radii_mm[i]);
    out.hair_reach_mm.push_back(reach_mm);
    for (std::size_t i = 0; i + 1 < hair.points.size(); ++i) {
      // The swept spheres lie in the capsule of radius r = max(r0, r1) round the axis; a ball
      // of radius r at camera-frame centre P images within r (1 + |P_xy| / P_z) / (P_z - r)
      // of P's pinhole image (|Q / Q_z - P / P_z| for |Q - P| <= r), and the axis images to
      // the segment between its ends' images.
      const Vec3 p0 = camera.to_camera(hair.points[i]), p1 = camera.to_camera(hair.points[i + 1]);
      const double r = std::max(hair.radii_mm[i], hair.radii_mm[i + 1]);
      const double z_min = std::min(p0.z(), p1.z()) - r;
      if (z_min > z_far) continue;
      if (z_min <= z_near) return std::nullopt;
      const Vec2 m0 = pinhole(p0), m1 = pinhole(p1);
      const Outlines::Segment s{m0, m1, r * (1.0 + std::max(m0.norm(), m1.norm())) / z_min};
      if (crosses(s, pupil)) {
        const double reach_mm = std::max((hair.points[i] - c).norm(), (hair.points[i + 1] - c).norm()) + r;
        out.hairs.push_back({s, model::Hair{{hair.points[i], hair.points[i + 1]}, {hair.radii_mm[i], hair.radii_mm[i + 1]}},
                             reach_mm, std::min(hair.radii_mm[i], hair.radii_mm[i + 1]) / reach_mm, static_cast<int>(h)});
      }
    }
  }
  for (const model::Eye* other : indexed.other_eyes)
    for (const auto& [centre, radius] : {std::pair{other->eyeball_centre_world(), other->geometry().eyeball_radius_mm},
                                         std::pair{other->cornea_centre_world(), other->geometry().cornea_radius_mm}}) {
      const double d = (centre - c).norm();
      if (!(d > radius)) return std::nullopt;  // the camera inside a ball
      const Outlines::Cone cone{camera.direction_to_camera((centre - c) / d), std::asin(radius / d)};
      if (crosses(cone, pupil)) out.cones.push_back(cone);
    }
  return out;
}

/// Bounds on a hair piece's gap to the segment [a, b] (min over the piece of the distance from
/// its axis point c(u) to the segment, minus its radius r(u)), without the exact minimisation:
/// below, the axes' distance minus the larger radius; above, the gap at the axis point
/// nearest the segment's line.
std::pair<double, double> piece_gap_bounds(const Vec3& a, const Vec3& b, const model::Hair& piece) {
  const Vec3 &c0 = piece.points[0], &c1 = piece.points[1];
  const double r0 = piece.radii_mm[0], r1 = piece.radii_mm[1];
  auto distance_to_ab = [&](const Vec3& p) {
    const Vec3 ab = b - a;
    const double s = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (a + s * ab - p).norm();
  };
  // Closest points of the two segments (Ericson, Real-Time Collision Detection 5.1.9).
  const Vec3 d1 = b - a, d2 = c1 - c0, r = a - c0;
  const double aa = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r), c = d1.dot(r), bb = d1.dot(d2);
  const double denom = aa * e - bb * bb;
  double s = denom > 1e-300 ? std::clamp((bb * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = e > 1e-300 ? (bb * s + f) / e : 0.0;
  if (t < 0.0 || t > 1.0) {
    t = std::clamp(t, 0.0, 1.0);
    s = std::clamp((t * bb - c) / aa, 0.0, 1.0);
  }
  const double axes = (a + s * d1 - (c0 + t * d2)).norm();
  return {axes - std::max(r0, r1), distance_to_ab(c0 + t * d2) - (r0 + t * (r1 - r0))};
}

/// A cell [r0, r1] x [t0, t1] of the pupil disc (radius mm, angle rad) with its 3 x 3 samples
/// s[3 i + j] at r0 + i (r1 - r0) / 2, t0 + j (t1 - t0) / 2.
struct Cell {
  double r0 = 0.0, r1 = 0.0, t0 = 0.0, t1 = 0.0;
  std::array<Sample, 9> s;
  double area_px2 = 0.0;
  std::vector<int> segments, hairs, cones;  ///< the outlines that may cross it
  double hidden_px2 = 0.0;                  ///< estimate of its hidden part
  double error_px2 = 0.0;                   ///< estimate of that estimate's error
  bool coarse = false;                      ///< too wide for a hair it meets: split regardless
  bool interpolated = false;                ///< its estimate is one outline's interpolant
  int outline = -1;                          ///< the one outline it follows (interpolated)
  int inherited_outline = -1;                ///< the parent's, with its sides' states:
  signed char hidden_positive = -1, hidden_negative = -1;  ///< -1 unknown, 0 visible, 1 hidden
};

/// A cell's image area: Green's formula along its four edges, each the parabola through its
/// ends and midpoint; the area between a chord and such a parabola is 4/3 of the triangle of
/// the chord and the midpoint (Archimedes), so the area is the corners' quadrilateral plus
/// 4/3 of the four edge triangles (Simpson's rule on each edge: error O(h^4) per cell area).
double cell_area_px2(const std::array<Sample, 9>& s) {
  const int corner[4] = {0, 6, 8, 2}, mid[4] = {3, 7, 5, 1};  // (r0,t0) (r1,t0) (r1,t1) (r0,t1)
  double quad = 0.0, bulge = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Vec2 &a = s[corner[k]].p_img, &m = s[mid[k]].p_img, &b = s[corner[(k + 1) % 4]].p_img;
    quad += cross(a, b);
    bulge += cross(m - a, b - a);
  }
  return 0.5 * std::abs(quad + 4.0 / 3.0 * bulge);
}

/// The part of a cell where an interpolant of f (its values at the 3 x 3 samples) is
/// positive: biquadratic (Lagrange on the nine) or, for the error estimate, bilinear (the four
/// corners). Along 16 lines of constant radius (midpoint rule in the radius, weighted by the
/// disc's polar area element r dr dt) the positive length is integrated exactly for the
/// interpolant sampled at 17 angles and joined linearly (a sign change located by linear
/// interpolation), so a straight outline costs no quantisation error. The cornea's own
/// magnification varies by O(cell size) across a cell and is left out.
double positive_fraction(const std::array<double, 9>& f, double r0, double r1, bool bilinear) {
  constexpr int rows = 16, columns = 16;
  auto basis = [bilinear](double u) {
    if (bilinear) return std::array<double, 3>{1.0 - u, 0.0, u};
    return std::array<double, 3>{2.0 * (u - 0.5) * (u - 1.0), -4.0 * u * (u - 1.0), 2.0 * u * (u - 0.5)};
  };
  std::array<std::array<double, 3>, columns + 1> lv;
  for (int j = 0; j <= columns; ++j) lv[j] = basis(static_cast<double>(j) / columns);
  double positive = 0.0, total = 0.0;
  for (int i = 0; i < rows; ++i) {
    const double u = (i + 0.5) / rows;
    const auto lu = basis(u);
    const double w = r0 + u * (r1 - r0);
    double g[3];  // f interpolated to this radius, at the three angle nodes
    for (int b = 0; b < 3; ++b) g[b] = lu[0] * f[b] + lu[1] * f[3 + b] + lu[2] * f[6 + b];
    double length = 0.0, previous = 0.0;
    for (int j = 0; j <= columns; ++j) {
      const double value = lv[j][0] * g[0] + lv[j][1] * g[1] + lv[j][2] * g[2];
      if (j > 0) {
        if (previous > 0.0 && value > 0.0) length += 1.0;
        else if (previous > 0.0 || value > 0.0) length += std::max(previous, value) / std::abs(value - previous);
      }
      previous = value;
    }
    positive += w * length / columns;
    total += w;
  }
  return total > 0.0 ? positive / total : 0.0;
}

/// The visible area by adaptive cells (see PupilArea); none when a sample has no valid image.
std::optional<PupilArea> adaptive_area(const model::Camera& camera, const model::Eye& eye, const IndexedFace& indexed,
                                       const Options& options, const Contour* pupil_contour) {
  const auto contour = contour_area(camera, eye, pupil_contour);
  if (!contour) return std::nullopt;
  PupilArea out;
  out.area_px2 = contour->area_px2;
  out.visible_area_error_px2 = contour->error_px2;
  if (indexed.face.empty() && indexed.other_eyes.empty()) {
    out.method = PupilAreaMethod::contour;  // nothing can hide it
    out.visible_area_px2 = out.area_px2;
    out.visible_fraction = out.area_px2 > 0.0 ? 1.0 : 0.0;
    return out;
  }
  const double r_pupil = eye.geometry().pupil_radius_mm;
  Sample centre = sample_disc(camera, eye, 0.0, 0.0);
  if (!centre.valid) return std::nullopt;
  // The whole pupil's bounds: its contour (N >= 32 samples; 2 % more for the arcs between
  // them) about its centre's image.
  Bounds pupil = bounds_of(contour->samples.data(), static_cast<int>(contour->samples.size()), centre.m_cam);
  pupil.radius *= 1.02 / 1.25;
  pupil.half_angle_rad *= 1.02 / 1.25;
  // The pupil rays cross the cornea in a cap whose deepest point (camera z) lies on its rim:
  // a linear function on a sphere has no maximum inside a region of it that avoids the far
  // pole. The rim's samples, plus 0.5 mm for the rim between them, bound it.
  double z_far = 0.0;
  for (const auto& sample : contour->samples) z_far = std::max(z_far, camera.to_camera(sample.surface_world).z());
  const auto outlines = outlines_near(camera, indexed, pupil, z_far + 0.5);
  if (!outlines) return std::nullopt;
  const Vec3 camera_position = camera.position_world();
  auto hidden = [&](Sample& s) {
    if (s.hidden < 0) s.hidden = indexed.segment_hits(s.surface_world, camera_position) ? 1 : 0;
    return s.hidden == 1;
  };
  if (outlines->segments.empty() && outlines->hairs.empty() && outlines->cones.empty()) {
    // Nothing crosses the pupil: all of it is as its centre.
    out.method = PupilAreaMethod::contour;
    out.visible_area_px2 = hidden(centre) ? 0.0 : out.area_px2;
    out.visible_fraction = out.area_px2 > 0.0 ? out.visible_area_px2 / out.area_px2 : 0.0;
    return out;
  }
  out.method = PupilAreaMethod::cells;
  // Outlines are numbered segments, face hairs, cones for the samples' cache.
  const int first_hair = static_cast<int>(outlines->segments.size());
  const int first_cone = first_hair + static_cast<int>(outlines->hair_reach_mm.size());
  // How many outlines cross a cell: the pieces of one hair make one.
  auto outline_count = [&](const Cell& cell) {
    std::size_t n = cell.segments.size() + cell.cones.size();
    if (cell.hairs.empty()) return n;
    for (const int i : cell.hairs)
      if (outlines->hairs[i].hair != outlines->hairs[cell.hairs[0]].hair) return n + 2;  // two hairs or more
    return n + 1;
  };
  // Where a single outline crosses a cell, the hidden part is one side of it: f > 0 on one
  // side and f < 0 on the other, with f the signed distance to a mesh edge's line (pinhole
  // plane), the hair's gap (segment_hair_gap of the sample's ray) or the angle off a ball's
  // rim, at the cell's nine samples.
  auto side_function = [&](Cell& cell) {
    std::array<double, 9> f{};
    const int outline = !cell.segments.empty() ? cell.segments[0]
                        : !cell.hairs.empty()  ? first_hair + outlines->hairs[cell.hairs[0]].hair
                                               : first_cone + cell.cones[0];
    cell.outline = outline;
    for (int k = 0; k < 9; ++k) {
      Sample& sk = cell.s[k];
      if (sk.side_outline == outline) {
        f[k] = sk.side_value;
        continue;
      }
      if (!cell.segments.empty()) {
        const auto& seg = outlines->segments[cell.segments[0]];
        f[k] = cross(seg.b - seg.a, sk.m_cam - seg.a) / (seg.b - seg.a).norm();
      } else if (!cell.hairs.empty()) {
        // The whole hair's gap (the least of its pieces'): its consecutive pieces' rims join
        // into one outline.
        const int h = outlines->hairs[cell.hairs[0]].hair;
        const Vec3 d = (sk.surface_world - camera_position).normalized();
        f[k] = model::segment_hair_gap(camera_position, camera_position + (outlines->hair_reach_mm[h] + 10.0) * d,
                                       indexed.face.hairs[h]);
      } else {
        const auto& cone = outlines->cones[cell.cones[0]];
        const Vec3 d = Vec3(sk.m_cam.x(), sk.m_cam.y(), 1.0).normalized();
        f[k] = std::acos(std::clamp(d.dot(cone.axis_cam), -1.0, 1.0)) - cone.half_angle_rad;
      }
      sk.side_outline = outline;
      sk.side_value = f[k];
    }
    return f;
  };
  // The hidden part of a crossed cell and its error estimate. One outline: its side
  // function's interpolant, with each side's state from one exact test there (the same on
  // both sides when something else hides the whole cell or nothing does). More than one (a
  // corner of the outlines), or a cell wider than a hair it meets: Simpson's rule on the nine
  // samples' exact states, with the whole cell as its error.
  auto hidden_estimate = [&](Cell& cell) {
    if (!cell.coarse && outline_count(cell) == 1) {
      const auto f = side_function(cell);
      const int k_max = static_cast<int>(std::max_element(f.begin(), f.end()) - f.begin());
      const int k_min = static_cast<int>(std::min_element(f.begin(), f.end()) - f.begin());
      // Each side's state: from the parent when it followed the same outline (no other
      // outline crosses it, so each side is as it was), else one exact test on each side.
      if (cell.outline != cell.inherited_outline) cell.hidden_positive = cell.hidden_negative = -1;
      if (cell.hidden_positive < 0 && f[k_max] > 0.0) cell.hidden_positive = hidden(cell.s[k_max]) ? 1 : 0;
      if (cell.hidden_negative < 0 && f[k_min] < 0.0) cell.hidden_negative = hidden(cell.s[k_min]) ? 1 : 0;
      const double positive = positive_fraction(f, cell.r0, cell.r1, false);
      const bool known = (cell.hidden_positive >= 0 || positive == 0.0) && (cell.hidden_negative >= 0 || positive == 1.0);
      if (known) {
        cell.interpolated = true;
        const double hidden_fraction = cell.hidden_positive == cell.hidden_negative ? (cell.hidden_positive == 1 ? 1.0 : 0.0)
                                       : cell.hidden_positive == 1                 ? positive
                                       : cell.hidden_negative == 1                 ? 1.0 - positive
                                                                                   : 0.0;
        // The error: the biquadratic's hidden part against the bilinear's (the lower order's
        // error, an over-estimate of the higher's); none when both sides are alike.
        cell.error_px2 = cell.hidden_positive == cell.hidden_negative
                             ? 0.0
                             : cell.area_px2 * std::abs(positive - positive_fraction(f, cell.r0, cell.r1, true));
        return cell.area_px2 * hidden_fraction;
      }
    }
    cell.error_px2 = cell.area_px2;  // a first-order estimate: at worst the whole cell
    constexpr double simpson[3] = {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0};
    double sum = 0.0;
    int count = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (hidden(cell.s[3 * a + b])) {
          sum += simpson[a] * simpson[b];
          ++count;
        }
    return count == 9 ? cell.area_px2 : cell.area_px2 * sum;  // exactly all when all are hidden
  };
  double hidden_px2 = 0.0, cells_px2 = 0.0;  // of the cells no outline crosses; of all cells
  double resolved_visible_px2 = 0.0, resolved_px2 = 0.0;  // sums that only grow, of the former
  double crossed_error_px2 = 0.0;
  auto larger_error = [](const Cell& a, const Cell& b) { return a.error_px2 < b.error_px2; };
  std::vector<Cell> crossed;  // a heap, largest error first
  bool invalid = false;
  std::vector<int> all_segments(outlines->segments.size()), all_hairs(outlines->hairs.size()),
      all_cones(outlines->cones.size());
  for (std::size_t i = 0; i < all_segments.size(); ++i) all_segments[i] = static_cast<int>(i);
  for (std::size_t i = 0; i < all_hairs.size(); ++i) all_hairs[i] = static_cast<int>(i);
  for (std::size_t i = 0; i < all_cones.size(); ++i) all_cones[i] = static_cast<int>(i);
  // Sorts a cell whose samples are set: true when an outline may cross it (then its estimate
  // is set), else its hidden area is added. `parent`: the outlines that may cross it (all
  // when none).
  auto sort_cell = [&](Cell& cell, const Cell* parent) {
    for (const auto& s : cell.s) invalid = invalid || !s.valid;
    if (invalid) return false;
    ++out.cells;
    cell.area_px2 = cell_area_px2(cell.s);
    cells_px2 += cell.area_px2;
    const Bounds b = bounds_of(cell.s.data(), 9, cell.s[4].m_cam);
    for (const int i : parent ? parent->segments : all_segments)
      if (crosses(outlines->segments[i], b)) cell.segments.push_back(i);
    const Vec3 d_world = camera.direction_to_world(b.axis);
    for (const int i : parent ? parent->hairs : all_hairs) {
      // A hair's rim crosses the cell only if the gap g between its piece and the cell's
      // axis ray (negative when they meet) can change sign over the cell: a point X's
      // distance to a ray from the camera changes by at most |X - C| times the angle
      // between the rays, so g is Lipschitz with the piece's reach as constant.
      const auto& hair = outlines->hairs[i];
      if (!crosses(hair.image, b)) continue;
      const auto [gap_lo, gap_hi] = piece_gap_bounds(camera_position, camera_position + (hair.reach_mm + 10.0) * d_world, hair.axis);
      const double bound = hair.reach_mm * b.half_angle_rad;
      if (gap_lo <= bound && gap_hi >= -bound) {
        cell.hairs.push_back(i);
        // Wider than the hair: it could pass between the samples. At most twice its half-width
        // (with the bounds' 25 % margin), the samples, half a cell apart, are nearer each
        // other than its width, so one of them falls in it.
        cell.coarse = cell.coarse || b.half_angle_rad > 2.0 * hair.inner_half_angle_rad;
      }
    }
    for (const int i : parent ? parent->cones : all_cones)
      if (crosses(outlines->cones[i], b)) cell.cones.push_back(i);
    if (cell.segments.empty() && cell.hairs.empty() && cell.cones.empty()) {
      if (hidden(cell.s[4])) hidden_px2 += cell.area_px2;
      else resolved_visible_px2 += cell.area_px2;
      resolved_px2 += cell.area_px2;
      return false;
    }
    if (parent && parent->interpolated) {
      cell.inherited_outline = parent->outline;
      cell.hidden_positive = parent->hidden_positive;
      cell.hidden_negative = parent->hidden_negative;
    }
    cell.hidden_px2 = hidden_estimate(cell);
    return true;
  };
  auto push = [&](Cell&& cell) {
    crossed_error_px2 += cell.error_px2;
    crossed.push_back(std::move(cell));
    std::push_heap(crossed.begin(), crossed.end(), larger_error);
  };
  auto sample = [&](double r, double t) { return sample_disc(camera, eye, r, t); };
  // Start: 2 rings x 16 sectors, sharing their samples (5 radii x 32 angles).
  constexpr int rings = 2, sectors = 16;
  std::vector<Sample> start((2 * rings + 1) * 2 * sectors);
  for (int i = 0; i <= 2 * rings; ++i)
    for (int j = 0; j < 2 * sectors; ++j)
      start[i * 2 * sectors + j] = i == 0 ? centre : sample(r_pupil * i / (2 * rings), core::pi * j / sectors);
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < sectors; ++j) {
      Cell cell;
      cell.r0 = r_pupil * i / rings, cell.r1 = r_pupil * (i + 1) / rings;
      cell.t0 = 2.0 * core::pi * j / sectors, cell.t1 = 2.0 * core::pi * (j + 1) / sectors;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) cell.s[3 * a + b] = start[(2 * i + a) * 2 * sectors + (2 * j + b) % (2 * sectors)];
      if (sort_cell(cell, nullptr)) push(std::move(cell));
    }
  // Adaptive quadrature: split the crossed cell of largest estimated error in four, until the
  // errors sum to at most the tolerance (or a budget of 2^16 cells, reported in the error).
  const double target_px2 = options.pupil_area_tolerance * out.area_px2;
  while (!invalid && !crossed.empty() && crossed_error_px2 > target_px2 && out.cells < (1 << 16)) {
    std::pop_heap(crossed.begin(), crossed.end(), larger_error);
    const Cell parent = std::move(crossed.back());
    crossed.pop_back();
    crossed_error_px2 -= parent.error_px2;
    cells_px2 -= parent.area_px2;
    // The parent's 3 x 3 samples are every other one of the children's 5 x 5.
    std::array<Sample, 25> grid;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j)
        grid[5 * i + j] = (i % 2 == 0 && j % 2 == 0)
                              ? parent.s[3 * (i / 2) + j / 2]
                              : sample(parent.r0 + i * (parent.r1 - parent.r0) / 4, parent.t0 + j * (parent.t1 - parent.t0) / 4);
    const double hidden_before = hidden_px2;
    std::vector<Cell> children;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        const double hr = 0.5 * (parent.r1 - parent.r0), ht = 0.5 * (parent.t1 - parent.t0);
        Cell child;
        child.r0 = parent.r0 + a * hr, child.r1 = parent.r0 + (a + 1) * hr;
        child.t0 = parent.t0 + b * ht, child.t1 = parent.t0 + (b + 1) * ht;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) child.s[3 * i + j] = grid[5 * (2 * a + i) + 2 * b + j];
        if (sort_cell(child, &parent)) children.push_back(std::move(child));
      }
    if (invalid) break;
    // Where the parent followed one outline's interpolant, the children's hidden area against
    // the parent's estimates the error of the interpolated children, shared by area, as in
    // adaptive Simpson (the bilinear comparison is the lower order's error, far larger).
    if (parent.interpolated) {
      double children_hidden = hidden_px2 - hidden_before, crossed_area = 0.0;
      for (const auto& c : children) {
        children_hidden += c.hidden_px2;
        crossed_area += c.area_px2;
      }
      for (auto& c : children)
        if (c.interpolated) c.error_px2 = std::abs(children_hidden - parent.hidden_px2) * c.area_px2 / crossed_area;
    }
    for (auto& c : children) push(std::move(c));
  }
  if (invalid) return std::nullopt;
  // The hidden share of the cells, applied to the contour's area: all hidden gives exactly 0
  // and all visible exactly area_px2 (the cells' sum differs from the contour's area by their
  // quadrature error, ~1e-5 relative).
  // quadrature error, ~1e-5 relative). Summed afresh, without the running sums' cancellations.
  double visible_px2 = resolved_visible_px2, total_px2 = resolved_px2;
  for (const auto& c : crossed) {
    visible_px2 += c.area_px2 - c.hidden_px2;
    total_px2 += c.area_px2;
  }
  out.visible_area_px2 = total_px2 > 0.0 ? out.area_px2 * std::clamp(visible_px2 / total_px2, 0.0, 1.0) : 0.0;
  out.visible_fraction = out.area_px2 > 0.0 ? out.visible_area_px2 / out.area_px2 : 0.0;
  // Plus the cells' quadrature error, estimated by their sum against the contour's area (it
  // bounds that of the share).
  out.visible_area_error_px2 += crossed_error_px2 + std::abs(cells_px2 - out.area_px2);
  return out;
}

/// The fixed polar grid (see compute_pupil_area_grid).
PupilArea grid_area(const model::Camera& camera, const model::Eye& eye, const IndexedFace& indexed, int rings,
                    int sectors) {
  PupilArea out;
  if (rings < 1 || sectors < 3) return out;
  out.method = PupilAreaMethod::grid;
  const double r_pupil = eye.geometry().pupil_radius_mm;
  // Images of the grid's corners: ring i at radius R i / rings, sector j at angle 2 pi j / sectors.
  std::vector<std::optional<Vec2>> corner((rings + 1) * sectors);
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < sectors; ++j) {
      const Sample s = sample_disc(camera, eye, r_pupil * i / rings, 2.0 * core::pi * j / sectors);
      if (s.valid) corner[i * sectors + j] = s.p_img;
    }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < sectors; ++j) {
      const int j1 = (j + 1) % sectors;
      const std::optional<Vec2> q[4] = {corner[i * sectors + j], corner[(i + 1) * sectors + j],
                                        corner[(i + 1) * sectors + j1], corner[i * sectors + j1]};
      if (!q[0] || !q[1] || !q[2] || !q[3]) continue;
      double twice = 0.0;
      for (int k = 0; k < 4; ++k) twice += cross(*q[k], *q[(k + 1) % 4]);
      const double area = 0.5 * std::abs(twice);
      // The cell's centre (by area on the disc: radius sqrt of the ring's mean square).
      const double r = r_pupil * std::sqrt(0.5 * (i * i + (i + 1) * (i + 1))) / rings;
      const Sample centre = sample_disc(camera, eye, r, 2.0 * core::pi * (j + 0.5) / sectors);
      ++out.cells;
      out.area_px2 += area;
      if (centre.valid && !indexed.segment_hits(centre.surface_world, camera.position_world()))
        out.visible_area_px2 += area;
    }
  out.visible_fraction = out.area_px2 > 0.0 ? out.visible_area_px2 / out.area_px2 : 0.0;
  out.visible_area_error_px2 = -1.0;  // not known
  return out;
}

}  // namespace

namespace detail {

PupilArea pupil_area_with(const model::Camera& camera, const model::Eye& eye, const IndexedFace& indexed,
                          const Options& options, const Contour* pupil) {
  if (options.pupil_area_rings < 1) return {};
  if (auto adaptive = adaptive_area(camera, eye, indexed, options, pupil)) return *adaptive;
  return grid_area(camera, eye, indexed, options.pupil_area_rings, options.pupil_area_sectors);
}

}  // namespace detail

PupilArea compute_pupil_area(const model::Camera& camera, const model::Eye& eye, const model::Face& face,
                             const Options& options, const std::vector<const model::Eye*>& other_eyes) {
  return detail::pupil_area_with(camera, eye, IndexedFace(face, other_eyes), options);
}

PupilArea compute_pupil_area_grid(const model::Camera& camera, const model::Eye& eye, const model::Face& face,
                                  int rings, int sectors, const std::vector<const model::Eye*>& other_eyes) {
  return grid_area(camera, eye, IndexedFace(face, other_eyes), rings, sectors);
}

}  // namespace eyeray::truth
