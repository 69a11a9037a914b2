// Procedural near-infrared iris textures after the look of Swirski & Dodgson's (ETRA 2014)
// textures: a fibrous stroma of thin bright radial fibres that wave, a wavy collarette with
// crypts (dark lacunae with bright rims) beyond it, a darker pupillary ruff at the pupil's
// edge, contraction furrows (dark concentric arcs) near the outer edge and a limbal ring, as a
// relative reflectance of mean 1 (the material's albedo scales it). In the near infrared
// melanin barely absorbs, so irises of any visible colour look alike apart from texture
// contrast (Daugman, "Absorption spectrum of melanin", Univ. of Cambridge); `light` and
// `dark` differ in contrast and detail, not in mean. Texture coordinates stretch radially
// with pupil dilation between the pupil edge (s = 0) and the iris edge (s = 1), as in
// Swirski & Dodgson 2014, Fig. 3.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace eyeray::render {

enum class IrisPreset { light, dark };

/// The contrast factor of the procedural iris's pigmented features for a pigmentation m in
/// [0, 1] (an appearance mapping, docs/rendering.md).
inline double iris_pigment_contrast(double melanin) { return 0.6 + 0.8 * melanin; }

/// Normalised texture radius of a point at `radius_mm` from the pupil centre.
inline double iris_texture_radius(double radius_mm, double pupil_radius_mm, double iris_radius_mm) {
  return (radius_mm - pupil_radius_mm) / (iris_radius_mm - pupil_radius_mm);
}

class ProceduralIris {
 public:
  /// `pigment_contrast` scales the pigmented features (the darker pupillary zone and the
  /// limbal ring; 0.6 + 0.8 iris_melanin when that is given, else 1).
  ProceduralIris(IrisPreset preset, std::uint64_t seed, double pigment_contrast = 1.0);
  /// Relative reflectance (>= 0, mean 1 over s in [0, 1], phi in [0, 2 pi)) at normalised
  /// radius s and angle phi (radians, eye frame).
  double relative_reflectance(double s, double phi) const;
  /// The stroma's relief at (s, phi), from the same features as the reflectance (so that they
  /// agree): relative units, the deepest crypt about -1; the radial fibres raised strands
  /// (up to relief_fibres), the collarette a ridge (relief_collarette), crypts pits with a
  /// raised lip, contraction furrows grooves, the pupillary ruff a raised crenellated rim
  /// (relief_ruff); fading to 0 over the last 8 % towards the iris's root. s is clamped to
  /// [0, 1]. The scale in mm: iris_relief.hpp.
  double relative_height(double s, double phi) const;

  /// The features' terms that depend on the angle alone (the collarette's radius, each crypt's
  /// and furrow's angular offset, the ruff's edge), so that a column of radii at one angle
  /// computes them once (the relief's table, iris_relief.hpp), and the noise's lattice cell
  /// last used there (its corner values, reused while the radii stay in it):
  /// relative_height(s, a) for a = angle(phi) is relative_height(s, phi), bit for bit.
  static constexpr int max_crypts = 16, max_furrows = 5;
  struct LatticeCell {
    long long i0 = std::numeric_limits<long long>::min(), j0 = 0;  // none yet
    double v00 = 0, v10 = 0, v01 = 0, v11 = 0;
  };
  struct Angle {
    LatticeCell wave_cell, fibre_cells[2];
    double phi, u;
    double collarette_s;
    double ruff_edge;
    double crypt_dphi[max_crypts];  ///< NaN until first needed
    struct Furrow {
      double dphi, centre_s, taper;
    } furrows[max_furrows];
  };
  Angle angle(double phi) const;
  double relative_height(double s, Angle& a) const;

  /// The relief's features, relative to a crypt's depth (chosen by appearance: iris feature
  /// sizes in mm were not found, nir-optics.md section 3).
  static constexpr double relief_fibres = 0.25, relief_collarette = 0.45, relief_crypt_lip = 0.15,
                          relief_furrow = 0.35, relief_ruff = 0.35;

 private:
  struct Crypt {
    double s, phi, half_width_s, half_width_phi, depth;
  };
  /// A contraction furrow: a dark concentric arc at radius s over phi +- half_extent.
  struct Furrow {
    double s, phi, half_extent, depth, wave_phase;
  };
  double raw(double s, double phi) const;
  /// The reflectance before normalisation, and (when `height` is given) the relief there.
  double evaluate(double s, Angle& a, double* height) const;
  /// Periodic in x; `cell`, when given, caches the lattice's corner values.
  double value_noise(int octave, double x, double y, LatticeCell* cell = nullptr) const;
  IrisPreset preset_;
  std::uint64_t seed_;
  std::vector<Crypt> crypts_;
  std::vector<Furrow> furrows_;
  double fibre_contrast_, collarette_s_, collarette_contrast_, ruff_depth_;
  double collarette_phase_[3];
  double pigment_contrast_ = 1.0;
  double scale_ = 1.0;  // 1 / mean of raw()
};

}  // namespace eyeray::render
