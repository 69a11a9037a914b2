// Materials of the eye at a single near-infrared wavelength (monochrome radiance), each a
// BSDF with its sampling routine and density, and the inert parameters a scene file sets.
//
// - Cornea: a smooth dielectric. Its geometry refracts with the eye's single-surface index
//   (keratometric 1.3375 of Le Grand's reduced eye, the index the ground truth uses); its
//   reflectance (the glints) is that of the air / tear-film interface, index 1.337, the mean
//   refractive index of harvested human tears (Patel & Tutchenko, "The refractive index of
//   the human cornea: a review", Contact Lens & Anterior Eye 42, 2019). Tears are mostly
//   water, whose index falls by about 0.005 from 589 to 850 nm (Hale & Querry, Appl. Opt.
//   12, 1973); the 589-nm value is used, a 0.3 % change of the reflectance.
// - Sclera: a Lambertian base under the same smooth tear-film coat (the wet eye's scleral
//   highlights): specular reflectance F(cos_i), and a diffuse lobe
//     f_d = albedo (1 - F(cos_i)) (1 - F(cos_o)) / (pi (1 - F_avg)),
//   F_avg = 2 int_0^1 F(mu) mu dmu, reciprocal and energy conserving: the directional albedo
//   is F(cos_i) + albedo (1 - F(cos_i)), exactly 1 for a white base (the coupling of
//   Ashikhmin & Shirley, "An anisotropic Phong BRDF model", 2000, with a Fresnel coat).
// - Iris: Lambertian, albedo x the iris texture (clamped to 1), lit through the cornea.
// - Pupil: a nearly black Lambertian disc in the iris plane: the opening to the eye's dark
//   interior (dark-pupil imaging; the bright-pupil retro-reflection is not modelled).
//
// The diffuse albedos are appearance parameters, not measurements: no in-vivo reflectance of
// the sclera or iris at 850 nm with a stated method was found. The defaults are chosen so
// that renders look like near-infrared eye images (a light-grey sclera a quarter darker than the
// skin, a mid-grey iris of any colour, since melanin barely absorbs at 850 nm: Daugman, "How
// iris recognition works", IEEE TCSVT 14, 2004), and each is a scene parameter. See docs/rendering.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/render/iris_texture.hpp"
#include "eyeray/render/material_parameters.hpp"
#include "eyeray/render/skin_detail.hpp"

namespace eyeray::render {

/// The iris texture as relative reflectance (mean 1) at normalised radius s in [0, 1] and
/// angle phi (radians, eye frame).
class IrisTexture {
 public:
  explicit IrisTexture(const MaterialParameters& params);
  double relative_reflectance(double s, double phi) const;

 private:
  std::unique_ptr<ProceduralIris> procedural_;
  int width_ = 0, height_ = 0;
  std::vector<float> image_;  // normalised to mean 1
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

 private:
  double albedo_, coat_index_, fresnel_average_;
};

}  // namespace eyeray::render
