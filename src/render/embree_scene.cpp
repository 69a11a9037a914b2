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
  Vec3 origin, dir;
  double t_min = 0.0, t_best = 0.0;
  int best_primitive = -1;  // the hit is completed (point, normal) once, after the traversal
};
// Embree hands the callbacks &base, which is cast back to the whole context.
static_assert(std::is_standard_layout_v<QueryContext>);

/// One analytic surface of the scene.
struct Primitive {
  Surface surface;
  Vec3 centre;        // sphere centre, or the pupil centre for the iris plane
  double radius;      // sphere radius, or the iris radius
  int led_index = -1;
  int eye = 0;        // which eye (for the eye's surfaces)
  Vec3 lower = Vec3::Zero(), upper = Vec3::Zero();  // its axis-aligned bounding box
};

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
  Vec3 cornea_centre, eyeball_centre, optical_axis;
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

/// Tests one primitive: records its nearest valid hit in (t_min, t_best).
void intersect_primitive(const SceneData& data, int index, QueryContext& ctx) {
  const Primitive& prim = data.primitives[index];
  const EyeData& eye = data.eyes[prim.eye];
  const Vec3& o = ctx.origin;
  const Vec3& d = ctx.dir;
  switch (prim.surface) {
    case Surface::cornea:
    case Surface::sclera:
    case Surface::led: {
      double t[2];
      if (!sphere_roots(o, d, prim.centre, prim.radius, t[0], t[1])) return;
      for (const double ti : t) {
        if (!(ti > ctx.t_min && ti < ctx.t_best)) continue;
        if (prim.surface != Surface::led) {
          const Vec3 p = o + ti * d;
          if (prim.surface == Surface::cornea &&
              (p - eye.cornea_centre).dot(eye.optical_axis) <= eye.limbus_z_rel_cornea)
            continue;  // the part of the corneal sphere inside the eyeball is not a surface
          if (prim.surface == Surface::sclera &&
              (p - eye.cornea_centre).squaredNorm() <= eye.cornea_radius * eye.cornea_radius)
            continue;  // the part of the eyeball sphere under the cornea is not a surface
        }
        consider(ctx, ti, index);
        return;  // the nearer valid root wins
      }
      return;
    }
    case Surface::iris:
    case Surface::pupil: {
      const double denom = d.dot(eye.optical_axis);
      if (std::abs(denom) < 1e-300) return;
      const double ti = (prim.centre - o).dot(eye.optical_axis) / denom;
      if (!(ti > ctx.t_min && ti < ctx.t_best)) return;
      if ((o + ti * d - prim.centre).squaredNorm() > prim.radius * prim.radius) return;
      consider(ctx, ti, index);
      return;
    }
    case Surface::skin:
    case Surface::hair:
      return;  // Embree's own geometry, never a user primitive
  }
}

/// The hit record of the best primitive at distance t.
SurfaceHit complete_hit(const SceneData& data, const QueryContext& ctx) {
  const Primitive& prim = data.primitives[ctx.best_primitive];
  const EyeData& eye = data.eyes[prim.eye];
  SurfaceHit h;
  h.surface = prim.surface;
  h.eye_index = prim.eye;
  h.t = ctx.t_best;
  h.point = ctx.origin + ctx.t_best * ctx.dir;
  h.led_index = prim.led_index;
  if (prim.surface == Surface::iris || prim.surface == Surface::pupil) {
    const double rho = (h.point - prim.centre).norm();
    h.surface = rho < eye.pupil_radius ? Surface::pupil : Surface::iris;
    h.normal = eye.optical_axis;
    h.iris_radius_mm = rho;
  } else {
    h.normal = (h.point - prim.centre) / prim.radius;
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

}  // namespace

struct RayTracer::Impl {
  std::string error;  // the first error Embree reported
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCScene eye_scene = nullptr;  // the eyes and the LEDs alone
  SceneData data;
  unsigned eye_geometry_id = 0;
  std::vector<unsigned> mesh_geometry_ids;  // Embree id of each triangle mesh, in order
  std::vector<model::TriangleMesh> meshes;  // kept for the vertex normals and parts
  unsigned hair_geometry_id = RTC_INVALID_GEOMETRY_ID;
  std::vector<RayTracer::Ball> balls, specular_balls;
};

const std::vector<RayTracer::Ball>& RayTracer::bounding_balls() const { return impl_->balls; }
const std::vector<RayTracer::Ball>& RayTracer::specular_bounding_balls() const { return impl_->specular_balls; }

RayTracer::RayTracer(const model::Eye& eye, const std::vector<model::Led>& leds, const model::Face& face)
    : RayTracer(std::vector<const model::Eye*>{&eye}, leds, face) {}

RayTracer::RayTracer(const std::vector<const model::Eye*>& eyes, const std::vector<model::Led>& leds,
                     const model::Face& face)
    : impl_(std::make_unique<Impl>()) {
  if (eyes.empty()) throw std::invalid_argument("RayTracer: no eye");
  const std::vector<model::TriangleMesh>& meshes = face.meshes;
  SceneData& d = impl_->data;
  for (std::size_t k = 0; k < eyes.size(); ++k) {
    const model::Eye& eye = *eyes[k];
    const auto& g = eye.geometry();
    EyeData e;
    e.cornea_centre = eye.cornea_centre_world();
    e.eyeball_centre = eye.eyeball_centre_world();
    e.optical_axis = eye.optical_axis_world();
    e.cornea_radius = g.cornea_radius_mm;
    e.eyeball_radius = g.eyeball_radius_mm;
    e.limbus_z_rel_cornea = g.limbus_plane_z_mm() - g.cornea_centre_offset_mm;
    e.pupil_radius = g.pupil_radius_mm;
    d.eyes.push_back(e);
    const int ki = static_cast<int>(k);
    d.primitives.push_back({Surface::cornea, e.cornea_centre, g.cornea_radius_mm, -1, ki});
    d.primitives.push_back({Surface::sclera, e.eyeball_centre, g.eyeball_radius_mm, -1, ki});
    d.primitives.push_back({Surface::iris, eye.pupil_centre_world(), g.iris_radius_mm, -1, ki});
  }
  for (std::size_t i = 0; i < leds.size(); ++i)
    d.primitives.push_back({Surface::led, leds[i].position_world(), leds[i].parameters().radius_mm,
                            static_cast<int>(i)});
  for (Primitive& p : d.primitives) {
    const EyeData& e = d.eyes[p.eye];
    switch (p.surface) {
      case Surface::cornea:
        cap_box(p.centre, p.radius, e.optical_axis, e.limbus_z_rel_cornea, p.lower, p.upper);
        break;
      case Surface::iris:
      case Surface::pupil:
        disc_box(p.centre, e.optical_axis, p.radius, p.lower, p.upper);
        break;
      case Surface::sclera:
      case Surface::led:
        p.lower = p.centre - Vec3::Constant(p.radius);
        p.upper = p.centre + Vec3::Constant(p.radius);
        break;
      case Surface::skin:
      case Surface::hair:
        break;  // not user primitives
    }
  }

  // Default configuration: "threads=N" would cap the process-wide TBB concurrency, which the
  // renderer's own parallel loops share.
  impl_->device = rtcNewDevice(nullptr);
  if (impl_->device == nullptr) throw std::runtime_error("Embree: cannot create a device");
  rtcSetDeviceErrorFunction(impl_->device, error_callback, &impl_->error);
  impl_->scene = rtcNewScene(impl_->device);
  // Watertight triangles: a ray through an edge shared by two triangles meets one of them
  // (Embree's robust mode; no slower in the benchmarks).
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);

  // The eyes' and LEDs' user primitives, in the scene and again in a scene of their own.
  auto attach_user_primitives = [&](RTCScene target) {
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geometry, static_cast<unsigned>(d.primitives.size()));
    rtcSetGeometryUserData(geometry, &impl_->data);
    rtcSetGeometryBoundsFunction(geometry, bounds_callback, nullptr);
    rtcSetGeometryIntersectFunction(geometry, intersect_callback);
    rtcSetGeometryOccludedFunction(geometry, occluded_callback);
    rtcCommitGeometry(geometry);
    const unsigned id = rtcAttachGeometry(target, geometry);
    rtcReleaseGeometry(geometry);
    return id;
  };
  impl_->eye_geometry_id = attach_user_primitives(impl_->scene);
  impl_->eye_scene = rtcNewScene(impl_->device);
  attach_user_primitives(impl_->eye_scene);
  rtcCommitScene(impl_->eye_scene);
  // Bounding balls: the eyeball sphere (sclera, iris and pupil lie on or inside it), a ball
  // around the corneal cap (centred on the limbus circle's centre, reaching the limbus and
  // the apex: sqrt(rho_l^2 + (z_apex - z_l)^2)), each LED's sphere and each mesh's ball
  // (around its vertices' centroid); 1e-6 mm of margin, and 1e-3 mm more for the meshes'
  // single-precision intersection.
  for (const model::Eye* eye : eyes) {
    const auto& g = eye->geometry();
    impl_->balls.push_back({eye->eyeball_centre_world(), g.eyeball_radius_mm + 1e-6});
    impl_->balls.push_back({eye->limbus_centre_world(),
                            std::hypot(g.limbus_radius_mm(), g.apex_z_mm() - g.limbus_plane_z_mm()) + 1e-6});
  }
  for (const auto& led : leds) impl_->balls.push_back({led.position_world(), led.parameters().radius_mm + 1e-6});
  impl_->specular_balls = impl_->balls;
  for (const auto& mesh : meshes) {
    if (mesh.positions.empty()) continue;
    Vec3 centroid = Vec3::Zero();
    for (const auto& p : mesh.positions) centroid += p / static_cast<double>(mesh.positions.size());
    double radius = 0.0;
    for (const auto& p : mesh.positions) radius = std::max(radius, (p - centroid).norm());
    impl_->balls.push_back({centroid, radius + 1e-3});
  }
  for (const auto& hair : face.hairs) {
    if (hair.points.empty()) continue;
    Vec3 centroid = Vec3::Zero();
    for (const auto& p : hair.points) centroid += p / static_cast<double>(hair.points.size());
    double radius = 0.0;
    for (std::size_t i = 0; i < hair.points.size(); ++i)
      radius = std::max(radius, (hair.points[i] - centroid).norm() + hair.radii_mm[i]);
    impl_->balls.push_back({centroid, radius + 1e-3});
  }
  // The face's meshes as Embree triangle geometry.
  impl_->meshes = meshes;
  d.has_meshes = !meshes.empty();
  for (const auto& mesh : impl_->meshes) {
    RTCGeometry tri = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        tri, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
      for (int a = 0; a < 3; ++a) vertices[3 * i + a] = static_cast<float>(mesh.positions[i][a]);
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        tri, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
      for (int a = 0; a < 3; ++a) indices[3 * i + a] = static_cast<unsigned>(mesh.triangles[i][a]);
    rtcCommitGeometry(tri);
    impl_->mesh_geometry_ids.push_back(rtcAttachGeometry(impl_->scene, tri));
    rtcReleaseGeometry(tri);
  }
  // The hairs as one geometry of round linear curves: control points (x, y, z, r), one index
  // per segment (its first point), and flags telling each segment its neighbours, so that
  // Embree joins a hair's segments and caps only its ends.
  d.has_meshes = d.has_meshes || !face.hairs.empty();
  std::size_t hair_points = 0, hair_segments = 0;
  for (const auto& hair : face.hairs)
    if (hair.points.size() >= 2) {
      hair_points += hair.points.size();
      hair_segments += hair.points.size() - 1;
    }
  if (hair_segments > 0) {
    RTCGeometry curves = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        curves, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), hair_points));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        curves, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(unsigned), hair_segments));
    auto* flags = static_cast<unsigned char*>(rtcSetNewGeometryBuffer(
        curves, RTC_BUFFER_TYPE_FLAGS, 0, RTC_FORMAT_UCHAR, sizeof(unsigned char), hair_segments));
    std::size_t v = 0, seg = 0;
    for (const auto& hair : face.hairs) {
      if (hair.points.size() < 2) continue;
      for (std::size_t i = 0; i < hair.points.size(); ++i) {
        for (int a = 0; a < 3; ++a) vertices[4 * (v + i) + a] = static_cast<float>(hair.points[i][a]);
        vertices[4 * (v + i) + 3] = static_cast<float>(hair.radii_mm[i]);
        if (i + 1 < hair.points.size()) {
          indices[seg] = static_cast<unsigned>(v + i);
          unsigned char f = 0;
          if (i > 0) f |= RTC_CURVE_FLAG_NEIGHBOR_LEFT;
          if (i + 2 < hair.points.size()) f |= RTC_CURVE_FLAG_NEIGHBOR_RIGHT;
          flags[seg] = f;
          ++seg;
        }
      }
      v += hair.points.size();
    }
    rtcCommitGeometry(curves);
    impl_->hair_geometry_id = rtcAttachGeometry(impl_->scene, curves);
    rtcReleaseGeometry(curves);
  }
  rtcCommitScene(impl_->scene);
  if (!impl_->error.empty()) throw std::runtime_error(impl_->error);
}

RayTracer::~RayTracer() {
  if (impl_->eye_scene) rtcReleaseScene(impl_->eye_scene);
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

namespace {

/// A query's double-precision context and Embree's single-precision ray (tfar left to the
/// caller: the two queries round it differently).
QueryContext make_context(const Vec3& origin, const Vec3& dir, double t_min, double t_max) {
  QueryContext ctx;
  rtcInitIntersectContext(&ctx.base);
  ctx.origin = origin;
  ctx.dir = dir;
  ctx.t_min = t_min;
  ctx.t_best = t_max;
  return ctx;
}

void fill_ray(RTCRay& ray, const Vec3& origin, const Vec3& dir, double t_min, bool has_meshes) {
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
  ray.time = 0.0f;
}

}  // namespace

bool RayTracer::occluded(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max);
  RTCRay ray;
  fill_ray(ray, origin, dir, t_min, impl_->data.has_meshes);
  ray.tfar = std::nextafter(static_cast<float>(std::min(t_max, 3.0e38)), std::numeric_limits<float>::infinity());
  rtcOccluded1(impl_->scene, &ctx.base, &ray);
  // A user primitive recorded a hit, or Embree's triangles found one (tfar = -inf).
  return ctx.best_primitive >= 0 || ray.tfar == -std::numeric_limits<float>::infinity();
}

std::optional<SurfaceHit> RayTracer::intersect(const Vec3& origin, const Vec3& dir, double t_min,
                                               double t_max) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max);
  RTCRayHit rayhit;
  fill_ray(rayhit.ray, origin, dir, t_min, impl_->data.has_meshes);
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
    const int mesh_index = static_cast<int>(it - impl_->mesh_geometry_ids.begin());
    const model::TriangleMesh& mesh = impl_->meshes[mesh_index];
    const auto& tri = mesh.triangles[rayhit.hit.primID];
    const double u = rayhit.hit.u, v = rayhit.hit.v;
    SurfaceHit h;
    h.surface = Surface::skin;
    h.mesh_index = mesh_index;
    h.mesh_part = mesh.part(rayhit.hit.primID);
    h.t = rayhit.ray.tfar;
    h.point = origin + h.t * dir;
    Vec3 n = (1.0 - u - v) * mesh.normals[tri[0]] + u * mesh.normals[tri[1]] + v * mesh.normals[tri[2]];
    const Vec3 geometric = (mesh.positions[tri[1]] - mesh.positions[tri[0]])
                               .cross(mesh.positions[tri[2]] - mesh.positions[tri[0]]);
    // The interpolated normal, on the geometric normal's side (the mesh is outward-oriented).
    h.geometric_normal = geometric.normalized();
    if (n.dot(geometric) < 0.0) n = geometric;
    h.normal = n.normalized();
    return h;
  }
  if (ctx.best_primitive < 0) return std::nullopt;
  return complete_hit(impl_->data, ctx);
}

bool RayTracer::has_face() const { return impl_->data.has_meshes; }

std::optional<SurfaceHit> RayTracer::intersect_eyes_and_leds(const Vec3& origin, const Vec3& dir, double t_min,
                                                             double t_max) const {
  QueryContext ctx = make_context(origin, dir, t_min, t_max);
  RTCRayHit rayhit;
  // tnear 0 as in a scene without meshes: the callbacks apply t_min in double precision.
  fill_ray(rayhit.ray, origin, dir, t_min, false);
  rayhit.ray.tfar = static_cast<float>(std::min(t_max, 3.0e38));
  rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->eye_scene, &ctx.base, &rayhit);
  if (ctx.best_primitive < 0) return std::nullopt;
  return complete_hit(impl_->data, ctx);
}

}  // namespace eyeray::render
