// Frontal eyeball textures (see frontal_texture.hpp): bilinear lookup, the radial profile and
// the detection of the pupil's and the iris's edges in it.
#include "eyeray/render/frontal_texture.hpp"

#include <algorithm>
#include <cmath>

namespace eyeray::render {

double bilinear_clamped(const FloatImage& image, double x, double y) {
  const double u = std::clamp(x - 0.5, 0.0, image.width - 1.0), v = std::clamp(y - 0.5, 0.0, image.height - 1.0);
  const int i0 = std::min(static_cast<int>(u), image.width - 1), j0 = std::min(static_cast<int>(v), image.height - 1);
  const int i1 = std::min(i0 + 1, image.width - 1), j1 = std::min(j0 + 1, image.height - 1);
  const double tx = u - i0, ty = v - j0;
  const double a = image.at(i0, j0) + tx * (image.at(i1, j0) - image.at(i0, j0));
  const double b = image.at(i0, j1) + tx * (image.at(i1, j1) - image.at(i0, j1));
  return a + ty * (b - a);
}

std::vector<double> radial_profile(const FloatImage& image, double step_px, int count) {
  std::vector<double> profile(static_cast<std::size_t>(std::max(count, 0)));
  for (int k = 0; k < count; ++k) {
    const double r = k * step_px;
    const int n = std::max(64, static_cast<int>(std::ceil(2.0 * core::pi * r)));
    double sum = 0.0;
    for (int a = 0; a < n; ++a) {
      const core::Vec2 p = frontal_image_point(image, r, 2.0 * core::pi * (a + 0.5) / n);
      sum += bilinear_clamped(image, p.x(), p.y());
    }
    profile[static_cast<std::size_t>(k)] = sum / n;
  }
  return profile;
}

namespace {

constexpr double step_px = 0.25;
constexpr double sigma_px = 1.0;      // the profile's Gaussian smoothing
constexpr double half_window_px = 2.0;  // an edge's step: the smoothed profile 2 px either side
constexpr double exclusion_px = 5.0;  // the limbus lies at least this far beyond the pupil's edge

/// The local maxima of f over (lo, hi) (f(k) > f(k - 1), f(k) >= f(k + 1)), in order.
template <class F>
std::vector<int> local_maxima(const F& f, int lo, int hi) {
  std::vector<int> out;
  for (int k = lo + 1; k < hi; ++k)
    if (f(k) > f(k - 1) && f(k) >= f(k + 1)) out.push_back(k);
  return out;
}

/// A local maximum refined to a fraction of a step by the parabola through it and its
/// neighbours.
template <class F>
double refined(const F& f, int k) {
  const double a = f(k - 1), b = f(k), c = f(k + 1);
  const double denominator = a - 2.0 * b + c;
  return k + (denominator < 0.0 ? std::clamp(0.5 * (a - c) / denominator, -0.5, 0.5) : 0.0);
}

}  // namespace

std::variant<FrontalRadii, DetectionFailure> detect_frontal_radii(const FloatImage& image,
                                                                   std::optional<double> pupil_radius_px,
                                                                   std::optional<double> iris_radius_px) {
  const double max_radius_px = 0.5 * std::min(image.width, image.height) - 0.5;
  const int count = static_cast<int>(std::floor(max_radius_px / step_px)) + 1;
  const std::vector<double> raw = radial_profile(image, step_px, count);
  // Gaussian smoothing (sigma 1 px), the profile clamped at its ends.
  const int half = static_cast<int>(std::ceil(3.0 * sigma_px / step_px));
  std::vector<double> smooth(raw.size());
  for (int k = 0; k < count; ++k) {
    double sum = 0.0, weight = 0.0;
    for (int d = -half; d <= half; ++d) {
      const double w = std::exp(-0.5 * std::pow(d * step_px / sigma_px, 2));
      sum += w * raw[static_cast<std::size_t>(std::clamp(k + d, 0, count - 1))];
      weight += w;
    }
    smooth[static_cast<std::size_t>(k)] = sum / weight;
  }
  auto at = [&](int k) { return smooth[static_cast<std::size_t>(std::clamp(k, 0, count - 1))]; };
  const int window = static_cast<int>(half_window_px / step_px);
  auto slope = [&](int k) { return at(k + 1) - at(k - 1); };
  auto step = [&](double r_px) {
    const int k = static_cast<int>(std::lround(r_px / step_px));
    return at(k + window) - at(k - window);
  };
  const auto [lowest, highest] = std::minmax_element(smooth.begin(), smooth.end());
  const double dark = *lowest + 0.25 * (*highest - *lowest);
  const int first = window, last = count - 1 - window;

  FrontalRadii radii;
  double rise_end_px = 0.0;  // where the pupil's rise ends (detected pupil)
  if (pupil_radius_px) {
    radii.pupil_radius_px = *pupil_radius_px;
  } else {
    // The first rise from a dark inside that is at least 0.3 of the profile's strongest rise:
    // a dark iris's limbus may rise more than its pupil's edge, but lies beyond it.
    const int end = iris_radius_px ? std::min(last, static_cast<int>((*iris_radius_px - exclusion_px) / step_px)) : last;
    double strongest = 0.0;
    for (int k = first; k <= end; ++k) strongest = std::max(strongest, step(k * step_px));
    std::optional<int> edge;
    for (const int k : local_maxima(slope, first, end + 1))
      if (at(k - window) <= dark && step(k * step_px) >= std::max(min_pupil_rise, 0.3 * strongest)) {
        edge = k;
        break;
      }
    if (!edge)
      return DetectionFailure{true, "no rise from a dark centre of at least " + std::to_string(min_pupil_rise) +
                                        " of full scale in the image's radial profile (its strongest rise: " +
                                        std::to_string(strongest) + ")"};
    // The whole rise it belongs to (a blurred or slightly decentred edge is a ramp with
    // several local maxima): its steepest point, and where it ends.
    int k = *edge;
    for (int i = *edge; i <= end && slope(i) > 0.1 * slope(*edge); ++i) {
      if (slope(i) > slope(k)) k = i;
      rise_end_px = i * step_px;
    }
    radii.pupil_radius_px = refined(slope, k) * step_px;
  }
  if (iris_radius_px) {
    radii.iris_radius_px = *iris_radius_px;
  } else {
    // The strongest step, up or down, clear of the pupil's edge (its window and smoothing).
    const int begin = std::max(
        first, static_cast<int>(std::ceil((std::max(radii.pupil_radius_px, rise_end_px) + exclusion_px) / step_px)));
    auto size = [&](int i) { return std::abs(slope(i)); };
    std::optional<int> edge;
    for (const int k : local_maxima(size, begin, last + 1))
      if (!edge || size(k) > size(*edge)) edge = k;
    const double found = edge ? std::abs(step(*edge * step_px)) : 0.0;
    if (!edge || found < min_limbus_step)
      return DetectionFailure{false, "no step of at least " + std::to_string(min_limbus_step) +
                                         " of full scale beyond the pupil's edge in the image's radial profile"};
    radii.iris_radius_px = refined(size, *edge) * step_px;
  }
  return radii;
}

}  // namespace eyeray::render
