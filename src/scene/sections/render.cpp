// Scene section `render` and `render.materials` (docs/scene-format.md#render, docs/rendering.md):
// the renderer's settings, the materials at 850 nm, the skin's detail, the iris texture (a
// procedural one or a PNG read as luminance, unwrapped or frontal, its pupil's centre and its
// radii given or detected) and
// the sclera's frontal image; the defaults are render::RenderSettings' and
// render::MaterialParameters'.
#include <algorithm>
#include <cmath>
#include <variant>

#include "eyeray/io/png.hpp"
#include "eyeray/render/frontal_texture.hpp"
#include "sections.hpp"

namespace eyeray::scene::sections {

void parse_render(ObjectReader r, const std::filesystem::path& base_directory, double wavelength_nm,
                  SceneDescription& scene) {
  const SceneDescription defaults;
  render::RenderSettings& rs = scene.render;
  rs.samples_per_pixel = r.integer("samples_per_pixel", defaults.render.samples_per_pixel, 1, 1 << 20);
  rs.shading_samples_per_pixel =
      r.integer("shading_samples_per_pixel", defaults.render.shading_samples_per_pixel, 0, 1 << 20);
  rs.first_bounce_branches = r.integer("first_bounce_branches", defaults.render.first_bounce_branches, 1, 64);
  rs.first_bounce_light_branches =
      r.integer("first_bounce_light_branches", defaults.render.first_bounce_light_branches, 1, 16);
  rs.direct_light_every_sample = r.boolean("direct_light_every_sample", defaults.render.direct_light_every_sample);
  rs.iris_direct_light_every_sample =
      r.boolean("iris_direct_light_every_sample", defaults.render.iris_direct_light_every_sample);
  rs.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<int>(defaults.render.seed), 0, 2147483647));
  rs.image_index = static_cast<std::uint64_t>(r.integer("image_index", static_cast<int>(defaults.render.image_index), 0, 2147483647));
  rs.max_bounces = r.integer("max_bounces", defaults.render.max_bounces, 0, 64);
  rs.depth_of_field = r.boolean("depth_of_field", defaults.render.depth_of_field);
  // The environment: `background_radiance` (uniform) or `environment` (graded), not both.
  const auto background = r.optional_number("background_radiance", {0.0, 1e6});
  if (background) rs.environment.zenith_radiance = rs.environment.nadir_radiance = *background;
  if (r.has("environment")) {
    if (background)
      r.problems().add(r.path_of("environment") + ": not allowed with " + r.path_of("background_radiance") +
                       " (a uniform environment; give one or the other)");
    ObjectReader e = r.object("environment");
    render::Environment& env = rs.environment;
    env.zenith_radiance = e.number("zenith_radiance", env.zenith_radiance, {0.0, 1e6});
    env.nadir_radiance = e.number("nadir_radiance", env.zenith_radiance, {0.0, 1e6});
    const core::Vec3 up = e.vec3("up", core::Vec3(env.up_world[0], env.up_world[1], env.up_world[2]));
    if (!(up.norm() > 1e-9)) {
      e.problems().add(e.path_of("up") + " = " + show_vec3(up) + ": must be a direction (not zero)");
    } else {
      const core::Vec3 u = up.normalized();
      env.up_world = {u.x(), u.y(), u.z()};
    }
    e.finish();
  }
  rs.coverage_samples_per_axis = r.integer("coverage_samples_per_axis", defaults.render.coverage_samples_per_axis, 1, 64);
  // At least 1e-12 mW/(sr mm^2): the PNGs' scale 1 / white stays far inside double's range
  // for every float radiance.
  scene.white_radiance = r.optional_number("white_radiance", {1e-12, 1e9});

  ObjectReader m = r.object("materials");
  render::MaterialParameters& mp = scene.materials;
  // The tear film's index at the render's one wavelength (its dispersion, Cauchy's fit).
  mp.tear_film_index = m.number("tear_film_index", render::tear_film_index_at(wavelength_nm), {1.0, 3.0});
  mp.sclera_albedo = m.number("sclera_albedo", mp.sclera_albedo, {0.0, 1.0});
  {
    // The sclera as a scattering medium (docs/rendering.md): its absorption is given, or
    // derived from sclera_albedo; giving both would contradict.
    ObjectReader ss = m.object("sclera_scattering");
    auto& p = mp.sclera_scattering;
    p.enabled = ss.boolean("enabled", p.enabled);
    p.reduced_scattering_per_mm = ss.number("reduced_scattering_per_mm", p.reduced_scattering_per_mm, {0.0, 1000.0, true});
    p.absorption_per_mm = ss.optional_number("absorption_per_mm", {0.0, 1000.0});
    p.anisotropy = ss.number("anisotropy", p.anisotropy, {-0.95, 0.95});
    p.index = ss.number("index", p.index, {1.0, 3.0});
    p.thickness_mm = ss.number("thickness_mm", p.thickness_mm, {0.0, 100.0, true});
    if (p.enabled && p.absorption_per_mm)
      if (const Json* albedo = m.get("sclera_albedo"))
        m.problems().add(m.path_of("sclera_albedo") + " = " + show(*albedo) + ": not allowed with " +
                         ss.path_of("absorption_per_mm") + " = " + show_number(*p.absorption_per_mm) +
                         " (with the scattering on, the medium's coefficients set the sclera's albedo); give one of them");
    ss.finish();
  }
  mp.iris_albedo = m.number("iris_albedo", mp.iris_albedo, {0.0, 1.0});
  // The iris's pigmentation sets its albedo (docs/rendering.md); an explicit albedo besides it
  // would contradict it.
  mp.iris_melanin = m.optional_number("iris_melanin", {0.0, 1.0});
  if (mp.iris_melanin) {
    if (const Json* albedo = m.get("iris_albedo"))
      m.problems().add(m.path_of("iris_albedo") + " = " + show(*albedo) + ": not allowed with " +
                       m.path_of("iris_melanin") + " = " + show_number(*mp.iris_melanin) + ", which sets it (to " +
                       show_number(render::iris_albedo_of_melanin(*mp.iris_melanin)) + "); give one of them");
    mp.iris_albedo = render::iris_albedo_of_melanin(*mp.iris_melanin);
  }
  // The pupil is the eye's optics and fundus (docs/rendering.md, "The pupil"); the paint
  // disc's albedo of before is refused rather than ignored or added.
  if (const Json* old = m.retired("pupil_albedo"))
    m.problems().add(m.path_of("pupil_albedo") + " = " + show(*old) +
                     ": removed: the pupil is the eye's optics and fundus now; set " + m.path_of("fundus_reflectance") +
                     " (0.12), accommodation_dioptres and fundus_blur_deg instead (a bright pupil needs an LED near "
                     "the camera's axis; docs/rendering.md, \"The pupil\")");
  mp.fundus_reflectance = m.number("fundus_reflectance", mp.fundus_reflectance, {0.0, 1.0});
  mp.accommodation_dioptres = m.number("accommodation_dioptres", mp.accommodation_dioptres, {0.0, 20.0});
  mp.fundus_blur_deg = m.number("fundus_blur_deg", mp.fundus_blur_deg, {0.0, 20.0});
  mp.skin_albedo = m.number("skin_albedo", mp.skin_albedo, {0.0, 1.0});
  mp.eyelash_albedo = m.number("eyelash_albedo", mp.eyelash_albedo, {0.0, 1.0});
  {
    ObjectReader sd = m.object("skin_detail");
    auto& d = mp.skin_detail;
    d.pore_depth_mm = sd.number("pore_depth_mm", d.pore_depth_mm, {0.0, 0.1});
    d.pore_size_mm = sd.number("pore_size_mm", d.pore_size_mm, {0.01, 10.0});
    d.line_depth_mm = sd.number("line_depth_mm", d.line_depth_mm, {0.0, 0.1});
    d.line_spacing_mm = sd.number("line_spacing_mm", d.line_spacing_mm, {0.05, 20.0});
    d.seed = static_cast<std::uint64_t>(sd.integer("seed", static_cast<int>(d.seed), 0, 2147483647));
    sd.finish();
  }
  mp.iris_texture = m.choice("iris_texture", mp.iris_texture, {"light", "dark", "image"});
  mp.iris_texture_seed = static_cast<std::uint64_t>(m.integer("iris_texture_seed", static_cast<int>(defaults.materials.iris_texture_seed), 0, 2147483647));
  // The procedural iris's relief (iris_relief.hpp): only with a procedural texture.
  const bool relief_given = m.has("iris_relief"), relief_mm_given = m.has("iris_relief_mm");
  mp.iris_relief = m.boolean("iris_relief", mp.iris_relief);
  mp.iris_relief_mm = m.number("iris_relief_mm", mp.iris_relief_mm, {0.0, 0.5});
  if (mp.iris_texture == "image") {
    for (const auto& [key, given] : {std::pair{"iris_relief", relief_given && mp.iris_relief},
                                     std::pair{"iris_relief_mm", relief_mm_given && mp.iris_relief_mm > 0.0}})
      if (given)
        m.problems().add(m.path_of(key) + " = " + show(*m.get(key)) +
                         ": only allowed with a procedural iris_texture (\"light\" or \"dark\"), not \"image\"");
    mp.iris_relief = false;  // an image has no relief
  }
  // A PNG (gray, gray + alpha, RGB or RGBA) as luminance in [0, 1], or nullopt (the problem
  // recorded).
  auto read_image = [&](const std::string& key, const std::string& name) -> std::optional<render::FloatImage> {
    const std::filesystem::path file =
        std::filesystem::path(name).is_absolute() ? std::filesystem::path(name) : base_directory / name;
    try {
      io::LuminanceImage png = io::read_png_luminance(file);
      double sum = 0.0;
      for (const float v : png.pixels) sum += v;
      if (!(sum > 0.0)) {
        m.problems().add(m.path_of(key) + " = " + show(Json(name)) + ": the image is black");
        return std::nullopt;
      }
      return render::FloatImage{png.width, png.height, std::move(png.pixels)};
    } catch (const std::exception& e) {
      m.problems().add(m.path_of(key) + " = " + show(Json(name)) + ": cannot be read: " + printable(e.what()));
      return std::nullopt;
    }
  };
  // A frontal image's pupil centre given in px: inside the image.
  auto centre_within = [&](const std::string& key, const std::vector<double>& c, const render::FloatImage& image,
                           const std::string& image_key) {
    if (c[0] < image.width && c[1] < image.height) return true;
    m.problems().add(m.path_of(key) + " = [" + show_number(c[0]) + ", " + show_number(c[1]) + "]: must lie inside " +
                     m.path_of(image_key) + " (" + std::to_string(image.width) + " x " + std::to_string(image.height) +
                     " px)");
    return false;
  };
  // A frontal image's radius given in px: at most half the image's smaller side.
  auto within_image = [&](const std::string& key, double radius_px, const render::FloatImage& image,
                          const std::string& image_key) {
    const double limit = 0.5 * std::min(image.width, image.height);
    if (radius_px <= limit) return true;
    m.problems().add(m.path_of(key) + " = " + show_number(radius_px) + ": must be at most " + show_number(limit) +
                     " (half the smaller side of " + m.path_of(image_key) + ", " + std::to_string(image.width) +
                     " x " + std::to_string(image.height) + " px)");
    return false;
  };
  const auto image = m.optional_string("iris_image");
  const bool layout_given = m.has("iris_image_layout");
  mp.iris_image_layout = m.choice("iris_image_layout", mp.iris_image_layout, {"unwrapped", "frontal"});
  const bool frontal = mp.iris_image_layout == "frontal";
  const Range radius_range{0.0, 16384.0, true, false};
  const auto pupil_px = m.optional_number("iris_image_pupil_radius_px", radius_range);
  const auto iris_px = m.optional_number("iris_image_iris_radius_px", radius_range);
  const Range centre_range{0.0, 16384.0};
  const auto centre_px = m.optional_numbers("iris_image_centre_px", 2, centre_range);
  if (centre_px && !frontal)
    m.problems().add(m.path_of("iris_image_centre_px") + " = [" + show_number((*centre_px)[0]) + ", " +
                     show_number((*centre_px)[1]) + "]: only allowed with iris_image_layout = \"frontal\" (the layout is \"" +
                     mp.iris_image_layout + "\")");
  if (layout_given && frontal && mp.iris_texture != "image")
    m.problems().add(m.path_of("iris_image_layout") + " = \"frontal\": only allowed with iris_texture = \"image\"");
  for (const auto& [key, value] : {std::pair{"iris_image_pupil_radius_px", pupil_px}, std::pair{"iris_image_iris_radius_px", iris_px}})
    if (value && !frontal)
      m.problems().add(m.path_of(key) + " = " + show_number(*value) + ": only allowed with iris_image_layout = \"frontal\" (the layout is \"" +
                       mp.iris_image_layout + "\")");
  if (pupil_px && iris_px && *pupil_px >= *iris_px)
    m.problems().add(m.path_of("iris_image_pupil_radius_px") + " = " + show_number(*pupil_px) + ": must be less than " +
                     m.path_of("iris_image_iris_radius_px") + " = " + show_number(*iris_px));
  if (mp.iris_texture == "image" && !image) {
    m.problems().add(m.path_of("iris_image") + ": required when iris_texture is \"image\"");
  } else if (image && mp.iris_texture != "image") {
    m.problems().add(m.path_of("iris_image") + " = " + show(Json(*image)) + ": only allowed with iris_texture = \"image\"");
  } else if (image) {
    if (auto png = read_image("iris_image", *image)) {
      mp.iris_image_width = png->width;
      mp.iris_image_height = png->height;
      if (frontal) {
        bool fits = true;
        if (pupil_px) fits = within_image("iris_image_pupil_radius_px", *pupil_px, *png, "iris_image") && fits;
        if (iris_px) fits = within_image("iris_image_iris_radius_px", *iris_px, *png, "iris_image") && fits;
        // The pupil's centre: given, or the dark pupil's (refused when there is none).
        std::optional<core::Vec2> centre;
        if (centre_px) {
          if (centre_within("iris_image_centre_px", *centre_px, *png, "iris_image"))
            centre = core::Vec2((*centre_px)[0], (*centre_px)[1]);
        } else {
          const auto found = render::detect_frontal_centre(*png);
          if (const auto* failure = std::get_if<render::DetectionFailure>(&found))
            m.problems().add(m.path_of("iris_image_centre_px") + ": cannot be detected in iris_image = " +
                             show(Json(*image)) + ": " + failure->reason + "; give it");
          else
            centre = std::get<core::Vec2>(found);
        }
        if (centre) mp.iris_image_centre_px = std::array<double, 2>{centre->x(), centre->y()};
        if (centre && fits && !(pupil_px && iris_px && *pupil_px >= *iris_px)) {
          const auto radii = render::detect_frontal_radii(*png, pupil_px, iris_px, centre);
          if (const auto* failure = std::get_if<render::DetectionFailure>(&radii)) {
            m.problems().add(m.path_of(failure->pupil ? "iris_image_pupil_radius_px" : "iris_image_iris_radius_px") +
                             ": cannot be detected in iris_image = " + show(Json(*image)) + ": " + failure->reason +
                             "; give it");
          } else {
            const auto& found = std::get<render::FrontalRadii>(radii);
            mp.iris_image_pupil_radius_px = found.pupil_radius_px;
            mp.iris_image_iris_radius_px = found.iris_radius_px;
          }
        }
      }
      mp.iris_image = std::move(png->pixels);
    }
  }
  // The sclera's frontal image and its scale (the iris's radius in it).
  const auto sclera = m.optional_string("sclera_image");
  const auto sclera_iris_px = m.optional_number("sclera_image_iris_radius_px", radius_range);
  const auto sclera_centre_px = m.optional_numbers("sclera_image_centre_px", 2, centre_range);
  if (sclera_iris_px && !sclera)
    m.problems().add(m.path_of("sclera_image_iris_radius_px") + " = " + show_number(*sclera_iris_px) +
                     ": only allowed with sclera_image");
  if (sclera && mp.sclera_scattering.enabled)
    m.problems().add(m.path_of("sclera_image") + " = " + show(Json(*sclera)) + ": not allowed with " +
                     m.path_of("sclera_scattering") + ".enabled = true (a textured medium is not modelled yet)");
  if (sclera_centre_px && !sclera)
    m.problems().add(m.path_of("sclera_image_centre_px") + " = [" + show_number((*sclera_centre_px)[0]) + ", " +
                     show_number((*sclera_centre_px)[1]) + "]: only allowed with sclera_image");
  if (sclera) {
    if (auto png = read_image("sclera_image", *sclera)) {
      // Registered with the frontal iris image when it has its size: its centre and radius.
      const bool registered = frontal && mp.iris_image_iris_radius_px > 0.0 && png->width == mp.iris_image_width &&
                              png->height == mp.iris_image_height;
      // The pupil's centre: given; the iris image's; detected; else (no dark pupil in it, e.g.
      // a sclera-only image) the image's centre.
      core::Vec2 centre = render::image_centre_px(*png);
      bool centre_ok = true;
      if (sclera_centre_px) {
        centre_ok = centre_within("sclera_image_centre_px", *sclera_centre_px, *png, "sclera_image");
        centre = core::Vec2((*sclera_centre_px)[0], (*sclera_centre_px)[1]);
      } else if (registered && mp.iris_image_centre_px) {
        centre = core::Vec2((*mp.iris_image_centre_px)[0], (*mp.iris_image_centre_px)[1]);
      } else if (const auto found = render::detect_frontal_centre(*png); std::holds_alternative<core::Vec2>(found)) {
        centre = std::get<core::Vec2>(found);
      }
      std::optional<double> radius_px = sclera_iris_px;
      if (!centre_ok) {
        radius_px.reset();
      } else if (radius_px) {
        if (!within_image("sclera_image_iris_radius_px", *radius_px, *png, "sclera_image")) radius_px.reset();
      } else if (registered) {
        radius_px = mp.iris_image_iris_radius_px;  // registered with the frontal iris image
      } else {
        const auto radii = render::detect_frontal_radii(*png, std::nullopt, std::nullopt, centre);
        if (const auto* failure = std::get_if<render::DetectionFailure>(&radii))
          m.problems().add(m.path_of("sclera_image_iris_radius_px") + ": cannot be detected in sclera_image = " +
                           show(Json(*sclera)) + ": " + failure->reason + "; give it");
        else
          radius_px = std::get<render::FrontalRadii>(radii).iris_radius_px;
      }
      if (radius_px) {
        // Something beyond the iris must be bright: the sclera's mean is its scale.
        double sum = 0.0;
        for (int y = 0; y < png->height; ++y)
          for (int x = 0; x < png->width; ++x)
            if (std::hypot(x + 0.5 - centre.x(), y + 0.5 - centre.y()) >= *radius_px) sum += png->at(x, y);
        if (!(sum > 0.0)) {
          m.problems().add(m.path_of("sclera_image") + " = " + show(Json(*sclera)) +
                           ": black beyond the iris's radius (" + show_number(*radius_px) + " px)");
        } else {
          mp.sclera_image_width = png->width;
          mp.sclera_image_height = png->height;
          mp.sclera_image_iris_radius_px = *radius_px;
          mp.sclera_image_centre_px = std::array<double, 2>{centre.x(), centre.y()};
          mp.sclera_image = std::move(png->pixels);
        }
      }
    }
  }
  {
    // The conjunctiva's vessels and the limbal band (conjunctiva.hpp); a sclera image brings
    // its own, so with one they are off unless asked for.
    ObjectReader c = m.object("conjunctiva");
    auto& p = mp.conjunctiva;
    const bool image = m.has("sclera_image");
    p.vessels = c.boolean("vessels", !image);
    p.vessel_seed = static_cast<std::uint64_t>(c.integer("vessel_seed", static_cast<int>(p.vessel_seed), 0, 2147483647));
    p.vessel_density = c.number("vessel_density", p.vessel_density, {0.0, 4.0});
    p.vessel_diameter_mm = c.number("vessel_diameter_mm", p.vessel_diameter_mm, {0.01, 0.3});
    p.vessel_blur_mm = c.number("vessel_blur_mm", p.vessel_blur_mm, {0.0, 1.0});
    p.blood_absorption_per_mm = c.number("blood_absorption_per_mm", p.blood_absorption_per_mm, {0.0, 10.0});
    p.limbal_band_mm = c.number("limbal_band_mm", p.limbal_band_mm, {0.0, 3.0});
    p.limbal_ring_darkening = c.number("limbal_ring_darkening", image ? 0.0 : p.limbal_ring_darkening, {0.0, 1.0});
    c.finish();
  }
  m.finish();
  r.finish();
}


}  // namespace eyeray::scene::sections
