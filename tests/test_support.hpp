// Helpers shared by the tests: scenes from JSON, the messages of refused scenes, sub-pixel
// points of a label's boundary from its rendered coverage, distances to a contour's polyline,
// the pixel region around a contour, and the comparison of two eyelid truths.
#pragma once

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "eyeray/core/errors.hpp"
#include "eyeray/model/camera.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::test_support {

namespace render = eyeray::render;

/// A fresh directory under the system temp directory, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = std::filesystem::temp_directory_path() /
            ("eyeray-test-" + std::to_string(stamp) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// A file's bytes ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Writes a file, creating its directory.
inline void write_text(const std::filesystem::path& p, const std::string& text) {
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out << text;
}

/// Every file under a directory: relative path -> bytes.
inline std::map<std::string, std::string> file_tree(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[std::filesystem::relative(e.path(), dir).string()] = read_text(e.path());
  return files;
}

/// A scene parsed from JSON and built.
inline scene::Scene make_scene(const std::string& json) {
  return scene::build_scene(scene::parse_scene(scene::Json::parse(json)));
}

/// The messages with which parsing (and, with `build`, building) refuses a scene; empty when
/// it is accepted.
inline std::vector<std::string> refusal_messages(const std::string& json, bool build = false) {
  try {
    const auto d = scene::parse_scene(scene::Json::parse(json));
    if (build) scene::build_scene(d);
  } catch (const core::ValidationError& e) {
    return e.messages();
  }
  return {};
}

/// Distance from q to the polyline through a contour's image points (closed), using only the
/// segments between valid points when `valid_only`.
inline double distance_to_contour(const truth::Contour& contour, const core::Vec2& q, bool valid_only) {
  double best = 1e300;
  const auto& cp = contour.points;
  for (std::size_t i = 0; i < cp.size(); ++i) {
    const auto& a = cp[i];
    const auto& b = cp[(i + 1) % cp.size()];
    if (!a.p_img || !b.p_img || (valid_only && (!a.valid || !b.valid))) continue;
    const core::Vec2 d = *b.p_img - *a.p_img, w = q - *a.p_img;
    const double f = std::clamp(w.dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (w - f * d).norm());
  }
  return best;
}

/// The pixel region around a contour's image points, `margin` pixels wider on each side.
inline render::PixelRegion contour_region(const truth::Contour& contour, int margin) {
  double x_min = 1e300, y_min = 1e300, x_max = -1e300, y_max = -1e300;
  for (const auto& p : contour.points) {
    if (!p.p_img) continue;
    x_min = std::min(x_min, p.p_img->x());
    y_min = std::min(y_min, p.p_img->y());
    x_max = std::max(x_max, p.p_img->x());
    y_max = std::max(y_max, p.p_img->y());
  }
  return {static_cast<int>(x_min) - margin, static_cast<int>(y_min) - margin,
          static_cast<int>(x_max - x_min) + 2 * margin + 1, static_cast<int>(y_max - y_min) + 2 * margin + 1};
}

/// Expects the same valid margin points, within `tolerance_px`, and the same canthi, within
/// `canthus_tolerance_px`; returns how many margin points were compared.
inline int expect_same_margins(const truth::EyelidTruth& a, const truth::EyelidTruth& b, double tolerance_px,
                               double canthus_tolerance_px) {
  int compared = 0;
  for (const bool upper : {true, false}) {
    const auto& ma = upper ? a.upper_margin : a.lower_margin;
    const auto& mb = upper ? b.upper_margin : b.lower_margin;
    EXPECT_EQ(ma.size(), mb.size());
    for (std::size_t k = 0; k < std::min(ma.size(), mb.size()); ++k) {
      EXPECT_EQ(ma[k].valid, mb[k].valid) << (upper ? "upper " : "lower ") << k;
      if (ma[k].valid && mb[k].valid) {
        EXPECT_LT((ma[k].p_img - mb[k].p_img).norm(), tolerance_px) << (upper ? "upper " : "lower ") << k;
        ++compared;
      }
    }
  }
  EXPECT_LT((*a.nasal_canthus.p_img - *b.nasal_canthus.p_img).norm(), canthus_tolerance_px);
  EXPECT_LT((*a.temporal_canthus.p_img - *b.temporal_canthus.p_img).norm(), canthus_tolerance_px);
  return compared;
}

// The boundary implied by the coverage: for a straight edge with unit normal n crossing a
// pixel, the covered fraction of the pixel's square is a known function of the signed
// distance from the pixel centre to the edge (the CDF of n . offset over the square: a
// trapezoid of half-widths (|nx| + |ny|) / 2 and (|nx| - |ny|) / 2). Inverting it for each
// partially covered pixel, with n from the coverage gradient, places the point where the
// box-filtered edge crosses coverage 0.5; exact for straight edges, biased by ~1/(12 R) px
// for a boundary of radius R px.
inline std::vector<cv::Point2f> iso_points(const render::CoverageImage& img, render::Label label) {
  std::vector<cv::Point2f> pts;
  const auto& r = img.region;
  for (int y = r.y0 + 1; y < r.y0 + r.height - 1; ++y) {
    for (int x = r.x0 + 1; x < r.x0 + r.width - 1; ++x) {
      const double c = img.at(label, x, y);
      if (!(c > 0.01 && c < 0.99)) continue;
      const double gx = 0.5 * (img.at(label, x + 1, y) - img.at(label, x - 1, y));
      const double gy = 0.5 * (img.at(label, x, y + 1) - img.at(label, x, y - 1));
      const double g = std::hypot(gx, gy);
      if (g < 1e-6) continue;
      const double nx = -gx / g, ny = -gy / g;  // outward: coverage falls along n
      const double a = std::max(std::abs(nx), std::abs(ny)), b = std::min(std::abs(nx), std::abs(ny));
      const double low = b / (2.0 * a);  // coverage where the linear part begins
      double delta;                      // signed distance from the centre to the edge along n
      if (c < low) delta = -(a + b) / 2.0 + std::sqrt(2.0 * a * b * c);
      else if (c > 1.0 - low) delta = (a + b) / 2.0 - std::sqrt(2.0 * a * b * (1.0 - c));
      else delta = (c - 0.5) * a;
      pts.emplace_back(static_cast<float>(x + delta * nx), static_cast<float>(y + delta * ny));
    }
  }
  return pts;
}

/// Along every pixel's ray (pixel corners) that meets the eye in `reference` (sclera, iris,
/// pupil or cornea), whether `other` meets the same part: returns the mismatches, and adds
/// the rays compared to `compared`.
inline int eye_label_mismatches(const model::Camera& camera, const render::RayTracer& reference,
                                const render::RayTracer& other, double cornea_index, int& compared) {
  const auto& in = camera.intrinsics();
  int mismatches = 0;
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x) {
      const auto m = camera.pixel_to_normalized({double(x), double(y)});
      if (!m) continue;
      const core::Vec3 o = camera.position_world();
      const core::Vec3 d = camera.direction_to_world(core::Vec3(m->x(), m->y(), 1.0)).normalized();
      const auto label = render::trace_chain(reference, cornea_index, o, d).label;
      if (label != render::Label::sclera && label != render::Label::iris && label != render::Label::pupil &&
          label != render::Label::cornea_other)
        continue;
      ++compared;
      mismatches += render::trace_chain(other, cornea_index, o, d).label != label;
    }
  return mismatches;
}

/// Holds the truth's occlusion flags of pupil points against a rendered coverage: each point
/// flagged hidden by the face lies on a pixel wholly covered by skin, lid margin or lash, each
/// visible one on a pixel with none of them (points next to partly covered pixels are
/// skipped). Returns {hidden, visible} points checked.
inline std::pair<int, int> check_occlusion_against_labels(const truth::Contour& pupil, const render::CoverageImage& cov,
                                                          int width, int height, const std::string& what) {
  std::vector<float> face(cov.coverage[0].size(), 0.0f);
  for (const auto l : {render::Label::skin, render::Label::eyelid_margin, render::Label::eyelash,
                       render::Label::tear_meniscus})
    for (std::size_t i = 0; i < face.size(); ++i) face[i] += cov.coverage[static_cast<int>(l)][i];
  int hidden = 0, visible = 0;
  for (const auto& p : pupil.points) {
    if (!p.p_img || !p.path_found || !p.front_facing || !p.inside_limbus) continue;
    const int x = static_cast<int>(std::lround(p.p_img->x())), y = static_cast<int>(std::lround(p.p_img->y()));
    if (x < 1 || y < 1 || x >= width - 1 || y >= height - 1) continue;
    bool mixed = false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const float c = face[(y + dy) * width + (x + dx)];
        mixed |= c > 1e-6f && c < 1.0f - 1e-6f;
      }
    if (mixed) continue;
    const float c = face[y * width + x];
    if (p.unoccluded_by_face) {
      EXPECT_LT(c, 1e-6f) << what << ": visible point at " << p.p_img->transpose();
      ++visible;
    } else {
      EXPECT_GT(c, 1.0f - 1e-6f) << what << ": hidden point at " << p.p_img->transpose();
      ++hidden;
    }
  }
  return {hidden, visible};
}

/// The worst distance (px) from the rendered coverage's iso-points of the pupil, in a window
/// around its analytic ellipse, to the contour (its valid part only, with `valid_only`);
/// `count`: how many iso-points there were.
inline double worst_pupil_iso_distance(const model::Camera& camera, const render::RayTracer& tracer,
                                       double cornea_index, const truth::Contour& pupil, bool valid_only,
                                       std::size_t& count) {
  const auto& e = pupil.ellipse->ellipse;
  const int half = static_cast<int>(std::ceil(e.semi_major)) + 4;
  const render::PixelRegion region{static_cast<int>(e.centre.x()) - half, static_cast<int>(e.centre.y()) - half,
                                   2 * half + 1, 2 * half + 1};
  const auto cov = render::render_coverage(camera, tracer, cornea_index, region, 12);
  const auto pts = iso_points(cov, render::Label::pupil);
  count = pts.size();
  double worst = 0.0;
  for (const auto& q : pts) worst = std::max(worst, distance_to_contour(pupil, core::Vec2(q.x, q.y), valid_only));
  return worst;
}

/// A distortion-free camera for the sensor's tests: 8 mm lens, 5 um pixels (fx = fy = 1600 px),
/// principal point at the centre, focused at 600 mm.
inline model::Camera flat_camera(int width = 256, int height = 256, double f_number = 2.8) {
  model::CameraParameters c;
  c.intrinsics.width_px = width;
  c.intrinsics.height_px = height;
  c.intrinsics.fx_px = c.intrinsics.fy_px = 1600.0;  // 8 mm at 5 um
  c.intrinsics.cx_px = 0.5 * (width - 1);
  c.intrinsics.cy_px = 0.5 * (height - 1);
  c.f_number = f_number;
  c.focal_length_mm = 8.0;
  c.focus_distance_mm = 600.0;
  return model::Camera(c);
}

}  // namespace eyeray::test_support
