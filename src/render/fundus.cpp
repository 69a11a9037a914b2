// The pupil's optics and fundus (see fundus.hpp and docs/rendering.md, "The pupil").
#include "eyeray/render/fundus.hpp"

#include <algorithm>
#include <cmath>

namespace eyeray::render {

double entrance_pupil_magnification(const model::EyeGeometry& g) {
  const double n = g.cornea_refractive_index;
  return n / (n - g.iris_depth_mm * (n - 1.0) / g.cornea_radius_mm);
}

double fundus_gain(double fundus_reflectance, double entrance_pupil_radius_mm) {
  const double x = entrance_pupil_radius_mm / eye_equivalent_focal_length_mm;
  return fundus_reflectance * x * x;
}

double fundus_blur_half_angle(double entrance_pupil_radius_mm, double distance_mm, double accommodation_dioptres,
                              double fundus_blur_rad) {
  const double defocus = entrance_pupil_radius_mm * std::abs(1.0 / distance_mm - accommodation_dioptres / 1000.0);
  // At least 1 urad: with no blur and no defocus (the eye focused on the camera) the cone
  // keeps a direction, so that an LED whose cap holds it still lights the pupil (its limit).
  return std::clamp(std::hypot(defocus, fundus_blur_rad), 1e-6, core::pi / 2);
}

double cap_solid_angle(double a) {
  const double s = std::sin(0.5 * a);
  return 4.0 * core::pi * s * s;
}

double cap_overlap_solid_angle(double a, double b, double c) {
  if (a <= 0.0 || b <= 0.0 || c >= a + b) return 0.0;
  if (c <= std::abs(a - b)) return cap_solid_angle(std::min(a, b));
  const double ca = std::cos(a), sa = std::sin(a), cb = std::cos(b), sb = std::sin(b);
  const double cc = std::cos(c), sc = std::sin(c);
  auto acos_clamped = [](double x) { return std::acos(std::clamp(x, -1.0, 1.0)); };
  const double omega = 2.0 * (core::pi - acos_clamped((cc - ca * cb) / (sa * sb)) -
                              acos_clamped((cb - cc * ca) / (sc * sa)) * ca -
                              acos_clamped((ca - cc * cb) / (sc * sb)) * cb);
  return std::clamp(omega, 0.0, cap_solid_angle(std::min(a, b)));
}

}  // namespace eyeray::render
