// The render job (see render_job.hpp): truth, radiance, labels, coverage, depth, normals and
// the overlay, written into one directory.
#include "eyeray/pipeline/render_job.hpp"

#include <chrono>
#include <cmath>
#include <fstream>

#include "eyeray/exchange/truth_json.hpp"
#include "eyeray/io/atomic_file.hpp"
#include "eyeray/io/exr.hpp"
#include "eyeray/io/png.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/sensor/sensor.hpp"

namespace eyeray::pipeline {
namespace {

/// The sclera's medium as used (its absorption derived when not given), or null when off.
nlohmann::json sclera_scattering_json(const render::MaterialParameters& materials) {
  const auto& p = materials.sclera_scattering;
  if (!p.enabled) return nullptr;
  const render::ScatteringMedium m = render::sclera_medium(materials);
  return {{"reduced_scattering_per_mm", p.reduced_scattering_per_mm},
          {"absorption_per_mm", m.absorption_per_mm},
          {"absorption_derived_from_sclera_albedo", !p.absorption_per_mm.has_value()},
          {"scattering_per_mm", m.scattering_per_mm},
          {"anisotropy", p.anisotropy},
          {"index", p.index},
          {"thickness_mm", p.thickness_mm},
          {"transport_mean_free_path_mm", 1.0 / (m.absorption_per_mm + p.reduced_scattering_per_mm)}};
}


using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Canvas {
  int width, height;
  std::vector<std::uint8_t> rgb;
  void plot(double x, double y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    const long ix = std::lround(x), iy = std::lround(y);
    if (ix < 0 || iy < 0 || ix >= width || iy >= height) return;
    const std::size_t k = 3 * (static_cast<std::size_t>(iy) * width + ix);
    rgb[k] = r;
    rgb[k + 1] = g;
    rgb[k + 2] = b;
  }
  void ellipse(const truth::Ellipse& e, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    // Dense enough for steps below half a pixel along the perimeter.
    const int steps = std::max(64, static_cast<int>(8.0 * core::pi * e.semi_major));
    for (int i = 0; i < steps; ++i) {
      const core::Vec2 p = e.point_at(2.0 * core::pi * i / steps);
      plot(p.x(), p.y(), r, g, b);
    }
  }
};

}  // namespace

std::vector<std::uint16_t> quantise(std::span<const float> radiance, double white_radiance, int bits) {
  const double full = static_cast<double>((1u << bits) - 1u);
  std::vector<std::uint16_t> out(radiance.size());
  for (std::size_t i = 0; i < radiance.size(); ++i) {
    const double v = std::clamp(static_cast<double>(radiance[i]) / white_radiance, 0.0, 1.0);
    out[i] = static_cast<std::uint16_t>(std::lround(v * full));
  }
  return out;
}

namespace {
void draw_truth(Canvas& c, const truth::GroundTruth& truth) {
  if (truth.iris.ellipse) c.ellipse(truth.iris.ellipse->ellipse, 60, 110, 255);
  if (truth.pupil.ellipse) c.ellipse(truth.pupil.ellipse->ellipse, 0, 230, 0);
  for (const auto& p : truth.pupil.points)
    if (p.valid && p.p_img) c.plot(p.p_img->x(), p.p_img->y(), 255, 40, 40);
  for (const auto& g : truth.glints) {
    if (!g.visible || !g.p_img) continue;
    for (int d = -4; d <= 4; ++d) {
      if (std::abs(d) < 2) continue;  // leave the glint's centre itself visible
      c.plot(g.p_img->x() + d, g.p_img->y(), 0, 230, 230);
      c.plot(g.p_img->x(), g.p_img->y() + d, 0, 230, 230);
    }
  }
}

}  // namespace

std::vector<std::uint8_t> draw_overlay(std::span<const std::uint16_t> gray8, int width, int height,
                                       const truth::GroundTruth& truth, const truth::GroundTruth* second) {
  Canvas c{width, height, std::vector<std::uint8_t>(3 * gray8.size())};
  for (std::size_t i = 0; i < gray8.size(); ++i)
    c.rgb[3 * i] = c.rgb[3 * i + 1] = c.rgb[3 * i + 2] = static_cast<std::uint8_t>(gray8[i]);
  draw_truth(c, truth);
  if (second) draw_truth(c, *second);
  return std::move(c.rgb);
}

SensorFrameReport write_sensor_frame(const sensor::SensorParameters& params, const model::Camera& camera,
                                     const std::vector<float>& radiance, std::uint64_t image_index,
                                     const io::WriteTarget& png) {
  const sensor::Sensor s(params, camera);
  SensorFrameReport r;
  r.exposure_ms = s.auto_exposure_ms(radiance);
  const auto dn = s.expose(radiance, r.exposure_ms, image_index);
  double sum = 0.0;
  std::size_t saturated = 0;
  for (const auto v : dn) {
    sum += v;
    saturated += v >= s.saturation_dn();
  }
  r.mean_dn = sum / static_cast<double>(dn.size());
  r.saturated_fraction = static_cast<double>(saturated) / static_cast<double>(dn.size());
  r.photons_per_radiance_centre = s.photons_per_radiance(s.width() / 2, s.height() / 2) * r.exposure_ms / params.exposure_ms;
  r.bits = params.adc_bits > 8 ? 16 : 8;
  r.working_f_number = s.working_f_number();
  r.psf_radius_px = s.psf().radius_px;
  r.psf_captured_energy = s.psf().captured_energy;
  io::write_png_gray(png, s.width(), s.height(), r.bits, dn);
  return r;
}

nlohmann::json sensor_json(const sensor::SensorParameters& p, const SensorFrameReport& frame) {
  nlohmann::json j = {{"preset", p.preset},
                      {"exposure_ms", frame.exposure_ms},
                      {"auto_exposure_target_dn", p.auto_exposure_target_dn ? nlohmann::json(*p.auto_exposure_target_dn) : nlohmann::json(nullptr)},
                      {"wavelength_nm", p.wavelength_nm},
                      {"quantum_efficiency", p.quantum_efficiency},
                      {"lens_transmittance", p.lens_transmittance},
                      {"dark_current_e_per_s", p.dark_current_e_per_s},
                      {"read_noise_e", p.read_noise_e},
                      {"dsnu_e", p.dsnu_e},
                      {"prnu", p.prnu},
                      {"row_noise_e", p.row_noise_e},
                      {"full_well_e", p.full_well_e},
                      {"gain_dn_per_e", p.gain_dn_per_e},
                      {"black_level_dn", p.black_level_dn},
                      {"adc_bits", p.adc_bits},
                      {"png_bits", frame.bits},
                      {"vignetting", p.vignetting},
                      {"camera_seed", p.camera_seed},
                      {"noise_seed", p.noise_seed},
                      {"working_f_number", frame.working_f_number},
                      {"psf",
                       {{"enabled", p.psf_enabled},
                        {"aberration_sigma_um", p.psf_aberration_sigma_um},
                        {"encircled_energy", p.psf_encircled_energy},
                        {"kernel_radius_px", frame.psf_radius_px},
                        {"captured_energy", frame.psf_captured_energy}}},
                      {"bloom_fraction", p.bloom_fraction},
                      {"photons_per_radiance_centre", frame.photons_per_radiance_centre},
                      {"mean_dn", frame.mean_dn},
                      {"saturated_fraction", frame.saturated_fraction}};
  return j;
}

RenderJobReport run_render_job(const scene::SceneDescription& description, const scene::Scene& scene,
                               const RenderJobOptions& options) {
  const auto t0 = Clock::now();
  const RenderOutputs outputs = RenderOutputs::render_job(description.sensor.has_value());
  check_render_memory(estimate_render_memory(description, scene, outputs), outputs,
                      options.available_memory.value_or(available_memory()));
  RenderJobReport report;
  const auto& dir = options.output_directory;
  std::filesystem::create_directories(dir);
  // render.json marks a complete set: remove an old one first, so that a run that fails
  // half-way never leaves a directory that looks complete.
  std::filesystem::remove(dir / "render.json");
  const int width = scene.camera.intrinsics().width_px, height = scene.camera.intrinsics().height_px;
  auto add = [&](const std::string& name) {
    report.files.push_back(dir / name);
    return dir / name;
  };

  // A scene in motion renders over its exposure; its truth and its label, coverage, depth and
  // normal images are of the still scene at the frame's mid-point (its own tracer).
  const SceneRenderer renderer(description, scene);
  const scene::Scene& truth_scene = renderer.truth_scene();
  const truth::GroundTruth truth = scene::scene_ground_truth(truth_scene);
  std::optional<truth::GroundTruth> second_truth;
  if (truth_scene.second_eye) second_truth = scene::scene_ground_truth(truth_scene, 1);
  nlohmann::json truth_json =
      exchange::truth_to_json(truth_scene, description.eye_preset, truth, second_truth ? &*second_truth : nullptr);
  if (renderer.motion()) truth_json["motion"] = motion_truth_document(*renderer.motion(), truth_scene);
  io::write_text_atomically(add("truth.json"), truth_json.dump(2) + "\n");

  const render::Integrator& integrator = renderer.integrator();
  const auto t_radiance = Clock::now();
  const std::vector<float> radiance = renderer.render(options.progress);
  report.radiance_seconds = seconds_since(t_radiance);
  std::optional<render::RayTracer> still_tracer;
  if (renderer.motion()) still_tracer.emplace(scene::scene_eyes(truth_scene), truth_scene.leds, truth_scene.face);
  const render::RayTracer& tracer = still_tracer ? *still_tracer : renderer.tracer();

  // Each image's buffers live only while its files are written, so that the peak memory is
  // the radiance and one image's (render_memory.cpp estimates it from this order).
  const auto t_aux = Clock::now();
  io::write_exr(add("radiance.exr"), width, height, {{"Y", radiance}});
  {
    const auto dn8 = quantise(radiance, scene.white_radiance, 8);
    io::write_png_gray(add("image.png"), width, height, 8, dn8);
    io::write_png_rgb(add("overlay.png"), width, height,
                      draw_overlay(dn8, width, height, truth, second_truth ? &*second_truth : nullptr));
  }
  io::write_png_gray(add("image16.png"), width, height, 16, quantise(radiance, scene.white_radiance, 16));
  std::optional<SensorFrameReport> sensor_frame;
  if (description.sensor)
    sensor_frame = write_sensor_frame(*description.sensor, scene.camera, radiance, scene.render.image_index, add("sensor.png"));

  {
    const render::CoverageImage coverage =
        render::render_coverage(truth_scene.camera, tracer, scene.eye.geometry().cornea_refractive_index, {},
                                scene.render.coverage_samples_per_axis);
    io::write_png_gray(add("labels.png"), width, height, 8,
                       std::vector<std::uint16_t>(coverage.label.begin(), coverage.label.end()));
    io::write_png_gray(add("eyes.png"), width, height, 8, std::vector<std::uint16_t>(coverage.eye.begin(), coverage.eye.end()));
    std::vector<io::ExrPlane> planes;
    std::vector<std::string> names;
    for (int l = 0; l < render::label_count; ++l)
      names.push_back(std::string("coverage.") + render::label_name(static_cast<render::Label>(l)));
    for (int l = 0; l < render::label_count; ++l) planes.push_back({names[l], coverage.coverage[l]});
    planes.push_back({"coverage.glint", coverage.glint});
    io::write_exr(add("coverage.exr"), width, height, planes);
  }
  {
    const render::GeometryImages geometry = render::render_geometry(scene.camera, tracer);
    io::write_exr(add("depth.exr"), width, height, {{"Z", geometry.depth_mm}});
    io::write_exr(add("normals.exr"), width, height,
                  {{"N.X", geometry.normal_x}, {"N.Y", geometry.normal_y}, {"N.Z", geometry.normal_z}});
  }
  report.auxiliary_seconds = seconds_since(t_aux);
  report.total_seconds = seconds_since(t0);

  // render.json last: what was rendered, with which settings, and how long it took.
  const auto& rs = scene.render;
  nlohmann::json meta = {
      {"schema", "eyeray.render/1"},
      {"eyeray_version", EYERAY_VERSION},
      {"scene_file", options.scene_file},
      {"width_px", width},
      {"height_px", height},
      {"samples_per_pixel", rs.samples_per_pixel},
      {"shading_samples_per_pixel", integrator.shading_samples()},
      {"first_bounce_branches", integrator.first_bounce_branches_in_effect()},
      {"first_bounce_light_branches", integrator.first_bounce_light_branches_in_effect()},
      {"direct_light_every_sample", rs.direct_light_every_sample},
      {"iris_direct_light_every_sample", rs.iris_direct_light_every_sample},
      {"seed", rs.seed},
      {"image_index", rs.image_index},
      {"max_bounces", rs.max_bounces},
      {"depth_of_field", rs.depth_of_field && scene.camera.parameters().f_number > 0.0},
      {"environment",
       {{"zenith_radiance", rs.environment.zenith_radiance},
        {"nadir_radiance", rs.environment.nadir_radiance},
        {"up", rs.environment.up_world}}},
      {"coverage_samples_per_axis", rs.coverage_samples_per_axis},
      {"white_radiance", scene.white_radiance},
      {"radiance_unit", "mW / (sr mm^2)"},
      {"materials",
       {{"tear_film_index", scene.materials.tear_film_index},
        {"sclera_albedo", scene.materials.sclera_albedo},
        {"sclera_scattering", sclera_scattering_json(scene.materials)},
        {"iris_albedo", scene.materials.iris_albedo},
        {"iris_melanin", scene.materials.iris_melanin ? nlohmann::json(*scene.materials.iris_melanin) : nlohmann::json(nullptr)},
        {"fundus_reflectance", scene.materials.fundus_reflectance},
        {"accommodation_dioptres", scene.materials.accommodation_dioptres},
        {"fundus_blur_deg", scene.materials.fundus_blur_deg},
        {"skin_albedo", scene.materials.skin_albedo},
        {"eyelash_albedo", scene.materials.eyelash_albedo},
        {"skin_detail",
         {{"pore_depth_mm", scene.materials.skin_detail.pore_depth_mm},
          {"pore_size_mm", scene.materials.skin_detail.pore_size_mm},
          {"line_depth_mm", scene.materials.skin_detail.line_depth_mm},
          {"line_spacing_mm", scene.materials.skin_detail.line_spacing_mm},
          {"seed", scene.materials.skin_detail.seed}}},
        {"iris_texture", scene.materials.iris_texture},
        {"iris_texture_seed", scene.materials.iris_texture_seed},
        // The relief in effect (off for an image texture).
        {"iris_relief", scene.materials.iris_relief && scene.materials.iris_relief_mm > 0.0},
        {"iris_relief_mm", scene.materials.iris_relief_mm},
        // A frontal image's radii and pupil centre as used (given or detected), the sclera image's scale and centre.
        {"iris_image_layout", scene.materials.iris_image_layout},
        {"iris_image_pupil_radius_px", scene.materials.iris_image_layout == "frontal"
                                           ? nlohmann::json(scene.materials.iris_image_pupil_radius_px)
                                           : nlohmann::json(nullptr)},
        {"iris_image_iris_radius_px", scene.materials.iris_image_layout == "frontal"
                                          ? nlohmann::json(scene.materials.iris_image_iris_radius_px)
                                          : nlohmann::json(nullptr)},
        {"iris_image_centre_px", scene.materials.iris_image_layout == "frontal" && scene.materials.iris_image_centre_px
                                     ? nlohmann::json(*scene.materials.iris_image_centre_px)
                                     : nlohmann::json(nullptr)},
        {"sclera_image_centre_px", !scene.materials.sclera_image.empty() && scene.materials.sclera_image_centre_px
                                       ? nlohmann::json(*scene.materials.sclera_image_centre_px)
                                       : nlohmann::json(nullptr)},
        {"sclera_image_iris_radius_px", scene.materials.sclera_image.empty()
                                            ? nlohmann::json(nullptr)
                                            : nlohmann::json(scene.materials.sclera_image_iris_radius_px)}}},
      {"labels", [] {
         nlohmann::json l = nlohmann::json::object();
         for (int i = 0; i <= static_cast<int>(render::Label::glint); ++i)
           l[render::label_name(static_cast<render::Label>(i))] = i;
         return l;
       }()},
      {"eyes", {{"none", 0}, {"first", 1}, {"second", 2}}},
      {"sensor", sensor_frame ? sensor_json(*description.sensor, *sensor_frame) : nlohmann::json(nullptr)},
      {"motion", renderer.motion()
                     ? nlohmann::json{{"shutter", renderer.motion()->row_time_ms() > 0.0 ? "rolling" : "global"},
                                      {"exposure_ms", renderer.motion()->exposure_ms()},
                                      {"row_time_ms", renderer.motion()->row_time_ms()},
                                      {"span_ms", renderer.motion()->span_ms()},
                                      {"face_keys", renderer.motion()->key_times_ms().size()},
                                      {"still_images_at_ms", renderer.motion()->frame_mid_ms()}}
                     : nlohmann::json(nullptr)},
      {"threads", options.threads},
      {"timing_s", {{"radiance", report.radiance_seconds}, {"auxiliary", report.auxiliary_seconds},
                    {"total", seconds_since(t0)}}}};
  io::write_text_atomically(add("render.json"), meta.dump(2) + "\n");
  return report;
}

}  // namespace eyeray::pipeline
