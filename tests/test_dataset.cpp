// Dataset specs against independent computations: chi-square tests of every sampling routine
// (uniform, normal, truncated normal, weighted choice) against their closed-form CDFs, with
// the thresholds corrected for the number of tests; a sample's values depend only on (seed,
// index, path); the grid's enumeration, lists and ties; refusals that name the field and
// write nothing; and a dataset made whole, in shards into one directory, in shards merged
// from several, and after a kill in the middle, byte for byte the same.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "eyeray/core/errors.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "statistics.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace pipeline = eyeray::pipeline;
using eyeray::scene::Json;
using eyeray::test_statistics::chi_square_p;

using eyeray::test_support::read_text;
using eyeray::test_support::TempDir;
using eyeray::test_support::write_text;

const char* kScene = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [48, 36],
  "focal_length_mm": 0.26, "pixel_pitch_um": 3, "f_number": 4},
 "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
 "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
 "eyelids": {"closedness": 0.1},
 "render": {"samples_per_pixel": 4, "coverage_samples_per_axis": 2}})";

/// A spec in a temporary directory beside the base scene.
pipeline::DatasetSpec spec_of(const TempDir& dir, const std::string& parameters, std::uint64_t count, int seed = 3,
                              const std::string& extra = "") {
  write_text(dir / "scene.json", kScene);
  const std::string text = R"({"schema": "eyeray.dataset/1", "scene": "scene.json", "count": )" + std::to_string(count) +
                           R"(, "seed": )" + std::to_string(seed) + extra + R"(, "parameters": {)" + parameters + "}}";
  write_text(dir / "spec.json", text);
  return pipeline::load_dataset_file(dir / "spec.json");
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

/// Chi-square p-value of `values` against a CDF over `bins` equiprobable-in-range bins of [lo, hi].
double chi_square_of(const std::vector<double>& values, double lo, double hi, int bins,
                     const std::function<double(double)>& cdf) {
  std::vector<double> observed(bins + 2, 0.0), probability(bins + 2, 0.0);
  for (const double v : values) {
    const int b = v < lo ? 0 : v >= hi ? bins + 1 : 1 + static_cast<int>((v - lo) / (hi - lo) * bins);
    observed[std::min(b, bins + 1)] += 1.0;
  }
  probability[0] = cdf(lo);
  for (int b = 0; b < bins; ++b) probability[b + 1] = cdf(lo + (hi - lo) * (b + 1) / bins) - cdf(lo + (hi - lo) * b / bins);
  probability[bins + 1] = 1.0 - cdf(hi);
  return chi_square_p(observed, probability, static_cast<double>(values.size()));
}

TEST(DatasetSampling, EveryDistributionPassesItsChiSquareTest) {
  TempDir dir;
  const auto spec = spec_of(dir, R"("eye.gaze.horizontal_deg": {"uniform": [-15, 25]},
      "eye.gaze.vertical_deg": {"normal": {"mean": 2, "sigma": 5}},
      "eye.pupil_radius_mm": {"truncated_normal": {"mean": 2.5, "sigma": 0.8, "low": 1.8, "high": 3.5}},
      "render.materials.iris_texture": {"choice": {"values": ["light", "dark"], "weights": [3, 1]}},
      "camera.position_mm": {"uniform": [[6, -26, 34], [10, -22, 38]]})",
                            20000, 11);
  const Json base = Json::parse(kScene);
  std::vector<double> h, v, r, cx;
  double light = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Json values = pipeline::sample_parameters(spec, base, static_cast<std::uint64_t>(i));
    h.push_back(values["eye.gaze.horizontal_deg"].get<double>());
    v.push_back(values["eye.gaze.vertical_deg"].get<double>());
    r.push_back(values["eye.pupil_radius_mm"].get<double>());
    cx.push_back(values["camera.position_mm"][0].get<double>());
    light += values["render.materials.iris_texture"] == "light";
    ASSERT_GE(r.back(), 1.8);
    ASSERT_LE(r.back(), 3.5);
  }
  // Five tests at an overall level of 1e-3: each at 2e-4 (Bonferroni).
  const double alpha = 1e-3 / 5;
  const double p_uniform = chi_square_of(h, -15, 25, 40, [](double x) { return std::clamp((x + 15) / 40, 0.0, 1.0); });
  const double p_normal = chi_square_of(v, -13, 17, 40, [](double x) { return normal_cdf((x - 2) / 5); });
  const double a = normal_cdf((1.8 - 2.5) / 0.8), b = normal_cdf((3.5 - 2.5) / 0.8);
  const double p_truncated = chi_square_of(r, 1.8, 3.5, 40, [&](double x) {
    return std::clamp((normal_cdf((x - 2.5) / 0.8) - a) / (b - a), 0.0, 1.0);
  });
  const double p_vector = chi_square_of(cx, 6, 10, 20, [](double x) { return std::clamp((x - 6) / 4, 0.0, 1.0); });
  const double p_choice = chi_square_p({light, n - light}, {0.75, 0.25}, n);
  std::cout << "p: uniform " << p_uniform << ", normal " << p_normal << ", truncated " << p_truncated << ", vector "
            << p_vector << ", choice " << p_choice << "\n";
  for (const double p : {p_uniform, p_normal, p_truncated, p_vector, p_choice}) EXPECT_GT(p, alpha);
}

TEST(DatasetSampling, ASamplesValuesDependOnlyOnSeedIndexAndPath) {
  TempDir dir;
  const Json base = Json::parse(kScene);
  const auto small = spec_of(dir, R"("eye.gaze.horizontal_deg": {"uniform": [-15, 15]})", 10);
  // More samples, and another parameter besides: the same draws for this one.
  const auto large = spec_of(dir, R"("eye.gaze.horizontal_deg": {"uniform": [-15, 15]},
      "eye.gaze.vertical_deg": {"normal": {"mean": 0, "sigma": 3}})", 5000);
  const auto reseeded = spec_of(dir, R"("eye.gaze.horizontal_deg": {"uniform": [-15, 15]})", 10, 4);
  for (std::uint64_t i = 0; i < 10; ++i) {
    const double a = pipeline::sample_parameters(small, base, i)["eye.gaze.horizontal_deg"].get<double>();
    EXPECT_EQ(a, pipeline::sample_parameters(large, base, i)["eye.gaze.horizontal_deg"].get<double>());
    EXPECT_NE(a, pipeline::sample_parameters(reseeded, base, i)["eye.gaze.horizontal_deg"].get<double>());
    if (i > 0) EXPECT_NE(a, pipeline::sample_parameters(small, base, i - 1)["eye.gaze.horizontal_deg"].get<double>());
  }
}

TEST(DatasetSampling, GridsListsAndTies) {
  TempDir dir;
  const Json base = Json::parse(kScene);
  const auto spec = spec_of(dir, R"("eyelids.closedness": {"grid": [0.0, 0.3]},
      "eye.pupil_radius_mm": {"grid": [2.0, 2.5, 3.0]},
      "render.materials.iris_texture": {"list": ["light", "dark", "light", "dark", "dark"]},
      "camera.position_mm": {"uniform": [[6, -26, 34], [10, -22, 38]]},
      "leds.0.position_mm": {"relative_to": "camera.position_mm", "offset": [-20, 4, -2]},
      "leds.0.radius_mm": {"relative_to": "eye.pupil_radius_mm", "offset": -1.5})",
                            13);
  std::map<std::pair<double, double>, int> combinations;
  for (std::uint64_t i = 0; i < 13; ++i) {
    const Json v = pipeline::sample_parameters(spec, base, i);
    // Grid: the 6 combinations in order, the first path (eye.pupil_radius_mm) slowest.
    const double radius = v["eye.pupil_radius_mm"].get<double>(), closed = v["eyelids.closedness"].get<double>();
    EXPECT_EQ(radius, (std::vector<double>{2.0, 2.5, 3.0})[(i % 6) / 2]) << i;
    EXPECT_EQ(closed, (std::vector<double>{0.0, 0.3})[i % 2]) << i;
    ++combinations[{radius, closed}];
    EXPECT_EQ(v["render.materials.iris_texture"], (std::vector<std::string>{"light", "dark", "light", "dark", "dark"})[i % 5]);
    for (int k = 0; k < 3; ++k)
      EXPECT_DOUBLE_EQ(v["leds.0.position_mm"][k].get<double>(),
                       v["camera.position_mm"][k].get<double>() + (std::vector<double>{-20, 4, -2})[k]);
    EXPECT_DOUBLE_EQ(v["leds.0.radius_mm"].get<double>(), radius - 1.5);
  }
  EXPECT_EQ(combinations.size(), 6u);
}

std::vector<std::string> refusal(const TempDir& dir, const std::string& parameters, const std::string& extra = "") {
  try {
    spec_of(dir, parameters, 4, 3, extra);
  } catch (const eyeray::core::ValidationError& e) {
    return e.messages();
  }
  return {};
}

bool mentions(const std::vector<std::string>& messages, const std::string& text) {
  for (const auto& m : messages)
    if (m.find(text) != std::string::npos) return true;
  return false;
}

TEST(DatasetSpec, BadDistributionsAreRefusedNamingTheField) {
  TempDir dir;
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius": {"uniform": [1, 2]})"), "eye.pupil_radius: unknown key"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius_mm": {"uniform": [3, 2]})"),
                       "parameters.eye.pupil_radius_mm.uniform = [3,2]: low (3.0) must not exceed high (2.0)"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.gaze.vertical_deg": {"normal": {"mean": 0, "sigma": -1}})"),
                       "parameters.eye.gaze.vertical_deg.normal.sigma = -1: must be >= 0"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius_mm": {"truncated_normal": {"mean": 2, "sigma": 1, "low": 3, "high": 2}})"),
                       "parameters.eye.pupil_radius_mm.truncated_normal.low = 3: must be below high"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius_mm": {"uniform": [1, 7]})"),
                       "parameters.eye.pupil_radius_mm at its high (7.0): eye.pupil_radius_mm = 7.0"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius_mm": {"beta": [1, 2]})"), "parameters.eye.pupil_radius_mm.beta: unknown key"));
  EXPECT_TRUE(mentions(refusal(dir, R"("eye.pupil_radius_mm": {"choice": {"values": [1, 2], "weights": [1, -1]}})"),
                       "weights = [1,-1]: must not be negative"));
  EXPECT_TRUE(mentions(refusal(dir, R"("leds.0.position_mm": {"relative_to": "camera.fov"})"),
                       "parameters.leds.0.position_mm.relative_to = \"camera.fov\": neither a parameter nor a field"));
  EXPECT_TRUE(mentions(refusal(dir, R"("a.b": {"relative_to": "c.d"}, "c.d": {"relative_to": "a.b"})"), "the ties form a cycle"));
  EXPECT_TRUE(mentions(refusal(dir, R"("render.image_index": {"list": [1, 2]})"), "parameters.render.image_index"));
  EXPECT_TRUE(mentions(refusal(dir, "", R"(, "files": ["image", "depth"])"), "files: \"depth\" is not one of"));
  EXPECT_TRUE(mentions(refusal(dir, "", R"(, "files": ["sensor"])"), "files: \"sensor\" needs a sensor section"));
  EXPECT_TRUE(mentions(refusal(dir, "", R"(, "colour": 1)"), "colour: unknown key"));
  EXPECT_THROW(pipeline::parse_shard("3/3"), eyeray::core::ValidationError);
  EXPECT_THROW(pipeline::parse_shard("1/0"), eyeray::core::ValidationError);
  EXPECT_THROW(pipeline::parse_shard("-1/2"), eyeray::core::ValidationError);
  EXPECT_EQ(pipeline::parse_shard("2/5").index, 2u);
}

const auto contents = eyeray::test_support::file_tree;

/// Runs every sample of `spec` into `out`; the options, for running it again.
pipeline::DatasetOptions run_whole(const pipeline::DatasetSpec& spec, const fs::path& out) {
  pipeline::DatasetOptions options;
  options.output_directory = out;
  pipeline::run_dataset(spec, options);
  return options;
}

const char* kParameters = R"("eye.gaze.horizontal_deg": {"uniform": [-15, 15]},
    "eye.gaze.vertical_deg": {"normal": {"mean": 0, "sigma": 5}},
    "eyelids.closedness": {"grid": [0.0, 0.3]},
    "leds.0.position_mm": {"relative_to": "camera.position_mm", "offset": [-20, 4, -2]})";

TEST(DatasetRun, WholeShardedMergedAndResumedAreTheSameBytes) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 7);
  pipeline::DatasetOptions whole;
  whole.output_directory = dir / "whole";
  const auto report = pipeline::run_dataset(spec, whole);
  EXPECT_EQ(report.rendered, 7u);
  EXPECT_TRUE(report.manifest_written);
  const auto reference = contents(dir / "whole");
  // manifest, dataset.json, and per sample its image, labels, truth and record.
  EXPECT_EQ(reference.size(), 2u + 7u * 4u);
  std::istringstream manifest(reference.at("manifest.jsonl"));
  std::string line;
  int lines = 0;
  while (std::getline(manifest, line)) {
    const Json record = Json::parse(line);
    EXPECT_EQ(record["index"], lines);
    EXPECT_TRUE(record["truth"].contains("pupil_ellipse"));
    EXPECT_EQ(record["files"]["image"], "images/" + std::string(6 - std::to_string(lines).size(), '0') + std::to_string(lines) + ".png");
    ++lines;
  }
  EXPECT_EQ(lines, 7);
  // Three shards into one directory, in an order of their own: no manifest until the last.
  for (const std::uint64_t k : {2u, 0u, 1u}) {
    pipeline::DatasetOptions shard;
    shard.output_directory = dir / "shared";
    shard.shard = {k, 3};
    const auto r = pipeline::run_dataset(spec, shard);
    EXPECT_EQ(r.manifest_written, k == 1) << k;
  }
  EXPECT_EQ(contents(dir / "shared"), reference);
  // Three shards into three directories, merged.
  std::vector<fs::path> parts;
  for (std::uint64_t k = 0; k < 3; ++k) {
    pipeline::DatasetOptions shard;
    shard.output_directory = dir / ("part" + std::to_string(k));
    shard.shard = {k, 3};
    pipeline::run_dataset(spec, shard);
    parts.push_back(shard.output_directory);
  }
  EXPECT_EQ(pipeline::merge_datasets({parts[0], parts[1]}, dir / "merged"), 2u);  // shard 2 missing
  EXPECT_FALSE(fs::exists(dir / "merged" / "manifest.jsonl"));
  EXPECT_EQ(pipeline::merge_datasets(parts, dir / "merged"), 0u);
  EXPECT_EQ(contents(dir / "merged"), reference);
  // A run that died: two samples' records lost (one with a truncated image), a temporary file
  // left behind. Resuming redoes those two only, and leaves the others' files untouched.
  fs::copy(dir / "whole", dir / "crashed", fs::copy_options::recursive);
  fs::remove(dir / "crashed" / "records" / "000003.json");
  fs::remove(dir / "crashed" / "records" / "000005.json");
  fs::remove(dir / "crashed" / "manifest.jsonl");
  write_text(dir / "crashed" / "images" / "000003.png", "truncated");
  write_text(dir / "crashed" / "images" / ".000005.png.tmp.1234.5.6.png", "partial");
  pipeline::DatasetOptions resume;
  resume.output_directory = dir / "crashed";
  const auto resumed = pipeline::run_dataset(spec, resume);
  EXPECT_EQ(resumed.rendered, 2u);
  EXPECT_EQ(resumed.already_complete, 5u);
  EXPECT_EQ(contents(dir / "crashed"), reference);
  // Another spec is refused in that directory, naming what differs, and writes nothing.
  const auto other = spec_of(dir, kParameters, 8);
  pipeline::DatasetOptions into;
  into.output_directory = dir / "whole";
  try {
    pipeline::run_dataset(other, into);
    ADD_FAILURE() << "accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_NE(e.messages().front().find("holds another dataset"), std::string::npos) << e.messages().front();
    EXPECT_NE(e.messages().front().find("/count"), std::string::npos) << e.messages().front();
  }
  EXPECT_EQ(contents(dir / "whole"), reference);
  // Merging directories of different datasets is refused.
  pipeline::DatasetOptions eight;
  eight.output_directory = dir / "eight";
  eight.shard = {0, 4};
  pipeline::run_dataset(other, eight);
  EXPECT_THROW(pipeline::merge_datasets({dir / "whole", dir / "eight"}, dir / "mixed"), eyeray::core::ValidationError);
}

TEST(DatasetSampling, FarTailsAndTiesToElements) {
  TempDir dir;
  const Json base = Json::parse(kScene);
  // A truncated normal far in the upper tail (found in review: Phi rounded to 1 there and
  // gave NaN): every draw finite and inside, with the mean of the truncated normal,
  // E[X | X > a] = phi(a) / Q(a) for the standard normal, within 4 standard errors.
  const auto tail = spec_of(dir, R"("eye.gaze.horizontal_deg": {"truncated_normal": {"mean": 0, "sigma": 1, "low": 5.2, "high": 50}},
      "camera.position_mm": {"uniform": [[6, -26, 34], [10, -22, 38]]},
      "leds.0.position_mm.0": {"relative_to": "camera.position_mm.0", "offset": -20},
      "leds.0.radius_mm": {"relative_to": "camera.position_mm.2", "offset": -33.5})",
                            20000);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Json v = pipeline::sample_parameters(tail, base, static_cast<std::uint64_t>(i));
    const double x = v["eye.gaze.horizontal_deg"].is_number() ? v["eye.gaze.horizontal_deg"].get<double>() : NAN;
    ASSERT_TRUE(std::isfinite(x)) << i;
    ASSERT_GE(x, 5.2);
    ASSERT_LE(x, 50.0);
    sum += x;
    sum2 += x * x;
    // Ties to an element of a drawn field read the drawn value (found in review: the base's).
    EXPECT_DOUBLE_EQ(v["leds.0.position_mm.0"].get<double>(), v["camera.position_mm"][0].get<double>() - 20.0);
    EXPECT_DOUBLE_EQ(v["leds.0.radius_mm"].get<double>(), v["camera.position_mm"][2].get<double>() - 33.5);
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  const double a = 5.2, q = 0.5 * std::erfc(a / std::sqrt(2.0)), phi = std::exp(-0.5 * a * a) / std::sqrt(2.0 * M_PI);
  EXPECT_NEAR(mean, phi / q, 4.0 * sd / std::sqrt(n));
  // Grids beyond counting are refused, not divided by zero.
  std::string grids;
  for (int k = 0; k < 64; ++k) grids += std::string(k ? ", " : "") + "\"a" + std::to_string(k) + "\": {\"grid\": [0, 1]}";
  EXPECT_TRUE(mentions(refusal(dir, grids), "combinations; at most 1e18"));
}

TEST(DatasetRun, ARecordWithoutItsFilesIsRedoneAndNotMerged) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 5);
  const auto whole = run_whole(spec, dir / "whole");
  const auto reference = contents(dir / "whole");
  // Shards into two directories; one loses an image (its record stays), one a truth file is
  // altered: merging takes neither sample, and reports them missing.
  for (std::uint64_t k = 0; k < 2; ++k) {
    pipeline::DatasetOptions shard;
    shard.output_directory = dir / ("part" + std::to_string(k));
    shard.shard = {k, 2};
    pipeline::run_dataset(spec, shard);
  }
  fs::remove(dir / "part0" / "images" / "000002.png");
  write_text(dir / "part1" / "truth" / "000003.json", "{}");
  EXPECT_EQ(pipeline::merge_datasets({dir / "part0", dir / "part1"}, dir / "merged"), 2u);
  EXPECT_FALSE(fs::exists(dir / "merged" / "manifest.jsonl"));
  // Resuming each shard redoes exactly those samples; then the merge is the single run.
  for (std::uint64_t k = 0; k < 2; ++k) {
    pipeline::DatasetOptions shard;
    shard.output_directory = dir / ("part" + std::to_string(k));
    shard.shard = {k, 2};
    EXPECT_EQ(pipeline::run_dataset(spec, shard).rendered, 1u) << k;
  }
  EXPECT_EQ(pipeline::merge_datasets({dir / "part0", dir / "part1"}, dir / "merged"), 0u);
  EXPECT_EQ(contents(dir / "merged"), reference);
  // A temporary manifest left by a kill while it was written goes once the manifest stands.
  write_text(dir / "whole" / ".manifest.jsonl.tmp.123.4.5", "partial");
  fs::remove(dir / "whole" / "manifest.jsonl");
  EXPECT_TRUE(pipeline::run_dataset(spec, whole).manifest_written);
  EXPECT_EQ(contents(dir / "whole"), reference);
}

// ---- shared directories on hostile ground (issue 14) --------------------------------------

// A record naming a file outside its own (here "../../escape/x", with a matching size and
// hash) is not a complete sample: merge copies nothing outside its output and reports the
// sample missing; resuming redoes it.
TEST(DatasetRun, ARecordNamingAnotherPlaceIsNeitherMergedNorTrusted) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 2);
  const auto whole = run_whole(spec, dir / "in" / "whole");
  const auto reference = contents(dir / "in" / "whole");
  const fs::path record_file = dir / "in" / "whole" / "records" / "000001.json";
  Json record = Json::parse(read_text(record_file));
  const std::string truth_bytes = read_text(dir / "in" / "whole" / record["files"]["truth"].get<std::string>());
  record["files"]["truth"] = "../../escape/x";
  fs::create_directories(dir / "escape");
  write_text(dir / "escape" / "x", truth_bytes);  // size and hash match the record's checks
  write_text(record_file, record.dump() + "\n");
  // The output deeper than the input: its "../../escape/x" would be out/escape/x.
  const fs::path merged = dir / "out" / "deep" / "merged";
  EXPECT_EQ(pipeline::merge_datasets({dir / "in" / "whole"}, merged), 1u);
  EXPECT_FALSE(fs::exists(dir / "out" / "escape"));
  EXPECT_FALSE(fs::exists(merged / "records" / "000001.json"));
  EXPECT_EQ(pipeline::run_dataset(spec, whole).rendered, 1u);
  EXPECT_EQ(contents(dir / "in" / "whole"), reference);
}

// A symbolic link planted where the claim's temporary goes is never written through (its
// target keeps its bytes) and dataset.json is a regular file; a dataset.json that is a link
// is refused; a record that is a link (to /dev/zero, which would never end) is not trusted.
TEST(DatasetRun, PlantedLinksAreNeverFollowed) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 2);
  write_text(dir / "victim.txt", "precious");
  const fs::path out = dir / "out";
  fs::create_directories(out);
  fs::create_symlink(dir / "victim.txt", out / (".dataset.json.claim." + std::to_string(::getpid())));
  pipeline::DatasetOptions options;
  options.output_directory = out;
  EXPECT_TRUE(pipeline::run_dataset(spec, options).manifest_written);
  EXPECT_EQ(read_text(dir / "victim.txt"), "precious");
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(out / "dataset.json")));
  const auto reference = contents(out);
  // A record replaced by a link to /dev/zero: redone, not read.
  fs::remove(out / "records" / "000000.json");
  fs::create_symlink("/dev/zero", out / "records" / "000000.json");
  EXPECT_EQ(pipeline::run_dataset(spec, options).rendered, 1u);
  EXPECT_EQ(contents(out), reference);
  // dataset.json as a link to a copy of itself: refused.
  const fs::path linked = dir / "linked";
  fs::create_directories(linked);
  fs::copy_file(out / "dataset.json", dir / "copy.json");
  fs::create_symlink(dir / "copy.json", linked / "dataset.json");
  pipeline::DatasetOptions into;
  into.output_directory = linked;
  EXPECT_THROW(pipeline::run_dataset(spec, into), eyeray::core::ValidationError);
}

// A run killed between its claim's temporary and the link leaves that temporary; resuming
// removes it, so the directory ends as a run that was never killed.
TEST(DatasetRun, AClaimLeftByAKillIsCleanedOnResume) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 2);
  const auto options = run_whole(spec, dir / "out");
  const auto reference = contents(dir / "out");
  write_text(dir / "out" / ".dataset.json.claim.99999", "{}");
  pipeline::run_dataset(spec, options);
  EXPECT_EQ(contents(dir / "out"), reference);
}

// Runs on one directory coordinate through each sample's lock: a sample locked by another
// run (here the test holds its lock, as a live run would) is left to it, its files in flight
// untouched, and done by the next run once free; the result is the single run's bytes.
/// Holds one sample's lock on a dataset directory, as another run rendering it would.
class SampleLockHolder {
 public:
  SampleLockHolder(const fs::path& dataset_dir, std::uint64_t index)
      : fd_(::open((dataset_dir / "dataset.json").c_str(), O_RDWR)) {
    lock_.l_type = F_WRLCK;
    lock_.l_whence = SEEK_SET;
    lock_.l_start = static_cast<off_t>(pipeline::sample_lock_offset + index);
    lock_.l_len = 1;
    EXPECT_GE(fd_, 0);
    EXPECT_EQ(::fcntl(fd_, F_OFD_SETLK, &lock_), 0);
  }
  ~SampleLockHolder() { release(); }
  void release() {
    if (fd_ < 0) return;
    lock_.l_type = F_UNLCK;
    EXPECT_EQ(::fcntl(fd_, F_OFD_SETLK, &lock_), 0);
    ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_;
  struct flock lock_ {};
};

TEST(DatasetRun, ASampleAnotherRunIsRenderingIsLeftToIt) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 3);
  const auto whole = run_whole(spec, dir / "whole");
  const auto reference = contents(dir / "whole");
  pipeline::DatasetOptions options;
  options.output_directory = dir / "out";
  // The directory claimed, with sample 1 "in flight" under another run's lock.
  {
    pipeline::DatasetOptions none = options;
    none.shard = {2, 3};  // renders sample 2 only
    pipeline::run_dataset(spec, none);
  }
  SampleLockHolder holder(dir / "out", 1);  // sample 1 held as by another run
  fs::create_directories(dir / "out" / "images");
  write_text(dir / "out" / "images" / ".000001.png.tmp.77.1.0.png", "being written");
  const auto first = pipeline::run_dataset(spec, options);
  EXPECT_EQ(first.busy, 1u);
  EXPECT_EQ(first.rendered, 1u);  // sample 0 (sample 2 was done)
  EXPECT_FALSE(first.manifest_written);
  EXPECT_EQ(read_text(dir / "out" / "images" / ".000001.png.tmp.77.1.0.png"), "being written");
  holder.release();
  // Free again (its "run" died): the next run does it, leftovers and all.
  const auto second = pipeline::run_dataset(spec, options);
  EXPECT_EQ(second.busy, 0u);
  EXPECT_EQ(second.rendered, 1u);
  EXPECT_TRUE(second.manifest_written);
  EXPECT_EQ(contents(dir / "out"), reference);
}

// Merge takes the output's sample locks as a run does: a sample another run holds in the
// output is waited for, not written beside that run (whose leftover cleaning would remove the
// merge's files in flight, or the merge the run's).
TEST(DatasetRun, MergeWaitsForASampleARunHoldsInTheOutput) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 3);
  run_whole(spec, dir / "whole");
  const auto reference = contents(dir / "whole");
  pipeline::DatasetOptions claim;
  claim.output_directory = dir / "out";
  claim.shard = {2, 3};  // the output claimed, sample 2 rendered there
  pipeline::run_dataset(spec, claim);
  SampleLockHolder holder(dir / "out", 1);  // sample 1 held as by another run
  std::uint64_t missing = 99;
  std::string failure;
  std::thread merge([&] {
    try {
      missing = pipeline::merge_datasets({dir / "whole"}, dir / "out");
    } catch (const std::exception& e) {
      failure = e.what();
    }
  });
  // Sample 0 merged, then the merge waits at sample 1 for as long as the lock is held.
  for (int k = 0; k < 6000 && !fs::exists(dir / "out" / "records" / "000000.json"); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(fs::exists(dir / "out" / "records" / "000000.json"));
  EXPECT_FALSE(fs::exists(dir / "out" / "records" / "000001.json"));
  holder.release();
  merge.join();
  EXPECT_EQ(failure, "");
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(contents(dir / "out"), reference);
}

// Another shard's record planted as a link to /dev/zero: the manifest check reads records
// bounded and never through a link, so the run ends (it read for ever) without a manifest.
TEST(DatasetRun, ARecordThatIsALinkToADeviceIsNotRead) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 2);
  pipeline::DatasetOptions options;
  options.output_directory = dir / "out";
  options.shard = {0, 2};
  pipeline::run_dataset(spec, options);
  fs::create_symlink("/dev/zero", dir / "out" / "records" / "000001.json");
  const auto report = pipeline::run_dataset(spec, options);
  EXPECT_EQ(report.already_complete, 1u);
  EXPECT_FALSE(report.manifest_written);
  EXPECT_FALSE(fs::exists(dir / "out" / "manifest.jsonl"));
}

// A link planted as one of the dataset's subdirectories (images -> someone's folder) is
// refused when the directory is claimed or resumed; nothing is written through it.
TEST(DatasetRun, ALinkedSubdirectoryIsRefused) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 1);
  fs::create_directories(dir / "victim");
  write_text(dir / "victim" / "photo.png", "precious");
  fs::create_directories(dir / "out");
  fs::create_directory_symlink(dir / "victim", dir / "out" / "images");
  pipeline::DatasetOptions options;
  options.output_directory = dir / "out";
  try {
    pipeline::run_dataset(spec, options);
    FAIL() << "a linked images directory was written into";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_NE(e.messages().front().find("images: not a directory of its own"), std::string::npos) << e.messages().front();
  }
  EXPECT_EQ(contents(dir / "victim").size(), 1u);
  EXPECT_EQ(read_text(dir / "victim" / "photo.png"), "precious");
}

// A record that names fewer files than the dataset has (its own names, sizes and hashes all
// right) is no complete sample: merge leaves it, resume redoes it.
TEST(DatasetRun, ARecordNamingOnlySomeOfTheFilesIsNotComplete) {
  TempDir dir;
  const auto spec = spec_of(dir, kParameters, 2);
  const auto whole = run_whole(spec, dir / "whole");
  const auto reference = contents(dir / "whole");
  const fs::path record_file = dir / "whole" / "records" / "000000.json";
  Json record = Json::parse(read_text(record_file));
  record["files"].erase("labels");
  record["checks"].erase("labels");
  write_text(record_file, record.dump() + "\n");
  EXPECT_EQ(pipeline::merge_datasets({dir / "whole"}, dir / "merged"), 1u);
  EXPECT_FALSE(fs::exists(dir / "merged" / "records" / "000000.json"));
  EXPECT_EQ(pipeline::run_dataset(spec, whole).rendered, 1u);
  EXPECT_EQ(contents(dir / "whole"), reference);
}

}  // namespace
