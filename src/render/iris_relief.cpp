// The iris's relief as a shaded height field (see iris_relief.hpp): the table of heights, its
// bilinear interpolant and exact gradient, and the masking and shadowing tests by marching it.
#include "eyeray/render/iris_relief.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eyeray::render {

IrisRelief::IrisRelief(const ProceduralIris& iris, double relief_mm) : relief_mm_(relief_mm) {
  if (!(relief_mm > 0.0)) throw std::invalid_argument("IrisRelief: the relief's depth must be > 0");
  heights_.resize(static_cast<std::size_t>(radial_intervals + 1) * angular_samples);
  // By angle: the generator's terms of the angle alone once per column of radii. Each node is
  // its own evaluation, so the table is the same on any number of threads.
  tbb::parallel_for(tbb::blocked_range<int>(0, angular_samples, 64), [&](const tbb::blocked_range<int>& angles) {
    for (int j = angles.begin(); j != angles.end(); ++j) {
      ProceduralIris::Angle a = iris.angle(2.0 * core::pi * j / angular_samples);
      for (int i = 0; i <= radial_intervals; ++i)
        heights_[static_cast<std::size_t>(i) * angular_samples + j] =
            static_cast<float>(iris.relative_height(static_cast<double>(i) / radial_intervals, a));
    }
  });
  // The interpolant's maximum is its largest node: the marches' exact ceiling.
  max_relative_height_ = *std::max_element(heights_.begin(), heights_.end());
}

double IrisRelief::thickness_factor(double pupil_radius_mm, double iris_radius_mm) {
  const double ri2 = iris_radius_mm * iris_radius_mm;
  const double rref = std::min(reference_pupil_radius_mm, 0.99 * iris_radius_mm);
  return std::clamp((ri2 - rref * rref) / (ri2 - pupil_radius_mm * pupil_radius_mm), 0.5, 2.0);
}

IrisReliefFrame IrisRelief::frame(double pupil_radius_mm, double iris_radius_mm) const {
  return {pupil_radius_mm, iris_radius_mm, relief_mm_ * thickness_factor(pupil_radius_mm, iris_radius_mm)};
}

IrisRelief::Cell IrisRelief::cell(double s, double phi) const {
  // Ring coordinate t = s N_s in [0, N_s] (s clamped), angle coordinate u = phi N_phi / 2 pi
  // wrapped into [0, N_phi).
  const double t = std::clamp(s, 0.0, 1.0) * radial_intervals;
  const int i = std::min(static_cast<int>(t), radial_intervals - 1);
  double u = phi * (angular_samples / (2.0 * core::pi));
  u -= angular_samples * std::floor(u / angular_samples);
  int j = static_cast<int>(u);
  if (j >= angular_samples) j -= angular_samples;  // u rounded up to N_phi
  const int j1 = j + 1 == angular_samples ? 0 : j + 1;
  const float* r0 = heights_.data() + static_cast<std::size_t>(i) * angular_samples;
  const float* r1 = r0 + angular_samples;
  return {r0[j], r0[j1], r1[j], r1[j1], t - i, u - std::floor(u)};
}

double IrisRelief::relative_height(double s, double phi) const {
  const Cell c = cell(s, phi);
  const double a = c.h00 + c.fphi * (c.h01 - c.h00), b = c.h10 + c.fphi * (c.h11 - c.h10);
  return a + c.fs * (b - a);
}

double IrisRelief::height_mm(double x_mm, double y_mm, const IrisReliefFrame& f) const {
  const double r = std::sqrt(x_mm * x_mm + y_mm * y_mm);  // mm-sized: no overflow to guard against
  const double s = iris_texture_radius(r, f.pupil_radius_mm, f.iris_radius_mm);
  return f.scale_mm * relative_height(s, std::atan2(y_mm, x_mm));
}

IrisRelief::Sample IrisRelief::sample(double x_mm, double y_mm, const IrisReliefFrame& f) const {
  const double r = std::sqrt(x_mm * x_mm + y_mm * y_mm);
  const double s = iris_texture_radius(r, f.pupil_radius_mm, f.iris_radius_mm);
  const Cell c = cell(s, std::atan2(y_mm, x_mm));
  const double a = c.h00 + c.fphi * (c.h01 - c.h00), b = c.h10 + c.fphi * (c.h11 - c.h10);
  const double height = f.scale_mm * (a + c.fs * (b - a));
  if (!(r > 1e-9)) return {height, {0.0, 0.0}};  // the pupil's centre: no direction
  // The interpolant's derivatives: dh/ds = N_s (b - a) inside [0, 1] (0 where s is clamped),
  // dh/dphi = N_phi / 2 pi ((1 - fs)(h01 - h00) + fs (h11 - h10)); then by the chain rule with
  // ds/dr = 1 / (R_i - R_p), dr/dx = x / r, dphi/dx = -y / r^2 (and y alike).
  const double dh_ds = (s >= 0.0 && s <= 1.0) ? radial_intervals * (b - a) : 0.0;
  const double dh_dphi = angular_samples / (2.0 * core::pi) *
                         ((1.0 - c.fs) * (c.h01 - c.h00) + c.fs * (c.h11 - c.h10));
  const double dh_dr = f.scale_mm * dh_ds / (f.iris_radius_mm - f.pupil_radius_mm);
  const double dh_dphi_r2 = f.scale_mm * dh_dphi / (r * r);
  return {height, {dh_dr * x_mm / r - dh_dphi_r2 * y_mm, dh_dr * y_mm / r + dh_dphi_r2 * x_mm}};
}

bool IrisRelief::clears(double x_mm, double y_mm, double h0_mm, const core::Vec3& w, const IrisReliefFrame& f) const {
  const double tangential = std::hypot(w.x(), w.y());
  if (tangential < 1e-9) return true;  // straight up
  if (!(w.z() > 0.0)) return false;
  const double rise = w.z() / tangential;  // height gained per mm along the plane
  const double top = f.scale_mm * max_relative_height_;
  const double ux = w.x() / tangential, uy = w.y() / tangential;
  for (double t = 0.008; t < 3.0; t *= 2.5) {
    const double z = h0_mm + rise * t;
    if (z > top) return true;
    if (height_mm(x_mm + t * ux, y_mm + t * uy, f) > z) return false;
  }
  return true;
}

double IrisRelief::view_weight(double x_mm, double y_mm, double h0_mm, const core::Vec2& gradient,
                               const core::Vec3& w_o, const IrisReliefFrame& f) const {
  if (!(w_o.z() > 0.0)) return 0.0;
  const double w = 1.0 - (gradient.x() * w_o.x() + gradient.y() * w_o.y()) / w_o.z();
  if (w <= 0.0) return 0.0;
  return clears(x_mm, y_mm, h0_mm, w_o, f) ? w : 0.0;
}

}  // namespace eyeray::render
