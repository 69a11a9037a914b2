// Analytic ground truth (see ground_truth.hpp). Everything here is an exact solution of the
// eye model: refraction and reflection points from model/sphere_paths, visibility from
// ray-sphere tests against the eye's own two spheres, pixels from the camera model.
#include "eyeray/truth/ground_truth.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <limits>

#include "eyeray/model/sphere_paths.hpp"
#include "indexed_face.hpp"

namespace eyeray::truth {
namespace {

using detail::IndexedFace;

/// The cornea proper: the cap of the corneal sphere inside the limbus. A limbus point p
/// relative to the corneal centre has cos(angle from the optical axis) = (z_l - d) / r.
model::SphereCap cornea_cap(const model::Eye& eye) {
  const auto& g = eye.geometry();
  return {eye.optical_axis_world(),
          (g.limbus_plane_z_mm() - g.cornea_centre_offset_mm) / g.cornea_radius_mm};
}

void project_into(const model::Camera& camera, const Vec3& p_world, ContourPoint& cp) {
  const Vec3 p_cam = camera.to_camera(p_world);
  cp.in_front_of_camera = p_cam.z() > 0.0;
  cp.p_img = camera.project_camera_point(p_cam);  // none beyond the distortion's fold
  cp.in_image = cp.p_img && camera.in_image(*cp.p_img);
}

ProjectedPoint projected(const model::Camera& camera, const Vec3& p_world) {
  ProjectedPoint p;
  p.p_world = p_world;
  p.p_cam = camera.to_camera(p_world);
  p.p_img = camera.project_camera_point(p.p_cam);
  return p;
}

Axis axis(const model::Camera& camera, const Vec3& origin, const Vec3& direction) {
  Axis a{origin, direction, camera.direction_to_camera(direction), std::nullopt, std::nullopt};
  a.origin_img = camera.project_world_point(origin);
  // The vanishing point of the line: (dx / dz, dy / dz) through the lens model; the same for
  // d and -d. Only meaningful inside the lens's one-to-one domain.
  const Vec3& d = a.direction_cam;
  if (std::abs(d.z()) > 1e-12) a.vanishing_point_img = camera.project_camera_point(d / d.z());
  return a;
}

Contour refracted_circle(const model::Camera& camera, const model::Eye& eye, double radius_mm,
                         int count) {
  Contour c;
  c.points.reserve(static_cast<std::size_t>(count));
  std::vector<Vec2> valid;
  valid.reserve(static_cast<std::size_t>(count));
  const double z = eye.geometry().iris_plane_z_mm();
  for (int k = 0; k < count; ++k) {
    const double angle = 2.0 * core::pi * k / count;
    ContourPoint p = image_through_cornea(camera, eye, eye.circle_point_eye(radius_mm, z, angle));
    p.angle_deg = core::rad_to_deg(angle);
    if (p.valid) valid.push_back(*p.p_img);
    c.points.push_back(p);
  }
  c.valid_count = static_cast<int>(valid.size());
  c.ellipse = fit_ellipse(valid);
  return c;
}

}  // namespace

Contour refracted_pupil_contour(const model::Camera& camera, const model::Eye& eye, int count) {
  return refracted_circle(camera, eye, eye.geometry().pupil_radius_mm, count);
}

ContourPoint image_through_cornea(const model::Camera& camera, const model::Eye& eye,
                                  const Vec3& p_eye) {
  const auto& g = eye.geometry();
  ContourPoint cp;
  cp.p_world = eye.to_world(p_eye);
  cp.through_cornea = true;
  const Vec3 c = camera.position_world();
  const model::SpherePath path = model::solve_refraction(c, cp.p_world, eye.cornea_centre_world(),
                                           g.cornea_radius_mm, g.cornea_refractive_index,
                                           cornea_cap(eye));
  cp.surface_world = path.point;
  // Entering a denser medium there is no total internal reflection: a stationary path
  // always exists for n > 1; `path_found` is false only in degenerate geometry.
  cp.path_found = path.found;
  cp.front_facing = path.front_facing;
  cp.inside_limbus = eye.to_eye(path.point).z() > g.limbus_plane_z_mm();
  cp.unoccluded = !core::segment_enters_sphere(c, path.point, eye.eyeball_centre_world(),
                                               g.eyeball_radius_mm);
  project_into(camera, path.point, cp);
  cp.valid = cp.path_found && cp.front_facing && cp.inside_limbus && cp.unoccluded &&
             cp.in_front_of_camera && cp.p_img.has_value();
  return cp;
}

ContourPoint image_on_surface(const model::Camera& camera, const model::Eye& eye,
                              const Vec3& p_eye) {
  const auto& g = eye.geometry();
  const Vec3 c = camera.position_world();
  const Vec3 p_world = eye.to_world(p_eye);
  const Vec3 k = eye.cornea_centre_world();
  const bool blocked_by_eyeball =
      core::segment_enters_sphere(c, p_world, eye.eyeball_centre_world(), g.eyeball_radius_mm);
  if (blocked_by_eyeball || core::segment_enters_sphere(c, p_world, k, g.cornea_radius_mm)) {
    // The straight line of sight is blocked (by the eyeball) or crosses the transparent
    // corneal bulge. The point, on the corneal sphere's rim, may still be seen from inside
    // the anterior chamber, refracted once where a ray enters the cornea: solve that path
    // for a point a hair inside the sphere.
    const Vec3 inside_eye = eye.to_eye(k + (1.0 - 1e-12) * (p_world - k));
    ContourPoint cp = image_through_cornea(camera, eye, inside_eye);
    cp.p_world = p_world;
    cp.through_cornea = true;
    return cp;
  }
  ContourPoint cp;
  cp.p_world = p_world;
  cp.surface_world = p_world;
  cp.through_cornea = false;
  cp.path_found = true;
  cp.unoccluded =
      !core::segment_enters_sphere(c, p_world, eye.eyeball_centre_world(), g.eyeball_radius_mm);
  cp.front_facing = cp.unoccluded;
  cp.inside_limbus = true;  // on the limbus itself
  project_into(camera, p_world, cp);
  cp.valid = cp.unoccluded && cp.in_front_of_camera && cp.p_img.has_value();
  return cp;
}

Glint compute_glint(const model::Camera& camera, const model::Eye& eye, const model::Led& led,
                    int led_index) {
  const auto& g = eye.geometry();
  const Vec3 c = camera.position_world();
  const Vec3 l = led.position_world();
  const Vec3 k = eye.cornea_centre_world();
  const double r = g.cornea_radius_mm;
  Glint gl;
  gl.led_index = led_index;
  const model::SpherePath path = model::solve_reflection(c, l, k, r, cornea_cap(eye));
  gl.path_found = path.found;
  gl.front_facing = path.front_facing;
  gl.surface_world = path.point;
  gl.normal_world = path.normal;
  gl.inside_limbus = eye.to_eye(path.point).z() > g.limbus_plane_z_mm();
  const Vec3 eyeball = eye.eyeball_centre_world();
  gl.unoccluded = !core::segment_enters_sphere(c, path.point, eyeball, g.eyeball_radius_mm) &&
                  !core::segment_enters_sphere(l, path.point, eyeball, g.eyeball_radius_mm);
  const Vec3 to_glint = path.point - l;
  gl.off_axis_angle_deg = led.off_axis_angle_deg(to_glint);
  gl.relative_intensity = led.relative_intensity(to_glint);
  gl.within_viewing_cone = gl.off_axis_angle_deg <= 0.5 * led.parameters().viewing_angle_deg;
  gl.incidence_angle_deg = core::rad_to_deg(
      std::acos(std::clamp(path.normal.dot((c - path.point).normalized()), -1.0, 1.0)));
  const Vec3 p_cam = camera.to_camera(path.point);
  gl.in_front_of_camera = p_cam.z() > 0.0;
  gl.p_img = camera.project_camera_point(p_cam);  // none beyond the distortion's fold
  gl.in_image = gl.p_img && camera.in_image(*gl.p_img);
  gl.visible = gl.path_found && gl.front_facing && gl.inside_limbus && gl.unoccluded &&
               gl.in_front_of_camera && gl.p_img.has_value() && gl.relative_intensity > 0.0;
  if (!gl.path_found || !gl.front_facing || !gl.p_img) return gl;

  // The glint's extent: a camera ray through normalised image point m reflects off the
  // cornea and passes the LED centre at the offset o(m) (o = 0 at the glint centre m0). The
  // ray meets the LED sphere where |o| <= radius, so to first order in the radius the glint
  // is the ellipse |J_o (m - m0)| = radius; in pixels |J_o J_pix^-1 (p - p0)| = radius.
  const Vec2 m0(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
  const Vec3 reflected0 = (l - path.point).normalized();
  const Vec3 e1 = reflected0.unitOrthogonal();
  const Vec3 e2 = reflected0.cross(e1);
  auto offset = [&](const Vec2& m) -> std::optional<Eigen::Vector2d> {
    const Vec3 d = camera.direction_to_world(Vec3(m.x(), m.y(), 1.0)).normalized();
    const auto s = core::first_sphere_hit(c, d, k, r);
    if (!s) return std::nullopt;
    const Vec3 p = c + *s * d;
    const Vec3 n = (p - k) / r;
    const Vec3 dr = d - 2.0 * d.dot(n) * n;
    const Vec3 w = l - p;
    const Vec3 o = (p + w.dot(dr) * dr) - l;  // closest point of the reflected ray minus L
    return Eigen::Vector2d(o.dot(e1), o.dot(e2));
  };
  // Step ~1e-4 of the glint's angular extent scale (corneal radius over distance).
  const double h = 1e-4 * r / (path.point - c).norm();
  const auto ox_p = offset(m0 + Vec2(h, 0.0)), ox_m = offset(m0 - Vec2(h, 0.0));
  const auto oy_p = offset(m0 + Vec2(0.0, h)), oy_m = offset(m0 - Vec2(0.0, h));
  if (!ox_p || !ox_m || !oy_p || !oy_m) return gl;
  Eigen::Matrix2d j_offset;
  j_offset.col(0) = (*ox_p - *ox_m) / (2.0 * h);
  j_offset.col(1) = (*oy_p - *oy_m) / (2.0 * h);
  const Eigen::Matrix2d m = j_offset * camera.pixel_jacobian(m0).inverse();
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(m, Eigen::ComputeFullV);
  const Eigen::Vector2d sigma = svd.singularValues();  // descending
  if (!(sigma(1) > 0.0)) return gl;
  const double radius = led.parameters().radius_mm;
  Ellipse e;
  e.centre = *gl.p_img;
  e.semi_major = radius / sigma(1);
  e.semi_minor = radius / sigma(0);
  const Eigen::Vector2d major_dir = svd.matrixV().col(1);
  double angle = core::rad_to_deg(std::atan2(major_dir.y(), major_dir.x()));
  angle = std::fmod(angle + 360.0, 180.0);
  // A circular glint has no major axis: angle 0, as for fitted circles.
  e.angle_deg = (e.semi_major - e.semi_minor <= 1e-12 * e.semi_major) ? 0.0 : angle;
  gl.image_ellipse = e;
  return gl;
}

namespace {

void finish_reflection(const model::Camera& camera, const model::Led& led, SpuriousReflection& r) {
  const Vec3 c = camera.position_world();
  const Vec3 l = led.position_world();
  r.relative_intensity = led.relative_intensity(r.p_world - l);
  r.incidence_angle_deg =
      core::rad_to_deg(std::acos(std::clamp(r.normal_world.dot((c - r.p_world).normalized()), -1.0, 1.0)));
  const Vec3 p_cam = camera.to_camera(r.p_world);
  r.in_front_of_camera = p_cam.z() > 0.0;
  r.p_img = camera.project_camera_point(p_cam);
  r.in_image = r.p_img && camera.in_image(*r.p_img);
}

void decide_visible(SpuriousReflection& r) {
  r.visible = r.path_found && r.on_surface && r.front_facing && r.unoccluded && r.unoccluded_by_face &&
              r.in_front_of_camera && r.p_img.has_value() && r.relative_intensity > 0.0;
}

/// Whether the open segment from a surface point p (nudged 1e-9 mm along its normal) to q
/// passes through the eyeball's or the cornea's ball.
bool through_eye(const model::Eye& eye, const Vec3& p, const Vec3& normal, const Vec3& q) {
  const auto& g = eye.geometry();
  const Vec3 a = p + 1e-9 * normal;
  return core::segment_enters_sphere(a, q, eye.eyeball_centre_world(), g.eyeball_radius_mm) ||
         core::segment_enters_sphere(a, q, eye.cornea_centre_world(), g.cornea_radius_mm);
}

}  // namespace

SpuriousReflection compute_scleral_reflection(const model::Camera& camera, const model::Eye& eye,
                                              const model::Led& led, int led_index) {
  const auto& g = eye.geometry();
  const Vec3 c = camera.position_world();
  const Vec3 l = led.position_world();
  SpuriousReflection r;
  r.led_index = led_index;
  r.surface = "sclera";
  const model::SpherePath path = model::solve_reflection(c, l, eye.eyeball_centre_world(), g.eyeball_radius_mm);
  r.path_found = path.found;
  r.front_facing = path.front_facing;
  r.p_world = path.point;
  r.normal_world = path.normal;
  // The sclera is the eyeball sphere outside the corneal sphere (under it lies the cornea).
  r.on_surface = (path.point - eye.cornea_centre_world()).norm() > g.cornea_radius_mm;
  r.unoccluded = !through_eye(eye, path.point, path.normal, c) && !through_eye(eye, path.point, path.normal, l);
  finish_reflection(camera, led, r);
  decide_visible(r);
  return r;
}

std::vector<SpuriousReflection> compute_meniscus_reflections(const model::Camera& camera, const model::Eye& eye,
                                                             const model::Eyelids& lids, model::Lid lid,
                                                             const model::Led& led, int led_index) {
  std::vector<SpuriousReflection> out;
  if (!lids.has_meniscus(lid)) return out;
  const Vec3 c = camera.position_world();
  const Vec3 l = led.position_world();
  const auto range = lids.meniscus_phi_range(lid);
  auto half = [&](const Vec3& p) { return Vec3(((c - p).normalized() + (l - p).normalized()).normalized()); };
  // The starts: the grid's local maxima of the cosine between the normal and the half vector
  // (the strip curves both ways, so one LED can have several reflection points on it).
  constexpr int grid_phi = 96, grid_v = 16;
  std::vector<double> cosine(static_cast<std::size_t>(grid_phi * grid_v));
  auto phi_at = [&](int i) { return range[0] + (range[1] - range[0]) * (i + 0.5) / grid_phi; };
  auto v_at = [&](int j) { return (j + 0.5) / grid_v; };
  for (int i = 0; i < grid_phi; ++i)
    for (int j = 0; j < grid_v; ++j) {
      const auto m = lids.meniscus_surface(lid, phi_at(i), v_at(j));
      cosine[static_cast<std::size_t>(i * grid_v + j)] = m.normal.dot(half(m.point));
    }
  // Newton on F(phi, v) = (H . S_phi / |S_phi|, H . S_v / |S_v|), H the unit half vector:
  // zero exactly where the normal bisects the directions to camera and LED. Jacobian by
  // central differences of F.
  auto residual = [&](double ph, double vv) {
    const auto m = lids.meniscus_surface(lid, ph, vv);
    const Vec3 h = half(m.point);
    return Eigen::Vector2d(h.dot(m.d_phi.normalized()), h.dot(m.d_v.normalized()));
  };
  for (int i = 0; i < grid_phi; ++i)
    for (int j = 0; j < grid_v; ++j) {
      const double here = cosine[static_cast<std::size_t>(i * grid_v + j)];
      bool peak = here > 0.9;
      for (int di = -1; di <= 1 && peak; ++di)
        for (int dj = -1; dj <= 1 && peak; ++dj) {
          const int ii = i + di, jj = j + dj;
          if ((di == 0 && dj == 0) || ii < 0 || jj < 0 || ii >= grid_phi || jj >= grid_v) continue;
          peak = here >= cosine[static_cast<std::size_t>(ii * grid_v + jj)];
        }
      if (!peak) continue;
      double phi = phi_at(i), v = v_at(j);
      bool converged = false;
      for (int it = 0; it < 40; ++it) {
        const Eigen::Vector2d f = residual(phi, v);
        if (f.norm() < 1e-12) {
          converged = true;
          break;
        }
        constexpr double dp = 1e-6, dv = 1e-5;
        Eigen::Matrix2d jac;
        jac.col(0) = (residual(phi + dp, v) - residual(phi - dp, v)) / (2.0 * dp);
        jac.col(1) = (residual(phi, v + dv) - residual(phi, v - dv)) / (2.0 * dv);
        if (!(std::abs(jac.determinant()) > 0.0)) break;
        const Eigen::Vector2d step = jac.fullPivLu().solve(-f);
        // Damped: at most 0.05 rad of azimuth and 0.25 of the arc per step.
        const double scale = std::min({1.0, 0.05 / std::max(1e-300, std::abs(step(0))),
                                       0.25 / std::max(1e-300, std::abs(step(1)))});
        phi += scale * step(0);
        v += scale * step(1);
      }
      if (!converged && residual(phi, v).norm() < 1e-10) converged = true;  // stalled at rounding (~1e-11 rad)
      if (!converged) continue;
      const auto m = lids.meniscus_surface(lid, phi, v);
      bool known = false;
      for (const auto& r : out) known = known || (r.p_world - m.point).norm() < 1e-6;
      if (known) continue;
      SpuriousReflection r;
      r.led_index = led_index;
      r.surface = lid == model::Lid::upper ? "tear_meniscus_upper" : "tear_meniscus_lower";
      r.path_found = true;
      r.p_world = m.point;
      r.normal_world = m.normal;
      r.phi_rad = phi;
      r.arc_v = v;
      r.on_surface = phi >= std::min(range[0], range[1]) && phi <= std::max(range[0], range[1]) && v >= 0.0 && v <= 1.0;
      if (!r.on_surface) continue;  // beyond the strip: the circle's or the azimuths' continuation
      r.front_facing = m.normal.dot(c - m.point) > 0.0 && m.normal.dot(l - m.point) > 0.0;
      r.unoccluded = !through_eye(eye, m.point, m.normal, c) && !through_eye(eye, m.point, m.normal, l);
      finish_reflection(camera, led, r);
      decide_visible(r);
      out.push_back(r);
    }
  // In a fixed order: by azimuth.
  std::sort(out.begin(), out.end(), [](const SpuriousReflection& a, const SpuriousReflection& b) { return a.phi_rad < b.phi_rad; });
  return out;
}

bool segment_hits_meshes(const Vec3& a, const Vec3& b, const std::vector<model::TriangleMesh>& meshes) {
  const Vec3 d = b - a;
  const double len = d.norm();
  if (!(len > 0.0)) return false;
  const Vec3 dir = d / len;
  for (const auto& mesh : meshes)
    for (const auto& tri : mesh.triangles) {
      const auto t = core::line_triangle_hit(a, dir, mesh.positions[tri[0]], mesh.positions[tri[1]],
                                             mesh.positions[tri[2]]);
      if (t && *t > 1e-9 * len && *t < len * (1.0 - 1e-9)) return true;
    }
  return false;
}

bool segment_hits_face(const Vec3& a, const Vec3& b, const model::Face& face) {
  if (segment_hits_meshes(a, b, face.meshes)) return true;
  for (const auto& hair : face.hairs)
    if (model::segment_hits_hair(a, b, hair)) return true;
  return false;
}

namespace {

/// Whether the pinhole ray through pixel p_img meets the face's meshes before the eye (the
/// union of the eyeball's and the cornea's balls, whose surface is sclera and cornea); false
/// when it meets neither or the pixel has no ray. Hairs are not part of the lid's edge.
std::optional<bool> meshes_first(const model::Camera& camera, const model::Eye& eye, const model::MeshIndex& index,
                                 const Vec2& p_img, Vec3* hit_world = nullptr) {
  const auto m = camera.pixel_to_normalized(p_img);
  if (!m) return std::nullopt;
  const Vec3 o = camera.position_world();
  const Vec3 d = camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
  const auto& g = eye.geometry();
  double t_eye = std::numeric_limits<double>::infinity();
  if (const auto t = core::first_sphere_hit(o, d, eye.eyeball_centre_world(), g.eyeball_radius_mm)) t_eye = *t;
  if (const auto t = core::first_sphere_hit(o, d, eye.cornea_centre_world(), g.cornea_radius_mm)) t_eye = std::min(t_eye, *t);
  const double t_mesh = index.first_hit(o, d, 0.0, 1e30);
  if (hit_world) *hit_world = o + t_mesh * d;
  return t_mesh < t_eye && t_mesh < 1e30;
}

}  // namespace

EyelidTruth compute_eyelid_truth(const model::Camera& camera, const model::Eye& eye,
                                 const model::Eyelids& lids, const model::Face& face, int n,
                                 const std::vector<const model::Eye*>& other_eyes) {
  EyelidTruth out;
  const auto& p = lids.parameters();
  out.upper_openness = p.upper_openness;
  out.lower_openness = p.lower_openness;
  const double phi_n = lids.nasal_canthus_azimuth(), phi_t = lids.temporal_canthus_azimuth();
  const double phi_mid = 0.5 * (phi_n + phi_t);
  out.fissure_height_mm = (lids.margin_point_world(model::Lid::upper, phi_mid) -
                           lids.margin_point_world(model::Lid::lower, phi_mid)).norm();
  out.nasal_canthus = projected(camera, lids.margin_point_world(model::Lid::upper, phi_n));
  out.temporal_canthus = projected(camera, lids.margin_point_world(model::Lid::upper, phi_t));
  // The lid-or-eye decision with the lids alone (the face's first two meshes); the rest of
  // the face (skin, caruncle) can only hide a margin point.
  const std::size_t lid_count = std::min<std::size_t>(2, face.meshes.size());
  const model::MeshIndex index(std::vector<model::TriangleMesh>(face.meshes.begin(), face.meshes.begin() + lid_count));
  // The tear menisci are fluid that the renderer passes straight through (a thin dielectric):
  // they do not hide the lid's edge, but a point seen through one is flagged.
  model::Face rest, menisci;
  for (std::size_t i = lid_count; i < face.meshes.size(); ++i) {
    const auto& mesh = face.meshes[i];
    const bool meniscus = !mesh.parts.empty() && mesh.parts.front() == model::MeshPart::tear_meniscus;
    (meniscus ? menisci : rest).meshes.push_back(mesh);
  }
  const IndexedFace others(rest, other_eyes), fluid(menisci);
  const Vec3 c = eye.eyeball_centre_world();
  for (const model::Lid lid : {model::Lid::upper, model::Lid::lower}) {
    auto& margin = lid == model::Lid::upper ? out.upper_margin : out.lower_margin;
    const double away = lid == model::Lid::upper ? 1.0 : -1.0;
    for (int k = 0; k < n; ++k) {
      MarginPoint mp;
      // Interior points only: at the canthi the margins meet.
      mp.s = -1.0 + 2.0 * (k + 0.5) / n;
      const double phi = phi_n + 0.5 * (mp.s + 1.0) * (phi_t - phi_n);
      const double theta_u = lids.margin_elevation(model::Lid::upper, phi);
      const double theta_l = lids.margin_elevation(model::Lid::lower, phi);
      const double theta_m = lid == model::Lid::upper ? theta_u : theta_l;
      // On the lid: its outer skin 1.5 mm beyond the margin; in the fissure: the eye's
      // surface midway between the margins.
      const double rho = lids.eye_extent_mm(lids.direction_world(phi, theta_m)) + p.gap_mm + p.thickness_mm;
      const Vec3 d_lid = lids.direction_world(phi, theta_m + away * 1.5 / rho);
      const Vec3 on_lid = c + (lids.eye_extent_mm(d_lid) + p.gap_mm + p.thickness_mm) * d_lid;
      const Vec3 d_eye = lids.direction_world(phi, 0.5 * (theta_u + theta_l));
      const Vec3 on_eye = c + lids.eye_extent_mm(d_eye) * d_eye;
      const auto a = camera.project_world_point(on_lid), b = camera.project_world_point(on_eye);
      if (theta_u - theta_l > 1e-9 && a && b) {
        const auto state_a = meshes_first(camera, eye, index, *a), state_b = meshes_first(camera, eye, index, *b);
        if (state_a && state_b && *state_a && !*state_b) {
          double lo = 0.0, hi = 1.0;  // lo: on the lid; hi: not
          for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi);
            const auto st = meshes_first(camera, eye, index, *a + mid * (*b - *a));
            if (!st) break;
            (*st ? lo : hi) = mid;
          }
          mp.p_img = *a + 0.5 * (lo + hi) * (*b - *a);
          meshes_first(camera, eye, index, *a + lo * (*b - *a), &mp.p_world);
          // Hidden by the rest of the face: it meets the segment from the camera first.
          const Vec3 o = camera.position_world();
          const bool hidden = others.segment_hits(o, o + (1.0 - 1e-6) * (mp.p_world - o));
          mp.valid = hi - lo < 1e-9 && !hidden;
          mp.through_tear_meniscus = mp.valid && fluid.segment_hits(o, o + (1.0 - 1e-6) * (mp.p_world - o));
        }
      }
      margin.push_back(mp);
    }
  }
  return out;
}

GroundTruth compute_ground_truth(const model::Camera& camera, const model::Eye& eye,
                                 const std::vector<model::Led>& leds, const Options& options,
                                 const model::Face& face, const model::Eyelids* eyelids,
                                 const std::vector<const model::Eye*>& other_eyes) {
  const auto& g = eye.geometry();
  GroundTruth t;
  t.pupil = refracted_circle(camera, eye, g.pupil_radius_mm, options.pupil_contour_points);
  t.iris = refracted_circle(camera, eye, g.iris_radius_mm, options.iris_contour_points);

  std::vector<Vec2> valid;
  const int n_limbus = options.limbus_contour_points;
  for (int k = 0; k < n_limbus; ++k) {
    const double angle = 2.0 * core::pi * k / n_limbus;
    ContourPoint p = image_on_surface(
        camera, eye, eye.circle_point_eye(g.limbus_radius_mm(), g.limbus_plane_z_mm(), angle));
    p.angle_deg = core::rad_to_deg(angle);
    if (p.valid) valid.push_back(*p.p_img);
    t.limbus.points.push_back(p);
  }
  t.limbus.valid_count = static_cast<int>(valid.size());
  t.limbus.ellipse = fit_ellipse(valid);

  t.pupil_centre_refracted = image_through_cornea(camera, eye, eye.pupil_centre_eye());
  t.eyeball_centre = projected(camera, eye.eyeball_centre_world());
  t.cornea_centre = projected(camera, eye.cornea_centre_world());
  t.corneal_apex = projected(camera, eye.apex_world());
  t.pupil_centre = projected(camera, eye.pupil_centre_world());
  t.limbus_centre = projected(camera, eye.limbus_centre_world());
  t.optical_axis = axis(camera, eye.eyeball_centre_world(), eye.optical_axis_world());
  t.visual_axis = axis(camera, eye.cornea_centre_world(), eye.visual_axis_world());

  t.glints.reserve(leds.size());
  for (std::size_t i = 0; i < leds.size(); ++i)
    t.glints.push_back(compute_glint(camera, eye, leds[i], static_cast<int>(i)));

  for (std::size_t i = 0; i < leds.size(); ++i) {
    t.spurious_reflections.push_back(compute_scleral_reflection(camera, eye, leds[i], static_cast<int>(i)));
    if (eyelids)
      for (const model::Lid lid : {model::Lid::upper, model::Lid::lower})
        for (auto& r : compute_meniscus_reflections(camera, eye, *eyelids, lid, leds[i], static_cast<int>(i)))
          t.spurious_reflections.push_back(std::move(r));
  }

  // The occluders (the face and any other eye), indexed once for the points, the glints and
  // the visible pupil area.
  const IndexedFace indexed(face, other_eyes);
  if (!face.empty() || !other_eyes.empty()) {
    // Occlusion by the face (and any other eye): the light leaves the eye's surface towards
    // the camera.
    const Vec3 camera_position = camera.position_world();
    auto occlude = [&](ContourPoint& p) {
      if (!p.path_found && p.through_cornea) return;
      p.unoccluded_by_face = !indexed.segment_hits(p.surface_world, camera_position);
      p.valid = p.valid && p.unoccluded_by_face;
    };
    for (Contour* c : {&t.pupil, &t.iris, &t.limbus}) {
      std::vector<Vec2> visible;
      for (auto& p : c->points) {
        occlude(p);
        if (p.valid) visible.push_back(*p.p_img);
      }
      c->valid_count = static_cast<int>(visible.size());
      c->ellipse = fit_ellipse(visible);
    }
    occlude(t.pupil_centre_refracted);
    for (std::size_t i = 0; i < t.glints.size(); ++i) {
      auto& gl = t.glints[i];
      if (!gl.path_found) continue;
      gl.unoccluded_by_face = !indexed.segment_hits(gl.surface_world, camera_position) &&
                              !indexed.segment_hits(gl.surface_world, leds[i].position_world());
      gl.visible = gl.visible && gl.unoccluded_by_face;
    }
    // A meniscus's reflection is tested against the face but its own strip, whose mesh's
    // chords lie up to ~2 um on the air side of the exact concave surface (the strip's
    // self-occlusion, rays grazing its own concave surface, is not decided).
    std::vector<std::optional<IndexedFace>> without_strip(2);
    std::vector<model::Face> faces_without(2);
    for (auto& r : t.spurious_reflections) {
      if (!r.path_found) continue;
      const IndexedFace* occluders = &indexed;
      if (r.surface != "sclera" && eyelids) {
        const int k = r.surface == "tear_meniscus_upper" ? 0 : 1;
        const model::Lid lid = k == 0 ? model::Lid::upper : model::Lid::lower;
        if (!without_strip[k]) {
          // The strip's mesh: all of its triangles tear_meniscus, starting at the strip's
          // first free-surface point.
          const Vec3 first = eyelids->meniscus_surface(lid, eyelids->meniscus_phi_range(lid)[0], 0.0).point;
          for (const auto& mesh : face.meshes) {
            const bool own = !mesh.parts.empty() && mesh.parts.front() == model::MeshPart::tear_meniscus &&
                             !mesh.positions.empty() && (mesh.positions.front() - first).norm() < 1e-9;
            if (!own) faces_without[k].meshes.push_back(mesh);
          }
          faces_without[k].hairs = face.hairs;
          without_strip[k].emplace(faces_without[k], other_eyes);
        }
        occluders = &*without_strip[k];
      }
      r.unoccluded_by_face = !occluders->segment_hits(r.p_world, camera_position) &&
                             !occluders->segment_hits(r.p_world, leds[r.led_index].position_world());
      decide_visible(r);
    }
  }
  if (options.pupil_area_rings > 0) t.pupil_area = detail::pupil_area_with(camera, eye, indexed, options, &t.pupil);
  if (eyelids) t.eyelids = compute_eyelid_truth(camera, eye, *eyelids, face, options.eyelid_margin_points, other_eyes);
  return t;
}

}  // namespace eyeray::truth
