// The docs against the code: every JSON example in docs/ and the README is run, excerpts are held to the files they come from, the glint example's numbers are recomputed, and the truth's key tables (ground-truth.md, motion.md's motion) are compared with the keys a truth file really has.
//
// The convention for JSON in the Markdown files (docs/*.md, README.md):
//  - A ```json block is a complete example, and it is run: a scene (loaded from a file and
//    built, and its motion checked, as `eyeray validate` does), or a spec with "schema"
//    "eyeray.dataset/1" or "eyeray.sequence/1" (through parse_dataset / parse_sequence, its
//    relative "scene" taken from examples/datasets/ or examples/sequences/, where such specs
//    live). When the next paragraph begins "This is `examples/NAME.json`", the block must also
//    equal that file.
//  - A block whose previous non-blank line is `<!-- excerpt -->` is part of something larger
//    and is not run, but it must be valid JSON. `<!-- excerpt: examples/NAME.json -->` also
//    holds each value it gives to that file's; `<!-- excerpt: truth of examples/NAME.json -->`
//    to that scene's truth (`eyeray truth`). There, objects are compared key by key and arrays
//    element by element; a key "..." or an array element "..." stands for what was left out,
//    and numbers agree to 1e-12 relative.
//  - An inline code span `{...}` that is a JSON object with a key of a scene's top level (or
//    "schema") is a scene or a spec, and is run like a block. Preceded by `<!-- refused -->` it
//    must be refused instead. Any other inline `{...}` is not run: a notation such as
//    `{"uniform": [low, high]}`, or a value such as the truth's `units`.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "eyeray/core/errors.hpp"
#include "eyeray/pipeline/dataset.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/pipeline/sequence.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using eyeray::scene::Json;
using eyeray::test_support::read_text;
using eyeray::test_support::TempDir;

const fs::path source_dir = EYERAY_SOURCE_DIR;

struct Snippet {
  std::string file;
  int line = 0;
  bool block = false;
  std::string text;
  std::string marker;     ///< "" or the HTML comment's text, e.g. "excerpt: examples/x.json"
  std::string this_is;    ///< a block's "This is `examples/...`" file, if the next paragraph says so
};

std::string where(const Snippet& s) { return s.file + ":" + std::to_string(s.line); }

std::vector<fs::path> markdown_files() {
  std::vector<fs::path> files{source_dir / "README.md"};
  for (const auto& entry : fs::directory_iterator(source_dir / "docs"))
    if (entry.path().extension() == ".md") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

/// The ```json blocks and the inline `{...}` spans of a Markdown file, with their markers.
std::vector<Snippet> snippets_of(const fs::path& path) {
  const std::string name = fs::relative(path, source_dir).string();
  const auto lines = lines_of(read_text(path));
  std::vector<Snippet> out;
  const std::regex marker_line(R"(^\s*<!--\s*(.*?)\s*-->\s*$)");
  const std::regex inline_span(R"((<!--\s*(.*?)\s*-->\s*)?`(\{[^`]*\})`)");
  const std::regex this_is(R"(^This is `(examples/[^`]+\.json)`)");
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("```", 0) == 0) {
      const std::string lang = lines[i].substr(3);
      std::size_t end = i + 1;
      std::string body;
      while (end < lines.size() && lines[end].rfind("```", 0) != 0) body += lines[end++] + "\n";
      if (lang == "json") {
        Snippet s{name, static_cast<int>(i + 1), true, body, "", ""};
        for (std::size_t k = i; k-- > 0;) {
          if (lines[k].find_first_not_of(" \t") == std::string::npos) continue;
          std::smatch m;
          if (std::regex_match(lines[k], m, marker_line)) s.marker = m[1];
          break;
        }
        for (std::size_t k = end + 1; k < lines.size(); ++k) {
          if (lines[k].find_first_not_of(" \t") == std::string::npos) continue;
          std::smatch m;
          if (std::regex_search(lines[k], m, this_is)) s.this_is = m[1];
          break;
        }
        out.push_back(s);
      }
      i = end;
      continue;
    }
    for (auto it = std::sregex_iterator(lines[i].begin(), lines[i].end(), inline_span); it != std::sregex_iterator(); ++it) {
      // A table cell escapes its pipes.
      const std::string text = std::regex_replace((*it)[3].str(), std::regex(R"(\\\|)"), "|");
      out.push_back({name, static_cast<int>(i + 1), false, text, (*it)[2].str(), ""});
    }
  }
  return out;
}

/// The keys allowed at a scene's top level, as the parser names them.
std::set<std::string> scene_sections() {
  try {
    eyeray::scene::parse_scene(Json::parse(R"({"no_such_section": 0})"));
  } catch (const eyeray::core::ValidationError& e) {
    for (const auto& message : e.messages()) {
      std::smatch m;
      if (std::regex_search(message, m, std::regex(R"(unknown key \(allowed here: ([^)]*)\))"))) {
        std::set<std::string> keys;
        const std::string list = m[1];
        const std::regex word("[A-Za-z_0-9]+");
        for (auto it = std::sregex_iterator(list.begin(), list.end(), word); it != std::sregex_iterator(); ++it) keys.insert(it->str());
        return keys;
      }
    }
  }
  ADD_FAILURE() << "no unknown-key message for a scene's top level";
  return {};
}

enum class Kind { scene, dataset, sequence, other };

Kind kind_of(const Json& j, const std::set<std::string>& sections) {
  if (!j.is_object()) return Kind::other;
  if (j.contains("schema") && j["schema"] == eyeray::pipeline::dataset_schema) return Kind::dataset;
  if (j.contains("schema") && j["schema"] == eyeray::pipeline::sequence_schema) return Kind::sequence;
  for (const auto& item : j.items())
    if (sections.count(item.key())) return Kind::scene;
  return Kind::other;
}

/// Runs a snippet as `eyeray validate` (or the spec's loader) would; "" when it passes, else
/// the problems.
std::string run(const std::string& text, Kind kind) {
  try {
    if (kind == Kind::dataset) {
      eyeray::pipeline::parse_dataset(Json::parse(text), source_dir / "examples" / "datasets");
    } else if (kind == Kind::sequence) {
      eyeray::pipeline::parse_sequence(Json::parse(text), source_dir / "examples" / "sequences");
    } else {
      TempDir dir;
      eyeray::test_support::write_text(dir / "snippet.json", text);
      const auto description = eyeray::scene::load_scene_file(dir / "snippet.json");
      eyeray::scene::build_scene(description);
      eyeray::pipeline::validate_motion(description);
    }
    return "";
  } catch (const eyeray::core::ValidationError& e) {
    std::string all;
    for (const auto& m : e.messages()) all += m + "; ";
    return all.empty() ? "refused" : all;
  } catch (const std::exception& e) {
    return e.what();
  }
}

/// Where `part` (an excerpt) disagrees with `whole`.
void compare_excerpt(const Json& part, const Json& whole, const std::string& path, std::vector<std::string>& problems) {
  if (part.is_object()) {
    if (!whole.is_object()) {
      problems.push_back(path + ": an object in the excerpt, " + whole.dump() + " in the file");
      return;
    }
    for (const auto& item : part.items()) {
      if (item.key() == "...") continue;
      if (!whole.contains(item.key())) {
        problems.push_back(path + "." + item.key() + ": not in the file");
        continue;
      }
      compare_excerpt(item.value(), whole[item.key()], path + "." + item.key(), problems);
    }
  } else if (part.is_array()) {
    if (!whole.is_array()) {
      problems.push_back(path + ": an array in the excerpt, " + whole.dump() + " in the file");
      return;
    }
    for (std::size_t i = 0; i < part.size(); ++i) {
      if (part[i] == "...") continue;
      if (i >= whole.size()) {
        problems.push_back(path + "[" + std::to_string(i) + "]: not in the file");
        continue;
      }
      compare_excerpt(part[i], whole[i], path + "[" + std::to_string(i) + "]", problems);
    }
  } else if (part.is_number() && whole.is_number()) {
    const double a = part.get<double>(), b = whole.get<double>();
    if (!(std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b))))
      problems.push_back(path + ": " + part.dump() + " in the excerpt, " + whole.dump() + " in the file");
  } else if (part != whole) {
    problems.push_back(path + ": " + part.dump() + " in the excerpt, " + whole.dump() + " in the file");
  }
}

/// The truth file of a scene file, as `eyeray truth` writes it.
Json truth_of_file(const fs::path& scene_file, const std::vector<std::string>& overrides = {}) {
  const auto description = eyeray::scene::load_scene_file(scene_file, overrides);
  const auto scene = eyeray::scene::build_scene(description);
  eyeray::pipeline::validate_motion(description);
  return eyeray::pipeline::truth_document(description, scene);
}

TEST(Docs, EveryJsonExampleRuns) {
  const auto sections = scene_sections();
  ASSERT_TRUE(sections.count("camera") && sections.count("eye") && sections.count("leds")) << sections.size();
  int blocks = 0, runs = 0, refused = 0, excerpts = 0;
  for (const auto& file : markdown_files()) {
    for (const auto& s : snippets_of(file)) {
      Json j;
      try {
        j = Json::parse(s.text);
      } catch (const std::exception& e) {
        if (s.block) ADD_FAILURE() << where(s) << ": a ```json block that is not JSON: " << e.what();
        continue;  // inline: a notation, not an example
      }
      blocks += s.block;
      const bool excerpt = s.marker.rfind("excerpt", 0) == 0;
      if (s.block && !s.marker.empty() && !excerpt) ADD_FAILURE() << where(s) << ": unknown marker <!-- " << s.marker << " -->";
      if (excerpt) {
        ++excerpts;
        std::smatch m;
        const std::string source = s.marker.size() > 7 ? s.marker.substr(s.marker.find(':') + 1) : "";
        std::vector<std::string> problems;
        if (std::regex_match(source, m, std::regex(R"(\s*truth of (examples/\S+\.json)\s*)"))) {
          compare_excerpt(j, truth_of_file(source_dir / m[1].str()), "", problems);
        } else if (std::regex_match(source, m, std::regex(R"(\s*(examples/\S+\.json)\s*)"))) {
          compare_excerpt(j, eyeray::scene::read_json_file(source_dir / m[1].str()), "", problems);
        } else if (!source.empty() || s.marker != "excerpt") {
          problems.push_back("unknown excerpt source <!-- " + s.marker + " -->");
        }
        for (const auto& p : problems) ADD_FAILURE() << where(s) << ": " << p;
        continue;
      }
      const Kind kind = kind_of(j, sections);
      if (kind == Kind::other) {
        if (s.block) ADD_FAILURE() << where(s) << ": a ```json block that is neither a scene nor a spec; mark it <!-- excerpt -->";
        continue;
      }
      const std::string problems = run(s.text, kind);
      if (s.marker == "refused") {
        ++refused;
        EXPECT_NE(problems, "") << where(s) << ": marked refused, but runs: " << s.text;
      } else {
        ++runs;
        EXPECT_EQ(problems, "") << where(s) << ": " << s.text;
        if (!s.marker.empty()) ADD_FAILURE() << where(s) << ": unknown marker <!-- " << s.marker << " -->";
      }
      if (!s.this_is.empty()) {
        EXPECT_EQ(j, eyeray::scene::read_json_file(source_dir / s.this_is)) << where(s) << " is said to be " << s.this_is;
      }
    }
  }
  // The docs as they stand (a count that falls means the extraction lost something).
  EXPECT_GE(blocks, 6);
  EXPECT_GE(runs, 6);
  EXPECT_GE(refused, 1);
  EXPECT_GE(excerpts, 2);
}

TEST(Docs, TheGlintEllipseExampleGivesItsNumbers) {
  // ground-truth.md's example of a glint's image_ellipse: the scene, the numbers it states,
  // and the convex mirror (focal length r / 2) they are checked against.
  const std::string text = read_text(source_dir / "docs" / "ground-truth.md");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(Example: a coaxial LED,\s+`(\{[^`]*\})`([\s\S]*?)\n\n)")));
  const std::string scene_json = m[1], claim = std::regex_replace(m[2].str(), std::regex(R"(\s+)"), " ");
  TempDir dir;
  eyeray::test_support::write_text(dir / "glint.json", scene_json);
  const Json truth = truth_of_file(dir / "glint.json");
  ASSERT_EQ(truth["glints"].size(), 1u);
  const Json& glint = truth["glints"][0];
  ASSERT_TRUE(glint["image_ellipse"].is_object()) << glint.dump();
  EXPECT_TRUE(glint["visible"].get<bool>());

  // A printed number agrees with `value` to its last digit.
  auto agrees = [](const std::string& printed, double value) {
    const auto dot = printed.find('.');
    const int decimals = dot == std::string::npos ? 0 : static_cast<int>(printed.size() - dot - 1);
    return std::abs(std::stod(printed) - value) <= 0.5 * std::pow(10.0, -decimals) * (1 + 1e-9);
  };
  std::smatch c;
  ASSERT_TRUE(std::regex_search(claim, c, std::regex(R"(semi-axes ([0-9.]+) px at \(([0-9.]+), ([0-9.]+)\))"))) << claim;
  const Json& e = glint["image_ellipse"];
  EXPECT_TRUE(agrees(c[1], e["semi_axes_px"][0].get<double>())) << c[1] << " vs " << e.dump();
  EXPECT_TRUE(agrees(c[1], e["semi_axes_px"][1].get<double>())) << c[1] << " vs " << e.dump();
  EXPECT_TRUE(agrees(c[2], e["centre_px"][0].get<double>())) << c[2] << " vs " << e.dump();
  EXPECT_TRUE(agrees(c[3], e["centre_px"][1].get<double>())) << c[3] << " vs " << e.dump();

  // The convex mirror, on the common axis of camera, LED and eye: object distance u from the
  // apex, image v = f u / (u + f) behind it, magnification v / u; seen from the camera at
  // its distance d + v from the image, the LED's radius r spans fx (v / u) r / (d + v) px.
  auto vec = [](const Json& a) { return eyeray::core::Vec3(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()); };
  const auto apex = vec(truth["points"]["corneal_apex"]["p_world_mm"]);
  const auto camera = vec(truth["camera"]["position_mm"]), led = vec(truth["leds"][0]["position_mm"]);
  const auto axis = vec(truth["axes"]["optical"]["direction_world"]);
  ASSERT_LT((camera - apex).cross(axis).norm(), 1e-12);  // coaxial
  ASSERT_LT((led - apex).cross(axis).norm(), 1e-12);
  const double f = truth["eye"]["cornea_radius_mm"].get<double>() / 2.0;
  const double u = (led - apex).norm(), d = (camera - apex).norm();
  const double v = f * u / (u + f);
  const double image_radius = v / u * truth["leds"][0]["radius_mm"].get<double>();
  const double semi_axis = truth["camera"]["fx_px"].get<double>() * image_radius / (d + v);
  EXPECT_NEAR(e["semi_axes_px"][0].get<double>(), semi_axis, 1e-6 * semi_axis);
  EXPECT_NEAR(e["semi_axes_px"][1].get<double>(), semi_axis, 1e-6 * semi_axis);
  std::smatch n;
  ASSERT_TRUE(std::regex_search(claim, n, std::regex(
      R"(focal length ([0-9.]+) mm \(image of radius ([0-9.]+) mm, ([0-9.]+) mm from the camera: ([0-9.]+) mm behind the apex for\s+the LED ([0-9.]+) mm in front of it\))")))
      << claim;
  EXPECT_TRUE(agrees(n[1], f)) << n[1];
  EXPECT_TRUE(agrees(n[2], image_radius)) << n[2];
  EXPECT_TRUE(agrees(n[3], d + v)) << n[3];
  EXPECT_TRUE(agrees(n[4], v)) << n[4];
  EXPECT_TRUE(agrees(n[5], u)) << n[5];
}

// ground-truth.md's tables of keys against a truth file's keys.

/// The sections of a Markdown text: heading line -> the text up to the next heading.
std::map<std::string, std::string> sections_of(const std::string& text) {
  std::map<std::string, std::string> out;
  std::string heading;
  bool fenced = false;
  for (const auto& line : lines_of(text)) {
    if (line.rfind("```", 0) == 0) fenced = !fenced;
    if (!fenced && line.rfind("#", 0) == 0) {
      heading = line;
      out[heading];
      continue;
    }
    if (!heading.empty()) out[heading] += line + "\n";
  }
  return out;
}

std::vector<std::string> code_spans(const std::string& text) {
  std::vector<std::string> out;
  const std::regex span("`([^`]+)`");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), span); it != std::sregex_iterator(); ++it) out.push_back((*it)[1]);
  return out;
}

/// The key names in the first column of a section's first table.
std::set<std::string> table_keys(const std::string& section) {
  std::set<std::string> keys;
  bool in_table = false;
  for (const auto& line : lines_of(section)) {
    if (line.rfind("|", 0) != 0) {
      if (in_table) break;
      continue;
    }
    in_table = true;
    const auto end = line.find(" |", 1);
    for (const auto& k : code_spans(line.substr(1, end == std::string::npos ? std::string::npos : end - 1))) keys.insert(k);
  }
  return keys;
}

/// An object's keys as a table names them: a key the table names with a dot ("fit.method")
/// stands for its object's keys, the rest for themselves.
std::set<std::string> written_keys(const Json& object, const std::set<std::string>& documented, const std::string& prefix = "") {
  std::set<std::string> keys;
  for (const auto& item : object.items()) {
    const std::string key = prefix + item.key();
    const bool dotted = std::any_of(documented.begin(), documented.end(), [&](const std::string& d) { return d.rfind(key + ".", 0) == 0; });
    if (dotted && item.value().is_object()) {
      const auto inner = written_keys(item.value(), documented, key + ".");
      keys.insert(inner.begin(), inner.end());
    } else {
      keys.insert(key);
    }
  }
  return keys;
}

std::string show(const std::set<std::string>& s) {
  std::string out;
  for (const auto& k : s) out += (out.empty() ? "" : ", ") + k;
  return "{" + out + "}";
}

/// The keys only in one of the two sets, as a readable message ("" when none).
std::string difference(const std::set<std::string>& documented, const std::set<std::string>& written) {
  std::set<std::string> undocumented, unwritten;
  std::set_difference(written.begin(), written.end(), documented.begin(), documented.end(), std::inserter(undocumented, undocumented.end()));
  std::set_difference(documented.begin(), documented.end(), written.begin(), written.end(), std::inserter(unwritten, unwritten.end()));
  std::string out;
  if (!undocumented.empty()) out += "written but not documented: " + show(undocumented) + " ";
  if (!unwritten.empty()) out += "documented but not written: " + show(unwritten);
  return out;
}

TEST(Docs, TheTruthSchemaDocumentsEveryKeyWritten) {
  // Two eyes in a turned head, lids, two LEDs, and motion: every section of the file present.
  TempDir dir;
  eyeray::test_support::write_text(dir / "scene.json", R"({
      "camera": {"position_mm": [0, -60, 600], "look_at_mm": [0, 0, 0], "resolution_px": [640, 480], "fx_px": 4000},
      "head": {"rotation_deg": [0, 8, 0], "eyes": "both"}, "eyelids": {"closedness": 0.1},
      "leds": [{"position_mm": [-30, -80, 600]}, {"position_mm": [30, -80, 600]}],
      "motion": {"exposure_ms": 2, "eye": {"horizontal_deg_s": 20}}})");
  const Json t = truth_of_file(dir / "scene.json");
  ASSERT_TRUE(t["second_eye"].is_object() && t["eyelids"].is_object() && t.contains("motion"));
  const auto doc = sections_of(read_text(source_dir / "docs" / "ground-truth.md"));
  auto section = [&](const std::string& heading) {
    const auto it = doc.find(heading);
    EXPECT_NE(it, doc.end()) << "no section " << heading << " in ground-truth.md";
    return it == doc.end() ? std::string() : it->second;
  };
  // A section's running text, its line breaks as spaces.
  auto prose = [&](const std::string& heading) { return std::regex_replace(section(heading), std::regex(R"(\s+)"), " "); };
  // Each table, against the objects it describes (every instance of them in the file).
  auto check = [&](const std::string& heading, const std::vector<const Json*>& objects, const std::set<std::string>& except = {}) {
    const auto documented = table_keys(section(heading));
    EXPECT_FALSE(documented.empty()) << heading;
    std::set<std::string> written;
    for (const Json* o : objects) {
      if (o->is_null()) continue;  // e.g. an ellipse not fitted
      ASSERT_TRUE(o->is_object()) << heading << ": " << o->dump().substr(0, 200);
      const auto k = written_keys(*o, documented);
      written.insert(k.begin(), k.end());
    }
    for (const auto& k : except) written.erase(k);
    EXPECT_EQ(difference(documented, written), "") << heading;
  };
  const Json& second = t["second_eye"];
  check("## Top level", {&t});
  check("## `camera`", {&t["camera"]});
  check("## `eye`", {&t["eye"], &second["eye"]});
  check("## `leds[i]`", {&t["leds"][0], &t["leds"][1]});
  std::vector<const Json*> points;
  for (const Json* eye : {&t, &second})
    for (const auto& item : (*eye)["points"].items()) points.push_back(&item.value());
  points.push_back(&t["eyelids"]["nasal_canthus"]);
  points.push_back(&t["eyelids"]["temporal_canthus"]);
  check("## `points`", points);
  check("## `axes`", {&t["axes"], &second["axes"]});
  std::vector<const Json*> contours, contour_points, ellipses;
  for (const Json* eye : {&t, &second})
    for (const char* c : {"pupil", "iris", "limbus"}) {
      contours.push_back(&(*eye)[c]);
      contour_points.push_back(&(*eye)[c]["contour"][0]);
      ellipses.push_back(&(*eye)[c]["ellipse"]);
    }
  contour_points.push_back(&t["pupil"]["centre_refracted"]);
  check("## Contours: `pupil`, `iris`, `limbus`", contours);
  check("### Contour point object", contour_points);
  check("### Ellipse object", ellipses);
  check("## `eyelids`", {&t["eyelids"], &second["eyelids"]});
  check("## `glints[i]`", {&t["glints"][0], &t["glints"][1], &second["glints"][0]});
  check("## `spurious_reflections[i]`", {&t["spurious_reflections"][0]});

  // The values the top-level table gives: `units` as written, `generator`'s keys.
  int values = 0;
  for (const auto& line : lines_of(section("## Top level"))) {
    std::smatch v;
    if (!std::regex_search(line, v, std::regex(R"(^\| `(units|generator)` \| object \| `(\{[^`]*\})`)"))) continue;
    const Json documented = Json::parse(v[2].str());
    ++values;
    if (v[1] == "units") EXPECT_EQ(documented, t["units"]);
    else EXPECT_EQ(difference(written_keys(documented, {}), written_keys(t["generator"], {})), "") << "generator";
  }
  EXPECT_EQ(values, 2);
  // The sections named in running text.
  const auto point_names = code_spans(section("## `points`").substr(0, section("## `points`").find("\n\n")));
  EXPECT_EQ(difference({point_names.begin(), point_names.end()}, written_keys(t["points"], {})), "") << "points";
  std::smatch m;
  const std::string second_text = prose("## `second_eye`");
  ASSERT_TRUE(std::regex_search(second_text, m, std::regex(R"(holds the second eye's ([\s\S]*?), with the same)")));
  const auto second_names = code_spans(m[1]);
  EXPECT_EQ(difference({second_names.begin(), second_names.end()}, written_keys(second, {})), "") << "second_eye";
  // A glint's image_ellipse: the ellipse object "(no `conic` and no `fit`)".
  const std::string glint_text = prose("### Glint `image_ellipse`");
  ASSERT_TRUE(std::regex_search(glint_text, m, std::regex(R"(An ellipse object with ([\s\S]*?) \(same)")));
  const auto glint_names = code_spans(m[1]);
  EXPECT_EQ(difference({glint_names.begin(), glint_names.end()}, written_keys(t["glints"][0]["image_ellipse"], {})), "") << "image_ellipse";
  // A margin point: "objects `{s, valid, p_img_px, p_world_mm}`".
  const std::string eyelids_text = prose("## `eyelids`");
  ASSERT_TRUE(std::regex_search(eyelids_text, m, std::regex(R"(objects `\{([^}]*)\}`)")));
  std::set<std::string> margin_names;
  const std::string margin_list = m[1];
  const std::regex word("[a-z_]+");
  for (auto it = std::sregex_iterator(margin_list.begin(), margin_list.end(), word); it != std::sregex_iterator(); ++it) margin_names.insert(it->str());
  EXPECT_EQ(difference(margin_names, written_keys(t["eyelids"]["upper_margin"][0], {})), "") << "margin point";

  // motion.md's table of truth.json's motion: a row whose first key is eyes[k].NAME names
  // keys of each eye's entry.
  const auto motion_doc = sections_of(read_text(source_dir / "docs" / "motion.md"));
  ASSERT_TRUE(motion_doc.count("## Ground truth"));
  std::set<std::string> motion_keys, eye_keys;
  bool in_table = false;
  for (const auto& line : lines_of(motion_doc.at("## Ground truth"))) {
    if (line.rfind("|", 0) != 0) {
      if (in_table) break;
      continue;
    }
    in_table = true;
    const auto names = code_spans(line.substr(1, line.find(" |", 1) - 1));
    const bool of_eye = !names.empty() && names.front().rfind("eyes[k].", 0) == 0;
    for (const auto& n : names) (of_eye ? eye_keys : motion_keys).insert(n.rfind("eyes[k].", 0) == 0 ? n.substr(8) : n);
  }
  motion_keys.insert("eyes");
  EXPECT_EQ(difference(motion_keys, written_keys(t["motion"], {})), "") << "motion";
  ASSERT_EQ(t["motion"]["eyes"].size(), 2u);
  for (const auto& eye : t["motion"]["eyes"]) EXPECT_EQ(difference(eye_keys, written_keys(eye, {})), "") << "motion.eyes[k]";
}

}  // namespace
