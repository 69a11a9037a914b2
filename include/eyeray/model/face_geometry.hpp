// The face's geometry as the renderer and the ground truth both see it: closed triangle meshes
// (eyelids, skin) and hairs (eyelashes) as chains of round linear segments, each segment the
// union of the spheres swept from (p0, r0) to (p1, r1) with the radius linear along it,
// which is exactly Embree's round linear curve (a cone touching both end spheres, plus the
// spheres; rtcNewGeometry(3), RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE). Pure geometry: the
// exact tests here (point in mesh, segment against hair) are the ground truth's, independent
// of Embree.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "eyeray/core/math.hpp"

namespace eyeray::model {

/// What a triangle of a face mesh is, for the semantic labels.
enum class MeshPart : std::uint8_t {
  skin = 0,        ///< skin (the lids' outer and inner surfaces, the periocular skin)
  lid_margin = 1,  ///< the rounded margin of an eyelid
  /// The tear meniscus along a lid margin (a fluid strip, model/eyelids.hpp): a smooth
  /// dielectric for the renderer, an occluder like the rest of the face for the truth.
  tear_meniscus = 2,
};

struct TriangleMesh {
  std::vector<core::Vec3> positions;  ///< world, mm
  std::vector<core::Vec3> normals;    ///< unit, per vertex, pointing out of the body
  std::vector<std::array<int, 3>> triangles;
  std::vector<MeshPart> parts;        ///< per triangle (empty: all skin)
  MeshPart part(std::size_t triangle) const {
    return parts.empty() ? MeshPart::skin : parts[triangle];
  }
};

/// A hair: control points (world, mm) with radii (mm), joined by round linear segments.
struct Hair {
  std::vector<core::Vec3> points;
  std::vector<double> radii_mm;
};

/// Everything of the face that the camera and the light can meet besides the eye.
struct Face {
  std::vector<TriangleMesh> meshes;
  std::vector<Hair> hairs;
  bool empty() const { return meshes.empty() && hairs.empty(); }
};

/// A bounding-volume hierarchy over the triangles of several meshes, for exact first-hit and
/// any-hit queries in double precision (Moller-Trumbore at the leaves; boxes split at the
/// median centroid of their longest axis). The ground truth's own index: independent of
/// Embree's.
class MeshIndex {
 public:
  explicit MeshIndex(const std::vector<TriangleMesh>& meshes);
  /// Smallest t in (t_min, t_max) where origin + t dir meets a triangle (dir need not be
  /// unit; t in units of |dir|), or t_max when none does.
  double first_hit(const core::Vec3& origin, const core::Vec3& dir, double t_min, double t_max) const;
  /// How many triangles the open segment t in (t_min, t_max) crosses.
  int count_hits(const core::Vec3& origin, const core::Vec3& dir, double t_min, double t_max) const;
  /// Whether p lies inside the closed meshes indexed (parity, as point_inside_mesh).
  bool inside(const core::Vec3& p) const;
  bool empty() const { return triangles_.empty(); }

 private:
  struct Triangle {
    core::Vec3 a, b, c;
  };
  struct Node {
    core::Vec3 lower = core::Vec3::Zero(), upper = core::Vec3::Zero();
    int first = 0, count = 0;  // a leaf's triangles; count 0: children at index+1 and `second`
    int second = 0;
  };
  int build(int first, int count);
  template <class Leaf>
  void traverse(const core::Vec3& origin, const core::Vec3& dir, double t_min, const double& t_far, Leaf&& leaf) const;
  std::vector<Triangle> triangles_;
  std::vector<Node> nodes_;
};

/// Whether p lies inside a closed, consistently oriented mesh (parity of the crossings of a
/// ray from p in a fixed generic direction, Moller-Trumbore).
bool point_inside_mesh(const TriangleMesh& mesh, const core::Vec3& p);

/// Signed distance from p to the hair's surface (negative inside): the minimum over its
/// segments of |p - c(u)| - r(u), which is convex in u along a segment.
double hair_signed_distance(const Hair& hair, const core::Vec3& p);

/// Whether the segment from a to b meets the hair's swept-sphere volume. Along a hair
/// segment, g(u) = dist(c(u), [a, b]) - r(u) is convex (the partial minimum of a convex
/// function), so its minimum is found by golden-section search; the segment meets the
/// volume when that minimum is below zero.
bool segment_hits_hair(const core::Vec3& a, const core::Vec3& b, const Hair& hair);
/// The minimum over the hair of dist(c(u), [a, b]) - r(u): negative when the segment meets
/// the hair, otherwise its clearance (mm).
double segment_hair_gap(const core::Vec3& a, const core::Vec3& b, const Hair& hair);

}  // namespace eyeray::model
