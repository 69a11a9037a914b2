// The documented ranges against the parser's (docs/scene-format.md, and the sections documented
// on their own pages: docs/face.md, docs/sensor.md; the specs' keys of docs/datasets.md and
// docs/sequences.md): every row of every key table whose allowed column gives an interval is
// read from the markdown (doc_tables.hpp), and the field is set just inside and just outside
// each bound of it: the parser must accept the one and refuse the other with
// `path = value: must be ... [lo, hi]`, the interval in the message the doc's. The doc is the
// independent source: a bound changed in the code alone, or in the doc alone, fails. Also the
// refusals that no table states (a denormal focal length, derived focal lengths, a head mesh or
// a motion beyond the world's coordinates, a spec's numbers).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "doc_tables.hpp"
#include "eyeray/core/errors.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using eyeray::core::ValidationError;
using eyeray::scene::Json;
using eyeray::test_support::DocRow;
using eyeray::test_support::read_doc_tables;
using eyeray::test_support::scene_for;

const fs::path source_dir = EYERAY_SOURCE_DIR;

// ---- the doc's intervals -------------------------------------------------------------------

/// A number as the docs write it: U+2212 for minus, "1e7", "2^31 − 1" or "2³¹ − 1"; nullopt for
/// an expression ("2 (R + gap)", "2^bits − 2").
std::optional<double> number_of(std::string text) {
  text = std::regex_replace(text, std::regex("\xE2\x88\x92"), "-");
  text = std::regex_replace(text, std::regex("^ +| +$"), "");
  if (text == "2^31 - 1" || text == "2\xC2\xB3\xC2\xB9 - 1") return 2147483647.0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) return std::nullopt;
  return v;
}

struct Bound {
  std::optional<double> value;  ///< nullopt: an expression, not tested
  bool open = false;
};
struct Interval {
  Bound lo, hi;
};

/// The first interval in a text: "[a, b]", "(a, b]", ..., whose lower bound is a number; the
/// upper one may be an expression with parentheses ("[10, 2 (R + gap))").
std::optional<Interval> first_interval(const std::string& text) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '[' && text[i] != '(') continue;
    const std::size_t comma = text.find(',', i);
    if (comma == std::string::npos) return std::nullopt;
    const auto lo = number_of(text.substr(i + 1, comma - i - 1));
    if (!lo) continue;
    int depth = 0;
    for (std::size_t j = comma + 1; j < text.size(); ++j) {
      const char c = text[j];
      if (c == '(') ++depth;
      else if ((c == ')' || c == ']') && depth > 0) --depth;
      else if (c == ')' || c == ']') {
        return Interval{{lo, text[i] == '('}, {number_of(text.substr(comma + 1, j - comma - 1)), c == ')'}};
      }
    }
    return std::nullopt;
  }
  return std::nullopt;
}

/// The last interval of a message (the rule it states), as numbers.
std::optional<Interval> message_interval(const std::string& message) {
  static const std::regex interval(R"(([\[(])(-?[0-9][0-9.e+\-]*), (-?[0-9][0-9.e+\-]*)([\])]))");
  std::optional<Interval> last;
  for (auto it = std::sregex_iterator(message.begin(), message.end(), interval); it != std::sregex_iterator(); ++it)
    last = Interval{{std::stod((*it)[2]), (*it)[1] == "("}, {std::stod((*it)[3]), (*it)[4] == ")"}};
  return last;
}

/// One documented field with its interval.
struct Field {
  std::string path;     ///< as in messages: "leds[0].radius_mm"
  std::string allowed;  ///< the cell (or its part for this key)
  Interval interval;
  int length = 0;       ///< an array's (0: a number)
  bool integer = false;
  bool zero_allowed = false;  ///< "0, or [a, b]": 0 is allowed besides the interval
  std::string where;
};

/// The fields of the doc's key tables that have an interval; `unranged` gets the numeric
/// rows without one.
std::vector<Field> documented_fields(const fs::path& file, const std::map<std::string, std::string>& headings,
                                     std::vector<std::string>& unranged) {
  std::vector<Field> out;
  static const std::regex array_type(R"(^(\d+)(-vector| numbers| integers)$)");
  for (const DocRow& row : read_doc_tables(file, headings)) {
    const auto allowed = row.cell("allowed");
    if (!allowed) continue;
    // The type, or in the tables without one the unit column's "bool", "object", "integer".
    const std::string type = row.cell("type").value_or(row.cell("unit").value_or(""));
    std::smatch m;
    const int length = std::regex_match(type, m, array_type) ? std::stoi(m[1]) : 0;
    const bool integer = type.find("integer") != std::string::npos;
    const bool numeric = length > 0 || type == "number" || type == "integer";
    // Without a type column the unit column holds the type of the keys that have no unit.
    const bool typed = row.cell("type").has_value();
    if (typed ? !numeric : (type == "bool" || type == "object")) continue;
    // Keys: per lid ("default (upper, lower)"), and one allowed part per key when the cell has
    // as many parts ("0 (off) or [1, 4096]; [3, 65536]").
    std::vector<std::string> keys;
    const bool per_lid = row.column("default") == "default (upper, lower)";
    for (const auto& k : row.keys) {
      if (per_lid) {
        keys.push_back("upper." + k);
        keys.push_back("lower." + k);
      } else {
        keys.push_back(k);
      }
    }
    std::vector<std::string> parts;
    {
      std::string rest = *allowed;
      for (std::size_t semi; (semi = rest.find("; ")) != std::string::npos; rest = rest.substr(semi + 2))
        parts.push_back(rest.substr(0, semi));
      parts.push_back(rest);
    }
    const bool one_part_per_key = !per_lid && row.keys.size() > 1 && parts.size() == row.keys.size();
    for (std::size_t k = 0; k < keys.size(); ++k) {
      const std::string text = one_part_per_key ? parts[k] : *allowed;
      const std::string path = (row.section.empty() ? "" : row.section + ".") + keys[k];
      const auto interval = first_interval(text);
      if (!interval) {
        if (numeric) unranged.push_back(path);
        continue;
      }
      Field f{path, text, *interval, length, integer, false, file.filename().string() + ":" + std::to_string(row.line)};
      f.zero_allowed = std::regex_search(text, std::regex(R"(^0( \([^)]*\))?,? or )"));
      out.push_back(f);
    }
  }
  return out;
}

// ---- the parser's answers ------------------------------------------------------------------

/// The messages of a document's refusal (none: accepted).
using Parse = std::function<std::vector<std::string>(const Json& document)>;

std::vector<std::string> messages_of(const std::function<void()>& parse) {
  try {
    parse();
  } catch (const ValidationError& e) {
    return e.messages();
  }
  return {};
}

/// `path` ("leds[0].radius_mm") as set_json_path's dotted path ("leds.0.radius_mm").
std::string dotted(const std::string& path) { return std::regex_replace(path, std::regex(R"(\[(\d+)\])"), ".$1"); }

/// Whether a message refuses `path` (or an element of it) = `shown` by a range: "path = v:
/// must be ..." or "path[0] = v: must be ...", stating an interval.
bool refuses_by_range(const std::string& message, const std::string& path, const std::string& shown) {
  for (const std::string& head : {path + " = " + shown + ": must be ", path + "[0] = " + shown + ": must be "})
    if (message.rfind(head, 0) == 0 && message_interval(message)) return true;
  return false;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& m : v) s += "\n  " + m;
  return s;
}

/// Sets the field to `value` (every element of an array) in `base` and parses.
std::vector<std::string> try_value(const Field& f, const Json& base, const Json& value, const Parse& parse) {
  Json document = base;
  Json v = value;
  if (f.length > 0) v = Json(std::vector<Json>(static_cast<std::size_t>(f.length), value));
  eyeray::scene::set_json_path(document, dotted(f.path), v, "test");
  return parse(document);
}

/// Checks one field: just inside each bound accepted (no range refusal of it), just outside
/// refused with the doc's interval; 0 accepted where the doc allows it.
void check_field(const Field& f, const Json& base, const Parse& parse, int& checks) {
  auto value_json = [&](double v) { return f.integer && std::floor(v) == v && std::abs(v) < 9e15 ? Json(static_cast<long long>(v)) : Json(v); };
  auto expect_accepted = [&](double v, const std::string& what) {
    const Json value = value_json(v);
    const auto m = try_value(f, base, value, parse);
    for (const auto& message : m)
      EXPECT_FALSE(refuses_by_range(message, f.path, value.dump()))
          << f.where << ": " << f.path << " = " << value.dump() << " (" << what << " of " << f.allowed
          << ") refused:" << joined(m);
    ++checks;
  };
  auto expect_refused = [&](double v, const std::string& what) {
    const Json value = value_json(v);
    const auto m = try_value(f, base, value, parse);
    const auto it = std::find_if(m.begin(), m.end(), [&](const std::string& s) { return refuses_by_range(s, f.path, value.dump()); });
    ASSERT_NE(it, m.end()) << f.where << ": " << f.path << " = " << value.dump() << " (" << what << " of " << f.allowed
                           << ") not refused by its range:" << joined(m);
    const auto stated = message_interval(*it);
    ASSERT_TRUE(stated);
    // The message's interval is the doc's, bound by bound (a bound the doc writes as an
    // expression is not compared).
    for (const auto& [doc, code, side] : {std::tuple{f.interval.lo, stated->lo, "lower"}, std::tuple{f.interval.hi, stated->hi, "upper"}}) {
      if (!doc.value) continue;
      EXPECT_EQ(*doc.value, code.value.value()) << f.where << ": " << f.path << ": the " << side << " bound: doc " << f.allowed
                                                << ", code: " << *it;
      EXPECT_EQ(doc.open, code.open) << f.where << ": " << f.path << ": the " << side << " bound's openness: doc "
                                     << f.allowed << ", code: " << *it;
    }
    ++checks;
  };
  const double inf = std::numeric_limits<double>::infinity();
  if (const auto lo = f.interval.lo.value) {
    const double step = f.integer ? 1.0 : 0.0;
    const double inside = f.interval.lo.open ? std::nextafter(*lo, inf) : *lo;
    const double outside = f.interval.lo.open ? *lo : (f.integer ? *lo - step : std::nextafter(*lo, -inf));
    expect_accepted(inside, "just inside the lower bound");
    if (!(f.zero_allowed && outside == 0.0)) expect_refused(outside, "just outside the lower bound");
  }
  if (const auto hi = f.interval.hi.value) {
    const double inside = f.interval.hi.open ? std::nextafter(*hi, -inf) : *hi;
    const double outside = f.interval.hi.open ? *hi : (f.integer ? *hi + 1.0 : std::nextafter(*hi, inf));
    expect_accepted(inside, "just inside the upper bound");
    expect_refused(outside, "just outside the upper bound");
  }
  if (f.zero_allowed) expect_accepted(0.0, "0, allowed besides the interval");
}

std::vector<std::string> scene_messages(const Json& document) {
  return messages_of([&] { eyeray::scene::parse_scene(document, source_dir / "examples"); });
}

TEST(SceneRanges, EveryDocumentedRangeIsTheParsers) {
  const fs::path docs = source_dir / "docs";
  std::vector<std::string> unranged;
  std::vector<Field> fields = documented_fields(docs / "scene-format.md", {}, unranged);
  for (const auto& f : documented_fields(docs / "face.md",
                                         {{"The height field", "face"}, {"The procedural head", "face.head"},
                                          {"A user's head mesh", "head_mesh"}},
                                         unranged))
    fields.push_back(f);
  const auto sensor_rows = read_doc_tables(docs / "sensor.md", {{"Keys", "sensor"}});
  for (const auto& f : documented_fields(docs / "sensor.md", {{"Keys", "sensor"}}, unranged)) fields.push_back(f);
  // sensor.auto_exposure's keys are ranged in its row's prose: "`target_dn` [1, 65535], ...;
  // `min_ms` and `max_ms` [0.001, 1e5], ...".
  for (const auto& row : sensor_rows) {
    if (row.keys.empty() || row.keys.front() != "auto_exposure") continue;
    const std::string cell = row.cell("allowed").value();
    const auto target = cell.find("`target_dn`"), times = cell.find("`max_ms`");
    ASSERT_NE(target, std::string::npos) << cell;
    ASSERT_NE(times, std::string::npos) << cell;
    const auto target_range = first_interval(cell.substr(target)), time_range = first_interval(cell.substr(times));
    ASSERT_TRUE(target_range && time_range) << cell;
    fields.push_back({"sensor.auto_exposure.target_dn", cell, *target_range, 0, false, false, "sensor.md (auto_exposure)"});
    fields.push_back({"sensor.auto_exposure.min_ms", cell, *time_range, 0, false, false, "sensor.md (auto_exposure)"});
    fields.push_back({"sensor.auto_exposure.max_ms", cell, *time_range, 0, false, false, "sensor.md (auto_exposure)"});
  }
  // Numeric rows whose range is a rule rather than an interval.
  const std::set<std::string> ruled = {};
  for (const auto& path : unranged) EXPECT_TRUE(ruled.contains(path)) << path << ": a numeric key without an interval in its allowed column";

  int checks = 0;
  std::set<std::string> sections;
  for (const auto& f : fields) {
    sections.insert(f.path.substr(0, f.path.find('.')));
    Json base = scene_for(f.path);
    // auto_exposure's min_ms must stay below its max_ms: the other one at its own extreme.
    if (f.path == "sensor.auto_exposure.min_ms") base["sensor"]["auto_exposure"] = {{"max_ms", 1e5}};
    if (f.path == "sensor.auto_exposure.max_ms") base["sensor"]["auto_exposure"] = {{"min_ms", 1e-3}};
    check_field(f, base, scene_messages, checks);
  }
  for (const std::string s : {"camera", "eye", "leds[0]", "truth", "render", "eyelids", "head", "motion", "face",
                              "head_mesh", "sensor"})
    EXPECT_TRUE(sections.contains(s)) << "no documented range of " << s << " found";
  EXPECT_GE(fields.size(), 140u) << "documented ranges read";
  EXPECT_GE(checks, 4 * 130) << "values tried";
}

TEST(SceneRanges, EveryDocumentedRangeOfTheSpecsIsTheParsers) {
  const fs::path docs = source_dir / "docs", examples = source_dir / "examples";
  std::vector<std::string> unranged;
  int checks = 0;
  const auto dataset_fields = documented_fields(docs / "datasets.md", {{"The spec", ""}}, unranged);
  const Json dataset = {{"schema", "eyeray.dataset/1"}, {"scene", "minimal.json"}, {"count", 1}};
  for (const auto& f : dataset_fields)
    check_field(f, dataset,
                [&](const Json& d) { return messages_of([&] { eyeray::pipeline::parse_dataset(d, examples); }); }, checks);
  const auto sequence_fields =
      documented_fields(docs / "sequences.md", {{"Sequences: numbered frames from key-framed scene fields", ""}}, unranged);
  const Json sequence = {{"schema", "eyeray.sequence/1"}, {"scene", "minimal.json"}};
  for (const auto& f : sequence_fields)
    check_field(f, sequence,
                [&](const Json& d) { return messages_of([&] { eyeray::pipeline::parse_sequence(d, examples); }); }, checks);
  EXPECT_TRUE(unranged.empty()) << unranged.front();
  EXPECT_EQ(dataset_fields.size(), 2u) << "count and seed";
  EXPECT_EQ(sequence_fields.size(), 1u) << "frames";
  EXPECT_EQ(checks, 4 * 3);
}

TEST(SceneRanges, DocIntervalsAreRead) {
  const auto a = first_interval("each in [\xE2\x88\x92" "1e5, 1e5]; more than (reach + 10 mm)");
  ASSERT_TRUE(a);
  EXPECT_EQ(*a->lo.value, -1e5);
  EXPECT_EQ(*a->hi.value, 1e5);
  EXPECT_FALSE(a->lo.open || a->hi.open);
  const auto b = first_interval("[10, 2 (R + gap))");
  ASSERT_TRUE(b);
  EXPECT_EQ(*b->lo.value, 10.0);
  EXPECT_FALSE(b->hi.value);
  EXPECT_TRUE(b->hi.open);
  const auto c = first_interval("0 (off), or (8, 2^31 \xE2\x88\x92 1]");
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->lo.open);
  EXPECT_EQ(*c->hi.value, 2147483647.0);
  EXPECT_FALSE(first_interval("a rotation: (RtR - I) < 1e-6"));
  const auto m = message_interval("camera.f_number = 0.2: must be 0 (ideal pinhole) or in [0.5, 64]");
  ASSERT_TRUE(m);
  EXPECT_EQ(*m->lo.value, 0.5);
  EXPECT_EQ(*m->hi.value, 64.0);
  EXPECT_TRUE(refuses_by_range("eye.iris_depth_mm = 0: must be in [0.5, 10.0]", "eye.iris_depth_mm", "0"));
  EXPECT_FALSE(refuses_by_range("eye.pupil_radius_mm = 6.0: must be less than eye.iris_radius_mm = 6.0",
                                "eye.pupil_radius_mm", "6.0"));
}

// ---- refusals no table states ------------------------------------------------------------

TEST(SceneRanges, DenormalFocalLengthIsRefused) {
  // It passed the old rule (0, 1e7] and made every ray infinite: Embree aborted on ray.valid().
  const auto m = scene_messages(Json::parse(R"({"camera": {"fx_px": 1e-307}})"));
  ASSERT_EQ(m.size(), 1u) << joined(m);
  EXPECT_EQ(m[0], "camera.fx_px = 1e-307: must be in [1.0, 10000000.0]");
  const auto fy = scene_messages(Json::parse(R"({"camera": {"fx_px": 800, "fy_px": 5e-324}})"));
  ASSERT_EQ(fy.size(), 1u) << joined(fy);
  EXPECT_EQ(fy[0], "camera.fy_px = 5e-324: must be in [1.0, 10000000.0]");
}

TEST(SceneRanges, DerivedFocalLengthsHaveTheRangeOfFxPx) {
  // f / pitch = 1e4 mm / 0.5 um = 2e7 px; f W / w = 0.1 mm x 640 / 1000 mm = 0.064 px.
  const auto high = scene_messages(Json::parse(R"({"camera": {"focal_length_mm": 1e4, "pixel_pitch_um": 0.5}})"));
  ASSERT_EQ(high.size(), 2u) << joined(high);
  EXPECT_EQ(high[0], "camera.fx_px = 20000000.0 (derived from focal_length_mm and pixel_pitch_um or sensor_size_mm): "
                     "must be in [1, 1e7] px");
  const auto low = scene_messages(Json::parse(R"({"camera": {"focal_length_mm": 0.1, "sensor_size_mm": [1000, 1000]}})"));
  ASSERT_EQ(low.size(), 2u) << joined(low);
  EXPECT_EQ(low[0].rfind("camera.fx_px = 0.064 (derived", 0), 0u) << low[0];
  EXPECT_EQ(low[1].rfind("camera.fy_px = 0.048 (derived", 0), 0u) << low[1];
  // Just inside: 1 px exactly (f = 1 mm, 640 x 480 pixels on 640 x 480 mm).
  EXPECT_TRUE(scene_messages(Json::parse(R"({"camera": {"focal_length_mm": 1, "sensor_size_mm": [640, 480]}})")).empty());
}

TEST(SceneRanges, SensorPixelPitchIsZeroOrPhysical) {
  const auto m = scene_messages(Json::parse(R"({"camera": {"f_number": 2}, "sensor": {"pixel_pitch_um": 0.05}})"));
  ASSERT_EQ(m.size(), 1u) << joined(m);
  EXPECT_EQ(m[0], "sensor.pixel_pitch_um = 0.05: must be 0 (the camera's) or in [0.1, 100]");
}

TEST(SceneRanges, HeadMeshPlacedBeyondTheWorldIsRefused) {
  // A triangle 1 unit from its eye centre at 1e6 mm per unit: 1e6 mm from the eye.
  const Json scene = {{"head_mesh", {{"file", eyeray::test_support::triangle_file().string()}, {"unit_mm", 1e6}}}};
  const auto description = eyeray::scene::parse_scene(scene);
  const auto m = messages_of([&] { eyeray::scene::build_scene(description); });
  ASSERT_EQ(m.size(), 1u) << joined(m);
  EXPECT_EQ(m[0].rfind("head_mesh.unit_mm = 1000000.0: vertex ", 0), 0u) << m[0];
  EXPECT_NE(m[0].find(" of the mesh, placed, lies at [1000000.0, 0.0, 0.0] mm, beyond [-100000, 100000] mm"),
            std::string::npos)
      << m[0];
  // At 1e5 mm per unit the farthest vertex lies at 1e5 mm: accepted.
  const Json near = {{"head_mesh", {{"file", eyeray::test_support::triangle_file().string()}, {"unit_mm", 1e5}}}};
  EXPECT_TRUE(messages_of([&] { eyeray::scene::build_scene(eyeray::scene::parse_scene(near)); }).empty());
}

TEST(SceneRanges, MotionBeyondTheWorldIsRefused) {
  // From x = 5e4 at 1e4 mm/s for 10 s the eye travels to 1.5e5 mm.
  const Json scene = Json::parse(R"({"eye": {"position_mm": [50000, 0, 0]}, "camera": {"position_mm": [50000, 0, 50]},
      "motion": {"exposure_ms": 10000, "head": {"velocity_mm_s": [10000, 0, 0]}}})");
  const auto description = eyeray::scene::parse_scene(scene);
  const auto m = messages_of([&] { eyeray::pipeline::validate_motion(description); });
  ASSERT_FALSE(m.empty());
  // The first of the 2049 times past 1e5 mm: 1025 of 2048 steps of the 10 s, x = 5e4 + 1e4 x 5.0048828125.
  EXPECT_NE(m[0].find("motion: at t = 5004.882812 ms: the eye's centre reaches [100048.8281, 0.0, 0.0] mm"),
            std::string::npos)
      << joined(m);
  EXPECT_NE(m[0].find("beyond [-100000, 100000] mm"), std::string::npos) << m[0];
}

TEST(SceneRanges, SpecNumbersStayFinite) {
  const fs::path examples = source_dir / "examples";
  auto dataset = [&](const Json& parameter) {
    const Json spec = {{"schema", "eyeray.dataset/1"}, {"scene", "minimal.json"}, {"count", 2},
                       {"parameters", {{"eye.pupil_radius_mm", parameter}}}};
    return messages_of([&] { eyeray::pipeline::parse_dataset(spec, examples); });
  };
  // high - low overflowed to infinity, and the samples with it.
  const auto wide = dataset(Json::parse(R"({"uniform": [-1.7e308, 1.7e308]})"));
  ASSERT_EQ(wide.size(), 1u) << joined(wide);
  EXPECT_EQ(wide[0], "parameters.eye.pupil_radius_mm.uniform = [-1.7e+308,1.7e+308]: low and high must each be in [-1e+15, 1e+15]");
  const auto sigma = dataset(Json::parse(R"({"normal": {"mean": 2, "sigma": 1e300}})"));
  ASSERT_EQ(sigma.size(), 1u) << joined(sigma);
  EXPECT_NE(sigma[0].find("mean and sigma must each be in [-1e+15, 1e+15]"), std::string::npos) << sigma[0];
  const auto weights = dataset(Json::parse(R"({"choice": {"values": [1, 2], "weights": [1e308, 1e308]}})"));
  ASSERT_EQ(weights.size(), 1u) << joined(weights);
  EXPECT_NE(weights[0].find(".weights = [1e+308,1e+308]: must each be in"), std::string::npos) << weights[0];
  // At the bound: accepted as spec numbers (the scene then refuses the values).
  EXPECT_EQ(dataset(Json::parse(R"({"uniform": [2, 1e15]})")).front().find("must each be in"), std::string::npos);

  const Json sequence = {{"schema", "eyeray.sequence/1"}, {"scene", "minimal.json"}, {"frames", 3},
                         {"tracks", {{"eye.pupil_radius_mm", Json::parse("[[0, 2], [2, 1e300]]")}}}};
  const auto track = messages_of([&] { eyeray::pipeline::parse_sequence(sequence, examples); });
  ASSERT_EQ(track.size(), 1u) << joined(track);
  EXPECT_EQ(track[0], "tracks.eye.pupil_radius_mm[1] = [2,1e+300]: must be [frame, value], value a number or an array of "
                      "numbers, each in [-1e+15, 1e+15]");
}

}  // namespace

// ---- the extremes render -----------------------------------------------------------------

namespace extremes {

/// Renders a scene (1 spp, every file of `eyeray render`) and returns its radiance, checked
/// finite.
std::vector<float> render_job(const Json& scene_json) {
  const eyeray::test_support::TempDir dir;
  const auto description = eyeray::scene::parse_scene(scene_json, source_dir / "examples");
  const auto built = eyeray::scene::build_scene(description);
  eyeray::pipeline::RenderJobOptions options;
  options.output_directory = dir.path();
  eyeray::pipeline::run_render_job(description, built, options);
  const auto exr = eyeray::io::read_exr(dir / "radiance.exr");
  EXPECT_EQ(exr.planes.size(), 1u);
  std::vector<float> y = exr.planes.front().second;
  for (const float v : y) EXPECT_TRUE(std::isfinite(v));
  return y;
}

}  // namespace extremes

TEST(SceneRanges, TheSmallestFocalLengthRenders) {
  // fx = fy = 1 px: a pixel spans up to 45 deg; with the principal point at its extremes the
  // rays run nearly parallel to the image plane. Before the range the rays of fx = 1e-307
  // were infinite, and Embree aborted the process.
  for (const char* camera : {R"({"fx_px": 1})", R"({"fx_px": 1, "cx_px": 1e6, "cy_px": -1e6})",
                             R"({"fx_px": 1, "distortion": [1000, 1000, 1000, 1000, 1000]})",
                             R"({"fx_px": 1, "distortion": [1000, -1000, -1000, 1000, 1000]})"}) {
    Json scene = Json::parse(R"({"eyelids": {}, "face": {}, "leds": [{}],
        "render": {"samples_per_pixel": 1, "coverage_samples_per_axis": 1}})");
    scene["camera"] = Json::parse(camera);
    scene["camera"]["resolution_px"] = {16, 12};
    std::vector<std::string> refused;
    try {
      const auto image = extremes::render_job(scene);
      EXPECT_EQ(image.size(), 16u * 12u) << camera;
    } catch (const ValidationError& e) {
      refused = e.messages();  // a lens that folds inside the image: refused, not rendered
    }
    if (!refused.empty()) {
      EXPECT_NE(refused.front().find("the radial distortion folds back"), std::string::npos) << camera << joined(refused);
    }
  }
}

TEST(SceneRanges, TheExtremePositionsAndSizesRender) {
  // The eye with its lids and face near one corner of the world, the camera at the opposite
  // corner 346 m away with the longest focal length, the smallest and brightest LED beside the
  // camera, the shortest focus, the widest aperture.
  const Json scene = Json::parse(R"({
    "eye": {"position_mm": [-99950, -99950, -99950], "gaze": {"target_mm": [100000, 100000, 100000]}},
    "camera": {"position_mm": [100000, 100000, 100000], "resolution_px": [16, 12], "focal_length_mm": 10000,
               "pixel_pitch_um": 1000, "f_number": 0.5, "focus_distance_mm": 0.001},
    "leds": [{"position_mm": [100000, 99990, 100000], "radius_mm": 0.01, "radiant_intensity_mw_sr": 1e6}],
    "eyelids": {"gap_mm": 0.05}, "face": {},
    "render": {"samples_per_pixel": 1, "coverage_samples_per_axis": 1}})");
  EXPECT_EQ(extremes::render_job(scene).size(), 16u * 12u);
  Json far_focus = scene;
  far_focus["camera"]["focus_distance_mm"] = 1e7;
  EXPECT_EQ(extremes::render_job(far_focus).size(), 16u * 12u);
  // The thinnest lids (the face's skin needs thicker ones to meet).
  Json thin = scene;
  thin.erase("face");
  thin["eyelids"]["thickness_mm"] = 0.2;
  EXPECT_EQ(extremes::render_job(thin).size(), 16u * 12u);
}
