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
#include "eyeray/model/led.hpp"
#include "eyeray/model/periocular.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/scene/json_reader.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::scene {

inline constexpr const char* scene_schema = "eyeray.scene/1";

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
};

/// Parses and validates a scene document. Throws core::ValidationError listing every
/// problem as `json.path = value: rule`.
/// Relative file names in it (the iris image) are taken from `base_directory`.
SceneDescription parse_scene(const Json& document,
                             const std::filesystem::path& base_directory = ".");
/// Reads a file; a file that is not JSON is a ValidationError naming the file and position.
/// Relative file names in it are relative to the file's directory.
SceneDescription load_scene_file(const std::filesystem::path& path);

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
  /// The face: the upper and lower lid's meshes, then the periocular skin and the caruncle
  /// when asked for, and the lashes.
  model::Face face;
};

/// Builds the model objects (solving the gaze target). A target the eye cannot fixate is a
/// core::ValidationError naming eye.gaze.target_mm.
Scene build_scene(const SceneDescription& description);

/// The scene's ground truth: the eye, its glints and the face's occlusion, and with eyelids
/// their margins and canthi.
truth::GroundTruth scene_ground_truth(const Scene& scene);

}  // namespace eyeray::scene
