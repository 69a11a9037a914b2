// The materials' inert parameters (scene file section `materials`): albedos, the tear film's
// index, the skin's fine detail and the iris texture's source. The physics and the sources
// of the values: materials.hpp and docs/rendering.md.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "eyeray/render/conjunctiva.hpp"
#include "eyeray/render/skin_detail.hpp"

namespace eyeray::render {

/// Index of the tear film (the air side of the cornea and of the sclera) at a wavelength (nm):
/// the Cauchy fit n = A + B/l^2 + C/l^4 + D/l^6 of gkaModelEye (Aguirre 2019), which takes
/// its coefficients from Campbell 2010 (JOSA A 27, 730) and the form from Atchison & Smith
/// 2005, which finds it safe to extrapolate into the near infrared (nir-optics.md section 4):
/// 1.3347 at 589 nm, 1.3288 at 850 nm, 1.3277 at 940 nm. Tears' measured mean index in
/// visible light is 1.337 (Patel & Tutchenko 2019).
constexpr double tear_film_index_at(double wavelength_nm) {
  const double l2 = wavelength_nm * wavelength_nm;
  return 1.321631 + 6.070796e3 / l2 - 7.062305e8 / (l2 * l2) + 6.147861e13 / (l2 * l2 * l2);
}
/// At the default wavelength, 850 nm.
inline constexpr double tear_film_index_default = tear_film_index_at(850.0);

/// The sclera as a subsurface-scattering medium under its coat (subsurface.hpp,
/// docs/rendering.md); off: the Lambertian base. Coefficients per mm; chosen by appearance (no
/// sclera coefficients at 850 nm were found: nir-optics.md section 2).
struct ScleraScatteringParameters {
  bool enabled = false;
  double reduced_scattering_per_mm = 5.0;  ///< mu_s' = mu_s (1 - g): a transport mean free path of ~0.2 mm
  /// mu_a; absent: derived from sclera_albedo (the diffusion reflectance of a thick medium)
  std::optional<double> absorption_per_mm;
  double anisotropy = 0.0;   ///< Henyey-Greenstein g
  double index = 1.38;       ///< the tissue's refractive index under the tear film
  double thickness_mm = 0.6; ///< over the absorbing uvea; at least the eyeball's radius: the whole ball
};

struct MaterialParameters {
  double tear_film_index = tear_film_index_default;
  double sclera_albedo = 0.42;  ///< a quarter darker than the skin, as in NIR images (appearance parameter)
  ScleraScatteringParameters sclera_scattering;
  /// The conjunctiva over the sclera: its vessels and the limbal band (conjunctiva.hpp).
  ConjunctivaParameters conjunctiva;
  double iris_albedo = 0.35;
  /// The iris's pigmentation, 0 (very light, blue) to 1 (very dark brown): when given, it sets
  /// iris_albedo (iris_albedo_of_melanin) and the contrast of the pigmented features of the
  /// procedural iris; absent, iris_albedo applies as given (docs/rendering.md).
  std::optional<double> iris_melanin;
  /// The pupil: the eye's optics and fundus behind it (fundus.hpp; docs/rendering.md, "The
  /// pupil"). The fundus's equivalent reflectance (Delori & Pflibsen 1989: 10.4-12.5 % at
  /// 805 nm), the eye's accommodation (dioptres; 0: focused at infinity) and the angular
  /// radius of the fundus's own spread of the light (degrees; by appearance).
  double fundus_reflectance = 0.12;
  double accommodation_dioptres = 0.0;
  double fundus_blur_deg = 2.0;
  double skin_albedo = 0.55;  ///< the eyelids' skin, Lambertian (appearance parameter)
  double eyelash_albedo = 0.12;  ///< the lashes' hair, Lambertian (appearance parameter)
  SkinDetailParameters skin_detail;  ///< pores and fine lines (bump map; depths 0: smooth skin)
  /// The iris texture: "light", "dark" (procedural, with texture_seed) or "image".
  std::string iris_texture = "light";
  std::uint64_t iris_texture_seed = 1;
  /// The procedural iris's stroma relief (iris_relief.hpp): on or off, and the depth of its
  /// deepest crypt at the reference pupil (mm; 0: flat). By appearance (docs/rendering.md).
  bool iris_relief = true;
  double iris_relief_mm = 0.08;
  /// For "image": an unwrapped (rubber-sheet) iris, columns = angle from the eye frame's +x
  /// towards +y over [0, 2 pi), rows = normalised radius from the pupil edge (top row) to
  /// the iris edge (bottom row); values relative, normalised to mean 1.
  /// "frontal" instead: the whole eye seen head-on, with the pupil's centre and the pupil's
  /// and the iris's radii in the image (given or detected; frontal_texture.hpp).
  int iris_image_width = 0, iris_image_height = 0;
  std::vector<float> iris_image;
  std::string iris_image_layout = "unwrapped";
  double iris_image_pupil_radius_px = 0.0, iris_image_iris_radius_px = 0.0;  ///< frontal only
  /// The pupil's centre in the frontal image (px, continuous coordinates); absent: the image's
  /// centre (W/2, H/2). The parser sets it, given or detected.
  std::optional<std::array<double, 2>> iris_image_centre_px;
  /// The sclera's relative reflectance (frontal layout, normalised to mean 1 over its sclera):
  /// empty for a uniform sclera. Its scale: the iris's radius in it (px) is eye.iris_radius_mm.
  int sclera_image_width = 0, sclera_image_height = 0;
  std::vector<float> sclera_image;
  double sclera_image_iris_radius_px = 0.0;
  /// The pupil's centre in the sclera image (px); absent: the image's centre.
  std::optional<std::array<double, 2>> sclera_image_centre_px;
};

/// The iris's NIR albedo for a pigmentation m in [0, 1]: 0.45 - 0.15 m (an appearance mapping:
/// no absolute NIR iris albedo is published; docs/rendering.md).
inline double iris_albedo_of_melanin(double melanin) { return 0.45 - 0.15 * melanin; }

}  // namespace eyeray::render
