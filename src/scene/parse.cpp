// Scene file parsing and validation (docs/scene-format.md): the sections in order, each read by
// its parser in src/scene/sections/ (every key with its type and range, every fallback the
// description struct's default), the rules between sections (cross_checks.cpp), then every
// problem reported at once; and the file's reading and its --set overrides.
#include <cmath>
#include <fstream>
#include <set>
#include <vector>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/input_file.hpp"
#include "eyeray/scene/scene.hpp"
#include "sections/sections.hpp"

namespace eyeray::scene {

SceneDescription parse_scene(const Json& document, const std::filesystem::path& base_directory) {
  using namespace sections;
  Problems problems;
  SceneDescription scene;
  ObjectReader root(&document, "", problems);
  if (const auto schema = root.optional_string("schema"); schema && *schema != scene_schema) {
    problems.add("schema = \"" + *schema + "\": must be \"" + scene_schema + "\"");
  }
  scene.eye = parse_eye(root.object("eye"), scene.eye_preset);
  if (root.has("head")) {
    parse_head(root.object("head"), scene);
    check_head_places_eye(document, problems);
  }
  parse_camera(root.object("camera"), scene.eye.position_mm, scene);
  // The sensor before the LEDs: its wavelength is theirs by default (one wavelength).
  if (root.has("sensor")) {
    scene.sensor = parse_sensor(root.object("sensor"));
    check_sensor_against_camera(*scene.sensor, scene.camera, problems);
  }
  const auto leds = root.array("leds");
  for (std::size_t i = 0; i < leds.size(); ++i) {
    scene.leds.push_back(parse_led(ObjectReader(leds[i], "leds[" + std::to_string(i) + "]", problems),
                                   scene.camera, scene.eye.position_mm,
                                   scene.sensor ? scene.sensor->wavelength_nm : model::LedParameters{}.wavelength_nm));
  }
  const double wavelength_nm = check_render_wavelength(scene, problems);
  scene.truth = parse_truth(root.object("truth"));
  parse_render(root.object("render"), base_directory, wavelength_nm, scene);
  if (root.has("motion")) {
    scene.motion = parse_motion(root.object("motion"), scene.sensor);
    check_motion_against_sensor(scene.sensor, problems);
  }
  if (root.has("eyelids")) scene.eyelids = parse_eyelids(root.object("eyelids"), scene.eye, scene);
  if (root.has("face")) {
    scene.face = parse_face(root.object("face"), scene.head_shape);
    check_face_against_head_and_lids(scene, problems);
  }
  if (root.has("head_mesh")) {
    scene.head_mesh = parse_head_mesh(root.object("head_mesh"), base_directory);
    check_head_mesh_against_face(root.has("face"), problems);
  }
  root.finish();

  if (problems.empty()) check_scene(scene, problems);
  // With two eyes each eye's skin ends at the midline, half way between the eyes.
  if (scene.second_eye && scene.face) scene.face->midline_mm = std::abs(scene.head->eye_offset_mm.x());
  problems.throw_if_any();
  return scene;
}

Json read_json_file(const std::filesystem::path& path) {
  // Only a regular file of bounded size (a FIFO would block, a device never end); a scene
  // with 100 000 LEDs takes about 5 MB.
  constexpr std::uint64_t max_json_bytes = std::uint64_t{256} << 20;
  std::vector<std::uint8_t> bytes;
  {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw core::ValidationError({path.string() + ": cannot open the file"});
    try {
      bytes = io::read_regular_file(path, max_json_bytes);
    } catch (const std::runtime_error& e) {
      throw core::ValidationError({printable(e.what())});
    }
  }
  Json document;
  // Refuse repeated keys (JSON leaves them undefined; nlohmann keeps the last silently) and
  // absurd nesting (no scene needs more than a few levels).
  std::vector<std::set<std::string>> keys_by_level;
  std::string duplicate;
  constexpr int max_depth = 32;
  const Json::parser_callback_t check = [&](int depth, Json::parse_event_t event, Json& parsed) {
    if (depth > max_depth)
      throw core::ValidationError({path.string() + ": nested more than " +
                                   std::to_string(max_depth) + " levels deep"});
    if (event == Json::parse_event_t::object_start) keys_by_level.emplace_back();
    if (event == Json::parse_event_t::object_end && !keys_by_level.empty()) keys_by_level.pop_back();
    if (event == Json::parse_event_t::key && !keys_by_level.empty()) {
      const auto key = parsed.get<std::string>();
      if (!keys_by_level.back().insert(key).second)
        throw core::ValidationError({path.string() + ": the key " + show(Json(key)) + " appears twice in one object"});
    }
    return true;
  };
  try {
    document = Json::parse(bytes.begin(), bytes.end(), check);
  } catch (const Json::exception& e) {
    // parse_error, and out_of_range for numbers beyond double's range (1e400). The parser's
    // "last read: '...'" quotes the file, which may be anything (a key, someone's secret
    // named as a scene): the position says where, without the content.
    std::string what = e.what();
    // Everything after the quote goes: the token may itself hold "'; expected ...".
    if (const auto quote = what.find("; last read: "); quote != std::string::npos) what.erase(quote);
    throw core::ValidationError({path.string() + ": not valid JSON: " + printable(what)});
  }
  return document;
}

void set_json_path(Json& document, const std::string& dotted_path, const Json& value, const std::string& origin) {
  if (!document.is_object()) throw core::ValidationError({origin + ": the scene is not a JSON object"});
  Json* node = &document;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted_path.find('.', start);
    const std::string key = dotted_path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (key.empty()) throw core::ValidationError({origin + ": \"" + dotted_path + "\" has an empty key"});
    Json* next = nullptr;
    if (node->is_array()) {
      // An element of an array by its index.
      if (key.find_first_not_of("0123456789") != std::string::npos || key.size() > 9)
        throw core::ValidationError({origin + ": \"" + key + "\" must be an index into the array at \"" +
                                     dotted_path.substr(0, start > 0 ? start - 1 : 0) + "\""});
      const std::size_t index = std::stoul(key);
      if (index >= node->size())
        throw core::ValidationError({origin + ": index " + key + " is beyond the array's " +
                                     std::to_string(node->size()) + " elements"});
      next = &(*node)[index];
    } else if (node->is_object() || node->is_null()) {
      next = &(*node)[key];  // creates the key (a misspelt one is refused by the scene's parser)
    } else {
      throw core::ValidationError({origin + ": \"" + dotted_path.substr(0, start > 0 ? start - 1 : 0) +
                                   "\" is not an object or array"});
    }
    if (dot == std::string::npos) {
      *next = value;
      return;
    }
    node = next;
    start = dot + 1;
  }
}

void apply_override(Json& document, const std::string& assignment) {
  const std::string origin = "--set " + assignment;
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw core::ValidationError({origin + ": expected key.path=value (a JSON value; a bare word is a string)"});
  const std::string path = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  Json value;
  try {
    value = Json::parse(text);
  } catch (const Json::exception&) {
    value = text;  // not JSON: a string
  }
  set_json_path(document, path, value, origin);
}

SceneDescription load_scene_file(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  Json document = read_json_file(path);
  for (const auto& o : overrides) apply_override(document, o);
  return parse_scene(document, path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path());
}

}  // namespace eyeray::scene
