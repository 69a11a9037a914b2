// The one file that talks to Embree 3 (Intel, "Embree: A Kernel Framework for Efficient CPU
// Ray Tracing", SIGGRAPH 2014). The eye's surfaces are user geometries: Embree's BVH orders
// the candidates, our callbacks intersect them analytically in double precision. Embree's
// rays are single precision, so each query carries its double-precision ray and best hit in
// an extended intersection context (the pattern of Embree's own tutorials).
#include <embree3/rtcore.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <type_traits>
#include <limits>
#include <stdexcept>

#include "eyeray/render/ray_tracer.hpp"

namespace eyeray::render {
namespace {

void error_callback(void* user, RTCError code, const char* message) {
  auto* first = static_cast<std::string*>(user);
  if (first->empty()) first->assign("Embree error " + std::to_string(static_cast<int>(code)) + ": " +
                                    (message ? message : ""));
}

struct QueryContext {
  RTCIntersectContext base;  // must come first: Embree passes &base to the callbacks
  const EyePose* poses = nullptr;  // the eyes at the query's moment (nullptr: as built)
  Vec3 origin, dir;
  double t_min = 0.0, t_best = 0.0;
  int best_primitive = -1;  // the hit is completed (point, normal) once, after the traversal
};
// Embree hands the callbacks &base, which is cast back to the whole context.
static_assert(std::is_standard_layout_v<QueryContext>);

/// One analytic surface of the scene.
struct Primitive {
  Surface surface;
  Shape shape;        // the surface row's shape, clip and anchor, at hand for the queries
  Clip clip;
  Vec3 EyePose::*anchor;
  Vec3 centre;        // an LED's centre (an eye's surfaces take theirs from its pose)
  double radius;      // sphere radius, or the iris radius
  int led_index = -1;
  int eye = 0;        // which eye (for the eye's surfaces)
  Vec3 lower = Vec3::Zero(), upper = Vec3::Zero();  // its axis-aligned bounding box
};

Primitive primitive_of(Surface surface, const Vec3& centre, double radius, int led_index, int eye) {
  const SurfaceRow& row = surface_row(surface);
  return {surface, row.shape, row.clip, row.anchor, centre, radius, led_index, eye};
}

/// Box of a disc of radius r around c with unit normal a: half-extent r sqrt(1 - a_i^2).
void disc_box(const Vec3& c, const Vec3& a, double r, Vec3& lower, Vec3& upper) {
  for (int i = 0; i < 3; ++i) {
    const double h = r * std::sqrt(std::max(0.0, 1.0 - a[i] * a[i]));
    lower[i] = c[i] - h;
    upper[i] = c[i] + h;
  }
}

/// Box of the spherical cap {p on the sphere (k, r): (p - k) . a >= h}: the box of its rim
/// circle, its apex and every axis-extreme point of the sphere that lies on the cap.
void cap_box(const Vec3& k, double r, const Vec3& a, double h, Vec3& lower, Vec3& upper) {
  disc_box(k + h * a, a, std::sqrt(std::max(0.0, r * r - h * h)), lower, upper);
  const Vec3 apex = k + r * a;
  lower = lower.cwiseMin(apex);
  upper = upper.cwiseMax(apex);
  for (int i = 0; i < 3; ++i)
    for (const double sign : {-1.0, 1.0}) {
      if (sign * a[i] * r < h) continue;  // the extreme point k + sign r e_i is off the cap
      lower[i] = std::min(lower[i], k[i] + sign * r);
      upper[i] = std::max(upper[i], k[i] + sign * r);
    }
}

/// Everything a callback needs, shared by all primitives.
struct EyeData {
  EyePose pose;  // as built (the first key's)
  double cornea_radius = 0.0, eyeball_radius = 0.0, limbus_z_rel_cornea = 0.0;
  double pupil_radius = 0.0;
};

struct SceneData {
  std::vector<Primitive> primitives;
  std::vector<EyeData> eyes;
  bool has_meshes = false;  // triangle or curve geometry besides the eye's user geometry
};

/// Both roots of |o + t d - c| = r for unit d, ascending; false when the line misses.
bool sphere_roots(const Vec3& o, const Vec3& d, const Vec3& c, double r, double& t0, double& t1) {
  const Vec3 oc = o - c;
  const double b = d.dot(oc);
  const double disc = b * b - (oc.squaredNorm() - r * r);
  if (disc < 0.0) return false;
  // -b -+ sqrt(disc): no cancellation worth guarding against at the eye's scale (distances of
  // mm to m, radii of mm, double precision).
  const double root = std::sqrt(disc);
  t0 = -b - root;
  t1 = -b + root;
  return true;
}

void consider(QueryContext& ctx, double t, int primitive) {
  if (t > ctx.t_min && t < ctx.t_best) {
    ctx.t_best = t;
    ctx.best_primitive = primitive;
  }
}

/// The pose of a primitive's eye at the query's moment.
const EyePose& pose_of(const SceneData& data, const Primitive& prim, const QueryContext& ctx) {
  return ctx.poses ? ctx.poses[prim.eye] : data.eyes[prim.eye].pose;
}

/// A primitive's centre: the LED's, or from its eye's pose (the corneal or eyeball sphere's
/// centre, the pupil centre for the iris plane).
const Vec3& centre_of(const Primitive& prim, const EyePose& pose) {
  return prim.anchor ? pose.*prim.anchor : prim.centre;
}

/// Tests one primitive: records its nearest valid hit in (t_min, t_best).
void intersect_primitive(const SceneData& data, int index, QueryContext& ctx) {
  const Primitive& prim = data.primitives[index];
  const EyePose& eye = pose_of(data, prim, ctx);
  const Vec3& centre = centre_of(prim, eye);
  const EyeData& shape = data.eyes[prim.eye];
  const Vec3& o = ctx.origin;
  const Vec3& d = ctx.dir;
  switch (prim.shape) {
    case Shape::sphere: {
      double t[2];
      if (!sphere_roots(o, d, centre, prim.radius, t[0], t[1])) return;
      for (const double ti : t) {
        if (!(ti > ctx.t_min && ti < ctx.t_best)) continue;
        if (prim.clip != Clip::none) {
          const Vec3 p = o + ti * d;
          if (prim.clip == Clip::beyond_limbus &&
              (p - eye.cornea_centre).dot(eye.optical_axis) <= shape.limbus_z_rel_cornea)
            continue;  // the part of the corneal sphere inside the eyeball is not a surface
          if (prim.clip == Clip::outside_cornea &&
              (p - eye.cornea_centre).squaredNorm() <= shape.cornea_radius * shape.cornea_radius)
            continue;  // the part of the eyeball sphere under the cornea is not a surface
        }
        consider(ctx, ti, index);
        return;  // the nearer valid root wins
      }
      return;
    }
    case Shape::iris_plane: {
      const double denom = d.dot(eye.optical_axis);
      if (std::abs(denom) < 1e-300) return;
      const double ti = (centre - o).dot(eye.optical_axis) / denom;
      if (!(ti > ctx.t_min && ti < ctx.t_best)) return;
      if ((o + ti * d - centre).squaredNorm() > prim.radius * prim.radius) return;
      consider(ctx, ti, index);
      return;
    }
    case Shape::triangles:
    case Shape::curves:
      return;  // Embree's own geometry, never a user primitive
  }
}

/// The hit record of the best primitive at distance t.
SurfaceHit complete_hit(const SceneData& data, const QueryContext& ctx) {
  const Primitive& prim = data.primitives[ctx.best_primitive];
  const EyePose& eye = pose_of(data, prim, ctx);
  const Vec3& centre = centre_of(prim, eye);
  SurfaceHit h;
  h.surface = prim.surface;
  h.eye_index = prim.eye;
  h.t = ctx.t_best;
  h.point = ctx.origin + ctx.t_best * ctx.dir;
  h.led_index = prim.led_index;
  if (prim.shape == Shape::iris_plane) {
    const double rho = (h.point - centre).norm();
    h.surface = rho < data.eyes[prim.eye].pupil_radius ? Surface::pupil : Surface::iris;
    h.normal = eye.optical_axis;
    h.iris_radius_mm = rho;
  } else {
    h.normal = (h.point - centre) / prim.radius;
  }
  return h;
}

void bounds_callback(const RTCBoundsFunctionArguments* args) {
  const auto* data = static_cast<const SceneData*>(args->geometryUserPtr);
  const Primitive& prim = data->primitives[args->primID];
  // The exact box, padded well beyond float rounding.
  const double pad = 1e-3 + 1e-3 * prim.radius;
  RTCBounds* b = args->bounds_o;
  b->lower_x = static_cast<float>(prim.lower.x() - pad);
  b->lower_y = static_cast<float>(prim.lower.y() - pad);
  b->lower_z = static_cast<float>(prim.lower.z() - pad);
  b->upper_x = static_cast<float>(prim.upper.x() + pad);
  b->upper_y = static_cast<float>(prim.upper.y() + pad);
  b->upper_z = static_cast<float>(prim.upper.z() + pad);
}

// The queries below are single rays (rtcIntersect1 / rtcOccluded1), so N is always 1.
// Intersects one primitive in double precision; true when it gave a nearer hit.
bool test_primitive(void* user, unsigned prim_id, RTCIntersectContext* context) {
  auto* ctx = reinterpret_cast<QueryContext*>(context);
  const auto* data = static_cast<const SceneData*>(user);
  const double before = ctx->t_best;
  intersect_primitive(*data, static_cast<int>(prim_id), *ctx);
  return ctx->t_best < before;
}

void intersect_callback(const RTCIntersectFunctionNArguments* args) {
  assert(args->N == 1);
  if (!args->valid[0]) return;
  // A triangle hit found earlier in the traversal shortened the ray: only nearer hits count.
  auto* hit_ray = reinterpret_cast<RTCRayHit*>(args->rayhit);
  auto* query = reinterpret_cast<QueryContext*>(args->context);
  if (static_cast<const SceneData*>(args->geometryUserPtr)->has_meshes &&
      hit_ray->hit.geomID != RTC_INVALID_GEOMETRY_ID && hit_ray->hit.geomID != args->geomID) {
    query->t_best = std::min(query->t_best, static_cast<double>(hit_ray->ray.tfar));
    query->best_primitive = -1;
  }
  if (!test_primitive(args->geometryUserPtr, args->primID, args->context)) return;
  // Tell Embree, so that it culls farther candidates (float is conservative enough: our own
  // double-precision t_best decides).
  const auto* ctx = reinterpret_cast<const QueryContext*>(args->context);
  auto* rayhit = reinterpret_cast<RTCRayHit*>(args->rayhit);
  rayhit->ray.tfar = std::nextafter(static_cast<float>(ctx->t_best), std::numeric_limits<float>::infinity());
  rayhit->hit.geomID = args->geomID;
  rayhit->hit.primID = args->primID;
}

void occluded_callback(const RTCOccludedFunctionNArguments* args) {
  assert(args->N == 1);
  // Any hit in the interval occludes: Embree's convention is tfar = -inf.
  if (args->valid[0] && test_primitive(args->geometryUserPtr, args->primID, args->context))
    reinterpret_cast<RTCRay*>(args->ray)->tfar = -std::numeric_limits<float>::infinity();
}

/// The tear meniscus is no shadow: occlusion queries pass through its triangles (a thin
/// dielectric that transmits all but its Fresnel reflection; docs/rendering.md#tear-meniscus).
void pass_through_filter(const RTCFilterFunctionNArguments* args) {
  for (unsigned i = 0; i < args->N; ++i) args->valid[i] = 0;
}

/// Whether a mesh is a tear meniscus: all of its triangles marked so (a mesh with only some
/// of them is refused: the tracer treats meshes whole).
bool is_meniscus_mesh(const model::TriangleMesh& mesh, std::size_t index) {
  const auto count = static_cast<std::size_t>(
      std::count(mesh.parts.begin(), mesh.parts.end(), model::MeshPart::tear_meniscus));
  if (count != 0 && count != mesh.triangles.size())
    throw std::invalid_argument("RayTracer: mesh " + std::to_string(index) +
                                " mixes tear-meniscus triangles with others");
  return count != 0;
}

bool same_positions(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin());
}

bool same_pose(const EyePose& a, const EyePose& b) {
  return a.cornea_centre == b.cornea_centre && a.eyeball_centre == b.eyeball_centre &&
         a.pupil_centre == b.pupil_centre && a.optical_axis == b.optical_axis;
}

using EyesAtKeys = std::vector<std::vector<const model::Eye*>>;

/// The checks on the keys: at least one eye, at most two, and every key (and every time of
/// the sweep) with the same eyes, meshes and hairs.
void check_keys(const EyesAtKeys& eyes_at_keys, const std::vector<const model::Face*>& face_at_keys,
                const EyesAtKeys& sweep) {
  if (eyes_at_keys.empty() || eyes_at_keys.front().empty()) throw std::invalid_argument("RayTracer: no eye");
  if (face_at_keys.size() != eyes_at_keys.size())
    throw std::invalid_argument("RayTracer: the eyes and the face need the same keys");
  const std::vector<const model::Eye*>& eyes = eyes_at_keys.front();
  if (eyes.size() > 2) throw std::invalid_argument("RayTracer: at most two eyes");
  const model::Face& face = *face_at_keys.front();
  for (std::size_t k = 1; k < eyes_at_keys.size(); ++k)
    if (eyes_at_keys[k].size() != eyes.size() || face_at_keys[k]->meshes.size() != face.meshes.size() ||
        face_at_keys[k]->hairs.size() != face.hairs.size())
      throw std::invalid_argument("RayTracer: the keys differ in their eyes, meshes or hairs");
  for (const auto& at : sweep)
    if (at.size() != eyes.size()) throw std::invalid_argument("RayTracer: the eye sweep differs in its eyes");
}

/// How an eye moves over the sweep, for its bounds.
struct EyeMotion {
  bool moves = false;
  double reach = 0.0;        // how far it reaches from its centre at any orientation: its
                             // eyeball, its corneal apex and the rim of its iris disc
  double reach_shift = 0.0;  // the farthest its centre gets from the first key's
  double step = 0.0;         // the largest move of its centre between two times of the sweep
};

/// A ball around the first key's centroid of `points` that reaches every key's points
/// (grown by their radii, for hairs), 1e-3 mm more for single-precision intersection: a mesh
/// or hair in motion moves linearly between its keys, so its keys' balls hold it.
template <class PointsAtKey>
BoundingBall ball_over_keys(const std::vector<Vec3>& first, std::size_t key_count, PointsAtKey&& at_key) {
  Vec3 centroid = Vec3::Zero();
  for (const auto& p : first) centroid += p / static_cast<double>(first.size());
  double radius = 0.0;
  for (std::size_t key = 0; key < key_count; ++key) radius = std::max(radius, at_key(key, centroid));
  return {centroid, radius + 1e-3};
}

}  // namespace

struct RayTracer::Impl {
  std::string error;  // the first error Embree reported
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCScene eye_scene = nullptr;  // the eyes and the LEDs alone
  RTCScene meniscus_scene = nullptr;  // the face's tear menisci alone (none without)
  std::vector<int> meniscus_mesh_index;  // per geometry of meniscus_scene: its mesh
  SceneData data;
  unsigned eye_geometry_id = 0;
  std::vector<unsigned> mesh_geometry_ids;  // Embree id of each triangle mesh, in order
  std::vector<model::TriangleMesh> meshes;  // kept for the vertex normals and parts (the first key's)
  /// Per mesh: its vertices and normals at the keys when it moves (empty when it is static).
  struct MeshKeys {
    std::vector<std::vector<Vec3>> positions, normals;
  };
  std::vector<MeshKeys> mesh_keys;
  unsigned hair_geometry_id = RTC_INVALID_GEOMETRY_ID;
  bool face_moves = false;
  std::vector<BoundingBall> balls, specular_balls;

  ~Impl() {
    if (eye_scene) rtcReleaseScene(eye_scene);
    if (meniscus_scene) rtcReleaseScene(meniscus_scene);
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  // The construction's steps, in order.
  std::vector<EyeMotion> add_eyes(const std::vector<const model::Eye*>& eyes, const EyesAtKeys& sweep);
  void add_leds(const std::vector<model::Led>& leds);
  void box_primitives(const std::vector<EyeMotion>& motion, const EyesAtKeys& sweep);
  void create_scenes();
  void add_bounding_balls(const std::vector<const model::Eye*>& eyes, const std::vector<EyeMotion>& motion,
                          const std::vector<model::Led>& leds, const std::vector<const model::Face*>& face_at_keys);
  void add_meshes(const std::vector<const model::Face*>& face_at_keys);
  void add_hairs(const std::vector<const model::Face*>& face_at_keys);
  /// A triangle hit of mesh `mesh_index` completed (point, shading normal at the ray's time).
  SurfaceHit mesh_hit(int mesh_index, const RTCRayHit& rayhit, const Vec3& origin, const Vec3& dir) const;
};

EyePose EyePose::of(const model::Eye& eye) {
  return {eye.cornea_centre_world(), eye.eyeball_centre_world(), eye.pupil_centre_world(), eye.optical_axis_world()};
}

const std::vector<BoundingBall>& RayTracer::bounding_balls() const { return impl_->balls; }
const std::vector<BoundingBall>& RayTracer::specular_bounding_balls() const { return impl_->specular_balls; }
bool RayTracer::face_moves() const { return impl_->face_moves; }

RayTracer::RayTracer(const model::Eye& eye, const std::vector<model::Led>& leds, const model::Face& face)
    : RayTracer(std::vector<const model::Eye*>{&eye}, leds, face) {}

RayTracer::RayTracer(const std::vector<const model::Eye*>& eyes, const std::vector<model::Led>& leds,
                     const model::Face& face)
    : RayTracer(EyesAtKeys{eyes}, leds, std::vector<const model::Face*>{&face}) {}

RayTracer::RayTracer(const EyesAtKeys& eyes_at_keys, const std::vector<model::Led>& leds,
                     const std::vector<const model::Face*>& face_at_keys, const EyesAtKeys* eye_sweep)
    : impl_(std::make_unique<Impl>()) {
  const EyesAtKeys& sweep = eye_sweep ? *eye_sweep : eyes_at_keys;
  check_keys(eyes_at_keys, face_at_keys, sweep);
  const std::vector<EyeMotion> motion = impl_->add_eyes(eyes_at_keys.front(), sweep);
  impl_->add_leds(leds);
  impl_->box_primitives(motion, sweep);
  impl_->create_scenes();
  impl_->add_bounding_balls(eyes_at_keys.front(), motion, leds, face_at_keys);
  impl_->add_meshes(face_at_keys);
  impl_->add_hairs(face_at_keys);
  rtcCommitScene(impl_->scene);
  if (!impl_->error.empty()) throw std::runtime_error(impl_->error);
}

RayTracer::~RayTracer() = default;

/// Each eye's shape and its analytic primitives (in the order of surface_rows), and how it
/// moves over the sweep.
std::vector<EyeMotion> RayTracer::Impl::add_eyes(const std::vector<const model::Eye*>& eyes,
                                                 const EyesAtKeys& sweep) {
  std::vector<EyeMotion> motion(eyes.size());
  for (std::size_t k = 0; k < eyes.size(); ++k) {
    const model::Eye& eye = *eyes[k];
    const auto& g = eye.geometry();
    EyeData e;
    e.pose = EyePose::of(eye);
    e.cornea_radius = g.cornea_radius_mm;
    e.eyeball_radius = g.eyeball_radius_mm;
    e.limbus_z_rel_cornea = g.limbus_plane_z_mm() - g.cornea_centre_offset_mm;
    e.pupil_radius = g.pupil_radius_mm;
    data.eyes.push_back(e);
    for (const SurfaceRow& row : surface_rows)
      if (row.eye_primitive)
        data.primitives.push_back(primitive_of(row.surface, Vec3::Zero(), g.*row.radius, -1, static_cast<int>(k)));
    EyeMotion& m = motion[k];
    m.reach = std::max({g.eyeball_radius_mm, g.apex_z_mm(), std::hypot(g.iris_radius_mm, g.iris_plane_z_mm())});
    for (std::size_t i = 0; i < sweep.size(); ++i) {
      const model::Eye& at = *sweep[i][k];
      m.moves = m.moves || !same_pose(EyePose::of(at), e.pose);
      m.reach_shift = std::max(m.reach_shift, (at.eyeball_centre_world() - e.pose.eyeball_centre).norm());
      if (i > 0)
        m.step = std::max(m.step, (at.eyeball_centre_world() - sweep[i - 1][k]->eyeball_centre_world()).norm());
    }
  }
  return motion;
}

void RayTracer::Impl::add_leds(const std::vector<model::Led>& leds) {
  for (std::size_t i = 0; i < leds.size(); ++i)
    data.primitives.push_back(primitive_of(Surface::led, leds[i].position_world(), leds[i].parameters().radius_mm,
                                           static_cast<int>(i), 0));
}

/// Every primitive's axis-aligned box: exact for a still eye and the LEDs; for an eye in
/// motion, the union of its reach's boxes at the sweep's times, grown by the largest step
/// between them (its centre's path between two times stays that close).
void RayTracer::Impl::box_primitives(const std::vector<EyeMotion>& motion, const EyesAtKeys& sweep) {
  for (Primitive& p : data.primitives) {
    const SurfaceRow& row = surface_row(p.surface);
    const std::size_t k = static_cast<std::size_t>(p.eye);
    const EyePose& e = data.eyes[k].pose;
    if (row.of_eye && motion[k].moves) {
      const double r = motion[k].reach + motion[k].step;
      p.lower = Vec3::Constant(std::numeric_limits<double>::infinity());
      p.upper = -p.lower;
      for (const auto& at : sweep) {
        const Vec3 c = at[k]->eyeball_centre_world();
        p.lower = p.lower.cwiseMin(c - Vec3::Constant(r));
        p.upper = p.upper.cwiseMax(c + Vec3::Constant(r));
      }
      continue;
    }
    const Vec3& centre = centre_of(p, e);
    switch (row.shape) {
      case Shape::sphere:
        if (row.clip == Clip::beyond_limbus) {
          cap_box(centre, p.radius, e.optical_axis, data.eyes[k].limbus_z_rel_cornea, p.lower, p.upper);
        } else {
          p.lower = centre - Vec3::Constant(p.radius);
          p.upper = centre + Vec3::Constant(p.radius);
        }
        break;
      case Shape::iris_plane:
        disc_box(centre, e.optical_axis, p.radius, p.lower, p.upper);
        break;
      case Shape::triangles:
      case Shape::curves:
        break;  // not user primitives
    }
  }
}

/// The device, the scene and the eyes' and LEDs' scene, each holding the user primitives.
void RayTracer::Impl::create_scenes() {
  // Default configuration: "threads=N" would cap the process-wide TBB concurrency, which the
  // renderer's own parallel loops share.
  device = rtcNewDevice(nullptr);
  if (device == nullptr) throw std::runtime_error("Embree: cannot create a device");
  rtcSetDeviceErrorFunction(device, error_callback, &error);
  scene = rtcNewScene(device);
  // Watertight triangles: a ray through an edge shared by two triangles meets one of them
  // (Embree's robust mode; no slower in the benchmarks).
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);

  // The eyes' and LEDs' user primitives, in the scene and again in a scene of their own.
  auto attach_user_primitives = [&](RTCScene target) {
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geometry, static_cast<unsigned>(data.primitives.size()));
    rtcSetGeometryUserData(geometry, &data);
    rtcSetGeometryBoundsFunction(geometry, bounds_callback, nullptr);
    rtcSetGeometryIntersectFunction(geometry, intersect_callback);
    rtcSetGeometryOccludedFunction(geometry, occluded_callback);
    rtcCommitGeometry(geometry);
    const unsigned id = rtcAttachGeometry(target, geometry);
    rtcReleaseGeometry(geometry);
    return id;
  };
  eye_geometry_id = attach_user_primitives(scene);
  eye_scene = rtcNewScene(device);
  attach_user_primitives(eye_scene);
  rtcCommitScene(eye_scene);
}

/// Bounding balls: the eyeball sphere (sclera, iris and pupil lie on or inside it), a ball
/// around the corneal cap (centred on the limbus circle's centre, reaching the limbus and the
/// apex: sqrt(rho_l^2 + (z_apex - z_l)^2)), each LED's sphere (these are the specular balls)
/// and each mesh's and hair's ball (around its vertices' centroid); 1e-6 mm of margin, and
/// 1e-3 mm more for the face's single-precision intersection. An eye in motion: one ball
/// around its first key's centre that holds its reach wherever its centre goes.
void RayTracer::Impl::add_bounding_balls(const std::vector<const model::Eye*>& eyes,
                                         const std::vector<EyeMotion>& motion,
                                         const std::vector<model::Led>& leds,
                                         const std::vector<const model::Face*>& face_at_keys) {
  for (std::size_t k = 0; k < eyes.size(); ++k) {
    const model::Eye* eye = eyes[k];
    const auto& g = eye->geometry();
    if (motion[k].moves) {
      balls.push_back({eye->eyeball_centre_world(), motion[k].reach + motion[k].reach_shift + motion[k].step + 1e-6});
      continue;
    }
    balls.push_back({eye->eyeball_centre_world(), g.eyeball_radius_mm + 1e-6});
    balls.push_back({eye->limbus_centre_world(),
                     std::hypot(g.limbus_radius_mm(), g.apex_z_mm() - g.limbus_plane_z_mm()) + 1e-6});
  }
  for (const auto& led : leds) balls.push_back({led.position_world(), led.parameters().radius_mm + 1e-6});
  specular_balls = balls;
  const std::size_t key_count = face_at_keys.size();
  const model::Face& face = *face_at_keys.front();
  for (std::size_t i = 0; i < face.meshes.size(); ++i) {
    if (face.meshes[i].positions.empty()) continue;
    balls.push_back(ball_over_keys(face.meshes[i].positions, key_count, [&](std::size_t key, const Vec3& centroid) {
      double radius = 0.0;
      for (const auto& p : face_at_keys[key]->meshes[i].positions) radius = std::max(radius, (p - centroid).norm());
      return radius;
    }));
    // A tear meniscus reflects: its balls are specular ones too, a ball per run of 256
    // triangles (a few columns of the strip, about a millimetre long), not the one ball around
    // the whole arc of the strip, which would cover most of the eye's image.
    if (is_meniscus_mesh(face.meshes[i], i)) {
      const auto& mesh = face.meshes[i];
      constexpr std::size_t run = 256;
      for (std::size_t first = 0; first < mesh.triangles.size(); first += run) {
        std::vector<int> vertices;
        for (std::size_t t = first; t < std::min(first + run, mesh.triangles.size()); ++t)
          vertices.insert(vertices.end(), mesh.triangles[t].begin(), mesh.triangles[t].end());
        std::sort(vertices.begin(), vertices.end());
        vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
        Vec3 centroid = Vec3::Zero();
        for (const int v : vertices) centroid += mesh.positions[v] / static_cast<double>(vertices.size());
        double radius = 0.0;
        for (std::size_t key = 0; key < key_count; ++key)
          for (const int v : vertices) radius = std::max(radius, (face_at_keys[key]->meshes[i].positions[v] - centroid).norm());
        specular_balls.push_back({centroid, radius + 1e-3});
      }
    }
  }
  for (std::size_t h = 0; h < face.hairs.size(); ++h) {
    if (face.hairs[h].points.empty()) continue;
    balls.push_back(ball_over_keys(face.hairs[h].points, key_count, [&](std::size_t key, const Vec3& centroid) {
      const auto& at_key = face_at_keys[key]->hairs[h];
      double radius = 0.0;
      for (std::size_t i = 0; i < at_key.points.size(); ++i)
        radius = std::max(radius, (at_key.points[i] - centroid).norm() + at_key.radii_mm[i]);
      return radius;
    }));
  }
}

/// The face's meshes as Embree triangle geometry: static, or one vertex buffer per key
/// (Embree's linear motion blur, the ray's time in [0, 1] across the keys).
void RayTracer::Impl::add_meshes(const std::vector<const model::Face*>& face_at_keys) {
  const std::size_t key_count = face_at_keys.size();
  meshes = face_at_keys.front()->meshes;
  mesh_keys.assign(meshes.size(), {});
  data.has_meshes = !meshes.empty();
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const auto& mesh = meshes[i];
    bool moves = false;
    for (std::size_t key = 1; key < key_count; ++key) {
      const auto& at_key = face_at_keys[key]->meshes[i];
      if (at_key.triangles != mesh.triangles || at_key.positions.size() != mesh.positions.size())
        throw std::invalid_argument("RayTracer: mesh " + std::to_string(i) + " changes its triangles between keys");
      moves = moves || !same_positions(at_key.positions, mesh.positions);
    }
    if (moves)
      for (std::size_t key = 0; key < key_count; ++key) {
        mesh_keys[i].positions.push_back(face_at_keys[key]->meshes[i].positions);
        mesh_keys[i].normals.push_back(face_at_keys[key]->meshes[i].normals);
      }
    face_moves = face_moves || moves;
    const bool meniscus = is_meniscus_mesh(mesh, i);
    // The same triangles (the same float vertices) in the scene and, for a meniscus, again
    // in the menisci's own scene.
    auto make_geometry = [&](bool pass_shadows) {
      RTCGeometry tri = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      const std::size_t steps = moves ? key_count : 1;
      if (moves) rtcSetGeometryTimeStepCount(tri, static_cast<unsigned>(steps));
      for (std::size_t step = 0; step < steps; ++step) {
        const auto& positions = face_at_keys[step]->meshes[i].positions;
        auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(tri, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step),
                                                                     RTC_FORMAT_FLOAT3, 3 * sizeof(float), positions.size()));
        for (std::size_t v = 0; v < positions.size(); ++v)
          for (int a = 0; a < 3; ++a) vertices[3 * v + a] = static_cast<float>(positions[v][a]);
      }
      auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          tri, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
      for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int a = 0; a < 3; ++a) indices[3 * t + a] = static_cast<unsigned>(mesh.triangles[t][a]);
      if (pass_shadows) rtcSetGeometryOccludedFilterFunction(tri, pass_through_filter);
      rtcCommitGeometry(tri);
      return tri;
    };
    RTCGeometry tri = make_geometry(meniscus);
    mesh_geometry_ids.push_back(rtcAttachGeometry(scene, tri));
    rtcReleaseGeometry(tri);
    if (meniscus) {
      if (!meniscus_scene) {
        meniscus_scene = rtcNewScene(device);
        rtcSetSceneFlags(meniscus_scene, RTC_SCENE_FLAG_ROBUST);
      }
      RTCGeometry copy = make_geometry(false);
      const unsigned id = rtcAttachGeometry(meniscus_scene, copy);
      rtcReleaseGeometry(copy);
      if (meniscus_mesh_index.size() <= id) meniscus_mesh_index.resize(id + 1, -1);
      meniscus_mesh_index[id] = static_cast<int>(i);
    }
  }
  if (meniscus_scene) rtcCommitScene(meniscus_scene);
}

/// The hairs as one geometry of round linear curves: control points (x, y, z, r), one index
/// per segment (its first point), and flags telling each segment its neighbours, so that
/// Embree joins a hair's segments and caps only its ends; one vertex buffer per key when any
/// hair moves.
void RayTracer::Impl::add_hairs(const std::vector<const model::Face*>& face_at_keys) {
  const std::size_t key_count = face_at_keys.size();
  const model::Face& face = *face_at_keys.front();
  data.has_meshes = data.has_meshes || !face.hairs.empty();
  std::size_t hair_points = 0, hair_segments = 0;
  bool hairs_move = false;
  for (std::size_t h = 0; h < face.hairs.size(); ++h) {
    const auto& hair = face.hairs[h];
    for (std::size_t key = 1; key < key_count; ++key) {
      const auto& at_key = face_at_keys[key]->hairs[h];
      if (at_key.points.size() != hair.points.size() || at_key.radii_mm.size() != hair.radii_mm.size())
        throw std::invalid_argument("RayTracer: hair " + std::to_string(h) + " changes its points between keys");
      hairs_move = hairs_move || !same_positions(at_key.points, hair.points) || at_key.radii_mm != hair.radii_mm;
    }
    if (hair.points.size() >= 2) {
      hair_points += hair.points.size();
      hair_segments += hair.points.size() - 1;
    }
  }
  face_moves = face_moves || hairs_move;
  if (hair_segments == 0) return;
  RTCGeometry curves = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
  const std::size_t steps = hairs_move ? key_count : 1;
  if (hairs_move) rtcSetGeometryTimeStepCount(curves, static_cast<unsigned>(steps));
  for (std::size_t step = 0; step < steps; ++step) {
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(curves, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step),
                                                                 RTC_FORMAT_FLOAT4, 4 * sizeof(float), hair_points));
    std::size_t v = 0;
    for (const auto& hair : face_at_keys[step]->hairs) {
      if (hair.points.size() < 2) continue;
      for (std::size_t i = 0; i < hair.points.size(); ++i) {
        for (int a = 0; a < 3; ++a) vertices[4 * (v + i) + a] = static_cast<float>(hair.points[i][a]);
        vertices[4 * (v + i) + 3] = static_cast<float>(hair.radii_mm[i]);
      }
      v += hair.points.size();
    }
  }
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      curves, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(unsigned), hair_segments));
  auto* flags = static_cast<unsigned char*>(rtcSetNewGeometryBuffer(
      curves, RTC_BUFFER_TYPE_FLAGS, 0, RTC_FORMAT_UCHAR, sizeof(unsigned char), hair_segments));
  std::size_t v = 0, seg = 0;
  for (const auto& hair : face.hairs) {
    if (hair.points.size() < 2) continue;
    for (std::size_t i = 0; i + 1 < hair.points.size(); ++i) {
      indices[seg] = static_cast<unsigned>(v + i);
      unsigned char f = 0;
      if (i > 0) f |= RTC_CURVE_FLAG_NEIGHBOR_LEFT;
      if (i + 2 < hair.points.size()) f |= RTC_CURVE_FLAG_NEIGHBOR_RIGHT;
      flags[seg] = f;
      ++seg;
    }
    v += hair.points.size();
  }
  rtcCommitGeometry(curves);
  hair_geometry_id = rtcAttachGeometry(scene, curves);
  rtcReleaseGeometry(curves);
}

namespace {

/// A query's double-precision context and Embree's single-precision ray (tfar left to the
/// caller: the two queries round it differently).
QueryContext make_context(const Vec3& origin, const Vec3& dir, double t_min, double t_max, const Instant* at) {
  QueryContext ctx;
  rtcInitIntersectContext(&ctx.base);
  if (at) ctx.poses = at->eyes.data();
  ctx.origin = origin;
  ctx.dir = dir;
  ctx.t_min = t_min;
  ctx.t_best = t_max;
  return ctx;
}

void fill_ray(RTCRay& ray, const Vec3& origin, const Vec3& dir, double t_min, bool has_meshes, const Instant* at) {
  ray.org_x = static_cast<float>(origin.x());
  ray.org_y = static_cast<float>(origin.y());
  ray.org_z = static_cast<float>(origin.z());
  ray.dir_x = static_cast<float>(dir.x());
  ray.dir_y = static_cast<float>(dir.y());
  ray.dir_z = static_cast<float>(dir.z());
  // The callbacks apply t_min and t_max in double precision; Embree's triangles use tnear.
  ray.tnear = has_meshes ? static_cast<float>(t_min) : 0.0f;
  ray.mask = 0xFFFFFFFFu;
  ray.flags = 0;
  ray.time = at ? static_cast<float>(std::clamp(at->key_time, 0.0, 1.0)) : 0.0f;
}

}  // namespace

SurfaceHit RayTracer::Impl::mesh_hit(int mesh_index, const RTCRayHit& rayhit, const Vec3& origin,
                                     const Vec3& dir) const {
  const model::TriangleMesh& mesh = meshes[mesh_index];
  const auto& tri = mesh.triangles[rayhit.hit.primID];
  const double u = rayhit.hit.u, v = rayhit.hit.v;
  SurfaceHit h;
  h.surface = Surface::skin;
  h.mesh_index = mesh_index;
  h.mesh_part = mesh.part(rayhit.hit.primID);
  if (h.mesh_part == model::MeshPart::tear_meniscus) h.surface = Surface::tear_meniscus;
  h.t = rayhit.ray.tfar;
  h.point = origin + h.t * dir;
  // The triangle's vertices and normals at the ray's time: as built, or (in motion)
  // interpolated linearly between the two keys around it, as Embree interpolates them.
  Vec3 corner[3], corner_normal[3];
  const auto& keys = mesh_keys[mesh_index];
  if (keys.positions.empty()) {
    for (int a = 0; a < 3; ++a) {
      corner[a] = mesh.positions[tri[a]];
      corner_normal[a] = mesh.normals[tri[a]];
    }
  } else {
    const double segments = static_cast<double>(keys.positions.size() - 1);
    const double time = static_cast<double>(rayhit.ray.time) * segments;
    const std::size_t k = std::min(static_cast<std::size_t>(time), keys.positions.size() - 2);
    const double f = time - static_cast<double>(k);
    for (int a = 0; a < 3; ++a) {
      corner[a] = (1.0 - f) * keys.positions[k][tri[a]] + f * keys.positions[k + 1][tri[a]];
      corner_normal[a] = (1.0 - f) * keys.normals[k][tri[a]] + f * keys.normals[k + 1][tri[a]];
    }
  }
  Vec3 n = (1.0 - u - v) * corner_normal[0] + u * corner_normal[1] + v * corner_normal[2];
  const Vec3 geometric = (corner[1] - corner[0]).cross(corner[2] - corner[0]);
  // The interpolated normal, on the geometric normal's side (the mesh is outward-oriented).
  h.geometric_normal = geometric.normalized();
  if (n.dot(geometric) < 0.0) n = geometric;
  h.normal = n.normalized();
  return h;
}

bool RayTracer::occluded(const Vec3& origin, const Vec3& dir, double t_min, double t_max, const Instant* at) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max, at);
  RTCRay ray;
  fill_ray(ray, origin, dir, t_min, impl_->data.has_meshes, at);
  ray.tfar = std::nextafter(static_cast<float>(std::min(t_max, 3.0e38)), std::numeric_limits<float>::infinity());
  rtcOccluded1(impl_->scene, &ctx.base, &ray);
  // A user primitive recorded a hit, or Embree's triangles found one (tfar = -inf).
  return ctx.best_primitive >= 0 || ray.tfar == -std::numeric_limits<float>::infinity();
}

std::optional<SurfaceHit> RayTracer::intersect(const Vec3& origin, const Vec3& dir, double t_min,
                                               double t_max, const Instant* at) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max, at);
  RTCRayHit rayhit;
  fill_ray(rayhit.ray, origin, dir, t_min, impl_->data.has_meshes, at);
  rayhit.ray.tfar = static_cast<float>(std::min(t_max, 3.0e38));
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx.base, &rayhit);
  // Embree keeps the nearest hit it accepted: a triangle, or the eye's user geometry (whose
  // callbacks shorten the ray to their double-precision hit).
  if (rayhit.hit.geomID != RTC_INVALID_GEOMETRY_ID && rayhit.hit.geomID == impl_->hair_geometry_id) {
    SurfaceHit h;
    h.surface = Surface::hair;
    h.t = rayhit.ray.tfar;
    h.point = origin + h.t * dir;
    // Embree's Ng for round curves: the surface's (unnormalised) normal.
    const Vec3 n(rayhit.hit.Ng_x, rayhit.hit.Ng_y, rayhit.hit.Ng_z);
    h.normal = n.squaredNorm() > 0.0 ? Vec3(n.normalized()) : Vec3(-dir);
    h.geometric_normal = h.normal;
    return h;
  }
  if (rayhit.hit.geomID != RTC_INVALID_GEOMETRY_ID && rayhit.hit.geomID != impl_->eye_geometry_id) {
    const auto it = std::find(impl_->mesh_geometry_ids.begin(), impl_->mesh_geometry_ids.end(), rayhit.hit.geomID);
    return impl_->mesh_hit(static_cast<int>(it - impl_->mesh_geometry_ids.begin()), rayhit, origin, dir);
  }
  if (ctx.best_primitive < 0) return std::nullopt;
  return complete_hit(impl_->data, ctx);
}

bool RayTracer::has_face() const { return impl_->data.has_meshes; }
bool RayTracer::has_specular_face() const { return impl_->meniscus_scene != nullptr; }

std::optional<SurfaceHit> RayTracer::intersect_specular_face(const Vec3& origin, const Vec3& dir, double t_min,
                                                             double t_max, const Instant* at) const {
  if (!impl_->meniscus_scene) return std::nullopt;
  QueryContext ctx = make_context(origin, dir, t_min, t_max, at);
  RTCRayHit rayhit;
  fill_ray(rayhit.ray, origin, dir, t_min, true, at);
  rayhit.ray.tfar = static_cast<float>(std::min(t_max, 3.0e38));
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->meniscus_scene, &ctx.base, &rayhit);
  if (rayhit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  return impl_->mesh_hit(impl_->meniscus_mesh_index[rayhit.hit.geomID], rayhit, origin, dir);
}

std::optional<SurfaceHit> RayTracer::intersect_eyes_and_leds(const Vec3& origin, const Vec3& dir, double t_min,
                                                             double t_max, const Instant* at) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max, at);
  RTCRayHit rayhit;
  // tnear 0 as in a scene without meshes: the callbacks apply t_min in double precision.
  fill_ray(rayhit.ray, origin, dir, t_min, false, at);
  rayhit.ray.tfar = static_cast<float>(std::min(t_max, 3.0e38));
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->eye_scene, &ctx.base, &rayhit);
  if (ctx.best_primitive < 0) return std::nullopt;
  return complete_hit(impl_->data, ctx);
}

}  // namespace eyeray::render
