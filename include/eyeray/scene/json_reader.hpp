// Validated reading of JSON objects: every value is checked for type and range, unknown
// keys are refused, and every problem is reported as `json.path = value: rule`.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "eyeray/core/math.hpp"

namespace eyeray::scene {

using Json = nlohmann::json;

/// The largest coordinate (mm) of any position in the world: Embree's rays and meshes are
/// single precision, whose spacing at 1e5 mm is 0.008 mm, still finer than the eye's smallest
/// features, and far from float's overflow (docs/scene-format.md).
inline constexpr double max_coordinate_mm = 1e5;

/// An interval of allowed values, printed as e.g. "(0, 50]".
struct Range {
  double lo;
  double hi;
  bool lo_open = false;
  bool hi_open = false;
  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const;
};

/// Collects problems while a document is read, so all of them are reported at once.
class Problems {
 public:
  void add(std::string message) { messages_.push_back(std::move(message)); }
  bool empty() const { return messages_.empty(); }
  const std::vector<std::string>& messages() const { return messages_; }
  /// Throws core::ValidationError when there is any problem.
  void throw_if_any() const;

 private:
  std::vector<std::string> messages_;
};

/// Renders a value for an error message (compact JSON, strings quoted).
/// A key of the user's file for a message: as it is when plain, else JSON-quoted (control
/// characters escaped) and cut at 200 characters.
std::string show_key(const std::string& key);
/// Any text for a message (a library's error, which may quote the user's file): control and
/// non-ASCII characters escaped as in JSON, cut at 400 characters.
std::string printable(const std::string& text);
std::string show(const Json& value);
/// A computed number for a message: rounded to 10 significant digits so that round-off
/// (5.6 + 7.8 = 13.399999999999999) does not show; JSON form, so 6 prints as 6.0.
std::string show_number(double v);
std::string show_vec3(const core::Vec3& v);

/// Reads one JSON object. Each accessor records the key as known; `finish` reports the
/// keys that no accessor asked for.
class ObjectReader {
 public:
  /// `value` may be null (absent: all defaults); anything else but an object is a problem.
  ObjectReader(const Json* value, std::string path, Problems& problems);

  const std::string& path() const { return path_; }
  std::string path_of(const std::string& key) const;
  bool has(const std::string& key) const;
  const Json* get(const std::string& key);
  /// A key that was once allowed and is now refused by the caller: its value (nullptr when
  /// absent). It is not reported as unknown, and not listed among the allowed keys.
  const Json* retired(const std::string& key);

  double number(const std::string& key, double fallback, const Range& range);
  std::optional<double> optional_number(const std::string& key, const Range& range);
  /// An integer in [lo, hi]; `rule`, when given, replaces "an integer in [lo, hi]" in
  /// messages (for rules with gaps, checked by the caller).
  int integer(const std::string& key, int fallback, int lo, int hi, const std::string& rule = "");
  std::string choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed);
  std::optional<std::string> optional_string(const std::string& key);
  bool boolean(const std::string& key, bool fallback);
  /// A 3-vector (a position, a direction or a target), each component in
  /// [-max_coordinate_mm, max_coordinate_mm].
  core::Vec3 vec3(const std::string& key, const core::Vec3& fallback);
  std::optional<core::Vec3> optional_vec3(const std::string& key);
  /// A fixed-length array of numbers, each in `range`.
  std::optional<std::vector<double>> optional_numbers(const std::string& key, std::size_t length,
                                                      const Range& range);
  ObjectReader object(const std::string& key);
  /// The elements of an array (empty when absent); a non-array is a problem.
  std::vector<const Json*> array(const std::string& key);

  void finish();
  Problems& problems() { return problems_; }

 private:
  const Json* object_ = nullptr;
  std::string path_;
  Problems& problems_;
  mutable std::set<std::string> known_;  // has() counts too: every key the reader knows
  std::set<std::string> retired_;        // keys refused by name, not listed as allowed
};

}  // namespace eyeray::scene
