// The peak memory of a render and the memory available (see render_memory.hpp). The
// per-pixel sizes are those of the buffers allocated in render_job.cpp (and dataset.cpp's
// render_sample), render/integrator.cpp, render/coverage.cpp, sensor/sensor.cpp and io's
// writers, in the order they live; the constants that are not sizes (how far the files
// compress, how many copies of an encoded file are resident while it is written, the scene's
// own bytes) were measured with heaptrack and /usr/bin/time on renders of the examples
// (docs/rendering.md#memory).
#include "eyeray/pipeline/render_memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>

#include "eyeray/core/errors.hpp"
#include "eyeray/render/iris_relief.hpp"
#include "eyeray/render/surfaces.hpp"
#include "eyeray/scene/json_reader.hpp"

namespace eyeray::pipeline {
namespace {

// ---- per pixel --------------------------------------------------------------------------

constexpr double radiance_bytes = sizeof(float);  // Integrator::render's image, kept to the end
constexpr double quantised_bytes = sizeof(std::uint16_t);  // quantise()'s values
constexpr double rgb_bytes = 3.0;                  // the overlay, and io's copy of it
/// render_coverage: a float per label and the glint's, a byte each for the label and the eye.
constexpr double coverage_bytes = (render::label_count + 1) * sizeof(float) + 2.0;
constexpr double coverage_exr_bytes = (render::label_count + 1) * sizeof(float);
constexpr double geometry_bytes = 4 * sizeof(float);  // render_geometry: depth and the normal
/// sensor::Sensor's maps: photons per radiance (double), PRNU and DSNU (float).
constexpr double sensor_map_bytes = sizeof(double) + 2 * sizeof(float);
/// sensor::Sensor::expose's buffers at their peak, in the PSF's convolution: the mean photons,
/// their copy padded at the edges (by the kernel's radius, left out here) and their blur; after
/// it the charge and the read noise (two doubles), then the digital numbers and the PNG's rows
/// (2 + 2 bytes), all below the peak.
constexpr double sensor_expose_bytes = 3 * sizeof(double);

/// An encoded file (PNG or EXR) is resident about four times while it is written: the
/// encoder's growing buffer (up to twice the file while it grows), a copy of it, and the atomic
/// writer's own stream (measured: 3.7 times the normals' EXR).
constexpr double encoded_copies = 4.0;
/// How far the files compress (their size over the raw bytes): 32-bit floats of surfaces
/// (radiance, depth, normals) by ZIP to some 0.6-0.7 where the eye fills the image (less with
/// background); the coverage planes, labels and eye ids (runs of 0 and 1) to about 0.002-0.01,
/// taken as 0.02; 8- and 16-bit images of a render, noisy, as not compressed at all.
constexpr double float_fraction = 0.7;
constexpr double sparse_fraction = 0.02;
constexpr double png_fraction = 1.0;

double encoding(double raw_bytes, double fraction) { return encoded_copies * fraction * raw_bytes; }

// ---- per scene --------------------------------------------------------------------------

/// The process itself (code, libraries, Embree's device, TBB) and a bare eye's scene
/// (measured: 16.3 MB resident for a 16 x 12 render of examples/minimal.json).
constexpr double process_bytes = 16.0e6;
/// Per triangle, vertex and hair control point of the face, in every copy a still render
/// holds (the scene's meshes, Embree's buffers and BVH, the truth's index, the parser's), fitted
/// to 16 x 12 renders of examples/near-eye-lids.json, near-eye-face.json and remote-head.json
/// (12.6, 34.1 and 130 MB above a bare eye's for 27 000, 72 000 and 242 000 triangles).
constexpr double triangle_bytes = 350.0, vertex_bytes = 300.0, hair_point_bytes = 200.0;
/// What each further key pose of a motion (and its mid-point's scene) adds: the meshes'
/// vertices and triangles again, and a vertex buffer in Embree (fitted to
/// examples/saccade-blur.json: 35 MB more than the still scene for 8 keys).
constexpr double key_triangle_bytes = 27.0, key_vertex_bytes = 55.0, key_hair_point_bytes = 40.0;

}  // namespace

RenderOutputs RenderOutputs::render_job(bool sensor) {
  RenderOutputs o;
  o.sensor = sensor;
  return o;
}

RenderOutputs RenderOutputs::dataset(const std::vector<std::string>& files) {
  auto has = [&](const char* kind) { return std::find(files.begin(), files.end(), kind) != files.end(); };
  RenderOutputs o;
  o.radiance = has("radiance");
  o.image = has("image");
  o.image16 = has("image16");
  o.sensor = has("sensor");
  o.labels = has("labels");
  o.overlay = o.eyes = o.coverage = o.depth = o.normals = false;
  return o;
}

std::vector<std::string> RenderOutputs::names() const {
  std::vector<std::string> out;
  for (const auto& [on, name] :
       {std::pair{radiance, "radiance.exr"}, std::pair{image, "image.png"}, std::pair{overlay, "overlay.png"},
        std::pair{image16, "image16.png"}, std::pair{sensor, "sensor.png"}, std::pair{labels, "labels.png"},
        std::pair{eyes, "eyes.png"}, std::pair{coverage, "coverage.exr"}, std::pair{depth, "depth.exr"},
        std::pair{normals, "normals.exr"}})
    if (on) out.emplace_back(name);
  return out;
}

std::vector<MemoryPhase> memory_phases(const RenderOutputs& o) {
  // The radiance lives throughout; each phase adds what lives while its file is written.
  const double r = radiance_bytes;
  std::vector<MemoryPhase> phases{{"rendering", r, 0.0}};
  if (o.radiance) phases.push_back({"radiance.exr", r, encoding(sizeof(float), float_fraction)});
  // image.png and the overlay share the 8-bit values; each PNG is encoded from rows of bytes.
  if (o.image) phases.push_back({"image.png", r + quantised_bytes + 1.0, encoding(1.0, png_fraction)});
  if (o.overlay) phases.push_back({"overlay.png", r + quantised_bytes + 2 * rgb_bytes, encoding(rgb_bytes, png_fraction)});
  if (o.image16) phases.push_back({"image16.png", r + 2 * quantised_bytes, encoding(2.0, png_fraction)});
  // The sensor's maps and its exposure's buffers (their peak is above the digital numbers and
  // their rows, 16 bits above an 8-bit ADC).
  if (o.sensor) phases.push_back({"sensor.png", r + sensor_map_bytes + sensor_expose_bytes, encoding(2.0, png_fraction)});
  // The labels and eye ids are widened to 16 bits for the PNG writer, then encoded from bytes.
  const double with_coverage = r + coverage_bytes;
  if (o.labels) phases.push_back({"labels.png", with_coverage + quantised_bytes + 1.0, encoding(1.0, sparse_fraction)});
  if (o.eyes) phases.push_back({"eyes.png", with_coverage + quantised_bytes + 1.0, encoding(1.0, sparse_fraction)});
  if (o.coverage) phases.push_back({"coverage.exr", with_coverage, encoding(coverage_exr_bytes, sparse_fraction)});
  const double with_geometry = r + geometry_bytes;
  if (o.depth) phases.push_back({"depth.exr", with_geometry, encoding(sizeof(float), float_fraction)});
  if (o.normals) phases.push_back({"normals.exr", with_geometry, encoding(3 * sizeof(float), float_fraction)});
  return phases;
}

std::uint64_t MemoryEstimate::total_bytes() const {
  return scene_bytes + static_cast<std::uint64_t>(std::ceil(bytes_per_pixel * static_cast<double>(pixels())));
}

MemoryEstimate estimate_render_memory(const scene::SceneDescription& description, const scene::Scene& scene,
                                      const RenderOutputs& outputs, std::size_t descriptions_held) {
  MemoryEstimate e;
  e.width_px = scene.camera.intrinsics().width_px;
  e.height_px = scene.camera.intrinsics().height_px;
  for (const auto& phase : memory_phases(outputs))
    if (phase.bytes() > e.bytes_per_pixel) {
      e.bytes_per_pixel = phase.bytes();
      e.peak_phase = phase.file;
    }
  // A motion holds the face at each key and at the frame's mid-point besides the scene.
  const double keys = description.motion ? scene::SceneMotion(description).key_times_ms().size() + 1.0 : 0.0;
  double face = 0.0;
  for (const auto& mesh : scene.face.meshes) {
    const auto triangles = static_cast<double>(mesh.triangles.size()), vertices = static_cast<double>(mesh.positions.size());
    face += (triangle_bytes + keys * key_triangle_bytes) * triangles + (vertex_bytes + keys * key_vertex_bytes) * vertices;
  }
  for (const auto& hair : scene.face.hairs)
    face += (hair_point_bytes + keys * key_hair_point_bytes) * static_cast<double>(hair.points.size());
  // The iris and sclera images (floats) in the description, the scene, the integrator and each eye's
  // texture, and in each key of a motion; and in every further description held.
  const double iris = sizeof(float) * static_cast<double>(description.materials.iris_image.size() +
                                                           description.materials.sclera_image.size());
  const double iris_copies = 3.0 + (scene.second_eye ? 2.0 : 1.0) + keys + static_cast<double>(descriptions_held);
  // The iris relief's table of heights, one per eye with a procedural iris (iris_relief.hpp).
  const auto& m = description.materials;
  const bool relief = m.iris_relief && m.iris_relief_mm > 0.0 && m.iris_texture != "image";
  const double relief_bytes = relief ? (scene.second_eye ? 2.0 : 1.0) * static_cast<double>(render::IrisRelief::table_bytes) : 0.0;
  e.scene_bytes = static_cast<std::uint64_t>(process_bytes + face + iris_copies * iris + relief_bytes);
  return e;
}

namespace {

/// A limit in bytes read from a cgroup file ("max", or a number); nullopt when absent.
std::optional<std::uint64_t> cgroup_limit(const std::string& file) {
  std::ifstream in(file);
  std::string text;
  if (!(in >> text) || text == "max") return std::nullopt;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  // cgroup v1 writes "no limit" as the largest page-aligned 63-bit number.
  if (end == text.c_str() || v >= (1ull << 62)) return std::nullopt;
  return v;
}

}  // namespace

AvailableMemory available_memory() {
  AvailableMemory a;
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  a.bytes = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page)
                                  : std::numeric_limits<std::uint64_t>::max();
  a.source = "physical memory";
  auto take = [&](std::optional<std::uint64_t> limit, const std::string& source) {
    if (limit && *limit < a.bytes) {
      a.bytes = *limit;
      a.source = source;
    }
  };
  // The process's cgroups, from /proc/self/cgroup: "0::/path" (v2), "N:memory:/path" (v1).
  std::ifstream cgroups("/proc/self/cgroup");
  for (std::string line; std::getline(cgroups, line);) {
    const auto first = line.find(':'), second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = line.substr(first + 1, second - first - 1);
    std::string path = line.substr(second + 1);
    const bool v2 = line.compare(0, first, "0") == 0 && controllers.empty();
    if (!v2 && controllers != "memory") continue;
    const std::string root = v2 ? "/sys/fs/cgroup" : "/sys/fs/cgroup/memory";
    const std::string file = v2 ? "memory.max" : "memory.limit_in_bytes";
    // The cgroup and each ancestor up to the root (a limit anywhere above holds too).
    while (true) {
      take(cgroup_limit(root + path + (path == "/" ? "" : "/") + file), "the cgroup's " + file);
      if (path.empty() || path == "/") break;
      const auto slash = path.rfind('/');
      path = slash == 0 ? "/" : path.substr(0, slash);
    }
  }
  struct rlimit limit {};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
    take(static_cast<std::uint64_t>(limit.rlim_cur), "RLIMIT_AS");
  return a;
}

std::string show_bytes(std::uint64_t bytes) {
  const double b = static_cast<double>(bytes);
  const char* unit = "B";
  double v = b;
  for (const auto& [scale, name] : {std::pair{1e12, "TB"}, std::pair{1e9, "GB"}, std::pair{1e6, "MB"}, std::pair{1e3, "kB"}})
    if (b >= scale) {
      v = b / scale;
      unit = name;
      break;
    }
  char text[32];
  std::snprintf(text, sizeof text, "%.3g %s", v, unit);
  return text;
}

void check_render_memory(const MemoryEstimate& e, const RenderOutputs& outputs, const AvailableMemory& available) {
  if (e.total_bytes() <= available.bytes) return;
  std::string files;
  for (const auto& name : outputs.names()) files += (files.empty() ? "" : ", ") + name;
  char per_pixel[32];
  std::snprintf(per_pixel, sizeof per_pixel, "%.1f", e.bytes_per_pixel);
  throw core::ValidationError(
      {"camera.resolution_px = [" + std::to_string(e.width_px) + ", " + std::to_string(e.height_px) +
       "]: the render needs about " + show_bytes(e.total_bytes()) + " (" + per_pixel + " bytes per pixel at its peak, writing " +
       e.peak_phase + ", and " + show_bytes(e.scene_bytes) + " for the scene), more than the " +
       show_bytes(available.bytes) + " available (" + available.source + "); outputs: " + files +
       ". Render fewer pixels (camera.resolution_px, with the intrinsics scaled)"});
}

}  // namespace eyeray::pipeline
