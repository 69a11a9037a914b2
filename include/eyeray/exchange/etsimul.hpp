// Export of a scene to Böhme et al.'s et_simul ("A software framework for simulating eye
// trackers", ETRA 2008): a MATLAB/Octave script that builds the same eye, camera and LEDs in
// et_simul's terms (SI metres; eye frame at the rotation centre looking along -z; camera
// looking along -z, image coordinates from the principal point with y up) and calls its
// camera_take_image with refraction on, next to eyeray's analytic glints and pupil centre in
// the same coordinates. The frames: docs/etsimul.md.
#pragma once

#include <Eigen/Core>
#include <string>

#include "eyeray/scene/scene.hpp"

namespace eyeray::exchange::etsimul {

using Mat4 = Eigen::Matrix4d;

/// et_simul's eye frame from eyeray's: a half turn about y (x -> -x, y -> y, z -> -z).
core::Mat3 eye_frame_flip();
/// et_simul's camera frame from eyeray's: a half turn about x (x -> x, y -> -y, z -> -z).
core::Mat3 camera_frame_flip();

/// e.trans: et_simul's eye-to-world transform (metres).
Mat4 eye_trans(const model::Eye& eye);
/// c.trans: et_simul's camera-to-world transform (metres).
Mat4 camera_trans(const model::Camera& camera);
/// A point of eyeray's eye frame (mm) as et_simul's homogeneous eye-frame point (metres).
Eigen::Vector4d eye_point(const core::Vec3& p_eye_mm);
/// eyeray's pixel (distortion-free camera) -> et_simul's image coordinates, and back:
/// x = u - cx, y = cy - v.
core::Vec2 image_from_pixel(const model::Camera& camera, const core::Vec2& p_img);
core::Vec2 pixel_from_image(const model::Camera& camera, const core::Vec2& p_etsimul);

/// How far apart fx and fy may be, relative to the larger, for et_simul's one focal length.
/// A square-pixel camera given by sensor size gets fx = f W / w and fy = f H / h, each off by
/// a few rounding errors (2.2e-16 relative each): 1920 x 1080 on 2.688 x 1.512 mm at f = 2.8 mm
/// gives fx and fy 1 ulp apart. 1e-12 passes such rounding with a margin of over 1000 and
/// nothing else: exporting the mean focal length (below), et_simul's image point is then off
/// eyeray's by at most 0.5e-12 times its distance from the principal point in pixels, 6e-9 px
/// in the largest image (16384 px wide, principal point centred), under the 1e-8 px to which
/// tests/test_etsimul.cpp holds the export's projection.
inline constexpr double focal_tolerance = 1e-12;
/// c.focal_length: the mean of fx and fy (fx itself when they are equal), which halves the
/// worst error of either against exporting fx.
double focal_length(const model::Intrinsics& in);

/// The script. Refused (core::ValidationError naming the field) where et_simul cannot hold
/// the camera: lens distortion (naming its first non-zero coefficient), non-square pixels
/// (fx and fy further apart than focal_tolerance). The face, if any, is not exported (et_simul
/// has none), and the script says so.
std::string script(const scene::Scene& scene, const std::string& scene_file);

}  // namespace eyeray::exchange::etsimul
