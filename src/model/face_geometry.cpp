// Exact geometric tests on the face's meshes and hairs (see face_geometry.hpp).
#include "eyeray/model/face_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace eyeray::model {

using core::Vec3;

bool point_inside_mesh(const TriangleMesh& mesh, const Vec3& p) {
  const Vec3 dir = Vec3(0.3176, 0.8794, 0.3546).normalized();  // generic: hits no edge exactly
  int crossings = 0;
  for (const auto& tri : mesh.triangles) {
    const auto t = core::line_triangle_hit(p, dir, mesh.positions[tri[0]], mesh.positions[tri[1]],
                                           mesh.positions[tri[2]]);
    if (t && *t > 0.0) ++crossings;
  }
  return crossings % 2 == 1;
}

MeshIndex::MeshIndex(const std::vector<TriangleMesh>& meshes) {
  for (const auto& mesh : meshes)
    for (const auto& tri : mesh.triangles)
      triangles_.push_back({mesh.positions[tri[0]], mesh.positions[tri[1]], mesh.positions[tri[2]]});
  if (!triangles_.empty()) {
    nodes_.reserve(2 * triangles_.size());
    build(0, static_cast<int>(triangles_.size()));
  }
}

int MeshIndex::build(int first, int count) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  Vec3 lower = Vec3::Constant(std::numeric_limits<double>::infinity()), upper = -lower;
  Vec3 c_lower = lower, c_upper = upper;
  for (int i = first; i < first + count; ++i) {
    const Triangle& t = triangles_[i];
    lower = lower.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    upper = upper.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
    const Vec3 centroid = (t.a + t.b + t.c) / 3.0;
    c_lower = c_lower.cwiseMin(centroid);
    c_upper = c_upper.cwiseMax(centroid);
  }
  // Padded beyond rounding, so that a hit on a box's face is never lost.
  const Vec3 pad = 1e-9 * (Vec3::Ones() + lower.cwiseAbs().cwiseMax(upper.cwiseAbs()));
  nodes_[index].lower = lower - pad;
  nodes_[index].upper = upper + pad;
  if (count <= 4) {
    nodes_[index].first = first;
    nodes_[index].count = count;
    return index;
  }
  int axis = 0;
  const Vec3 extent = c_upper - c_lower;
  if (extent.y() > extent[axis]) axis = 1;
  if (extent.z() > extent[axis]) axis = 2;
  const int half = count / 2;
  std::nth_element(triangles_.begin() + first, triangles_.begin() + first + half, triangles_.begin() + first + count,
                   [axis](const Triangle& p, const Triangle& q) {
                     return p.a[axis] + p.b[axis] + p.c[axis] < q.a[axis] + q.b[axis] + q.c[axis];
                   });
  build(first, half);
  const int second = build(first + half, count - half);
  nodes_[index].second = second;
  return index;
}

template <class Leaf>
void MeshIndex::traverse(const Vec3& origin, const Vec3& dir, double t_min, const double& t_far, Leaf&& leaf) const {
  if (nodes_.empty()) return;
  // Slab test against each box, with the reciprocal direction (inf for zero components).
  const Vec3 inv(1.0 / dir.x(), 1.0 / dir.y(), 1.0 / dir.z());
  auto box_hit = [&](const Node& n) {
    double t0 = t_min, t1 = t_far;
    for (int a = 0; a < 3; ++a) {
      double ta = (n.lower[a] - origin[a]) * inv[a], tb = (n.upper[a] - origin[a]) * inv[a];
      if (std::isnan(ta) || std::isnan(tb)) {  // origin on a slab plane of a parallel ray
        if (origin[a] < n.lower[a] || origin[a] > n.upper[a]) return false;
        continue;
      }
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return false;
    }
    return true;
  };
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (!box_hit(n)) continue;
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) leaf(triangles_[i]);
    } else {
      const int self = static_cast<int>(&n - nodes_.data());
      stack[top++] = n.second;
      stack[top++] = self + 1;
    }
  }
}

double MeshIndex::first_hit(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const {
  double best = t_max;
  traverse(origin, dir, t_min, best, [&](const Triangle& t) {
    const auto hit = core::line_triangle_hit(origin, dir, t.a, t.b, t.c);
    if (hit && *hit > t_min && *hit < best) best = *hit;
  });
  return best;
}

int MeshIndex::count_hits(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const {
  int hits = 0;
  traverse(origin, dir, t_min, t_max, [&](const Triangle& t) {
    const auto hit = core::line_triangle_hit(origin, dir, t.a, t.b, t.c);
    if (hit && *hit > t_min && *hit < t_max) ++hits;
  });
  return hits;
}

bool MeshIndex::inside(const Vec3& p) const {
  // The same generic direction as point_inside_mesh.
  const Vec3 dir = Vec3(0.3176, 0.8794, 0.3546).normalized();
  return count_hits(p, dir, 0.0, std::numeric_limits<double>::infinity()) % 2 == 1;
}

namespace {

/// Distance from p to the segment [a, b].
double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

/// Distance between the segments [p0, p1] and [q0, q1] (closest points by the clamped
/// normal equations; Ericson, "Real-Time Collision Detection", 2005, sec. 5.1.9).
double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-300 && e <= 1e-300) return r.norm();
  if (a <= 1e-300) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-300) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-300 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p0 + s * d1 - (q0 + t * d2)).norm();
}

/// Minimum over u in [0, 1] of a convex function, by golden-section search (to ~1e-13 of
/// the interval) and the two ends.
template <class F>
double convex_minimum(F f) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0.0, hi = 1.0;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 64; ++i) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min({f1, f2, f(0.0), f(1.0)});
}

}  // namespace

double hair_signed_distance(const Hair& hair, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < hair.points.size(); ++i) {
    const Vec3 &c0 = hair.points[i], &c1 = hair.points[i + 1];
    const double r0 = hair.radii_mm[i], r1 = hair.radii_mm[i + 1];
    best = std::min(best, convex_minimum([&](double u) {
                      return (c0 + u * (c1 - c0) - p).norm() - (r0 + u * (r1 - r0));
                    }));
  }
  return best;
}

bool segment_hits_hair(const Vec3& a, const Vec3& b, const Hair& hair) {
  for (std::size_t i = 0; i + 1 < hair.points.size(); ++i) {
    const Vec3 &c0 = hair.points[i], &c1 = hair.points[i + 1];
    const double r0 = hair.radii_mm[i], r1 = hair.radii_mm[i + 1];
    // Cheap rejection: the axes' distance exceeds the larger radius.
    if (segment_segment_distance(a, b, c0, c1) >= std::max(r0, r1)) continue;
    const double g = convex_minimum([&](double u) {
      return point_segment_distance(c0 + u * (c1 - c0), a, b) - (r0 + u * (r1 - r0));
    });
    if (g < 0.0) return true;
  }
  return false;
}

double segment_hair_gap(const Vec3& a, const Vec3& b, const Hair& hair) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < hair.points.size(); ++i) {
    const Vec3 &c0 = hair.points[i], &c1 = hair.points[i + 1];
    const double r0 = hair.radii_mm[i], r1 = hair.radii_mm[i + 1];
    // A lower bound of this segment's gap; skip it when it cannot improve on the best.
    if (segment_segment_distance(a, b, c0, c1) - std::max(r0, r1) >= best) continue;
    best = std::min(best, convex_minimum([&](double u) {
                      return point_segment_distance(c0 + u * (c1 - c0), a, b) - (r0 + u * (r1 - r0));
                    }));
  }
  return best;
}

}  // namespace eyeray::model
