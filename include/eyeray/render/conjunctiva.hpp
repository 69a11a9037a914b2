// The bulbar conjunctiva over the sclera, as a thin absorbing layer: a seeded network of blood
// vessels (cylinders of blood lying in the layer) and the limbal band (issue 15, item 2). Light
// that the sclera reflects diffusely crosses the layer twice, so a point's albedo is the
// sclera's times T(p)^2, T the layer's transmittance there:
//   - a vessel of radius r at a distance d from the point (on the surface) is crossed along
//     the chord c(d) = 2 sqrt(r^2 - d^2) of its circular section by light near the normal, so
//     T^2 = exp(-2 mu_a sum of the chords), mu_a that of whole blood (0.37-0.57 /mm at
//     850 nm, nir-optics.md section 1). The light that the sclera returns has spread sideways
//     under the layer, so a vessel's shadow is blurred: c is replaced by its convolution with
//     a Gaussian of sigma b across the vessel, approximated by the Gaussian of the same area
//     pi r^2 and variance b^2 + r^2/4 (the chord's own variance): the absorbed cross-section
//     is kept, the profile softened. A 0.15 mm vessel under b = 0.08 mm darkens the sclera by
//     7 % on its axis, the low contrast of vessels in NIR (Crihalmeanu & Ross 2011);
//   - the limbal band: over band_mm outside the geometric limbus the sclera thins into the
//     clear cornea over the dark interior, darkening smoothly towards the limbus by
//     ring_darkening (by appearance; no NIR measurement was found).
// The network grows like the anterior ciliary and conjunctival vessels: trunks from the fornix
// (behind the lids), most of them nasal and temporal (towards the canthi, where the lids leave
// the conjunctiva open), meandering towards the limbus, branching and thinning as they go. By
// appearance; counts and widths are parameters.
#pragma once

#include <cstdint>
#include <vector>

#include "eyeray/core/math.hpp"
#include "eyeray/model/eye.hpp"

namespace eyeray::render {

struct ConjunctivaParameters {
  bool vessels = true;
  std::uint64_t vessel_seed = 1;
  double vessel_density = 1.0;            ///< relative to the default number of trunks (24)
  double vessel_diameter_mm = 0.15;       ///< of the trunks at the fornix; branches are thinner
  double vessel_blur_mm = 0.08;           ///< sigma of the shadow's sideways blur (0: sharp)
  double blood_absorption_per_mm = 0.47;  ///< mu_a of whole blood at 850 nm (nir-optics.md section 1)
  double limbal_band_mm = 1.0;            ///< width of the band outside the limbus (0: none)
  double limbal_ring_darkening = 0.3;     ///< fraction of the albedo lost at the limbus
};

/// One vessel segment on the eyeball sphere (eye frame, mm): from a to b, its radius.
struct VesselSegment {
  core::Vec3 a, b;
  double radius_mm;
};

class Conjunctiva {
 public:
  /// The network grown from the parameters on the eye's sphere.
  Conjunctiva(const ConjunctivaParameters& params, const model::EyeGeometry& geometry);
  /// Given segments (for tests), with the parameters' absorption and band.
  Conjunctiva(const ConjunctivaParameters& params, const model::EyeGeometry& geometry,
              std::vector<VesselSegment> segments);

  /// Whether the layer changes nothing (no vessels, no band).
  bool clear() const { return segments_.empty() && !(band_mm_ > 0.0 && darkening_ > 0.0); }
  /// The factor T(p)^2 on the sclera's albedo at p_eye (a point of the eyeball sphere).
  double relative_reflectance(const core::Vec3& p_eye) const;
  /// The same from every segment, without the grid (the test's independent path).
  double relative_reflectance_brute_force(const core::Vec3& p_eye) const;
  /// The band's factor alone, at the geodesic distance s_mm outside the limbus.
  double limbal_factor(double s_mm) const;
  const std::vector<VesselSegment>& segments() const { return segments_; }

 private:
  void build_grid();
  double vessel_chord_sum(const core::Vec3& p_eye, const std::vector<int>* candidates) const;
  /// The chord (mm) of a vessel of radius r at distance d, blurred by blur_mm_.
  double chord_mm(double r, double d) const;
  /// How far from its axis a vessel still absorbs (the grid's margin).
  double reach_mm(double r) const;
  double eyeball_radius_mm_, limbus_polar_rad_, band_mm_, darkening_, mu_a_, blur_mm_;
  std::vector<VesselSegment> segments_;
  // A uniform grid over the eye's front half-space box: cell -> the segments near it.
  double cell_mm_ = 0.5;
  int cells_per_axis_ = 0;
  std::vector<std::vector<int>> grid_;
};

}  // namespace eyeray::render
