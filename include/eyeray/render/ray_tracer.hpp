// Ray queries against the eye and the face for the renderer. All intersection goes through
// Embree 3; the eye's analytic surfaces are Embree user geometries intersected in double
// precision, so normals and hit points at the cornea are exact; the face's meshes and hairs
// are Embree's own triangles and round linear curves.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "eyeray/model/eye.hpp"
#include "eyeray/model/face_geometry.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/render/bounding_ball.hpp"
#include "eyeray/render/surfaces.hpp"

namespace eyeray::render {

using core::Vec3;

struct SurfaceHit {
  Surface surface = Surface::cornea;
  double t = 0.0;                ///< distance along the (unit) ray direction, mm
  Vec3 point = Vec3::Zero();     ///< world, mm
  Vec3 normal = Vec3::Zero();    ///< outward geometric normal (for the iris: towards the cornea)
  int led_index = -1;            ///< for Surface::led
  int eye_index = 0;             ///< for the eye's surfaces: which eye
  double iris_radius_mm = 0.0;   ///< distance from the pupil centre, for iris and pupil hits
  int mesh_index = -1;           ///< for Surface::skin: which mesh
  model::MeshPart mesh_part = model::MeshPart::skin;  ///< for Surface::skin: the triangle's part
  /// For Surface::skin: the triangle's unit geometric normal (out of the lid's body), which
  /// decides the side; `normal` is then the interpolated shading normal, on the same side.
  /// For Surface::hair: the surface's normal, both fields alike.
  Vec3 geometric_normal = Vec3::Zero();
};

/// One moment of a scene in motion, for the queries traced at it: the eyes' poses (in the
/// tracer's order) and where it lies between the face's first key pose (0) and its last (1).
struct Instant {
  double key_time = 0.0;
  int eye_count = 0;
  std::array<EyePose, 2> eyes;
};

/// The eye, the LEDs and the face as an Embree scene. Thread-safe for queries after
/// construction.
class RayTracer {
 public:
  /// `face`: triangle meshes (eyelids), intersected by Embree's own triangle code in single
  /// precision (skin needs no more), with the meshes' vertex normals interpolated for
  /// shading (the geometric normal decides the side); hairs (eyelashes) as Embree round
  /// linear curves, single precision too.
  RayTracer(const model::Eye& eye, const std::vector<model::Led>& leds, const model::Face& face = {});
  /// Several eyes (a head with two); hits on an eye's surfaces carry its index.
  RayTracer(const std::vector<const model::Eye*>& eyes, const std::vector<model::Led>& leds,
            const model::Face& face = {});
  /// A scene in motion (docs/motion.md): the eyes and the face at key times spread evenly
  /// over the motion's span, the first key at key_time 0 and the last at 1 (at least one).
  /// Between the keys Embree interpolates the face's vertices linearly (its motion blur; a
  /// mesh or hair that is the same at every key is static, and all keys must share each
  /// mesh's triangles and each hair's points); the eyes' analytic surfaces are posed exactly,
  /// per query, by the Instant it carries (none: the first key's). Every key has the same
  /// number of eyes and the same meshes and hairs.
  /// `eye_sweep` (optional): the eyes at many times over the span (the keys alone, by
  /// default): whether an eye moves, and how far, is judged from them, so that an eye that
  /// returns to the same pose at every key but moves between them is still bounded.
  RayTracer(const std::vector<std::vector<const model::Eye*>>& eyes_at_keys, const std::vector<model::Led>& leds,
            const std::vector<const model::Face*>& face_at_keys,
            const std::vector<std::vector<const model::Eye*>>* eye_sweep = nullptr);
  ~RayTracer();
  RayTracer(const RayTracer&) = delete;
  RayTracer& operator=(const RayTracer&) = delete;

  /// The first surface along origin + t dir (dir unit) with t in (t_min, t_max).
  /// `at`: the moment the ray is traced at, in a scene in motion (nullptr: the first key's).
  std::optional<SurfaceHit> intersect(const Vec3& origin, const Vec3& dir, double t_min = 1e-7,
                                      double t_max = 1e30, const Instant* at = nullptr) const;
  /// The nearest hit on the eyes and the LEDs alone (the face left out): the same hit as
  /// intersect() gives where nothing of the face lies before it (the eyes' and LEDs' own
  /// scene, with the same double-precision primitives).
  std::optional<SurfaceHit> intersect_eyes_and_leds(const Vec3& origin, const Vec3& dir, double t_min = 1e-7,
                                                    double t_max = 1e30, const Instant* at = nullptr) const;
  /// Whether the scene holds any of the face (meshes or hairs).
  bool has_face() const;
  /// Whether the face holds a specular surface (a tear meniscus: a mesh whose triangles are
  /// all MeshPart::tear_meniscus), and its nearest hit alone (the same triangles as in the
  /// full scene, searched in a scene of their own; nullopt when none lies in (t_min, t_max)).
  bool has_specular_face() const;
  std::optional<SurfaceHit> intersect_specular_face(const Vec3& origin, const Vec3& dir, double t_min = 1e-7,
                                                    double t_max = 1e30, const Instant* at = nullptr) const;
  /// Balls that together contain every surface of the scene (at every moment, in motion).
  const std::vector<BoundingBall>& bounding_balls() const;
  /// The balls of the surfaces with a specular part or emission (the eye and the LEDs, then
  /// any tear meniscus's mesh); the rest of the face (skin, hair) is purely diffuse.
  const std::vector<BoundingBall>& specular_bounding_balls() const;

  /// Whether any surface lies along origin + t dir with t in (t_min, t_max); a tear
  /// meniscus is no shadow (passed through).
  bool occluded(const Vec3& origin, const Vec3& dir, double t_min = 1e-7, double t_max = 1e30,
                const Instant* at = nullptr) const;
  /// Whether any of the face moves between its key poses.
  bool face_moves() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace eyeray::render
