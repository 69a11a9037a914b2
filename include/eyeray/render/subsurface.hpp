// Subsurface scattering of the sclera: a volumetric random walk in a homogeneous medium
// (absorption mu_a, scattering mu_s, Henyey-Greenstein anisotropy g, index n) under the smooth
// tear-film coat, after the random-walk subsurface of Pharr, Jakob & Humphreys, "Physically
// Based Rendering", 4th ed., sec. 14.3 and 11.2 (free flights by the extinction, scattering
// weighted by the single-scattering albedo), written anew for an analytic boundary: a slab
// (the tests) or the sclera's shell between the eyeball sphere and a sphere t_mm inside it,
// without the corneal ball (the eye's own spheres, double precision). The boundary is the
// cornea's convention: refraction by the medium's index, reflectance that of the tear film at
// the outside angle in both directions (reciprocal; total internal reflection inside beyond
// the critical angle). The inner sphere (the dark uvea) and the corneal ball absorb.
//
// The defaults' single-scattering albedo is derived from a target diffuse albedo by inverting
// the diffusion approximation's total diffuse reflectance with a Fresnel boundary (Jensen,
// Marschner, Levoy & Hanrahan, "A practical model for subsurface light transport", SIGGRAPH
// 2001, eq. 6 with A = (1 + F_dr) / (1 - F_dr)); see docs/rendering.md.
#pragma once

#include <cmath>
#include <optional>

#include "eyeray/core/math.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/render/material_parameters.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/render/optics.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/render/sampling.hpp"

namespace eyeray::render {

/// A homogeneous scattering medium (coefficients per mm).
struct ScatteringMedium {
  double absorption_per_mm = 0.0;
  double scattering_per_mm = 1.0;
  double anisotropy = 0.0;  ///< Henyey-Greenstein g
  double index = 1.0;       ///< refractive index (sets the refraction at the boundary)
  double extinction_per_mm() const { return absorption_per_mm + scattering_per_mm; }
  double single_scattering_albedo() const { return scattering_per_mm / extinction_per_mm(); }
  double reduced_scattering_per_mm() const { return scattering_per_mm * (1.0 - anisotropy); }
};

/// Diffuse reflectance F_dr of the boundary seen from inside (cosine-weighted over the inside
/// hemisphere) with the coat's convention: 1 - (1 - F_avg(coat_index)) / n^2 (etendue).
double internal_diffuse_reflectance(double medium_index, double coat_index);
/// The diffusion approximation's total diffuse reflectance of a semi-infinite medium of
/// reduced single-scattering albedo a' under a boundary of internal diffuse reflectance F_dr
/// (Jensen et al. 2001, eq. 6): R_d = a'/2 (1 + exp(-4/3 A s)) exp(-s), s = sqrt(3 (1 - a')),
/// A = (1 + F_dr) / (1 - F_dr); for the light that has entered (the entry's Fresnel apart).
double diffusion_reflectance(double reduced_albedo, double internal_reflectance);
/// The reduced albedo a' in [0, 1] whose diffusion_reflectance is `target` (bisection).
double reduced_albedo_for_reflectance(double target, double internal_reflectance);

/// The sclera's medium from the scene's parameters: mu_s = mu_s' / (1 - g); mu_a as given, or
/// (absent) derived so that the diffusion reflectance of a thick medium is sclera_albedo.
ScatteringMedium sclera_medium(const MaterialParameters& materials);

/// Where a straight flight from inside the medium first meets its boundary: the surface (the
/// light can leave there; `normal` outward) or an absorbing part.
struct BoundaryCrossing {
  double distance_mm = 0.0;
  bool surface = false;
  Vec3 normal = Vec3::Zero();
};

/// The slab -thickness < z < 0 under the surface z = 0 (outside: z > 0), its floor absorbing;
/// an infinite thickness is a semi-infinite medium.
struct SlabBoundary {
  double thickness_mm = INFINITY;
  BoundaryCrossing crossing(const Vec3& p, const Vec3& w) const;
};

/// The sclera: the shell inner_radius < |x - centre| < radius (the eyeball sphere; inner
/// radius <= 0: the whole ball) outside the corneal ball; the inner sphere and the corneal
/// sphere absorb (the dark uvea; light that reaches the cornea's region is not followed).
struct ScleraShell {
  Vec3 centre = Vec3::Zero();
  double radius_mm = 12.0, inner_radius_mm = 11.4;
  Vec3 cornea_centre = Vec3::Zero();
  double cornea_radius_mm = 7.8;
  BoundaryCrossing crossing(const Vec3& p, const Vec3& w) const;
  double depth_mm(const Vec3& p) const { return radius_mm - (p - centre).norm(); }
};

/// How a walk ended: it left through the surface at `point` along `direction` (outside,
/// refracted) carrying `weight` (relative to its start), or was absorbed. `absorbed` tallies
/// the weight absorbed on the way (by the medium and the absorbing boundary), for energy
/// balance checks; `reflected` is true when the walk was reflected by the boundary after its
/// last scattering (the light path from the last scattering vertex to the outside is then not
/// a single refraction).
struct WalkEnd {
  bool exited = false;
  Vec3 point = Vec3::Zero(), direction = Vec3::Zero(), normal = Vec3::Zero();
  double weight = 0.0;
  double absorbed = 0.0;
  bool reflected = false;
  int scatterings = 0;
};

/// Russian roulette in the walk: below this weight it survives with probability weight / it.
inline constexpr double walk_roulette_weight = 0.1;
/// A guard against walks that never end (a conservative medium): absorbed after this many steps.
inline constexpr int walk_max_steps = 1000000;

/// The random walk from `p` on the surface along `w` (inside, unit), with the medium's
/// free-flight distances (exponential in mu_t), scattering weighted by the single-scattering
/// albedo and Russian roulette below walk_roulette_weight, Henyey-Greenstein directions, and at
/// the surface Fresnel reflection (probability R at the outside angle with `coat_index`; 1
/// under total internal reflection) or refraction out. `on_scatter(v, w_in, weight)` is called
/// at each scattering vertex v (w_in the propagation direction arriving there, weight the
/// walk's weight after the albedo: what the in-scattered radiance there is weighted by).
/// Random numbers from `rng` only.
template <class Boundary, class OnScatter>
WalkEnd random_walk(const ScatteringMedium& m, double coat_index, const Boundary& boundary, Vec3 p, Vec3 w,
                    core::Pcg32& rng, OnScatter&& on_scatter) {
  WalkEnd end;
  const double mu_t = m.extinction_per_mm(), albedo = m.single_scattering_albedo();
  double weight = 1.0;
  for (int step = 0; step < walk_max_steps; ++step) {
    const double flight = -std::log1p(-rng.next_double()) / mu_t;
    const BoundaryCrossing c = boundary.crossing(p, w);
    if (flight < c.distance_mm) {
      p += flight * w;
      end.absorbed += weight * (1.0 - albedo);
      weight *= albedo;
      ++end.scatterings;
      on_scatter(static_cast<const Vec3&>(p), static_cast<const Vec3&>(w), weight);
      if (weight < walk_roulette_weight) {
        if (rng.next_double() * walk_roulette_weight >= weight) return end;
        weight = walk_roulette_weight;
      }
      const Vec3 local = sample_henyey_greenstein({rng.next_double(), rng.next_double()}, m.anisotropy);
      Vec3 t, b;
      orthonormal_basis(w, t, b);
      w = (local.x() * t + local.y() * b + local.z() * w).normalized();
      end.reflected = false;
      continue;
    }
    p += c.distance_mm * w;
    if (!c.surface) {
      end.absorbed += weight;
      return end;
    }
    // At the surface from inside: refraction out (the medium's index), or reflection.
    const Vec3& n = c.normal;
    const auto out = refract(w, -n, m.index);
    const double reflectance = out ? fresnel_dielectric(out->dot(n), 1.0, coat_index) : 1.0;
    if (!out || rng.next_double() < reflectance) {
      w = reflect(w, n);
      end.reflected = true;
      continue;
    }
    end.exited = true;
    end.point = p;
    end.direction = *out;
    end.normal = n;
    end.weight = weight;
    return end;
  }
  end.absorbed += weight;
  return end;
}

/// One-sample estimate, at a scattering vertex v of the sclera's medium, of the light an LED
/// sends there through one refraction at the eyeball sphere, as the in-scattered radiance
///   int p_HG(w_in . w) exp(-mu_t |p(w) - v|) T(w) L_led dw
/// (the entry's 1 / n^2 and this n^2 cancel: the walk carries outside radiance). Manifold
/// next-event estimation as through the cornea (cornea_lighting.hpp): an LED point y drawn by
/// its solid angle from the surface point above v, mixed defensively with the LED's cap that
/// can face the eyeball; the refraction point p solved exactly (model/sphere_paths); the
/// Jacobian |dw / dA_y| by ray differentials; p -> y tested for occlusion; 0 where p lies
/// over the corneal ball or the segment v -> p leaves the medium.
double led_through_sclera(const ScleraShell& shell, const ScatteringMedium& m, double coat_index,
                          const model::Led& led, int led_index, const RayTracer& tracer, const Vec3& v,
                          const Vec3& w_in, const core::Vec2& u, const Instant* at);

}  // namespace eyeray::render
