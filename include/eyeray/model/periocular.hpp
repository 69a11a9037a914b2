// The periocular skin (issue 4): brow ridge, upper lid crease, cheek, nose bridge and temple
// as one smooth height field in front of the eye, into which the eyelids are set, and the
// caruncle in the inner canthus. Pure geometry.
//
// Frame: the orbit frame of eyelids.hpp (origin at the eye's rotation centre, the head's
// axes; +z out of the face, +y up). With u the horizontal coordinate towards the nose (+x for
// a right eye, -x for a left one) and v = y, the skin is a height field z(u, v), made of three
// surfaces blended smoothly:
// - in the open fissure (and 0.5-1.5 mm beyond the lids' margins), deep behind the eye, so
//   that only the lids and the eye show there;
// - under the lids, the lid shell's sphere (eyeball radius + gap + thickness) 0.15 mm inside,
//   so that the skin lies just under the lids' outer surface and fills the groove where the
//   margins meet beyond the canthi;
// - beyond the junction ellipse (semi-axes up, down, nasal, temporal: the upper lid crease,
//   the lid-cheek junction and the sides), the face's shape F: a base depth, a Gaussian brow
//   ridge, a nose bridge rising towards the midline, a cheek and the temple falling away;
//   F is raised smoothly to at least 0.3 mm above the lid shell, so that the skin leaves the
//   shell at a shallow angle instead of a crease.
// The skin rises from under the lid shell through it just outside the junction ellipse, over
// a blend of 15 % of its radius. Sizes after adult anthropometry (Farkas 1994): interocular
// (pupil) distance about 62 mm, upper lid crease 8-10 mm above the lash line, the nasal
// bridge several millimetres in front of the corneal apices and the lateral orbital rim
// 15-20 mm behind them. Appearance parameters, not a population model.
#pragma once

#include "eyeray/model/eyelids.hpp"
#include "eyeray/model/face_geometry.hpp"
#include "eyeray/model/head_shape.hpp"

namespace eyeray::model {

struct PeriocularParameters {
  double base_depth_mm = 9.0;          ///< F's base: skin depth in front of the eye's centre
  double brow_height_mm = 15.0;        ///< brow ridge's crest above the eye's centre
  double brow_prominence_mm = 3.5;     ///< how far the brow ridge stands out
  double midline_mm = 31.0;            ///< eye centre to the face's midline (half the interocular distance)
  double nose_bridge_mm = 12.0;        ///< rise of the skin from the inner canthus to the midline
  double cheek_prominence_mm = 2.0;
  double temple_recess_mm = 12.0;      ///< how far the skin falls away towards the temple
  double junction_up_mm = 8.5;         ///< semi-axes of the junction ellipse, from the eye's centre
  double junction_down_mm = 9.5;
  double junction_nasal_mm = 11.5;
  double junction_temporal_mm = 11.5;
  double half_width_mm = 45.0;         ///< the height field spans +-half_width around the eye (and to the midline + 10 mm nasally)
  double resolution_mm = 0.6;          ///< grid spacing
  bool caruncle = true;
  /// Set by the scene for a head with two eyes: each eye's skin ends at the midline, where
  /// the other's begins (mirror images meet there without a seam).
  bool clip_at_midline = false;
};

class PeriocularSkin {
 public:
  /// `head`: with a procedural head, the skin is its face on this eye's side: it spans the
  /// head's height field from the midline to the side, its far field the head's face shape
  /// (head_shape.hpp). `eye_in_head_mm`: the eye's rotation centre in the head frame.
  PeriocularSkin(const PeriocularParameters& params, const Eyelids& lids, const Eye& eye,
                 const HeadShape* head = nullptr, const core::Vec3& eye_in_head_mm = core::Vec3::Zero());
  const PeriocularParameters& parameters() const { return params_; }
  /// Whether the world point lies behind the skin (within the height field's extent, on the
  /// far side of it from the face's front; with a head, also in front of the body's front,
  /// whose inside is the body mesh's to tell).
  bool behind(const core::Vec3& p_world) const;
  /// The height field as a triangle mesh (skin), normals towards +z.
  TriangleMesh mesh() const;
  /// The caruncle: a small ellipsoid in the inner canthus on the eye's surface (skin).
  TriangleMesh caruncle_mesh() const;

 private:
  double depth(double u, double v) const;  // relative to the eye centre, head frame; NaN: no skin there
  double face_shape(double u, double v) const;  // the face's shape F (NaN: no skin there)
  struct Extent {
    double u_min, u_max, v_min, v_max;
  };
  Extent extent() const;
  double fissure_distance_mm(double u, double v, double* opening_mm = nullptr) const;
  PeriocularParameters params_;
  const Eyelids* lids_;
  const Eye* eye_;
  double nasal_sign_;
  core::Vec3 centre_;
  double shell_radius_mm_;
  const HeadShape* head_;
  core::Vec3 eye_in_head_;
};

}  // namespace eyeray::model
