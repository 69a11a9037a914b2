// The eyeray program end to end (validate, truth to a file and to stdout, exit codes, no partial or temporary files left behind) and the atomic file writer it relies on.
#include <gtest/gtest.h>

#include <cmath>

#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"

#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <thread>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "eyeray/io/atomic_file.hpp"
#include "test_support.hpp"

#include "eyeray/io/exr.hpp"
#include "eyeray/io/png.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kCli = EYERAY_CLI;
const fs::path kSource = EYERAY_SOURCE_DIR;

using eyeray::test_support::file_tree;
using eyeray::test_support::read_text;
using eyeray::test_support::TempDir;
using eyeray::test_support::write_text;

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string listing(const fs::path& dir) {
  std::string out;
  for (const auto& n : entries(dir)) out += " [" + n + "]";
  return out.empty() ? " (empty)" : out;
}

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs the program with `args` (already quoted); stdout and stderr go to files in their own
// directory so that they never appear in the directories under test.
CliResult run(const std::string& args) {
  TempDir io;
  const fs::path out = io / "stdout", err = io / "stderr";
  const std::string command =
      quote(kCli.string()) + " " + args + " >" + quote(out.string()) + " 2>" + quote(err.string());
  const int status = std::system(command.c_str());
  CliResult r;
  if (status != -1 && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

std::string describe(const CliResult& r) {
  return "exit " + std::to_string(r.exit_code) + "\n--- stdout:\n" + r.out.substr(0, 2000) +
         "\n--- stderr:\n" + r.err;
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

const char* kInvalidScene = R"({"camera": {"position_mm": [0, 0, 60]}, "eye": {"pupil_radius_mm": 0.01}})";
const char* kInvalidMessage = "eye.pupil_radius_mm = 0.01: must be in [0.05, 10.0]";

// ---- validate -----------------------------------------------------------------------------

TEST(Cli, ValidateAcceptsEveryExample) {
  int count = 0, setups = 0;
  std::vector<fs::path> scenes;
  for (const auto& e : fs::directory_iterator(kSource / "examples")) scenes.push_back(e.path());
  for (const auto& e : fs::directory_iterator(kSource / "examples" / "setups")) {
    scenes.push_back(e.path());
    ++setups;
  }
  EXPECT_GE(setups, 3) << "the real set-ups (docs/setups.md)";
  for (const fs::path& path : scenes) {
    if (path.extension() != ".json") continue;
    const auto e = fs::directory_entry(path);
    ++count;
    SCOPED_TRACE(e.path().string());
    const CliResult r = run("validate " + quote(e.path().string()));
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_TRUE(contains(r.out, e.path().string() + ": valid")) << describe(r);
  }
  EXPECT_GE(count, 4) << "examples not found under " << (kSource / "examples");
  // The sequence examples, and every frame's scene (validated before rendering).
  int sequences = 0;
  for (const auto& e : fs::directory_iterator(kSource / "examples" / "sequences")) {
    SCOPED_TRACE(e.path().string());
    const auto spec = eyeray::pipeline::load_sequence_file(e.path());
    EXPECT_TRUE(fs::exists(spec.scene_file));
    for (int k = 0; k < spec.frames; ++k) {
      auto document = eyeray::scene::read_json_file(spec.scene_file);
      for (const auto& track : spec.tracks)
        eyeray::scene::set_json_path(document, track.path, eyeray::pipeline::track_value(track, k), track.path);
      EXPECT_NO_THROW(eyeray::scene::build_scene(eyeray::scene::parse_scene(document, spec.scene_file.parent_path())));
    }
    ++sequences;
  }
  EXPECT_GE(sequences, 1);
}

TEST(Cli, ValidateRefusesAnInvalidScene) {
  TempDir dir;
  const fs::path scene = dir / "bad.json";
  write_text(scene, kInvalidScene);
  const CliResult r = run("validate " + quote(scene.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, scene.string())) << describe(r);
  EXPECT_TRUE(contains(r.err, kInvalidMessage)) << describe(r);
  EXPECT_FALSE(contains(r.out, "valid")) << describe(r);
}

TEST(Cli, ValidateReportsEveryProblem) {
  TempDir dir;
  const fs::path scene = dir / "bad.json";
  write_text(scene, R"({"eye": {"pupil_radus_mm": 2}, "leds": [{"wavelength_nm": 500}]})");
  const CliResult r = run("validate " + quote(scene.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, "eye.pupil_radus_mm: unknown key")) << describe(r);
  EXPECT_TRUE(contains(r.err, "leds[0].wavelength_nm = 500: must be in [700.0, 1100.0]"))
      << describe(r);
}

TEST(Cli, MissingAndMalformedSceneFilesExitWith2) {
  TempDir dir;
  const fs::path missing = dir / "missing.json";
  const CliResult a = run("validate " + quote(missing.string()));
  EXPECT_EQ(a.exit_code, 2) << describe(a);
  EXPECT_TRUE(contains(a.err, missing.string() + ": cannot open the file")) << describe(a);

  const fs::path broken = dir / "broken.json";
  write_text(broken, "{ \"camera\": ");
  const CliResult b = run("validate " + quote(broken.string()));
  EXPECT_EQ(b.exit_code, 2) << describe(b);
  EXPECT_TRUE(contains(b.err, broken.string() + ": not valid JSON")) << describe(b);
}

// A number out of the double range is a problem of the scene file: exit code 2 and a message
// naming the file, like any other invalid scene (not the generic internal-error exit 1).
TEST(Cli, NumberOverflowInASceneExitsWith2NamingTheFile) {
  TempDir dir;
  const fs::path scene = dir / "overflow.json";
  write_text(scene, R"({"eye": {"pupil_radius_mm": 1e400}})");
  const CliResult r = run("validate " + quote(scene.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, scene.string() + ": ")) << describe(r);
}

// Usage errors are bad input: exit 2 (as documented), not CLI11's own codes (105 for a value
// out of range, 106 for a missing subcommand); --help and --version are success.
TEST(Cli, UsageErrorsExitWith2) {
  for (const std::string command : {"", "truth", "bogus", "render x.json -o out --spp 0", "render x.json --threads 0 -o out",
                                    "truth x.json --no-such-option"}) {
    const CliResult r = run(command);
    EXPECT_EQ(r.exit_code, 2) << command << ": " << describe(r);
    EXPECT_FALSE(r.err.empty()) << command;
  }
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("render --help").exit_code, 0);
  EXPECT_EQ(run("--version").exit_code, 0);
}

// ---- truth --------------------------------------------------------------------------------

void ExpectNear3(const json& v, double x, double y, double z) {
  ASSERT_TRUE(v.is_array() && v.size() == 3) << v.dump();
  EXPECT_NEAR(v[0].get<double>(), x, 1e-12);
  EXPECT_NEAR(v[1].get<double>(), y, 1e-12);
  EXPECT_NEAR(v[2].get<double>(), z, 1e-12);
}

// The truth of examples/near-eye.json: self-contained and complete.
void ExpectNearEyeTruth(const json& t) {
  EXPECT_EQ(t.value("schema", ""), "eyeray.truth/1");

  ASSERT_TRUE(t.contains("camera") && t["camera"].is_object()) << "no camera section";
  const json& cam = t["camera"];
  ExpectNear3(cam["position_mm"], 8.0, -24.0, 36.0);
  EXPECT_EQ(cam["resolution_px"], json::array({640, 480}));
  EXPECT_NEAR(cam["fx_px"].get<double>(), 2.8 / 0.003, 1e-9);
  EXPECT_NEAR(cam["fy_px"].get<double>(), 2.8 / 0.003, 1e-9);
  EXPECT_DOUBLE_EQ(cam["cx_px"].get<double>(), 319.5);
  EXPECT_DOUBLE_EQ(cam["cy_px"].get<double>(), 239.5);
  ASSERT_TRUE(cam["distortion"].is_array() && cam["distortion"].size() == 5u);
  EXPECT_DOUBLE_EQ(cam["distortion"][0].get<double>(), -0.05);
  EXPECT_DOUBLE_EQ(cam["distortion"][1].get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(cam["f_number"].get<double>(), 4.0);
  EXPECT_GT(cam["focus_distance_mm"].get<double>(), 0.0);
  ASSERT_TRUE(cam["rotation_world_from_camera"].is_array());
  EXPECT_EQ(cam["rotation_world_from_camera"].size(), 3u);

  ASSERT_TRUE(t.contains("eye") && t["eye"].is_object()) << "no eye section";
  const json& eye = t["eye"];
  EXPECT_EQ(eye.value("preset", ""), "legrand");
  EXPECT_EQ(eye.value("side", ""), "right");
  ExpectNear3(eye["position_mm"], 0.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(eye["pupil_radius_mm"].get<double>(), 2.5);
  EXPECT_DOUBLE_EQ(eye["cornea_radius_mm"].get<double>(), 7.8);
  EXPECT_DOUBLE_EQ(eye["eyeball_radius_mm"].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(eye["cornea_refractive_index"].get<double>(), 1.3375);
  EXPECT_DOUBLE_EQ(eye["kappa_horizontal_deg"].get<double>(), 5.0);
  EXPECT_TRUE(eye.contains("rotation_world_from_eye"));

  ASSERT_TRUE(t.contains("leds") && t["leds"].is_array()) << "no leds section";
  ASSERT_EQ(t["leds"].size(), 2u);
  ExpectNear3(t["leds"][0]["position_mm"], -12.0, -20.0, 34.0);
  ExpectNear3(t["leds"][1]["position_mm"], 24.0, -16.0, 30.0);
  EXPECT_DOUBLE_EQ(t["leds"][0]["radius_mm"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(t["leds"][1]["viewing_angle_deg"].get<double>(), 60.0);
  EXPECT_DOUBLE_EQ(t["leds"][1]["radiant_intensity_mw_sr"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(t["leds"][0]["wavelength_nm"].get<double>(), 850.0);

  ASSERT_TRUE(t.contains("pupil") && t["pupil"].is_object()) << "no pupil section";
  const json& pupil = t["pupil"];
  EXPECT_DOUBLE_EQ(pupil["radius_mm"].get<double>(), 2.5);
  EXPECT_EQ(pupil["contour"].size(), 64u);
  EXPECT_GE(pupil["valid_count"].get<int>(), 5);
  ASSERT_TRUE(pupil["ellipse"].is_object()) << "no pupil ellipse: " << pupil["ellipse"].dump();
  const json& e = pupil["ellipse"];
  ASSERT_TRUE(e["centre_px"].is_array() && e["centre_px"].size() == 2u);
  const double cx = e["centre_px"][0].get<double>(), cy = e["centre_px"][1].get<double>();
  EXPECT_TRUE(cx > 0.0 && cx < 640.0 && cy > 0.0 && cy < 480.0) << e.dump();
  ASSERT_TRUE(e["semi_axes_px"].is_array() && e["semi_axes_px"].size() == 2u);
  const double a = e["semi_axes_px"][0].get<double>(), b = e["semi_axes_px"][1].get<double>();
  EXPECT_GT(b, 0.0);
  EXPECT_GE(a, b);
  EXPECT_TRUE(e.contains("angle_deg"));

  ASSERT_TRUE(t.contains("glints") && t["glints"].is_array()) << "no glints";
  ASSERT_EQ(t["glints"].size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const json& g = t["glints"][i];
    EXPECT_EQ(g["led"].get<int>(), i);
    EXPECT_TRUE(g["visible"].get<bool>()) << g.dump();
    ASSERT_TRUE(g["p_img_px"].is_array() && g["p_img_px"].size() == 2u) << g.dump();
    const double u = g["p_img_px"][0].get<double>(), v = g["p_img_px"][1].get<double>();
    EXPECT_TRUE(u >= -0.5 && u <= 639.5 && v >= -0.5 && v <= 479.5) << g.dump();
  }
}

TEST(Cli, TruthWritesOneCompleteFileAndNothingElse) {
  TempDir dir;
  const fs::path target = dir / "t.json";
  const CliResult r = run("truth " + quote((kSource / "examples" / "near-eye.json").string()) + " -o " +
                    quote(target.string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_TRUE(r.out.empty()) << describe(r);
  ASSERT_TRUE(fs::is_regular_file(target));
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"t.json"}) << listing(dir.path());

  json t;
  ASSERT_NO_THROW(t = json::parse(read_text(target))) << read_text(target).substr(0, 500);
  ExpectNearEyeTruth(t);
}

TEST(Cli, TruthCreatesMissingOutputDirectories) {
  TempDir dir;
  const fs::path target = dir / "a" / "b" / "t.json";
  const CliResult r = run("truth " + quote((kSource / "examples" / "minimal.json").string()) + " -o " +
                    quote(target.string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  ASSERT_TRUE(fs::is_regular_file(target));
  EXPECT_EQ(entries(target.parent_path()), std::vector<std::string>{"t.json"});
  EXPECT_EQ(json::parse(read_text(target)).value("schema", ""), "eyeray.truth/1");
}

TEST(Cli, TruthWithoutOutputPrintsTheJsonToStdout) {
  const fs::path scene = kSource / "examples" / "near-eye.json";
  const CliResult r = run("truth " + quote(scene.string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  json t;
  ASSERT_NO_THROW(t = json::parse(r.out)) << r.out.substr(0, 500);
  ExpectNearEyeTruth(t);

  // "-o -" is stdout too, and both give the same document as a file.
  const CliResult dash = run("truth " + quote(scene.string()) + " -o -");
  ASSERT_EQ(dash.exit_code, 0) << describe(dash);
  EXPECT_EQ(json::parse(dash.out), t);
  TempDir dir;
  const CliResult file = run("truth " + quote(scene.string()) + " -o " + quote((dir / "t.json").string()));
  ASSERT_EQ(file.exit_code, 0) << describe(file);
  EXPECT_EQ(json::parse(read_text(dir / "t.json")), t);
}

TEST(Cli, TruthOfAnInvalidSceneWritesNothing) {
  TempDir dir;
  const fs::path scene = dir / "bad.json";
  write_text(scene, kInvalidScene);
  const fs::path out_dir = dir / "out";
  fs::create_directories(out_dir);
  const fs::path target = out_dir / "t.json";
  const CliResult r = run("truth " + quote(scene.string()) + " -o " + quote(target.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, kInvalidMessage)) << describe(r);
  EXPECT_TRUE(contains(r.err, scene.string())) << describe(r);
  EXPECT_TRUE(r.out.empty()) << describe(r);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(entries(out_dir).empty()) << listing(out_dir);
  EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"bad.json", "out"})) << listing(dir.path());
}

TEST(Cli, TruthOfAnInvalidSceneDoesNotClobberAnExistingFile) {
  TempDir dir;
  const fs::path scene = dir / "bad.json";
  write_text(scene, kInvalidScene);
  const fs::path target = dir / "t.json";
  write_text(target, "previous truth\n");
  const CliResult r = run("truth " + quote(scene.string()) + " -o " + quote(target.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, "eye.pupil_radius_mm")) << describe(r);
  EXPECT_EQ(read_text(target), "previous truth\n");
  EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"bad.json", "t.json"})) << listing(dir.path());
}

TEST(Cli, TruthOfAnUnbuildableSceneExitsWith2AndWritesNothing) {
  // Valid fields, but no eye rotation fixates a target straight below the eye.
  TempDir dir;
  const fs::path scene = dir / "below.json";
  write_text(scene, R"({"eye": {"gaze": {"target_mm": [0, -1000, 0]}}})");
  const fs::path target = dir / "t.json";
  const CliResult r = run("truth " + quote(scene.string()) + " -o " + quote(target.string()));
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, "eye.gaze.target_mm")) << describe(r);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"below.json"}) << listing(dir.path());
}

TEST(Cli, TruthOverwritesAnExistingFileOnSuccess) {
  TempDir dir;
  const fs::path target = dir / "t.json";
  write_text(target, "previous truth\n");
  const CliResult r = run("truth " + quote((kSource / "examples" / "remote.json").string()) + " -o " +
                    quote(target.string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(json::parse(read_text(target)).value("schema", ""), "eyeray.truth/1");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"t.json"}) << listing(dir.path());
}

TEST(Cli, UnwritableTargetFailsWithoutLeavingATemporaryFile) {
  // The target is an existing directory: the final rename must fail.
  TempDir dir;
  const fs::path target = dir / "t.json";
  fs::create_directories(target);
  const CliResult r = run("truth " + quote((kSource / "examples" / "minimal.json").string()) + " -o " +
                    quote(target.string()));
  EXPECT_NE(r.exit_code, 0) << describe(r);
  EXPECT_FALSE(r.err.empty());
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_TRUE(entries(target).empty()) << listing(target);
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"t.json"}) << listing(dir.path());
}

// ---- the atomic writer --------------------------------------------------------------------

TEST(AtomicFile, WritesTheContentUnderTheFinalNameOnly) {
  TempDir dir;
  const fs::path target = dir / "out.txt";
  eyeray::io::write_file_atomically(target, [](std::ostream& out) { out << "hello\nworld\n"; });
  EXPECT_EQ(read_text(target), "hello\nworld\n");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.txt"}) << listing(dir.path());
  eyeray::io::write_text_atomically(target, "second");
  EXPECT_EQ(read_text(target), "second");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.txt"}) << listing(dir.path());
}

TEST(AtomicFile, ThrowingWriterLeavesNoTargetAndNoTemporary) {
  TempDir dir;
  const fs::path target = dir / "out.txt";
  bool wrote_part = false;
  EXPECT_THROW(eyeray::io::write_file_atomically(target,
                                                 [&](std::ostream& out) {
                                                   out << std::string(100000, 'x');
                                                   out.flush();
                                                   wrote_part = true;
                                                   throw std::runtime_error("midway");
                                                 }),
               std::runtime_error);
  EXPECT_TRUE(wrote_part);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(entries(dir.path()).empty()) << listing(dir.path());
}

TEST(AtomicFile, ThrowingWriterKeepsTheOldContent) {
  TempDir dir;
  const fs::path target = dir / "out.txt";
  write_text(target, "old content");
  try {
    eyeray::io::write_file_atomically(target, [](std::ostream& out) {
      out << "new partial content";
      out.flush();
      throw std::logic_error("midway");
    });
    FAIL() << "the exception did not propagate";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "midway");
  }
  EXPECT_EQ(read_text(target), "old content");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.txt"}) << listing(dir.path());
}

TEST(AtomicFile, CreatesMissingParentDirectories) {
  TempDir dir;
  const fs::path target = dir / "x" / "y" / "out.txt";
  eyeray::io::write_text_atomically(target, "deep");
  EXPECT_EQ(read_text(target), "deep");
  EXPECT_EQ(entries(target.parent_path()), std::vector<std::string>{"out.txt"});
}

// ---- eyeray render -------------------------------------------------------------------------

const char* kSmallScene = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
  "resolution_px": [80, 60], "focal_length_mm": 0.4, "pixel_pitch_um": 3, "f_number": 4},
  "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
  "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
  "render": {"samples_per_pixel": 2, "coverage_samples_per_axis": 2}})";

TEST(CliRender, WritesEveryOutputSideBySide) {
  TempDir dir;
  write_text(dir / "scene.json", kSmallScene);
  const auto out = dir / "out";
  const CliResult r = run("render " + quote((dir / "scene.json").string()) + " -o " + quote(out.string()) +
                          " --spp 3 --seed 5 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(entries(out), (std::vector<std::string>{"coverage.exr", "depth.exr", "eyes.png", "image.png", "image16.png",
                                                    "labels.png", "normals.exr", "overlay.png", "radiance.exr",
                                                    "render.json", "truth.json"}))
      << listing(out);
  const json meta = json::parse(read_text(out / "render.json"));
  EXPECT_EQ(meta["schema"], "eyeray.render/1");
  EXPECT_EQ(meta["samples_per_pixel"], 3);  // --spp overrides the scene's 2
  EXPECT_EQ(meta["seed"], 5);
  EXPECT_EQ(meta["threads"], 2);
  EXPECT_EQ(meta["width_px"], 80);
  EXPECT_EQ(meta["labels"]["pupil"], 3);
  const json truth = json::parse(read_text(out / "truth.json"));
  EXPECT_EQ(truth["schema"], "eyeray.truth/1");
  // The image files decode at the scene's size.
  const auto png = eyeray::io::read_png_gray(out / "image16.png");
  EXPECT_EQ(png.width, 80);
  EXPECT_EQ(png.height, 60);
  EXPECT_EQ(png.bits, 16);
  const auto exr = eyeray::io::read_exr(out / "coverage.exr");
  EXPECT_EQ(exr.planes.size(), 11u);  // 10 labels + glint
  EXPECT_EQ(meta["labels"]["eyelash"], 8);
  EXPECT_EQ(meta["labels"]["tear_meniscus"], 9);
  EXPECT_EQ(meta["labels"]["glint"], 10);
  // Nothing but the outputs: no temporary file is left behind.
  for (const auto& name : entries(out)) EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
}

// With a sensor: sensor.png holds the frame's digital numbers (16 bits for the 12-bit ADC),
// render.json describes the sensor and the frame; `eyeray expose` draws the same frame again
// from radiance.exr without rendering, and another frame with another noise seed; the fixed
// patterns stay (the frames' difference has no offset pattern: equal means).
TEST(CliRender, SensorFramesAreWrittenAndCanBeRedrawn) {
  TempDir dir;
  std::string scene_text = kSmallScene;
  scene_text.insert(scene_text.rfind('}'), R"(, "sensor": {"preset": "machine_vision_nir", "exposure_ms": 2, "noise_seed": 4})");
  write_text(dir / "scene.json", scene_text);
  const std::string scene = quote((dir / "scene.json").string());
  const auto out = dir / "out";
  const CliResult r = run("render " + scene + " -o " + quote(out.string()) + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const auto frame = eyeray::io::read_png_gray(out / "sensor.png");
  EXPECT_EQ(frame.width, 80);
  EXPECT_EQ(frame.height, 60);
  EXPECT_EQ(frame.bits, 16);
  for (const auto v : frame.pixels) ASSERT_LE(v, 4095);
  const auto meta = nlohmann::json::parse(read_text(out / "render.json"));
  EXPECT_EQ(meta["sensor"]["preset"], "machine_vision_nir");
  EXPECT_EQ(meta["sensor"]["exposure_ms"], 2.0);
  EXPECT_EQ(meta["sensor"]["noise_seed"], 4);
  double mean = 0.0;
  for (const auto v : frame.pixels) mean += v / static_cast<double>(frame.pixels.size());
  EXPECT_NEAR(meta["sensor"]["mean_dn"].get<double>(), mean, 1e-9);
  EXPECT_GE(mean, 64.0 - 1.0);  // the black level, at least
  // Again from the radiance: the same frame, bit for bit; another noise seed: another frame.
  const std::string radiance = quote((out / "radiance.exr").string());
  ASSERT_EQ(run("expose " + scene + " --radiance " + radiance + " -o " + quote((dir / "again.png").string())).exit_code, 0);
  EXPECT_EQ(read_text(dir / "again.png"), read_text(out / "sensor.png"));
  ASSERT_EQ(run("expose " + scene + " --radiance " + radiance + " -o " + quote((dir / "other.png").string()) +
                " --noise-seed 5").exit_code, 0);
  EXPECT_NE(read_text(dir / "other.png"), read_text(out / "sensor.png"));
  // A scene without a sensor cannot be exposed; the refusal names the section.
  write_text(dir / "plain.json", kSmallScene);
  const CliResult plain = run("expose " + quote((dir / "plain.json").string()) + " --radiance " + radiance + " -o " +
                              quote((dir / "x.png").string()));
  EXPECT_EQ(plain.exit_code, 2);
  EXPECT_NE(plain.err.find("sensor"), std::string::npos) << describe(plain);
  EXPECT_FALSE(fs::exists(dir / "x.png"));
}

// A scene in motion: truth.json is the still scene's at the frame's mid-point, with the
// motion's own truth; `eyeray truth` writes the same file; the label image is the one of the
// still scene at that moment (rendered on its own from the mid-point's gaze by --set), and
// render.json records the timing.
TEST(CliRender, MotionScenesWriteTheTruthAtTheMidPoint) {
  TempDir dir;
  std::string scene_text = kSmallScene;
  scene_text.insert(scene_text.rfind('}'),
                    R"(, "motion": {"exposure_ms": 6, "eye": {"saccade": {"amplitude_deg": 8, "direction_deg": 20, "onset_ms": -15}}})");
  write_text(dir / "scene.json", scene_text);
  const std::string scene = quote((dir / "scene.json").string());
  const auto out = dir / "out";
  const CliResult r = run("render " + scene + " -o " + quote(out.string()) + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const auto truth = nlohmann::json::parse(read_text(out / "truth.json"));
  ASSERT_TRUE(truth.contains("motion"));
  const auto& m = truth["motion"];
  EXPECT_EQ(m["shutter"], "global");
  EXPECT_EQ(m["truth_time_ms"], 3.0);
  EXPECT_EQ(m["saccade"]["duration_ms"], 2.2 * 8 + 21);
  EXPECT_FALSE(m["eyes"][0]["pupil_ellipse_start"].is_null());
  EXPECT_FALSE(m["eyes"][0]["mean_pupil_centre_px"].is_null());
  EXPECT_EQ(m["eyes"][0]["fick_deg"][0], truth["eye"]["horizontal_deg"]);
  const auto meta = nlohmann::json::parse(read_text(out / "render.json"));
  EXPECT_EQ(meta["motion"]["still_images_at_ms"], 3.0);
  // `eyeray truth`: the same file.
  ASSERT_EQ(run("truth " + scene + " -o " + quote((dir / "truth.json").string())).exit_code, 0);
  EXPECT_EQ(read_text(dir / "truth.json"), read_text(out / "truth.json"));
  // The still scene at the mid-point, on its own: the same labels and pupil ellipse.
  std::string still_text = kSmallScene;
  const std::string gaze = R"("gaze": {"horizontal_deg": 10})";
  still_text.replace(still_text.find(gaze), gaze.size(),
                     R"("gaze": {"horizontal_deg": )" + truth["eye"]["horizontal_deg"].dump() +
                         R"(, "vertical_deg": )" + truth["eye"]["vertical_deg"].dump() + "}");
  write_text(dir / "still.json", still_text);
  ASSERT_EQ(run("render " + quote((dir / "still.json").string()) + " -o " + quote((dir / "still").string()) +
                " --threads 2").exit_code, 0);
  EXPECT_EQ(read_text(dir / "still" / "labels.png"), read_text(out / "labels.png"));
  const auto still_truth = nlohmann::json::parse(read_text(dir / "still" / "truth.json"));
  EXPECT_EQ(still_truth["pupil"]["ellipse"]["centre_px"], truth["pupil"]["ellipse"]["centre_px"]);
}

// A motion whose key is not valid is refused by validate and truth as by render, naming the
// time; a radiance rendered in motion cannot be exposed for another exposure than its own.
TEST(CliRender, MotionIsValidatedEverywhereAndExposedOnlyForItsOwnExposure) {
  TempDir dir;
  write_text(dir / "keyfail.json", R"({"camera": {"position_mm": [0, 0, 40], "resolution_px": [32, 24], "fx_px": 40},
      "motion": {"exposure_ms": 10, "head": {"velocity_mm_s": [0, 0, 3000]}}})");
  for (const std::string& command : {std::string("validate"), std::string("truth"), std::string("render")}) {
    const CliResult r = run(command + " " + quote((dir / "keyfail.json").string()) +
                            (command == "render" ? " -o " + quote((dir / "out").string()) : std::string()));
    EXPECT_EQ(r.exit_code, 2) << command << ": " << describe(r);
    EXPECT_NE(r.err.find("motion: at t = "), std::string::npos) << command << ": " << describe(r);
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "render.json"));
  std::string scene_text = kSmallScene;
  scene_text.insert(scene_text.rfind('}'), R"(, "sensor": {"exposure_ms": 4}, "motion": {"eye": {"horizontal_deg_s": 100}})");
  write_text(dir / "scene.json", scene_text);
  const std::string scene = quote((dir / "scene.json").string());
  ASSERT_EQ(run("render " + scene + " -o " + quote((dir / "m").string())).exit_code, 0);
  const std::string radiance = quote((dir / "m" / "radiance.exr").string());
  ASSERT_EQ(run("expose " + scene + " --radiance " + radiance + " -o " + quote((dir / "same.png").string())).exit_code, 0);
  EXPECT_EQ(read_text(dir / "same.png"), read_text(dir / "m" / "sensor.png"));
  const CliResult other = run("expose " + scene + " --radiance " + radiance + " -o " + quote((dir / "x.png").string()) +
                              " --set sensor.exposure_ms=40");
  EXPECT_EQ(other.exit_code, 2) << describe(other);
  EXPECT_NE(other.err.find("sensor.exposure_ms = 40"), std::string::npos) << describe(other);
  EXPECT_FALSE(fs::exists(dir / "x.png"));
}

TEST(CliRender, SameSeedSameImageAnyThreads) {
  TempDir dir;
  write_text(dir / "scene.json", kSmallScene);
  const std::string scene = quote((dir / "scene.json").string());
  ASSERT_EQ(run("render " + scene + " -o " + quote((dir / "a").string()) + " --threads 1").exit_code, 0);
  ASSERT_EQ(run("render " + scene + " -o " + quote((dir / "b").string()) + " --threads 2").exit_code, 0);
  EXPECT_EQ(read_text(dir / "a" / "image16.png"), read_text(dir / "b" / "image16.png"));
  EXPECT_EQ(read_text(dir / "a" / "radiance.exr"), read_text(dir / "b" / "radiance.exr"));
}

TEST(CliRender, BadArgumentsAndScenesAreRefused) {
  TempDir dir;
  write_text(dir / "scene.json", kSmallScene);
  const std::string scene = quote((dir / "scene.json").string());
  const std::string out = quote((dir / "out").string());
  for (const char* bad : {" --spp 0", " --threads 0", " --seed -3", " --spp x"}) {
    const CliResult r = run("render " + scene + " -o " + out + bad);
    EXPECT_NE(r.exit_code, 0) << bad << describe(r);
    EXPECT_FALSE(fs::exists(dir / "out")) << bad;
  }
  const CliResult no_out = run("render " + scene);
  EXPECT_NE(no_out.exit_code, 0);
  write_text(dir / "bad.json", R"({"render": {"samples_per_pixel": -2}})");
  const CliResult r = run("render " + quote((dir / "bad.json").string()) + " -o " + out);
  EXPECT_EQ(r.exit_code, 2) << describe(r);
  EXPECT_TRUE(contains(r.err, "render.samples_per_pixel = -2: must be an integer in [1, 1048576]")) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace

namespace {

const char* kFaceScene = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
  "resolution_px": [80, 60], "focal_length_mm": 0.4, "pixel_pitch_um": 3},
  "eye": {"pupil_radius_mm": 2.5},
  "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5}],
  "eyelids": {}, "face": {},
  "render": {"samples_per_pixel": 2, "shading_samples_per_pixel": 1, "coverage_samples_per_axis": 1}})";

TEST(CliSet, OverridesApplyBeforeTheSceneIsReadAndAreValidated) {
  TempDir dir;
  write_text(dir / "scene.json", kFaceScene);
  const std::string scene = quote((dir / "scene.json").string());
  const CliResult closed = run("truth " + scene + " --set eyelids.closedness=1");
  ASSERT_EQ(closed.exit_code, 0) << describe(closed);
  const json t = json::parse(closed.out);
  EXPECT_EQ(t["eyelids"]["upper_openness"], 0.0);
  EXPECT_EQ(t["pupil"]["valid_count"], 0);
  EXPECT_EQ(t["pupil"]["area"]["visible_fraction"], 0.0);
  // Array elements by index, JSON values, and the scene's own checks.
  const CliResult moved = run("truth " + scene + " --set leds.0.position_mm=[-14,12,36] --set eye.gaze.horizontal_deg=5");
  ASSERT_EQ(moved.exit_code, 0) << describe(moved);
  EXPECT_EQ(json::parse(moved.out)["leds"][0]["position_mm"][1], 12.0);
  const CliResult range = run("validate " + scene + " --set eyelids.closedness=2");
  EXPECT_EQ(range.exit_code, 2);
  EXPECT_TRUE(contains(range.err, "eyelids.closedness = 2: must be in [0.0, 1.0]")) << describe(range);
  const CliResult unknown = run("validate " + scene + " --set eyelids.closednes=0.5");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_TRUE(contains(unknown.err, "eyelids.closednes: unknown key")) << describe(unknown);
  const CliResult syntax = run("validate " + scene + " --set eyelids");
  EXPECT_EQ(syntax.exit_code, 2);
  EXPECT_TRUE(contains(syntax.err, "--set eyelids: expected key.path=value")) << describe(syntax);
  const CliResult index = run("validate " + scene + " --set leds.3.radius_mm=1");
  EXPECT_EQ(index.exit_code, 2);
  EXPECT_TRUE(contains(index.err, "index 3 is beyond the array's 1 elements")) << describe(index);
}

// A blink as a sequence: each numbered frame is a complete render whose truth has the
// interpolated closedness, and is bit for bit the render of the scene with that value set and
// the frame's image index.
TEST(CliSequence, RendersNumberedFramesOfKeyFramedFields) {
  TempDir dir;
  write_text(dir / "scene.json", kFaceScene);
  write_text(dir / "blink.json", R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3,
      "tracks": {"eyelids.closedness": [[0, 0.0], [2, 1.0]]}})");
  const auto out = dir / "frames";
  const CliResult r = run("sequence " + quote((dir / "blink.json").string()) + " -o " + quote(out.string()) + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  EXPECT_EQ(entries(out), (std::vector<std::string>{"frame_0000", "frame_0001", "frame_0002", "sequence.json"}));
  const json listing = json::parse(read_text(out / "sequence.json"));
  EXPECT_EQ(listing["frames"], 3);
  EXPECT_EQ(listing["listing"][1]["values"]["eyelids.closedness"], 0.5);
  const double openness[] = {1.0, 0.5, 0.0};
  for (int k = 0; k < 3; ++k) {
    const auto frame = out / ("frame_000" + std::to_string(k));
    const json t = json::parse(read_text(frame / "truth.json"));
    EXPECT_EQ(t["eyelids"]["upper_openness"], openness[k]);
    EXPECT_EQ(json::parse(read_text(frame / "render.json"))["image_index"], k);
  }
  const CliResult single = run("render " + quote((dir / "scene.json").string()) + " -o " + quote((dir / "one").string()) +
                               " --set eyelids.closedness=0.5 --set render.image_index=1 --threads 1");
  ASSERT_EQ(single.exit_code, 0) << describe(single);
  EXPECT_EQ(read_text(dir / "one" / "image16.png"), read_text(out / "frame_0001" / "image16.png"));
  EXPECT_EQ(read_text(dir / "one" / "truth.json"), read_text(out / "frame_0001" / "truth.json"));
  EXPECT_NE(read_text(out / "frame_0000" / "image16.png"), read_text(out / "frame_0001" / "image16.png"));
}

TEST(CliSequence, IntegerKeysGiveIntegersBetweenThem) {
  eyeray::pipeline::SequenceTrack count{"eyelids.eyelashes.upper.count", {{0, json(0)}, {3, json(100)}}};
  EXPECT_EQ(eyeray::pipeline::track_value(count, 1), json(33));  // 33.3 rounded
  EXPECT_TRUE(eyeray::pipeline::track_value(count, 2).is_number_integer());
  eyeray::pipeline::SequenceTrack gaze{"eye.gaze.target_mm", {{0, json::array({0.0, 0.0, 1000.0})}, {4, json::array({40.0, -20.0, 1000.0})}}};
  EXPECT_EQ(eyeray::pipeline::track_value(gaze, 1), json::array({10.0, -5.0, 1000.0}));
  EXPECT_EQ(eyeray::pipeline::track_value(gaze, 9), json::array({40.0, -20.0, 1000.0}));  // held after the last key
}

TEST(CliSequence, BadSequencesAreRefusedBeforeAnythingIsWritten) {
  TempDir dir;
  write_text(dir / "scene.json", kFaceScene);
  auto refused = [&](const std::string& spec, const std::string& message) {
    write_text(dir / "bad.json", spec);
    const CliResult r = run("sequence " + quote((dir / "bad.json").string()) + " -o " + quote((dir / "out").string()));
    EXPECT_EQ(r.exit_code, 2) << spec;
    EXPECT_TRUE(contains(r.err, message)) << describe(r);
    EXPECT_FALSE(fs::exists(dir / "out")) << spec;
  };
  refused(R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3, "fps": 30})", "fps: unknown key");
  refused(R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3,
      "tracks": {"eyelids.closedness": [[0, 0.0], [5, 1.0]]}})",
          "tracks.eyelids.closedness[1] = [5,1.0]: the frame must be in [0, 2]");
  refused(R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3,
      "tracks": {"eyelids.closedness": [[1, 0.0], [0, 1.0]]}})",
          "tracks.eyelids.closedness[1] = [0,1.0]: frames must increase along the track");
  refused(R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3,
      "tracks": {"eyelids.closedness": [[0, 0.0], [2, 3.0]]}})",
          "frame_0001: eyelids.closedness = 1.5: must be in [0.0, 1.0]");
  refused(R"({"scene": "scene.json"})", "schema: must be \"eyeray.sequence/1\"");
  refused(R"({"schema": "eyeray.sequence/1", "scene": "scene.json", "frames": 3,
      "tracks": {"render.image_index": [[0, 5]]}})",
          "tracks.render.image_index: the sequence sets render.image_index to the frame number itself");
}

}  // namespace

namespace {

// The truth file of a head with two eyes: the second eye under "second_eye", placed by the
// head's pose (the mirrored offset turned 8 degrees about y, written out here), with its own
// lashes counted.
TEST(CliTruth, SecondEyeIsWrittenWithItsOwnSection) {
  const CliResult r = run("truth " + quote((kSource / "examples" / "remote-head.json").string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const json t = json::parse(r.out);
  ASSERT_TRUE(t["second_eye"].is_object());
  const json& second = t["second_eye"];
  EXPECT_EQ(t["eye"]["side"], "right");
  EXPECT_EQ(second["eye"]["side"], "left");
  const double a = 8.0 * M_PI / 180.0;
  EXPECT_NEAR(second["eye"]["position_mm"][0].get<double>(), 31.0 * std::cos(a), 1e-9);
  EXPECT_NEAR(second["eye"]["position_mm"][1].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(second["eye"]["position_mm"][2].get<double>(), -31.0 * std::sin(a), 1e-9);
  EXPECT_NEAR(t["eye"]["position_mm"][0].get<double>(), -31.0 * std::cos(a), 1e-9);
  EXPECT_EQ(t["eyelids"]["eyelash_count"], 185);  // 110 + 75 by default
  EXPECT_EQ(second["eyelids"]["eyelash_count"], 185);
  EXPECT_EQ(second["pupil"]["contour"].size(), 64u);
  EXPECT_EQ(second["glints"].size(), 2u);
  for (const char* key : {"points", "axes", "iris", "limbus"}) EXPECT_TRUE(second.contains(key)) << key;
  // One eye: null.
  const CliResult one = run("truth " + quote((kSource / "examples" / "remote-face.json").string()));
  ASSERT_EQ(one.exit_code, 0) << describe(one);
  EXPECT_TRUE(json::parse(one.out)["second_eye"].is_null());
}

}  // namespace

// ---- dataset ------------------------------------------------------------------------------

namespace {

const char* kDatasetScene = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
  "resolution_px": [64, 48], "focal_length_mm": 0.35, "pixel_pitch_um": 3, "f_number": 4},
  "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
  "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
  "eyelids": {"closedness": 0.1}, "face": {},
  "render": {"samples_per_pixel": 8, "coverage_samples_per_axis": 2}})";

const char* kDatasetSpec = R"({"schema": "eyeray.dataset/1", "scene": "scene.json", "count": 12, "seed": 9,
  "parameters": {"eye.gaze.horizontal_deg": {"uniform": [-15, 15]},
                 "eye.gaze.vertical_deg": {"truncated_normal": {"mean": 0, "sigma": 6, "low": -10, "high": 10}},
                 "eyelids.closedness": {"choice": [0.0, 0.2, 0.4]}}})";

/// Starts the program in the background (stdout and stderr to /dev/null); returns its pid.
pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(kCli.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    freopen("/dev/null", "w", stdout);
    freopen("/dev/null", "w", stderr);
    execv(kCli.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

std::size_t records_in(const fs::path& dir) {
  if (!fs::is_directory(dir / "records")) return 0;
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir / "records")) n += e.path().filename().string()[0] != '.';
  return n;
}

}  // namespace

// The same dataset made whole; by 3 shard processes running at once into one directory; by 3
// into their own directories, merged with `eyeray dataset merge`; and by a run killed with
// SIGKILL in the middle, then resumed: every file the same bytes.
TEST(CliDataset, WholeConcurrentShardsMergedAndKilledRunsAgreeByteForByte) {
  TempDir dir;
  write_text(dir / "scene.json", kDatasetScene);
  write_text(dir / "spec.json", kDatasetSpec);
  const std::string spec = quote((dir / "spec.json").string());
  const CliResult whole = run("dataset " + spec + " -o " + quote((dir / "whole").string()) + " --threads 1");
  ASSERT_EQ(whole.exit_code, 0) << describe(whole);
  EXPECT_TRUE(contains(whole.err, "all 12 samples complete, manifest.jsonl written")) << whole.err;
  const auto reference = file_tree(dir / "whole");
  // Three processes at once, one directory.
  std::vector<pid_t> shards;
  for (int k = 0; k < 3; ++k)
    shards.push_back(spawn({"dataset", (dir / "spec.json").string(), "-o", (dir / "shared").string(), "--shard",
                            std::to_string(k) + "/3", "--threads", "1"}));
  for (const pid_t pid : shards) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  // The last to finish may have seen another's samples still missing: a rerun (or merge)
  // writes the manifest; the samples themselves are all there.
  EXPECT_EQ(records_in(dir / "shared"), 12u);
  if (!fs::exists(dir / "shared" / "manifest.jsonl")) {
    ASSERT_EQ(run("dataset " + spec + " -o " + quote((dir / "shared").string())).exit_code, 0);
  }
  EXPECT_EQ(file_tree(dir / "shared"), reference);
  // Three directories, merged.
  std::string parts;
  for (int k = 0; k < 3; ++k) {
    const fs::path part = dir / ("part" + std::to_string(k));
    ASSERT_EQ(run("dataset " + spec + " -o " + quote(part.string()) + " --shard " + std::to_string(k) + "/3").exit_code, 0);
    parts += " " + quote(part.string());
  }
  const CliResult merged = run("dataset merge" + parts + " -o " + quote((dir / "merged").string()));
  ASSERT_EQ(merged.exit_code, 0) << describe(merged);
  EXPECT_EQ(file_tree(dir / "merged"), reference);
  // Killed after its third sample, then resumed.
  const pid_t victim = spawn({"dataset", (dir / "spec.json").string(), "-o", (dir / "killed").string(), "--threads", "1"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (records_in(dir / "killed") < 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(victim, SIGKILL);
  int status = 0;
  waitpid(victim, &status, 0);
  const std::size_t before = records_in(dir / "killed");
  std::cout << "killed with " << before << " of 12 samples complete\n";
  EXPECT_GE(before, 3u);
  EXPECT_LT(before, 12u);
  EXPECT_FALSE(fs::exists(dir / "killed" / "manifest.jsonl"));
  const CliResult resumed = run("dataset " + spec + " -o " + quote((dir / "killed").string()));
  ASSERT_EQ(resumed.exit_code, 0) << describe(resumed);
  EXPECT_TRUE(contains(resumed.err, std::to_string(before) + " already complete")) << resumed.err;
  EXPECT_EQ(file_tree(dir / "killed"), reference);
}

TEST(CliDataset, ABadSpecIsRefusedAndNothingIsWritten) {
  TempDir dir;
  write_text(dir / "scene.json", kDatasetScene);
  for (const auto& [parameters, message] :
       std::vector<std::pair<std::string, std::string>>{
           {R"("eye.pupil_radius": {"uniform": [1, 2]})", "eye.pupil_radius: unknown key"},
           {R"("eye.gaze.horizontal_deg": {"uniform": [5, -5]})", "low (5.0) must not exceed high (-5.0)"},
           {R"("eye.gaze.vertical_deg": {"normal": {"mean": 0, "sigma": -2}})", "normal.sigma = -2: must be >= 0"}}) {
    write_text(dir / "bad.json", R"({"schema": "eyeray.dataset/1", "scene": "scene.json", "count": 3, "parameters": {)" +
                                     parameters + "}}");
    const CliResult r = run("dataset " + quote((dir / "bad.json").string()) + " -o " + quote((dir / "out").string()));
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_TRUE(contains(r.err, message)) << describe(r);
    EXPECT_FALSE(fs::exists(dir / "out"));
  }
  write_text(dir / "spec.json", kDatasetSpec);
  const CliResult shard = run("dataset " + quote((dir / "spec.json").string()) + " -o " + quote((dir / "out").string()) +
                              " --shard 3/3");
  EXPECT_EQ(shard.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// ---- export -------------------------------------------------------------------------------

// `eyeray export etsimul`: the script is written (atomically), with the face left out and said
// so; a camera et_simul cannot hold is refused and nothing is written.
TEST(CliExport, EtSimulScriptIsWrittenOrRefused) {
  TempDir dir;
  const CliResult r = run("export etsimul " + quote((kSource / "examples" / "boehme2008.json").string()) + " -o " +
                          quote((dir / "scene.m").string()));
  ASSERT_EQ(r.exit_code, 0) << describe(r);
  const std::string script = read_text(dir / "scene.m");
  EXPECT_TRUE(contains(script, "e = eye_make(")) << script.substr(0, 400);
  EXPECT_TRUE(contains(script, "camimg_e = camera_take_image(c, e, lights);"));
  EXPECT_FALSE(contains(script, "not exported"));
  const CliResult face = run("export etsimul " + quote((kSource / "examples" / "near-eye-face.json").string()) +
                             " --set 'camera.distortion=[0,0,0,0,0]' -o " + quote((dir / "face.m").string()));
  ASSERT_EQ(face.exit_code, 0) << describe(face);
  EXPECT_TRUE(contains(read_text(dir / "face.m"), "The scene's eyelids and face are not exported"));
  EXPECT_TRUE(contains(face.err, "note: et_simul has no eyelids or face"));
  const CliResult refused = run("export etsimul " + quote((kSource / "examples" / "near-eye.json").string()) + " -o " +
                                quote((dir / "near.m").string()));
  EXPECT_EQ(refused.exit_code, 2) << describe(refused);
  EXPECT_TRUE(contains(refused.err, "camera.distortion")) << describe(refused);
  EXPECT_FALSE(fs::exists(dir / "near.m"));
  // A scene in motion: the still scene at its mid-point, as eyeray's truth has it.
  const CliResult moving = run("export etsimul " + quote((kSource / "examples" / "saccade-blur.json").string()) +
                               " --set 'camera.distortion=[0,0,0,0,0]' -o " + quote((dir / "moving.m").string()));
  ASSERT_EQ(moving.exit_code, 0) << describe(moving);
  EXPECT_TRUE(contains(moving.err, "exporting the still scene at the frame's mid-point, t = 4 ms")) << moving.err;
  const CliResult truth = run("truth " + quote((kSource / "examples" / "saccade-blur.json").string()) +
                              " --set 'camera.distortion=[0,0,0,0,0]'");
  const auto h = json::parse(truth.out)["eye"]["horizontal_deg"].get<double>();
  char fick[64];
  std::snprintf(fick, sizeof fick, "Fick angles %.17g,", h);
  EXPECT_TRUE(contains(read_text(dir / "moving.m"), fick)) << fick;
  EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"face.m", "moving.m", "scene.m"}));
}

// ---- one error handler for every subcommand -------------------------------------------------

// Bad input reads alike whatever the subcommand: exit 2 and "eyeray: FILE: invalid KIND:" with
// each problem on its own line; an output that cannot be written is an error, exit 1.
TEST(Cli, EverySubcommandReportsBadInputAlike) {
  TempDir dir;
  const fs::path scene = dir / "bad.json";
  write_text(scene, R"({"eye": {"pupil_radus_mm": 2}})");
  const std::string s = quote(scene.string());
  const std::string out = quote((dir / "out").string());
  for (const std::string command : {"truth " + s, "validate " + s, "render " + s + " -o " + out,
                                    "expose " + s + " --radiance " + quote((dir / "r.exr").string()) + " -o " + out,
                                    "export etsimul " + s + " -o " + quote((dir / "x.m").string())}) {
    SCOPED_TRACE(command);
    const CliResult r = run(command);
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_TRUE(contains(r.err, "eyeray: " + scene.string() + ": invalid scene:\n  eye.pupil_radus_mm: unknown key"))
        << describe(r);
  }
  EXPECT_FALSE(fs::exists(dir / "out"));

  const fs::path sequence = dir / "sequence.json";
  write_text(sequence, R"({"schema": "eyeray.sequence/1", "scene": "bad.json", "frames": 2, "tracks": {}, "bogus": 1})");
  const CliResult q = run("sequence " + quote(sequence.string()) + " -o " + out);
  EXPECT_EQ(q.exit_code, 2) << describe(q);
  EXPECT_TRUE(contains(q.err, "eyeray: " + sequence.string() + ": invalid sequence:\n  bogus: unknown key")) << describe(q);

  const fs::path dataset = dir / "dataset.json";
  write_text(dataset, R"({"bogus": 1})");
  const CliResult d = run("dataset " + quote(dataset.string()) + " -o " + out);
  EXPECT_EQ(d.exit_code, 2) << describe(d);
  EXPECT_TRUE(contains(d.err, "eyeray: " + dataset.string() + ": invalid dataset:\n")) << describe(d);
  EXPECT_TRUE(contains(d.err, "\n  bogus: unknown key")) << describe(d);

  fs::create_directories(dir / "empty");
  const CliResult m = run("dataset merge " + quote((dir / "empty").string()) + " -o " + out);
  EXPECT_EQ(m.exit_code, 2) << describe(m);
  EXPECT_TRUE(contains(m.err, "eyeray: dataset merge:\n  ")) << describe(m);
  EXPECT_FALSE(fs::exists(dir / "out"));

  const fs::path good = dir / "good.json";
  write_text(good, R"({"camera": {"position_mm": [0, 0, 50]}})");
  const CliResult w = run("truth " + quote(good.string()) + " -o " + quote((dir / "good.json" / "truth.json").string()));
  EXPECT_EQ(w.exit_code, 1) << describe(w);
  EXPECT_TRUE(contains(w.err, "eyeray: error: ")) << describe(w);
}

// Symbolic links planted under the names a writer's temporary would have had with a
// predictable suffix (pid, thread, counter: a shared directory, another user guessing) are
// never written through: the file is written under a name of its own and the links' target
// keeps its bytes.
TEST(AtomicFile, PlantedLinksAtTemporaryNamesAreNeverFollowed) {
  TempDir dir;
  write_text(dir / "victim.txt", "precious");
  const fs::path target = dir / "out.txt";
  // The writer's next names: ".out.txt.tmp.<pid>.<thread>.<counter>.txt"; plant links at every
  // counter value for this thread that the next writes can use.
  const std::string thread = std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id()) % 1000000);
  for (int counter = 0; counter < 64; ++counter)
    fs::create_symlink(dir / "victim.txt", dir / (".out.txt.tmp." + std::to_string(::getpid()) + "." + thread + "." +
                                                  std::to_string(counter) + ".txt"));
  eyeray::io::write_text_atomically(target, "new content");
  EXPECT_EQ(read_text(target), "new content");
  EXPECT_EQ(read_text(dir / "victim.txt"), "precious");
}
