// Test helper: sub-pixel points of a label's boundary from its rendered coverage (shared by
// the consistency tests of the bare eye and of the face).
#pragma once

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "eyeray/render/coverage.hpp"

namespace eyeray::test_support {

namespace render = eyeray::render;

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

}  // namespace eyeray::test_support
