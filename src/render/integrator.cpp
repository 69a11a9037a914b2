// The radiance path tracer (see integrator.hpp and docs/rendering.md).
//
// Radiance bookkeeping across the cornea (Veach 1997, sec. 5.2): radiance divided by n^2 is
// conserved along a refracted ray, so a camera path entering the eye (index 1 -> n) carries
// T / n^2 and one leaving it n^2 T; light inside the eye is computed as radiance in the
// aqueous (MNEE returns the irradiance there, with its n^2). The corneal reflectance is that
// of the tear film (materials.hpp), evaluated at the outside angle in both directions so that
// transmission is reciprocal; the refracted directions follow the eye's geometric index.
//
// Which estimator counts which light path (no path is counted twice):
// - an LED seen along the camera's specular chain (directly, as a corneal glint, as a
//   highlight on the sclera's coat, through the cornea's rim): by the chain;
// - an LED lighting a diffuse point outside the eye (sclera) directly: next-event estimation
//   by the LED's solid angle, combined by MIS with BSDF sampling (weight 1 when no bounce
//   follows, since BSDF sampling then cannot find it);
// - an LED lighting a diffuse point inside the cornea (iris) through one refraction:
//   MNEE only;
// - an LED in the pupil's blur cone (the fundus's reflection, shade_pupil): by the exact
//   overlap of the cone with the LED's cap; the cone's traced direction counts no LED;
// - not counted: a path from a diffuse point that meets an LED after any other specular
//   chain: an LED reflected by the cornea or by the sclera's coat onto a diffuse surface,
//   light through both walls of the cornea, light internally reflected in the cornea. These
//   caustics, each a few per cent of the direct light at most and far less on average,
//   are found by unidirectional path tracing only by chance (fireflies); see
//   docs/rendering.md.
// - the tear meniscus (a thin dielectric of the face): an LED seen in its mirror along the
//   camera's chain, like a corneal glint; LED light reflected by it onto a diffuse surface is
//   not counted (a caustic as above). Shadow rays pass through it, so the light it transmits
//   to what lies beneath is NEE's (without its ~2 % Fresnel loss).
#include "eyeray/render/integrator.hpp"

#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "eyeray/core/sobol.hpp"
#include "eyeray/render/cornea_lighting.hpp"
#include "eyeray/render/fundus.hpp"
#include "eyeray/render/optics.hpp"
#include "eyeray/render/sampling.hpp"

namespace eyeray::render {
namespace {

using core::Vec2;
using core::Vec3;

Vec3 to_world(const Vec3& local, const Vec3& n) {
  Vec3 t, b;
  orthonormal_basis(n, t, b);
  return unit(local.x() * t + local.y() * b + local.z() * n);
}

/// How far off a triangle or curve hit the next rays start (mm). Embree meets them in single
/// precision, so the hit point is off the surface by some float roundings of the larger of
/// its coordinates and its distance along the ray (Woop et al. 2013's error bounds are a few
/// ulps): 16 of them, 2^-20 relative, and never less than 0.1 um. Near the origin (a near-eye
/// scene: coordinates and distances of tens of mm) that is the 0.1 um floor; a camera 1 m
/// away needs 1 um, one at 100 m 0.1 mm.
double mesh_spawn_offset_mm(const SurfaceHit& hit) {
  const double scale = hit.point.cwiseAbs().maxCoeff() + std::abs(hit.t);
  return std::max(1e-4, std::ldexp(scale, -20));
}

double power_heuristic(double pdf_a, double pdf_b) {
  const double a2 = pdf_a * pdf_a;
  return a2 / (a2 + pdf_b * pdf_b);
}

constexpr int max_splits = 3;   // two-way splits along the camera's specular chain
constexpr double faint_throughput = 0.1;   // roulette on branches fainter than this
constexpr double faint_direct = 0.05;      // ... on direct light reflected fainter than this
constexpr double bounce_throughput = 0.15;  // ... and on bounces carrying less than this
constexpr int max_events = 64;  // a guard against endless internal reflection

}  // namespace

namespace {
/// Diffuse vertices (the first, and the one after its bounce) whose random numbers come from
/// padded Owen-Sobol sets (settings.padded_sobol); and the uses at each vertex: the bounce
/// direction, the iris's LED pick, then one per LED (NEE or MNEE).
constexpr int padded_vertices = 2;
enum PaddedUse : int { use_bounce = 0, use_led_pick = 1, use_led = 2 };
/// A camera sample's padded sets: keyed by the pixel's set key and index, point
/// `sample_index` of each; unused when `on` is false.
struct PaddedSets {
  bool on = false;
  std::uint64_t set_key = 0, pixel_index = 0;
  std::uint32_t sample_index = 0;
};
}  // namespace

struct Integrator::PixelCache {
  std::vector<CorneaSamplingPoint> cornea_sampling;  // per LED, for first diffuse vertices
  std::vector<double> led_irradiance;  // per LED, MNEE at the pixel's first iris vertex (< 0: none yet)
  int eye = -1;  // the eye whose iris the cache holds (the first one met); other eyes do without
  Vec3 axis = Vec3::Zero();  // in motion: that eye's optical axis when the cache was filled
};

struct Integrator::PathState {
  PixelCache* cache = nullptr;          // shared by the samples of one pixel (or none)
  bool shade_diffuse = true;            // this camera sample shades diffuse surfaces
  bool direct_only = false;             // ... or only the LEDs' direct light outside the eye (direct_light_every_sample)
  double shading_weight = 1.0;          // spp / shading samples, applied at the first diffuse vertex
  double roulette_scale = 1.0;          // the shading weight once applied: roulette compares beta / it
  bool inside = false;                  // in the eye's medium (index n)
  bool camera_chain = true;             // only specular events since the camera
  bool specular_since_diffuse = false;  // a specular event since the last diffuse vertex
  double last_bsdf_pdf = 0.0;           // solid-angle pdf of the last diffuse sample
  bool led_not_sampled = false;         // an LED met now was sampled by no NEE: counted in full
  const Instant* instant = nullptr;     // in motion: the sample's moment (eyes' poses, key time)
  const model::Eye* const* eyes = nullptr;       // in motion: the eyes at it
  const model::RigidDisplacement* head = nullptr;  // in motion: the head's displacement since t = 0
  Vec3 last_point = Vec3::Zero();       // the last diffuse vertex
  double path_mm = 0.0;                 // distance travelled since the camera or the last diffuse vertex
  bool entered_cornea = false;          // the path entered a cornea from the air since then: where, how
  Vec3 entry_point = Vec3::Zero();      // ... the point on the cornea
  Vec3 entry_direction = Vec3::Zero();  // ... the direction in the air before it
  double entry_path_mm = 0.0;           // ... and the distance travelled to it
  int bounces = 0;                      // diffuse vertices so far
  int splits = 0;
  int events = 0;
  PaddedSets padded;                    // the camera sample's padded Owen-Sobol sets
  // A light branch of the first bounce (bounce_branch, light_branch_goes_on): at its next
  // diffuse vertex, after that vertex's direct light, it stops (light_only) or goes on with
  // its throughput times continuation_gain, the padded point of its bounce there being
  // continuation_index.
  bool light_branch = false;
  bool light_only = false;
  double continuation_gain = 1.0;
  std::uint32_t continuation_index = 0;
};

namespace {
/// Branch k of the B L of a first diffuse vertex's bounce (B full branches, each of L light
/// branches): its throughput is 1 / (B L) of the vertex's (roulette compares it with the scale
/// divided alike), and with padded sets its points are index s B L + k of each set (s the
/// camera sample), so that a pixel's K shading samples draw the first K B L points, a net
/// again. B L = 1: the state itself.
///
/// Light branches (L > 1): of full branch f's L branches (k = f L + j), the one with
/// j = s mod L goes on beyond its next diffuse vertex, the others stop there after its direct
/// light (light_branch_goes_on). Split each branch's estimate at that point into D (what
/// comes before: the environment or an LED met, a specular chain, that vertex's NEE or MNEE)
/// and C (the continuation): the L branches give (1 / L) sum_j D_j + (1 / L) L C_c, whose
/// expectation is E[D] + E[C], the one branch's (the branches' numbers are each uniform, and
/// c is fixed by s). The continuing branch's bounce there takes point s B + f of that
/// vertex's bounce set, so that those K B directions are a net too.
template <class State>
State bounce_branch(const State& st, int k, int full, int light) {
  State branch = st;
  const int total = full * light;
  if (total == 1) return branch;
  const std::uint32_t s = st.padded.sample_index;
  branch.roulette_scale = st.roulette_scale / total;
  branch.padded.sample_index = s * static_cast<std::uint32_t>(total) + static_cast<std::uint32_t>(k);
  if (light > 1) {
    branch.light_branch = true;
    branch.light_only = static_cast<std::uint32_t>(k % light) != s % static_cast<std::uint32_t>(light);
    branch.continuation_gain = light;
    branch.continuation_index = s * static_cast<std::uint32_t>(full) + static_cast<std::uint32_t>(k / light);
  }
  return branch;
}
/// Whether the path's current diffuse vertex draws from padded sets.
bool padded_at(const PaddedSets& sets, int bounces) { return sets.on && bounces < padded_vertices; }
/// The 2-D point for `use` there: point sample_index of the set of (pixel, vertex, use)
/// (pairs 0 and 1 are the pixel's and the lens's). Each point of an Owen-scrambled set is
/// uniform on [0, 1)^2, so it replaces two numbers of the PCG32 stream without bias; the
/// padded sets stratify a pixel's shading samples (indices 0 .. K - 1, a (0, m, 2)-net for
/// K = 2^m) in each use, independently of the others and of the pixel and lens.
Vec2 padded_point(const PaddedSets& sets, int bounces, int use, std::size_t led_count) {
  const std::uint64_t pair = 2 + static_cast<std::uint64_t>(bounces) * (use_led + led_count) + use;
  return core::OwenSobol2D(sets.set_key, sets.pixel_index, pair).at(sets.sample_index);
}
}  // namespace

namespace {
/// The coated diffuse materials, by surface (none for the other shadings).
std::array<std::optional<CoatedDiffuse>, surface_count> coated_materials(const MaterialParameters& materials) {
  std::array<std::optional<CoatedDiffuse>, surface_count> out;
  for (const SurfaceRow& row : surface_rows)
    if (row.shading == Shading::coated_diffuse)
      out[static_cast<std::size_t>(row.surface)].emplace(
          materials.*row.albedo, row.coat == Coat::tear_film ? materials.tear_film_index : 1.0);
  return out;
}
}  // namespace

Integrator::Integrator(const model::Camera& camera, const model::Eye& eye,
                       const std::vector<model::Led>& leds, const RayTracer& tracer,
                       const MaterialParameters& materials, const RenderSettings& settings)
    : Integrator(camera, std::vector<const model::Eye*>{&eye}, leds, tracer, materials, settings) {}

Integrator::Integrator(const model::Camera& camera, const std::vector<const model::Eye*>& eyes,
                       const std::vector<model::Led>& leds, const RayTracer& tracer,
                       const MaterialParameters& materials, const RenderSettings& settings)
    : Integrator(camera, eyes, leds, tracer, materials, settings, nullptr) {}

Integrator::Integrator(const model::Camera& camera, const std::vector<const model::Eye*>& eyes,
                       const std::vector<model::Led>& leds, const RayTracer& tracer,
                       const MaterialParameters& materials, const RenderSettings& settings,
                       const ExposureMotion* motion)
    : camera_(camera),
      eyes_(eyes),
      leds_(leds),
      tracer_(tracer),
      materials_(materials),
      settings_(settings),
      coated_(coated_materials(materials)),
      sclera_medium_(materials.sclera_scattering.enabled ? std::optional(sclera_medium(materials)) : std::nullopt),
      skin_detail_(materials.skin_detail, eyes.front()->rotation_world_from_head()) {
  // Each eye its own procedural iris and conjunctival vessels: the first from
  // iris_texture_seed and vessel_seed, the others from seeds mixed from them (an iris or
  // sclera image is shared).
  for (std::size_t k = 0; k < eyes_.size(); ++k) {
    MaterialParameters m = materials;
    if (k > 0) {
      m.iris_texture_seed = core::mix64(materials.iris_texture_seed + 0x9e3779b97f4a7c15ull * k);
      m.conjunctiva.vessel_seed = core::mix64(materials.conjunctiva.vessel_seed + 0x9e3779b97f4a7c15ull * k);
    }
    iris_textures_.emplace_back(m);
    sclera_textures_.emplace_back(m, eyes_[k]->geometry());
  }
  if (sclera_medium_ && sclera_textures_.front().has_image())
    throw std::invalid_argument("Integrator: the sclera's image is not supported with its subsurface scattering");
  // The relief of each procedural iris (its generator lives in the texture, which stays put).
  for (const IrisTexture& texture : iris_textures_) {
    iris_reliefs_.emplace_back();
    if (materials.iris_relief && materials.iris_relief_mm > 0.0 && texture.procedural())
      iris_reliefs_.back().emplace(*texture.procedural(), materials.iris_relief_mm);
  }
  // (Not when every sample shades the face's direct light.)
  face_first_test_ = settings.skip_empty_pixels && settings.environment.black() && tracer.has_face() &&
                     !settings.direct_light_every_sample;
  motion_ = motion;
  if (motion_ && (!motion_->pose_at || !(motion_->exposure_ms >= 0.0) || !(motion_->row_time_ms >= 0.0)))
    throw std::invalid_argument("Integrator: an exposure motion needs its poses and non-negative times");
}

bool Integrator::light_branch_goes_on(double& beta, PathState& st) {
  if (!st.light_branch) return true;
  st.light_branch = false;
  if (st.light_only) return false;
  beta *= st.continuation_gain;
  st.roulette_scale *= st.continuation_gain;
  st.padded.sample_index = st.continuation_index;
  return true;
}

double Integrator::trace(Vec3 origin, Vec3 d, double beta, PathState st, core::Pcg32& rng) const {
  // Every eye of a scene has the same geometry (one eye, or a head's two): its index.
  const double n_eye = eyes_.front()->geometry().cornea_refractive_index;
  double radiance = 0.0;
  for (; st.events < max_events; ++st.events) {
    if (beta == 0.0) return radiance;
    std::optional<SurfaceHit> hit;
    if (face_first_test_ && !st.shade_diffuse && !st.direct_only && !st.inside) {
      // A sample that shades nothing diffuse gains only from the eyes and the LEDs: the face
      // (uncoated skin and hair) and the black background give it exactly 0. So the eyes and
      // LEDs alone are searched first (a few primitives), and the face only for whether it
      // lies before their hit (an any-hit query): exactly the outcome of the full search.
      // (With a face only, and a black background; part of skip_empty_pixels.)
      // A tear meniscus is the face's one specular surface: its own scene is searched too,
      // up to the eyes' hit, and the occlusion query (which passes through it) only up to
      // the nearer of the two.
      hit = tracer_.intersect_eyes_and_leds(origin, d, 1e-7, 1e30, st.instant);
      if (tracer_.has_specular_face())
        if (auto m = tracer_.intersect_specular_face(origin, d, 1e-7, hit ? hit->t : 1e30, st.instant)) hit = m;
      if (!hit || tracer_.occluded(origin, d, 1e-7, hit->t, st.instant)) return radiance;
    } else {
      hit = tracer_.intersect(origin, d, 1e-7, 1e30, st.instant);
    }
    if (!hit) {
      // Inside the eye every ray meets a surface; outside, it sees the environment.
      if (!st.inside) radiance += beta * settings_.environment.radiance(d.x(), d.y(), d.z());
      return radiance;
    }
    st.path_mm += hit->t;
    const double d_dot_n = d.dot(hit->normal);
    const SurfaceRow& row = surface_row(hit->surface);
    if (row.dark_behind && d_dot_n > 0.0) return radiance;  // the eye's dark interior
    switch (row.shading) {
      case Shading::emitter: {
        const double emitted = led_radiance(leds_[hit->led_index], -d);
        if (st.camera_chain || st.led_not_sampled) {
          radiance += beta * emitted;
        } else if (!st.specular_since_diffuse && st.last_bsdf_pdf > 0.0) {
          // Found by BSDF sampling from a diffuse point; next-event estimation samples the
          // same LED by its solid angle there.
          const model::Led& led = leds_[hit->led_index];
          const double dist = (led.position_world() - st.last_point).norm();
          const double sin_max = led.parameters().radius_mm / dist;
          const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
          const double light_pdf = 1.0 / (2.0 * core::pi * (1.0 - cos_max));
          radiance += beta * power_heuristic(st.last_bsdf_pdf, light_pdf) * emitted;
        }
        return radiance;
      }
      case Shading::coated_diffuse:
        return radiance + shade_coated_diffuse(*hit, row, d, beta, st, rng);
      case Shading::through_cornea:
        return radiance + shade_through_cornea(*hit, row, d, beta, st, rng);
      case Shading::fundus:
        return radiance + shade_pupil(*hit, beta, st, rng);
      case Shading::thin_dielectric: {
        // The tear meniscus (docs/rendering.md#tear-meniscus). Leaving it (its contact
        // surfaces on the eye and the lid, or the free surface from inside): passed through.
        const Vec3& ng = hit->geometric_normal;  // out of the fluid
        const double offset = mesh_spawn_offset_mm(*hit);
        if (d.dot(ng) >= 0.0) {
          origin = hit->point + offset * d;
          continue;
        }
        // From the air: a smooth dielectric at the tear film's index, about the interpolated
        // (parametric) normal; the transmitted part goes straight on (a thin layer).
        Vec3 n = hit->normal;
        if (d.dot(n) >= 0.0) n = ng;
        Vec3 reflected = reflect(d, n);
        if (reflected.dot(ng) <= 0.0) reflected = reflect(d, ng);  // not into the strip
        const double f = fresnel_dielectric(-d.dot(n), 1.0, materials_.tear_film_index);
        const Vec3 above = hit->point + offset * ng;
        const Vec3 below = hit->point + offset * d;
        if (st.camera_chain && st.splits < max_splits) {
          PathState both = st;
          both.led_not_sampled = false;
          ++both.splits;
          ++both.events;
          radiance += trace(above, reflected, beta * f, both, rng);
          return radiance + trace(below, d, beta * (1.0 - f), both, rng);
        }
        if (rng.next_double() < f) {
          // Reflected (an LED met next is not counted after a diffuse vertex: NEE does not
          // sample the meniscus's mirror, see the header).
          if (!st.camera_chain) st.specular_since_diffuse = true;
          st.led_not_sampled = false;
          d = reflected;
          origin = above;
        } else {
          origin = below;  // transmitted: the path's state unchanged, as the shadow rays see it
        }
        continue;
      }
      case Shading::dielectric: {
        const Vec3& n = hit->normal;  // outward
        const Vec3 reflected = reflect(d, n);
        if (d_dot_n < 0.0) {
          // From the air: reflect (tear film) or refract into the eye.
          const double f = fresnel_dielectric(-d_dot_n, 1.0, materials_.tear_film_index);
          const auto refracted = refract(d, n, 1.0 / n_eye);
          // Where the pupil's blur cone will have its apex (shade_pupil).
          st.entered_cornea = true;
          st.entry_point = hit->point;
          st.entry_direction = d;
          st.entry_path_mm = st.path_mm;
          if (st.camera_chain && st.splits < max_splits) {
            PathState both = st;
            both.led_not_sampled = false;
            ++both.splits;
            ++both.events;
            radiance += trace(hit->point, reflected, beta * f, both, rng);
            // Traced for every sample: a ray near the corneal rim can cross the cap and leave
            // through the cornea again without meeting the iris (the background or an LED seen
            // through the cornea's edge); iris and pupil return 0 for non-shading samples.
            if (!refracted) return radiance;
            both.inside = true;
            return radiance + trace(hit->point, *refracted, beta * (1.0 - f) / (n_eye * n_eye), both, rng);
          }
          if (!st.camera_chain) st.specular_since_diffuse = true;
          st.led_not_sampled = false;
          if (!refracted || rng.next_double() < f) {
            d = reflected;
          } else {
            d = *refracted;
            beta /= n_eye * n_eye;
            st.inside = true;
          }
        } else {
          // From inside: total internal reflection, or the tear film's Fresnel split at the
          // outside angle; leaving the eye carries n^2.
          const auto refracted = refract(d, -n, n_eye);
          const double f = refracted ? fresnel_dielectric(refracted->dot(n), 1.0, materials_.tear_film_index) : 1.0;
          if (!st.camera_chain) st.specular_since_diffuse = true;
          st.led_not_sampled = false;
          if (!refracted || rng.next_double() < f) {
            d = reflected;
          } else {
            d = *refracted;
            beta *= n_eye * n_eye;
            st.inside = false;
          }
        }
        origin = hit->point;
        continue;
      }
    }
  }
  return radiance;
}

/// Russian roulette on faint branches (e.g. the sclera seen in the cornea's 2 % mirror): a
/// path whose throughput is below `floor` survives with probability beta / floor and then
/// carries `floor` (unbiased). Returns false when the path is terminated.
static bool roulette_faint(double& beta, double floor, core::Pcg32& rng) {
  if (beta >= floor || floor <= 0.0) return true;
  if (rng.next_double() * floor >= beta) return false;
  beta = floor;
  return true;
}

/// Russian roulette before a diffuse bounce, by throughput (Pharr et al., PBRT 4th ed.,
/// sec. 13.1.1): the path goes on with probability clamp(beta / (0.15 scale), 0.05, 1) and
/// then carries beta / probability.
static bool roulette_bounce(double& beta, double scale, core::Pcg32& rng) {
  if (scale <= 0.0) return true;  // roulette off
  const double survive = std::clamp(beta / (bounce_throughput * scale), 0.05, 1.0);
  if (survive >= 1.0) return true;
  if (rng.next_double() >= survive) return false;
  beta /= survive;
  return true;
}

double Integrator::shade_coated_diffuse(const SurfaceHit& hit_in, const SurfaceRow& row, const Vec3& d, double beta,
                                        PathState st, core::Pcg32& rng) const {
  const CoatedDiffuse& untextured = *coated_[static_cast<std::size_t>(row.surface)];
  // A textured surface (the sclera with its image) has its own albedo at each point.
  std::optional<CoatedDiffuse> textured;
  // (Only an eye's surface is textured: hit_in.eye_index names its eye.)
  // A camera sample that shades only the LEDs' direct light does so at the first diffuse
  // vertex of its specular chain (RenderSettings::direct_light_every_sample).
  const bool direct_here = st.shade_diffuse || (st.direct_only && st.camera_chain);
  if (row.textured && direct_here && !sclera_textures_[hit_in.eye_index].uniform()) {
    const model::Eye& eye = st.eyes ? *st.eyes[hit_in.eye_index] : *eyes_[hit_in.eye_index];
    textured = untextured.textured(sclera_textures_[hit_in.eye_index].relative_reflectance(eye.to_eye(hit_in.point)));
  }
  const CoatedDiffuse& material = textured ? *textured : untextured;
  // Without a coat (skin, hair) a sample that shades nothing diffuse gets nothing here.
  if (!direct_here && material.coat_index() == 1.0) return 0.0;
  // Skin and hair (single-precision triangles and curves) spawn their rays a little off the
  // surface, on the side the ray came from; the eye's analytic surfaces are exact and need no
  // offset.
  SurfaceHit offset_hit;
  const SurfaceHit* hit_ptr = &hit_in;
  if (!analytic(row.shape)) {
    // The side the ray came from is the geometric normal's (the shading normal, averaged over
    // sharp rims, can disagree); offset along it, and bend the shading normal to that side.
    offset_hit = hit_in;
    Vec3 side = hit_in.geometric_normal;
    if (side.dot(d) > 0.0) side = -side;
    offset_hit.point += mesh_spawn_offset_mm(hit_in) * side;
    Vec3 shading = hit_in.normal;
    // Skin's pores and fine lines bend the shading normal (a bump map).
    if (row.bump) {
      if (st.head && !st.head->identity()) {
        // The detail is fixed on the skin: looked up where the point was at t = 0.
        const Vec3 start = st.head->to_start(hit_in.point);
        shading = st.head->rotation * skin_detail_.perturb(st.head->rotation.transpose() * shading, start);
      } else {
        shading = skin_detail_.perturb(shading, hit_in.point);
      }
    }
    if (shading.dot(side) <= 0.0) shading = side;
    offset_hit.normal = shading;
    hit_ptr = &offset_hit;
  }
  const SurfaceHit& hit = *hit_ptr;
  if (!roulette_faint(beta, roulette_on() * faint_throughput * st.roulette_scale, rng)) return 0.0;
  const Vec3& n = hit.normal;
  const double cos_i = std::max(1e-12, -d.dot(n));
  const double f = material.specular_reflectance(cos_i);
  double radiance = 0.0;
  // The coat's mirror reflection: split along the camera chain, otherwise chosen with
  // probability F (weight 1), the diffuse lobe with 1 - F (weights divided by 1 - F).
  double diffuse_scale = 1.0;
  PathState spec = st;
  ++spec.events;
  if (!st.camera_chain) spec.specular_since_diffuse = true;
  spec.led_not_sampled = false;
  if (f == 0.0) {
    // No coat (skin): nothing to reflect.
  } else if (st.camera_chain && st.splits < max_splits) {
    ++spec.splits;
    radiance += trace(hit.point, reflect(d, n), beta * f, spec, rng);
  } else if (rng.next_double() < f) {
    return trace(hit.point, reflect(d, n), beta, spec, rng);
  } else {
    diffuse_scale = 1.0 / (1.0 - f);
  }
  if (!direct_here) return radiance;
  // With direct_light_every_sample, every camera sample estimates the LEDs' direct light at its
  // first diffuse vertex (NEE weight 1: the mean over spp samples), and the shading samples alone
  // the rest (the bounce, weighted spp / K): two unbiased estimates of the two parts of the
  // pixel integral. (The MIS weights are those of one NEE and one BSDF sample as before: any
  // weights summing to 1 over the two techniques keep each part unbiased.)
  const bool direct_all = st.camera_chain && settings_.direct_light_every_sample;
  if (st.camera_chain) st.roulette_scale = st.shading_weight;
  double beta_d = beta * diffuse_scale * (st.camera_chain ? st.shading_weight : 1.0);
  const double beta_direct = direct_all ? beta * diffuse_scale : beta_d;
  // The sclera as a scattering medium: what the coat transmits walks in it. The conjunctiva's
  // layer (vessels, limbal band) is applied at the entry point for both of its passes: the
  // walk's lateral spread (a transport mean free path, ~0.2 mm) does not reach it. (Its
  // direct light is the walk's: the shading samples' alone.)
  if (sclera_medium_ && row.surface == Surface::sclera) {
    if (!st.shade_diffuse) return radiance;
    const model::Eye& eye = st.eyes ? *st.eyes[hit.eye_index] : *eyes_[hit.eye_index];
    const ScleraTexture& layer_texture = sclera_textures_[hit.eye_index];
    const double layer = layer_texture.uniform() ? 1.0 : layer_texture.relative_reflectance(eye.to_eye(hit.point));
    return radiance + shade_subsurface(hit, d, beta_d * (1.0 - f) * layer, st, rng);
  }

  // Next-event estimation: each LED by the solid angle of its sphere, MIS with the BSDF.
  const bool padded = padded_at(st.padded, st.bounces);
  const bool bounce_follows = st.bounces + 1 <= settings_.max_bounces;
  for (std::size_t j = 0; j < leds_.size(); ++j) {
    const model::Led& led = leds_[j];
    const Vec2 u = padded ? padded_point(st.padded, st.bounces, use_led + static_cast<int>(j), leds_.size())
                          : Vec2(rng.next_double(), rng.next_double());
    const SphereDirection s = sample_sphere_solid_angle(hit.point, led.position_world(), led.parameters().radius_mm, u);
    const double cos_o = s.direction.dot(n);
    if (cos_o <= 0.0) continue;
    // Visible when nothing lies before the LED's sphere along the sampled direction (an
    // any-hit query, cheaper than the nearest hit).
    const auto t_led = core::first_sphere_hit(hit.point, s.direction, led.position_world(), led.parameters().radius_mm);
    if (!t_led || tracer_.occluded(hit.point, s.direction, 1e-7, *t_led * (1.0 - 1e-9), st.instant)) continue;
    const double emitted = led_radiance(led, -s.direction);
    // MIS with BSDF sampling, which can find the LED only when a bounce follows.
    const double bsdf_pdf = cosine_hemisphere_pdf(cos_o);
    const double mis = bounce_follows ? power_heuristic(s.pdf, bsdf_pdf) : 1.0;
    radiance += beta_direct * material.diffuse_brdf_from_reflectance(f, cos_o) * cos_o * emitted / s.pdf * mis;
  }
  if (!st.shade_diffuse) return radiance;  // a sample of the direct light only

  // Continue with a cosine-weighted diffuse bounce (Russian roulette after two).
  if (st.bounces + 1 > settings_.max_bounces) return radiance;
  if (!light_branch_goes_on(beta_d, st)) return radiance;
  const int full = st.camera_chain ? first_bounce_branches() : 1;
  const int light = st.camera_chain ? first_bounce_light_branches() : 1;
  for (int k = 0; k < full * light; ++k) {
    const PathState branch = bounce_branch(st, k, full, light);
    const Vec2 u_bounce = padded ? padded_point(branch.padded, st.bounces, use_bounce, leds_.size())
                                 : Vec2{rng.next_double(), rng.next_double()};
    const Vec3 local = sample_cosine_hemisphere(u_bounce);
    double next_beta = beta_d * material.diffuse_brdf_from_reflectance(f, local.z()) * core::pi / (full * light);
    if (!roulette_bounce(next_beta, roulette_on() * branch.roulette_scale, rng)) continue;
    radiance += diffuse_bounce(hit.point, n, local, next_beta, branch, false, rng);
  }
  return radiance;
}

double Integrator::shade_subsurface(const SurfaceHit& hit, const Vec3& d, double beta, PathState st,
                                    core::Pcg32& rng) const {
  const ScatteringMedium& medium = *sclera_medium_;
  const model::Eye& eye = st.eyes ? *st.eyes[hit.eye_index] : *eyes_[hit.eye_index];
  const auto& g = eye.geometry();
  const double coat_index = materials_.tear_film_index;
  const ScleraShell shell{eye.eyeball_centre_world(), g.eyeball_radius_mm,
                          g.eyeball_radius_mm - materials_.sclera_scattering.thickness_mm, eye.cornea_centre_world(),
                          g.cornea_radius_mm};
  const Vec3& n = hit.normal;
  // Into the medium by Snell's law at its index (from air: always refracts). Radiance / n^2
  // entering and n^2 leaving cancel: the walk carries the outside radiance's scale.
  const auto inward = refract(d, n, 1.0 / medium.index);
  if (!inward) return 0.0;
  const bool next_event = settings_.subsurface_next_event;
  double radiance = 0.0;
  // The LEDs at each scattering vertex, by manifold NEE through the surface; evaluated with
  // probability min(1, exp(1 - mu_t depth)) and weighted by its inverse (its value falls at
  // least as exp(-mu_t depth): unbiased, and deep vertices rarely pay for it).
  const double mu_t = medium.extinction_per_mm();
  auto at_scatter = [&](const Vec3& v, const Vec3& w_in, double weight) {
    if (!next_event || leds_.empty()) return;
    const double q = std::min(1.0, std::exp(1.0 - mu_t * shell.depth_mm(v)));
    if (q < 1.0 && rng.next_double() >= q) return;
    for (std::size_t j = 0; j < leds_.size(); ++j) {
      const Vec2 u(rng.next_double(), rng.next_double());
      radiance += beta * weight / q *
                  led_through_sclera(shell, medium, coat_index, leds_[j], static_cast<int>(j), tracer_, v, w_in, u,
                                     st.instant);
    }
  };
  const WalkEnd end = random_walk(medium, coat_index, shell, hit.point, *inward, rng, at_scatter);
  // The path goes on from where the walk left, as from a diffuse vertex.
  if (!end.exited || st.bounces + 1 > settings_.max_bounces) return radiance;
  double next_beta = beta * end.weight;
  if (!light_branch_goes_on(next_beta, st)) return radiance;
  if (!roulette_bounce(next_beta, roulette_on() * st.roulette_scale, rng)) return radiance;
  PathState next = st;
  next.camera_chain = false;
  // An LED met straight after a single refraction out of the last scattering vertex was
  // sampled by the NEE there; after a reflection at the surface (or without NEE) it was not.
  next.led_not_sampled = end.reflected || !next_event;
  next.specular_since_diffuse = !next.led_not_sampled;
  next.last_bsdf_pdf = 0.0;
  next.last_point = end.point;
  next.inside = false;
  next.path_mm = 0.0;
  next.entered_cornea = false;
  ++next.bounces;
  ++next.events;
  return radiance + trace(end.point, end.direction, next_beta, next, rng);
}

double Integrator::shade_through_cornea(const SurfaceHit& hit, const SurfaceRow& row, const Vec3& d, double beta,
                                        PathState st, core::Pcg32& rng) const {
  const bool first_diffuse = st.camera_chain;
  // With iris_direct_light_every_sample every camera sample estimates the direct light here
  // with weight 1 (the mean over spp samples), the shading samples alone the bounce with
  // weight spp / K: two unbiased estimates of the two parts of the pixel integral.
  const bool direct_every = first_diffuse && settings_.iris_direct_light_every_sample;
  if (!st.shade_diffuse && !direct_every) return 0.0;
  if (first_diffuse && !direct_every) {
    beta *= st.shading_weight;
    st.roulette_scale = st.shading_weight;
  }
  if (!roulette_faint(beta, roulette_on() * faint_throughput * st.roulette_scale, rng)) return 0.0;
  const model::Eye& eye = st.eyes ? *st.eyes[hit.eye_index] : *eyes_[hit.eye_index];
  const auto& g = eye.geometry();
  const Vec3& n_plane = hit.normal;  // towards the cornea
  Vec3 n = n_plane;                   // the shading normal
  double albedo = materials_.*row.albedo;
  // The iris's relief (iris_relief.hpp): the relief's normal shades, the point's projected-area
  // weight and masking along the view scale what it reflects, and its shadowing gates the
  // light through the cornea.
  const IrisRelief* relief = nullptr;
  IrisReliefFrame relief_frame;
  double x_eye = 0.0, y_eye = 0.0, h0_mm = 0.0;
  if (row.textured) {
    const Vec3 p_eye = eye.to_eye(hit.point);
    const double s = iris_texture_radius(hit.iris_radius_mm, g.pupil_radius_mm, g.iris_radius_mm);
    albedo = std::min(1.0, albedo * iris_textures_[hit.eye_index].relative_reflectance(
                                        s, std::atan2(p_eye.y(), p_eye.x())));
    relief = iris_relief(hit.eye_index);
    if (relief) {
      x_eye = p_eye.x();
      y_eye = p_eye.y();
      relief_frame = relief->frame(g.pupil_radius_mm, g.iris_radius_mm);
      const IrisRelief::Sample at = relief->sample(x_eye, y_eye, relief_frame);
      h0_mm = at.height_mm;
      const Vec2& gradient = at.gradient;
      const Vec3 w_o = eye.rotation_world_from_eye().transpose() * (-d);
      const double weight = relief->view_weight(x_eye, y_eye, h0_mm, gradient, w_o, relief_frame);
      if (weight == 0.0) return 0.0;  // faces away, or hidden by the relief
      beta *= weight;
      n = eye.direction_to_world(IrisRelief::normal(gradient));
    }
  }
  double radiance = 0.0;
  // The LEDs through the cornea: manifold next-event estimation, itself subject to roulette
  // where the reflected light is faint (a dark iris): evaluated with probability q and
  // weighted 1 / q.
  double direct_weight = beta;
  const double q_direct = settings_.russian_roulette
                              ? std::min(1.0, beta * albedo / (faint_direct * st.roulette_scale))
                              : 1.0;
  if (q_direct < 1.0) direct_weight = rng.next_double() < q_direct ? beta / q_direct : 0.0;
  // With several LEDs, the first iris vertex of a pixel evaluates all of them and records
  // their irradiance; the pixel's later samples draw one LED j with probability
  //   p_j = (1 - delta) E_j / sum E + delta / N   (delta = 0.1, defensive: every LED keeps
  // a chance, so the estimate E_j / p_j stays unbiased where the cached values are 0),
  // which costs one MNEE connection instead of N at little extra variance, since the LEDs'
  // shares vary slowly across a pixel.
  // The pixel's cache serves the first eye whose iris it meets.
  if (st.cache && first_diffuse && st.cache->eye < 0) {
    st.cache->eye = hit.eye_index;
    st.cache->axis = eye.optical_axis_world();
  }
  // In motion, a sample whose eye has turned by more than 1 degree since the cache was
  // filled does without it: the shared sampling point and the LEDs' shares would still be
  // unbiased, but noisier (4.7 times the variance after 8 degrees, found in review).
  const bool use_cache = st.cache && st.cache->eye == hit.eye_index &&
                         (!st.eyes || st.cache->axis.dot(eye.optical_axis_world()) >= std::cos(core::deg_to_rad(1.0)));
  // MNEE of LED j: {the irradiance, the same before the relief's shadowing} (the second for the
  // pixel's shares of the LEDs, which should not hinge on one sample's shadow).
  const bool padded = padded_at(st.padded, st.bounces);
  auto mnee = [&](std::size_t j) {
    const Vec2 u = padded ? padded_point(st.padded, st.bounces, use_led + static_cast<int>(j), leds_.size())
                          : Vec2(rng.next_double(), rng.next_double());
    // At the first diffuse vertex the pixel's samples share the LED's sampling point.
    CorneaSamplingPoint* shared = first_diffuse && use_cache ? &st.cache->cornea_sampling[j] : nullptr;
    Vec3 w_x;
    const double e = irradiance_through_cornea(eye, leds_[j], static_cast<int>(j), tracer_, hit.point, n, u,
                                               materials_.tear_film_index, shared, st.instant, relief ? &w_x : nullptr);
    if (!relief || e == 0.0) return std::pair{e, e};
    const bool lit = relief->clears(x_eye, y_eye, h0_mm, eye.rotation_world_from_eye().transpose() * w_x, relief_frame);
    return std::pair{lit ? e : 0.0, e};
  };
  const std::size_t led_count = leds_.size();
  if (direct_weight > 0.0 && led_count > 0) {
    std::vector<double>* cached = first_diffuse && use_cache ? &st.cache->led_irradiance : nullptr;
    double total = 0.0;
    if (cached && led_count > 1 && (*cached)[0] >= 0.0)
      for (const double e : *cached) total += e;
    if (total > 0.0) {
      constexpr double delta = 0.1;
      const double pick =
          padded ? padded_point(st.padded, st.bounces, use_led_pick, led_count).x() : rng.next_double();
      double cumulative = 0.0;
      std::size_t j = 0;
      double p_j = 0.0;
      for (; j < led_count; ++j) {
        p_j = (1.0 - delta) * (*cached)[j] / total + delta / static_cast<double>(led_count);
        cumulative += p_j;
        if (pick < cumulative || j + 1 == led_count) break;
      }
      radiance += direct_weight * albedo / core::pi * mnee(j).first / p_j;
    } else {
      bool all_lit = true;
      for (std::size_t j = 0; j < led_count; ++j) {
        const auto [e, unshadowed] = mnee(j);
        if (cached && led_count > 1) (*cached)[j] = unshadowed;
        all_lit = all_lit && unshadowed > 0.0;
        radiance += direct_weight * albedo / core::pi * e;
      }
      // Shares are trusted only when every LED lit this sample: one that gave 0 here (a
      // defensive MNEE sample that missed, a penumbra) keeps every LED evaluated, so that no
      // pixel loses an LED to one unlucky first sample.
      if (cached && !all_lit) (*cached)[0] = -1.0;
    }
  }
  // A Lambertian bounce (roulette before the direction is drawn: its weight needs none).
  if (!st.shade_diffuse) return radiance;  // a sample of the direct light only
  if (direct_every) {
    beta *= st.shading_weight;
    st.roulette_scale *= st.shading_weight;
  }
  if (st.bounces + 1 > settings_.max_bounces || albedo == 0.0) return radiance;
  if (!light_branch_goes_on(beta, st)) return radiance;
  const int full = first_diffuse ? first_bounce_branches() : 1;
  const int light = first_diffuse ? first_bounce_light_branches() : 1;
  for (int k = 0; k < full * light; ++k) {
    const PathState branch = bounce_branch(st, k, full, light);
    double next_beta = beta * albedo / (full * light);
    if (!roulette_bounce(next_beta, roulette_on() * branch.roulette_scale, rng)) continue;
    const Vec2 u_bounce = padded ? padded_point(branch.padded, st.bounces, use_bounce, leds_.size())
                                 : Vec2{rng.next_double(), rng.next_double()};
    const Vec3 local = sample_cosine_hemisphere(u_bounce);
    // About the relief's normal a direction can point into the iris plane: into the relief
    // itself (light between its folds, not followed).
    if (relief && to_world(local, n).dot(n_plane) <= 0.0) continue;
    radiance += diffuse_bounce(hit.point, n, local, next_beta, branch, true, rng);
  }
  return radiance;
}

double Integrator::shade_pupil(const SurfaceHit& hit, double beta, PathState st, core::Pcg32& rng) const {
  // The pupil is the opening of the eye's optics: what it sends back along the path is the
  // fundus's diffuse reflection of the light the eye receives over the blur cone around the
  // path's direction out of the eye (fundus.hpp; docs/rendering.md, "The pupil"). The cone's
  // apex is where the path entered the cornea from the air.
  if (!st.shade_diffuse || !st.entered_cornea || materials_.fundus_reflectance == 0.0) return 0.0;
  if (st.camera_chain) {
    beta *= st.shading_weight;
    st.roulette_scale = st.shading_weight;
  }
  if (!roulette_faint(beta, roulette_on() * faint_throughput * st.roulette_scale, rng)) return 0.0;
  const model::Eye& eye = st.eyes ? *st.eyes[hit.eye_index] : *eyes_[hit.eye_index];
  const auto& g = eye.geometry();
  const double n_eye = g.cornea_refractive_index;
  const double r_ent = entrance_pupil_magnification(g) * g.pupil_radius_mm;
  // Radiance in the aqueous (n^2: beta carries the way out's T / n^2).
  const double gain = n_eye * n_eye * fundus_gain(materials_.fundus_reflectance, r_ent);
  const double alpha = fundus_blur_half_angle(r_ent, st.entry_path_mm, materials_.accommodation_dioptres,
                                              core::deg_to_rad(materials_.fundus_blur_deg));
  const double cone_sr = cap_solid_angle(alpha);
  const double cos_alpha = std::cos(alpha);
  const Vec3& p = st.entry_point;
  const Vec3 axis = -st.entry_direction;  // out of the eye, back along the path
  const Vec3 normal = (p - eye.cornea_centre_world()).normalized();
  Vec3 t_axis, b_axis;
  orthonormal_basis(axis, t_axis, b_axis);
  auto in_cone = [&](const Vec2& u) {
    const Vec3 l = sample_uniform_cone(u, cos_alpha);
    return unit(l.x() * t_axis + l.y() * b_axis + l.z() * axis);
  };
  auto transmission_in = [&](const Vec3& w) {
    const double c = w.dot(normal);
    return c > 0.0 ? 1.0 - fresnel_dielectric(c, 1.0, materials_.tear_film_index) : 0.0;
  };
  double radiance = 0.0;
  // The LEDs, exactly: each covers the share overlap / cone of the cone (the overlap of two
  // caps), seen through the cornea's transmission along its direction and visible along a
  // direction drawn uniformly in the overlap (rejection from the smaller cap).
  for (std::size_t j = 0; j < leds_.size(); ++j) {
    const model::Led& led = leds_[j];
    const Vec3 to_led = led.position_world() - p;
    const double dist = to_led.norm(), a = led.parameters().radius_mm;
    if (!(dist > a)) continue;
    const Vec3 w_c = to_led / dist;
    const double beta_led = std::asin(a / dist);
    const double gamma = std::acos(std::clamp(w_c.dot(axis), -1.0, 1.0));
    const double overlap = cap_overlap_solid_angle(alpha, beta_led, gamma);
    if (overlap <= 0.0) continue;
    // A direction in the overlap: drawn in the smaller cap until it lies in the other too.
    const bool led_smaller = beta_led <= alpha;
    const double cos_led = std::cos(beta_led);
    Vec3 lt, lb;
    orthonormal_basis(w_c, lt, lb);
    std::optional<Vec3> w;
    for (int tries = 0; tries < 32 && !w; ++tries) {
      const Vec2 u(rng.next_double(), rng.next_double());
      Vec3 v;
      if (led_smaller) {
        const Vec3 l = sample_uniform_cone(u, cos_led);
        v = unit(l.x() * lt + l.y() * lb + l.z() * w_c);
        if (v.dot(axis) >= cos_alpha) w = v;
      } else {
        v = in_cone(u);
        if (v.dot(w_c) >= cos_led) w = v;
      }
    }
    if (!w) w = w_c;  // an overlap below 1/32 of the smaller cap (a sliver): the centre's visibility
    const double t_in = transmission_in(*w);
    if (t_in == 0.0) continue;
    const auto t_led = core::first_sphere_hit(p, *w, led.position_world(), a);
    const double t_max = t_led ? *t_led : dist - a;
    if (tracer_.occluded(p, *w, 1e-7, t_max * (1.0 - 1e-9), st.instant)) continue;
    radiance += beta * gain * t_in * led_radiance(led, -*w) * overlap / cone_sr;
  }
  // Everything else the eye sees in the cone (the environment, the lit face, the other eye):
  // one direction uniform in the cone, traced out of the eye as a bounce; an LED it meets
  // counts nothing (counted above).
  if (st.bounces + 1 > settings_.max_bounces) return radiance;
  if (!light_branch_goes_on(beta, st)) return radiance;
  const bool padded = padded_at(st.padded, st.bounces);
  const Vec2 u_cone = padded ? padded_point(st.padded, st.bounces, use_bounce, leds_.size())
                             : Vec2{rng.next_double(), rng.next_double()};
  const Vec3 w = in_cone(u_cone);
  const double t_in = transmission_in(w);
  if (t_in == 0.0) return radiance;
  PathState next = st;
  next.camera_chain = false;
  next.specular_since_diffuse = false;
  next.last_bsdf_pdf = 0.0;
  next.led_not_sampled = false;
  next.last_point = p;
  next.inside = false;
  next.entered_cornea = false;
  next.path_mm = 0.0;
  // Roulette downstream compares the throughput with the fundus's small gain taken out.
  next.roulette_scale = st.roulette_scale * gain * t_in;
  ++next.bounces;
  ++next.events;
  return radiance + trace(p, w, beta * gain * t_in, next, rng);
}

double Integrator::diffuse_bounce(const Vec3& point, const Vec3& n, const Vec3& local, double beta,
                                  const PathState& st, bool inside, core::Pcg32& rng) const {
  PathState next = st;
  next.camera_chain = false;
  next.specular_since_diffuse = false;
  next.last_bsdf_pdf = cosine_hemisphere_pdf(local.z());
  next.led_not_sampled = false;
  next.last_point = point;
  next.inside = inside;
  next.path_mm = 0.0;
  next.entered_cornea = false;
  ++next.bounces;
  ++next.events;
  return trace(point, to_world(local, n), beta, next, rng);
}

double Integrator::radiance(const Vec3& origin, const Vec3& direction, core::Pcg32& rng) const {
  return trace(origin, direction, 1.0, PathState{}, rng);
}

double Integrator::sample_time_ms(int y, int sample, double u) const {
  if (!motion_) return 0.0;
  // The shading samples stratified over the exposure, and the others too: each group's j-th
  // sample in the j-th of its equal strata, at the pixel's offset u within them.
  const int shading = shading_samples();
  const bool shades = sample < shading;
  const int j = shades ? sample : sample - shading;
  const int n = shades ? shading : settings_.samples_per_pixel - shading;
  return y * motion_->row_time_ms + motion_->exposure_ms * ((j + u) / n);
}

int Integrator::shading_samples() const {
  const int k = settings_.shading_samples_per_pixel;
  return (k <= 0 || k > settings_.samples_per_pixel) ? settings_.samples_per_pixel : k;
}

double Integrator::pixel(int x, int y) const {
  const auto& in = camera_.intrinsics();
  const std::uint64_t pixel_index = static_cast<std::uint64_t>(y) * in.width_px + x;
  // The lens model's inverse over the pixel, interpolated biquadratically from its exact
  // values (Newton) at the 3 x 3 points {x - 0.5, x, x + 0.5} x {y - 0.5, y, y + 0.5}: the
  // interpolation error is of third order in the half-pixel, ~k / f^2 px, checked per pixel
  // to 1e-6 px between the nodes; where that fails, or a node has no inverse (beyond the
  // fold), each sample is inverted exactly.
  const PixelLensInverse lens_inverse(camera_, x, y);
  if (settings_.skip_empty_pixels && settings_.environment.uniform() &&
      pixel_bundle_misses(camera_, lens_inverse, settings_.depth_of_field, tracer_.bounding_balls())) {
    // Every sample would miss everything and return the (uniform) environment: the same sum.
    // A graded environment differs along each sample's ray: those pixels are traced.
    double sum = 0.0;
    for (int s = 0; s < settings_.samples_per_pixel; ++s) sum += settings_.environment.zenith_radiance;
    return sum / settings_.samples_per_pixel;
  }
  // Sample sets keyed by (seed, image, pixel), so that the frames of a sequence differ.
  const std::uint64_t set_key = core::mix64(settings_.seed ^ core::mix64(settings_.image_index + 0x1b873593u));
  const core::OwenSobol2D pixel_set(set_key, pixel_index, 0), lens_set(set_key, pixel_index, 1);
  const core::Pcg32::KeyPrefix stream_prefix(settings_.seed, settings_.image_index, pixel_index);
  // The first `shading` samples shade diffuse surfaces, weighted spp / shading; every
  // sample follows the specular chain to the LEDs (glints, highlights, LEDs seen directly).
  const int shading = shading_samples();
  // A pixel that can see neither the eye nor an LED sees only the diffuse face (skin and
  // hair have no specular part) or a black background: its samples beyond the shading ones
  // add exactly 0 (bit-identical to tracing them).
  int samples = settings_.samples_per_pixel;
  if (settings_.skip_empty_pixels && settings_.environment.black() && !settings_.direct_light_every_sample &&
      pixel_bundle_misses(camera_, lens_inverse, settings_.depth_of_field, tracer_.specular_bounding_balls()))
    samples = shading;
  PixelCache cache;
  cache.cornea_sampling.resize(leds_.size());
  cache.led_irradiance.assign(leds_.size(), -1.0);
  // In motion: each sample at its own time, the eyes posed there (a stream of its own, so
  // that the paths draw the same numbers as without motion).
  std::vector<model::Eye> eyes_now;
  std::array<const model::Eye*, 2> eye_pointers{};
  model::RigidDisplacement head_now;
  Instant instant;
  double time_offset = 0.0;
  if (motion_) {
    eyes_now.reserve(eyes_.size());
    core::Pcg32 time_rng(stream_prefix, 0xffffffffu);
    time_offset = time_rng.next_double();
  }
  double sum = 0.0;
  for (int s = 0; s < samples; ++s) {
    const auto index = static_cast<std::uint32_t>(s);
    const Vec2 u_pixel = pixel_set.at(index);
    const Vec2 u_lens = lens_set.at(index);
    const Vec2 p_img(x - 0.5 + u_pixel.x(), y - 0.5 + u_pixel.y());
    const auto m = lens_inverse(p_img);
    if (!m) continue;  // beyond the lens model's inverse: black
    const CameraRay ray = camera_ray_from_normalized(camera_, *m, u_lens, settings_.depth_of_field);
    core::Pcg32 rng(stream_prefix, index);
    PathState state;
    if (motion_) {
      const double t_ms = sample_time_ms(y, s, time_offset);
      eyes_now.clear();
      motion_->pose_at(t_ms, eyes_now, head_now);
      if (eyes_now.size() != eyes_.size()) throw std::logic_error("Integrator: the motion's poses lack an eye");
      instant.key_time = motion_->span_ms > 0.0 ? t_ms / motion_->span_ms : 0.0;
      instant.eye_count = static_cast<int>(eyes_now.size());
      for (std::size_t k = 0; k < eyes_now.size(); ++k) {
        instant.eyes[k] = EyePose::of(eyes_now[k]);
        eye_pointers[k] = &eyes_now[k];
      }
      state.instant = &instant;
      state.eyes = eye_pointers.data();
      state.head = &head_now;
    }
    state.cache = &cache;
    state.padded = {settings_.padded_sobol, set_key, pixel_index, index};
    state.shade_diffuse = s < shading;
    state.direct_only = !state.shade_diffuse && settings_.direct_light_every_sample;
    state.shading_weight = static_cast<double>(settings_.samples_per_pixel) / shading;
    sum += trace(ray.origin, ray.direction, 1.0, state, rng);
  }
  return sum / settings_.samples_per_pixel;
}

std::vector<float> Integrator::render(const std::function<void(int, int)>& progress) const {
  const auto& in = camera_.intrinsics();
  const int width = in.width_px, height = in.height_px;
  std::vector<float> image(static_cast<std::size_t>(width) * height, 0.0f);
  std::atomic<long> pixels_done{0};
  std::mutex progress_mutex;
  int rows_reported = 0;
  constexpr int tile = 16;
  tbb::parallel_for(tbb::blocked_range2d<int>(0, height, tile, 0, width, tile),
                    [&](const tbb::blocked_range2d<int>& r) {
    for (int y = r.rows().begin(); y != r.rows().end(); ++y)
      for (int x = r.cols().begin(); x != r.cols().end(); ++x)
        image[static_cast<std::size_t>(y) * width + x] = static_cast<float>(pixel(x, y));
    const long done = pixels_done += static_cast<long>(r.rows().size() * r.cols().size());
    if (progress) {
      std::lock_guard lock(progress_mutex);
      const int rows = static_cast<int>(done / width);
      if (rows > rows_reported) {
        rows_reported = rows;
        progress(rows, height);
      }
    }
  });
  return image;
}

GeometryImages render_geometry(const model::Camera& camera, const RayTracer& tracer) {
  const auto& in = camera.intrinsics();
  const std::size_t count = static_cast<std::size_t>(in.width_px) * in.height_px;
  GeometryImages out;
  out.depth_mm.assign(count, std::numeric_limits<float>::infinity());
  out.normal_x.assign(count, 0.0f);
  out.normal_y.assign(count, 0.0f);
  out.normal_z.assign(count, 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, in.height_px), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < in.width_px; ++x) {
        const auto ray = camera_ray(camera, {double(x), double(y)}, {0.5, 0.5}, false);
        if (!ray) continue;
        const auto hit = tracer.intersect(ray->origin, ray->direction);
        if (!hit) continue;
        const std::size_t k = static_cast<std::size_t>(y) * in.width_px + x;
        out.depth_mm[k] = static_cast<float>(camera.to_camera(hit->point).z());
        out.normal_x[k] = static_cast<float>(hit->normal.x());
        out.normal_y[k] = static_cast<float>(hit->normal.y());
        out.normal_z[k] = static_cast<float>(hit->normal.z());
      }
  });
  return out;
}

}  // namespace eyeray::render
