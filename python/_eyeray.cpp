// The Python extension behind `import eyeray` (pybind11; docs/python.md): scenes go in as JSON
// text (the same document as a scene file, so the same names, units and checks), images come
// out as numpy arrays and the ground truth as the truth file's JSON. The package's Scene class
// (python/eyeray/__init__.py) gives the fields as attributes.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <optional>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/exchange/truth_json.hpp"
#include "eyeray/pipeline/render_job.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/sensor/sensor.hpp"

namespace py = pybind11;
using eyeray::scene::Json;

namespace {

/// The scene's description from its JSON text; problems raise the package's SceneError
/// (a ValueError) carrying every message.
eyeray::scene::SceneDescription describe(const std::string& text, const std::string& base_directory) {
  Json document;
  try {
    document = Json::parse(text);
  } catch (const Json::exception& e) {
    throw eyeray::core::ValidationError({std::string("the scene is not valid JSON: ") + e.what()});
  }
  return eyeray::scene::parse_scene(document, base_directory.empty() ? "." : base_directory);
}

template <typename T>
py::array_t<T> image(const std::vector<T>& values, int width, int height) {
  py::array_t<T> a({height, width});
  std::copy(values.begin(), values.end(), a.mutable_data());
  return a;
}

py::array_t<float> image(const std::vector<float>& values, int width, int height) {
  py::array_t<float> a({height, width});
  std::copy(values.begin(), values.end(), a.mutable_data());
  return a;
}

std::optional<tbb::global_control> pool(std::optional<int> threads) {
  if (!threads) return std::nullopt;
  if (*threads < 1 || *threads > 1024) throw py::value_error("threads = " + std::to_string(*threads) + ": must be in [1, 1024]");
  return std::make_optional<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                 static_cast<std::size_t>(*threads));
}

py::dict render(const std::string& text, const std::string& base_directory, std::optional<int> threads) {
  const auto description = describe(text, base_directory);
  std::vector<float> radiance;
  std::vector<std::uint8_t> image8, labels, eyes;
  std::vector<std::vector<float>> coverage;
  std::vector<float> glint;
  std::optional<std::vector<std::uint16_t>> sensor_dn;
  double exposure_ms = 0.0;
  std::string truth_text;
  int width = 0, height = 0;
  {
    // The work without the GIL: Python threads may run meanwhile.
    py::gil_scoped_release release;
    const auto control = pool(threads);
    const auto scene = eyeray::scene::build_scene(description);
    const eyeray::pipeline::SceneRenderer renderer(description, scene);
    const auto& truth_scene = renderer.truth_scene();
    truth_text = eyeray::pipeline::truth_document(description, scene).dump();
    width = truth_scene.camera.intrinsics().width_px;
    height = truth_scene.camera.intrinsics().height_px;
    radiance = renderer.render();
    for (const auto v : eyeray::pipeline::quantise(radiance, scene.white_radiance, 8)) image8.push_back(static_cast<std::uint8_t>(v));
    std::optional<eyeray::render::RayTracer> still;
    if (renderer.motion()) still.emplace(eyeray::scene::scene_eyes(truth_scene), truth_scene.leds, truth_scene.face);
    const auto cov = eyeray::render::render_coverage(truth_scene.camera, still ? *still : renderer.tracer(),
                                                     scene.eye.geometry().cornea_refractive_index, {},
                                                     scene.render.coverage_samples_per_axis);
    labels = cov.label;
    eyes = cov.eye;
    for (const auto& plane : cov.coverage) coverage.push_back(plane);
    glint = cov.glint;
    if (description.sensor) {
      const eyeray::sensor::Sensor s(*description.sensor, scene.camera);
      exposure_ms = s.auto_exposure_ms(radiance);
      sensor_dn = s.expose(radiance, exposure_ms, scene.render.image_index);
    }
  }
  py::dict out;
  out["radiance"] = image(radiance, width, height);
  out["image"] = image(image8, width, height);
  out["labels"] = image(labels, width, height);
  out["eyes"] = image(eyes, width, height);
  py::dict planes;
  for (int l = 0; l < eyeray::render::label_count; ++l)
    planes[eyeray::render::label_name(static_cast<eyeray::render::Label>(l))] = image(coverage[static_cast<std::size_t>(l)], width, height);
  planes["glint"] = image(glint, width, height);
  out["coverage"] = planes;
  out["sensor"] = sensor_dn ? py::object(image(*sensor_dn, width, height)) : py::none();
  out["exposure_ms"] = sensor_dn ? py::object(py::float_(exposure_ms)) : py::none();
  out["truth"] = truth_text;
  return out;
}

std::string truth(const std::string& text, const std::string& base_directory) {
  const auto description = describe(text, base_directory);
  py::gil_scoped_release release;
  return eyeray::pipeline::truth_document(description, eyeray::scene::build_scene(description)).dump();
}

/// The parser's checks alone (names, types, ranges, consistency), without building: what
/// every assignment runs.
void check(const std::string& text, const std::string& base_directory) {
  describe(text, base_directory);
}

void validate(const std::string& text, const std::string& base_directory) {
  const auto description = describe(text, base_directory);
  py::gil_scoped_release release;
  eyeray::scene::build_scene(description);
  eyeray::pipeline::validate_motion(description);
}

py::dict read_exr(const std::string& path) {
  const auto exr = eyeray::io::read_exr(path);
  py::dict planes;
  for (const auto& [name, values] : exr.planes) planes[py::str(name)] = image(values, exr.width, exr.height);
  return planes;
}

/// Writes a 2-D uint8 or uint16 array as a grey PNG (8 or 16 bits), atomically.
void write_png(const std::string& path, py::array image) {
  if (image.ndim() != 2) throw py::value_error("write_png: the image must be 2-D (rows, columns)");
  const int height = static_cast<int>(image.shape(0)), width = static_cast<int>(image.shape(1));
  std::vector<std::uint16_t> pixels(static_cast<std::size_t>(width) * height);
  int bits = 8;
  if (py::isinstance<py::array_t<std::uint8_t>>(image)) {
    const auto a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(image);
    std::copy(a.data(), a.data() + pixels.size(), pixels.begin());
  } else if (py::isinstance<py::array_t<std::uint16_t>>(image)) {
    const auto a = py::array_t<std::uint16_t, py::array::c_style | py::array::forcecast>::ensure(image);
    std::copy(a.data(), a.data() + pixels.size(), pixels.begin());
    bits = 16;
  } else {
    throw py::value_error("write_png: the image must be uint8 or uint16");
  }
  eyeray::io::write_png_gray(path, width, height, bits, pixels);
}

py::array_t<std::uint16_t> read_png(const std::string& path) {
  const auto png = eyeray::io::read_png_gray(path);
  return image(png.pixels, png.width, png.height);
}

}  // namespace

PYBIND11_MODULE(_eyeray, m) {
  m.doc() = "eyeray's native core: render, truth and validate a scene given as JSON text (docs/python.md)";
  m.attr("version") = EYERAY_VERSION;
  // Refusals carry every message, as the command line prints them.
  static py::exception<eyeray::core::ValidationError> scene_error(m, "SceneError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const eyeray::core::ValidationError& e) {
      py::list messages;
      for (const auto& message : e.messages()) messages.append(message);
      PyErr_SetObject(scene_error.ptr(), messages.ptr());
    } catch (const eyeray::core::GeometryError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.def("render", &render, py::arg("scene_json"), py::arg("base_directory") = ".", py::arg("threads") = std::nullopt,
        "Renders a scene: radiance, 8-bit image, labels, eyes, coverage planes, the sensor frame (or None) and the "
        "truth file's JSON text.");
  m.def("truth", &truth, py::arg("scene_json"), py::arg("base_directory") = ".", "The truth file's JSON text.");
  m.def("validate", &validate, py::arg("scene_json"), py::arg("base_directory") = ".",
        "Checks a scene as the command line does (SceneError with every message).");
  m.def("check", &check, py::arg("scene_json"), py::arg("base_directory") = ".",
        "The scene parser's checks alone, without building the scene (SceneError with every message).");
  m.def("read_exr", &read_exr, py::arg("path"), "The planes of an EXR file eyeray wrote, as float32 arrays.");
  m.def("read_png", &read_png, py::arg("path"), "A grey PNG as a uint16 array.");
  m.def("write_png", &write_png, py::arg("path"), py::arg("image"), "Writes a uint8 or uint16 2-D array as a grey PNG.");
}
