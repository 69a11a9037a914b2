// Scene parsing and validation: defaults, presets, every refusal with its exact message (path, value, rule), derived intrinsics and LED aims, build_scene's focus, and load_scene_file's file errors.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>
#include <unistd.h>

#include "eyeray/io/png.hpp"

#include <Eigen/Geometry>

#include "eyeray/core/errors.hpp"
#include "eyeray/scene/scene.hpp"

namespace {

namespace fs = std::filesystem;
using eyeray::core::GeometryError;
using eyeray::core::ValidationError;
using eyeray::core::Vec3;
using eyeray::scene::Json;
using eyeray::scene::load_scene_file;
using eyeray::scene::parse_scene;
using eyeray::scene::SceneDescription;

constexpr double kTol = 1e-12;
constexpr double kPi = 3.14159265358979323846;

Json doc(const std::string& text) { return Json::parse(text); }

std::string joined(const std::vector<std::string>& messages) {
  std::string out;
  for (const auto& m : messages) out += "\n    [" + m + "]";
  return out.empty() ? std::string("\n    (no messages)") : out;
}

// Parses a document that must be refused; returns the messages (empty and a failure if the
// document was accepted or something other than a ValidationError was thrown).
std::vector<std::string> problems_of_json(const Json& document) {
  try {
    parse_scene(document);
  } catch (const ValidationError& e) {
    return e.messages();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ValidationError, got another exception: " << e.what()
                  << "\n  document: " << document.dump();
    return {};
  }
  ADD_FAILURE() << "expected ValidationError, but the document was accepted: " << document.dump();
  return {};
}

std::vector<std::string> problems_of(const std::string& text) { return problems_of_json(doc(text)); }

SceneDescription accepted(const std::string& text) {
  try {
    return parse_scene(doc(text));
  } catch (const ValidationError& e) {
    ADD_FAILURE() << "document refused: " << text << joined(e.messages());
  }
  return {};
}

::testing::AssertionResult HasMessage(const std::vector<std::string>& messages,
                                      const std::string& exact) {
  for (const auto& m : messages)
    if (m == exact) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "no message equal to\n    [" << exact
                                       << "]\n  messages:" << joined(messages);
}

::testing::AssertionResult HasMessageStartingWith(const std::vector<std::string>& messages,
                                                  const std::string& prefix) {
  for (const auto& m : messages)
    if (m.rfind(prefix, 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "no message starting with\n    [" << prefix
                                       << "]\n  messages:" << joined(messages);
}

// Exactly one problem, with exactly this text.
void ExpectOnly(const std::string& text, const std::string& exact) {
  SCOPED_TRACE("document: " + text);
  const auto messages = problems_of(text);
  EXPECT_EQ(messages.size(), 1u) << joined(messages);
  EXPECT_TRUE(HasMessage(messages, exact));
}

void ExpectVecNear(const Vec3& actual, const Vec3& expected, double tol) {
  EXPECT_NEAR(actual.x(), expected.x(), tol);
  EXPECT_NEAR(actual.y(), expected.y(), tol);
  EXPECT_NEAR(actual.z(), expected.z(), tol);
}

// A fresh directory under the system temp directory, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() /
            ("eyeray-test-scene-" + std::to_string(stamp) + "-" + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// ---- defaults -----------------------------------------------------------------------------

void ExpectLeGrandEye(const eyeray::model::EyeParameters& eye) {
  const auto& g = eye.geometry;
  EXPECT_DOUBLE_EQ(g.eyeball_radius_mm, 12.0);
  EXPECT_DOUBLE_EQ(g.cornea_radius_mm, 7.8);
  EXPECT_DOUBLE_EQ(g.cornea_centre_offset_mm, 5.6);
  EXPECT_DOUBLE_EQ(g.iris_depth_mm, 3.6);
  EXPECT_DOUBLE_EQ(g.iris_radius_mm, 6.0);
  EXPECT_DOUBLE_EQ(g.pupil_radius_mm, 2.0);
  EXPECT_DOUBLE_EQ(g.cornea_refractive_index, 1.3375);
  EXPECT_DOUBLE_EQ(eye.kappa_horizontal_deg, 5.0);
  EXPECT_DOUBLE_EQ(eye.kappa_vertical_deg, 1.5);
}

TEST(SceneDefaults, EmptyDocumentIsValidAndFullyDefaulted) {
  const SceneDescription s = accepted("{}");

  // Eye: Le Grand, right, at the origin, looking straight ahead.
  EXPECT_EQ(s.eye_preset, "legrand");
  ExpectLeGrandEye(s.eye);
  EXPECT_EQ(s.eye.side, eyeray::model::EyeSide::right);
  ExpectVecNear(s.eye.position_mm, Vec3::Zero(), 0.0);
  EXPECT_EQ(s.eye.gaze.kind, eyeray::model::GazeParameters::Kind::fick);
  EXPECT_DOUBLE_EQ(s.eye.gaze.horizontal_deg, 0.0);
  EXPECT_DOUBLE_EQ(s.eye.gaze.vertical_deg, 0.0);
  EXPECT_DOUBLE_EQ(s.eye.gaze.torsion_deg, 0.0);
  EXPECT_EQ(s.eye.gaze.aim_axis, eyeray::model::GazeAxis::visual);

  // Camera: 50 mm in front of the eye, looking at it with +y up.
  const auto& cam = s.camera;
  ExpectVecNear(cam.position_mm, Vec3(0.0, 0.0, 50.0), 0.0);
  ExpectVecNear(cam.rotation_world_from_camera.col(2), Vec3(0.0, 0.0, -1.0), kTol);  // forward
  ExpectVecNear(cam.rotation_world_from_camera.col(1), Vec3(0.0, -1.0, 0.0), kTol);  // image down
  ExpectVecNear(cam.rotation_world_from_camera.col(0), Vec3(1.0, 0.0, 0.0), kTol);   // image right
  const auto& in = cam.intrinsics;
  EXPECT_EQ(in.width_px, 640);
  EXPECT_EQ(in.height_px, 480);
  EXPECT_NEAR(in.fx_px, 4.0 / 0.003, 1e-9);  // 4 mm lens, 3 um pixels
  EXPECT_NEAR(in.fx_px, 1333.3333333, 1e-6);
  EXPECT_NEAR(in.fy_px, 4.0 / 0.003, 1e-9);
  EXPECT_DOUBLE_EQ(in.cx_px, 319.5);
  EXPECT_DOUBLE_EQ(in.cy_px, 239.5);
  for (double k : in.distortion) EXPECT_EQ(k, 0.0);
  EXPECT_EQ(cam.f_number, 0.0);
  EXPECT_TRUE(s.focus_distance_auto);

  EXPECT_TRUE(s.leds.empty());
  EXPECT_EQ(s.truth.pupil_contour_points, 64);
  EXPECT_EQ(s.truth.iris_contour_points, 64);
  EXPECT_EQ(s.truth.limbus_contour_points, 64);
}

TEST(SceneDefaults, DocumentPlacingOnlyTheCameraIsValid) {
  const SceneDescription s = accepted(R"({"camera": {"position_mm": [30.0, 0.0, 40.0]}})");
  ExpectVecNear(s.camera.position_mm, Vec3(30.0, 0.0, 40.0), 0.0);
  // It looks at the eye (at the origin): forward = (-30, 0, -40) / 50.
  ExpectVecNear(s.camera.rotation_world_from_camera.col(2), Vec3(-0.6, 0.0, -0.8), kTol);
  ExpectLeGrandEye(s.eye);
  EXPECT_EQ(s.camera.intrinsics.width_px, 640);
  EXPECT_NEAR(s.camera.intrinsics.fx_px, 4.0 / 0.003, 1e-9);
  EXPECT_TRUE(s.leds.empty());
}

TEST(SceneDefaults, SchemaStringIsAccepted) {
  const SceneDescription s = accepted(R"({"schema": "eyeray.scene/1"})");
  EXPECT_EQ(s.eye_preset, "legrand");
}

TEST(SceneDefaults, LedDefaults) {
  const SceneDescription s = accepted(R"({
    "eye": {"position_mm": [5.0, 5.0, 5.0]},
    "camera": {"position_mm": [35.0, 5.0, 45.0]},
    "leds": [{}]})");
  ASSERT_EQ(s.leds.size(), 1u);
  const auto& led = s.leds[0];
  // Default position: 10 mm beside the lens along the camera's +x (image right). The camera
  // looks along (-0.6, 0, -0.8); its +x is forward x up = (0.8, 0, -0.6), so the LED sits at
  // (35 + 8, 5, 45 - 6). Default aim: towards the eye, as a unit vector.
  ExpectVecNear(led.position_mm, Vec3(43.0, 5.0, 39.0), 1e-12);
  ExpectVecNear(led.aim_direction, Vec3(-38.0, 0.0, -34.0) / std::sqrt(38.0 * 38.0 + 34.0 * 34.0),
                kTol);
  EXPECT_NEAR(led.aim_direction.norm(), 1.0, kTol);
  EXPECT_DOUBLE_EQ(led.viewing_angle_deg, 45.0);
  EXPECT_DOUBLE_EQ(led.radius_mm, 1.0);
  EXPECT_DOUBLE_EQ(led.radiant_intensity_mw_sr, 5.0);
  EXPECT_DOUBLE_EQ(led.wavelength_nm, 850.0);
}

TEST(SceneDefaults, LedAimFromTargetOrDirectionIsNormalised) {
  const SceneDescription s = accepted(R"({
    "leds": [
      {"position_mm": [10.0, 20.0, 60.0], "aim_target_mm": [10.0, 20.0, 0.0]},
      {"position_mm": [-40.0, 0.0, 30.0], "aim_direction": [0.0, 0.0, -2.0]},
      {"position_mm": [30.0, 40.0, 0.0]}
    ]})");
  ASSERT_EQ(s.leds.size(), 3u);
  ExpectVecNear(s.leds[0].aim_direction, Vec3(0.0, 0.0, -1.0), kTol);
  ExpectVecNear(s.leds[1].aim_direction, Vec3(0.0, 0.0, -1.0), kTol);
  // Default aim at the eye centre (origin) from (30, 40, 0).
  ExpectVecNear(s.leds[2].aim_direction, Vec3(-0.6, -0.8, 0.0), kTol);
}

TEST(SceneDefaults, Boehme2008Preset) {
  const SceneDescription s = accepted(R"({"eye": {"preset": "boehme2008"}})");
  EXPECT_EQ(s.eye_preset, "boehme2008");
  const auto& g = s.eye.geometry;
  EXPECT_DOUBLE_EQ(g.cornea_radius_mm, 7.98);
  EXPECT_DOUBLE_EQ(g.cornea_centre_offset_mm, 4.35);
  EXPECT_DOUBLE_EQ(g.iris_depth_mm, 3.54);
  EXPECT_DOUBLE_EQ(g.pupil_radius_mm, 3.0);
  EXPECT_DOUBLE_EQ(g.cornea_refractive_index, 1.376);
  EXPECT_NEAR(g.eyeball_radius_mm, 11.0105, 1e-4);
  EXPECT_DOUBLE_EQ(g.iris_radius_mm, 6.0);
}

TEST(SceneDefaults, ExplicitFieldsOverrideThePreset) {
  const SceneDescription s = accepted(R"({"eye": {
    "preset": "boehme2008", "pupil_radius_mm": 2.5, "cornea_refractive_index": 1.3375,
    "kappa_horizontal_deg": -2.0, "side": "left"}})");
  const auto& g = s.eye.geometry;
  EXPECT_DOUBLE_EQ(g.pupil_radius_mm, 2.5);
  EXPECT_DOUBLE_EQ(g.cornea_refractive_index, 1.3375);
  // The rest stays at the preset's values.
  EXPECT_DOUBLE_EQ(g.cornea_radius_mm, 7.98);
  EXPECT_DOUBLE_EQ(g.cornea_centre_offset_mm, 4.35);
  EXPECT_DOUBLE_EQ(g.iris_depth_mm, 3.54);
  EXPECT_NEAR(g.eyeball_radius_mm, 11.0105, 1e-4);
  EXPECT_DOUBLE_EQ(s.eye.kappa_horizontal_deg, -2.0);
  EXPECT_DOUBLE_EQ(s.eye.kappa_vertical_deg, 1.5);
  EXPECT_EQ(s.eye.side, eyeray::model::EyeSide::left);
}

TEST(SceneDefaults, ExplicitFieldOverridesLeGrandDefault) {
  const SceneDescription s = accepted(R"({"eye": {"iris_depth_mm": 3.8}})");
  EXPECT_DOUBLE_EQ(s.eye.geometry.iris_depth_mm, 3.8);
  EXPECT_DOUBLE_EQ(s.eye.geometry.cornea_radius_mm, 7.8);
}

TEST(SceneDefaults, GazeTargetAndTruthCounts) {
  const SceneDescription s = accepted(R"({
    "eye": {"gaze": {"target_mm": [80.0, 40.0, 1000.0], "aim_axis": "optical", "torsion_deg": 3.0}},
    "truth": {"pupil_contour_points": 8, "iris_contour_points": 100000, "limbus_contour_points": 33}})");
  EXPECT_EQ(s.eye.gaze.kind, eyeray::model::GazeParameters::Kind::target);
  ExpectVecNear(s.eye.gaze.target_mm, Vec3(80.0, 40.0, 1000.0), 0.0);
  EXPECT_EQ(s.eye.gaze.aim_axis, eyeray::model::GazeAxis::optical);
  EXPECT_DOUBLE_EQ(s.eye.gaze.torsion_deg, 3.0);
  EXPECT_EQ(s.truth.pupil_contour_points, 8);
  EXPECT_EQ(s.truth.iris_contour_points, 100000);
  EXPECT_EQ(s.truth.limbus_contour_points, 33);
}

// ---- unknown keys -------------------------------------------------------------------------

TEST(SceneUnknownKeys, RefusedAtEveryLevelNamingThePath) {
  const auto messages = problems_of(R"({
    "foo": 1,
    "camera": {"fov_deg": 40},
    "eye": {"pupil_radus_mm": 2.0, "gaze": {"azimuth_deg": 3}},
    "leds": [{}, {"colour": "red"}],
    "truth": {"points": 3}})");
  EXPECT_EQ(messages.size(), 6u) << joined(messages);
  EXPECT_TRUE(HasMessageStartingWith(messages, "foo: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "camera.fov_deg: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "eye.pupil_radus_mm: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "eye.gaze.azimuth_deg: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "leds[1].colour: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "truth.points: unknown key"));
  // leds[0] is fine.
  EXPECT_FALSE(HasMessageStartingWith(messages, "leds[0]"));
}

TEST(SceneUnknownKeys, MessageListsTheAllowedKeys) {
  const auto messages = problems_of(R"({"eye": {"pupil_radus_mm": 2.0}})");
  ASSERT_EQ(messages.size(), 1u) << joined(messages);
  const std::string& m = messages[0];
  EXPECT_EQ(m.rfind("eye.pupil_radus_mm: unknown key (allowed here: ", 0), 0u) << m;
  EXPECT_NE(m.find("pupil_radius_mm"), std::string::npos) << m;
  EXPECT_NE(m.find("iris_radius_mm"), std::string::npos) << m;
  EXPECT_NE(m.find("gaze"), std::string::npos) << m;
  EXPECT_EQ(m.back(), ')') << m;

  const auto root = problems_of(R"({"cmaera": {}})");
  ASSERT_EQ(root.size(), 1u) << joined(root);
  // Every top-level section, also those the parser only asks about (found in review: the
  // optional sections were left out of the list).
  EXPECT_EQ(root[0], "cmaera: unknown key (allowed here: camera, eye, eyelids, face, head, head_mesh, leds, motion, "
                     "render, schema, sensor, truth)");
}

// ---- wrong types --------------------------------------------------------------------------

struct Case {
  const char* document;
  const char* message;
};

void ExpectAllOnly(const std::vector<Case>& cases) {
  for (const auto& c : cases) ExpectOnly(c.document, c.message);
}

TEST(SceneTypes, WrongTypesRefusedWithPathAndValue) {
  ExpectAllOnly({
      {R"({"eye": {"pupil_radius_mm": "2"}})",
       R"(eye.pupil_radius_mm = "2": must be a number in [0.05, 10.0])"},
      {R"({"leds": [{"radius_mm": null}]})",
       "leds[0].radius_mm = null: must be a number in [0.01, 50.0]"},
      {R"({"camera": {"f_number": true}})",
       "camera.f_number = true: must be 0 (ideal pinhole) or in [0.5, 64]"},
      {R"({"camera": {"position_mm": 5}})",
       "camera.position_mm = 5: must be an array of 3 numbers"},
      {R"({"camera": {"position_mm": [0, 50]}})",
       "camera.position_mm = [0,50]: must be an array of 3 numbers"},
      {R"({"camera": {"position_mm": [0, 0, 50, 1]}})",
       "camera.position_mm = [0,0,50,1]: must be an array of 3 numbers"},
      {R"({"camera": {"up": [0, "a", 0]}})",
       R"(camera.up[1] = "a": must be a number in [-100000.0, 100000.0])"},
      {R"({"eye": {"position_mm": {"x": 0}}})",
       R"(eye.position_mm = {"x":0}: must be an array of 3 numbers)"},
      {R"({"camera": {"resolution_px": [640.5, 480]}})",
       "camera.resolution_px = [640.5,480]: must be two integers in [1, 16384]"},
      {R"({"camera": {"resolution_px": [640]}})",
       "camera.resolution_px = [640]: must be an array of 2 numbers"},
      {R"({"camera": {"resolution_px": "640x480"}})",
       R"(camera.resolution_px = "640x480": must be an array of 2 numbers)"},
      {R"({"camera": {"sensor_size_mm": 4.8}})",
       "camera.sensor_size_mm = 4.8: must be an array of 2 numbers"},
      {R"({"camera": {"distortion": [0, 0, 0, 0]}})",
       "camera.distortion = [0,0,0,0]: must be an array of 5 numbers"},
      {R"({"camera": {"rotation_world_from_camera": [[1, 0], [0, 1]]}})",
       "camera.rotation_world_from_camera = [[1,0],[0,1]]: must be a 3x3 array of numbers (rows)"},
      {R"({"camera": {"rotation_world_from_camera": [[1, 0, 0], [0, 1, 0], [0, "0", 1]]}})",
       R"(camera.rotation_world_from_camera = [[1,0,0],[0,1,0],[0,"0",1]]: must be a 3x3 array of numbers (rows))"},
      {R"({"truth": {"pupil_contour_points": 64.5}})",
       "truth.pupil_contour_points = 64.5: must be an integer in [8, 100000]"},
      {R"({"truth": {"iris_contour_points": "64"}})",
       R"(truth.iris_contour_points = "64": must be an integer, 0 (off) or in [8, 100000])"},
      {R"({"eye": {"side": 1}})", R"(eye.side = 1: must be one of "right", "left")"},
      {R"({"eye": {"preset": "gullstrand"}})",
       R"(eye.preset = "gullstrand": must be one of "legrand", "boehme2008")"},
      {R"({"eye": {"gaze": {"target_mm": [0, 0, 500], "aim_axis": "both"}}})",
       R"(eye.gaze.aim_axis = "both": must be one of "visual", "optical")"},
      {R"({"schema": 1})", "schema = 1: must be a string"},
  });
}

TEST(SceneTypes, NonObjectWhereAnObjectIsExpected) {
  ExpectOnly("[1]", "(document) = [1]: must be an object");
  ExpectOnly(R"({"camera": 5})", "camera = 5: must be an object");
  ExpectOnly(R"({"eye": []})", "eye = []: must be an object");
  ExpectOnly(R"({"eye": {"gaze": true}})", "eye.gaze = true: must be an object");
  ExpectOnly(R"({"leds": [3]})", "leds[0] = 3: must be an object");
  ExpectOnly(R"({"leds": [{}, "led"]})", R"(leds[1] = "led": must be an object)");
  ExpectOnly(R"({"truth": "x"})", R"(truth = "x": must be an object)");
  ExpectOnly(R"({"leds": {}})", "leds = {}: must be an array");
}

// ---- ranges -------------------------------------------------------------------------------

TEST(SceneRanges, EveryRangedFieldRefusesOutOfRangeValues) {
  ExpectAllOnly({
      // eye
      {R"({"eye": {"eyeball_radius_mm": 4.9}})", "eye.eyeball_radius_mm = 4.9: must be in [5.0, 20.0]"},
      {R"({"eye": {"eyeball_radius_mm": 21}})", "eye.eyeball_radius_mm = 21: must be in [5.0, 20.0]"},
      {R"({"eye": {"cornea_radius_mm": 3}})", "eye.cornea_radius_mm = 3: must be in [4.0, 15.0]"},
      {R"({"eye": {"cornea_radius_mm": 15.5}})", "eye.cornea_radius_mm = 15.5: must be in [4.0, 15.0]"},
      {R"({"eye": {"cornea_centre_offset_mm": 0}})",
       "eye.cornea_centre_offset_mm = 0: must be in [1.0, 15.0]"},
      {R"({"eye": {"cornea_centre_offset_mm": 16}})",
       "eye.cornea_centre_offset_mm = 16: must be in [1.0, 15.0]"},
      {R"({"eye": {"iris_depth_mm": 0}})", "eye.iris_depth_mm = 0: must be in [0.5, 10.0]"},
      {R"({"eye": {"iris_depth_mm": 10.5}})", "eye.iris_depth_mm = 10.5: must be in [0.5, 10.0]"},
      {R"({"eye": {"iris_radius_mm": 0.5}})", "eye.iris_radius_mm = 0.5: must be in [1.0, 10.0]"},
      {R"({"eye": {"iris_radius_mm": 11}})", "eye.iris_radius_mm = 11: must be in [1.0, 10.0]"},
      {R"({"eye": {"pupil_radius_mm": 0.01}})", "eye.pupil_radius_mm = 0.01: must be in [0.05, 10.0]"},
      {R"({"eye": {"pupil_radius_mm": -2}})", "eye.pupil_radius_mm = -2: must be in [0.05, 10.0]"},
      {R"({"eye": {"cornea_refractive_index": 1.0}})",
       "eye.cornea_refractive_index = 1.0: must be in (1.0, 2.0]"},
      {R"({"eye": {"cornea_refractive_index": 2.5}})",
       "eye.cornea_refractive_index = 2.5: must be in (1.0, 2.0]"},
      {R"({"eye": {"kappa_horizontal_deg": 25}})",
       "eye.kappa_horizontal_deg = 25: must be in [-20.0, 20.0]"},
      {R"({"eye": {"kappa_vertical_deg": -21}})",
       "eye.kappa_vertical_deg = -21: must be in [-20.0, 20.0]"},
      {R"({"eye": {"gaze": {"horizontal_deg": 90}}})",
       "eye.gaze.horizontal_deg = 90: must be in (-90.0, 90.0)"},
      {R"({"eye": {"gaze": {"vertical_deg": -90}}})",
       "eye.gaze.vertical_deg = -90: must be in (-90.0, 90.0)"},
      {R"({"eye": {"gaze": {"torsion_deg": 91}}})",
       "eye.gaze.torsion_deg = 91: must be in [-90.0, 90.0]"},
      {R"({"eye": {"position_mm": [0, 0, 2e7]}})",
       "eye.position_mm[2] = 20000000.0: must be in [-100000.0, 100000.0]"},
      // camera
      {R"({"camera": {"resolution_px": [0, 480]}})",
       "camera.resolution_px[0] = 0: must be in [1.0, 16384.0]"},
      {R"({"camera": {"resolution_px": [640, 20000]}})",
       "camera.resolution_px[1] = 20000: must be in [1.0, 16384.0]"},
      {R"({"camera": {"focal_length_mm": 0}})",
       "camera.focal_length_mm = 0: must be in [0.1, 10000.0]"},
      {R"({"camera": {"pixel_pitch_um": -1}})",
       "camera.pixel_pitch_um = -1: must be in [0.1, 1000.0]"},
      {R"({"camera": {"sensor_size_mm": [0, 3]}})",
       "camera.sensor_size_mm[0] = 0: must be in [0.01, 1000.0]"},
      {R"({"camera": {"fx_px": 0}})", "camera.fx_px = 0: must be in [1.0, 10000000.0]"},
      {R"({"camera": {"fx_px": 1000, "fy_px": -5}})",
       "camera.fy_px = -5: must be in [1.0, 10000000.0]"},
      {R"({"camera": {"cx_px": 2e6}})", "camera.cx_px = 2000000.0: must be in [-1000000.0, 1000000.0]"},
      {R"({"camera": {"cy_px": -2e6}})", "camera.cy_px = -2000000.0: must be in [-1000000.0, 1000000.0]"},
      {R"({"camera": {"distortion": [0, 0, 0, 0, 2000]}})",
       "camera.distortion[4] = 2000: must be in [-1000.0, 1000.0]"},
      {R"({"camera": {"f_number": 0.2}})", "camera.f_number = 0.2: must be 0 (ideal pinhole) or in [0.5, 64]"},
      {R"({"camera": {"focus_distance_mm": 0}})",
       "camera.focus_distance_mm = 0: must be in [0.001, 10000000.0]"},
      // LEDs
      {R"({"leds": [{"viewing_angle_deg": 180}]})",
       "leds[0].viewing_angle_deg = 180: must be in [0.5, 179.0]"},
      {R"({"leds": [{"viewing_angle_deg": 0}]})",
       "leds[0].viewing_angle_deg = 0: must be in [0.5, 179.0]"},
      {R"({"leds": [{"radius_mm": 0}]})", "leds[0].radius_mm = 0: must be in [0.01, 50.0]"},
      {R"({"leds": [{}, {"radius_mm": 51}]})", "leds[1].radius_mm = 51: must be in [0.01, 50.0]"},
      {R"({"leds": [{"radiant_intensity_mw_sr": -1}]})",
       "leds[0].radiant_intensity_mw_sr = -1: must be in [0.0, 1000000.0]"},
      {R"({"leds": [{"wavelength_nm": 500}]})", "leds[0].wavelength_nm = 500: must be in [700.0, 1100.0]"},
      {R"({"leds": [{"wavelength_nm": 1200}]})", "leds[0].wavelength_nm = 1200: must be in [700.0, 1100.0]"},
      // truth
      {R"({"truth": {"pupil_contour_points": 4}})",
       "truth.pupil_contour_points = 4: must be an integer in [8, 100000]"},
      {R"({"truth": {"iris_contour_points": 100001}})",
       "truth.iris_contour_points = 100001: must be an integer, 0 (off) or in [8, 100000]"},
      {R"({"truth": {"limbus_contour_points": 7}})",
       "truth.limbus_contour_points = 7: must be an integer, 0 (off) or in [8, 100000]"},
  });
}

TEST(SceneRanges, BoundaryValuesAreAccepted) {
  const SceneDescription s = accepted(R"({
    "camera": {"f_number": 0.5, "resolution_px": [1, 16384]},
    "eye": {"pupil_radius_mm": 0.05, "kappa_horizontal_deg": 20, "kappa_vertical_deg": -20,
            "cornea_refractive_index": 2.0, "gaze": {"torsion_deg": -90}},
    "leds": [{"radiant_intensity_mw_sr": 0, "wavelength_nm": 700},
             {"wavelength_nm": 700, "position_mm": [-10, 0, 50]}]})");
  EXPECT_DOUBLE_EQ(s.camera.f_number, 0.5);
  EXPECT_EQ(s.camera.intrinsics.width_px, 1);
  EXPECT_EQ(s.camera.intrinsics.height_px, 16384);
  EXPECT_DOUBLE_EQ(s.eye.geometry.pupil_radius_mm, 0.05);
  EXPECT_DOUBLE_EQ(s.eye.gaze.torsion_deg, -90.0);
  ASSERT_EQ(s.leds.size(), 2u);
  EXPECT_DOUBLE_EQ(s.leds[0].wavelength_nm, 700.0);
  EXPECT_DOUBLE_EQ(s.leds[1].wavelength_nm, 700.0);
  EXPECT_DOUBLE_EQ(accepted(R"({"leds": [{"wavelength_nm": 1100}]})").leds[0].wavelength_nm, 1100.0);
  EXPECT_DOUBLE_EQ(accepted(R"({"camera": {"f_number": 64}})").camera.f_number, 64.0);
}

// f_number's rule is "0 or in [0.5, 64]"; every refusal of it should state that rule, not a
// plain interval that includes the refused values 0 < N < 0.5.
TEST(SceneRanges, FNumberRuleTextIsTheSameForEveryRefusal) {
  ExpectOnly(R"({"camera": {"f_number": 100}})",
             "camera.f_number = 100: must be 0 (ideal pinhole) or in [0.5, 64]");
  ExpectOnly(R"({"camera": {"f_number": -1}})",
             "camera.f_number = -1: must be 0 (ideal pinhole) or in [0.5, 64]");
}

// ---- consistency rules --------------------------------------------------------------------

TEST(SceneRules, PupilMustBeSmallerThanIris) {
  // The example of the specification.
  ExpectOnly(R"({"eye": {"pupil_radius_mm": 6.5}})",
             "eye.pupil_radius_mm = 6.5: must be less than eye.iris_radius_mm = 6.0");
  ExpectOnly(R"({"eye": {"pupil_radius_mm": 6.0}})",
             "eye.pupil_radius_mm = 6.0: must be less than eye.iris_radius_mm = 6.0");
}

// Extracts the first number after `marker` in `message`.
double number_after(const std::string& message, const std::string& marker) {
  const auto at = message.find(marker);
  if (at == std::string::npos) {
    ADD_FAILURE() << "no [" << marker << "] in [" << message << "]";
    return std::nan("");
  }
  return std::stod(message.substr(at + marker.size()));
}

TEST(SceneRules, CorneaMustBulgeOutOfTheEyeball) {
  const auto messages = problems_of(R"({"eye": {"eyeball_radius_mm": 15}})");
  ASSERT_EQ(messages.size(), 1u) << joined(messages);
  const std::string& m = messages[0];
  EXPECT_EQ(m.rfind("eye.cornea_centre_offset_mm = 5.6: the cornea must bulge out of the eyeball: "
                    "cornea_centre_offset_mm + cornea_radius_mm (",
                    0),
            0u)
      << m;
  EXPECT_NEAR(number_after(m, "cornea_radius_mm ("), 13.4, 1e-9) << m;
  const std::string tail = ") must exceed eye.eyeball_radius_mm = 15.0";
  EXPECT_TRUE(m.size() > tail.size() && m.compare(m.size() - tail.size(), tail.size(), tail) == 0)
      << m;
}

TEST(SceneRules, CorneaAndEyeballSpheresMustIntersect) {
  // The corneal sphere (r 15, centre 5 mm ahead) swallows the eyeball (R 5): no limbus.
  ExpectOnly(R"({"eye": {"eyeball_radius_mm": 5, "cornea_radius_mm": 15, "cornea_centre_offset_mm": 5}})",
             "eye.cornea_centre_offset_mm = 5.0: the corneal and eyeball spheres must intersect in a "
             "limbus: it must exceed |eyeball_radius_mm - cornea_radius_mm| = 10.0");
}

TEST(SceneRules, IrisPlaneMustLieInFrontOfTheRotationCentre) {
  ExpectOnly(R"({"eye": {"eyeball_radius_mm": 5, "cornea_radius_mm": 4, "cornea_centre_offset_mm": 3,
                         "iris_depth_mm": 8}})",
             "eye.iris_depth_mm = 8.0: the iris plane must lie in front of the rotation centre: less "
             "than 7.0 mm (cornea_centre_offset_mm + cornea_radius_mm)");
}

TEST(SceneRules, IrisMustLieUnderTheCornea) {
  const auto messages = problems_of(R"({"eye": {"iris_radius_mm": 6.6}})");
  ASSERT_EQ(messages.size(), 1u) << joined(messages);
  const std::string& m = messages[0];
  const std::string head =
      "eye.iris_radius_mm = 6.6: the iris must lie under the cornea: at eye.iris_depth_mm = 3.6 it "
      "must be less than ";
  EXPECT_EQ(m.rfind(head, 0), 0u) << m;
  // Corneal section at the iris plane: sqrt(7.8^2 - (13.4 - 3.6 - 5.6)^2).
  EXPECT_NEAR(number_after(m, "must be less than "), std::sqrt(7.8 * 7.8 - 4.2 * 4.2), 1e-9) << m;
  EXPECT_EQ(m.substr(m.size() - 3), " mm") << m;
}

TEST(SceneRules, IrisMustLieInsideTheEyeball) {
  // A 1 mm deep iris plane (z = 12.4) is in front of the 12 mm eyeball altogether.
  const auto messages = problems_of(R"({"eye": {"iris_depth_mm": 1, "iris_radius_mm": 3}})");
  ASSERT_EQ(messages.size(), 1u) << joined(messages);
  EXPECT_EQ(messages[0],
            "eye.iris_depth_mm = 1.0: puts the iris plane 12.4 mm in front of the rotation "
            "centre, outside the eyeball (eye.eyeball_radius_mm = 12.0)");
  // At 2.5 mm depth (z = 10.9, in front of the limbus plane) the eyeball's cross-section
  // (radius sqrt(144 - 10.9^2) = 5.02) is narrower than the cornea's (5.72): a 5.5 mm iris
  // fits under the cornea but not inside the eyeball.
  const auto narrow = problems_of(R"({"eye": {"iris_depth_mm": 2.5, "iris_radius_mm": 5.5}})");
  ASSERT_EQ(narrow.size(), 1u) << joined(narrow);
  EXPECT_EQ(narrow[0].rfind("eye.iris_radius_mm = 5.5: the iris must lie inside the eyeball: at "
                            "eye.iris_depth_mm = 2.5 it must be less than ",
                            0),
            0u)
      << narrow[0];
  EXPECT_NEAR(number_after(narrow[0], "must be less than "), std::sqrt(144.0 - 10.9 * 10.9), 1e-9);
}

TEST(SceneRules, IrisMustNotExceedTheLimbus) {
  const auto messages = problems_of(R"({"eye": {"iris_radius_mm": 6.4}})");
  ASSERT_EQ(messages.size(), 1u) << joined(messages);
  const std::string& m = messages[0];
  EXPECT_EQ(m.rfind("eye.iris_radius_mm = 6.4: must be at most the limbus radius ", 0), 0u) << m;
  // Limbus: z = (R^2 - r^2 + d^2) / 2d, radius sqrt(R^2 - z^2).
  const double z = (144.0 - 7.8 * 7.8 + 5.6 * 5.6) / (2.0 * 5.6);
  EXPECT_NEAR(number_after(m, "limbus radius "), std::sqrt(144.0 - z * z), 1e-9) << m;
  EXPECT_NE(m.find(" mm (from eyeball_radius_mm, cornea_radius_mm, cornea_centre_offset_mm)"),
            std::string::npos)
      << m;
  // The default iris (6.0) fits in the default limbus (6.28).
  accepted(R"({"eye": {"iris_radius_mm": 6.2}})");
}

TEST(SceneRules, CameraLedAndTargetMustBeOutsideTheEye) {
  {
    const auto messages = problems_of(R"({"camera": {"position_mm": [0, 0, 10]}})");
    ASSERT_EQ(messages.size(), 1u) << joined(messages);
    const std::string& m = messages[0];
    EXPECT_EQ(m.rfind("camera.position_mm = [0.0, 0.0, 10.0]: must be more than ", 0), 0u) << m;
    EXPECT_NEAR(number_after(m, "must be more than "), 13.4, 1e-9) << m;
    EXPECT_NE(m.find(" mm from eye.position_mm (it is 10.0 mm away)"), std::string::npos) << m;
  }
  {
    const auto messages = problems_of(R"({"leds": [{}, {"position_mm": [0, 5, 0]}]})");
    ASSERT_EQ(messages.size(), 1u) << joined(messages);
    const std::string& m = messages[0];
    EXPECT_EQ(m.rfind("leds[1].position_mm = [0.0, 5.0, 0.0]: must be more than ", 0), 0u) << m;
    EXPECT_NE(m.find(" mm from eye.position_mm (it is 5.0 mm away)"), std::string::npos) << m;
  }
  {
    // The fixation target needs 10 mm more than the eye's reach (13.4 mm).
    ExpectOnly(R"({"eye": {"gaze": {"target_mm": [0, 0, 20]}}})",
               "eye.gaze.target_mm = [0.0, 0.0, 20.0]: must be more than 23.4 mm from "
               "eye.position_mm (it is 20.0 mm away)");
  }
  {
    // Relative to the eye's position, not the origin.
    const auto messages = problems_of(R"({"eye": {"position_mm": [100, 0, 0]},
                                          "camera": {"position_mm": [100, 0, 13]}})");
    ASSERT_EQ(messages.size(), 1u) << joined(messages);
    EXPECT_TRUE(HasMessageStartingWith(messages, "camera.position_mm = [100.0, 0.0, 13.0]: must be more than "));
    accepted(R"({"eye": {"position_mm": [100, 0, 0]}, "camera": {"position_mm": [100, 0, 14]}})");
  }
}

// Derived quantities in messages should be printed as a reader expects them (13.4, not the
// round-off 13.399999999999999 of 5.6 + 7.8).
TEST(SceneRules, DerivedNumbersInMessagesHaveNoRoundOffNoise) {
  ExpectOnly(R"({"camera": {"position_mm": [0, 0, 10]}})",
             "camera.position_mm = [0.0, 0.0, 10.0]: must be more than 13.4 mm from eye.position_mm "
             "(it is 10.0 mm away)");
  ExpectOnly(R"({"eye": {"eyeball_radius_mm": 15}})",
             "eye.cornea_centre_offset_mm = 5.6: the cornea must bulge out of the eyeball: "
             "cornea_centre_offset_mm + cornea_radius_mm (13.4) must exceed eye.eyeball_radius_mm = 15.0");
}

// A camera placed at the eye's centre (no look_at_mm given) must be reported as a camera
// position problem, not as a problem of the look_at_mm field that the document does not have.
TEST(SceneRules, CameraAtTheEyeCentreIsReportedAsItsPosition) {
  const auto messages = problems_of(R"({"camera": {"position_mm": [0, 0, 0]}})");
  EXPECT_TRUE(HasMessageStartingWith(messages, "camera.position_mm = [0.0, 0.0, 0.0]"));
  EXPECT_FALSE(HasMessageStartingWith(messages, "camera.look_at_mm"));
}

TEST(SceneRules, CameraPose) {
  ExpectOnly(R"({"camera": {"look_at_mm": [0, 0, 50]}})",
             "camera.look_at_mm = [0.0, 0.0, 50.0]: must differ from camera.position_mm");
  ExpectOnly(R"({"camera": {"up": [0, 0, 1]}})",
             "camera.up = [0.0, 0.0, 1.0]: must be a non-zero direction not parallel to the "
             "viewing direction");
  ExpectOnly(R"({"camera": {"up": [0, 0, -3]}})",
             "camera.up = [0.0, 0.0, -3.0]: must be a non-zero direction not parallel to the "
             "viewing direction");
  ExpectOnly(R"({"camera": {"up": [0, 0, 0]}})",
             "camera.up = [0.0, 0.0, 0.0]: must be a non-zero direction not parallel to the "
             "viewing direction");
  ExpectOnly(R"({"camera": {"look_at_mm": [0, 0, 0],
                            "rotation_world_from_camera": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}})",
             "camera.rotation_world_from_camera: give either rotation_world_from_camera or "
             "look_at_mm/up, not both");
  ExpectOnly(R"({"camera": {"up": [0, 1, 0],
                            "rotation_world_from_camera": [[1, 0, 0], [0, -1, 0], [0, 0, -1]]}})",
             "camera.rotation_world_from_camera: give either rotation_world_from_camera or "
             "look_at_mm/up, not both");
  ExpectOnly(R"({"camera": {"rotation_world_from_camera": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}})",
             "camera.rotation_world_from_camera = [[1,0,0],[0,1,0],[0,0,2]]: must be a rotation "
             "(orthonormal to 1e-6, determinant +1)");
  // Orthonormal but a reflection.
  ExpectOnly(R"({"camera": {"rotation_world_from_camera": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}})",
             "camera.rotation_world_from_camera = [[1,0,0],[0,1,0],[0,0,-1]]: must be a rotation "
             "(orthonormal to 1e-6, determinant +1)");
}

TEST(SceneRules, ValidRotationIsUsed) {
  // Looking down -z from +z, image x = world x, image y (down) = world -y.
  const SceneDescription s = accepted(
      R"({"camera": {"rotation_world_from_camera": [[1, 0, 0], [0, -1, 0], [0, 0, -1]]}})");
  eyeray::core::Mat3 expected;
  expected << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  EXPECT_LT((s.camera.rotation_world_from_camera - expected).norm(), 1e-12);
}

TEST(SceneRules, IntrinsicsGivenTwoWaysAreRefused) {
  ExpectOnly(R"({"camera": {"fx_px": 1000, "focal_length_mm": 4}})",
             "camera.fx_px: give either fx_px/fy_px or focal_length_mm with pixel_pitch_um or "
             "sensor_size_mm, not both");
  ExpectOnly(R"({"camera": {"fx_px": 1000, "fy_px": 1000, "sensor_size_mm": [4, 3]}})",
             "camera.fx_px: give either fx_px/fy_px or focal_length_mm with pixel_pitch_um or "
             "sensor_size_mm, not both");
  ExpectOnly(R"({"camera": {"pixel_pitch_um": 3, "sensor_size_mm": [4, 3]}})",
             "camera.sensor_size_mm: give either pixel_pitch_um or sensor_size_mm, not both");
  ExpectOnly(R"({"camera": {"fy_px": 1000}})", "camera.fx_px: required with fy_px");
}

TEST(SceneRules, LedAimGivenTwoWaysOrZero) {
  ExpectOnly(R"({"leds": [{"aim_direction": [0, 0, -1], "aim_target_mm": [0, 0, 0]}]})",
             "leds[0].aim_direction: give either aim_direction or aim_target_mm, not both");
  ExpectOnly(R"({"leds": [{"aim_direction": [0, 0, 0]}]})",
             "leds[0].aim_direction = [0.0, 0.0, 0.0]: the aim must be a non-zero direction (a "
             "target away from the LED)");
  ExpectOnly(R"({"leds": [{"position_mm": [20, 0, 40], "aim_target_mm": [20, 0, 40]}]})",
             "leds[0].aim_target_mm = [20.0, 0.0, 40.0]: the aim must be a non-zero direction (a "
             "target away from the LED)");
}

TEST(SceneRules, GazeGivenTwoWaysOrAimAxisWithoutTarget) {
  ExpectOnly(R"({"eye": {"gaze": {"target_mm": [0, 0, 500], "horizontal_deg": 3}}})",
             "eye.gaze.target_mm: give either target_mm or horizontal_deg/vertical_deg, not both");
  ExpectOnly(R"({"eye": {"gaze": {"target_mm": [0, 0, 500], "vertical_deg": 3}}})",
             "eye.gaze.target_mm: give either target_mm or horizontal_deg/vertical_deg, not both");
  ExpectOnly(R"({"eye": {"gaze": {"aim_axis": "optical"}}})",
             "eye.gaze.aim_axis: only applies with eye.gaze.target_mm");
  ExpectOnly(R"({"eye": {"gaze": {"horizontal_deg": 10, "aim_axis": "visual"}}})",
             "eye.gaze.aim_axis: only applies with eye.gaze.target_mm");
}

TEST(SceneRules, WrongSchemaString) {
  ExpectOnly(R"({"schema": "eyeray.scene/2"})",
             R"(schema = "eyeray.scene/2": must be "eyeray.scene/1")");
  ExpectOnly(R"({"schema": "eyeray.truth/1"})",
             R"(schema = "eyeray.truth/1": must be "eyeray.scene/1")");
}

// ---- several problems at once -------------------------------------------------------------

TEST(SceneProblems, AllParseProblemsAreReported) {
  const auto messages = problems_of(R"({
    "schema": "eyeray.scene/0",
    "extra": true,
    "eye": {"pupil_radius_mm": 0.01, "side": "middle"},
    "camera": {"f_number": 0.2, "resolution_px": [640.5, 480]},
    "leds": [{"wavelength_nm": 500}, {"viewing_angle_deg": 180}],
    "truth": {"pupil_contour_points": 2}})");
  EXPECT_GT(messages.size(), 1u);
  EXPECT_EQ(messages.size(), 9u) << joined(messages);
  EXPECT_TRUE(HasMessage(messages, R"(schema = "eyeray.scene/0": must be "eyeray.scene/1")"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "extra: unknown key"));
  EXPECT_TRUE(HasMessage(messages, "eye.pupil_radius_mm = 0.01: must be in [0.05, 10.0]"));
  EXPECT_TRUE(HasMessage(messages, R"(eye.side = "middle": must be one of "right", "left")"));
  EXPECT_TRUE(HasMessage(messages, "camera.f_number = 0.2: must be 0 (ideal pinhole) or in [0.5, 64]"));
  EXPECT_TRUE(HasMessage(messages, "camera.resolution_px = [640.5,480]: must be two integers in [1, 16384]"));
  EXPECT_TRUE(HasMessage(messages, "leds[0].wavelength_nm = 500: must be in [700.0, 1100.0]"));
  EXPECT_TRUE(HasMessage(messages, "leds[1].viewing_angle_deg = 180: must be in [0.5, 179.0]"));
  EXPECT_TRUE(HasMessage(messages, "truth.pupil_contour_points = 2: must be an integer in [8, 100000]"));
}

TEST(SceneProblems, AllConsistencyProblemsAreReported) {
  const auto messages = problems_of(R"({
    "eye": {"pupil_radius_mm": 6.5, "gaze": {"target_mm": [0, 0, 15]}},
    "camera": {"position_mm": [0, 0, 8]},
    "leds": [{"position_mm": [3, 0, 0]}]})");
  EXPECT_EQ(messages.size(), 4u) << joined(messages);
  EXPECT_TRUE(HasMessage(messages, "eye.pupil_radius_mm = 6.5: must be less than eye.iris_radius_mm = 6.0"));
  EXPECT_TRUE(HasMessageStartingWith(messages, "camera.position_mm = [0.0, 0.0, 8.0]: must be more than "));
  EXPECT_TRUE(HasMessageStartingWith(messages, "leds[0].position_mm = [3.0, 0.0, 0.0]: must be more than "));
  EXPECT_TRUE(HasMessageStartingWith(messages, "eye.gaze.target_mm = [0.0, 0.0, 15.0]: must be more than 23.4 mm"));
}

TEST(SceneProblems, ValidationErrorWhatJoinsTheMessages) {
  try {
    parse_scene(doc(R"({"eye": {"pupil_radius_mm": 0.01}, "camera": {"f_number": 0.2}})"));
    FAIL() << "accepted";
  } catch (const ValidationError& e) {
    ASSERT_EQ(e.messages().size(), 2u) << joined(e.messages());
    EXPECT_EQ(std::string(e.what()), e.messages()[0] + "\n" + e.messages()[1]);
  }
}

// ---- intrinsics ---------------------------------------------------------------------------

TEST(SceneIntrinsics, FocalLengthAndSensorSize) {
  const SceneDescription s = accepted(R"({"camera": {
    "resolution_px": [1280, 960], "focal_length_mm": 8, "sensor_size_mm": [6.4, 4.0]}})");
  const auto& in = s.camera.intrinsics;
  EXPECT_EQ(in.width_px, 1280);
  EXPECT_EQ(in.height_px, 960);
  EXPECT_NEAR(in.fx_px, 8.0 * 1280 / 6.4, 1e-9);  // 1600
  EXPECT_NEAR(in.fy_px, 8.0 * 960 / 4.0, 1e-9);   // 1920
  EXPECT_DOUBLE_EQ(in.cx_px, 639.5);
  EXPECT_DOUBLE_EQ(in.cy_px, 479.5);
}

TEST(SceneIntrinsics, SensorSizeWithDefaultFocalLength) {
  const SceneDescription s = accepted(R"({"camera": {"sensor_size_mm": [3.2, 2.4]}})");
  EXPECT_NEAR(s.camera.intrinsics.fx_px, 4.0 * 640 / 3.2, 1e-9);
  EXPECT_NEAR(s.camera.intrinsics.fy_px, 4.0 * 480 / 2.4, 1e-9);
}

TEST(SceneIntrinsics, FocalLengthAndPixelPitch) {
  EXPECT_NEAR(accepted(R"({"camera": {"focal_length_mm": 8}})").camera.intrinsics.fx_px,
              8.0 / 0.003, 1e-9);
  const SceneDescription s = accepted(R"({"camera": {"focal_length_mm": 35, "pixel_pitch_um": 5}})");
  EXPECT_NEAR(s.camera.intrinsics.fx_px, 7000.0, 1e-9);
  EXPECT_NEAR(s.camera.intrinsics.fy_px, 7000.0, 1e-9);
  EXPECT_NEAR(accepted(R"({"camera": {"pixel_pitch_um": 5}})").camera.intrinsics.fy_px, 800.0, 1e-9);
}

TEST(SceneIntrinsics, FxAloneGivesSquarePixels) {
  const SceneDescription s = accepted(R"({"camera": {"fx_px": 2500, "resolution_px": [1000, 800]}})");
  EXPECT_DOUBLE_EQ(s.camera.intrinsics.fx_px, 2500.0);
  EXPECT_DOUBLE_EQ(s.camera.intrinsics.fy_px, 2500.0);
  EXPECT_DOUBLE_EQ(s.camera.intrinsics.cx_px, 499.5);
  EXPECT_DOUBLE_EQ(s.camera.intrinsics.cy_px, 399.5);
}

TEST(SceneIntrinsics, ExplicitValuesAndDistortion) {
  const SceneDescription s = accepted(R"({"camera": {
    "fx_px": 2500, "fy_px": 2400, "cx_px": 300.25, "cy_px": -10,
    "distortion": [-0.1, 0.02, 0.001, -0.002, 0.003]}})");
  const auto& in = s.camera.intrinsics;
  EXPECT_DOUBLE_EQ(in.fx_px, 2500.0);
  EXPECT_DOUBLE_EQ(in.fy_px, 2400.0);
  EXPECT_DOUBLE_EQ(in.cx_px, 300.25);
  EXPECT_DOUBLE_EQ(in.cy_px, -10.0);
  EXPECT_DOUBLE_EQ(in.distortion[0], -0.1);
  EXPECT_DOUBLE_EQ(in.distortion[1], 0.02);
  EXPECT_DOUBLE_EQ(in.distortion[2], 0.001);
  EXPECT_DOUBLE_EQ(in.distortion[3], -0.002);
  EXPECT_DOUBLE_EQ(in.distortion[4], 0.003);
}

// ---- build_scene --------------------------------------------------------------------------

TEST(SceneBuild, AutomaticFocusIsTheDepthOfTheCornealApex) {
  const double h = 12.0, v = -7.0;
  const Vec3 eye_pos(2.0, -3.0, 1.0), cam_pos(40.0, 20.0, 60.0), look_at(0.0, 0.0, 0.0);
  Json d = doc(R"({
    "eye": {"position_mm": [2, -3, 1], "gaze": {"horizontal_deg": 12, "vertical_deg": -7, "torsion_deg": 10}},
    "camera": {"position_mm": [40, 20, 60], "look_at_mm": [0, 0, 0]}})");
  const SceneDescription s = parse_scene(d);
  ASSERT_TRUE(s.focus_distance_auto);
  const auto scene = eyeray::scene::build_scene(s);

  // Independently: R = Ry(h) Rx(-v) Rz(t); apex = position + R (0, 0, 5.6 + 7.8).
  const double hr = h * kPi / 180.0, vr = v * kPi / 180.0, tr = 10.0 * kPi / 180.0;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(hr, Vec3::UnitY()) *
                             Eigen::AngleAxisd(-vr, Vec3::UnitX()) *
                             Eigen::AngleAxisd(tr, Vec3::UnitZ()))
                                .toRotationMatrix();
  const Vec3 apex = eye_pos + r * Vec3(0.0, 0.0, 5.6 + 7.8);
  // Same direction by the closed form of the Fick angles.
  ExpectVecNear(apex - eye_pos,
                13.4 * Vec3(std::sin(hr) * std::cos(vr), std::sin(vr), std::cos(hr) * std::cos(vr)),
                1e-12);
  ExpectVecNear(scene.eye.apex_world(), apex, 1e-12);

  const Vec3 forward = (look_at - cam_pos).normalized();
  ExpectVecNear(scene.camera.rotation_world_from_camera().col(2), forward, 1e-12);
  const double expected = forward.dot(apex - cam_pos);
  EXPECT_NEAR(scene.camera.parameters().focus_distance_mm, expected, 1e-9);
  // Not simply the distance to the eye centre or to the apex.
  EXPECT_GT(std::abs(expected - (apex - cam_pos).norm()), 0.1);
  EXPECT_GT(std::abs(expected - forward.dot(eye_pos - cam_pos)), 1.0);
}

TEST(SceneBuild, ExplicitFocusDistanceIsKept) {
  const SceneDescription s = accepted(R"({"camera": {"focus_distance_mm": 123.5, "f_number": 2.8}})");
  EXPECT_FALSE(s.focus_distance_auto);
  const auto scene = eyeray::scene::build_scene(s);
  EXPECT_DOUBLE_EQ(scene.camera.parameters().focus_distance_mm, 123.5);
  EXPECT_DOUBLE_EQ(scene.camera.parameters().f_number, 2.8);
}

TEST(SceneBuild, DefaultSceneFocusesOnTheApex) {
  const auto scene = eyeray::scene::build_scene(accepted("{}"));
  // Camera at z = 50 looking down -z; apex at z = 13.4.
  EXPECT_NEAR(scene.camera.parameters().focus_distance_mm, 50.0 - 13.4, 1e-12);
  EXPECT_EQ(scene.truth.pupil_contour_points, 64);
}

TEST(SceneBuild, LedsAreBuiltInOrder) {
  const auto scene = eyeray::scene::build_scene(accepted(R"({"leds": [
    {"position_mm": [-20, 0, 50], "viewing_angle_deg": 120}, {"position_mm": [20, 0, 50]}]})"));
  ASSERT_EQ(scene.leds.size(), 2u);
  ExpectVecNear(scene.leds[0].position_world(), Vec3(-20.0, 0.0, 50.0), 0.0);
  ExpectVecNear(scene.leds[1].position_world(), Vec3(20.0, 0.0, 50.0), 0.0);
  // A 120 deg viewing angle is Lambertian.
  EXPECT_NEAR(scene.leds[0].profile_exponent(), 1.0, 1e-12);
}

TEST(SceneBuild, UnreachableTargetIsAValidationErrorNamingTheField) {
  const std::pair<const char*, const char*> cases[] = {{"[0, -1000, 0]", "[0.0, -1000.0, 0.0]"},
                                                       {"[0, 0, -1000]", "[0.0, 0.0, -1000.0]"}};
  for (const auto& [target, shown] : cases) {
    const SceneDescription s =
        accepted(std::string(R"({"eye": {"gaze": {"target_mm": )") + target + "}}}");
    try {
      eyeray::scene::build_scene(s);
      FAIL() << "target " << target << " behind or straight below the eye was fixated";
    } catch (const ValidationError& e) {
      ASSERT_EQ(e.messages().size(), 1u);
      const std::string& m = e.messages()[0];
      const std::string prefix = std::string("eye.gaze.target_mm = ") + shown + ": ";
      EXPECT_EQ(m.rfind(prefix, 0), 0u) << m;
      // Either the Newton solve finds no rotation, or the rotation found is beyond +-90 deg.
      const bool explained = m.find("beyond (-90, 90)") != std::string::npos ||
                             m.find("no eye rotation puts the visual axis through the target") !=
                                 std::string::npos;
      EXPECT_TRUE(explained) << m;
    }
  }
}

// A tiny (but accepted) viewing angle must not give a non-finite emission profile.
TEST(SceneBuild, TinyViewingAngleIsRefusedOrGivesAFiniteProfile) {
  const Json d = doc(R"({"leds": [{"viewing_angle_deg": 1e-7}]})");
  try {
    const auto scene = eyeray::scene::build_scene(parse_scene(d));
    ASSERT_EQ(scene.leds.size(), 1u);
    const double m = scene.leds[0].profile_exponent();
    EXPECT_TRUE(std::isfinite(m) && m > 0.0) << "profile exponent " << m;
  } catch (const ValidationError& e) {
    EXPECT_TRUE(HasMessageStartingWith(e.messages(), "leds[0].viewing_angle_deg = "));
  }
}

// ---- files --------------------------------------------------------------------------------

TEST(SceneFile, LoadsAnExample) {
  const auto s = load_scene_file(fs::path(EYERAY_SOURCE_DIR) / "examples" / "near-eye.json");
  ExpectVecNear(s.camera.position_mm, Vec3(8.0, -24.0, 36.0), 0.0);
  EXPECT_NEAR(s.camera.intrinsics.fx_px, 2.8 / 0.003, 1e-9);
  EXPECT_DOUBLE_EQ(s.camera.f_number, 4.0);
  EXPECT_DOUBLE_EQ(s.eye.geometry.pupil_radius_mm, 2.5);
  ASSERT_EQ(s.leds.size(), 2u);
  EXPECT_DOUBLE_EQ(s.leds[1].radius_mm, 0.5);
}

TEST(SceneFile, MalformedJsonNamesTheFile) {
  TempDir dir;
  const fs::path file = dir.path() / "broken.json";
  write(file, "{\n  \"camera\": {\"position_mm\": [0, 0, 50]\n");
  try {
    load_scene_file(file);
    FAIL() << "malformed JSON accepted";
  } catch (const ValidationError& e) {
    ASSERT_EQ(e.messages().size(), 1u) << joined(e.messages());
    const std::string& m = e.messages()[0];
    EXPECT_EQ(m.rfind(file.string() + ": not valid JSON: ", 0), 0u) << m;
  }
}

TEST(SceneFile, InvalidSceneInAFileReportsTheFieldMessages) {
  TempDir dir;
  const fs::path file = dir.path() / "scene.json";
  write(file, R"({"eye": {"pupil_radius_mm": 0.01}})");
  try {
    load_scene_file(file);
    FAIL() << "invalid scene accepted";
  } catch (const ValidationError& e) {
    EXPECT_TRUE(HasMessage(e.messages(), "eye.pupil_radius_mm = 0.01: must be in [0.05, 10.0]"));
  }
}

TEST(SceneFile, MissingFileNamesTheFile) {
  TempDir dir;
  const fs::path file = dir.path() / "does-not-exist.json";
  try {
    load_scene_file(file);
    FAIL() << "a missing file loaded";
  } catch (const ValidationError& e) {
    ASSERT_EQ(e.messages().size(), 1u) << joined(e.messages());
    EXPECT_EQ(e.messages()[0], file.string() + ": cannot open the file");
  }
}

// Issue 14: a scene file is read only if it is a regular file (a FIFO would block the reader
// for ever); a parse error says where, without quoting the file (any file may be named as a
// scene); a repeated key is quoted with its control characters escaped.
TEST(SceneFile, OnlyRegularFilesAreReadAndTheirContentIsNotEchoed) {
  TempDir dir;
  const fs::path fifo = dir.path() / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    load_scene_file(fifo);
    FAIL() << "a FIFO was read";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.messages(), std::vector<std::string>{fifo.string() + ": not a regular file"});
  }
  // An unterminated string makes the parser's token the whole line; a token may also forge
  // the parser's own "'; expected" continuation.
  for (const std::string text : {std::string("\"hunter2-password\n"), std::string("\"x'; expected hunter2\n"),
                                  std::string("[1, 2, hunter2]")}) {
    const fs::path secret = dir.path() / "secret.txt";
    write(secret, text);
    try {
      load_scene_file(secret);
      ADD_FAILURE() << "a text file was read as a scene";
    } catch (const ValidationError& e) {
      ASSERT_EQ(e.messages().size(), 1u);
      EXPECT_EQ(e.messages()[0].find("hunter2"), std::string::npos) << e.messages()[0];
      EXPECT_EQ(e.messages()[0].rfind(secret.string() + ": not valid JSON: [json.exception.parse_error.101] parse "
                                      "error at line ", 0),
                0u)
          << e.messages()[0];
    }
  }
  const fs::path dup = dir.path() / "dup.json";
  write(dup, "{\"a\\u001b[31mb\": 1, \"a\\u001b[31mb\": 2}");
  try {
    load_scene_file(dup);
    FAIL() << "a repeated key was accepted";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.messages(), std::vector<std::string>{dup.string() + ": the key \"a\\u001b[31mb\" appears twice in one object"});
  }
}

TEST(SceneFile, EmptyFileNamesTheFile) {
  TempDir dir;
  const fs::path file = dir.path() / "empty.json";
  write(file, "");
  try {
    load_scene_file(file);
    FAIL() << "an empty file loaded";
  } catch (const ValidationError& e) {
    ASSERT_EQ(e.messages().size(), 1u) << joined(e.messages());
    EXPECT_EQ(e.messages()[0].rfind(file.string() + ": not valid JSON: ", 0), 0u) << e.messages()[0];
  }
}

// A number too large for a double is a JSON problem of the file, like a syntax error; it must
// not escape as a raw nlohmann out_of_range exception.
TEST(SceneFile, NumberOverflowIsAValidationErrorNamingTheFile) {
  TempDir dir;
  const fs::path file = dir.path() / "overflow.json";
  write(file, R"({"eye": {"pupil_radius_mm": 1e400}})");
  try {
    load_scene_file(file);
    FAIL() << "1e400 accepted";
  } catch (const ValidationError& e) {
    ASSERT_FALSE(e.messages().empty());
    EXPECT_EQ(e.messages()[0].rfind(file.string() + ": ", 0), 0u) << joined(e.messages());
  } catch (const std::exception& e) {
    FAIL() << "not a ValidationError: " << e.what();
  }
}

}  // namespace

// ---- rules added after review ------------------------------------------------------------

namespace {

std::vector<std::string> file_problems(const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / "eyeray_test_scene_file.json";
  {
    std::ofstream out(path);
    out << text;
  }
  std::vector<std::string> messages;
  try {
    eyeray::scene::load_scene_file(path);
  } catch (const ValidationError& e) {
    messages = e.messages();
  }
  std::filesystem::remove(path);
  return messages;
}

TEST(SceneReview, DerivedFocalLengthMustBeUsable) {
  const auto m = problems_of(
      R"({"camera": {"focal_length_mm": 10000, "sensor_size_mm": [0.01, 0.01]}})");
  ASSERT_EQ(m.size(), 2u) << joined(m);
  EXPECT_EQ(m[0].rfind("camera.fx_px = ", 0), 0u) << m[0];
  EXPECT_NE(m[0].find("(derived from focal_length_mm and pixel_pitch_um or sensor_size_mm): must be "
                      "in [1, 1e7] px"),
            std::string::npos);
  EXPECT_EQ(m[1].rfind("camera.fy_px = ", 0), 0u) << m[1];
}

TEST(SceneReview, DistortionThatFoldsInsideTheImageIsRefused) {
  // k1 = -1: d/dr [r (1 - r^2)] = 1 - 3 r^2 vanishes at r = 1/sqrt(3) = 0.577, where the
  // distorted radius peaks at 0.385. A 640 x 480 image with fx = 500 has corners at
  // normalised radius hypot(320, 240) / 500 = 0.8: folded.
  const auto m = problems_of(
      R"({"camera": {"fx_px": 500, "distortion": [-1, 0, 0, 0, 0]}})");
  ASSERT_EQ(m.size(), 1u) << joined(m);
  EXPECT_EQ(m[0].rfind("camera.distortion = [-1,0,0,0,0]: the radial distortion folds back at "
                       "normalised radius 0.5773502692 (distorted radius 0.3849001795), inside "
                       "the image (its corners reach 0.8",
                       0),
            0u)
      << m[0];
  // The same lens with a long focal length keeps the image inside the one-to-one domain.
  accepted(R"({"camera": {"fx_px": 2000, "distortion": [-1, 0, 0, 0, 0]}})");
}

TEST(SceneReview, DuplicateKeysAndDeepNestingInFilesAreRefused) {
  const auto dup = file_problems(R"({"eye": {"pupil_radius_mm": 2, "pupil_radius_mm": 3}})");
  ASSERT_EQ(dup.size(), 1u);
  EXPECT_NE(dup[0].find(": the key \"pupil_radius_mm\" appears twice in one object"),
            std::string::npos)
      << dup[0];
  // The same key in two different objects is fine.
  EXPECT_TRUE(file_problems(R"({"eye": {"position_mm": [0, 0, 0]}, "camera": {"position_mm": [0, 0, 60]}})").empty());
  const std::string deep = "{\"camera\": " + std::string(1000, '[') + std::string(1000, ']') + "}";
  const auto nested = file_problems(deep);
  ASSERT_EQ(nested.size(), 1u);
  EXPECT_NE(nested[0].find(": nested more than 32 levels deep"), std::string::npos) << nested[0];
}

TEST(SceneReview, DeepValuesInMemoryAreSummarisedNotDumped) {
  // parse_scene on an in-memory document (no parser callback): the message must not try to
  // print the whole value.
  Json deep = Json::array();
  for (int i = 0; i < 200000; ++i) {  // deep enough to overflow a recursive dump()
    Json outer = Json::array();
    outer.push_back(std::move(deep));
    deep = std::move(outer);
  }
  Json d;
  d["camera"] = std::move(deep);
  const auto m = problems_of_json(d);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0], "camera = (an array of 1 element): must be an object");
}

TEST(SceneReview, ContoursCanBeSwitchedOffAndTinyDirectionsAreDirections) {
  const auto s = accepted(R"({"truth": {"iris_contour_points": 0, "limbus_contour_points": 0},
                             "leds": [{"position_mm": [20, 0, 50], "aim_direction": [1e-10, 0, 0]}]})");
  EXPECT_EQ(s.truth.iris_contour_points, 0);
  EXPECT_EQ(s.truth.limbus_contour_points, 0);
  ASSERT_EQ(s.leds.size(), 1u);
  EXPECT_NEAR((s.leds[0].aim_direction - Vec3::UnitX()).norm(), 0.0, 1e-15);
}

TEST(SceneReview, LedClearanceIncludesItsRadius) {
  // The eye fits in a ball of radius 13.4 mm (the apex distance); an LED of radius 1 mm must
  // keep its centre more than 14.4 mm away.
  const auto m = problems_of(R"({"leds": [{"position_mm": [0, 0, 14.0], "radius_mm": 1.0}]})");
  ASSERT_EQ(m.size(), 1u) << joined(m);
  EXPECT_EQ(m[0], "leds[0].position_mm = [0.0, 0.0, 14.0]: must be more than 14.4 mm from "
                  "eye.position_mm (it is 14.0 mm away)");
  accepted(R"({"leds": [{"position_mm": [0, 0, 14.5], "radius_mm": 1.0}]})");
}

// ---- the render section ------------------------------------------------------------------

TEST(SceneRender, DefaultsAndValues) {
  const SceneDescription d = accepted("{}");
  EXPECT_EQ(d.render.samples_per_pixel, 64);
  EXPECT_EQ(d.render.shading_samples_per_pixel, 16);
  EXPECT_EQ(d.render.seed, 0u);
  EXPECT_EQ(d.render.max_bounces, 8);
  EXPECT_TRUE(d.render.depth_of_field);
  EXPECT_TRUE(d.render.environment.black());
  EXPECT_EQ(d.render.coverage_samples_per_axis, 8);
  EXPECT_FALSE(d.white_radiance.has_value());
  // The tear film's index at 850 nm by the Cauchy fit, as tabulated in nir-optics.md section 4.
  EXPECT_NEAR(d.materials.tear_film_index, 1.3288, 5e-5);
  EXPECT_EQ(d.materials.iris_texture, "light");
  const SceneDescription e = accepted(R"({"render": {"samples_per_pixel": 3, "seed": 9, "max_bounces": 0,
      "shading_samples_per_pixel": 0,
      "depth_of_field": false, "background_radiance": 0.5, "coverage_samples_per_axis": 2,
      "white_radiance": 0.01, "materials": {"sclera_albedo": 0.7, "iris_albedo": 0.2,
      "fundus_reflectance": 0, "iris_texture": "dark", "iris_texture_seed": 4, "tear_film_index": 1.4}}})");
  EXPECT_EQ(e.render.samples_per_pixel, 3);
  EXPECT_EQ(e.render.shading_samples_per_pixel, 0);
  EXPECT_EQ(e.render.seed, 9u);
  EXPECT_EQ(e.render.max_bounces, 0);
  EXPECT_FALSE(e.render.depth_of_field);
  EXPECT_EQ(e.render.environment.zenith_radiance, 0.5);
  EXPECT_EQ(e.render.environment.nadir_radiance, 0.5);
  EXPECT_EQ(e.render.coverage_samples_per_axis, 2);
  EXPECT_EQ(*e.white_radiance, 0.01);
  EXPECT_EQ(e.materials.sclera_albedo, 0.7);
  EXPECT_EQ(e.materials.iris_albedo, 0.2);
  EXPECT_EQ(e.materials.fundus_reflectance, 0.0);
  EXPECT_EQ(e.materials.iris_texture, "dark");
  EXPECT_EQ(e.materials.iris_texture_seed, 4u);
  EXPECT_EQ(e.materials.tear_film_index, 1.4);
}

// Dispersion: the tear film's index is taken at the render's one wavelength, the sensor's (or
// the LEDs'), against the values nir-optics.md section 4 tabulates from the Cauchy fit; an
// LED at another wavelength than the render's is refused.
TEST(SceneRender, TearFilmIndexFollowsTheRenderWavelength) {
  const SceneDescription at_940 = accepted(R"({"camera": {"f_number": 4, "pixel_pitch_um": 3}, "sensor": {"wavelength_nm": 940}, "leds": [{}]})");
  EXPECT_NEAR(at_940.materials.tear_film_index, 1.3277, 5e-5);
  EXPECT_EQ(at_940.leds[0].wavelength_nm, 940.0);
  EXPECT_NEAR(accepted(R"({"leds": [{"wavelength_nm": 940}]})").materials.tear_film_index, 1.3277, 5e-5);
  // A given index is kept as given, at any wavelength.
  EXPECT_EQ(accepted(R"({"camera": {"f_number": 4, "pixel_pitch_um": 3}, "sensor": {"wavelength_nm": 940},
                      "render": {"materials": {"tear_film_index": 1.337}}})")
                .materials.tear_film_index, 1.337);
  ExpectAllOnly({
      {R"({"leds": [{}, {"wavelength_nm": 940, "position_mm": [-10, 0, 50]}]})",
       "leds[1].wavelength_nm = 940.0: must equal leds[0].wavelength_nm = 850.0 (the render is monochrome: one "
       "wavelength for every LED)"},
      {R"({"camera": {"f_number": 4, "pixel_pitch_um": 3}, "sensor": {"wavelength_nm": 940}, "leds": [{"wavelength_nm": 850}]})",
       "leds[0].wavelength_nm = 850.0: must equal sensor.wavelength_nm = 940.0 (the render is monochrome: one "
       "wavelength for every LED and the sensor)"},
  });
}

TEST(SceneRender, BadValuesRefusedWithPathValueAndRule) {
  ExpectAllOnly({
      {R"({"render": {"samples_per_pixel": 0}})", "render.samples_per_pixel = 0: must be an integer in [1, 1048576]"},
      {R"({"render": {"seed": -1}})", "render.seed = -1: must be an integer in [0, 2147483647]"},
      {R"({"render": {"shading_samples_per_pixel": 2.5}})",
       "render.shading_samples_per_pixel = 2.5: must be an integer in [0, 1048576]"},
      {R"({"render": {"max_bounces": 65}})", "render.max_bounces = 65: must be an integer in [0, 64]"},
      {R"({"render": {"depth_of_field": 1}})", "render.depth_of_field = 1: must be true or false"},
      {R"({"render": {"background_radiance": -1}})", "render.background_radiance = -1: must be in [0.0, 1000000.0]"},
      {R"({"render": {"white_radiance": 0}})", "render.white_radiance = 0: must be in [1e-12, 1000000000.0]"},
      {R"({"render": {"coverage_samples_per_axis": 0}})",
       "render.coverage_samples_per_axis = 0: must be an integer in [1, 64]"},
      {R"({"render": {"materials": {"sclera_albedo": 1.5}}})",
       "render.materials.sclera_albedo = 1.5: must be in [0.0, 1.0]"},
      {R"({"render": {"materials": {"tear_film_index": 0.9}}})",
       "render.materials.tear_film_index = 0.9: must be in [1.0, 3.0]"},
      {R"({"render": {"materials": {"iris_texture": "green"}}})",
       R"(render.materials.iris_texture = "green": must be one of "light", "dark", "image")"},
      {R"({"render": {"materials": {"iris_texture": "image"}}})",
       R"(render.materials.iris_image: required when iris_texture is "image")"},
      {R"({"render": {"materials": {"iris_image": "a.png"}}})",
       R"(render.materials.iris_image = "a.png": only allowed with iris_texture = "image")"},
      {R"({"camera": {"fx_px": 900, "f_number": 2}})",
       "camera.f_number = 2.0: depth of field needs the physical focal length (the aperture is f / N); "
       "give focal_length_mm with pixel_pitch_um or sensor_size_mm instead of fx_px"},
  });
  const auto unknown = problems_of(R"({"render": {"spp": 4, "materials": {"iris_colour": 1}}})");
  EXPECT_TRUE(HasMessageStartingWith(unknown, "render.spp: unknown key"));
  EXPECT_TRUE(HasMessageStartingWith(unknown, "render.materials.iris_colour: unknown key"));
  const auto missing = problems_of(
      R"({"render": {"materials": {"iris_texture": "image", "iris_image": "/nonexistent/iris.png"}}})");
  ASSERT_EQ(missing.size(), 1u);
  EXPECT_TRUE(HasMessageStartingWith(missing, R"(render.materials.iris_image = "/nonexistent/iris.png": cannot be read: )"));
}

TEST(SceneRender, IrisImageIsReadRelativeToTheSceneFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("eyeray_scene_iris_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<std::uint16_t> pixels = {0, 255, 51, 102, 0, 255};
  eyeray::io::write_png_gray(dir / "iris.png", 3, 2, 8, pixels);
  {
    std::ofstream f(dir / "scene.json");
    f << R"({"render": {"materials": {"iris_texture": "image", "iris_image": "iris.png"}}})";
  }
  const SceneDescription d = load_scene_file(dir / "scene.json");
  ASSERT_EQ(d.materials.iris_image_width, 3);
  ASSERT_EQ(d.materials.iris_image_height, 2);
  ASSERT_EQ(d.materials.iris_image.size(), 6u);
  EXPECT_FLOAT_EQ(d.materials.iris_image[1], 1.0f);
  EXPECT_FLOAT_EQ(d.materials.iris_image[2], 0.2f);
  std::vector<std::uint16_t> black(6, 0);
  eyeray::io::write_png_gray(dir / "iris.png", 3, 2, 8, black);
  try {
    load_scene_file(dir / "scene.json");
    ADD_FAILURE() << "a black iris image was accepted";
  } catch (const ValidationError& e) {
    EXPECT_TRUE(HasMessage(e.messages(), R"(render.materials.iris_image = "iris.png": the image is black)"));
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneRules, CameraOutsideLedsAndLedsApart) {
  ExpectOnly(R"({"leds": [{"position_mm": [0, 0, 50]}]})",
             "leds[0].position_mm = [0.0, 0.0, 50.0]: the camera ([0.0, 0.0, 50.0]) lies inside this LED's "
             "sphere of radius 1.0 mm");
  ExpectOnly(R"({"leds": [{"position_mm": [0, 30, 40]}, {"position_mm": [0, 30, 40]}]})",
             "leds[1].position_mm = [0.0, 30.0, 40.0]: its sphere overlaps that of leds[0] (centres 0.0 mm "
             "apart, radii 1.0 + 1.0 mm)");
  accepted(R"({"leds": [{"position_mm": [0, 30, 40]}, {"position_mm": [0, 32.01, 40]}]})");
}

// Issue 14: the LEDs-apart rule on a user-sized list. 100 000 LEDs on a 3 mm lattice (radius 1 mm)
// are accepted (the pairwise test took 157 s); with 25 coincident pairs, the first 20 are named
// in order and the rest counted.
TEST(SceneRules, ManyLedsAreCheckedApartWithoutTestingEveryPair) {
  auto lattice = [](int coincident_pairs) {
    Json document = Json::object();
    Json leds = Json::array();
    for (int i = 0; i < 100000; ++i) {
      const int x = i % 50, y = (i / 50) % 50, z = i / 2500;
      leds.push_back({{"position_mm", {3.0 * x - 75.0, 3.0 * y - 75.0, 60.0 + 3.0 * z}}});
    }
    for (int k = 0; k < coincident_pairs; ++k) leds[2 * k + 1] = leds[2 * k];
    document["leds"] = leds;
    return document;
  };
  EXPECT_EQ(parse_scene(lattice(0)).leds.size(), 100000u);
  const auto messages = problems_of_json(lattice(25));
  ASSERT_EQ(messages.size(), 21u) << joined(messages);
  for (int k = 0; k < 20; ++k)
    EXPECT_EQ(messages[k].rfind("leds[" + std::to_string(2 * k + 1) + "].position_mm = ", 0), 0u) << messages[k];
  EXPECT_NE(messages[0].find("overlaps that of leds[0] (centres 0.0 mm apart"), std::string::npos) << messages[0];
  EXPECT_EQ(messages[20], "leds: 5 more pairs of LED spheres overlap; no two LED spheres may touch");
}

// User text in messages (issue 14): keys and values are quoted with their control characters
// escaped (a key holding a newline or a terminal escape cannot forge a line of the report or
// colour the terminal), and long text is cut at 200 characters.
TEST(SceneMessages, UserTextIsEscapedAndCut) {
  const auto parse_messages = [](const std::string& json) -> std::vector<std::string> {
    try {
      eyeray::scene::parse_scene(eyeray::scene::Json::parse(json), ".");
    } catch (const ValidationError& e) {
      return e.messages();
    }
    return {};
  };
  const auto forged = parse_messages(R"({"eye": {"x\ny: fake problem\u001b[31m": 1}})");
  ASSERT_EQ(forged.size(), 1u);
  EXPECT_EQ(forged[0].find('\n'), std::string::npos) << forged[0];
  EXPECT_EQ(forged[0].find('\x1b'), std::string::npos) << forged[0];
  EXPECT_EQ(forged[0].rfind("eye.\"x\\ny: fake problem\\u001b[31m\": unknown key", 0), 0u) << forged[0];
  const std::string long_name(1000, 'a');
  const auto cut = parse_messages(R"({"eyelids": {}, "head_mesh": {"file": ")" + long_name + R"(.obj"}})");
  ASSERT_FALSE(cut.empty());
  EXPECT_NE(cut[0].find("head_mesh.file = \"" + std::string(199, 'a') + "..."), std::string::npos) << cut[0];
  EXPECT_EQ(cut[0].find(std::string(201, 'a')), std::string::npos);
  const auto long_key = parse_messages(R"({"eye": {")" + long_name + R"(": 1}})");
  ASSERT_EQ(long_key.size(), 1u);
  EXPECT_LT(long_key[0].size(), 600u) << long_key[0].substr(0, 300);
  // A non-ASCII value is shown escaped, as JSON.
  const auto unicode = parse_messages(R"({"eye": {"preset": "\u00e9\u0007"}})");
  ASSERT_FALSE(unicode.empty());
  EXPECT_NE(unicode[0].find("\"\\u00e9\\u0007\""), std::string::npos) << unicode[0];
}

}  // namespace
