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
#include "eyeray/model/periocular.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/sensor/sensor.hpp"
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
  model::TriangleMesh mesh;                      ///< as read, mesh frame and units
};

/// The head's pose (scene section `head`): it places and turns the eye and the face.
struct HeadPose {
  core::Vec3 position_mm = core::Vec3::Zero();     ///< the head frame's origin in the world
  core::Vec3 rotation_deg = core::Vec3::Zero();    ///< as given: R = Rz Ry Rx
  core::Mat3 rotation_world_from_head = core::Mat3::Identity();
  core::Vec3 eye_offset_mm = core::Vec3::Zero();   ///< the eye's rotation centre, head frame
  bool both_eyes = false;                          ///< head.eyes = "both": the mirrored second eye too
};

struct SceneDescription {
  model::CameraParameters camera;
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

/// The scene's ground truth: the eye, its glints and the face's occlusion, and with eyelids
/// their margins and canthi. `eye_index` 1: the second eye's (with the first eye as one more
/// occluder).
truth::GroundTruth scene_ground_truth(const Scene& scene, int eye_index = 0);
/// The scene's eyes in order (the first, and the second when there is one).
std::vector<const model::Eye*> scene_eyes(const Scene& scene);

}  // namespace eyeray::scene
