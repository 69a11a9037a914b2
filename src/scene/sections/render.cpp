// Scene section `render` and `render.materials` (docs/scene-format.md#render, docs/rendering.md):
// the renderer's settings, the materials at 850 nm, the skin's detail and the iris texture (a
// procedural one or a grayscale PNG); the defaults are render::RenderSettings' and
// render::MaterialParameters'.
#include "eyeray/io/png.hpp"
#include "sections.hpp"

namespace eyeray::scene::sections {

void parse_render(ObjectReader r, const std::filesystem::path& base_directory, SceneDescription& scene) {
  const SceneDescription defaults;
  render::RenderSettings& rs = scene.render;
  rs.samples_per_pixel = r.integer("samples_per_pixel", defaults.render.samples_per_pixel, 1, 1 << 20);
  rs.shading_samples_per_pixel =
      r.integer("shading_samples_per_pixel", defaults.render.shading_samples_per_pixel, 0, 1 << 20);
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
  mp.tear_film_index = m.number("tear_film_index", mp.tear_film_index, {1.0, 3.0});
  mp.sclera_albedo = m.number("sclera_albedo", mp.sclera_albedo, {0.0, 1.0});
  mp.iris_albedo = m.number("iris_albedo", mp.iris_albedo, {0.0, 1.0});
  mp.pupil_albedo = m.number("pupil_albedo", mp.pupil_albedo, {0.0, 1.0});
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
  const auto image = m.optional_string("iris_image");
  if (mp.iris_texture == "image" && !image) {
    m.problems().add(m.path_of("iris_image") + ": required when iris_texture is \"image\"");
  } else if (image && mp.iris_texture != "image") {
    m.problems().add(m.path_of("iris_image") + " = " + show(Json(*image)) + ": only allowed with iris_texture = \"image\"");
  } else if (image) {
    const std::filesystem::path file = std::filesystem::path(*image).is_absolute()
                                           ? std::filesystem::path(*image)
                                           : base_directory / *image;
    try {
      const io::GrayImage png = io::read_png_gray(file);
      const double full = (1 << png.bits) - 1;
      mp.iris_image_width = png.width;
      mp.iris_image_height = png.height;
      mp.iris_image.clear();
      double sum = 0.0;
      for (const auto v : png.pixels) {
        mp.iris_image.push_back(static_cast<float>(v / full));
        sum += v;
      }
      if (!(sum > 0.0))
        m.problems().add(m.path_of("iris_image") + " = " + show(Json(*image)) + ": the image is black");
    } catch (const std::exception& e) {
      m.problems().add(m.path_of("iris_image") + " = " + show(Json(*image)) + ": cannot be read: " + printable(e.what()));
    }
  }
  m.finish();
  r.finish();
}


}  // namespace eyeray::scene::sections
