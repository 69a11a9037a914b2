// Dataset generation, resumable and splittable into shards (see dataset.hpp,
// docs/datasets.md). The truncated normal is drawn by inverting its CDF (one uniform per
// variate), the normal by Acklam's quantile (sensor/random_variates).
#include "eyeray/pipeline/dataset.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <limits>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <tuple>
#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include "eyeray/core/errors.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/exchange/truth_json.hpp"
#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/io/input_file.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/random_variates.hpp"

namespace eyeray::pipeline {

using scene::Json;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> file_kinds = {"image", "image16", "radiance", "labels", "truth", "sensor"};

std::string directory_of(const std::string& kind) { return kind == "image" ? "images" : kind; }
std::string extension_of(const std::string& kind) {
  if (kind == "radiance") return ".exr";
  if (kind == "truth") return ".json";
  return ".png";
}

/// FNV-1a, 64 bits: the key of a parameter's random stream (of its path, not its position,
/// so that adding a parameter leaves the others' draws alone), and the record's check of a
/// file's bytes.
std::uint64_t fnv1a64(const std::string& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string content_hash(const std::string& bytes) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(fnv1a64(bytes)));
  return text;
}

/// A number, or a non-empty array of numbers.
bool numbers_of(const Json& v, std::vector<double>& out, bool& vector) {
  out.clear();
  if (v.is_number()) {
    out.push_back(v.get<double>());
    vector = false;
    return std::isfinite(out.front());
  }
  if (!v.is_array() || v.empty()) return false;
  for (const auto& e : v) {
    if (!e.is_number()) return false;
    out.push_back(e.get<double>());
    if (!std::isfinite(out.back())) return false;
  }
  vector = true;
  return true;
}

/// Every number a spec gives a distribution (a bound, a mean, a sigma, a weight, an offset):
/// beyond every scene field's range (the widest, a seed's, ends at 2^31 - 1), and small enough
/// that high - low, mean + 9 sigma, a sum of weights and value + offset stay finite.
constexpr scene::Range spec_number_range{-1e15, 1e15};
bool within_spec_range(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return spec_number_range.contains(v); });
}

Json as_json(const std::vector<double>& values, bool vector) {
  if (!vector) return values.front();
  Json a = Json::array();
  for (const double v : values) a.push_back(v);
  return a;
}

/// The value at a dotted path of a document (array elements by index), or nullptr.
const Json* find_path(const Json& document, const std::string& path) {
  const Json* node = &document;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (node->is_object()) {
      if (!node->contains(key)) return nullptr;
      node = &(*node)[key];
    } else if (node->is_array()) {
      if (key.empty() || key.find_first_not_of("0123456789") != std::string::npos || key.size() > 9) return nullptr;
      const std::size_t i = std::stoul(key);
      if (i >= node->size()) return nullptr;
      node = &(*node)[i];
    } else {
      return nullptr;
    }
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

Distribution parse_distribution(const Json& value, const std::string& where, scene::Problems& problems) {
  Distribution d;
  static const std::vector<std::string> kinds = {"uniform", "normal", "truncated_normal", "choice", "grid", "list",
                                                 "relative_to"};
  auto fail = [&](const std::string& message) { problems.add(message); };
  if (!value.is_object()) {
    fail(where + " = " + scene::show(value) + ": must be an object with one of uniform, normal, truncated_normal, "
         "choice, grid, list, relative_to");
    return d;
  }
  std::vector<std::string> given;
  for (const auto& [key, v] : value.items()) {
    if (std::find(kinds.begin(), kinds.end(), key) != kinds.end()) given.push_back(key);
    else if (key != "offset") fail(where + "." + key + ": unknown key (allowed: uniform, normal, truncated_normal, choice, grid, list, relative_to, offset)");
  }
  if (given.size() != 1) {
    fail(where + " = " + scene::show(value) + ": must give exactly one of uniform, normal, truncated_normal, choice, "
         "grid, list, relative_to");
    return d;
  }
  const std::string kind = given.front();
  const Json& arg = value[kind];
  const std::string at = where + "." + kind;
  if (value.contains("offset") && kind != "relative_to") fail(where + ".offset: only with relative_to");
  auto number_pair = [&](const Json& a, const Json& b, std::vector<double>& lo, std::vector<double>& hi,
                         const std::string& what) {
    bool va = false, vb = false;
    if (!numbers_of(a, lo, va) || !numbers_of(b, hi, vb) || va != vb || lo.size() != hi.size()) {
      fail(at + " = " + scene::show(arg) + ": " + what + " must be two numbers, or two arrays of numbers of one length");
      return false;
    }
    if (!within_spec_range(lo) || !within_spec_range(hi)) {
      fail(at + " = " + scene::show(arg) + ": " + what + " must each be in " + spec_number_range.text());
      return false;
    }
    d.vector = va;
    return true;
  };
  if (kind == "uniform") {
    d.kind = Distribution::Kind::uniform;
    if (!arg.is_array() || arg.size() != 2) {
      fail(at + " = " + scene::show(arg) + ": must be [low, high]");
      return d;
    }
    if (!number_pair(arg[0], arg[1], d.low, d.high, "low and high")) return d;
    for (std::size_t i = 0; i < d.low.size(); ++i)
      if (d.low[i] > d.high[i]) {
        fail(at + " = " + scene::show(arg) + ": low (" + scene::show_number(d.low[i]) + ") must not exceed high (" +
             scene::show_number(d.high[i]) + ")");
        break;
      }
  } else if (kind == "normal" || kind == "truncated_normal") {
    d.kind = kind == "normal" ? Distribution::Kind::normal : Distribution::Kind::truncated_normal;
    scene::ObjectReader r(&arg, at, problems);
    const Json* mean = r.get("mean");
    const Json* sigma = r.get("sigma");
    const Json* low = kind == "truncated_normal" ? r.get("low") : nullptr;
    const Json* high = kind == "truncated_normal" ? r.get("high") : nullptr;
    r.finish();
    if (!arg.is_object()) return d;
    if (!mean || !sigma) {
      fail(at + ": needs mean and sigma");
      return d;
    }
    if (!number_pair(*mean, *sigma, d.mean, d.sigma, "mean and sigma")) return d;
    for (std::size_t i = 0; i < d.sigma.size(); ++i)
      if (d.sigma[i] < 0.0 || (kind == "truncated_normal" && d.sigma[i] == 0.0)) {
        fail(at + ".sigma = " + scene::show(*sigma) + ": must be " + (kind == "normal" ? ">= 0" : "> 0"));
        break;
      }
    if (kind == "truncated_normal") {
      if (!low || !high) {
        fail(at + ": needs low and high");
        return d;
      }
      const bool vector = d.vector;
      if (!number_pair(*low, *high, d.low, d.high, "low and high")) return d;
      if (d.vector != vector || d.low.size() != d.mean.size()) {
        fail(at + ": mean, sigma, low and high must be all numbers, or all arrays of one length");
        return d;
      }
      for (std::size_t i = 0; i < d.low.size(); ++i) {
        if (!(d.low[i] < d.high[i])) {
          fail(at + ".low = " + scene::show(*low) + ": must be below high (" + scene::show(*high) + ")");
          break;
        }
        if (d.sigma[i] > 0.0 &&
            normal_cdf((d.high[i] - d.mean[i]) / d.sigma[i]) - normal_cdf((d.low[i] - d.mean[i]) / d.sigma[i]) < 1e-9) {
          fail(at + ": [low, high] lies too far in the tail of the normal (probability below 1e-9)");
          break;
        }
      }
    }
  } else if (kind == "choice") {
    d.kind = Distribution::Kind::choice;
    const Json* values = &arg;
    if (arg.is_object()) {
      scene::ObjectReader r(&arg, at, problems);
      values = r.get("values");
      const Json* weights = r.get("weights");
      r.finish();
      if (!values) {
        fail(at + ".values: required");
        return d;
      }
      if (weights) {
        std::vector<double> w;
        bool vector = false;
        double sum = 0.0;
        if (!numbers_of(*weights, w, vector) || !vector || w.size() != values->size()) {
          fail(at + ".weights = " + scene::show(*weights) + ": must be an array of numbers, one per value");
          return d;
        }
        if (!within_spec_range(w)) {
          fail(at + ".weights = " + scene::show(*weights) + ": must each be in " + spec_number_range.text());
          return d;
        }
        for (const double x : w) {
          if (x < 0.0) {
            fail(at + ".weights = " + scene::show(*weights) + ": must not be negative");
            return d;
          }
          sum += x;
        }
        if (!(sum > 0.0)) {
          fail(at + ".weights = " + scene::show(*weights) + ": must not all be 0");
          return d;
        }
        for (double& x : w) x /= sum;
        d.weights = w;
      }
    }
    if (!values->is_array() || values->empty()) {
      fail(at + " = " + scene::show(arg) + ": must be a non-empty array of values (or {values, weights})");
      return d;
    }
    d.values.assign(values->begin(), values->end());
  } else if (kind == "grid" || kind == "list") {
    d.kind = kind == "grid" ? Distribution::Kind::grid : Distribution::Kind::list;
    if (!arg.is_array() || arg.empty()) {
      fail(at + " = " + scene::show(arg) + ": must be a non-empty array of values");
      return d;
    }
    d.values.assign(arg.begin(), arg.end());
  } else {
    d.kind = Distribution::Kind::relative;
    if (!arg.is_string() || arg.get<std::string>().empty()) {
      fail(at + " = " + scene::show(arg) + ": must be a scene path (a string)");
      return d;
    }
    d.relative_to = arg.get<std::string>();
    d.offset = value.contains("offset") ? value["offset"] : Json(0.0);
    std::vector<double> o;
    if (!numbers_of(d.offset, o, d.vector))
      fail(where + ".offset = " + scene::show(d.offset) + ": must be a number or an array of numbers");
    else if (!within_spec_range(o))
      fail(where + ".offset = " + scene::show(d.offset) + ": must each be in " + spec_number_range.text());
  }
  return d;
}

std::string index_name(std::uint64_t index, std::uint64_t count);

/// A sample's file of a kind, relative to the dataset directory: the only names a record may
/// hold (a record is read from a shared directory: anything else, such as "../x", is not
/// what this program writes).
std::string sample_file_name(const std::string& kind, const std::string& name) {
  return directory_of(kind) + "/" + name + extension_of(kind);
}

std::string index_name(std::uint64_t index, std::uint64_t count) {
  int digits = 6;
  for (std::uint64_t n = count > 0 ? count - 1 : 0; n >= 1000000; n /= 10) ++digits;
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%0*llu", digits, static_cast<unsigned long long>(index));
  return buffer;
}

/// Values of every parameter for sample `index`; `override` (path, value) replaces one
/// parameter's draw (and what is tied to it follows).
Json evaluate(const DatasetSpec& spec, const Json& base, std::uint64_t index, const std::string& override_path = "",
              const Json& override_value = nullptr) {
  Json values = Json::object();
  // The scene with the values drawn so far: a tie reads its field there (the field itself
  // drawn, or an element or a part of a drawn one, or the base scene's).
  Json working = base;
  // The grid: every combination of the grid parameters' values (the first parameter in the
  // spec's sorted order varying slowest), sample i taking combination i mod their number.
  std::vector<const DatasetParameter*> grid;
  for (const auto& p : spec.parameters)
    if (p.distribution.kind == Distribution::Kind::grid) grid.push_back(&p);
  std::sort(grid.begin(), grid.end(), [](auto* a, auto* b) { return a->path < b->path; });
  std::map<std::string, std::size_t> grid_choice;
  std::uint64_t rest = index;
  std::uint64_t combinations = 1;
  for (const auto* g : grid) combinations *= g->distribution.values.size();
  rest %= combinations;
  for (auto it = grid.rbegin(); it != grid.rend(); ++it) {
    const std::size_t n = (*it)->distribution.values.size();
    grid_choice[(*it)->path] = static_cast<std::size_t>(rest % n);
    rest /= n;
  }
  for (const auto& p : spec.parameters) {
    const Distribution& d = p.distribution;
    if (p.path == override_path) {
      values[p.path] = override_value;
      scene::set_json_path(working, p.path, override_value, "parameters." + p.path);
      continue;
    }
    core::Pcg32 rng(spec.seed, index, fnv1a64(p.path), 0x64617461u);
    auto uniform_open = [&rng] { return (rng.next_uint() + 0.5) * 0x1.0p-32; };
    std::vector<double> v;
    switch (d.kind) {
      case Distribution::Kind::uniform:
        for (std::size_t i = 0; i < d.low.size(); ++i) v.push_back(d.low[i] + (d.high[i] - d.low[i]) * rng.next_double());
        values[p.path] = as_json(v, d.vector);
        break;
      case Distribution::Kind::normal:
        for (std::size_t i = 0; i < d.mean.size(); ++i)
          v.push_back(d.mean[i] + d.sigma[i] * sensor::normal_quantile(uniform_open()));
        values[p.path] = as_json(v, d.vector);
        break;
      case Distribution::Kind::truncated_normal:
        for (std::size_t i = 0; i < d.mean.size(); ++i) {
          // Inverse CDF restricted to [a, b] (standardised): Phi^-1(Phi(a) + u (Phi(b) -
          // Phi(a))). An interval in the upper half is mirrored into the lower one first,
          // where Phi keeps its precision (near 1 it rounds to 1, whose quantile is infinite).
          double a = (d.low[i] - d.mean[i]) / d.sigma[i], b = (d.high[i] - d.mean[i]) / d.sigma[i];
          const bool mirrored = a + b > 0.0;
          if (mirrored) std::tie(a, b) = std::pair(-b, -a);
          const double pa = normal_cdf(a), pb = normal_cdf(b);
          const double p = std::clamp(pa + uniform_open() * (pb - pa), std::nextafter(0.0, 1.0), std::nextafter(1.0, 0.0));
          double z = sensor::normal_quantile(p);
          if (mirrored) z = -z;
          v.push_back(std::clamp(d.mean[i] + d.sigma[i] * z, d.low[i], d.high[i]));
        }
        values[p.path] = as_json(v, d.vector);
        break;
      case Distribution::Kind::choice: {
        const double u = rng.next_double();
        std::size_t k = 0;
        if (d.weights.empty()) {
          k = std::min(d.values.size() - 1, static_cast<std::size_t>(u * static_cast<double>(d.values.size())));
        } else {
          double cumulative = 0.0;
          for (k = 0; k + 1 < d.values.size(); ++k) {
            cumulative += d.weights[k];
            if (u < cumulative) break;
          }
        }
        values[p.path] = d.values[k];
        break;
      }
      case Distribution::Kind::grid:
        values[p.path] = d.values[grid_choice[p.path]];
        break;
      case Distribution::Kind::list:
        values[p.path] = d.values[static_cast<std::size_t>(index % d.values.size())];
        break;
      case Distribution::Kind::relative: {
        const Json* other = find_path(working, d.relative_to);
        std::vector<double> o, off;
        bool vo = false, voff = false;
        if (!other || !numbers_of(*other, o, vo) || !numbers_of(d.offset, off, voff) || vo != voff ||
            o.size() != off.size())
          throw core::ValidationError({"parameters." + p.path + ".relative_to = \"" + d.relative_to +
                                       "\": its value (" + (other ? scene::show(*other) : std::string("absent")) +
                                       ") and the offset (" + scene::show(d.offset) +
                                       ") must be numbers, or arrays of numbers of one length"});
        for (std::size_t i = 0; i < o.size(); ++i) v.push_back(o[i] + off[i]);
        values[p.path] = as_json(v, vo);
        break;
      }
    }
    scene::set_json_path(working, p.path, values[p.path], "parameters." + p.path);
  }
  return values;
}

Json apply_values(const Json& base, const Json& values) {
  Json document = base;
  for (const auto& [path, v] : values.items()) scene::set_json_path(document, path, v, "parameters." + path);
  return document;
}

std::vector<std::string> prefixed(const std::string& prefix, const core::ValidationError& e) {
  std::vector<std::string> out;
  for (const auto& m : e.messages()) out.push_back(prefix + m);
  return out;
}

fs::path scene_directory(const DatasetSpec& spec) {
  return spec.scene_file.parent_path().empty() ? fs::path(".") : spec.scene_file.parent_path();
}

}  // namespace

Json sample_parameters(const DatasetSpec& spec, const Json& base_scene, std::uint64_t index) {
  return evaluate(spec, base_scene, index);
}


DatasetSpec parse_dataset(const Json& document, const fs::path& base_directory) {
  scene::Problems problems;
  scene::ObjectReader root(&document, "", problems);
  const DatasetSpec defaults;
  DatasetSpec spec;
  spec.document = document;
  const auto schema = root.optional_string("schema");
  if (!schema || *schema != dataset_schema)
    problems.add(root.path_of("schema") + ": must be \"" + std::string(dataset_schema) + "\"");
  if (const auto scene_file = root.optional_string("scene")) spec.scene_file = base_directory / *scene_file;
  else problems.add(root.path_of("scene") + ": required (the base scene file, relative to this file)");
  if (!root.has("count")) problems.add(root.path_of("count") + ": required (the number of samples, an integer in [1, 100000000])");
  spec.count = static_cast<std::uint64_t>(root.integer("count", static_cast<int>(defaults.count), 1, 100000000));
  spec.seed = static_cast<std::uint64_t>(root.integer("seed", static_cast<int>(defaults.seed), 0, 2147483647));
  std::optional<std::vector<std::string>> files;
  if (const Json* f = root.get("files")) {
    files.emplace();
    if (!f->is_array() || f->empty()) {
      problems.add("files = " + scene::show(*f) + ": must be a non-empty array of image, image16, radiance, labels, truth, sensor");
    } else {
      for (const auto& e : *f) {
        if (!e.is_string() || std::find(file_kinds.begin(), file_kinds.end(), e.get<std::string>()) == file_kinds.end()) {
          problems.add("files: " + scene::show(e) + " is not one of image, image16, radiance, labels, truth, sensor");
        } else if (std::find(files->begin(), files->end(), e.get<std::string>()) != files->end()) {
          problems.add("files: " + scene::show(e) + " appears twice");
        } else {
          files->push_back(e.get<std::string>());
        }
      }
    }
  }
  std::vector<DatasetParameter> parameters;
  if (const Json* p = root.get("parameters")) {
    if (!p->is_object()) {
      problems.add("parameters = " + scene::show(*p) + ": must be an object of scene paths to distributions");
    } else {
      for (const auto& [path, value] : p->items()) {
        if (path == "render.image_index") {
          problems.add("parameters.render.image_index: the dataset sets it to the sample's index itself");
          continue;
        }
        parameters.push_back({path, parse_distribution(value, "parameters." + path, problems)});
      }
    }
  }
  root.finish();
  problems.throw_if_any();
  // Ties first: each parameter after the one it is tied to; a cycle is refused.
  std::map<std::string, const DatasetParameter*> by_path;
  for (const auto& p : parameters) by_path[p.path] = &p;
  std::set<std::string> done, visiting;
  std::function<void(const DatasetParameter&)> visit = [&](const DatasetParameter& p) {
    if (done.count(p.path)) return;
    if (visiting.count(p.path))
      throw core::ValidationError({"parameters." + p.path + ".relative_to: the ties form a cycle"});
    visiting.insert(p.path);
    if (p.distribution.kind == Distribution::Kind::relative) {
      // After every parameter that sets the field, a part of it, or a whole it is part of.
      const std::string& to = p.distribution.relative_to;
      for (const auto& q : parameters) {
        const bool overlaps = q.path == to || to.rfind(q.path + ".", 0) == 0 || q.path.rfind(to + ".", 0) == 0;
        if (overlaps && q.path != p.path) visit(q);
      }
    }
    visiting.erase(p.path);
    done.insert(p.path);
    spec.parameters.push_back(p);
  };
  for (const auto& p : parameters) visit(p);

  // The grid's combinations must be countable.
  {
    long double combinations = 1.0L;
    for (const auto& p : spec.parameters)
      if (p.distribution.kind == Distribution::Kind::grid) combinations *= static_cast<long double>(p.distribution.values.size());
    if (combinations > 1e18L)
      throw core::ValidationError({"parameters: the grid parameters have " + scene::show_number(static_cast<double>(combinations)) +
                                   " combinations; at most 1e18"});
  }
  // The base scene, sample 0 and every parameter at its extremes must be valid scenes; a
  // tie to a field needs the field in the parameters or in the base scene.
  const Json base = scene::read_json_file(spec.scene_file);
  auto drawn = [&](const std::string& to) {
    for (const auto& q : spec.parameters)
      if (q.path == to || to.rfind(q.path + ".", 0) == 0 || q.path.rfind(to + ".", 0) == 0) return true;
    return false;
  };
  for (const auto& p : spec.parameters)
    if (p.distribution.kind == Distribution::Kind::relative && !drawn(p.distribution.relative_to) &&
        !find_path(base, p.distribution.relative_to))
      problems.add("parameters." + p.path + ".relative_to = \"" + p.distribution.relative_to +
                   "\": neither a parameter nor a field given in the base scene " + spec.scene_file.string());
  problems.throw_if_any();
  const fs::path directory = scene_directory(spec);
  auto check = [&](const Json& values, const std::string& prefix, bool build) {
    try {
      auto d = scene::parse_scene(apply_values(base, values), directory);
      if (build) {
        const auto s = scene::build_scene(d);
        (void)s;
        validate_motion(d);
      }
      return d;
    } catch (const core::ValidationError& e) {
      for (const auto& m : prefixed(prefix, e)) problems.add(m);
    }
    return scene::SceneDescription{};
  };
  // Each parameter at its extremes first (a value out of the field's range is named there),
  // then sample 0 built (when they are valid, so that its problems are not repeated).
  for (const auto& p : spec.parameters) {
    const Distribution& d = p.distribution;
    std::vector<std::pair<std::string, Json>> extremes;
    if (d.kind == Distribution::Kind::uniform || d.kind == Distribution::Kind::truncated_normal) {
      extremes.emplace_back("low", as_json(d.low, d.vector));
      extremes.emplace_back("high", as_json(d.high, d.vector));
    } else if (d.kind == Distribution::Kind::choice || d.kind == Distribution::Kind::grid ||
               d.kind == Distribution::Kind::list) {
      for (std::size_t k = 0; k < d.values.size(); ++k) extremes.emplace_back("value " + std::to_string(k), d.values[k]);
    }
    for (const auto& [name, value] : extremes)
      check(evaluate(spec, base, 0, p.path, value), "parameters." + p.path + " at its " + name + " (" + scene::show(value) + "): ",
            false);
  }
  scene::SceneDescription first;
  if (problems.empty()) first = check(evaluate(spec, base, 0), "sample 0: ", true);
  problems.throw_if_any();
  spec.files = files.value_or(defaults.files);
  if (!files && first.sensor) spec.files.push_back("sensor");
  if (std::find(spec.files.begin(), spec.files.end(), "sensor") != spec.files.end() && !first.sensor)
    throw core::ValidationError({"files: \"sensor\" needs a sensor section in the scene (" + spec.scene_file.string() + ")"});
  return spec;
}

DatasetSpec load_dataset_file(const fs::path& path) {
  return parse_dataset(scene::read_json_file(path), path.parent_path().empty() ? fs::path(".") : path.parent_path());
}

Shard parse_shard(const std::string& text) {
  const std::size_t slash = text.find('/');
  auto refuse = [&] {
    throw core::ValidationError({"--shard " + text + ": must be K/N with 0 <= K < N (e.g. 0/4 ... 3/4)"});
  };
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) refuse();
  const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
  if (k.find_first_not_of("0123456789") != std::string::npos || n.find_first_not_of("0123456789") != std::string::npos ||
      k.size() > 9 || n.size() > 9)
    refuse();
  Shard s{std::stoull(k), std::stoull(n)};
  if (s.count == 0 || s.index >= s.count) refuse();
  return s;
}

namespace {

/// dataset.json: what identifies the dataset (its spec and base scene as read, the version).
Json identity_of(const DatasetSpec& spec, const Json& base) {
  return {{"schema", dataset_output_schema},
          {"eyeray_version", EYERAY_VERSION},
          {"spec", spec.document},
          {"scene", base},
          {"count", spec.count},
          {"seed", spec.seed},
          {"files", spec.files}};
}

/// A file of the dataset directory, read whole: a regular file, not a link (one planted in a
/// shared directory could name /dev/zero), of at most `max_bytes`.
/// A record is small (its parameters and a truth summary): bounded, so that a huge or endless
/// file is not read.
constexpr std::uint64_t max_record_bytes = std::uint64_t{1} << 20;

std::string read_bytes(const fs::path& p, std::uint64_t max_bytes) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(p, ec)) || ec)
    throw std::runtime_error(p.string() + ": not a regular file of the dataset's own (a link, or missing)");
  const auto content = io::read_regular_file(p, max_bytes);
  return std::string(content.begin(), content.end());
}

/// A file of a dataset directory as this program writes it: a regular file, not a symbolic
/// link (one planted in a shared directory could name /dev/zero or another's file), of the
/// size its record gives; nullopt otherwise.
std::optional<std::string> read_sample_file(const fs::path& p, std::uint64_t bytes) {
  std::error_code ec;
  const auto status = fs::symlink_status(p, ec);
  if (ec || !fs::is_regular_file(status)) return std::nullopt;
  if (fs::file_size(p, ec) != bytes || ec) return std::nullopt;
  try {
    const auto content = io::read_regular_file(p, bytes);
    return std::string(content.begin(), content.end());
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

/// The subdirectories a dataset writes into are real directories, not links (a link planted
/// as `images` would send the files, their renames and the leftovers' removal elsewhere).
/// Checked when a directory is claimed; a link planted later, during a run, is not caught.
void check_real_subdirectories(const fs::path& dir) {
  std::vector<std::string> subdirectories{"records"};
  for (const auto& kind : file_kinds) subdirectories.push_back(directory_of(kind));
  for (const auto& sub : subdirectories) {
    std::error_code ec;
    const auto status = fs::symlink_status(dir / sub, ec);
    if (fs::exists(status) && !fs::is_directory(status))
      throw core::ValidationError({(dir / sub).string() + ": not a directory of its own (a link or a file); a dataset "
                                   "writes only into real subdirectories"});
  }
}

/// A run killed between its claim's temporary and the link left the temporary (and anything
/// planted under such a name is no claim): once dataset.json stands, every claim temporary is
/// stale (a claimant still at work finds dataset.json and compares), so they go, names only
/// (unlink never follows a link), and a resumed directory is as if the kill never happened.
void remove_stale_claims(const fs::path& dir) {
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().filename().string().rfind(".dataset.json.claim.", 0) == 0) ::unlink(entry.path().c_str());
}

/// Creates the directory with its dataset.json, or checks that it holds the same dataset.
/// The file is made by link(2) from a complete temporary, which fails if another run made it
/// first: then that one is read and compared (two runs of different specs cannot both win).
void claim_directory(const fs::path& dir, const Json& identity) {
  const fs::path file = dir / "dataset.json";
  fs::create_directories(dir);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(file, ec))) {
    // The temporary is created exclusively and never through a link: a symbolic link planted
    // under its name is removed (the link, not its target) and the creation tried again.
    // A name of its own (pid and 64 random bits: runs in other pid namespaces on one volume
    // cannot collide), created exclusively and never through a link.
    fs::path temporary;
    const std::string text = identity.dump(2) + "\n";
    bool created = false;
    for (int attempt = 0; attempt < 16 && !created; ++attempt) {
      std::random_device entropy;
      char suffix[40];
      std::snprintf(suffix, sizeof suffix, "%d.%08x%08x", static_cast<int>(::getpid()), entropy(), entropy());
      temporary = dir / (std::string(".dataset.json.claim.") + suffix);
      created = io::create_file_exclusively(temporary, text);
    }
    if (!created) throw std::runtime_error(temporary.string() + ": cannot create the file (taken)");
    const int linked = ::link(temporary.c_str(), file.c_str());
    const int link_errno = errno;
    ::unlink(temporary.c_str());
    if (linked != 0 && link_errno != EEXIST)
      throw std::runtime_error(file.string() + ": cannot be made (link: " + std::strerror(link_errno) +
                               "; the file system must support hard links)");
    if (linked == 0) {
      remove_stale_claims(dir);
      check_real_subdirectories(dir);
      return;
    }
  }
  remove_stale_claims(dir);
  if (!fs::is_regular_file(fs::symlink_status(file, ec)))
    throw core::ValidationError({file.string() + ": not a regular file (a dataset.json is never a link)"});
  check_real_subdirectories(dir);
  const Json existing = scene::read_json_file(file);
  if (existing != identity) {
    const Json diff = Json::diff(existing, identity);
    const std::string where = diff.empty() ? std::string("?") : diff.front().value("path", std::string("?"));
    throw core::ValidationError({dir.string() + ": holds another dataset (its dataset.json differs at " + where +
                                 "); use a new directory, or the spec it was made with"});
  }
}

fs::path record_path(const fs::path& dir, std::uint64_t index, std::uint64_t count) {
  return dir / "records" / (index_name(index, count) + ".json");
}

/// Removes what a dead run (or merge) left of sample `name` in `dir`: the temporaries of its
/// files and its record (one whose files are not all there; called only for an incomplete
/// sample, under its lock).
void remove_leftovers(const fs::path& dir, const std::vector<std::string>& kinds, const std::string& name) {
  std::vector<std::string> subdirectories{"records"};
  for (const auto& k : kinds) subdirectories.push_back(directory_of(k));
  for (const auto& sub : subdirectories) {
    // Opened without following a link (one planted in the directory's place since the claim
    // would send the removals elsewhere), listed and cleaned through that descriptor.
    const fs::path d = dir / sub;
    const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
      if (errno == ENOENT) continue;
      throw core::ValidationError({d.string() + ": not a directory of its own (a symbolic link or a file); "
                                               "a dataset's subdirectories must be its own"});
    }
    DIR* listing = ::fdopendir(fd);
    if (listing == nullptr) {
      ::close(fd);
      throw std::runtime_error(d.string() + ": cannot list (" + std::strerror(errno) + ")");
    }
    std::vector<std::string> doomed;
    if (sub == "records") doomed.push_back(name + ".json");
    while (const dirent* entry = ::readdir(listing)) {
      const std::string file = entry->d_name;
      // io::write_*_atomically's temporaries: ".<name>.<extension>.tmp.<pid>...".
      if (file.rfind("." + name + ".", 0) == 0 && file.find(".tmp.") != std::string::npos) doomed.push_back(file);
    }
    for (const auto& file : doomed) ::unlinkat(::dirfd(listing), file.c_str(), 0);
    ::closedir(listing);
  }
}

Json ellipse_summary(const std::optional<truth::EllipseFit>& fit) {
  if (!fit) return nullptr;
  const auto& e = fit->ellipse;
  return {{"centre_px", {e.centre.x(), e.centre.y()}}, {"semi_axes_px", {e.semi_major, e.semi_minor}}, {"angle_deg", e.angle_deg}};
}

/// Sample `index`'s scene, parsed (a problem names the sample).
scene::SceneDescription sample_description(const DatasetSpec& spec, const Json& base, std::uint64_t index) {
  try {
    scene::SceneDescription d = scene::parse_scene(apply_values(base, evaluate(spec, base, index)), scene_directory(spec));
    d.render.image_index = index;
    return d;
  } catch (const core::ValidationError& e) {
    throw core::ValidationError(prefixed("sample " + std::to_string(index) + ": ", e));
  }
}

/// Refuses a sample whose render would not fit `available` (check_render_memory).
void check_sample_memory(const DatasetSpec& spec, const scene::SceneDescription& d, const scene::Scene& built,
                         const AvailableMemory& available) {
  const RenderOutputs outputs = RenderOutputs::dataset(spec.files);
  check_render_memory(estimate_render_memory(d, built, outputs), outputs, available);
}

/// Renders sample `index` and writes its files, then its record.
void render_sample(const DatasetSpec& spec, const Json& base, const fs::path& dir, std::uint64_t index,
                   const AvailableMemory& available) {
  const Json values = evaluate(spec, base, index);
  const std::string name = index_name(index, spec.count);
  const scene::SceneDescription d = sample_description(spec, base, index);
  std::optional<scene::Scene> built;
  std::optional<SceneRenderer> renderer;
  try {
    built.emplace(scene::build_scene(d));
    check_sample_memory(spec, d, *built, available);
    renderer.emplace(d, *built);
  } catch (const core::ValidationError& e) {
    throw core::ValidationError(prefixed("sample " + std::to_string(index) + ": ", e));
  }
  const scene::Scene& truth_scene = renderer->truth_scene();
  const truth::GroundTruth truth = scene::scene_ground_truth(truth_scene);
  std::optional<truth::GroundTruth> second;
  if (truth_scene.second_eye) second = scene::scene_ground_truth(truth_scene, 1);
  const int width = truth_scene.camera.intrinsics().width_px, height = truth_scene.camera.intrinsics().height_px;
  auto path_of = [&](const std::string& kind) { return dir / directory_of(kind) / (name + extension_of(kind)); };
  // Written into the dataset's own subdirectories, never through a link planted in their place.
  auto target_of = [&](const std::string& kind) { return io::WriteTarget::in_own_directory(path_of(kind)); };
  auto wants = [&](const std::string& kind) {
    return std::find(spec.files.begin(), spec.files.end(), kind) != spec.files.end();
  };
  Json files = Json::object();
  for (const auto& kind : spec.files) files[kind] = sample_file_name(kind, name);
  if (wants("truth")) {
    Json document = exchange::truth_to_json(truth_scene, d.eye_preset, truth, second ? &*second : nullptr);
    if (renderer->motion()) document["motion"] = motion_truth_document(*renderer->motion(), truth_scene);
    io::write_text_atomically(target_of("truth"), document.dump(2) + "\n");
  }
  const std::vector<float> radiance = renderer->render();
  if (wants("radiance")) io::write_exr(target_of("radiance"), width, height, {{"Y", radiance}});
  if (wants("image")) io::write_png_gray(target_of("image"), width, height, 8, quantise(radiance, truth_scene.white_radiance, 8));
  if (wants("image16"))
    io::write_png_gray(target_of("image16"), width, height, 16, quantise(radiance, truth_scene.white_radiance, 16));
  if (wants("sensor")) {
    if (!d.sensor) throw core::ValidationError({"sample " + std::to_string(index) + ": files has \"sensor\", the scene no sensor"});
    write_sensor_frame(*d.sensor, truth_scene.camera, radiance, index, target_of("sensor"));
  }
  if (wants("labels")) {
    std::optional<render::RayTracer> still;
    if (renderer->motion()) still.emplace(scene::scene_eyes(truth_scene), truth_scene.leds, truth_scene.face);
    const render::CoverageImage coverage =
        render::render_coverage(truth_scene.camera, still ? *still : renderer->tracer(),
                                truth_scene.eye.geometry().cornea_refractive_index, {},
                                truth_scene.render.coverage_samples_per_axis);
    io::write_png_gray(target_of("labels"), width, height, 8, std::vector<std::uint16_t>(coverage.label.begin(), coverage.label.end()));
  }
  // The record: what a manifest line holds.
  Json glints = Json::array();
  for (const auto& g : truth.glints)
    glints.push_back(g.visible && g.p_img ? Json::array({g.p_img->x(), g.p_img->y()}) : Json(nullptr));
  Json summary = {{"pupil_ellipse", ellipse_summary(truth.pupil.ellipse)},
                  {"pupil_visible_fraction", truth.pupil_area.visible_fraction},
                  {"gaze_deg", {truth_scene.eye.horizontal_deg(), truth_scene.eye.vertical_deg()}},
                  {"glints_px", glints},
                  {"eyelid_openness", truth.eyelids ? Json::array({truth.eyelids->upper_openness, truth.eyelids->lower_openness})
                                                    : Json(nullptr)}};
  // Each file's size and hash, so that resuming and merging can tell a complete sample from
  // one whose record outlived a file.
  Json checks = Json::object();
  for (const auto& kind : spec.files) {
    const std::string bytes = read_bytes(path_of(kind), std::numeric_limits<std::uint64_t>::max());
    checks[kind] = {{"bytes", bytes.size()}, {"fnv1a64", content_hash(bytes)}};
  }
  const Json record = {{"index", index}, {"parameters", values}, {"files", files}, {"checks", checks}, {"truth", summary}};
  io::write_text_atomically(io::WriteTarget::in_own_directory(record_path(dir, index, spec.count)), record.dump() + "\n");
}

/// Whether sample `index` is complete in `dir`: its record, and every file it names with the
/// size and hash it records.
bool sample_complete(const fs::path& dir, std::uint64_t index, std::uint64_t count, const std::vector<std::string>& kinds) {
  const fs::path record_file = record_path(dir, index, count);
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(record_file, ec))) return false;
  try {
    const auto record_bytes = io::read_regular_file(record_file, max_record_bytes);
    const Json record = Json::parse(std::string(record_bytes.begin(), record_bytes.end()));
    const std::string name = index_name(index, count);
    // Every file of the dataset's kinds, no fewer and no others.
    if (record.at("files").size() != kinds.size()) return false;
    for (const auto& kind : kinds)
      if (!record.at("files").contains(kind)) return false;
    for (const auto& [kind, file] : record.at("files").items()) {
      // Only the names this program writes (no "../", no absolute path, no other sample's).
      if (std::find(file_kinds.begin(), file_kinds.end(), kind) == file_kinds.end() ||
          file.get<std::string>() != sample_file_name(kind, name))
        return false;
      const auto& check = record.at("checks").at(kind);
      const auto bytes = read_sample_file(dir / file.get<std::string>(), check.at("bytes").get<std::uint64_t>());
      if (!bytes || content_hash(*bytes) != check.at("fnv1a64").get<std::string>()) return false;
    }
  } catch (const std::exception&) {
    return false;  // a record that is not what this program writes
  }
  return true;
}

/// Writes manifest.jsonl when every sample is complete (by its record alone: a shard checks
/// its own samples fully, the others' records it only looks for, stopping at the first that
/// is missing). Returns whether it was written. A run killed while writing it left a
/// temporary, removed once the manifest stands; two runs that write it at once write the same
/// bytes, so the loser of the race is content with the winner's.
bool write_manifest_if_complete(const fs::path& dir, std::uint64_t count) {
  for (std::uint64_t i = 0; i < count; ++i)
    if (!fs::exists(record_path(dir, i, count))) return false;
  std::string manifest;
  try {
    for (std::uint64_t i = 0; i < count; ++i) manifest += read_bytes(record_path(dir, i, count), max_record_bytes);
  } catch (const std::runtime_error&) {
    return false;  // a record that is a link, or too large to be one: not complete
  }
  try {
    io::write_text_atomically(dir / "manifest.jsonl", manifest);
  } catch (const std::exception&) {
    if (!fs::exists(dir / "manifest.jsonl") || read_bytes(dir / "manifest.jsonl", manifest.size()) != manifest) throw;
  }
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string file = entry.path().filename().string();
    if (file.rfind(".manifest.jsonl.tmp.", 0) == 0) {
      std::error_code ignored;
      fs::remove(entry.path(), ignored);
    }
  }
  return true;
}

std::uint64_t missing_samples(const fs::path& dir, std::uint64_t count, const std::vector<std::string>& kinds) {
  std::uint64_t missing = 0;
  for (std::uint64_t i = 0; i < count; ++i) missing += !sample_complete(dir, i, count, kinds);
  return missing;
}

/// The samples' locks: Linux open-file-description record locks (F_OFD_SETLK) on bytes of
/// dataset.json beyond its end, one byte per sample. Unlike classic POSIX record locks they
/// belong to this descriptor, not the process, so reading dataset.json elsewhere (which opens
/// and closes it) does not drop them; the kernel drops them when the run dies, however it
/// dies, so a killed run leaves no stale lock.
class SampleLocks {
 public:
  explicit SampleLocks(const fs::path& dataset_json) : fd_(::open(dataset_json.c_str(), O_RDWR | O_NOFOLLOW | O_CLOEXEC)) {
    if (fd_ < 0) throw std::runtime_error(dataset_json.string() + ": cannot open for locking (" + std::strerror(errno) +
                                                "); a run needs write access to it to coordinate with other runs");
  }
  ~SampleLocks() { ::close(fd_); }
  SampleLocks(const SampleLocks&) = delete;
  SampleLocks& operator=(const SampleLocks&) = delete;
  /// Takes sample `index`'s lock without waiting; false when another run holds it.
  bool try_lock(std::uint64_t index) { return set(index, F_WRLCK); }
  void unlock(std::uint64_t index) { set(index, F_UNLCK); }
  /// Takes sample `index`'s lock, waiting while another run holds it.
  void lock_waiting(std::uint64_t index) { set(index, F_WRLCK, true); }

 private:
  bool set(std::uint64_t index, short type, bool wait = false) {
    struct flock lock {};
    lock.l_type = type;
    lock.l_whence = SEEK_SET;
    lock.l_start = static_cast<off_t>(sample_lock_offset + index);
    lock.l_len = 1;
    lock.l_pid = 0;  // required by F_OFD_SETLK
    int r;
    while ((r = ::fcntl(fd_, wait ? F_OFD_SETLKW : F_OFD_SETLK, &lock)) != 0 && errno == EINTR) {
    }
    if (r == 0) return true;
    if (!wait && (errno == EAGAIN || errno == EACCES)) return false;
    throw std::runtime_error(std::string("dataset.json: cannot lock a sample (") + std::strerror(errno) + ")");
  }
  int fd_;
};

}  // namespace

DatasetReport run_dataset(const DatasetSpec& spec, const DatasetOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const Json base = scene::read_json_file(spec.scene_file);
  const fs::path& dir = options.output_directory;
  const AvailableMemory available = options.available_memory.value_or(available_memory());
  if (options.shard.index < spec.count) {
    // The shard's first sample fits, before anything is written.
    const scene::SceneDescription first = sample_description(spec, base, options.shard.index);
    try {
      check_sample_memory(spec, first, scene::build_scene(first), available);
    } catch (const core::ValidationError& e) {
      throw core::ValidationError(prefixed("sample " + std::to_string(options.shard.index) + ": ", e));
    }
  }
  claim_directory(dir, identity_of(spec, base));
  DatasetReport report;
  // The shard's samples, complete ones counted (a first pass, so that nothing is held per
  // sample), then the others rendered.
  std::uint64_t todo = 0;
  for (std::uint64_t i = options.shard.index; i < spec.count; i += options.shard.count) {
    if (sample_complete(dir, i, spec.count, spec.files)) ++report.already_complete;
    else ++todo;
  }
  const auto start = std::chrono::steady_clock::now();
  DatasetProgress progress{0, todo, 0.0};
  if (options.progress) options.progress(progress);
  std::optional<SampleLocks> locks;  // opened only when there is a sample to render
  for (std::uint64_t i = options.shard.index; i < spec.count && report.rendered + report.busy < todo;
       i += options.shard.count) {
    if (sample_complete(dir, i, spec.count, spec.files)) continue;
    // Under the sample's lock: its leftovers are a dead run's, never a live one's.
    if (!locks) locks.emplace(dir / "dataset.json");
    if (!locks->try_lock(i)) {
      ++report.busy;
      continue;
    }
    if (sample_complete(dir, i, spec.count, spec.files)) {  // finished by another run meanwhile
      locks->unlock(i);
      continue;
    }
    const std::string name = index_name(i, spec.count);
    remove_leftovers(dir, spec.files, name);  // and a record whose files are not all there
    render_sample(spec, base, dir, i, available);
    locks->unlock(i);
    ++report.rendered;
    progress.done = report.rendered;
    progress.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (options.progress) options.progress(progress);
  }
  report.manifest_written = write_manifest_if_complete(dir, spec.count);
  report.missing = 0;
  if (!report.manifest_written)
    for (std::uint64_t i = 0; i < spec.count; ++i) {
      std::error_code ec;  // as the manifest counts them: a record that is a link is missing
      report.missing += !fs::is_regular_file(fs::symlink_status(record_path(dir, i, spec.count), ec));
    }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

std::uint64_t merge_datasets(const std::vector<fs::path>& inputs, const fs::path& output) {
  if (inputs.empty()) throw core::ValidationError({"dataset merge: give the directories to merge"});
  const Json identity = scene::read_json_file(inputs.front() / "dataset.json");
  for (const auto& in : inputs) {
    if (!fs::exists(in / "dataset.json"))
      throw core::ValidationError({in.string() + ": not a dataset directory (no dataset.json)"});
    if (scene::read_json_file(in / "dataset.json") != identity)
      throw core::ValidationError({in.string() + ": holds another dataset than " + inputs.front().string() +
                                   " (their dataset.json differ)"});
  }
  claim_directory(output, identity);
  const std::uint64_t count = identity.at("count").get<std::uint64_t>();
  const auto kinds = identity.at("files").get<std::vector<std::string>>();
  std::optional<SampleLocks> locks;  // the output's, opened when a sample is to be written
  for (std::uint64_t i = 0; i < count; ++i) {
    if (sample_complete(output, i, count, kinds)) continue;
    std::vector<fs::path> holders;
    for (const auto& in : inputs)
      if (sample_complete(in, i, count, kinds)) holders.push_back(in);
    if (holders.empty()) continue;
    // Every file of the sample as it was checked: the names this program writes, regular files
    // of the sizes and hashes their records give (sample_complete), read again here with the
    // same bounds, and the same in every holder.
    const auto record_bytes = read_sample_file(record_path(holders.front(), i, count),
                                               fs::file_size(record_path(holders.front(), i, count)));
    if (!record_bytes) continue;
    const Json record = Json::parse(*record_bytes);
    const std::string sample = index_name(i, count);
    struct Copy {
      std::string name;      // relative to the dataset directory
      std::uint64_t bytes;
      std::string hash;      // the record's fnv1a64; empty for the record itself
    };
    std::vector<Copy> copies;
    for (const auto& [kind, file] : record.at("files").items()) {
      if (file.get<std::string>() != sample_file_name(kind, sample))
        throw core::ValidationError({"dataset merge: " + holders.front().string() + ": the record of sample " + sample +
                                     " names " + scene::show(file) + ", not a file of its own"});
      const auto& check = record.at("checks").at(kind);
      copies.push_back({file.get<std::string>(), check.at("bytes").get<std::uint64_t>(),
                        check.at("fnv1a64").get<std::string>()});
    }
    // The record itself last: the mark of a complete sample.
    copies.push_back({(fs::path("records") / (sample + ".json")).string(), record_bytes->size(), ""});
    // Under the output sample's lock, as a run renders it: a run on the output at the same
    // time waits for the merge's sample, or the merge for the run's, and neither removes the
    // other's files in flight.
    if (!locks) locks.emplace(output / "dataset.json");
    locks->lock_waiting(i);
    if (sample_complete(output, i, count, kinds)) {
      locks->unlock(i);
      continue;
    }
    remove_leftovers(output, kinds, sample);  // a killed merge's or run's, as a run does
    for (const auto& [name, size, hash] : copies) {
      // The bytes copied are the bytes checked: read once, held against the record's hash
      // (and the record against the record parsed above).
      const auto bytes = read_sample_file(holders.front() / name, size);
      if (!bytes || (hash.empty() ? *bytes != *record_bytes : content_hash(*bytes) != hash))
        throw core::ValidationError({"dataset merge: " + (holders.front() / name).string() + " changed while merged"});
      for (std::size_t h = 1; h < holders.size(); ++h)
        if (read_sample_file(holders[h] / name, size) != bytes)
          throw core::ValidationError({"dataset merge: " + name + " differs between " + holders.front().string() +
                                       " and " + holders[h].string()});
      if (fs::weakly_canonical(holders.front() / name) == fs::weakly_canonical(output / name)) continue;
      io::write_text_atomically(io::WriteTarget::in_own_directory(output / name), *bytes);
    }
    locks->unlock(i);
  }
  write_manifest_if_complete(output, count);
  return missing_samples(output, count, kinds);
}

}  // namespace eyeray::pipeline
