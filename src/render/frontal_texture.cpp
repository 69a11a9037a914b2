// Frontal eyeball textures (see frontal_texture.hpp): bilinear lookup, the radial profile, the
// detection of the pupil's centre (dark blob, then a circle fitted to its edge: Kasa, "A
// circle fitting procedure and its error analysis", IEEE Trans. Instrum. Meas. 25, 1976) and
// of the pupil's and the iris's edges in the profile.
#include "eyeray/render/frontal_texture.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include <Eigen/Dense>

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

std::vector<double> radial_profile(const FloatImage& image, const core::Vec2& centre_px, double step_px, int count) {
  std::vector<double> profile(static_cast<std::size_t>(std::max(count, 0)));
  for (int k = 0; k < count; ++k) {
    const double r = k * step_px;
    const int n = std::max(64, static_cast<int>(std::ceil(2.0 * core::pi * r)));
    double sum = 0.0;
    for (int a = 0; a < n; ++a) {
      const core::Vec2 p = frontal_image_point(centre_px, r, 2.0 * core::pi * (a + 0.5) / n);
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

std::variant<core::Vec2, DetectionFailure> detect_frontal_centre(const FloatImage& image) {
  const int w = image.width, h = image.height;
  if (w < 8 || h < 8 || image.pixels.size() != static_cast<std::size_t>(w) * h)
    return DetectionFailure{true, "the image is too small to hold a pupil"};
  std::vector<float> sorted = image.pixels;
  const auto middle = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
  std::nth_element(sorted.begin(), middle, sorted.end());
  const double median = *middle;
  const double darkest = *std::min_element(image.pixels.begin(), image.pixels.end());
  if (median - darkest < min_pupil_rise)
    return DetectionFailure{true, "no dark pupil: the image's median is less than " + std::to_string(min_pupil_rise) +
                                      " of full scale above its darkest value"};
  // A quarter of the way from the darkest value to the median: below a dark iris's crypts and
  // fibres, above an antialiased pupil's inside.
  const double threshold = darkest + 0.25 * (median - darkest);
  // The largest 4-connected blob below the threshold that does not touch the border.
  std::vector<int> component(image.pixels.size(), -1);
  std::size_t best_size = 0;
  double best_x = 0.0, best_y = 0.0;
  std::deque<int> queue;
  int label = 0;
  for (int start = 0; start < w * h; ++start) {
    if (component[static_cast<std::size_t>(start)] >= 0 || image.pixels[static_cast<std::size_t>(start)] >= threshold)
      continue;
    std::size_t size = 0;
    double sx = 0.0, sy = 0.0;
    bool border = false;
    component[static_cast<std::size_t>(start)] = label;
    queue.assign(1, start);
    while (!queue.empty()) {
      const int k = queue.front();
      queue.pop_front();
      const int x = k % w, y = k / w;
      ++size;
      sx += x + 0.5;
      sy += y + 0.5;
      border = border || x == 0 || y == 0 || x == w - 1 || y == h - 1;
      for (const auto [dx, dy] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const std::size_t n = static_cast<std::size_t>(ny) * w + nx;
        if (component[n] >= 0 || image.pixels[n] >= threshold) continue;
        component[n] = label;
        queue.push_back(static_cast<int>(n));
      }
    }
    ++label;
    if (!border && size > best_size) {
      best_size = size;
      best_x = sx / size;
      best_y = sy / size;
    }
  }
  if (best_size < 4)
    return DetectionFailure{true, "no dark blob (below a quarter of the way from the darkest value to the median) "
                                  "clear of the image's border"};
  core::Vec2 centre(best_x, best_y);
  double reach_px = 2.0 * std::sqrt(best_size / core::pi) + 2.0;
  // Refinement: along rays from the estimate, the first rise through the threshold (the
  // pupil's edge: any level gives a circle concentric with a round edge); the points far from
  // their median radius (a dark crypt or spoke joined to the pupil) left out; a circle
  // fitted through the rest gives the centre.
  constexpr int rays = 90;
  for (int iteration = 0; iteration < 3; ++iteration) {
    std::vector<core::Vec2> points;
    std::vector<double> radii;
    for (int a = 0; a < rays; ++a) {
      const double phi = 2.0 * core::pi * a / rays;
      double previous_r = 0.0;
      core::Vec2 p = frontal_image_point(centre, 0.0, phi);
      double previous = bilinear_clamped(image, p.x(), p.y());
      for (double r = 0.25; r <= reach_px; r += 0.25) {
        p = frontal_image_point(centre, r, phi);
        const double v = bilinear_clamped(image, p.x(), p.y());
        if (previous < threshold && v >= threshold) {
          const double crossing = previous_r + 0.25 * (threshold - previous) / (v - previous);
          points.push_back(frontal_image_point(centre, crossing, phi));
          radii.push_back(crossing);
          break;
        }
        previous = v;
        previous_r = r;
      }
    }
    if (static_cast<int>(points.size()) < rays / 2)
      return DetectionFailure{true, "the dark blob's edge was found on only " + std::to_string(points.size()) + " of " +
                                        std::to_string(rays) + " rays"};
    auto median_of = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const double median_radius = median_of(radii);
    std::vector<double> deviations;
    for (const double r : radii) deviations.push_back(std::abs(r - median_radius));
    // 3 robust standard deviations (1.4826 MAD), at least 0.5 px.
    const double tolerance = std::max(0.5, 3.0 * 1.4826 * median_of(deviations));
    Eigen::MatrixXd a_matrix(points.size(), 3);
    Eigen::VectorXd b_vector(points.size());
    int used = 0;
    for (std::size_t k = 0; k < points.size(); ++k) {
      if (std::abs(radii[k] - median_radius) > tolerance) continue;
      const core::Vec2& q = points[k];
      a_matrix.row(used) << q.x(), q.y(), 1.0;
      b_vector(used) = -(q.x() * q.x() + q.y() * q.y());
      ++used;
    }
    if (used < rays / 2)
      return DetectionFailure{true, "the dark blob's edge is round on only " + std::to_string(used) + " of " +
                                        std::to_string(rays) + " rays"};
    // x^2 + y^2 + D x + E y + F = 0: centre (-D / 2, -E / 2).
    const Eigen::Vector3d c = a_matrix.topRows(used).colPivHouseholderQr().solve(b_vector.head(used));
    centre = core::Vec2(-0.5 * c(0), -0.5 * c(1));
    reach_px = std::max(reach_px, 2.0 * median_radius + 2.0);
    if (!(centre.x() > 0.0 && centre.y() > 0.0 && centre.x() < w && centre.y() < h))
      return DetectionFailure{true, "the circle through the dark blob's edge is centred outside the image"};
  }
  return centre;
}

std::variant<FrontalRadii, DetectionFailure> detect_frontal_radii(const FloatImage& image,
                                                                   std::optional<double> pupil_radius_px,
                                                                   std::optional<double> iris_radius_px,
                                                                   std::optional<core::Vec2> centre_px) {
  const core::Vec2 centre = centre_px.value_or(image_centre_px(image));
  const double max_radius_px =
      std::min({centre.x(), centre.y(), image.width - centre.x(), image.height - centre.y()}) - 0.5;
  if (!(max_radius_px > 4.0 * step_px))
    return DetectionFailure{true, "the pupil's centre lies at the image's border"};
  const int count = static_cast<int>(std::floor(max_radius_px / step_px)) + 1;
  const std::vector<double> raw = radial_profile(image, centre, step_px, count);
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
