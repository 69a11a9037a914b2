// Materials at one near-infrared wavelength (see materials.hpp for the models and sources).
#include "eyeray/render/materials.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eyeray::render {

double fresnel_dielectric(double cos_i, double n_from, double n_to) {
  // No interface, no reflection: exactly 0 (round-off would leave ~1e-16, and skin and hair,
  // "coated" with index 1, must reflect nothing).
  if (n_from == n_to) return 0.0;
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double eta = n_from / n_to;
  const double sin_t2 = eta * eta * (1.0 - cos_i * cos_i);
  if (sin_t2 >= 1.0) return 1.0;
  const double cos_t = std::sqrt(1.0 - sin_t2);
  const double rs = (n_from * cos_i - n_to * cos_t) / (n_from * cos_i + n_to * cos_t);
  const double rp = (n_to * cos_i - n_from * cos_t) / (n_to * cos_i + n_from * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

double fresnel_hemispherical_average(double n) {
  // 2 int_0^1 F(mu) mu dmu by composite Gauss-Legendre (4 points on each of 256 panels):
  // F is smooth on [0, 1] for n > 1 (no total internal reflection from the outside).
  static constexpr double x[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                  0.8611363115940526};
  static constexpr double w[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                  0.3478548451374538};
  constexpr int panels = 256;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double a = static_cast<double>(p) / panels, h = 1.0 / panels;
    for (int k = 0; k < 4; ++k) {
      const double mu = a + 0.5 * h * (x[k] + 1.0);
      sum += 0.5 * h * w[k] * fresnel_dielectric(mu, 1.0, n) * mu;
    }
  }
  return 2.0 * sum;
}

CoatedDiffuse::CoatedDiffuse(double albedo, double coat_index)
    : albedo_(albedo), coat_index_(coat_index), fresnel_average_(fresnel_hemispherical_average(coat_index)) {
  if (!(albedo >= 0.0 && albedo <= 1.0) || !(coat_index >= 1.0))
    throw std::invalid_argument("CoatedDiffuse: albedo must be in [0, 1] and the index >= 1");
}

double CoatedDiffuse::specular_reflectance(double cos_i) const {
  return fresnel_dielectric(cos_i, 1.0, coat_index_);
}

double CoatedDiffuse::diffuse_brdf(double cos_i, double cos_o) const {
  return albedo_ * (1.0 - specular_reflectance(cos_i)) * (1.0 - specular_reflectance(cos_o)) /
         (core::pi * (1.0 - fresnel_average_));
}

double CoatedDiffuse::directional_albedo(double cos_i) const {
  const double f = specular_reflectance(cos_i);
  return f + albedo_ * (1.0 - f);
}

IrisTexture::IrisTexture(const MaterialParameters& params) {
  if (params.iris_texture == "light" || params.iris_texture == "dark") {
    procedural_ = std::make_unique<ProceduralIris>(
        params.iris_texture == "light" ? IrisPreset::light : IrisPreset::dark, params.iris_texture_seed,
        params.iris_melanin ? iris_pigment_contrast(*params.iris_melanin) : 1.0);
    return;
  }
  if (params.iris_texture != "image")
    throw std::invalid_argument("IrisTexture: unknown texture \"" + params.iris_texture + "\"");
  width_ = params.iris_image_width;
  height_ = params.iris_image_height;
  if (width_ < 1 || height_ < 1 ||
      params.iris_image.size() != static_cast<std::size_t>(width_) * height_)
    throw std::invalid_argument("IrisTexture: image size does not match its pixels");
  if (params.iris_image_layout == "frontal") {
    frontal_ = {width_, height_, params.iris_image};
    centre_px_ = params.iris_image_centre_px
                     ? core::Vec2((*params.iris_image_centre_px)[0], (*params.iris_image_centre_px)[1])
                     : image_centre_px(frontal_);
    pupil_radius_px_ = params.iris_image_pupil_radius_px;
    iris_radius_px_ = params.iris_image_iris_radius_px;
    if (!(pupil_radius_px_ > 0.0 && iris_radius_px_ > pupil_radius_px_))
      throw std::invalid_argument("IrisTexture: a frontal image needs 0 < pupil radius < iris radius");
    // The mean over (s, phi) by the midpoint rule, at least one sample per pixel crossed.
    const int ns = std::max(16, static_cast<int>(std::ceil(2.0 * (iris_radius_px_ - pupil_radius_px_))));
    const int nphi = std::max(256, static_cast<int>(std::ceil(4.0 * core::pi * iris_radius_px_)));
    double sum = 0.0;
    for (int i = 0; i < ns; ++i)
      for (int j = 0; j < nphi; ++j) {
        const double r = pupil_radius_px_ + (i + 0.5) / ns * (iris_radius_px_ - pupil_radius_px_);
        const core::Vec2 p = frontal_image_point(centre_px_, r, 2.0 * core::pi * (j + 0.5) / nphi);
        sum += bilinear_clamped(frontal_, p.x(), p.y());
      }
    const double mean = sum / (static_cast<double>(ns) * nphi);
    if (!(mean > 0.0)) throw std::invalid_argument("IrisTexture: the frontal image's iris is black");
    frontal_scale_ = 1.0 / mean;
    return;
  }
  if (params.iris_image_layout != "unwrapped")
    throw std::invalid_argument("IrisTexture: unknown layout \"" + params.iris_image_layout + "\"");
  double sum = 0.0;
  for (const float v : params.iris_image) sum += v;
  const double mean = sum / params.iris_image.size();
  if (!(mean > 0.0)) throw std::invalid_argument("IrisTexture: the image is black");
  image_.reserve(params.iris_image.size());
  for (const float v : params.iris_image) image_.push_back(static_cast<float>(v / mean));
}

double IrisTexture::relative_reflectance(double s, double phi) const {
  if (procedural_) return procedural_->relative_reflectance(s, phi);
  if (!frontal_.pixels.empty()) {
    const double r = pupil_radius_px_ + std::clamp(s, 0.0, 1.0) * (iris_radius_px_ - pupil_radius_px_);
    const core::Vec2 p = frontal_image_point(centre_px_, r, phi);
    return frontal_scale_ * bilinear_clamped(frontal_, p.x(), p.y());
  }
  // Bilinear, periodic in angle, clamped in radius; texel centres at (i + 0.5) / size.
  const double u = phi / (2.0 * core::pi) - std::floor(phi / (2.0 * core::pi));
  const double x = u * width_ - 0.5, y = std::clamp(s, 0.0, 1.0) * height_ - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = x - fx, ty = y - fy;
  auto at = [&](long i, long j) {
    i = ((i % width_) + width_) % width_;
    j = std::clamp<long>(j, 0, height_ - 1);
    return static_cast<double>(image_[static_cast<std::size_t>(j) * width_ + i]);
  };
  const long i0 = static_cast<long>(fx), j0 = static_cast<long>(fy);
  const double a = at(i0, j0) + tx * (at(i0 + 1, j0) - at(i0, j0));
  const double b = at(i0, j0 + 1) + tx * (at(i0 + 1, j0 + 1) - at(i0, j0 + 1));
  return a + ty * (b - a);
}

ScleraTexture::ScleraTexture(const MaterialParameters& params, const model::EyeGeometry& geometry)
    : conjunctiva_(params.conjunctiva, geometry) {
  if (params.sclera_image.empty()) return;
  image_ = {params.sclera_image_width, params.sclera_image_height, params.sclera_image};
  if (image_.width < 1 || image_.height < 1 ||
      image_.pixels.size() != static_cast<std::size_t>(image_.width) * image_.height ||
      !(params.sclera_image_iris_radius_px > 0.0))
    throw std::invalid_argument("ScleraTexture: image size does not match its pixels, or no iris radius");
  px_per_mm_ = params.sclera_image_iris_radius_px / geometry.iris_radius_mm;
  centre_px_ = params.sclera_image_centre_px
                   ? core::Vec2((*params.sclera_image_centre_px)[0], (*params.sclera_image_centre_px)[1])
                   : image_centre_px(image_);
  // The mean over the pixels that show sclera.
  auto mean_between = [&](double lo_px, double hi_px) {
    double sum = 0.0;
    long count = 0;
    for (int y = 0; y < image_.height; ++y)
      for (int x = 0; x < image_.width; ++x) {
        const double r = std::hypot(x + 0.5 - centre_px_.x(), y + 0.5 - centre_px_.y());
        if (r < lo_px || r > hi_px) continue;
        sum += image_.at(x, y);
        ++count;
      }
    return count > 0 ? sum / count : 0.0;
  };
  double mean = mean_between(px_per_mm_ * geometry.limbus_radius_mm(), px_per_mm_ * geometry.eyeball_radius_mm);
  if (!(mean > 0.0)) mean = mean_between(params.sclera_image_iris_radius_px, 1e300);
  if (!(mean > 0.0)) throw std::invalid_argument("ScleraTexture: the image's sclera is black");
  scale_ = 1.0 / mean;
}

double ScleraTexture::relative_reflectance(const core::Vec3& p_eye) const {
  const double layer = conjunctiva_.clear() ? 1.0 : conjunctiva_.relative_reflectance(p_eye);
  if (!has_image() || p_eye.z() <= 0.0) return layer;
  const double x = centre_px_.x() + px_per_mm_ * p_eye.x(), y = centre_px_.y() - px_per_mm_ * p_eye.y();
  if (x < 0.0 || y < 0.0 || x > image_.width || y > image_.height) return layer;
  return layer * scale_ * bilinear_clamped(image_, x, y);
}

}  // namespace eyeray::render
