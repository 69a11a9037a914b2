// The pupil as the opening of an optical system: the light the eye's optics bring onto the
// fundus and the fundus's diffuse reflection back out of the pupil (the retinal glow; the
// bright pupil of a coaxial LED, Morimoto et al., Image Vis. Comput. 18:331, 2000). The
// fundus reflects as a diffuser of equivalent reflectance rho_f (Delori & Pflibsen, Appl. Opt.
// 28:1061, 1989: 10.4-12.5 % at 805 nm); the retinal irradiance from radiance L over the
// entrance pupil of area A is L A / f^2 (f the eye's equivalent focal length; Atchison &
// Smith, "Optics of the Human Eye", 2000, ch. 12 and the Le Grand eye of its appendix 3).
// The model, its derivation and its numbers: docs/rendering.md, "The pupil".
#pragma once

#include "eyeray/model/eye.hpp"

namespace eyeray::render {

/// Equivalent focal length of the relaxed Le Grand full theoretical eye (its power 59.94 D):
/// the distance from the posterior nodal point to the retina, which turns an angle outside
/// the eye into a distance on the retina (Atchison & Smith 2000, appendix 3).
inline constexpr double eye_equivalent_focal_length_mm = 1000.0 / 59.94;

/// The entrance pupil's magnification: the pupil seen through the cornea (a single
/// refracting sphere of radius R and index n, the pupil at depth d behind its apex),
/// paraxially m = n / (n - d (n - 1) / R); 1.13 for the Le Grand eye.
double entrance_pupil_magnification(const model::EyeGeometry& g);

/// The radiance leaving the pupil (in air, before the cornea's transmission out) per unit
/// of the mean radiance the eye receives over the blur cone (after the cornea's
/// transmission in): rho_f A_ent / (pi f^2) = rho_f (r_ent / f)^2 (docs/rendering.md).
double fundus_gain(double fundus_reflectance, double entrance_pupil_radius_mm);

/// Half-angle (rad) of the cone of directions whose light lands on the retinal spot that
/// sends light back towards a point at distance `distance_mm` from the cornea: the defocus
/// blur r_ent |1 / distance - accommodation / 1000| (rad; dioptres = 1 / m) combined in
/// quadrature with the fundus's own spread `fundus_blur_rad`; at least 1e-6 (so that an LED
/// on the axis still lights a perfectly focused eye's pupil), at most pi / 2.
double fundus_blur_half_angle(double entrance_pupil_radius_mm, double distance_mm, double accommodation_dioptres,
                              double fundus_blur_rad);

/// Solid angle (sr) of the intersection of two spherical caps of half-angles a and b (rad,
/// in [0, pi/2]) whose axes are an angle c apart (rad, in [0, pi]): 0 when disjoint, the
/// smaller cap when one holds the other, else the lens-shaped overlap by the formula of
/// Tovchigrechko & Vakser (Protein Sci. 10:1572, 2001, eq. A1).
double cap_overlap_solid_angle(double a, double b, double c);

/// Solid angle of a cap of half-angle a: 2 pi (1 - cos a), computed without cancellation.
double cap_solid_angle(double a);

}  // namespace eyeray::render
