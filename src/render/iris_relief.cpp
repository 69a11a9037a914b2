// The iris's relief as a shaded height field (see iris_relief.hpp): heights, their gradient,
// and the masking and shadowing tests by marching the height field.
#include "eyeray/render/iris_relief.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eyeray::render {

IrisRelief::IrisRelief(const ProceduralIris& iris, double relief_mm) : iris_(&iris), relief_mm_(relief_mm) {
  if (!(relief_mm > 0.0)) throw std::invalid_argument("IrisRelief: the relief's depth must be > 0");
  // The highest relief, sampled (64 x 1024 over (s, phi)), with a margin of 0.1 (a peak
  // between samples; the marches stop above it). Never above the features' sum.
  double highest = 0.0;
  constexpr int ns = 64, nphi = 1024;
  for (int i = 0; i <= ns; ++i)
    for (int j = 0; j < nphi; ++j)
      highest = std::max(highest, iris.relative_height(static_cast<double>(i) / ns, 2.0 * core::pi * j / nphi));
  const double bound = ProceduralIris::relief_fibres + ProceduralIris::relief_collarette +
                       2.0 * ProceduralIris::relief_crypt_lip + ProceduralIris::relief_ruff;
  max_relative_height_ = std::min(bound, highest + 0.1);
}

double IrisRelief::thickness_factor(double pupil_radius_mm, double iris_radius_mm) {
  const double ri2 = iris_radius_mm * iris_radius_mm;
  const double rref = std::min(reference_pupil_radius_mm, 0.99 * iris_radius_mm);
  return std::clamp((ri2 - rref * rref) / (ri2 - pupil_radius_mm * pupil_radius_mm), 0.5, 2.0);
}

IrisReliefFrame IrisRelief::frame(double pupil_radius_mm, double iris_radius_mm) const {
  return {pupil_radius_mm, iris_radius_mm, relief_mm_ * thickness_factor(pupil_radius_mm, iris_radius_mm)};
}

double IrisRelief::height_mm(double x_mm, double y_mm, const IrisReliefFrame& f) const {
  const double r = std::hypot(x_mm, y_mm);
  const double s = iris_texture_radius(r, f.pupil_radius_mm, f.iris_radius_mm);
  return f.scale_mm * iris_->relative_height(s, std::atan2(y_mm, x_mm));
}

core::Vec2 IrisRelief::gradient(double x_mm, double y_mm, double h0_mm, const IrisReliefFrame& f) const {
  constexpr double h = 1e-3;  // mm
  return {(height_mm(x_mm + h, y_mm, f) - h0_mm) / h, (height_mm(x_mm, y_mm + h, f) - h0_mm) / h};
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
