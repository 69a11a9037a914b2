// The renderer's inert settings (scene file section `render`, overridable on the command
// line): plain values, so that scene descriptions can hold them without the renderer.
#pragma once

#include <array>
#include <cstdint>

namespace eyeray::render {

/// The ambient near-infrared light that rays leaving the scene see (mW / (sr mm^2)): a
/// radiance linear in the cosine of the ray's angle to `up_world`,
///   L(w) = nadir + (zenith - nadir) (1 + w . up) / 2,
/// uniform when the two are equal (the room's walls, ceiling and windows as one smooth sky).
/// A diffuse surface facing `up` then receives the irradiance pi (zenith 5/6 + nadir 1/6),
/// one facing the horizon pi (zenith + nadir) / 2. Black (the default): the LEDs alone.
struct Environment {
  double zenith_radiance = 0.0;
  double nadir_radiance = 0.0;
  std::array<double, 3> up_world{0.0, 1.0, 0.0};  ///< unit vector
  bool black() const { return zenith_radiance == 0.0 && nadir_radiance == 0.0; }
  bool uniform() const { return zenith_radiance == nadir_radiance; }
  /// The radiance seen along the unit direction (x, y, z).
  double radiance(double x, double y, double z) const {
    if (uniform()) return zenith_radiance;
    const double c = x * up_world[0] + y * up_world[1] + z * up_world[2];
    return nadir_radiance + (zenith_radiance - nadir_radiance) * 0.5 * (1.0 + c);
  }
  /// The mean radiance over all directions (what a white sphere reflects on average).
  double mean_radiance() const { return 0.5 * (zenith_radiance + nadir_radiance); }
};

/// Inert render settings (scene file `render`, overridable on the command line).
struct RenderSettings {
  int samples_per_pixel = 64;
  /// Of a pixel's camera samples, the first this many shade diffuse surfaces (next-event
  /// estimation, MNEE, bounces), weighted spp / this; every sample follows the specular
  /// chain to the LEDs. 0 or more than samples_per_pixel: all of them.
  int shading_samples_per_pixel = 16;
  std::uint64_t seed = 0;
  std::uint64_t image_index = 0;         ///< frame number of a sequence (a key of the streams)
  int max_bounces = 8;                   ///< diffuse bounces after the camera's specular chain
  bool depth_of_field = true;            ///< false: pinhole even when f_number > 0
  Environment environment;               ///< rays that leave the scene (scene: background_radiance or environment)
  int coverage_samples_per_axis = 8;     ///< for the label and coverage images
  /// Pixels whose whole bundle of camera rays misses the scene's bounding balls are set to
  /// the background without tracing; and with a black background, a pixel whose bundle
  /// misses the eye and the LEDs (it sees only the diffuse face) traces only its shading
  /// samples, since the others add exactly 0; and with a face and a black background, the
  /// samples that shade nothing diffuse search the eyes and LEDs first and the face only for
  /// whether it lies before them (any-hit). All exact: the same sum, bit for bit. Off only
  /// to test exactly that.
  bool skip_empty_pixels = true;
  /// Russian roulette (on faint branches, bounces and the pupil's faint MNEE). Off only to
  /// test that it is unbiased.
  bool russian_roulette = true;
  /// The sclera's subsurface walk: next-event estimation of the LEDs at its scattering
  /// vertices. Off only to test it against the walk alone (an LED met after the walk's exit
  /// then counts in full).
  bool subsurface_next_event = true;
  /// The random numbers of the first two diffuse vertices of a camera sample (the bounce
  /// direction, the LED picked at the iris, each LED's NEE or MNEE sample) from Owen-scrambled
  /// Sobol sets of their own, one per (pixel, vertex, use), indexed by the camera sample, so
  /// that a pixel's shading samples are stratified in each of them as in the pixel and the
  /// lens ("padding"); false: from the sample's PCG32 stream, as before (to measure the gain,
  /// and to test the two against each other).
  bool padded_sobol = true;
  /// Directions of the bounce at a camera sample's first diffuse vertex (each weighted 1 / B):
  /// the indirect light carries nearly all of a typical skin, sclera or iris pixel's Monte
  /// Carlo noise, and B branches cost far less than B times the samples.
  int first_bounce_branches = 1;
  /// Light branches of each of those bounces (L): L bounce directions (each weighted 1 / L) of
  /// which every one gathers the light at its next diffuse vertex (the LEDs by next-event
  /// estimation, the environment, an LED met with MIS) and only one goes on beyond it, its
  /// continuation weighted L, so that the deeper bounces stay unbiased: the first bounce's
  /// light at L bounce rays and L times that vertex's shadow rays, not L whole paths
  /// (docs/rendering.md, "Branched path tracing").
  int first_bounce_light_branches = 1;
  /// Every camera sample, not only the shading ones, estimates the LEDs' direct light (NEE) at
  /// the first diffuse vertex outside the eye (skin, hair, the sclera), weighted 1 instead of
  /// spp / K; the bounce stays the shading samples'. The direct light's noise is then that of
  /// spp samples: at lashes' shadows and the skin's edges, where a pixel's 16 shading samples
  /// straddle a shadow, it is most of a region's RMS noise. The iris and the pupil keep K.
  bool direct_light_every_sample = false;
  /// The same at the iris: every camera sample whose specular chain reaches the iris
  /// estimates its LEDs' direct light through the cornea (manifold NEE, with the relief's
  /// masking and shadowing) with weight 1; the bounce stays the shading samples'. The iris's
  /// relief varies within a pixel (7.8 um cells, pixels of some 40 um), so its pixel integral
  /// needs more positions than the K shading samples give.
  bool iris_direct_light_every_sample = true;
};

}  // namespace eyeray::render
