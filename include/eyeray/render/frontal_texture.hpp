// Frontal eyeball textures: a grayscale image of the whole eye seen head-on, the pupil at the
// image's centre, the iris around it and the sclera around that (the layout of the textures
// of Swirski & Dodgson's public eye model, ETRA 2014). The image's frame: +x (columns, to the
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

/// Where a point of the eye frame at radius `radius_px` from the image centre and angle phi
/// (radians, from eye +x towards eye +y) lies in a frontal image: (W/2 + r cos phi,
/// H/2 - r sin phi).
inline core::Vec2 frontal_image_point(const FloatImage& image, double radius_px, double phi) {
  return {0.5 * image.width + radius_px * std::cos(phi), 0.5 * image.height - radius_px * std::sin(phi)};
}

/// The mean of the image over the circle of radius r about the image centre, for r = k step_px
/// (k = 0 .. count - 1), each from max(64, 2 pi r) equally spaced bilinear samples.
std::vector<double> radial_profile(const FloatImage& image, double step_px, int count);

struct FrontalRadii {
  double pupil_radius_px = 0.0, iris_radius_px = 0.0;
};

/// Which radius detection could not find, and why.
struct DetectionFailure {
  bool pupil = true;  ///< the pupil's edge (else the iris's)
  std::string reason;
};

/// The pupil's and iris's radii of a frontal image (values in [0, 1]), each the given one or
/// detected from the radial profile (0.25 px steps, smoothed by a Gaussian of 1 px): the
/// pupil's edge is the first rise from the centre (a local maximum of the slope) whose inner
/// side is dark (within a quarter of the profile's range above its minimum) and whose step
/// (the profile 2 px outside minus 2 px inside) is at least 0.3 of the profile's strongest
/// step up; the iris's edge (the limbus) is the strongest step, up or down, at least 5 px
/// beyond the pupil's. Each is located to a fraction of a pixel (parabola through the peak).
/// Refused when the pupil's step is below 0.05 or the limbus's below 0.02 of full scale (a
/// uniform image, no dark centre, nothing beyond the pupil).
std::variant<FrontalRadii, DetectionFailure> detect_frontal_radii(const FloatImage& image,
                                                                   std::optional<double> pupil_radius_px,
                                                                   std::optional<double> iris_radius_px);

/// The smallest rise of the pupil's edge and step of the limbus that detection accepts.
inline constexpr double min_pupil_rise = 0.05, min_limbus_step = 0.02;

}  // namespace eyeray::render
