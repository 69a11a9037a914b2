// Analytic ground truth of what the camera sees of the eye: the pupil and iris contours
// refracted by the cornea and their ellipses, the limbus, every LED's corneal glint, and the
// 3-D points and axes in world and camera frames with their pixels. No sampling: each
// quantity is an exact solution (to ~1e-12 mm) of the same model the renderer traces.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "eyeray/model/camera.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/model/eyelids.hpp"
#include "eyeray/model/face_geometry.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/truth/ellipse.hpp"

namespace eyeray::truth {

using core::Vec2;
using core::Vec3;

struct Options {
  int pupil_contour_points = 64;
  int iris_contour_points = 64;
  int limbus_contour_points = 64;
  int eyelid_margin_points = 64;   ///< per lid, along the margin between the canthi
  /// The visible pupil area's error bound, relative to the refracted pupil's area: the
  /// adaptive cells are refined until the cells still crossed by an occluder's outline sum to
  /// at most this fraction of the area (see PupilArea).
  double pupil_area_tolerance = 1e-3;
  /// The fallback polar grid on the pupil disc (used only when part of the refracted pupil has
  /// no valid image, see PupilArea); rings = 0 switches the pupil area off.
  int pupil_area_rings = 48;
  int pupil_area_sectors = 256;
};

/// One point of a contour (a circle on the eye) as the camera sees it.
struct ContourPoint {
  double angle_deg = 0.0;              ///< on the circle, from eye +x towards eye +y
  Vec3 p_world = Vec3::Zero();         ///< the point on the eye
  Vec3 surface_world = Vec3::Zero();   ///< where its ray crosses the cornea (= p_world if none)
  std::optional<Vec2> p_img;           ///< pixel (distorted), when in front of the camera
  bool through_cornea = true;          ///< seen refracted by the cornea (else directly)
  bool path_found = false;             ///< a refracted path exists (no total internal reflection)
  bool front_facing = false;           ///< the cornea faces the camera at the crossing
  bool inside_limbus = false;          ///< the crossing is on the cornea, not the sclera
  bool unoccluded = false;             ///< the ray to the camera does not pass through the eye
  bool unoccluded_by_face = true;      ///< ... nor through the face (eyelids, eyelashes)
  bool in_front_of_camera = false;
  bool in_image = false;
  bool valid = false;                  ///< all of the above except in_image
};

struct Contour {
  std::vector<ContourPoint> points;
  int valid_count = 0;
  std::optional<EllipseFit> ellipse;  ///< fitted to the valid points (needs >= 5)
};

/// A 3-D point with its camera-frame position and its (unrefracted, distorted) pixel.
struct ProjectedPoint {
  Vec3 p_world = Vec3::Zero();
  Vec3 p_cam = Vec3::Zero();
  std::optional<Vec2> p_img;
};

struct Axis {
  Vec3 origin_world = Vec3::Zero();
  Vec3 direction_world = Vec3::UnitZ();
  Vec3 direction_cam = Vec3::UnitZ();
  std::optional<Vec2> origin_img;          ///< pixel of the origin
  /// Where the axis line's image converges (the image of its point at infinity), when the
  /// axis is not parallel to the image plane; the image of the axis runs from origin_img
  /// towards it (or away from it, when the axis points towards the camera).
  std::optional<Vec2> vanishing_point_img;
};

struct Glint {
  int led_index = 0;
  bool path_found = false;
  Vec3 surface_world = Vec3::Zero();     ///< reflection point on the corneal sphere
  Vec3 normal_world = Vec3::Zero();
  std::optional<Vec2> p_img;             ///< image of the LED centre's reflection
  bool front_facing = false;             ///< the cornea faces both camera and LED there
  bool inside_limbus = false;            ///< on the cornea (a corneal glint), not the sclera
  bool unoccluded = false;               ///< neither ray passes through the eye
  bool unoccluded_by_face = true;        ///< nor through the face (centre rays)
  bool in_front_of_camera = false;
  bool in_image = false;
  bool within_viewing_cone = false;      ///< within half the LED's viewing angle
  /// path_found, front_facing, inside_limbus, unoccluded, unoccluded_by_face,
  /// in_front_of_camera and relative_intensity > 0 (a glint outside the viewing cone is dimmer, not absent).
  bool visible = false;
  double off_axis_angle_deg = 0.0;       ///< at the LED, between its aim and the glint
  double relative_intensity = 0.0;       ///< LED profile towards the glint, I/I0
  double incidence_angle_deg = 0.0;      ///< at the cornea
  /// The LED sphere's image in the mirror, to first order in the LED radius: the pixels
  /// whose reflected ray meets the LED sphere.
  std::optional<Ellipse> image_ellipse;
};

/// An LED's reflection that is not a corneal glint (docs/ground-truth.md#spurious-reflections):
/// off the tear film on the sclera (the eyeball sphere outside the corneal sphere) or off a
/// tear meniscus's free surface (model::Eyelids::meniscus_surface). The reflection point of
/// the LED's centre, solved exactly (the sclera by the corneal glint's own sphere solver; a
/// meniscus by Newton on its two parameters).
struct SpuriousReflection {
  int led_index = 0;
  std::string surface;                   ///< "sclera", "tear_meniscus_upper" or "tear_meniscus_lower"
  bool path_found = false;               ///< the law of reflection holds at p_world (a stationary point)
  /// It lies on the surface proper: the sclera outside the corneal sphere; a meniscus's
  /// strip (its azimuth range and 0 <= v <= 1).
  bool on_surface = false;
  Vec3 p_world = Vec3::Zero();
  Vec3 normal_world = Vec3::Zero();      ///< unit, out of the surface (into the air)
  double phi_rad = 0.0, arc_v = 0.0;     ///< a meniscus's parameters at p_world (0 for the sclera)
  std::optional<Vec2> p_img;             ///< pixel (distorted) of p_world
  bool front_facing = false;             ///< the surface faces both camera and LED there
  bool unoccluded = false;               ///< neither ray passes through the eye (eyeball or corneal ball)
  bool unoccluded_by_face = true;        ///< nor through the face (a meniscus: but its own strip)
  bool in_front_of_camera = false;
  bool in_image = false;
  double relative_intensity = 0.0;       ///< LED profile towards the point, I/I0
  double incidence_angle_deg = 0.0;
  /// path_found, on_surface, front_facing, unoccluded, unoccluded_by_face,
  /// in_front_of_camera, p_img and relative_intensity > 0.
  bool visible = false;
};

/// How a PupilArea was computed.
enum class PupilAreaMethod {
  none,      ///< switched off (truth.pupil_area_rings = 0)
  contour,   ///< no occluder outline crosses the pupil: the contour's spectral area, all visible or all hidden
  cells,     ///< the contour's area minus the hidden part, from adaptive cells along the occluders' outlines
  grid,      ///< fallback: part of the refracted pupil has no valid image; the fixed polar grid
};

/// The refracted pupil's area in the image, and how much of it the face (and any other eye)
/// leaves visible.
/// - area_px2: the area inside the refracted pupil contour, from the Fourier series of the
///   contour sampled at N equal angles (N doubled from 16 until two successive areas agree to
///   1e-9 relative; exponentially convergent for this smooth closed curve).
/// - visible_area_px2: area_px2 minus the hidden part. The hidden state of a pupil point (its
///   segment to the camera meets an occluder) changes only across the image of an occluder's
///   outline (a mesh's silhouette and open edges, a hair's rim, another eye's ball's rim), so
///   a cell of the pupil disc that no outline can cross (a conservative test) is all as its
///   centre. A cell crossed by one outline is split by that outline's side function
///   (biquadratic through the cell's 3 x 3 samples), each side's state from an exact test;
///   one crossed by more (where outlines meet) is Simpson's rule on its samples' states. The
///   cell of largest estimated error is split in four until the errors sum to at most
///   Options::pupil_area_tolerance x area_px2.
/// - visible_area_error_px2: that error estimate (cells where outlines meet count whole, one
///   outline's cells the change on splitting or against a bilinear interpolant) plus the
///   cells' quadrature error against area_px2 and the contour's; 0 when nothing crosses the
///   pupil. An estimate, not a proof: 30 to 400 times the actual error in the tests. With the
///   grid fallback: -1 (not known).
/// Cells are in the pupil disc's polar coordinates, imaged through the cornea; a cell's area
/// is Green's formula along its four edges, each a parabola through its ends and midpoint.
struct PupilArea {
  double area_px2 = 0.0;          ///< refracted pupil, ignoring the face
  double visible_area_px2 = 0.0;  ///< the part not hidden by lids, lashes, skin or other eyes
  double visible_fraction = 0.0;  ///< visible / area (0 when the area is 0)
  double visible_area_error_px2 = 0.0;
  PupilAreaMethod method = PupilAreaMethod::none;
  int cells = 0;                  ///< cells evaluated (adaptive or grid)
};

/// One point of a lid margin's image: where, along the image line from a point on the lid
/// (its outer skin 1.5 mm beyond the margin) to a point on the eye in the fissure (midway
/// between the margins), the first surface met by the pixel's ray changes from the face's
/// meshes to the eye, found by bisection with exact ray-triangle and ray-sphere tests. This is
/// the lid's edge as the camera sees it (the silhouette of the rounded margin against the
/// eye), the counterpart of UnityEyes' interior-margin points.
struct MarginPoint {
  double s = 0.0;               ///< along the fissure: -1 nasal canthus .. +1 temporal canthus
  bool valid = false;           ///< false where the lids meet (closed), no edge was found, or the rest of the face hides it
  /// The ray to it crosses a tear meniscus: transparent fluid, which the renderer passes
  /// straight through, so the edge is still where it is (valid), but the label image shows
  /// the meniscus there.
  bool through_tear_meniscus = false;
  Vec2 p_img = Vec2::Zero();    ///< pixel (distorted)
  Vec3 p_world = Vec3::Zero();  ///< where that pixel's ray grazes the lid
};

struct EyelidTruth {
  double upper_openness = 1.0, lower_openness = 1.0;
  /// 3-D distance between the two margins' inner points at the fissure's middle (mm).
  double fissure_height_mm = 0.0;
  std::vector<MarginPoint> upper_margin, lower_margin;  ///< nasal to temporal
  /// Where the margins meet, on the lids' inner surface (3-D), with their pixels.
  ProjectedPoint nasal_canthus, temporal_canthus;
};

struct GroundTruth {
  Contour pupil;
  Contour iris;
  /// The limbus circle: seen directly where the line of sight misses the corneal bulge, and
  /// refracted through the cornea (from inside the anterior chamber) where it crosses it.
  Contour limbus;
  ContourPoint pupil_centre_refracted;  ///< the true pupil centre seen through the cornea
  ProjectedPoint eyeball_centre, cornea_centre, corneal_apex, pupil_centre, limbus_centre;
  Axis optical_axis, visual_axis;
  std::vector<Glint> glints;
  /// Per LED: its scleral reflection, then (with eyelids) those on the upper meniscus, then
  /// the lower's.
  std::vector<SpuriousReflection> spurious_reflections;
  PupilArea pupil_area;
  std::optional<EyelidTruth> eyelids;  ///< with eyelids
};

/// Image of a point inside the anterior chamber (behind the cornea) seen through the cornea.
ContourPoint image_through_cornea(const model::Camera& camera, const model::Eye& eye,
                                  const Vec3& p_eye);

/// Image of a point on the corneal rim (the limbus): directly, or refracted once where the
/// line of sight crosses the corneal bulge.
ContourPoint image_on_surface(const model::Camera& camera, const model::Eye& eye,
                              const Vec3& p_eye);

/// The pupil's contour refracted by the cornea, with the eye's own checks only (no face, no
/// other eye), and its ellipse: the whole pupil as it moves (the motion truth's start, end
/// and row ellipses).
Contour refracted_pupil_contour(const model::Camera& camera, const model::Eye& eye, int count);

Glint compute_glint(const model::Camera& camera, const model::Eye& eye, const model::Led& led,
                    int led_index);

/// The LED's reflection off the tear film on the eyeball sphere (the occlusion by the face
/// not yet applied): model::solve_reflection on the eyeball sphere, as compute_glint on the
/// corneal one.
SpuriousReflection compute_scleral_reflection(const model::Camera& camera, const model::Eye& eye,
                                              const model::Led& led, int led_index);
/// The LED's reflections off a lid's tear meniscus (face occlusion not applied), each on the
/// strip (0 <= v <= 1, within its azimuth range), ordered by azimuth: from each local
/// maximum of a 96 x 16 grid over (phi, v) of the cosine between the normal and the half
/// vector (above 0.9), Newton on (phi, v) drives the half vector's components along S_phi
/// and S_v to 0 (|F| < 1e-12); coincident solutions (1e-6 mm) are kept once. The strip curves
/// both ways, so one LED can have several. None without a meniscus.
std::vector<SpuriousReflection> compute_meniscus_reflections(const model::Camera& camera, const model::Eye& eye,
                                                             const model::Eyelids& eyelids, model::Lid lid,
                                                             const model::Led& led, int led_index);

/// `face`: the face's triangle meshes (eyelids) and hairs (eyelashes). A contour point whose
/// ray from the cornea (or the eye's surface) to the camera meets the face is not valid, and
/// the ellipses are fitted to the visible points; a glint whose reflected centre ray (camera
/// side or LED side) meets it is not visible. Tested by exact segment-triangle intersection
/// (Moller & Trumbore 1997) and the convex segment-hair test of model/face_geometry,
/// independent of the renderer's Embree queries.
/// `eyelids`: the lids that made the face's meshes, for their margins and canthi.
/// `other_eyes`: further eyes of the scene (a head's other eye), which hide like the face
/// (their eyeball and corneal balls; flagged in unoccluded_by_face).
GroundTruth compute_ground_truth(const model::Camera& camera, const model::Eye& eye,
                                 const std::vector<model::Led>& leds, const Options& options,
                                 const model::Face& face = {}, const model::Eyelids* eyelids = nullptr,
                                 const std::vector<const model::Eye*>& other_eyes = {});

/// The lid margins and canthi in the image (see EyelidTruth). The face's first two meshes are
/// the upper and lower lid (as scene::build_scene makes them); its other meshes (skin,
/// caruncle, a head mesh) only hide margin points.
EyelidTruth compute_eyelid_truth(const model::Camera& camera, const model::Eye& eye,
                                 const model::Eyelids& eyelids, const model::Face& face, int points_per_margin,
                                 const std::vector<const model::Eye*>& other_eyes = {});

/// The pupil's refracted area and its visible part (see PupilArea), as in the ground truth.
PupilArea compute_pupil_area(const model::Camera& camera, const model::Eye& eye, const model::Face& face,
                             const Options& options, const std::vector<const model::Eye*>& other_eyes = {});

/// The same from a fixed polar grid on the pupil disc (rings x sectors cells): each cell's
/// corners imaged through the cornea, its area by the shoelace formula, visible when its
/// centre is (valid and not hidden); cells with a corner that has no valid image are left
/// out of both. The fallback of compute_pupil_area, and at high resolution its reference.
PupilArea compute_pupil_area_grid(const model::Camera& camera, const model::Eye& eye, const model::Face& face,
                                  int rings, int sectors, const std::vector<const model::Eye*>& other_eyes = {});

/// Whether the segment from a to b crosses any triangle of the meshes (its end points
/// excluded by 1e-9 of its length).
bool segment_hits_meshes(const Vec3& a, const Vec3& b, const std::vector<model::TriangleMesh>& meshes);
/// ... or any of the face's meshes or hairs.
bool segment_hits_face(const Vec3& a, const Vec3& b, const model::Face& face);

}  // namespace eyeray::truth
