// Frontal eyeball textures against independent computations: the radii detected on synthetic
// images with known radii (within 1 px) and refused on images without them; the orientation
// of the mapping (image +x = eye +x, image rows downwards = eye -y) for the iris and the
// sclera; a render of a synthetic frontal texture with known rings and spokes, seen head-on
// through the cornea, whose ring radius and spoke angles are found in the rendered image where
// the ground truth's refraction (truth::image_through_cornea) puts those iris points (0.5 px);
// the parser's refusals of bad input, each naming the field, the value and the rule, and
// nothing written by a refused render.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "eyeray/io/png.hpp"
#include "eyeray/render/frontal_texture.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/materials.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;
namespace fs = std::filesystem;
using eyeray::test_support::TempDir;

constexpr double pi = 3.14159265358979323846;

/// An image from f(x, y) of continuous coordinates (pixel centres at i + 0.5), each pixel the
/// mean of 4 x 4 samples (antialiased edges).
render::FloatImage make_image(int width, int height, const std::function<double(double, double)>& f) {
  render::FloatImage image{width, height, std::vector<float>(static_cast<std::size_t>(width) * height)};
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      double sum = 0.0;
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) sum += f(x + (a + 0.5) / 4.0, y + (b + 0.5) / 4.0);
      image.pixels[static_cast<std::size_t>(y) * width + x] = static_cast<float>(sum / 16.0);
    }
  return image;
}

/// A synthetic frontal eye: pupil, iris with fibres (spokes of random brightness), sclera;
/// centred at (cx, cy) px (default: the image's centre), darker towards the image's corners
/// (as the seed's textures are) when `vignette`.
render::FloatImage synthetic_eye(int size, double pupil_px, double iris_px, double pupil_value, double iris_value,
                                 double sclera_value, double limbal_ring, double cx = -1.0, double cy = -1.0,
                                 bool vignette = false) {
  if (cx < 0.0) cx = cy = 0.5 * size;
  return make_image(size, size, [=](double x, double y) {
    const double dx = x - cx, dy = y - cy, r = std::hypot(dx, dy);
    if (vignette && std::hypot(x - 0.5 * size, y - 0.5 * size) > 0.45 * size) return 0.25;
    if (r < pupil_px) return pupil_value;
    if (r < iris_px) {
      const double phi = std::atan2(dy, dx);
      const double fibres = 0.08 * std::sin(37.0 * phi + 3.0 * std::sin(0.1 * r)) + 0.05 * std::sin(91.0 * phi);
      const double ring = (r > iris_px - 6.0) ? -limbal_ring : 0.0;
      return iris_value + fibres + ring;
    }
    return sclera_value;
  });
}

TEST(FrontalTexture, DetectsKnownRadiiWithinAPixel) {
  struct Case {
    int size;
    double pupil_px, iris_px, pupil_value, iris_value, sclera_value, limbal_ring;
  };
  // A light iris (brighter than the sclera's step), a dark one whose limbus rises more than its
  // pupil edge (the "from dark" rule picks the pupil), an iris brighter than its sclera (the
  // limbus a step down), odd and small sizes.
  const Case cases[] = {
      {512, 48.3, 162.7, 0.03, 0.55, 0.8, 0.0},   {512, 80.0, 170.2, 0.05, 0.3, 0.9, 0.1},
      {301, 30.6, 95.4, 0.02, 0.7, 0.45, 0.0},     {128, 12.2, 41.8, 0.1, 0.5, 0.75, 0.05},
      {1024, 49.5, 165.0, 0.04, 0.5, 0.8, 0.08},
  };
  double worst = 0.0;
  for (const Case& c : cases) {
    const auto image = synthetic_eye(c.size, c.pupil_px, c.iris_px, c.pupil_value, c.iris_value, c.sclera_value,
                                     c.limbal_ring);
    const auto result = render::detect_frontal_radii(image, std::nullopt, std::nullopt);
    ASSERT_TRUE(std::holds_alternative<render::FrontalRadii>(result)) << std::get<render::DetectionFailure>(result).reason;
    const auto radii = std::get<render::FrontalRadii>(result);
    // The limbal ring's dark band (6 px inside the edge) moves the iris's edge in the image to
    // its outer side, which is still the edge.
    EXPECT_NEAR(radii.pupil_radius_px, c.pupil_px, 1.0) << c.size;
    EXPECT_NEAR(radii.iris_radius_px, c.iris_px, 1.0) << c.size;
    worst = std::max({worst, std::abs(radii.pupil_radius_px - c.pupil_px), std::abs(radii.iris_radius_px - c.iris_px)});
    // One radius given: the other still found.
    const auto with_pupil = render::detect_frontal_radii(image, c.pupil_px, std::nullopt);
    ASSERT_TRUE(std::holds_alternative<render::FrontalRadii>(with_pupil));
    EXPECT_NEAR(std::get<render::FrontalRadii>(with_pupil).iris_radius_px, c.iris_px, 1.0);
    const auto with_iris = render::detect_frontal_radii(image, std::nullopt, c.iris_px);
    ASSERT_TRUE(std::holds_alternative<render::FrontalRadii>(with_iris));
    EXPECT_NEAR(std::get<render::FrontalRadii>(with_iris).pupil_radius_px, c.pupil_px, 1.0);
  }
  std::cout << "worst detected radius error: " << worst << " px\n";
}

TEST(FrontalTexture, RefusesImagesWithoutAPupilOrALimbus) {
  const auto uniform = make_image(200, 200, [](double, double) { return 0.6; });
  const auto a = render::detect_frontal_radii(uniform, std::nullopt, std::nullopt);
  ASSERT_TRUE(std::holds_alternative<render::DetectionFailure>(a));
  EXPECT_TRUE(std::get<render::DetectionFailure>(a).pupil);
  // A pupil but nothing beyond it: the limbus is not found.
  const auto pupil_only = make_image(200, 200, [](double x, double y) {
    return std::hypot(x - 100.0, y - 100.0) < 30.0 ? 0.02 : 0.6;
  });
  const auto b = render::detect_frontal_radii(pupil_only, std::nullopt, std::nullopt);
  ASSERT_TRUE(std::holds_alternative<render::DetectionFailure>(b));
  EXPECT_FALSE(std::get<render::DetectionFailure>(b).pupil);
  // A bright centre (no dark pupil): refused.
  const auto bright_centre = make_image(200, 200, [](double x, double y) {
    return std::hypot(x - 100.0, y - 100.0) < 30.0 ? 0.9 : 0.3;
  });
  const auto c = render::detect_frontal_radii(bright_centre, std::nullopt, std::nullopt);
  ASSERT_TRUE(std::holds_alternative<render::DetectionFailure>(c));
  EXPECT_TRUE(std::get<render::DetectionFailure>(c).pupil);
}

TEST(FrontalTexture, DetectsAnOffCentrePupilWithinHalfAPixel) {
  struct Case {
    int size;
    double cx, cy, pupil_px, iris_px, pupil_value, iris_value, sclera_value;
    bool vignette;
  };
  // Off-centre by up to 20 px, as the seed's textures are (about 10 px there), with dark image
  // corners (a dark blob that touches the border, which is not the pupil), light and dark
  // irises, small and large images.
  const Case cases[] = {
      {512, 243.7, 268.2, 40.3, 150.0, 0.03, 0.55, 0.8, true},
      {1024, 501.5, 505.6, 48.0, 165.0, 0.02, 0.6, 0.8, true},
      {1024, 530.25, 490.8, 60.0, 170.0, 0.05, 0.3, 0.85, false},
      {256, 120.4, 135.9, 18.0, 70.0, 0.04, 0.5, 0.75, true},
  };
  double worst_centre = 0.0, worst_radius = 0.0;
  for (const Case& c : cases) {
    const auto image = synthetic_eye(c.size, c.pupil_px, c.iris_px, c.pupil_value, c.iris_value, c.sclera_value, 0.0,
                                     c.cx, c.cy, c.vignette);
    const auto found = render::detect_frontal_centre(image);
    ASSERT_TRUE(std::holds_alternative<Vec2>(found)) << std::get<render::DetectionFailure>(found).reason;
    const Vec2 centre = std::get<Vec2>(found);
    const double error = std::hypot(centre.x() - c.cx, centre.y() - c.cy);
    EXPECT_LT(error, 0.5) << c.size << ": found (" << centre.x() << ", " << centre.y() << ")";
    worst_centre = std::max(worst_centre, error);
    // About the found centre the radii are found as for a centred image; about the image's
    // centre they are not (the decentred edge is a ramp).
    const auto radii = render::detect_frontal_radii(image, std::nullopt, std::nullopt, centre);
    ASSERT_TRUE(std::holds_alternative<render::FrontalRadii>(radii)) << std::get<render::DetectionFailure>(radii).reason;
    const auto r = std::get<render::FrontalRadii>(radii);
    EXPECT_NEAR(r.pupil_radius_px, c.pupil_px, 1.0) << c.size;
    EXPECT_NEAR(r.iris_radius_px, c.iris_px, 1.0) << c.size;
    worst_radius = std::max({worst_radius, std::abs(r.pupil_radius_px - c.pupil_px), std::abs(r.iris_radius_px - c.iris_px)});
  }
  std::cout << "off-centre pupils: worst centre error " << worst_centre << " px, worst radius error " << worst_radius
            << " px\n";
  // No dark blob: refused with the pupil flag.
  const auto uniform = make_image(200, 200, [](double, double) { return 0.6; });
  const auto none = render::detect_frontal_centre(uniform);
  ASSERT_TRUE(std::holds_alternative<render::DetectionFailure>(none));
  EXPECT_TRUE(std::get<render::DetectionFailure>(none).pupil);
  // Dark only at the border (a vignette, no pupil): refused.
  const auto vignette = make_image(200, 200, [](double x, double y) { return std::hypot(x - 100, y - 100) > 90 ? 0.1 : 0.7; });
  EXPECT_TRUE(std::holds_alternative<render::DetectionFailure>(render::detect_frontal_centre(vignette)));
}

TEST(FrontalTexture, ReadsRgbRgbaAndGrayAlphaPngsAsLuminance) {
  TempDir dir;
  const int w = 64, h = 48;
  // Channels of known values; the expected luminance by the Rec. 709 weights, computed here.
  auto channel = [](int x, int y, int c) { return static_cast<std::uint16_t>((x * 37 + y * 11 + c * 71) % 256); };
  for (const int bits : {8, 16}) {
    const int scale = bits == 8 ? 1 : 257;
    for (const int channels : {1, 2, 3, 4}) {
      std::vector<std::uint16_t> samples;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          for (int c = 0; c < channels; ++c)
            samples.push_back(static_cast<std::uint16_t>(channel(x, y, c == 3 || (channels == 2 && c == 1) ? 3 : c) * scale));
      const fs::path file = dir / ("image" + std::to_string(bits) + "_" + std::to_string(channels) + ".png");
      eyeray::io::write_png_samples(file, w, h, bits, channels, samples);
      const auto image = eyeray::io::read_png_luminance(file);
      ASSERT_EQ(image.width, w);
      ASSERT_EQ(image.height, h);
      EXPECT_EQ(image.channels, channels);
      double worst = 0.0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const double expected = channels >= 3 ? (0.2126 * channel(x, y, 0) + 0.7152 * channel(x, y, 1) +
                                                   0.0722 * channel(x, y, 2)) / 255.0
                                                : channel(x, y, 0) / 255.0;
          worst = std::max(worst, std::abs(image.pixels[static_cast<std::size_t>(y) * w + x] - expected));
        }
      EXPECT_LT(worst, 1e-6) << bits << " bits, " << channels << " channels";
    }
  }
  // The gray reader still refuses colour.
  EXPECT_THROW(eyeray::io::read_png_gray(dir / "image8_3.png"), std::runtime_error);

  // A scene with an RGB (equal channels) and an RGBA frontal texture of an off-centre eye finds
  // the same centre and radii as with the gray one.
  const int size = 300;
  const double cx = 141.3, cy = 158.6;
  const auto eye = synthetic_eye(size, 25.0, 95.0, 0.03, 0.5, 0.8, 0.0, cx, cy, true);
  std::vector<std::uint16_t> gray, rgb, rgba;
  for (const float v : eye.pixels) {
    const auto q = static_cast<std::uint16_t>(std::lround(v * 65535.0));
    gray.push_back(q);
    for (int c = 0; c < 3; ++c) rgb.push_back(q), rgba.push_back(q);
    rgba.push_back(40000);
  }
  eyeray::io::write_png_gray(dir / "gray.png", size, size, 16, gray);
  eyeray::io::write_png_samples(dir / "rgb.png", size, size, 16, 3, rgb);
  eyeray::io::write_png_samples(dir / "rgba.png", size, size, 16, 4, rgba);
  std::vector<scene::SceneDescription> found;
  for (const char* name : {"gray.png", "rgb.png", "rgba.png"}) {
    eyeray::test_support::write_text(dir / "scene.json", std::string(R"({"render": {"materials": {"iris_texture": "image", "iris_image": ")") +
                                                             name + R"(", "iris_image_layout": "frontal", "sclera_image": ")" + name + R"("}}})");
    found.push_back(scene::load_scene_file(dir / "scene.json"));
    const auto& mp = found.back().materials;
    ASSERT_TRUE(mp.iris_image_centre_px);
    EXPECT_NEAR((*mp.iris_image_centre_px)[0], cx, 0.5) << name;
    EXPECT_NEAR((*mp.iris_image_centre_px)[1], cy, 0.5) << name;
    EXPECT_NEAR(mp.iris_image_pupil_radius_px, 25.0, 1.0) << name;
    EXPECT_NEAR(mp.iris_image_iris_radius_px, 95.0, 1.0) << name;
    // A sclera image brings its own vessels and limbus: the conjunctiva's are off by default.
    EXPECT_FALSE(mp.conjunctiva.vessels) << name;
    EXPECT_EQ(mp.conjunctiva.limbal_ring_darkening, 0.0) << name;
    // The sclera image, registered with the iris image, has its centre.
    ASSERT_TRUE(mp.sclera_image_centre_px);
    EXPECT_EQ(*mp.sclera_image_centre_px, *mp.iris_image_centre_px);
  }
  for (std::size_t k = 1; k < found.size(); ++k) {
    EXPECT_NEAR((*found[k].materials.iris_image_centre_px)[0], (*found[0].materials.iris_image_centre_px)[0], 1e-4);
    EXPECT_NEAR(found[k].materials.iris_image_pupil_radius_px, found[0].materials.iris_image_pupil_radius_px, 1e-4);
  }
}

TEST(FrontalTexture, ImageXIsEyeXAndImageRowsDownAreEyeMinusY) {
  // Bright only in the image's upper right quadrant (x > W/2, y < H/2): the eye's +x, +y.
  const int size = 200;
  const auto image = make_image(size, size, [&](double x, double y) { return x > 100.0 && y < 100.0 ? 1.0 : 0.1; });
  render::MaterialParameters m;
  m.iris_texture = "image";
  m.iris_image_layout = "frontal";
  m.iris_image_width = m.iris_image_height = size;
  m.iris_image = image.pixels;
  m.iris_image_pupil_radius_px = 20.0;
  m.iris_image_iris_radius_px = 80.0;
  const render::IrisTexture iris(m);
  const double upper_right = iris.relative_reflectance(0.5, pi / 4.0);
  {
    // Off-centre: with the pupil's centre at (130, 60) the quadrant seen from it is another.
    render::MaterialParameters off = m;
    off.iris_image_centre_px = std::array<double, 2>{130.0, 60.0};
    off.iris_image_pupil_radius_px = 5.0;
    off.iris_image_iris_radius_px = 20.0;
    const render::IrisTexture shifted(off);
    // At s = 0.5 (12.5 px from (130, 60)): all within the bright quadrant x > 100, y < 100,
    // as is the whole annulus (so its mean, 1); about the image's centre half of it is dark.
    for (const double phi : {0.0, pi / 2.0, pi, -pi / 2.0})
      EXPECT_NEAR(shifted.relative_reflectance(0.5, phi), 1.0, 1e-9) << phi;
    off.iris_image_centre_px.reset();
    const render::IrisTexture centred(off);
    EXPECT_GT(centred.relative_reflectance(0.5, 0.0), 5.0 * centred.relative_reflectance(0.5, pi));
  }
  for (const double phi : {-pi / 4.0, 3.0 * pi / 4.0, -3.0 * pi / 4.0})
    EXPECT_GT(upper_right, 5.0 * iris.relative_reflectance(0.5, phi)) << phi;
  // At radius s = 0.5: image radius 20 + 0.5 (80 - 20) = 50 px; a ring image checks it.
  const auto ring = make_image(size, size, [&](double x, double y) {
    return std::abs(std::hypot(x - 100.0, y - 100.0) - 50.0) < 1.0 ? 1.0 : 0.1;
  });
  m.iris_image = ring.pixels;
  const render::IrisTexture ringed(m);
  EXPECT_GT(ringed.relative_reflectance(0.5, 1.0), 5.0 * ringed.relative_reflectance(0.45, 1.0));
  EXPECT_GT(ringed.relative_reflectance(0.5, 1.0), 5.0 * ringed.relative_reflectance(0.55, 1.0));

  // The sclera: a point at eye (+x, +y) reads the upper right; scale: 80 px = the iris's 6 mm.
  m.sclera_image_width = m.sclera_image_height = size;
  m.sclera_image = image.pixels;
  m.sclera_image_iris_radius_px = 80.0;
  // The image alone, as a scene with a sclera image has it (no vessels, no limbal band).
  m.conjunctiva.vessels = false;
  m.conjunctiva.limbal_ring_darkening = 0.0;
  const eyeray::model::EyeGeometry g;
  const render::ScleraTexture sclera(m, g);
  const double k = 80.0 / g.iris_radius_mm;  // px per mm
  EXPECT_GT(sclera.relative_reflectance({7.0, 7.0, 5.0}), 5.0 * sclera.relative_reflectance({7.0, -7.0, 5.0}));
  EXPECT_GT(sclera.relative_reflectance({7.0, 7.0, 5.0}), 5.0 * sclera.relative_reflectance({-7.0, 7.0, 5.0}));
  // Beyond the image (x = 100 / k mm is its edge) and behind the equator: 1.
  EXPECT_EQ(sclera.relative_reflectance({100.0 / k + 0.1, 0.0, 1.0}), 1.0);
  EXPECT_EQ(sclera.relative_reflectance({7.0, 7.0, -1.0}), 1.0);
  {
    // Off-centre: a point on the axis reads the pupil's centre in the image, (60, 140) here:
    // the image's dark lower left; 1 mm along eye +x and +y moves k px right and up.
    render::MaterialParameters off = m;
    off.sclera_image_centre_px = std::array<double, 2>{60.0, 140.0};
    const render::ScleraTexture shifted(off, g);
    const double dark = shifted.relative_reflectance({0.0, 0.0, 12.0});
    EXPECT_LT(dark, 0.5);
    // (60 + 50, 140 - 50) = (110, 90): the bright quadrant.
    EXPECT_GT(shifted.relative_reflectance({50.0 / k, 50.0 / k, 5.0}), 5.0 * dark);
  }
  // Mean 1 over the image's sclera (between the limbus's and the eyeball's radii).
  double sum = 0.0;
  int count = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double r_mm = std::hypot(x + 0.5 - 100.0, y + 0.5 - 100.0) / k;
      if (r_mm < g.limbus_radius_mm() || r_mm > g.eyeball_radius_mm) continue;
      // The pixel centre's point on the front of the eyeball.
      const double x_mm = (x + 0.5 - 100.0) / k, y_mm = -(y + 0.5 - 100.0) / k;
      sum += sclera.relative_reflectance({x_mm, y_mm, std::sqrt(std::max(0.0, 144.0 - r_mm * r_mm)) + 1e-9});
      ++count;
    }
  ASSERT_GT(count, 1000);
  EXPECT_NEAR(sum / count, 1.0, 1e-6);
}

// ---- a render of known rings and spokes ---------------------------------------------------

constexpr int tex_size = 512;
constexpr double tex_pupil_px = 64.0, tex_iris_px = 192.0;
constexpr double ring_s = 0.35, spoke_s = 0.75;  // where the ring lies, where the spokes are measured
const double spoke_phis[] = {0.5, 1.9, 3.6, 5.1};  // eye-frame angles (rad), no symmetry among them

double spoke_darkness(double dx, double dy) {
  // dx, dy in image pixels from the centre; the spokes as eye-frame rays (image y down = eye -y).
  double dark = 0.0;
  for (const double phi : spoke_phis) {
    const double ex = std::cos(phi), ey = -std::sin(phi);  // the ray's image direction
    const double along = dx * ex + dy * ey, across = -dx * ey + dy * ex;
    if (along > 0.0) dark = std::max(dark, std::exp(-0.5 * across * across / (2.5 * 2.5)));
  }
  return dark;
}

/// The texture, its pupil centred at (cx, cy) px.
render::FloatImage rings_and_spokes(double cx, double cy) {
  const double ring_px = tex_pupil_px + ring_s * (tex_iris_px - tex_pupil_px);
  return make_image(tex_size, tex_size, [=](double x, double y) {
    const double dx = x - cx, dy = y - cy, r = std::hypot(dx, dy);
    if (r < tex_pupil_px) return 0.02;
    if (r > tex_iris_px) return 0.9;
    const double ring = std::exp(-0.5 * std::pow((r - ring_px) / 3.0, 2));
    return 0.7 * (1.0 - 0.6 * std::max(ring, spoke_darkness(dx, dy)));
  });
}

/// Renders the texture centred at (cx, cy) and checks its ring and spokes against the truth;
/// `centre_key`: the scene's iris_image_centre_px entry ("" to have it detected).
void check_rings_and_spokes(double cx, double cy, const std::string& centre_key) {
  TempDir dir;
  const auto tex = rings_and_spokes(cx, cy);
  std::vector<std::uint16_t> pixels;
  for (const float v : tex.pixels) pixels.push_back(static_cast<std::uint16_t>(std::lround(v * 65535.0)));
  eyeray::io::write_png_gray(dir / "eye.png", tex_size, tex_size, 16, pixels);
  // The camera off the eye's centre, the eye turned to look into it (head-on), one LED by it.
  eyeray::test_support::write_text(dir / "scene.json", R"({
    "camera": {"position_mm": [6, 4, 80], "look_at_mm": [0, 0, 0], "fx_px": 1200, "resolution_px": [320, 320]},
    "eye": {"gaze": {"target_mm": [6, 4, 80], "aim_axis": "optical"}},
    "leds": [{"position_mm": [16, 4, 80], "radius_mm": 0.5}],
    "render": {"samples_per_pixel": 24, "shading_samples_per_pixel": 0, "max_bounces": 1,
      "materials": {"iris_texture": "image", "iris_image": "eye.png", "iris_image_layout": "frontal",
                    "iris_image_pupil_radius_px": 64, "iris_image_iris_radius_px": 192)" + centre_key + R"(}}})");
  const auto description = scene::load_scene_file(dir / "scene.json");
  ASSERT_TRUE(description.materials.iris_image_centre_px);
  std::cout << "texture centre (" << cx << ", " << cy << "), used (" << (*description.materials.iris_image_centre_px)[0]
            << ", " << (*description.materials.iris_image_centre_px)[1] << ")\n";
  const auto s = scene::build_scene(description);
  const auto& g = s.eye.geometry();
  auto truth_px = [&](double r_mm, double phi) {
    const auto p = truth::image_through_cornea(s.camera, s.eye, {r_mm * std::cos(phi), r_mm * std::sin(phi), g.iris_plane_z_mm()});
    EXPECT_TRUE(p.path_found && p.p_img);
    return *p.p_img;
  };
  const Vec2 centre = truth_px(0.0, 0.0);
  // Render the iris's bounding box.
  double lo_x = 1e9, lo_y = 1e9, hi_x = -1e9, hi_y = -1e9;
  for (int k = 0; k < 64; ++k) {
    const Vec2 q = truth_px(g.iris_radius_mm, 2.0 * pi * k / 64.0);
    lo_x = std::min(lo_x, q.x()), lo_y = std::min(lo_y, q.y()), hi_x = std::max(hi_x, q.x()), hi_y = std::max(hi_y, q.y());
  }
  const int x0 = static_cast<int>(lo_x) - 3, y0 = static_cast<int>(lo_y) - 3;
  const int w = static_cast<int>(hi_x) + 4 - x0, h = static_cast<int>(hi_y) + 4 - y0;
  ASSERT_GT(w, 150);  // an iris of ~80 px radius
  const render::RayTracer tracer(s.eye, s.leds);
  const render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  std::vector<double> image(static_cast<std::size_t>(w) * h);
  tbb::parallel_for(0, h, [&](int j) {
    for (int i = 0; i < w; ++i) image[static_cast<std::size_t>(j) * w + i] = integrator.pixel(x0 + i, y0 + j);
  });
  // Bilinear in the render, pixel (x, y)'s centre at (x, y).
  auto at = [&](const Vec2& p) {
    const double u = p.x() - x0, v = p.y() - y0;
    const int i = static_cast<int>(std::floor(u)), j = static_cast<int>(std::floor(v));
    const double tx = u - i, ty = v - j;
    auto px = [&](int a, int b) { return image[static_cast<std::size_t>(b) * w + a]; };
    return (1 - ty) * ((1 - tx) * px(i, j) + tx * px(i + 1, j)) + ty * ((1 - tx) * px(i, j + 1) + tx * px(i + 1, j + 1));
  };
  // The darkest point of a profile f(t), t in [-span, span] px (steps of 0.05 px), by the
  // parabola through the minimum of the profile smoothed over 1 px.
  auto darkest = [](const std::function<double(double)>& f, double span) {
    std::vector<double> t, v;
    for (double x = -span; x <= span + 1e-9; x += 0.05) {
      double sum = 0.0;
      for (int k = -10; k <= 10; ++k) sum += f(x + 0.05 * k);
      t.push_back(x);
      v.push_back(sum / 21.0);
    }
    const std::size_t k = std::min_element(v.begin() + 1, v.end() - 1) - v.begin();
    // A parabola fitted to +-1 px around it (least squares).
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < t.size(); ++i)
      if (std::abs(t[i] - t[k]) <= 1.0) {
        const Eigen::Vector3d a(1.0, t[i] - t[k], (t[i] - t[k]) * (t[i] - t[k]));
        ata += a * a.transpose();
        atb += a * v[i];
      }
    const Eigen::Vector3d c = ata.ldlt().solve(atb);
    return t[k] + (c[2] > 0.0 ? std::clamp(-c[1] / (2.0 * c[2]), -1.0, 1.0) : 0.0);
  };

  // The ring: along image rays from the pupil's refracted centre, away from the spokes.
  const double ring_mm = g.pupil_radius_mm + ring_s * (g.iris_radius_mm - g.pupil_radius_mm);
  double worst_ring = 0.0;
  int rays = 0;
  for (int k = 0; k < 48; ++k) {
    const double phi = 2.0 * pi * (k + 0.5) / 48.0;
    bool near_spoke = false;
    for (const double sp : spoke_phis) near_spoke = near_spoke || std::abs(std::remainder(phi - sp, 2.0 * pi)) < 0.25;
    if (near_spoke) continue;
    const Vec2 expected = truth_px(ring_mm, phi);
    const Vec2 dir = (expected - centre).normalized();
    const double found = darkest([&](double t) { return at(expected + t * dir); }, 4.0);
    worst_ring = std::max(worst_ring, std::abs(found));
    EXPECT_LT(std::abs(found), 0.5) << "ring at eye angle " << phi << ": found " << found << " px off the truth";
    ++rays;
  }
  EXPECT_GE(rays, 30);
  // The spokes: across each, along the image circle through the truth's point.
  const double spoke_mm = g.pupil_radius_mm + spoke_s * (g.iris_radius_mm - g.pupil_radius_mm);
  double worst_spoke = 0.0;
  for (const double phi : spoke_phis) {
    const Vec2 expected = truth_px(spoke_mm, phi);
    const Vec2 radial = expected - centre;
    const double rho = radial.norm(), theta = std::atan2(radial.y(), radial.x());
    const double found = darkest(
        [&](double t) { return at(centre + rho * Vec2(std::cos(theta + t / rho), std::sin(theta + t / rho))); }, 4.0);
    worst_spoke = std::max(worst_spoke, std::abs(found));
    EXPECT_LT(std::abs(found), 0.5) << "spoke at eye angle " << phi << ": found " << found << " px off the truth";
  }
  std::cout << "ring: worst " << worst_ring << " px over " << rays << " rays; spokes: worst " << worst_spoke << " px\n";
}

TEST(FrontalTexture, RenderedRingsAndSpokesLieWhereTheTruthRefractsThem) {
  check_rings_and_spokes(0.5 * tex_size, 0.5 * tex_size, R"(, "iris_image_centre_px": [256, 256])");
}

TEST(FrontalTexture, RenderedRingsAndSpokesOfAnOffCentrePupilLieWhereTheTruthPutsThem) {
  // The pupil 12.4 and 14.2 px off the image's centre (the seed's are about 10 px off), its
  // centre detected.
  check_rings_and_spokes(243.6, 270.2, "");
}

// ---- refusals -----------------------------------------------------------------------------

std::vector<std::string> refusal(const fs::path& dir, const std::string& materials) {
  eyeray::test_support::write_text(dir / "scene.json", R"({"render": {"materials": )" + materials + "}}");
  try {
    scene::load_scene_file(dir / "scene.json");
  } catch (const eyeray::core::ValidationError& e) {
    return e.messages();
  }
  return {};
}

bool has_message(const std::vector<std::string>& messages, const std::string& text) {
  for (const auto& m : messages)
    if (m.find(text) != std::string::npos) return true;
  return false;
}

std::string all(const std::vector<std::string>& messages) {
  std::string s;
  for (const auto& m : messages) s += "\n  " + m;
  return s.empty() ? " (accepted)" : s;
}

TEST(FrontalTexture, BadInputIsRefusedNamingFieldValueAndRule) {
  TempDir dir;
  const auto eye = synthetic_eye(200, 20.0, 70.0, 0.03, 0.5, 0.8, 0.0);
  std::vector<std::uint16_t> pixels;
  for (const float v : eye.pixels) pixels.push_back(static_cast<std::uint16_t>(std::lround(v * 255.0)));
  eyeray::io::write_png_gray(dir / "eye.png", 200, 200, 8, pixels);
  eyeray::io::write_png_gray(dir / "flat.png", 200, 200, 8, std::vector<std::uint16_t>(200 * 200, 128));
  eyeray::test_support::write_text(dir / "broken.png", "not a png");
  const std::string frontal = R"("iris_texture": "image", "iris_image": "eye.png", "iris_image_layout": "frontal")";

  // Accepted, with the radii detected.
  {
    eyeray::test_support::write_text(dir / "scene.json", R"({"render": {"materials": {)" + frontal + "}}}");
    const auto d = scene::load_scene_file(dir / "scene.json");
    EXPECT_NEAR(d.materials.iris_image_pupil_radius_px, 20.0, 1.0);
    EXPECT_NEAR(d.materials.iris_image_iris_radius_px, 70.0, 1.0);
  }
  const std::string p = "render.materials.";
  auto m = refusal(dir.path(), "{" + frontal + R"(, "iris_image_pupil_radius_px": 80, "iris_image_iris_radius_px": 70})");
  EXPECT_TRUE(has_message(m, p + "iris_image_pupil_radius_px = 80.0: must be less than " + p + "iris_image_iris_radius_px = 70.0")) << all(m);
  m = refusal(dir.path(), "{" + frontal + R"(, "iris_image_iris_radius_px": 150})");
  EXPECT_TRUE(has_message(m, p + "iris_image_iris_radius_px = 150.0: must be at most 100.0 (half the smaller side of " + p +
                                 "iris_image, 200 x 200 px)")) << all(m);
  m = refusal(dir.path(), R"({"iris_texture": "image", "iris_image": "flat.png", "iris_image_layout": "frontal"})");
  EXPECT_TRUE(has_message(m, p + "iris_image_centre_px: cannot be detected in iris_image = \"flat.png\": no dark pupil")) << all(m);
  m = refusal(dir.path(), R"({"iris_texture": "image", "iris_image": "broken.png", "iris_image_layout": "frontal"})");
  EXPECT_TRUE(has_message(m, p + "iris_image = \"broken.png\": cannot be read: ")) << all(m);
  m = refusal(dir.path(), R"({"iris_texture": "image", "iris_image": "eye.png", "iris_image_pupil_radius_px": 20})");
  EXPECT_TRUE(has_message(m, p + "iris_image_pupil_radius_px = 20.0: only allowed with iris_image_layout = \"frontal\" "
                                 "(the layout is \"unwrapped\")")) << all(m);
  m = refusal(dir.path(), R"({"iris_image_layout": "frontal"})");
  EXPECT_TRUE(has_message(m, p + "iris_image_layout = \"frontal\": only allowed with iris_texture = \"image\"")) << all(m);
  m = refusal(dir.path(), R"({"iris_image_layout": "sideways"})");
  EXPECT_TRUE(has_message(m, p + "iris_image_layout = \"sideways\"")) << all(m);
  m = refusal(dir.path(), R"({"iris_texture": "image", "iris_image": "eye.png", "iris_image_layout": "frontal", "iris_image_iris_radius_px": 0})");
  EXPECT_TRUE(has_message(m, p + "iris_image_iris_radius_px = 0: must be in (0.0, 16384.0]")) << all(m);
  // The sclera's image.
  m = refusal(dir.path(), R"({"sclera_image": "broken.png"})");
  EXPECT_TRUE(has_message(m, p + "sclera_image = \"broken.png\": cannot be read: ")) << all(m);
  m = refusal(dir.path(), R"({"sclera_image": "flat.png"})");
  EXPECT_TRUE(has_message(m, p + "sclera_image_iris_radius_px: cannot be detected in sclera_image = \"flat.png\": ")) << all(m);
  m = refusal(dir.path(), R"({"sclera_image_iris_radius_px": 50})");
  EXPECT_TRUE(has_message(m, p + "sclera_image_iris_radius_px = 50.0: only allowed with sclera_image")) << all(m);
  m = refusal(dir.path(), R"({"sclera_image": "eye.png", "sclera_image_iris_radius_px": 120})");
  EXPECT_TRUE(has_message(m, p + "sclera_image_iris_radius_px = 120.0: must be at most 100.0")) << all(m);
  // A flat image with its radius given is a uniform sclera, accepted; the frontal iris image
  // lends its radius to a sclera image of its size.
  EXPECT_TRUE(refusal(dir.path(), R"({"sclera_image": "flat.png", "sclera_image_iris_radius_px": 50})").empty());
  {
    eyeray::test_support::write_text(dir / "scene.json",
                                     R"({"render": {"materials": {)" + frontal + R"(, "sclera_image": "eye.png"}}})");
    const auto d = scene::load_scene_file(dir / "scene.json");
    EXPECT_EQ(d.materials.sclera_image_iris_radius_px, d.materials.iris_image_iris_radius_px);
  }

  // A refused render writes nothing.
  eyeray::test_support::write_text(dir / "bad.json",
                                   R"({"render": {"materials": {"iris_texture": "image", "iris_image": "flat.png", "iris_image_layout": "frontal"}}})");
  const fs::path out = dir / "out";
  const std::string command = std::string("'") + EYERAY_CLI + "' render '" + (dir / "bad.json").string() + "' -o '" +
                              out.string() + "' >/dev/null 2>'" + (dir / "err.txt").string() + "'";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_TRUE(!fs::exists(out) || fs::is_empty(out));
  EXPECT_NE(eyeray::test_support::read_text(dir / "err.txt").find("iris_image_centre_px: cannot be detected"),
            std::string::npos);
}

}  // namespace
