// Camera rays for the renderer: the thin-lens (or pinhole) ray through a pixel position, the
// lens model's inverse over one pixel's square for its samples, and the conservative test
// that a pixel's whole bundle of rays misses a set of bounding balls.
#pragma once

#include <optional>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/render/bounding_ball.hpp"

namespace eyeray::render {

/// A camera ray through the pixel position p_img (pixels, distortion inverted) from the lens
/// point given by u_lens in [0, 1)^2 (ignored for a pinhole): world origin and unit
/// direction. Points at the focus distance are imaged exactly at p_img. nullopt where the
/// lens model has no inverse.
struct CameraRay {
  core::Vec3 origin, direction;
};
std::optional<CameraRay> camera_ray(const model::Camera& camera, const core::Vec2& p_img,
                                    const core::Vec2& u_lens, bool depth_of_field = true);
/// The same from the ideal normalised coordinates m of the pixel position.
CameraRay camera_ray_from_normalized(const model::Camera& camera, const core::Vec2& m,
                                     const core::Vec2& u_lens, bool depth_of_field = true);

/// The inverse of the lens model over one pixel's square, for the renderer's samples:
/// biquadratic interpolation of the exact inverse at the 3 x 3 points (x + {-1/2, 0, 1/2},
/// y + {-1/2, 0, 1/2}), checked per pixel to 1e-6 px between the nodes; the exact inverse
/// where that check fails or any node has none.
class PixelLensInverse {
 public:
  PixelLensInverse(const model::Camera& camera, int x, int y);
  std::optional<core::Vec2> operator()(const core::Vec2& p_img) const;
  /// Whether every node has an inverse (then centre() and radius() bound the pixel).
  bool valid() const { return valid_; }
  /// Whether the samples use the interpolation (it passed the 1e-6 px check; otherwise each
  /// sample is inverted exactly).
  bool interpolated() const { return interpolated_; }
  /// The ideal normalised coordinates of the pixel centre, and a radius that bounds the
  /// distance of every point of the pixel's square, mapped, from them (valid() only).
  const core::Vec2& centre() const { return nodes_[1][1]; }
  double radius() const;

 private:
  core::Vec2 interpolate(const core::Vec2& p_img) const;
  const model::Camera& camera_;
  int x_, y_;
  bool valid_ = false, interpolated_ = false;
  core::Vec2 nodes_[3][3];
};

/// True when no camera ray of the pixel, through any point of its square and any point of
/// the lens, can meet any of the balls: a conservative test on the bundle of rays. With the
/// thin lens every ray is (1 - z / z_f) L + z (m, 1) in the camera frame (L on the lens,
/// m in the pixel's image), so at depth z the bundle lies within w(z) = R_lens |1 - z / z_f|
/// + z radius of the central ray z (m_c, 1); a ball is missed when the central ray's line
/// passes farther from its centre than its radius plus the largest w over the depths the
/// ball spans.
bool pixel_bundle_misses(const model::Camera& camera, const PixelLensInverse& inverse, bool depth_of_field,
                         const std::vector<BoundingBall>& balls);

}  // namespace eyeray::render
