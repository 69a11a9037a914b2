// Camera rays, the lens model's inverse over a pixel and the pixel bundle test (see
// camera_rays.hpp).
#include "eyeray/render/camera_rays.hpp"

#include <algorithm>
#include <cmath>

#include "eyeray/render/optics.hpp"
#include "eyeray/render/sampling.hpp"

namespace eyeray::render {

using core::Vec2;
using core::Vec3;

PixelLensInverse::PixelLensInverse(const model::Camera& camera, int x, int y) : camera_(camera), x_(x), y_(y) {
  const auto centre = camera.pixel_to_normalized(Vec2(x, y));
  if (!centre) return;
  const core::Mat2 inverse_jacobian = camera.pixel_jacobian(*centre).inverse();
  if (!inverse_jacobian.allFinite()) return;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const Vec2 offset(0.5 * (i - 1), 0.5 * (j - 1));
      const auto m = camera.pixel_to_normalized(Vec2(x, y) + offset, *centre + inverse_jacobian * offset);
      if (!m) return;
      nodes_[j][i] = *m;
    }
  // The interpolation error peaks between the nodes: project the interpolant forward at the
  // four points (+-1/4, +-1/4) and use it only when all of them land within 1e-6 px of where
  // they should (strong distortion near the fold may not; tested over the whole square).
  valid_ = true;
  interpolated_ = true;
  for (const double du : {-0.25, 0.25})
    for (const double dv : {-0.25, 0.25}) {
      const Vec2 p(x + du, y + dv);
      if ((camera.normalized_to_pixel(interpolate(p)) - p).norm() > 1e-6) {
        interpolated_ = false;
        return;
      }
    }
}

Vec2 PixelLensInverse::interpolate(const Vec2& p_img) const {
  // Lagrange basis on the nodes -1/2, 0, 1/2.
  const double u = p_img.x() - x_, v = p_img.y() - y_;
  const double lu[3] = {2.0 * u * (u - 0.5), 1.0 - 4.0 * u * u, 2.0 * u * (u + 0.5)};
  const double lv[3] = {2.0 * v * (v - 0.5), 1.0 - 4.0 * v * v, 2.0 * v * (v + 0.5)};
  Vec2 m = Vec2::Zero();
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) m += (lu[i] * lv[j]) * nodes_[j][i];
  return m;
}

double PixelLensInverse::radius() const {
  // The nodes bound the mapped square up to the curvature of the map between them (~1e-7 of
  // a pixel); 1 % and 1e-12 of margin cover it many times over.
  double r = 0.0;
  for (const auto& row : nodes_)
    for (const auto& m : row) r = std::max(r, (m - nodes_[1][1]).norm());
  return 1.01 * r + 1e-12;
}

bool pixel_bundle_misses(const model::Camera& camera, const PixelLensInverse& inverse, bool depth_of_field,
                         const std::vector<BoundingBall>& balls) {
  if (!inverse.valid()) return false;
  const auto& p = camera.parameters();
  const bool thin_lens = depth_of_field && p.f_number > 0.0 && p.focal_length_mm > 0.0;
  const double lens_radius = thin_lens ? p.focal_length_mm / (2.0 * p.f_number) : 0.0;
  const double z_focus = thin_lens ? p.focus_distance_mm : 1.0;
  const Vec2 m = inverse.centre();
  const double spread = inverse.radius();
  auto width = [&](double z) { return lens_radius * std::abs(1.0 - z / z_focus) + z * spread; };
  for (const auto& ball : balls) {
    const Vec3 c = camera.to_camera(ball.centre);
    // Rays run from the lens plane z = 0 forwards.
    const double z0 = std::max(0.0, c.z() - ball.radius), z1 = c.z() + ball.radius;
    if (z1 <= 0.0) continue;
    // A bundle point P at depth z is within w(z) of the central ray's point P0(z); inside the
    // ball |P - c| <= radius, so |P0(z) - c| <= radius + w(z), which cannot be when the
    // central ray's line passes farther than radius + max w from c.
    const Vec3 u = Vec3(m.x(), m.y(), 1.0).normalized();
    const double distance = (c - c.dot(u) * u).norm();
    const double w = std::max(width(z0), width(z1));  // w is convex in z
    // 1e-9 mm of margin for rounding.
    if (!(distance > ball.radius + w + 1e-9)) return false;
  }
  return true;
}

std::optional<Vec2> PixelLensInverse::operator()(const Vec2& p_img) const {
  if (!interpolated_) return camera_.pixel_to_normalized(p_img);
  return interpolate(p_img);
}

std::optional<CameraRay> camera_ray(const model::Camera& camera, const Vec2& p_img,
                                    const Vec2& u_lens, bool depth_of_field) {
  const auto m = camera.pixel_to_normalized(p_img);
  if (!m) return std::nullopt;
  return camera_ray_from_normalized(camera, *m, u_lens, depth_of_field);
}

CameraRay camera_ray_from_normalized(const model::Camera& camera, const Vec2& m, const Vec2& u_lens,
                                     bool depth_of_field) {
  const Vec3 d_cam(m.x(), m.y(), 1.0);
  const auto& p = camera.parameters();
  if (!depth_of_field || p.f_number <= 0.0 || p.focal_length_mm <= 0.0)
    return CameraRay{camera.position_world(), unit(camera.direction_to_world(d_cam))};
  // Thin lens: aperture radius f / (2 N); the ray through the lens point aims at the point
  // the pinhole ray meets on the plane of focus, which is therefore imaged sharply at p_img.
  const double lens_radius = p.focal_length_mm / (2.0 * p.f_number);
  const Vec2 disc = sample_concentric_disc(u_lens) * lens_radius;
  const Vec3 on_lens(disc.x(), disc.y(), 0.0);
  const Vec3 in_focus = d_cam * p.focus_distance_mm;
  return CameraRay{camera.position_world() + camera.direction_to_world(on_lens),
                   unit(camera.direction_to_world(in_focus - on_lens))};
}

}  // namespace eyeray::render
