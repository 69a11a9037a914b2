// The scene file's sections, one parser each (docs/scene-format.md, its linked pages for the
// face, the sensor and the motion): internal to src/scene. Each reads its keys with their
// types and ranges through ObjectReader, takes every fallback from a default-constructed
// description struct (the one home of each default), and checks its own rules; the rules
// that tie sections together are in cross_checks.cpp.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "eyeray/scene/scene.hpp"

namespace eyeray::scene::sections {

/// A computed number in a message (show_number).
inline std::string num(double v) { return show_number(v); }

/// The scene files' rotation from angles (x, y, z) in degrees: R = Rz Ry Rx (about the fixed
/// axes, x first).
core::Mat3 rotation_zyx_deg(const core::Vec3& angles_deg);

// ---- sections (src/scene/sections/<name>.cpp) ----------------------------------------------
/// `eye`; the preset's name goes to `preset_name`.
model::EyeParameters parse_eye(ObjectReader r, std::string& preset_name);
/// The eye's own geometric rules (E1-E8 of docs/scene-format.md), once every key is valid.
void check_eye(const model::EyeParameters& eye, Problems& problems);
/// `head`: the pose, which places and turns scene.eye (and makes the second eye).
void parse_head(ObjectReader r, SceneDescription& scene);
/// `camera`; the default look-at point is the eye's centre.
void parse_camera(ObjectReader r, const core::Vec3& eye_position, SceneDescription& scene);
/// `leds[i]`; the default position is beside the camera's lens, the default aim the eye, the
/// default wavelength the sensor's (`default_wavelength_nm`).
model::LedParameters parse_led(ObjectReader r, const model::CameraParameters& camera,
                               const core::Vec3& eye_position, double default_wavelength_nm);
truth::Options parse_truth(ObjectReader r);
/// `render` with its `materials` (an iris image is read relative to `base_directory`; the
/// tear film's default index is its index at `wavelength_nm`, the render's wavelength).
void parse_render(ObjectReader r, const std::filesystem::path& base_directory, double wavelength_nm,
                  SceneDescription& scene);
sensor::SensorParameters parse_sensor(ObjectReader r);
/// `motion`; with a sensor its exposure is the sensor's.
MotionDescription parse_motion(ObjectReader r, const std::optional<sensor::SensorParameters>& sensor);
/// `eyelids` with their `eyelashes` (into scene.eyelashes); the fissure's range depends on the eye.
model::EyelidParameters parse_eyelids(ObjectReader r, const model::EyeParameters& eye, SceneDescription& scene);
model::EyelashParameters parse_eyelashes(ObjectReader r);
/// `face`, with `face.head` into `head_shape`.
model::PeriocularParameters parse_face(ObjectReader r, std::optional<model::HeadShapeParameters>& head_shape);
model::HeadShapeParameters parse_head_shape(ObjectReader r);
/// `head_mesh`, its file read relative to `base_directory`; nullopt when it cannot be read.
std::optional<HeadMeshDescription> parse_head_mesh(ObjectReader r, const std::filesystem::path& base_directory);

// ---- rules between sections (src/scene/cross_checks.cpp) -----------------------------------
/// With a head section the head places the eye: eye.position_mm is refused.
void check_head_places_eye(const Json& document, Problems& problems);
/// What the sensor needs of the camera: a lens that collects light, and the pixel's size.
void check_sensor_against_camera(const sensor::SensorParameters& sensor, const model::CameraParameters& camera,
                                 Problems& problems);
/// The render is monochrome: every LED shines at the render's one wavelength, the sensor's
/// when there is one, else the first LED's, else 850 nm; returns it.
double check_render_wavelength(const SceneDescription& scene, Problems& problems);
/// With motion the exposure decides the blur: no auto-exposure.
void check_motion_against_sensor(const std::optional<sensor::SensorParameters>& sensor, Problems& problems);
/// The face's needs: lids, and for the procedural head both eyes where its face is made for them.
void check_face_against_head_and_lids(const SceneDescription& scene, Problems& problems);
/// A head mesh is not given with the procedural face.
void check_head_mesh_against_face(bool face_given, Problems& problems);
/// Once every key is valid: the eye's own rules, then the camera, LEDs and gaze target outside
/// the eyes, the two eyes apart, the camera outside every LED, the LEDs apart (E1-E8, C1-C5 of
/// docs/scene-format.md).
void check_scene(const SceneDescription& scene, Problems& problems);

}  // namespace eyeray::scene::sections
