// Validated JSON reading (see json_reader.hpp).
#include "eyeray/scene/json_reader.hpp"

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "eyeray/core/errors.hpp"

namespace eyeray::scene {
namespace {
std::string number_text(double v) { return Json(v).dump(); }
}  // namespace

std::string Range::text() const {
  return std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) +
         (hi_open ? ")" : "]");
}

void Problems::throw_if_any() const {
  if (!messages_.empty()) throw core::ValidationError(messages_);
}

namespace {
/// A value no deeper than `levels` containers, with at most 16 elements per container.
bool small_value(const Json& value, int levels) {
  if (!value.is_array() && !value.is_object()) return true;
  if (levels == 0 || value.size() > 16) return false;
  for (const auto& e : value)
    if (!small_value(e, levels - 1)) return false;
  return true;
}
}  // namespace

std::string show(const Json& value) {
  // Small values verbatim (up to a 3x3 matrix); large or deep ones summarised, since dump()
  // recurses and a message needs no more than a glimpse.
  if (!small_value(value, 2))
    return value.is_array()
               ? "(an array of " + std::to_string(value.size()) + (value.size() == 1 ? " element)" : " elements)")
               : "(an object with " + std::to_string(value.size()) + (value.size() == 1 ? " key)" : " keys)");
  // ASCII only, control characters escaped: user text cannot forge a line of the report.
  std::string text = value.dump(-1, ' ', true, Json::error_handler_t::replace);
  if (text.size() > 200) text = text.substr(0, 200) + "...";
  return text;
}

std::string show_key(const std::string& key) {
  // A plain key (printable ASCII, no quote or backslash, not too long) as it is; anything else
  // JSON-quoted, which escapes control characters (no terminal escape or newline can forge a
  // line of the report), and cut at 200 characters.
  const bool plain = !key.empty() && key.size() <= 200 && std::all_of(key.begin(), key.end(), [](char c) {
    return c > 0x20 && c < 0x7f && c != '"' && c != '\\';
  });
  if (plain) return key;
  std::string text = Json(key).dump(-1, ' ', true, Json::error_handler_t::replace);
  if (text.size() > 200) text = text.substr(0, 200) + "...";
  return text;
}

std::string printable(const std::string& text) {
  std::string quoted = Json(text).dump(-1, ' ', true, Json::error_handler_t::replace);
  std::string inner = quoted.substr(1, quoted.size() - 2);  // without the quotes
  if (inner.size() > 400) inner = inner.substr(0, 400) + "...";
  return inner;
}

std::string show_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return Json(std::strtod(buffer, nullptr)).dump();
}

std::string show_vec3(const core::Vec3& v) {
  return "[" + show_number(v.x()) + ", " + show_number(v.y()) + ", " + show_number(v.z()) + "]";
}

ObjectReader::ObjectReader(const Json* value, std::string path, Problems& problems)
    : path_(std::move(path)), problems_(problems) {
  if (value == nullptr) return;
  if (!value->is_object()) {
    problems_.add((path_.empty() ? std::string("(document)") : path_) + " = " + show(*value) +
                  ": must be an object");
    return;
  }
  object_ = value;
}

std::string ObjectReader::path_of(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool ObjectReader::has(const std::string& key) const {
  known_.insert(key);  // a key asked about is an allowed one (named in "allowed here")
  return object_ != nullptr && object_->contains(key);
}

const Json* ObjectReader::get(const std::string& key) {
  known_.insert(key);
  if (!has(key)) return nullptr;
  return &(*object_)[key];
}

double ObjectReader::number(const std::string& key, double fallback, const Range& range) {
  return optional_number(key, range).value_or(fallback);
}

std::optional<double> ObjectReader::optional_number(const std::string& key, const Range& range) {
  const Json* v = get(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_number()) {
    problems_.add(path_of(key) + " = " + show(*v) + ": must be a number in " + range.text());
    return std::nullopt;
  }
  const double x = v->get<double>();
  if (!std::isfinite(x) || !range.contains(x)) {
    problems_.add(path_of(key) + " = " + show(*v) + ": must be in " + range.text());
    return std::nullopt;
  }
  return x;
}

int ObjectReader::integer(const std::string& key, int fallback, int lo, int hi,
                          const std::string& rule_text) {
  const Json* v = get(key);
  if (v == nullptr) return fallback;
  const std::string rule = ": must be " + (rule_text.empty() ? "an integer in [" + std::to_string(lo) +
                                                                   ", " + std::to_string(hi) + "]"
                                                             : rule_text);
  // Integral floating-point values (64.0) are accepted, as for the other integer fields.
  const bool integral = v->is_number_integer() ||
                        (v->is_number_float() && std::isfinite(v->get<double>()) &&
                         std::floor(v->get<double>()) == v->get<double>() &&
                         std::abs(v->get<double>()) < 1e15);
  if (!integral) {
    problems_.add(path_of(key) + " = " + show(*v) + rule);
    return fallback;
  }
  const double x = v->get<double>();  // compared as double: no overflowing integer cast
  if (x < lo || x > hi) {
    problems_.add(path_of(key) + " = " + show(*v) + rule);
    return fallback;
  }
  return static_cast<int>(x);
}

std::optional<std::string> ObjectReader::optional_string(const std::string& key) {
  const Json* v = get(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_string()) {
    problems_.add(path_of(key) + " = " + show(*v) + ": must be a string");
    return std::nullopt;
  }
  return v->get<std::string>();
}

bool ObjectReader::boolean(const std::string& key, bool fallback) {
  const Json* v = get(key);
  if (v == nullptr) return fallback;
  if (!v->is_boolean()) {
    problems_.add(path_of(key) + " = " + show(*v) + ": must be true or false");
    return fallback;
  }
  return v->get<bool>();
}

std::string ObjectReader::choice(const std::string& key, const std::string& fallback,
                                 const std::vector<std::string>& allowed) {
  const Json* v = get(key);
  if (v == nullptr) return fallback;
  std::string options;
  for (const auto& a : allowed) options += (options.empty() ? "\"" : ", \"") + a + "\"";
  if (v->is_string()) {
    const auto s = v->get<std::string>();
    for (const auto& a : allowed)
      if (s == a) return s;
  }
  problems_.add(path_of(key) + " = " + show(*v) + ": must be one of " + options);
  return fallback;
}

std::optional<std::vector<double>> ObjectReader::optional_numbers(const std::string& key,
                                                                  std::size_t length,
                                                                  const Range& range) {
  const Json* v = get(key);
  if (v == nullptr) return std::nullopt;
  const std::string rule = ": must be an array of " + std::to_string(length) + " numbers";
  if (!v->is_array() || v->size() != length) {
    problems_.add(path_of(key) + " = " + show(*v) + rule);
    return std::nullopt;
  }
  std::vector<double> out;
  bool ok = true;
  for (std::size_t i = 0; i < length; ++i) {
    const Json& e = (*v)[i];
    const std::string item = path_of(key) + "[" + std::to_string(i) + "]";
    if (!e.is_number()) {
      problems_.add(item + " = " + show(e) + ": must be a number in " + range.text());
      ok = false;
      continue;
    }
    const double x = e.get<double>();
    if (!std::isfinite(x) || !range.contains(x)) {
      problems_.add(item + " = " + show(e) + ": must be in " + range.text());
      ok = false;
      continue;
    }
    out.push_back(x);
  }
  if (!ok) return std::nullopt;
  return out;
}

std::optional<core::Vec3> ObjectReader::optional_vec3(const std::string& key) {
  const auto v = optional_numbers(key, 3, Range{-max_coordinate_mm, max_coordinate_mm});
  if (!v) return std::nullopt;
  return core::Vec3((*v)[0], (*v)[1], (*v)[2]);
}

core::Vec3 ObjectReader::vec3(const std::string& key, const core::Vec3& fallback) {
  return optional_vec3(key).value_or(fallback);
}

ObjectReader ObjectReader::object(const std::string& key) {
  return ObjectReader(get(key), path_of(key), problems_);
}

std::vector<const Json*> ObjectReader::array(const std::string& key) {
  const Json* v = get(key);
  std::vector<const Json*> out;
  if (v == nullptr) return out;
  if (!v->is_array()) {
    problems_.add(path_of(key) + " = " + show(*v) + ": must be an array");
    return out;
  }
  for (const auto& e : *v) out.push_back(&e);
  return out;
}

const Json* ObjectReader::retired(const std::string& key) {
  retired_.insert(key);
  return object_ != nullptr && object_->contains(key) ? &(*object_)[key] : nullptr;
}

void ObjectReader::finish() {
  if (object_ == nullptr) return;
  std::string allowed;
  for (const auto& k : known_) allowed += (allowed.empty() ? "" : ", ") + k;
  for (const auto& item : object_->items()) {
    if (!known_.contains(item.key()) && !retired_.contains(item.key()))
      problems_.add(path_of(show_key(item.key())) + ": unknown key (allowed here: " + allowed + ")");
  }
}

}  // namespace eyeray::scene
