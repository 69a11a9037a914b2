// Materials of the eye at a single near-infrared wavelength (monochrome radiance), each a
// BSDF with its sampling routine and density, and the inert parameters a scene file sets.
//
// - Cornea: a smooth dielectric. Its geometry refracts with the eye's single-surface index
//   (keratometric 1.3375 of Le Grand's reduced eye, the index the ground truth uses); its
//   reflectance (the glints) is that of the air / tear-film interface, at the tear film's
//   index at the render's wavelength: 1.3288 at 850 nm by the Cauchy fit of
//   tear_film_index_at (Campbell 2010 via gkaModelEye; material_parameters.hpp), against
//   1.337, the mean index of harvested human tears in visible light (Patel & Tutchenko,
//   Contact Lens & Anterior Eye 42, 2019): the glints 4 % dimmer than at 1.337.
// - Sclera: a Lambertian base under the same smooth tear-film coat (the wet eye's scleral
//   highlights): specular reflectance F(cos_i), and a diffuse lobe
//     f_d = albedo (1 - F(cos_i)) (1 - F(cos_o)) / (pi (1 - F_avg)),
//   F_avg = 2 int_0^1 F(mu) mu dmu, reciprocal and energy conserving: the directional albedo
//   is F(cos_i) + albedo (1 - F(cos_i)), exactly 1 for a white base (the coupling of
//   Ashikhmin & Shirley, "An anisotropic Phong BRDF model", 2000, with a Fresnel coat).
// - Iris: Lambertian, albedo x the iris texture (clamped to 1), lit through the cornea; the
//   procedural iris shaded with its stroma's relief (iris_relief.hpp).
// - A frontal sclera image makes the sclera's base albedo vary per point, albedo x its value
//   (clamped to 1): each point's BSDF is still the coated diffuse one above with an albedo in
//   [0, 1], so reciprocity and energy conservation hold point by point.
// - Pupil: a nearly black Lambertian disc in the iris plane: the opening to the eye's dark
//   interior (dark-pupil imaging; the bright-pupil retro-reflection is not modelled).
//
// The diffuse albedos are appearance parameters, not measurements: no in-vivo reflectance of
// the sclera or iris at 850 nm with a stated method was found. The defaults are chosen so
// that renders look like near-infrared eye images (a light-grey sclera a quarter darker than the
// skin, a mid-grey iris of any colour, since melanin barely absorbs at 850 nm: Daugman, "How
// iris recognition works", IEEE TCSVT 14, 2004), and each is a scene parameter. See docs/rendering.md.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/render/frontal_texture.hpp"
#include "eyeray/render/iris_texture.hpp"
#include "eyeray/render/conjunctiva.hpp"
#include "eyeray/render/material_parameters.hpp"
#include "eyeray/render/skin_detail.hpp"

namespace eyeray::render {

/// The iris texture as relative reflectance (mean 1) at normalised radius s in [0, 1] and
/// angle phi (radians, eye frame): procedural, an unwrapped image, or a frontal image whose
/// annulus between the pupil's and the iris's radii is read at radius r_p + s (r_i - r_p) px
/// and angle phi (frontal_image_point), normalised to mean 1 over (s, phi).
class IrisTexture {
 public:
  explicit IrisTexture(const MaterialParameters& params);
  double relative_reflectance(double s, double phi) const;
  /// The procedural iris, or null for an image.
  const ProceduralIris* procedural() const { return procedural_.get(); }

 private:
  std::unique_ptr<ProceduralIris> procedural_;
  int width_ = 0, height_ = 0;
  std::vector<float> image_;  // unwrapped, normalised to mean 1
  FloatImage frontal_;        // frontal, as read
  core::Vec2 centre_px_ = core::Vec2::Zero();  // the pupil's centre in the frontal image
  double pupil_radius_px_ = 0.0, iris_radius_px_ = 0.0, frontal_scale_ = 1.0;  // 1 / its annulus's mean
};

/// The sclera's relative reflectance from a frontal image (uniform 1 without one): a point of
/// the eye frame is projected along the optical axis onto the image, (x, y) mm -> (W/2 +
/// k x, H/2 - k y) px with k = the iris's radius in the image (px) / eye.iris_radius_mm, so
/// that a frontal photograph's sclera lands where it was. Normalised to mean 1 over the image's
/// pixels that show sclera (between the limbus's and the eyeball's radii, k times theirs in
/// mm; all pixels beyond the iris's radius if none lie there); 1 beyond the image and behind
/// the eyeball's equator (p_eye.z <= 0). Times the conjunctiva's factor (its vessels and the
/// limbal band, conjunctiva.hpp).
class ScleraTexture {
 public:
  ScleraTexture(const MaterialParameters& params, const model::EyeGeometry& geometry);
  bool uniform() const { return !has_image() && conjunctiva_.clear(); }
  bool has_image() const { return !image_.pixels.empty(); }
  double relative_reflectance(const core::Vec3& p_eye) const;
  const Conjunctiva& conjunctiva() const { return conjunctiva_; }

 private:
  Conjunctiva conjunctiva_;
  FloatImage image_;
  core::Vec2 centre_px_ = core::Vec2::Zero();
  double px_per_mm_ = 0.0, scale_ = 1.0;  // scale_: 1 / the mean over its sclera
};

/// Unpolarised Fresnel reflectance of a smooth dielectric boundary, for light arriving with
/// cos_i (> 0) from the medium of index n_from into n_to; 1 under total internal reflection.
double fresnel_dielectric(double cos_i, double n_from, double n_to);

/// Hemispherical (cosine-weighted) average of the dielectric Fresnel reflectance from the
/// outside (index 1) onto a medium of index n: F_avg = 2 int_0^1 F(mu) mu dmu.
double fresnel_hemispherical_average(double n);

/// The sclera's coated diffuse BSDF (see the file comment).
class CoatedDiffuse {
 public:
  CoatedDiffuse(double albedo, double coat_index);
  double albedo() const { return albedo_; }
  double coat_index() const { return coat_index_; }
  /// Reflectance of the smooth coat for light arriving at cos_i (> 0).
  double specular_reflectance(double cos_i) const;
  /// The diffuse lobe f_d(cos_i, cos_o) per steradian (both cosines > 0).
  double diffuse_brdf(double cos_i, double cos_o) const;
  /// The same from the coat's reflectance at the incident angle, F(cos_i), already known.
  double diffuse_brdf_from_reflectance(double reflectance_i, double cos_o) const {
    return albedo_ * (1.0 - reflectance_i) * (1.0 - specular_reflectance(cos_o)) /
           (core::pi * (1.0 - fresnel_average_));
  }
  /// Weight f_d cos_o / pdf of a cosine-weighted sample of the diffuse lobe.
  double diffuse_sample_weight(double cos_i, double cos_o) const {
    return diffuse_brdf(cos_i, cos_o) * core::pi;
  }
  /// Directional albedo F(cos_i) + albedo (1 - F(cos_i)).
  double directional_albedo(double cos_i) const;
  /// The same material with its albedo times a texture's relative reflectance, clamped to
  /// [0, 1] (a textured point: still reciprocal and energy conserving).
  CoatedDiffuse textured(double relative_reflectance) const {
    CoatedDiffuse out = *this;
    out.albedo_ = std::clamp(albedo_ * relative_reflectance, 0.0, 1.0);
    return out;
  }

 private:
  double albedo_, coat_index_, fresnel_average_;
};

}  // namespace eyeray::render
