// Scene files: JSON -> a validated, inert SceneDescription (every default filled in, every
// rule checked) -> the built Scene of model objects. Format: docs/scene-format.md.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "eyeray/model/camera.hpp"
#include "eyeray/model/eye.hpp"
#include "eyeray/model/eyelashes.hpp"
#include "eyeray/model/eyelids.hpp"
#include "eyeray/model/face_geometry.hpp"
#include "eyeray/model/head_shape.hpp"
#include "eyeray/model/led.hpp"
#include "eyeray/model/motion.hpp"
#include "eyeray/model/periocular.hpp"
#include "eyeray/render/material_parameters.hpp"
#include "eyeray/render/settings.hpp"
#include "eyeray/sensor/sensor_parameters.hpp"
#include "eyeray/scene/json_reader.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::scene {

inline constexpr const char* scene_schema = "eyeray.scene/1";

/// A user's head mesh, read when the scene is parsed (docs/face.md#a-users-head-mesh).
struct HeadMeshDescription {
  std::filesystem::path file;
  double unit_mm = 1.0;                          ///< millimetres per mesh unit
  core::Vec3 eye_centre = core::Vec3::Zero();    ///< the eye's rotation centre, mesh frame and units
  core::Mat3 rotation_world_from_mesh = core::Mat3::Identity();
  /// Files the mesh refers to (glTF buffers, OBJ material libraries) may lie outside its folder.
  bool allow_references_outside_folder = false;
  model::TriangleMesh mesh;                      ///< as read, mesh frame and units
};

/// The head's pose (scene section `head`): it places and turns the eye and the face.
struct HeadPose {
  core::Vec3 position_mm = core::Vec3::Zero();     ///< the head frame's origin in the world
  core::Vec3 rotation_deg = core::Vec3::Zero();    ///< as given: R = Rz Ry Rx
  core::Mat3 rotation_world_from_head = core::Mat3::Identity();
  /// The eye's rotation centre, head frame: by default a right eye's, half of a 62 mm
  /// interocular distance to the subject's right (-x); a left eye's default is mirrored (+x).
  core::Vec3 eye_offset_mm = core::Vec3(-31.0, 0.0, 0.0);
  bool both_eyes = false;                          ///< head.eyes = "both": the mirrored second eye too
};

/// Motion during the exposure (scene section `motion`, docs/motion.md). Times in ms from the
/// start of the exposure of the image's first row; the scene as described is its pose at t = 0.
struct MotionDescription {
  double exposure_ms = 0.0;   ///< motion.exposure_ms, or the sensor's exposure_ms
  double row_time_us = 0.0;   ///< rolling_shutter.row_time_us: row y starts y of them after row 0 (0: global shutter)
  /// Key poses of the face over the frame's span (linear between); 0: automatic, enough that
  /// the eye and the head turn at most 0.5 deg (and the head travels 0.5 mm) between keys.
  int face_keys = 0;
  model::EyeMotionParameters eye;
  model::HeadMotionParameters head;

  bool moves() const { return eye.moves() || head.moves(); }
};

/// The camera's inputs that model::CameraParameters does not keep (scene section `camera`), as
/// given or defaulted, whether or not the intrinsics and pose methods used them.
struct CameraInputs {
  double focal_length_mm = 4.0;         ///< methods 2 and 3; with fx_px the camera's focal length is 0 (unknown)
  double pixel_pitch_um = 3.0;          ///< method 2's square pixel
  core::Vec3 up = core::Vec3::UnitY();  ///< pose method 1: the image's up direction
};

/// A scene as parsed: every default is the member initialiser here or in the parameter structs
/// (docs/scene-format.md's default column, checked by tests/test_scene_defaults.cpp). Defaults
/// that depend on other fields are resolved by the parser and say so in their struct's
/// comment: the camera's look-at point and each LED's aim (the eye's centre), the principal
/// point (the image centre), fx and fy (from focal_length_mm and pixel_pitch_um), each LED's
/// position (10 mm beside the lens), head.eye_offset_mm's side, the auto-exposure's target.
struct SceneDescription {
  /// The scene's camera by default: 50 mm in front of the world origin, looking at the eye's
  /// centre; the intrinsics' fx and fy are derived (see CameraInputs), the principal point is
  /// the image centre.
  static model::CameraParameters default_camera() {
    model::CameraParameters c;
    c.position_mm = core::Vec3(0.0, 0.0, 50.0);
    return c;
  }
  model::CameraParameters camera = default_camera();
  CameraInputs camera_inputs;
  bool focus_distance_auto = true;  ///< focus on the corneal apex, resolved when built
  model::EyeParameters eye;
  std::string eye_preset = "legrand";
  std::vector<model::LedParameters> leds;
  truth::Options truth;
  render::RenderSettings render;
  render::MaterialParameters materials;
  /// Radiance shown as white in 8/16-bit images; nullopt = automatic (docs/rendering.md).
  std::optional<double> white_radiance;
  /// The eyelids (docs/eyelids.md); absent: a bare eye.
  std::optional<model::EyelidParameters> eyelids;
  /// Their lashes (eyelids.eyelashes), present with the eyelids.
  std::optional<model::EyelashParameters> eyelashes;
  /// The periocular skin and the caruncle (docs/face.md); needs eyelids.
  std::optional<model::PeriocularParameters> face;
  /// face.head: the procedural head around the skins (needs both eyes).
  std::optional<model::HeadShapeParameters> head_shape;
  /// A user's head mesh instead of the procedural skin, placed so that its eye centre is the eye's.
  std::optional<HeadMeshDescription> head_mesh;
  /// The head's pose; absent: the head frame is the world frame, the eye at eye.position_mm.
  std::optional<HeadPose> head;
  /// The camera's sensor (docs/sensor.md); absent: only the radiance and its 8/16-bit images.
  std::optional<sensor::SensorParameters> sensor;
  /// With head.eyes = "both": the other eye, mirrored across the head's midline (the same
  /// geometry, kappa mirrored, the same gaze).
  std::optional<model::EyeParameters> second_eye;
  /// Motion during the exposure; absent: a still scene.
  std::optional<MotionDescription> motion;
};

/// Parses and validates a scene document. Throws core::ValidationError listing every
/// problem as `json.path = value: rule`.
/// Relative file names in it (the iris image) are taken from `base_directory`.
SceneDescription parse_scene(const Json& document,
                             const std::filesystem::path& base_directory = ".");
/// Reads a file; a file that is not JSON is a ValidationError naming the file and position.
/// Relative file names in it are relative to the file's directory.
/// `overrides`: assignments "key.path=value" applied to the document before it is parsed
/// (the CLI's --set; docs/scene-format.md).
SceneDescription load_scene_file(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});

/// Reads a JSON file, refusing repeated keys and deep nesting (ValidationError naming the file).
Json read_json_file(const std::filesystem::path& path);
/// Sets document[a][b]... = value for the path "a.b..." (array elements by index), creating
/// missing object keys; `origin` names the assignment in messages.
void set_json_path(Json& document, const std::string& dotted_path, const Json& value, const std::string& origin);
/// Applies one "key.path=value" assignment; the value is JSON, or else a string.
void apply_override(Json& document, const std::string& assignment);

struct Scene {
  model::Camera camera;
  model::Eye eye;
  std::vector<model::Led> leds;
  truth::Options truth;
  render::RenderSettings render;
  render::MaterialParameters materials;
  double white_radiance = 1.0;  ///< resolved
  std::optional<model::EyelidParameters> eyelids;
  std::optional<model::EyelashParameters> eyelashes;
  std::optional<model::PeriocularParameters> periocular;
  std::optional<model::HeadShapeParameters> head_shape;
  /// The second eye of a head with two (head.eyes = "both").
  std::optional<model::Eye> second_eye;
  /// How many of face.hairs belong to the first eye (the rest to the second; all of them with
  /// one eye).
  std::size_t first_eye_hairs = 0;
  /// The face: the upper and lower lid's meshes, then the periocular skin and the caruncle
  /// when asked for, and the lashes.
  model::Face face;
};

/// Builds the model objects (solving the gaze target). A target the eye cannot fixate is a
/// core::ValidationError naming eye.gaze.target_mm.
Scene build_scene(const SceneDescription& description);

/// The camera's focus distance as built: as given, or (focus_distance_auto) the depth of the
/// eye's corneal apex along the camera's axis.
double resolved_focus_distance_mm(const SceneDescription& description, const model::Eye& eye);
/// The white level as built: as given, or that of a white Lambertian surface at the corneal
/// apex that every LED lights head-on, in the scene's environment.
double resolved_white_radiance(const SceneDescription& description, const model::Eye& eye,
                               const std::vector<model::Led>& leds);

/// A scene's motion resolved against its eyes (docs/motion.md): the eyes and the head at any
/// time t (ms from the start of row 0's exposure), and the still scene at any time. The eyes
/// turn from their gaze at t = 0 by the motion's change of the Fick angles (a target's angles
/// solved once, at t = 0), with the head's displacement about its origin (the eye's centre
/// without a head section). The description must outlive it.
class SceneMotion {
 public:
  /// Throws core::ValidationError when the scene has no motion or its eye cannot fixate.
  explicit SceneMotion(const SceneDescription& description);

  const MotionDescription& motion() const { return motion_; }
  const SceneDescription& description() const { return description_; }
  double exposure_ms() const { return motion_.exposure_ms; }
  double row_time_ms() const { return motion_.row_time_us * 1e-3; }
  /// From the start of row 0's exposure to the end of the last row's.
  double span_ms() const;
  /// The middle of row y's exposure, and of the frame's span (the time of the truth).
  double row_mid_ms(int y) const { return y * row_time_ms() + 0.5 * exposure_ms(); }
  double frame_mid_ms() const { return 0.5 * span_ms(); }

  model::RigidDisplacement head_at(double t_ms) const;
  /// The eyes' parameters at t (the first, and the second with two).
  std::vector<model::EyeParameters> eye_parameters_at(double t_ms) const;
  /// The eyes at t, appended to `eyes`.
  void eyes_at(double t_ms, std::vector<model::Eye>& eyes) const;
  /// The still scene at t: the eyes and the head posed there, the camera's focus and the white
  /// level as at t = 0, and no motion.
  SceneDescription description_at(double t_ms) const;
  /// The number of the face's key poses: face_keys, or the automatic choice (2 to 64).
  int face_key_count() const;
  /// The times of the face's key poses, evenly from 0 to span_ms (one at 0 when the span is 0).
  std::vector<double> key_times_ms() const;

 private:
  const SceneDescription& description_;
  MotionDescription motion_;
  int height_px_ = 0;
  struct EyeStart {
    model::EyeParameters parameters;
    model::Eye eye;  ///< as built at t = 0
    double horizontal_deg = 0.0, vertical_deg = 0.0, torsion_deg = 0.0;
  };
  std::vector<EyeStart> eyes_;
  core::Vec3 pivot_mm_ = core::Vec3::Zero();
  double focus_distance_mm_ = 0.0, white_radiance_ = 1.0;
};

/// The pupil at one moment of the exposure: its refracted contour's ellipse (the whole pupil,
/// without the face), of each eye.
struct PupilAtTime {
  double t_ms = 0.0;
  int y_px = -1;  ///< for a row of a rolling shutter: which (else -1)
  std::vector<std::optional<truth::EllipseFit>> ellipse;  ///< per eye
};

/// The ground truth of the motion itself (truth.json's "motion"; docs/motion.md).
struct MotionTruth {
  double exposure_ms = 0.0, row_time_ms = 0.0, span_ms = 0.0;
  double truth_time_ms = 0.0;  ///< the time of the rest of the truth: the frame's mid-point
  PupilAtTime start, end;      ///< the exposure's first and last moment (of row 0 and of the last row)
  /// Global shutter: the pupil ellipse's centre averaged over the exposure (what the blurred
  /// pupil's centroid shows), per eye (nullopt where the pupil is not seen at some time).
  std::vector<std::optional<core::Vec2>> mean_centre_px;
  /// Rolling shutter: each row at the middle of its exposure (empty with a global shutter).
  std::vector<PupilAtTime> rows;
  /// Each eye's Fick angles (horizontal, vertical; deg) and angular speed (deg/s) at the
  /// truth's time.
  std::vector<core::Vec2> fick_deg;
  std::vector<double> angular_speed_deg_s;
};

/// The pupil's ellipses over the exposure (contours of `contour_points` points), and the
/// time average of their centre by the composite midpoint rule over `average_steps` steps.
MotionTruth motion_truth(const SceneMotion& motion, const model::Camera& camera, int contour_points,
                         int average_steps = 256);

/// The scene's ground truth: the eye, its glints and the face's occlusion, and with eyelids
/// their margins and canthi. `eye_index` 1: the second eye's (with the first eye as one more
/// occluder).
truth::GroundTruth scene_ground_truth(const Scene& scene, int eye_index = 0);
/// The scene's eyes in order (the first, and the second when there is one).
std::vector<const model::Eye*> scene_eyes(const Scene& scene);

}  // namespace eyeray::scene
