// Internal to the truth module: the occluders of an eye (the face's meshes and hairs, other
// eyes) indexed once for many exact segment queries, shared by ground_truth.cpp (contour
// points, glints) and pupil_area.cpp (the visible pupil area).
#pragma once

#include <algorithm>
#include <utility>
#include <vector>

#include "eyeray/model/eye.hpp"
#include "eyeray/model/face_geometry.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::truth::detail {

using core::Vec3;

/// The face with its meshes indexed, for many queries.
struct IndexedFace {
  explicit IndexedFace(const model::Face& f, const std::vector<const model::Eye*>& others = {})
      : face(f), index(f.meshes), other_eyes(others) {
    // A ball around each hair (its points' centroid, reaching every swept sphere).
    for (const auto& hair : f.hairs) {
      Vec3 c = Vec3::Zero();
      for (const auto& p : hair.points) c += p / static_cast<double>(hair.points.size());
      double r = 0.0;
      for (std::size_t i = 0; i < hair.points.size(); ++i) r = std::max(r, (hair.points[i] - c).norm() + hair.radii_mm[i]);
      hair_balls.push_back({c, r});
    }
  }
  const model::Face& face;
  model::MeshIndex index;
  std::vector<const model::Eye*> other_eyes;
  std::vector<std::pair<Vec3, double>> hair_balls;
  /// Whether the open segment from a to b meets another eye's balls, a triangle or a hair.
  bool segment_hits(const Vec3& a, const Vec3& b) const {
    for (const model::Eye* e : other_eyes)
      if (core::segment_enters_sphere(a, b, e->eyeball_centre_world(), e->geometry().eyeball_radius_mm) ||
          core::segment_enters_sphere(a, b, e->cornea_centre_world(), e->geometry().cornea_radius_mm))
        return true;
    if (index.first_hit(a, b - a, 1e-9, 1.0 - 1e-9) < 1.0 - 1e-9) return true;
    const Vec3 ab = b - a;
    const double len2 = ab.squaredNorm();
    for (std::size_t h = 0; h < face.hairs.size(); ++h) {
      // Skip hairs whose ball the segment misses.
      const auto& [c, r] = hair_balls[h];
      const double s = len2 > 0.0 ? std::clamp((c - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      if ((a + s * ab - c).squaredNorm() > r * r) continue;
      if (model::segment_hits_hair(a, b, face.hairs[h])) return true;
    }
    return false;
  }
};

/// The visible pupil area against occluders indexed once (pupil_area.cpp). `pupil`: the
/// refracted pupil contour when already computed (its points at equal angles from 0 serve as
/// the area's first contour samples), or null.
PupilArea pupil_area_with(const model::Camera& camera, const model::Eye& eye, const IndexedFace& indexed,
                          const Options& options, const Contour* pupil = nullptr);

}  // namespace eyeray::truth::detail
