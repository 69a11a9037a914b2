// The surfaces of a scene as one table: per surface what the ray tracer (embree_scene.cpp),
// the integrator (integrator.cpp) and the labels (coverage.cpp) decide about it, so that a
// new surface of an existing shape and shading is one row of `surface_rows` (and one name in
// `Surface`). The table is constexpr data, read by index in the hot path; the code switches
// only over the few kinds of shape and shading, each of which needs code of its own.
#pragma once

#include <array>
#include <cstdint>

#include "eyeray/core/math.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/render/material_parameters.hpp"

namespace eyeray::render {

enum class Surface : std::uint8_t {
  cornea,  ///< the corneal sphere inside the limbus (from outside or inside)
  sclera,  ///< the eyeball sphere outside the corneal sphere (from outside or inside)
  iris,    ///< the iris plane between pupil and iris radius
  pupil,   ///< the pupil disc in the iris plane (the opening to the eye's optics and fundus)
  led,     ///< an LED's emitting sphere
  skin,    ///< a triangle mesh of the face (eyelids), with interpolated smooth normals
  hair,    ///< a hair of the face (an eyelash)
  tear_meniscus,  ///< a triangle of a face mesh marked MeshPart::tear_meniscus (a lid's tear strip)
};
inline constexpr int surface_count = 8;

enum class Label : std::uint8_t {
  background = 0,
  sclera = 1,
  iris = 2,
  pupil = 3,
  cornea_other = 4,  ///< seen through the cornea, but neither iris nor pupil
  led = 5,           ///< an LED seen directly
  skin = 6,          ///< the face's skin (eyelids)
  eyelid_margin = 7, ///< the rounded margin of an eyelid
  eyelash = 8,       ///< a hair of the face (eyelash)
  tear_meniscus = 9, ///< the free surface of a lid's tear meniscus (model/eyelids.hpp)
  /// Only in the label image: the pixel's corneal reflection meets an LED over at least half
  /// of its area (a glint lies on top of what the refraction shows).
  glint = 10,
};
/// The labels with a coverage plane (background .. tear_meniscus); glint coverage is separate.
inline constexpr int label_count = 10;

/// Where an eye's surfaces are at one moment (world, mm): what the ray queries need of it.
struct EyePose {
  core::Vec3 cornea_centre, eyeball_centre, pupil_centre, optical_axis;
  static EyePose of(const model::Eye& eye);
};

/// How the ray tracer finds a surface.
enum class Shape : std::uint8_t {
  sphere,      ///< an analytic sphere (double precision), cut as `Clip` says
  iris_plane,  ///< the analytic disc in an eye's iris plane (normal: its optical axis), the
               ///< pupil within the pupil radius and the iris beyond
  triangles,   ///< the face's meshes: Embree's triangles (single precision)
  curves,      ///< the face's hairs: Embree's round linear curves (single precision)
};
/// The part of a sphere that is the surface.
enum class Clip : std::uint8_t {
  none,
  beyond_limbus,   ///< beyond the eye's limbus plane (the corneal cap)
  outside_cornea,  ///< outside the eye's corneal sphere (the eyeball but the cornea)
};
/// Whether the tracer intersects the shape itself, exactly (its user geometry: the eyes'
/// and LEDs' own scene), or leaves it to Embree's single-precision primitives (the face).
constexpr bool analytic(Shape shape) { return shape == Shape::sphere || shape == Shape::iris_plane; }

/// How the integrator shades a surface.
enum class Shading : std::uint8_t {
  emitter,         ///< an LED: emits, reflects nothing
  dielectric,      ///< the cornea: Fresnel reflection and refraction into the eye
  coated_diffuse,  ///< Lambertian under a smooth coat or none, lit by next-event estimation
  through_cornea,  ///< Lambertian inside the cornea, lit through it (manifold NEE)
  fundus,          ///< the pupil: the eye's optics and the fundus's diffuse reflection behind it (fundus.hpp)
  /// A thin smooth dielectric of the face (the tear meniscus): met from outside, Fresnel
  /// reflection at the tear film's index and transmission of the rest straight on to what
  /// lies beneath; met from inside (its contact surfaces), passed through. Not a shadow: the
  /// tracer's occlusion queries pass through it (docs/rendering.md#tear-meniscus).
  thin_dielectric,
};
/// The smooth coat over a coated_diffuse surface.
enum class Coat : std::uint8_t { none, tear_film };

struct SurfaceRow {
  Surface surface;
  const char* name;
  /// Tracer: what it is, what part of it, and (eye's analytic surfaces) its radius and its
  /// centre in the eye's pose; an LED's come from the LED.
  Shape shape;
  Clip clip = Clip::none;
  double model::EyeGeometry::*radius = nullptr;
  core::Vec3 EyePose::*anchor = nullptr;
  /// An analytic primitive of its own, one per eye (the pupil is the iris plane's inner part;
  /// an LED's primitives come from the LEDs).
  bool eye_primitive = false;
  /// Part of an eye: it moves with the eye, and its labels carry the eye's index.
  bool of_eye = false;
  /// Integrator: its shading, its material (an albedo of MaterialParameters, a coat) and its
  /// modifiers: a texture (the iris's through the cornea; the sclera's image, when given, on a
  /// coated diffuse surface), the skin's fine detail (bump map).
  Shading shading;
  double MaterialParameters::*albedo = nullptr;
  Coat coat = Coat::none;
  bool textured = false;
  bool bump = false;
  /// A ray that meets its back (d . n > 0) ends there: the eye's dark interior.
  bool dark_behind = false;
  /// Labels: what a camera ray that meets it first is labelled (a dielectric: decided along
  /// its refracted ray), the label of a mesh's triangles marked lid_margin, and whether a ray
  /// refracted by the cornea that meets it takes its label (others: cornea_other).
  Label label;
  Label margin_label;
  bool seen_through_cornea = false;
};

// In the order of `Surface`. Primitives are made in this order (the cornea, the sclera and
// the iris plane of each eye, then the LEDs).
inline constexpr std::array<SurfaceRow, surface_count> surface_rows{{
    {.surface = Surface::cornea, .name = "cornea", .shape = Shape::sphere, .clip = Clip::beyond_limbus,
     .radius = &model::EyeGeometry::cornea_radius_mm, .anchor = &EyePose::cornea_centre,
     .eye_primitive = true, .of_eye = true, .shading = Shading::dielectric,
     .label = Label::cornea_other, .margin_label = Label::cornea_other},
    {.surface = Surface::sclera, .name = "sclera", .shape = Shape::sphere, .clip = Clip::outside_cornea,
     .radius = &model::EyeGeometry::eyeball_radius_mm, .anchor = &EyePose::eyeball_centre,
     .eye_primitive = true, .of_eye = true, .shading = Shading::coated_diffuse,
     .albedo = &MaterialParameters::sclera_albedo, .coat = Coat::tear_film, .textured = true, .dark_behind = true,
     .label = Label::sclera, .margin_label = Label::sclera},
    {.surface = Surface::iris, .name = "iris", .shape = Shape::iris_plane,
     .radius = &model::EyeGeometry::iris_radius_mm, .anchor = &EyePose::pupil_centre,
     .eye_primitive = true, .of_eye = true, .shading = Shading::through_cornea,
     .albedo = &MaterialParameters::iris_albedo, .textured = true, .dark_behind = true,
     .label = Label::iris, .margin_label = Label::iris, .seen_through_cornea = true},
    {.surface = Surface::pupil, .name = "pupil", .shape = Shape::iris_plane,
     .radius = &model::EyeGeometry::pupil_radius_mm, .anchor = &EyePose::pupil_centre,
     .of_eye = true, .shading = Shading::fundus, .dark_behind = true,
     .label = Label::pupil, .margin_label = Label::pupil, .seen_through_cornea = true},
    {.surface = Surface::led, .name = "led", .shape = Shape::sphere, .shading = Shading::emitter,
     .label = Label::led, .margin_label = Label::led},
    {.surface = Surface::skin, .name = "skin", .shape = Shape::triangles, .shading = Shading::coated_diffuse,
     .albedo = &MaterialParameters::skin_albedo, .bump = true,
     .label = Label::skin, .margin_label = Label::eyelid_margin},
    {.surface = Surface::hair, .name = "hair", .shape = Shape::curves, .shading = Shading::coated_diffuse,
     .albedo = &MaterialParameters::eyelash_albedo,
     .label = Label::eyelash, .margin_label = Label::eyelash},
    {.surface = Surface::tear_meniscus, .name = "tear_meniscus", .shape = Shape::triangles,
     .shading = Shading::thin_dielectric, .label = Label::tear_meniscus, .margin_label = Label::tear_meniscus},
}};

constexpr const SurfaceRow& surface_row(Surface s) { return surface_rows[static_cast<std::size_t>(s)]; }

struct LabelRow {
  Label label;
  const char* name;
  bool of_eye;  ///< one of the eye's labels: the label image's eye index is set there
};
inline constexpr std::array<LabelRow, label_count + 1> label_rows{{
    {Label::background, "background", false},
    {Label::sclera, "sclera", true},
    {Label::iris, "iris", true},
    {Label::pupil, "pupil", true},
    {Label::cornea_other, "cornea_other", true},
    {Label::led, "led", false},
    {Label::skin, "skin", false},
    {Label::eyelid_margin, "eyelid_margin", false},
    {Label::eyelash, "eyelash", false},
    {Label::tear_meniscus, "tear_meniscus", false},
    {Label::glint, "glint", true},
}};

namespace surfaces_check {
constexpr bool rows_in_order() {
  for (int i = 0; i < surface_count; ++i)
    if (static_cast<int>(surface_rows[i].surface) != i) return false;
  for (int i = 0; i <= label_count; ++i)
    if (static_cast<int>(label_rows[i].label) != i) return false;
  return true;
}
/// The integrator's shortcuts rest on these: the face (everything outside the eyes' and LEDs'
/// own scene) is diffuse without a coat, so a sample that shades nothing diffuse gets exactly
/// 0 from it, except the tear meniscus (thin_dielectric), which the tracer searches apart
/// (intersect_specular_face) and counts among the specular bounding balls; an eye's analytic
/// surfaces have a radius and a centre in its pose.
constexpr bool rows_consistent() {
  for (const SurfaceRow& r : surface_rows) {
    const bool diffuse_face = r.shading == Shading::coated_diffuse && r.coat == Coat::none;
    if (!analytic(r.shape) && !diffuse_face && !(r.shading == Shading::thin_dielectric && r.shape == Shape::triangles))
      return false;
    if (r.shading == Shading::thin_dielectric && analytic(r.shape)) return false;
    if (r.of_eye != (r.anchor != nullptr) || (r.of_eye && (r.radius == nullptr || !analytic(r.shape)))) return false;
    if (r.eye_primitive && !r.of_eye) return false;
    const bool diffuse = r.shading == Shading::coated_diffuse || r.shading == Shading::through_cornea;
    if (diffuse != (r.albedo != nullptr)) return false;
    if (r.of_eye != label_rows[static_cast<std::size_t>(r.label)].of_eye) return false;
  }
  return true;
}
static_assert(rows_in_order(), "surface_rows and label_rows must follow their enums");
static_assert(rows_consistent(), "a row of surface_rows breaks a rule the renderer relies on");
}  // namespace surfaces_check

}  // namespace eyeray::render
