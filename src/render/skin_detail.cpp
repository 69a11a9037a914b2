// Pores and fine lines as a bump map (see skin_detail.hpp).
#include "eyeray/render/skin_detail.hpp"

#include <cmath>

#include "eyeray/core/rng.hpp"

namespace eyeray::render {

using core::Vec3;

SkinDetail::SkinDetail(const SkinDetailParameters& params, const core::Mat3& rotation_world_from_head)
    : params_(params), head_up_(rotation_world_from_head.col(1)) {}

namespace {

/// Quintic fade 6t^5 - 15t^4 + 10t^3 and its derivative (Perlin, "Improving noise", 2002).
double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
double fade_derivative(double t) { return 30.0 * t * t * (t * (t - 2.0) + 1.0); }

}  // namespace

double SkinDetail::noise(const Vec3& q, Vec3* gradient) const {
  const Vec3 cell(std::floor(q.x()), std::floor(q.y()), std::floor(q.z()));
  const Vec3 f = q - cell;
  // The lattice value at a corner: a hash of its integer coordinates to [-1, 1].
  auto value = [&](int dx, int dy, int dz) {
    const auto ix = static_cast<std::uint64_t>(static_cast<std::int64_t>(cell.x()) + dx);
    const auto iy = static_cast<std::uint64_t>(static_cast<std::int64_t>(cell.y()) + dy);
    const auto iz = static_cast<std::uint64_t>(static_cast<std::int64_t>(cell.z()) + dz);
    const std::uint64_t h = core::mix64(core::mix64(core::mix64(params_.seed ^ ix) ^ iy) ^ iz);
    return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
  };
  double c[2][2][2];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) c[i][j][k] = value(i, j, k);
  const double u = fade(f.x()), v = fade(f.y()), w = fade(f.z());
  // Trilinear in the faded coordinates.
  auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
  const double x00 = lerp(c[0][0][0], c[1][0][0], u), x10 = lerp(c[0][1][0], c[1][1][0], u);
  const double x01 = lerp(c[0][0][1], c[1][0][1], u), x11 = lerp(c[0][1][1], c[1][1][1], u);
  const double y0 = lerp(x00, x10, v), y1 = lerp(x01, x11, v);
  const double result = lerp(y0, y1, w);
  if (gradient) {
    // d/du, d/dv, d/dw of the trilinear form, times the fades' derivatives.
    const double du = lerp(lerp(c[1][0][0] - c[0][0][0], c[1][1][0] - c[0][1][0], v),
                           lerp(c[1][0][1] - c[0][0][1], c[1][1][1] - c[0][1][1], v), w);
    const double dv = lerp(x10 - x00, x11 - x01, w);
    const double dw = y1 - y0;
    *gradient = Vec3(du * fade_derivative(f.x()), dv * fade_derivative(f.y()), dw * fade_derivative(f.z()));
  }
  return result;
}

double SkinDetail::height(const Vec3& p) const {
  const auto& d = params_;
  double h = 0.0;
  if (d.pore_depth_mm > 0.0) h += d.pore_depth_mm * noise(p / d.pore_size_mm);
  if (d.line_depth_mm > 0.0) {
    const double phase = 2.0 * core::pi * head_up_.dot(p) / d.line_spacing_mm + 3.0 * noise(p / (4.0 * d.line_spacing_mm));
    h += d.line_depth_mm * std::sin(phase);
  }
  return h;
}

Vec3 SkinDetail::gradient(const Vec3& p) const {
  const auto& d = params_;
  Vec3 g = Vec3::Zero();
  if (d.pore_depth_mm > 0.0) {
    Vec3 gn;
    noise(p / d.pore_size_mm, &gn);
    g += d.pore_depth_mm / d.pore_size_mm * gn;
  }
  if (d.line_depth_mm > 0.0) {
    Vec3 gn;
    const double scale = 4.0 * d.line_spacing_mm;
    const double phase = 2.0 * core::pi * head_up_.dot(p) / d.line_spacing_mm + 3.0 * noise(p / scale, &gn);
    g += d.line_depth_mm * std::cos(phase) * (2.0 * core::pi / d.line_spacing_mm * head_up_ + 3.0 / scale * gn);
  }
  return g;
}

Vec3 SkinDetail::perturb(const Vec3& n, const Vec3& p) const {
  if (!enabled()) return n;
  const Vec3 g = gradient(p);
  const Vec3 tangential = g - g.dot(n) * n;
  const Vec3 bumped = n - tangential;
  return bumped.normalized();
}

}  // namespace eyeray::render
