// Frontal eyeball textures: a grayscale image of the whole eye seen head-on, the pupil near the
// image's centre, the iris around it and the sclera around that (the layout of the textures
// of Swirski & Dodgson's public eye model, ETRA 2014). The pupil's centre in the image is
// given or detected (the dark pupil blob's centroid, refined by a circle through its edge). The image's frame: +x (columns, to the
// right) is the eye frame's +x and +y (rows, downwards) the eye frame's -y, which is what a
// camera in front of the eye with the eye's +y up sees (docs/coordinate-frames.md: eye +x is
// the subject's left, image right). The pupil's and the iris's radii in the image are given or
// detected from the image's radial profile; docs/rendering.md ("Frontal textures").
#pragma once

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "eyeray/core/math.hpp"

namespace eyeray::render {

/// A grayscale image of floats (row-major, top row first).
struct FloatImage {
  int width = 0, height = 0;
  std::vector<float> pixels;
  float at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
};

/// Bilinear value at continuous image coordinates (x, y) in pixels, pixel (i, j)'s centre at
/// (i + 0.5, j + 0.5); clamped to the border pixels outside.
double bilinear_clamped(const FloatImage& image, double x, double y);

/// The image's centre (W/2, H/2) in continuous pixel coordinates.
inline core::Vec2 image_centre_px(const FloatImage& image) { return {0.5 * image.width, 0.5 * image.height}; }

/// Where a point of the eye frame at radius `radius_px` from the pupil's centre `centre_px` in
/// the image and angle phi (radians, from eye +x towards eye +y) lies in a frontal image:
/// (c_x + r cos phi, c_y - r sin phi).
inline core::Vec2 frontal_image_point(const core::Vec2& centre_px, double radius_px, double phi) {
  return {centre_px.x() + radius_px * std::cos(phi), centre_px.y() - radius_px * std::sin(phi)};
}
/// The same about the image's centre.
inline core::Vec2 frontal_image_point(const FloatImage& image, double radius_px, double phi) {
  return frontal_image_point(image_centre_px(image), radius_px, phi);
}

/// The mean of the image over the circle of radius r about `centre_px`, for r = k step_px
/// (k = 0 .. count - 1), each from max(64, 2 pi r) equally spaced bilinear samples.
std::vector<double> radial_profile(const FloatImage& image, const core::Vec2& centre_px, double step_px, int count);
inline std::vector<double> radial_profile(const FloatImage& image, double step_px, int count) {
  return radial_profile(image, image_centre_px(image), step_px, count);
}

struct FrontalRadii {
  double pupil_radius_px = 0.0, iris_radius_px = 0.0;
};

/// Which radius detection could not find, and why.
struct DetectionFailure {
  bool pupil = true;  ///< the pupil's edge (else the iris's)
  std::string reason;
};

/// The pupil's centre in a frontal image (values in [0, 1]), detected: a threshold a quarter
/// of the way from the image's darkest value to its median; the largest 4-connected blob
/// below it that does not touch the image's border is the pupil, and its centroid the first
/// estimate; then, three times, along 90 rays from the estimate the pupil's edge is located
/// where the image first rises through the threshold, the points farther from their median
/// radius than three robust standard deviations (1.4826 x the median absolute deviation; at
/// least 0.5 px) are left out (a dark crypt or spoke joined to the pupil), and a
/// circle fitted to the rest (least squares, Kasa) gives the centre. Refused (the pupil flag
/// set) when the image has no dark blob: the median less than `min_pupil_rise` above the
/// darkest value, no blob clear of the border, or the edge found on fewer than half the rays.
std::variant<core::Vec2, DetectionFailure> detect_frontal_centre(const FloatImage& image);

/// The pupil's and iris's radii of a frontal image (values in [0, 1]) about the pupil's centre
/// `centre_px` (default: the image's centre), each the given one or detected from the radial
/// profile (0.25 px steps, smoothed by a Gaussian of 1 px): the
/// pupil's edge is the first rise from the centre (a local maximum of the slope) whose inner
/// side is dark (within a quarter of the profile's range above its minimum) and whose step
/// (the profile 2 px outside minus 2 px inside) is at least 0.3 of the profile's strongest
/// step up; the iris's edge (the limbus) is the strongest step, up or down, at least 5 px
/// beyond the pupil's. Each is located to a fraction of a pixel (parabola through the peak).
/// Refused when the pupil's step is below 0.05 or the limbus's below 0.02 of full scale (a
/// uniform image, no dark centre, nothing beyond the pupil).
/// The profile reaches the nearest image border from the centre.
std::variant<FrontalRadii, DetectionFailure> detect_frontal_radii(const FloatImage& image,
                                                                   std::optional<double> pupil_radius_px,
                                                                   std::optional<double> iris_radius_px,
                                                                   std::optional<core::Vec2> centre_px = std::nullopt);

/// The smallest rise of the pupil's edge and step of the limbus that detection accepts.
inline constexpr double min_pupil_rise = 0.05, min_limbus_step = 0.02;

}  // namespace eyeray::render
