// The docs' key tables read as data, for the tests that hold the parser to them
// (tests/test_scene_defaults.cpp: the default column; tests/test_scene_ranges.cpp: the allowed
// column): the rows of every table under a section heading that names a scene path, each with
// its keys and its cells by column, and the smallest scene in which a field is read.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>
#include <unistd.h>

#include "eyeray/scene/scene.hpp"

namespace eyeray::test_support {

/// Cells between unescaped '|' (an escaped "\|" is part of a cell), trimmed.
inline std::vector<std::string> split_row(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (std::size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '|' && line[i - 1] != '\\') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  for (auto& c : cells) {
    const auto a = c.find_first_not_of(' '), b = c.find_last_not_of(' ');
    c = a == std::string::npos ? "" : c.substr(a, b - a + 1);
  }
  return cells;
}

/// The backticked names in a cell, in order.
inline std::vector<std::string> backticked(const std::string& cell) {
  std::vector<std::string> out;
  static const std::regex code("`([^`]*)`");
  for (auto it = std::sregex_iterator(cell.begin(), cell.end(), code); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1]);
  return out;
}

/// Splits "a, b" into its parts (for cells that give one value per key).
inline std::vector<std::string> comma_parts(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) parts.push_back(part.substr(part.find_first_not_of(' ')));
  return parts;
}

/// One row of a key table.
struct DocRow {
  std::string section;             ///< the section's scene path ("" at the top level)
  std::vector<std::string> header;
  std::vector<std::string> cells;  ///< as many as the header's (rows that are not are reported)
  std::vector<std::string> keys;   ///< the key cell's backticked names
  int line = 0;
  /// The cell of the first column whose header starts with `prefix`, or nullopt.
  std::optional<std::string> cell(const std::string& prefix) const {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c].rfind(prefix, 0) == 0) return cells[c];
    return std::nullopt;
  }
  /// The header of that column ("" when there is none).
  std::string column(const std::string& prefix) const {
    for (const auto& h : header)
      if (h.rfind(prefix, 0) == 0) return h;
    return "";
  }
};

/// The rows of the tables with a "key" column in the doc's sections: a section is a heading
/// naming a scene path in backticks ("## `camera`", "### `eye.gaze`", "## `leds[i]`", the
/// first LED's "leds[0]") or "## Top level", or, when `headings` is given, a heading listed
/// there (its text after the #s -> the section's path).
inline std::vector<DocRow> read_doc_tables(const std::filesystem::path& file,
                                           const std::map<std::string, std::string>& headings = {}) {
  std::ifstream in(file);
  EXPECT_TRUE(in) << file;
  std::vector<DocRow> out;
  std::optional<std::string> section;
  std::vector<std::string> header;
  int key_column = -1;
  bool in_table = false;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.rfind("#", 0) == 0) {
      const auto names = backticked(line);
      const std::string title = line.substr(line.find_first_not_of("# "));
      if (!headings.empty()) section = headings.contains(title) ? std::optional(headings.at(title)) : std::nullopt;
      else if (line.find("Top level") != std::string::npos) section = "";
      else if (!names.empty()) section = std::regex_replace(names.front(), std::regex("\\[i\\]"), "[0]");
      else section.reset();
      in_table = false;
      continue;
    }
    if (line.rfind("|", 0) != 0) {
      in_table = false;
      continue;
    }
    const auto cells = split_row(line);
    if (!in_table) {  // the header
      in_table = true;
      header = cells;
      key_column = -1;
      for (int c = 0; c < static_cast<int>(cells.size()); ++c)
        if (cells[c] == "key") key_column = c;
      continue;
    }
    if (line.rfind("|---", 0) == 0 || !section || key_column < 0) continue;
    EXPECT_EQ(cells.size(), header.size()) << file << ":" << number << ": a row of " << cells.size()
                                           << " cells in a table of " << header.size() << " columns";
    if (cells.size() != header.size()) continue;
    out.push_back({*section, header, cells, backticked(cells[key_column]), number});
  }
  return out;
}

/// A one-triangle OBJ file for the head mesh's sections (the same file for the whole process).
inline std::filesystem::path triangle_file() {
  const auto file = std::filesystem::temp_directory_path() / ("eyeray_doc_tables_" + std::to_string(::getpid()) + ".obj");
  if (!std::filesystem::exists(file)) std::ofstream(file) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  return file;
}

/// The smallest scene in which the field at `path` is read: its section present with every
/// default, and what the section needs (lids for the face, both eyes for its head, a lens for
/// the sensor, an exposure for the motion).
inline scene::Json scene_for(const std::string& path) {
  scene::Json d = scene::Json::object();
  auto starts = [&](const std::string& prefix) { return path.rfind(prefix, 0) == 0; };
  if (starts("face.")) d["eyelids"] = d["face"] = scene::Json::object();
  if (starts("face.head.")) {
    d["head"] = {{"eyes", "both"}};
    d["face"]["head"] = scene::Json::object();
  }
  if (starts("head_mesh.")) d["head_mesh"] = {{"file", triangle_file().string()}};
  if (starts("sensor.")) {
    d["camera"] = {{"f_number", 2.0}};
    d["sensor"] = scene::Json::object();
  }
  if (starts("head.")) d["head"] = scene::Json::object();
  if (starts("leds[0].")) d["leds"] = scene::Json::array({scene::Json::object()});
  if (starts("eyelids.")) d["eyelids"] = scene::Json::object();
  if (starts("motion.")) d["motion"] = {{"exposure_ms", 4.0}};
  if (starts("motion.eye.saccade.")) d["motion"]["eye"] = {{"saccade", scene::Json::object()}};
  return d;
}

}  // namespace eyeray::test_support
