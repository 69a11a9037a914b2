// The radiance renderer against independent computations: determinism on 1 and 2 threads; a
// simple intensity-threshold pupil fit on the radiance image against the analytic ellipse
// (0.3 px) over gaze angles and camera positions; rendered glint centroids against the
// analytic glints (0.3 px); a white furnace on the sclera (a uniform environment); the
// sclera lit by an LED against a quadrature of the LED's solid angle (tests NEE + MIS); and
// the thin lens against the closed-form circle of confusion.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <iostream>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "eyeray/io/png.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/sampling.hpp"
#include "eyeray/render/subsurface.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;

using eyeray::test_support::make_scene;

struct Rendered {
  int x0, y0, w, h;
  std::vector<double> radiance;
  double at(int x, int y) const { return radiance[(y - y0) * w + (x - x0)]; }
};

Rendered render_region(const scene::Scene& s, int x0, int y0, int w, int h) {
  const render::RayTracer tracer(s.eye, s.leds);
  const render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  Rendered r{x0, y0, w, h, std::vector<double>(static_cast<std::size_t>(w) * h)};
  tbb::parallel_for(0, h, [&](int j) {
    for (int i = 0; i < w; ++i) r.radiance[static_cast<std::size_t>(j) * w + i] = integrator.pixel(x0 + i, y0 + j);
  });
  return r;
}

TEST(Render, BitIdenticalOnOneAndTwoThreadsAndSeedMatters) {
  const std::string base = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
    "resolution_px": [96, 72], "focal_length_mm": 0.45, "pixel_pitch_um": 3, "f_number": 2.8,
    "distortion": [-0.05, 0.01, 0, 0, 0]},
    "eye": {"gaze": {"horizontal_deg": 10}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}],
    "render": {"samples_per_pixel": 8, "background_radiance": 0.0002, "seed": )";
  auto render_with = [&](int seed, int threads) {
    const auto s = make_scene(base + std::to_string(seed) + "}}");
    const render::RayTracer tracer(s.eye, s.leds);
    const render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
    tbb::task_arena arena(threads);
    std::vector<float> image;
    arena.execute([&] { image = integrator.render(); });
    return image;
  };
  const auto one = render_with(3, 1), two = render_with(3, 2), again = render_with(3, 2);
  ASSERT_EQ(one.size(), 96u * 72u);
  EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(two.data(), again.data(), two.size() * sizeof(float)));
  const auto other = render_with(4, 2);
  int differing = 0;
  for (std::size_t i = 0; i < one.size(); ++i) differing += one[i] != other[i];
  EXPECT_GT(differing, 1000);  // another seed is another noise pattern
  double total = 0.0;
  for (const float v : one) total += v;
  EXPECT_GT(total, 0.0);
}

// Sub-pixel threshold crossings along rows and columns: the points where the linearly
// interpolated radiance crosses `level` between neighbouring pixel centres.
std::vector<cv::Point2f> threshold_crossings(const Rendered& r, double level) {
  std::vector<cv::Point2f> pts;
  for (int y = r.y0; y < r.y0 + r.h; ++y)
    for (int x = r.x0; x + 1 < r.x0 + r.w; ++x) {
      const double a = r.at(x, y), b = r.at(x + 1, y);
      if ((a - level) * (b - level) < 0.0) pts.emplace_back(static_cast<float>(x + (level - a) / (b - a)), static_cast<float>(y));
    }
  for (int y = r.y0; y + 1 < r.y0 + r.h; ++y)
    for (int x = r.x0; x < r.x0 + r.w; ++x) {
      const double a = r.at(x, y), b = r.at(x, y + 1);
      if ((a - level) * (b - level) < 0.0) pts.emplace_back(static_cast<float>(x), static_cast<float>(y + (level - a) / (b - a)));
    }
  return pts;
}

TEST(Render, ThresholdPupilFitOnTheRadianceImageMatchesTheTruthEllipse) {
  struct View {
    const char* camera;
    double h, v;
  };
  // Camera positions (frontal, below as in near-eye trackers, from the side) and gazes up to
  // 40 degrees; LEDs placed so that their glints fall outside the pupil.
  const View views[] = {{"[0, 0, 60]", 0, 0},     {"[0, 0, 60]", 25, 10},  {"[8, -24, 36]", 10, 20},
                        {"[8, -24, 36]", -20, 5}, {"[-30, 6, 40]", -30, 0}, {"[-30, 6, 40]", -40, 0}};
  double worst_centre = 0.0, worst_axes = 0.0;
  for (const auto& view : views) {
    const std::string json = std::string(R"({"camera": {"position_mm": )") + view.camera +
        R"(, "look_at_mm": [0, 0, 10], "fx_px": 1100},
        "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": )" + std::to_string(view.h) +
        R"(, "vertical_deg": )" + std::to_string(view.v) + R"(}},
        "leds": [{"position_mm": [50, -45, 30], "radius_mm": 0.5, "viewing_angle_deg": 120},
                 {"position_mm": [-50, -45, 30], "radius_mm": 0.5, "viewing_angle_deg": 120}],
        "render": {"samples_per_pixel": 16, "max_bounces": 2}})";
    const auto s = make_scene(json);
    const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {256, 0, 0});
    ASSERT_TRUE(t.pupil.ellipse.has_value()) << view.camera;
    const truth::Ellipse& e = t.pupil.ellipse->ellipse;
    const int margin = 6;
    const int x0 = static_cast<int>(e.centre.x() - e.semi_major) - margin;
    const int y0 = static_cast<int>(e.centre.y() - e.semi_major) - margin;
    const int size = static_cast<int>(2.0 * e.semi_major) + 2 * margin;
    const Rendered r = render_region(s, x0, y0, size, size);
    // The level: halfway between the pupil's radiance (at the centre) and the median
    // radiance of a ring of the iris just outside the truth ellipse (a detector would take
    // it from a histogram; the ellipse only says where to look).
    const double pupil_level = r.at(static_cast<int>(e.centre.x()), static_cast<int>(e.centre.y()));
    std::vector<double> ring;
    for (int y = r.y0; y < r.y0 + r.h; ++y)
      for (int x = r.x0; x < r.x0 + r.w; ++x) {
        const double d = truth::distance_to_ellipse(e, Vec2(x, y));
        const bool outside = ((Vec2(x, y) - e.centre).norm() > e.semi_minor);
        if (outside && d > 2.0 && d < 4.0) ring.push_back(r.at(x, y));
      }
    ASSERT_GT(ring.size(), 20u);
    std::nth_element(ring.begin(), ring.begin() + ring.size() / 2, ring.end());
    const double level = 0.5 * (pupil_level + ring[ring.size() / 2]);
    ASSERT_GT(ring[ring.size() / 2], 5.0 * pupil_level) << "the pupil must be dark against the iris";
    // Keep the crossings near the pupil (the iris texture crosses the level elsewhere) and
    // away from glints (which a detector removes first).
    std::vector<cv::Point2f> pts;
    for (const auto& p : threshold_crossings(r, level)) {
      bool near_glint = false;
      for (const auto& g : t.glints)
        near_glint |= g.p_img && (*g.p_img - Vec2(p.x, p.y)).norm() < 5.0;
      if (!near_glint && truth::distance_to_ellipse(e, Vec2(p.x, p.y)) < 2.0) pts.push_back(p);
    }
    ASSERT_GT(pts.size(), 50u);
    const cv::RotatedRect fit = cv::fitEllipse(pts);
    const double centre_error = std::hypot(fit.center.x - e.centre.x(), fit.center.y - e.centre.y());
    const double major = 0.5 * std::max(fit.size.width, fit.size.height);
    const double minor = 0.5 * std::min(fit.size.width, fit.size.height);
    const double axes_error = std::max(std::abs(major - e.semi_major), std::abs(minor - e.semi_minor));
    std::cout << view.camera << " gaze (" << view.h << ", " << view.v << "): centre " << centre_error
              << " px, axes " << axes_error << " px (" << pts.size() << " crossings)\n";
    EXPECT_LT(centre_error, 0.3) << view.camera;
    EXPECT_LT(axes_error, 0.3) << view.camera;
    worst_centre = std::max(worst_centre, centre_error);
    worst_axes = std::max(worst_axes, axes_error);
  }
  std::cout << "worst: centre " << worst_centre << " px, axes " << worst_axes << " px\n";
}

TEST(Render, GlintCentroidsMatchTheAnalyticGlints) {
  const auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3, "distortion": [-0.05, 0.01, 0, 0, 0]},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [24, -16, 30], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [4, -30, 30], "radius_mm": 0.3, "viewing_angle_deg": 60}],
    "render": {"samples_per_pixel": 64, "max_bounces": 1}})");
  const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {});
  int checked = 0;
  for (const auto& g : t.glints) {
    if (!g.visible || !g.p_img || !g.image_ellipse) continue;
    const int half = static_cast<int>(std::ceil(g.image_ellipse->semi_major)) + 4;
    const int cx = static_cast<int>(std::lround(g.p_img->x())), cy = static_cast<int>(std::lround(g.p_img->y()));
    const Rendered r = render_region(s, cx - half, cy - half, 2 * half + 1, 2 * half + 1);
    // Centroid of the radiance above the window's median (the iris under the glint).
    std::vector<double> values = r.radiance;
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const double floor_level = values[values.size() / 2];
    double sw = 0.0, sx = 0.0, sy = 0.0;
    for (int y = r.y0; y < r.y0 + r.h; ++y)
      for (int x = r.x0; x < r.x0 + r.w; ++x) {
        const double w = std::max(0.0, r.at(x, y) - floor_level);
        sw += w;
        sx += w * x;
        sy += w * y;
      }
    ASSERT_GT(sw, 0.0);
    const double error = std::hypot(sx / sw - g.p_img->x(), sy / sw - g.p_img->y());
    std::cout << "glint " << g.led_index << ": centroid error " << error << " px (image radius "
              << g.image_ellipse->semi_major << " px)\n";
    EXPECT_LT(error, 0.3) << "glint " << g.led_index;
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

// A white furnace: with a uniform environment of radiance 1 and no LEDs, a sclera point whose
// hemisphere sees only the environment reflects F(cos_i) + albedo (1 - F(cos_i)): exactly 1
// for a white sclera. The camera looks at the side of the eye, far from the cornea. With one
// bounce direction and with 4 light branches of it (render.first_bounce_light_branches, each
// weighted 1 / 4).
TEST(Render, ScleraWhiteFurnace) {
  for (const int light_branches : {1, 4})
  for (const double albedo : {1.0, 0.5}) {
    const auto s = make_scene(R"({"camera": {"position_mm": [60, 0, 0], "look_at_mm": [0, 0, 0],
        "resolution_px": [64, 64], "fx_px": 800},
      "render": {"samples_per_pixel": 256, "shading_samples_per_pixel": 0, "background_radiance": 1.0,
                 "first_bounce_light_branches": )" + std::to_string(light_branches) + R"(, "materials": {"sclera_albedo": )" +
                              std::to_string(albedo) + "}}}");
    const Rendered r = render_region(s, 24, 24, 16, 16);
    const render::CoatedDiffuse sclera(albedo, s.materials.tear_film_index);
    double sum = 0.0, sum2 = 0.0;
    const int count = r.w * r.h;
    for (int y = r.y0; y < r.y0 + r.h; ++y)
      for (int x = r.x0; x < r.x0 + r.w; ++x) {
        const auto ray = render::camera_ray(s.camera, Vec2(x, y), {0.5, 0.5}, false);
        const auto hit = eyeray::core::first_sphere_hit(ray->origin, ray->direction, s.eye.eyeball_centre_world(),
                                                        s.eye.geometry().eyeball_radius_mm);
        ASSERT_TRUE(hit.has_value());
        const Vec3 p = ray->origin + *hit * ray->direction;
        const double cos_i = -ray->direction.dot((p - s.eye.eyeball_centre_world()).normalized());
        const double error = r.at(x, y) - sclera.directional_albedo(cos_i);
        sum += error;
        sum2 += error * error;
      }
    // The per-pixel errors are independent Monte Carlo errors of zero mean (cos_i varies by
    // ~1e-4 across a pixel): their mean must be within 4 standard errors of 0, and small.
    const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
    std::cout << light_branches << " light branches, albedo " << albedo << ": mean error " << mean << ", pixel sd " << sd << "\n";
    EXPECT_LT(std::abs(mean), 4.0 * sd / std::sqrt(count) + 1e-4);
    EXPECT_LT(sd, 0.02);
  }
}

// A graded environment, L(w) = nadir + (zenith - nadir) (1 + w . up) / 2, on an uncoated
// sclera (tear film index 1: no Fresnel reflection) whose hemisphere sees only the
// environment: a Lambertian surface of albedo a and normal n reflects, in closed form,
//   a / pi int L(w) cos dw = a (nadir + (zenith - nadir) (1/2 + (n . up) / 3)),
// since int_hemisphere (w . up) cos dw = 2 pi (n . up) / 3. Two ups (world +y and a tilted
// one), the normal taken per pixel from the sphere. And the pixels that see only the
// environment take its radiance along their rays.
TEST(Render, GradedEnvironmentOnAnUncoatedScleraMatchesTheClosedForm) {
  for (const char* up : {"[0, 1, 0]", "[0.6, -0.8, 0]"}) {
    const double zenith = 1.0, nadir = 0.2, albedo = 0.7;
    const auto s = make_scene(std::string(R"({"camera": {"position_mm": [60, 0, 0], "look_at_mm": [0, 0, 0],
        "resolution_px": [64, 64], "fx_px": 400},
      "render": {"samples_per_pixel": 256, "shading_samples_per_pixel": 0, "depth_of_field": false,
        "environment": {"zenith_radiance": 1.0, "nadir_radiance": 0.2, "up": )") + up + R"(},
        "materials": {"sclera_albedo": 0.7, "tear_film_index": 1.0}}})");
    const auto& env = s.render.environment;
    const Vec3 up_world(env.up_world[0], env.up_world[1], env.up_world[2]);
    EXPECT_NEAR(up_world.norm(), 1.0, 1e-15);
    const Rendered r = render_region(s, 20, 20, 24, 24);
    double sum = 0.0, sum2 = 0.0;
    int count = 0;
    for (int y = r.y0; y < r.y0 + r.h; ++y)
      for (int x = r.x0; x < r.x0 + r.w; ++x) {
        const auto ray = render::camera_ray(s.camera, Vec2(x, y), {0.5, 0.5}, false);
        const auto hit = eyeray::core::first_sphere_hit(ray->origin, ray->direction, s.eye.eyeball_centre_world(),
                                                        s.eye.geometry().eyeball_radius_mm);
        ASSERT_TRUE(hit.has_value());
        const Vec3 n = (ray->origin + *hit * ray->direction - s.eye.eyeball_centre_world()).normalized();
        const double expected = albedo * (nadir + (zenith - nadir) * (0.5 + n.dot(up_world) / 3.0));
        const double error = r.at(x, y) - expected;
        sum += error;
        sum2 += error * error;
        ++count;
      }
    const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
    std::cout << "up " << up << ": mean error " << mean << ", pixel sd " << sd << "\n";
    EXPECT_LT(std::abs(mean), 4.0 * sd / std::sqrt(count) + 1e-4);
    EXPECT_LT(sd, 0.03);
    // With a wide view (fx 20 px: the corner rays pass 45 mm from the eye) the corner pixels
    // see past the eye: the environment along their rays (linear in the direction, so the
    // pixel's mean is its centre ray's value to the pixel's curvature).
    const auto wide = make_scene(std::string(R"({"camera": {"position_mm": [60, 0, 0], "look_at_mm": [0, 0, 0],
        "resolution_px": [64, 64], "fx_px": 20},
      "render": {"samples_per_pixel": 256, "depth_of_field": false,
        "environment": {"zenith_radiance": 1.0, "nadir_radiance": 0.2, "up": )") + up + "}}}");
    const Rendered corner = render_region(wide, 0, 0, 2, 2);
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        double expected = 0.0;
        constexpr int sub = 32;
        for (int i = 0; i < sub; ++i)
          for (int j = 0; j < sub; ++j) {
            const Vec2 p_img(x - 0.5 + (i + 0.5) / sub, y - 0.5 + (j + 0.5) / sub);
            const Vec3 d = render::camera_ray(wide.camera, p_img, {0.5, 0.5}, false)->direction;
            expected += env.radiance(d.x(), d.y(), d.z()) / (sub * sub);
          }
        EXPECT_NEAR(corner.at(x, y), expected, 1e-4 * expected) << up << " pixel " << x << ", " << y;
      }
  }
}

TEST(Render, EnvironmentIsRefusedWithTheUniformBackgroundAndWithoutADirection) {
  const auto message = [](const std::string& render) {
    try {
      (void)make_scene(R"({"render": )" + render + "}");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"background_radiance": 1, "environment": {}})")
                .find("render.environment: not allowed with render.background_radiance"),
            std::string::npos);
  EXPECT_NE(message(R"({"environment": {"up": [0, 0, 0]}})").find("render.environment.up = [0.0, 0.0, 0.0]: must be a direction"),
            std::string::npos);
  EXPECT_NE(message(R"({"environment": {"zenith_radiance": -1}})")
                .find("render.environment.zenith_radiance = -1: must be in [0.0, 1000000.0]"),
            std::string::npos);
  EXPECT_NE(message(R"({"environment": {"sky": 1}})").find("render.environment.sky"), std::string::npos);
}

// The sclera lit by one LED in a black environment, against a quadrature of the LED's
// solid angle (independent of the renderer's NEE, MIS and BSDF sampling). Two LEDs: a small
// far one, lit almost only by next-event estimation, and a large near one with a bounce
// allowed, where BSDF sampling finds the LED often and MIS must weigh both strategies right
// (a wrong MIS weight, e.g. 1 for NEE, is a ~2 % error here). With max_bounces 0 the NEE
// weight must be 1.
TEST(Render, ScleraLitByAnLedMatchesQuadrature) {
  struct Case {
    const char* led;
    int max_bounces;
  };
  const Case cases[] = {
      {R"({"position_mm": [40, 25, -10], "radius_mm": 2.0, "viewing_angle_deg": 100, "radiant_intensity_mw_sr": 10})", 0},
      {R"({"position_mm": [22, 6, -4], "radius_mm": 5.0, "viewing_angle_deg": 120, "radiant_intensity_mw_sr": 10})", 1},
      {R"({"position_mm": [22, 6, -4], "radius_mm": 5.0, "viewing_angle_deg": 120, "radiant_intensity_mw_sr": 10})", 0},
  };
  for (const auto& c : cases) {
    auto scene_for_seed = [&](int seed) {
      return make_scene(std::string(R"({"camera": {"position_mm": [60, 0, 0], "look_at_mm": [0, 0, 0],
          "resolution_px": [64, 64], "fx_px": 800}, "leds": [)") + c.led +
                        R"(], "render": {"samples_per_pixel": 2048, "shading_samples_per_pixel": 0, "max_bounces": )" +
                        std::to_string(c.max_bounces) + R"(, "seed": )" + std::to_string(seed) + "}}");
    };
    const auto s = scene_for_seed(0);
    const render::CoatedDiffuse sclera(s.materials.sclera_albedo, s.materials.tear_film_index);
    const auto& led = s.leds[0];
    for (const auto& [px, py] : {std::pair{32, 32}, std::pair{28, 36}}) {
      // Quadrature over the pixel (4 x 4) and the LED's cone (equal solid-angle cells).
      double expected = 0.0;
      constexpr int sub = 4, nt = 200, np = 200;
      for (int a = 0; a < sub; ++a)
        for (int b = 0; b < sub; ++b) {
          const Vec2 p_img(px - 0.5 + (a + 0.5) / sub, py - 0.5 + (b + 0.5) / sub);
          const auto ray = render::camera_ray(s.camera, p_img, {0.5, 0.5}, false);
          const auto t = eyeray::core::first_sphere_hit(ray->origin, ray->direction, s.eye.eyeball_centre_world(),
                                                        s.eye.geometry().eyeball_radius_mm);
          const Vec3 x = ray->origin + *t * ray->direction;
          const Vec3 n = (x - s.eye.eyeball_centre_world()).normalized();
          const double cos_i = -ray->direction.dot(n);
          const Vec3 axis_v = led.position_world() - x;
          const double dist = axis_v.norm();
          const Vec3 axis = axis_v / dist;
          const double cos_max = std::sqrt(1.0 - std::pow(led.parameters().radius_mm / dist, 2));
          Vec3 u, v;
          render::orthonormal_basis(axis, u, v);
          double sum = 0.0;
          for (int i = 0; i < nt; ++i)
            for (int j = 0; j < np; ++j) {
              const double ct = 1.0 - (i + 0.5) / nt * (1.0 - cos_max);
              const double st = std::sqrt(1.0 - ct * ct), ph = 2.0 * M_PI * (j + 0.5) / np;
              const Vec3 w = st * std::cos(ph) * u + st * std::sin(ph) * v + ct * axis;
              const double cos_o = w.dot(n);
              if (cos_o <= 0.0) continue;
              const double le = led.parameters().radiant_intensity_mw_sr * led.relative_intensity(-w) /
                                (M_PI * std::pow(led.parameters().radius_mm, 2));
              sum += sclera.diffuse_brdf(cos_i, cos_o) * cos_o * le;
            }
          expected += sum * 2.0 * M_PI * (1.0 - cos_max) / (nt * np) / (sub * sub);
        }
      // Independent renders (seeds) give the standard error of the estimate.
      constexpr int seeds = 6;
      double sum = 0.0, sum2 = 0.0;
      for (int seed = 0; seed < seeds; ++seed) {
        const double v = render_region(scene_for_seed(seed), px, py, 1, 1).at(px, py);
        sum += v;
        sum2 += v * v;
      }
      const double mean = sum / seeds, se = std::sqrt(std::max(0.0, sum2 / seeds - mean * mean) / (seeds - 1));
      std::cout << c.led << " bounces " << c.max_bounces << ", pixel (" << px << ", " << py << "): rendered "
                << mean << " +- " << se << ", quadrature " << expected << " (" << 100.0 * (mean / expected - 1.0)
                << " %)\n";
      ASSERT_GT(expected, 0.0);
      // Six cases: 4 standard errors (+ 0.1 % for the quadrature) keep false alarms rare.
      EXPECT_LT(std::abs(mean - expected), 4.0 * se + 1e-3 * expected) << c.led;
      EXPECT_LT(std::abs(mean / expected - 1.0), 0.01) << c.led;
    }
  }
}

// The sclera as a scattering medium in a white furnace: no absorption, no inner absorber (a
// shell as thick as the eyeball: the whole ball but the corneal ball), a uniform environment of
// radiance 1 and no LEDs. The coat and the walk conserve energy, but the corneal ball absorbs
// the walks that wander into it (light into the clear cornea is not followed): 1.8 % of them
// in this conservative ball, measured by the shell's walk alone from the view's central
// entry point. So each pixel must be F(cos_i) + (1 - F(cos_i)) P_exit: the renderer's coat
// split, entry refraction, exit and continuation to the environment against the walk itself
// (whose energy balance tests/test_subsurface.cpp checks: a slab, and this shell with the
// corneal ball moved away, where every walk returns). The camera looks at the back of the eye.
TEST(Render, ScleraSubsurfaceWhiteFurnace) {
  const auto s = make_scene(R"({"camera": {"position_mm": [0, 0, -60], "look_at_mm": [0, 0, 0],
      "resolution_px": [64, 64], "fx_px": 800},
    "render": {"samples_per_pixel": 256, "shading_samples_per_pixel": 0, "background_radiance": 1.0,
      "materials": {"sclera_scattering": {"enabled": true, "absorption_per_mm": 0, "thickness_mm": 12}}}})");
  const Rendered r = render_region(s, 24, 24, 16, 16);
  const render::ScatteringMedium medium = render::sclera_medium(s.materials);
  const auto& g = s.eye.geometry();
  const render::ScleraShell shell{s.eye.eyeball_centre_world(), g.eyeball_radius_mm, 0.0, s.eye.cornea_centre_world(),
                                  g.cornea_radius_mm};
  auto entry = [&](int x, int y) {
    const auto ray = render::camera_ray(s.camera, Vec2(x, y), {0.5, 0.5}, false);
    const auto t = eyeray::core::first_sphere_hit(ray->origin, ray->direction, s.eye.eyeball_centre_world(),
                                                  g.eyeball_radius_mm);
    EXPECT_TRUE(t.has_value());
    const Vec3 p = ray->origin + *t * ray->direction;
    const Vec3 n = (p - s.eye.eyeball_centre_world()).normalized();
    return std::tuple{p, n, ray->direction};
  };
  double p_exit = 0.0;
  constexpr int walks = 40000;
  {
    const auto [p, n, d] = entry(32, 32);
    for (int k = 0; k < walks; ++k) {
      eyeray::core::Pcg32 rng(71, 0, static_cast<std::uint64_t>(k), 0);
      const auto e = render::random_walk(medium, s.materials.tear_film_index, shell, p,
                                         *render::refract(d, n, 1.0 / medium.index), rng, [](auto&&...) {});
      p_exit += (e.exited ? e.weight : 0.0) / walks;
    }
  }
  const double p_exit_se = std::sqrt(p_exit * (1.0 - p_exit) / walks);
  double sum = 0.0, sum2 = 0.0;
  const int count = r.w * r.h;
  for (int y = r.y0; y < r.y0 + r.h; ++y)
    for (int x = r.x0; x < r.x0 + r.w; ++x) {
      const auto [p, n, d] = entry(x, y);
      const double f = render::fresnel_dielectric(-d.dot(n), 1.0, s.materials.tear_film_index);
      const double error = r.at(x, y) - (f + (1.0 - f) * p_exit);
      sum += error;
      sum2 += error * error;
    }
  const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
  std::cout << "subsurface furnace: walks leaving " << p_exit << " +- " << p_exit_se << "; mean error " << mean
            << ", pixel sd " << sd << "\n";
  EXPECT_GT(p_exit, 0.97);
  EXPECT_LT(std::abs(mean), 4.0 * std::hypot(sd / std::sqrt(count), p_exit_se) + 1e-4);
  EXPECT_LT(sd, 0.05);
  // With the default absorption (from sclera_albedo 0.42) and the dark uvea the same sclera is darker.
  const auto dark = make_scene(R"({"camera": {"position_mm": [0, 0, -60], "look_at_mm": [0, 0, 0],
      "resolution_px": [64, 64], "fx_px": 800},
    "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 0, "background_radiance": 1.0,
      "materials": {"sclera_scattering": {"enabled": true}}}})");
  const Rendered d = render_region(dark, 24, 24, 16, 16);
  double dark_mean = 0.0;
  for (const double v : d.radiance) dark_mean += v / count;
  std::cout << "default medium in the furnace: " << dark_mean << "\n";
  EXPECT_GT(dark_mean, 0.3);
  EXPECT_LT(dark_mean, 0.5);
}

// The LEDs' manifold next-event estimation at the walk's scattering vertices against the walk
// alone (an LED counted only when the path meets it after leaving the medium): a large near
// LED, which the walk's exits find often enough; block means over the sclera agree within 4
// standard errors of the per-pixel differences. Dropping the segment's transmittance, the
// Fresnel transmission or the Jacobian in the NEE fails it.
TEST(Render, ScleraSubsurfaceNextEventMatchesTheWalkAlone) {
  const std::string json = R"({"camera": {"position_mm": [60, 0, 0], "look_at_mm": [0, 0, 0],
      "resolution_px": [64, 64], "fx_px": 800},
    "leds": [{"position_mm": [22, 6, -4], "radius_mm": 5.0, "viewing_angle_deg": 120, "radiant_intensity_mw_sr": 10}],
    "render": {"samples_per_pixel": 1024, "shading_samples_per_pixel": 0, "max_bounces": 1,
      "materials": {"sclera_scattering": {"enabled": true}}}})";
  const auto with_nee = make_scene(json);
  auto without = make_scene(json);
  without.render.subsurface_next_event = false;
  const Rendered a = render_region(with_nee, 26, 26, 12, 12), b = render_region(without, 26, 26, 12, 12);
  double sum = 0.0, sum2 = 0.0, mean_a = 0.0;
  const int n = 12 * 12;
  for (int k = 0; k < n; ++k) {
    const double d = b.radiance[k] - a.radiance[k];
    sum += d;
    sum2 += d * d;
    mean_a += a.radiance[k] / n;
  }
  const double mean = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / (n - 1));
  std::cout << "subsurface NEE " << mean_a << ", walk alone - NEE " << mean << " +- " << se << " ("
            << 100.0 * mean / mean_a << " %)\n";
  ASSERT_GT(mean_a, 0.0);
  EXPECT_LT(std::abs(mean), 4.0 * se);
}

// Shading only the first K of a pixel's samples (weighted spp / K) estimates the same pixel
// values as shading all of them: block means over the iris, the pupil edge, the sclera and a
// glint agree within 4 standard errors (from the per-pixel differences).
TEST(Render, ShadingSubsetHasTheSameExpectation) {
  const std::string json = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3, "f_number": 4},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60}],
    "render": {"samples_per_pixel": 64, "background_radiance": 0.0001, "shading_samples_per_pixel": )";
  const auto all = make_scene(json + "0}}");
  const auto subset = make_scene(json + "8}}");
  // Blocks: (x0, y0) of 24 x 24 pixels on the iris and pupil edge, on the sclera, at a glint.
  const truth::GroundTruth t = truth::compute_ground_truth(all.camera, all.eye, all.leds, {});
  ASSERT_TRUE(t.glints[0].p_img.has_value());
  const Vec2 g = *t.glints[0].p_img;
  const Vec2 pupil_edge = t.pupil.ellipse->ellipse.point_at(0.3);
  for (const auto& [x0, y0] : {std::pair{static_cast<int>(pupil_edge.x()) - 12, static_cast<int>(pupil_edge.y()) - 12},
                               std::pair{300, 400},
                               std::pair{static_cast<int>(g.x()) - 12, static_cast<int>(g.y()) - 12}}) {
    const Rendered a = render_region(all, x0, y0, 24, 24), b = render_region(subset, x0, y0, 24, 24);
    double sum = 0.0, sum2 = 0.0, mean_a = 0.0;
    const int n = 24 * 24;
    for (int k = 0; k < n; ++k) {
      const double d = b.radiance[k] - a.radiance[k];
      sum += d;
      sum2 += d * d;
      mean_a += a.radiance[k] / n;
    }
    const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
    std::cout << "block (" << x0 << ", " << y0 << "): mean " << mean_a << ", difference " << mean << " +- " << se << "\n";
    ASSERT_GT(mean_a, 0.0);
    EXPECT_LT(std::abs(mean), 4.0 * se + 1e-6 * mean_a) << x0 << ", " << y0;
    EXPECT_LT(std::abs(mean), 0.02 * mean_a) << x0 << ", " << y0;
  }
}

// With several LEDs a pixel's later iris samples draw one LED by the shares cached at its
// first sample. Against the estimator without any per-pixel sharing (Integrator::radiance,
// every LED every sample, averaged over jittered camera rays by this test), block means over
// the iris agree within 4 standard errors; three LEDs of very different brightness.
TEST(Render, LedSelectionAtTheIrisIsUnbiased) {
  const auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [24, -16, 30], "radius_mm": 0.5, "viewing_angle_deg": 60, "radiant_intensity_mw_sr": 0.5},
             {"position_mm": [4, -30, 30], "radius_mm": 0.3, "viewing_angle_deg": 40, "radiant_intensity_mw_sr": 8}],
    "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 0, "max_bounces": 0}})");
  const render::RayTracer tracer(s.eye, s.leds);
  const render::Integrator integrator(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {});
  // A block on the iris between the pupil and the limbus.
  const Vec2 a = t.pupil.ellipse->ellipse.point_at(2.0), b = t.iris.ellipse->ellipse.point_at(2.0);
  const Vec2 c = 0.5 * (a + b);
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int y = static_cast<int>(c.y()) - 8; y < static_cast<int>(c.y()) + 8; ++y)
    for (int x = static_cast<int>(c.x()) - 8; x < static_cast<int>(c.x()) + 8; ++x) {
      const double shared = integrator.pixel(x, y);
      eyeray::core::Pcg32 jitter(99, 0, static_cast<std::uint64_t>(y) * 640 + x, 0);
      double plain = 0.0;
      for (int k = 0; k < 64; ++k) {
        const Vec2 p(x - 0.5 + (k % 8 + jitter.next_double()) / 8.0, y - 0.5 + (k / 8 + jitter.next_double()) / 8.0);
        const auto ray = render::camera_ray(s.camera, p, {0.5, 0.5}, false);
        eyeray::core::Pcg32 rng(7, 1, static_cast<std::uint64_t>(y) * 640 + x, k);
        plain += integrator.radiance(ray->origin, ray->direction, rng) / 64.0;
      }
      sum += shared - plain;
      sum2 += (shared - plain) * (shared - plain);
      ++n;
    }
  const double mean = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
  std::cout << "iris block: difference " << mean << " +- " << se << "\n";
  EXPECT_LT(std::abs(mean), 4.0 * se + 1e-9);
  EXPECT_GT(se, 0.0);
}

// No outliers: on a uniform iris (a constant user texture) lit by two LEDs, no pixel of a
// block strays from a plane fitted to the block by more than 20 % (about 5 standard
// deviations of the per-pixel noise). A pixel that lost one LED's light to an unlucky first sample (found in
// development: ~1 % of iris pixels were about half as bright) fails this.
TEST(Render, UniformIrisHasNoOutlierPixels) {
  const auto dir = std::filesystem::temp_directory_path() / ("eyeray_flat_iris_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  eyeray::io::write_png_gray(dir / "flat.png", 8, 4, 8, std::vector<std::uint16_t>(32, 200));
  std::ofstream(dir / "scene.json") << R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [24, -16, 30], "radius_mm": 0.5, "viewing_angle_deg": 60}],
    "render": {"samples_per_pixel": 64, "max_bounces": 0,
               "materials": {"iris_texture": "image", "iris_image": "flat.png"}}})";
  const auto s = scene::build_scene(scene::load_scene_file(dir / "scene.json"));
  std::filesystem::remove_all(dir);
  const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {});
  int checked = 0;
  for (const double angle : {0.5, 2.0, 3.5, 5.0}) {
    const Vec2 c = 0.5 * (t.pupil.ellipse->ellipse.point_at(angle) + t.iris.ellipse->ellipse.point_at(angle));
    const Rendered r = render_region(s, static_cast<int>(c.x()) - 6, static_cast<int>(c.y()) - 6, 12, 12);
    // The smooth lighting across the block is a plane in (x, y) (least squares); outliers are
    // deviations from it.
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (int j = 0; j < r.h; ++j)
      for (int i = 0; i < r.w; ++i) {
        const Eigen::Vector3d a(1.0, i, j);
        ata += a * a.transpose();
        atb += a * r.radiance[j * r.w + i];
      }
    const Eigen::Vector3d plane = ata.ldlt().solve(atb);
    double worst = 0.0;
    for (int j = 0; j < r.h; ++j)
      for (int i = 0; i < r.w; ++i) {
        const double fit = plane.dot(Eigen::Vector3d(1.0, i, j));
        ASSERT_GT(fit, 0.0);
        worst = std::max(worst, std::abs(r.radiance[j * r.w + i] / fit - 1.0));
      }
    std::cout << "iris block at angle " << angle << ": worst deviation from the smooth fit " << 100.0 * worst << " %\n";
    EXPECT_LT(worst, 0.2) << "angle " << angle;
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

// The same near the corneal rim at grazing view, where camera rays enter the cornea and leave
// it again without meeting the iris (the background seen through the rim): such pixels must
// not darken when only some samples shade (found in review: they carried K / spp).
TEST(Render, ShadingSubsetKeepsTheBackgroundSeenThroughTheCornealRim) {
  const std::string json = R"({"camera": {"position_mm": [27.4238, -10.5261, 3.90615],
      "look_at_mm": [0.287, -0.45, 12.24], "resolution_px": [200, 200], "fx_px": 600},
    "render": {"samples_per_pixel": 64, "background_radiance": 1.0, "shading_samples_per_pixel": )";
  const auto all = make_scene(json + "0}}");
  const auto subset = make_scene(json + "8}}");
  const render::RayTracer tracer(all.eye, all.leds);
  const render::Integrator a(all.camera, all.eye, all.leds, tracer, all.materials, all.render);
  const render::Integrator b(subset.camera, subset.eye, subset.leds, tracer, subset.materials, subset.render);
  const double n_eye = all.eye.geometry().cornea_refractive_index;
  double sum = 0.0, sum2 = 0.0, mean_a = 0.0;
  int count = 0;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      // Select pixels whose centre ray, refracted by Snell's law, meets the cornea again.
      const auto ray = render::camera_ray(all.camera, Vec2(x, y), {0.5, 0.5}, false);
      const auto h = tracer.intersect(ray->origin, ray->direction);
      if (!h || h->surface != render::Surface::cornea || ray->direction.dot(h->normal) >= 0.0) continue;
      const double ci = -ray->direction.dot(h->normal), eta = 1.0 / n_eye;
      const double k = 1.0 - eta * eta * (1.0 - ci * ci);
      const Vec3 t = (eta * ray->direction + (eta * ci - std::sqrt(k)) * h->normal).normalized();
      const auto h2 = tracer.intersect(h->point, t);
      if (!h2 || h2->surface != render::Surface::cornea) continue;
      const double va = a.pixel(x, y), vb = b.pixel(x, y);
      sum += vb - va;
      sum2 += (vb - va) * (vb - va);
      mean_a += va;
      ++count;
    }
  ASSERT_GT(count, 20);
  mean_a /= count;
  const double mean = sum / count, se = std::sqrt(std::max(0.0, sum2 / count - mean * mean) / count);
  std::cout << count << " rim pixels: mean " << mean_a << ", difference " << mean << " +- " << se << "\n";
  EXPECT_GT(mean_a, 0.3);  // the background shows through
  EXPECT_LT(std::abs(mean), 4.0 * se + 1e-3 * mean_a);
}

// The renderer's per-pixel interpolated lens inverse reprojects to within 1e-6 px of the
// pixel position (the forward model is the check) for strong distortion over the image.
TEST(Render, PixelLensInverseIsWithinAMicroPixel) {
  // A strong lens, and one whose fold lies just beyond the image corner (accepted by the
  // scene rules; there the interpolation is refused per pixel and samples invert exactly).
  struct Lens {
    double fx;
    std::array<double, 5> k;
  };
  for (const Lens& lens : {Lens{700.0, {-0.25, 0.06, 0.002, -0.001, -0.004}}, Lens{519.7, {-0.25, 0, 0, 0, 0}}}) {
    eyeray::model::CameraParameters params;
    params.intrinsics.fx_px = params.intrinsics.fy_px = lens.fx;
    params.intrinsics.distortion = lens.k;
    const eyeray::model::Camera camera(params);
    double worst = 0.0;
    int interpolated = 0, exact = 0;
    for (int y = 0; y < 480; y += 17)
      for (int x = 0; x < 640; x += 23) {
        const render::PixelLensInverse inverse(camera, x, y);
        (inverse.interpolated() ? interpolated : exact) += 1;
        for (int j = 0; j <= 20; ++j)
          for (int i = 0; i <= 20; ++i) {
            const Vec2 p(x - 0.5 + i / 20.0, y - 0.5 + j / 20.0);
            const auto m = inverse(p);
            ASSERT_TRUE(m.has_value());
            worst = std::max(worst, (camera.normalized_to_pixel(*m) - p).norm());
          }
      }
    std::cout << "fx " << lens.fx << ": worst reprojection error " << worst << " px (" << interpolated
              << " pixels interpolated, " << exact << " exact)\n";
    EXPECT_LT(worst, 2e-6);
    EXPECT_GT(interpolated, 0);
  }
}

/// Renders the scene with its settings (skip_empty_pixels on) and again with the shortcuts
/// off, expects the two images bit for bit the same, and returns the first.
std::vector<float> expect_skipping_changes_nothing(const scene::Scene& s, const render::RayTracer& tracer) {
  const auto eyes = scene::scene_eyes(s);
  const render::Integrator skipping(s.camera, eyes, s.leds, tracer, s.materials, s.render);
  auto settings = s.render;
  settings.skip_empty_pixels = false;
  const render::Integrator tracing(s.camera, eyes, s.leds, tracer, s.materials, settings);
  const auto a = skipping.render(), b = tracing.render();
  EXPECT_EQ(a.size(), b.size());
  if (a.size() == b.size()) {
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
  }
  return a;
}

// Pixels whose ray bundle misses every bounding ball are set without tracing; the image is
// bit-identical to the traced one (so the bound is conservative), and the skip does happen.
// Scenes: depth of field with distortion and an LED in view; a pinhole with the eye at the
// image's edge and a background.
TEST(Render, SkippedEmptyPixelsAreExact) {
  const char* scenes[] = {
      R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [160, 120],
          "focal_length_mm": 0.7, "pixel_pitch_um": 3, "f_number": 1.4, "distortion": [-0.05, 0.01, 0, 0, 0]},
        "eye": {"gaze": {"target_mm": [80, 40, 1000]}},
        "leds": [{"position_mm": [6, -10, 30], "radius_mm": 1.0, "aim_target_mm": [0, 0, 10]},
                 {"position_mm": [24, -16, 30], "radius_mm": 0.5}],
        "render": {"samples_per_pixel": 8, "background_radiance": 0.0003}})",
      R"({"camera": {"position_mm": [20, 5, 45], "look_at_mm": [-8, 0, 10], "resolution_px": [120, 90], "fx_px": 150},
        "leds": [{"position_mm": [-20, 30, 30], "radius_mm": 2.0}],
        "render": {"samples_per_pixel": 4, "background_radiance": 0.7}})",
      // From the side, where the cornea sticks out past the eyeball's outline (its ball
      // matters; found in review: without it 679 pixels were skipped wrongly).
      R"({"camera": {"position_mm": [40, 0, 11], "look_at_mm": [0, 0, 11], "resolution_px": [160, 120],
          "focal_length_mm": 1.0, "pixel_pitch_um": 3, "f_number": 2, "distortion": [-0.3, 0, 0, 0, 0]},
        "render": {"samples_per_pixel": 4, "background_radiance": 0.5}})"};
  for (const char* json : scenes) {
    auto s = make_scene(json);
    const render::RayTracer tracer(s.eye, s.leds);
    const auto a = expect_skipping_changes_nothing(s, tracer);
    // Count the skipped pixels independently of the image: those the bound declares empty.
    int skipped = 0;
    const auto& g = s.eye.geometry();
    std::vector<render::BoundingBall> balls{
        {s.eye.eyeball_centre_world(), g.eyeball_radius_mm + 1e-6},
        {s.eye.limbus_centre_world(), std::hypot(g.limbus_radius_mm(), g.apex_z_mm() - g.limbus_plane_z_mm()) + 1e-6}};
    for (const auto& led : s.leds) balls.push_back({led.position_world(), led.parameters().radius_mm + 1e-6});
    const auto& in = s.camera.intrinsics();
    for (int y = 0; y < in.height_px; ++y)
      for (int x = 0; x < in.width_px; ++x)
        skipped += render::pixel_bundle_misses(s.camera, render::PixelLensInverse(s.camera, x, y), true, balls);
    std::cout << skipped << " of " << a.size() << " pixels skipped\n";
    EXPECT_GT(skipped, static_cast<int>(a.size() / 10));
    EXPECT_LT(skipped, static_cast<int>(a.size()));
  }
}

// With the face (lids, lashes, skin) and a black background, pixels that cannot see the eye or
// an LED trace only their shading samples: bit-identical to tracing all of them.
TEST(Render, FacePixelsThatCannotSeeTheEyeTraceOnlyTheirShadingSamples) {
  auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [160, 120],
        "focal_length_mm": 0.7, "pixel_pitch_um": 3, "f_number": 1.4},
      "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5}, {"position_mm": [16, 8, 36], "radius_mm": 0.5}],
      "eyelids": {"closedness": 0.2}, "face": {},
      "render": {"samples_per_pixel": 16, "shading_samples_per_pixel": 4}})");
  ASSERT_FALSE(s.face.hairs.empty());
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto a = expect_skipping_changes_nothing(s, tracer);
  // Both kinds of pixel occur: some see the eye (their bundle meets its balls), some do not.
  const auto& balls = tracer.specular_bounding_balls();
  int face_only = 0;
  const auto& in = s.camera.intrinsics();
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x)
      face_only += render::pixel_bundle_misses(s.camera, render::PixelLensInverse(s.camera, x, y), true, balls);
  std::cout << face_only << " of " << a.size() << " pixels see only the face\n";
  // (A twentieth at least: the tear menisci's balls along both margins count as specular.)
  EXPECT_GT(face_only, static_cast<int>(a.size() / 20));
  EXPECT_LT(face_only, static_cast<int>(a.size() * 9 / 10));
  // The search of the eyes and LEDs alone (which the non-shading samples use) against the
  // full search, along each pixel centre's ray: where the full search meets the eye or an
  // LED, the eyes-only search meets the same surface at the same distance; where it meets the
  // face first, the face lies before any eyes-only hit. Both cases occur.
  int same = 0, face_first = 0;
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x) {
      const auto m = s.camera.pixel_to_normalized({double(x), double(y)});
      if (!m) continue;
      const Vec3 o = s.camera.position_world();
      const Vec3 d = s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
      const auto full = tracer.intersect(o, d), eyes_only = tracer.intersect_eyes_and_leds(o, d);
      if (!full) {
        EXPECT_FALSE(eyes_only.has_value());
        continue;
      }
      if (full->surface == render::Surface::skin || full->surface == render::Surface::hair ||
          full->surface == render::Surface::tear_meniscus) {
        if (eyes_only) {
          EXPECT_LE(full->t, eyes_only->t + 1e-4);
          ++face_first;
        }
        continue;
      }
      ASSERT_TRUE(eyes_only.has_value());
      EXPECT_EQ(eyes_only->surface, full->surface);
      EXPECT_EQ(eyes_only->t, full->t);
      ++same;
    }
  std::cout << same << " rays meet the eye or an LED first, " << face_first << " meet the face before the eye\n";
  EXPECT_GT(same, 1000);
  EXPECT_GT(face_first, 1000);
}

// The bound itself against brute force: for pixels it declares empty, rays through a grid of
// pixel and lens points (corners and edges included) miss every ball, computed here by
// ray-sphere distances.
TEST(Render, EmptyPixelBoundIsConservative) {
  const auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "resolution_px": [160, 120], "focal_length_mm": 0.7, "pixel_pitch_um": 3, "f_number": 1.0,
      "focus_distance_mm": 20, "distortion": [-0.2, 0.05, 0, 0, 0]},
    "leds": [{"position_mm": [6, -10, 30], "radius_mm": 1.5}]})");
  const std::vector<render::BoundingBall> balls{{s.eye.eyeball_centre_world(), 13.4},
                                                  {s.leds[0].position_world(), 1.5}};
  int declared = 0, near_misses = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      if (!render::pixel_bundle_misses(s.camera, render::PixelLensInverse(s.camera, x, y), true, balls)) continue;
      ++declared;
      // Rays as the renderer makes them: the pixel's lens inverse at a grid of its square,
      // and lens samples on the boundary of the unit square (the lens's rim under the
      // concentric mapping) and at its centre.
      const render::PixelLensInverse inverse(s.camera, x, y);
      double closest = 1e30;
      std::vector<Vec2> lens_points{{0.5, 0.5}};
      for (int k = 0; k < 16; ++k) {
        const double t = k / 16.0, top = 1.0 - 1e-12;
        lens_points.push_back({t, 0.0});
        lens_points.push_back({t, top});
        lens_points.push_back({0.0, t});
        lens_points.push_back({top, t});
      }
      for (int i = 0; i <= 4; ++i)
        for (int j = 0; j <= 4; ++j)
          for (const Vec2& u : lens_points) {
            const auto m = inverse(Vec2(x - 0.5 + i / 4.0, y - 0.5 + j / 4.0));
            ASSERT_TRUE(m.has_value());
            const auto ray = render::camera_ray_from_normalized(s.camera, *m, u, true);
            for (const auto& b : balls) {
              const Vec3 oc = b.centre - ray.origin;
              const double along = std::max(0.0, oc.dot(ray.direction));
              closest = std::min(closest, (oc - along * ray.direction).norm() - b.radius);
            }
          }
      EXPECT_GT(closest, 0.0) << "pixel " << x << ", " << y;
      near_misses += closest < 0.5;
    }
  std::cout << declared << " pixels declared empty, " << near_misses << " within 0.5 mm of a ball\n";
  EXPECT_GT(declared, 100);
  EXPECT_GT(near_misses, 0);  // the bound is tested close to the geometry, not only far away
}

// Russian roulette (faint branches, bounces, the pupil's faint glow) is unbiased: against
// the same renderer with roulette off, block means on a dark iris, the pupil and the sclera
// agree within 4 standard errors. A dark iris (albedo 0.05) and a bright background make the
// roulette act on the iris's bounces and on the pupil's direct light.
TEST(Render, RussianRouletteIsUnbiased) {
  auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60}],
    "render": {"samples_per_pixel": 32, "shading_samples_per_pixel": 0, "max_bounces": 4,
               "background_radiance": 0.0005,
               "materials": {"iris_albedo": 0.05, "sclera_albedo": 0.8}}})");
  const render::RayTracer tracer(s.eye, s.leds);
  const render::Integrator with(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  s.render.russian_roulette = false;
  s.render.seed = 17;
  const render::Integrator without(s.camera, s.eye, s.leds, tracer, s.materials, s.render);
  const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {});
  const Vec2 pupil = t.pupil.ellipse->ellipse.centre;
  const Vec2 iris = 0.5 * (t.pupil.ellipse->ellipse.point_at(2.0) + t.iris.ellipse->ellipse.point_at(2.0));
  for (const Vec2& c : {pupil, iris, Vec2(330.0, 420.0)}) {
    double sum = 0.0, sum2 = 0.0, mean_without = 0.0;
    int n = 0;
    for (int y = static_cast<int>(c.y()) - 7; y < static_cast<int>(c.y()) + 7; ++y)
      for (int x = static_cast<int>(c.x()) - 7; x < static_cast<int>(c.x()) + 7; ++x) {
        const double a = with.pixel(x, y), b = without.pixel(x, y);
        sum += a - b;
        sum2 += (a - b) * (a - b);
        mean_without += b;
        ++n;
      }
    mean_without /= n;
    const double mean = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
    std::cout << "block at (" << c.x() << ", " << c.y() << "): without roulette " << mean_without
              << ", difference " << mean << " +- " << se << "\n";
    ASSERT_GT(mean_without, 0.0);
    EXPECT_LT(std::abs(mean), 4.0 * se + 1e-9) << c.transpose();
  }
}

// The padded Owen-Sobol sets of the first two diffuse vertices (settings.padded_sobol) are
// unbiased: against the PCG32 streams, block means on the iris, the pupil and the sclera
// agree within 4 standard errors (two LEDs, a graded environment, 16 of 64 samples shading).
// And they are what they are for: the per-pixel Monte Carlo variance, from two seeds each
// (E (a - b)^2 / 2), is lower with them on the pupil and the sclera (measured: a fifth and a
// third of the relative noise). The iris block's noise is not in the padded numbers (5.2 %
// padded, 4.7 % without, on this block): it is held to unbiasedness only. Four branches of the first bounce
// (render.first_bounce_branches) are unbiased too.
TEST(Render, PaddedSobolIsUnbiasedAndLessNoisy) {
  auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3, "f_number": 4},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [24, -16, 30], "radius_mm": 0.5, "viewing_angle_deg": 60}],
    "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 16, "max_bounces": 4,
               "environment": {"zenith_radiance": 0.0003, "nadir_radiance": 0.0001}}})");
  const render::RayTracer tracer(s.eye, s.leds);
  // Padded seeds 0, 1; unpadded 2, 3; padded with 4 branches 4.
  std::vector<std::unique_ptr<render::Integrator>> integrators;
  for (int k = 0; k < 5; ++k) {
    render::RenderSettings settings = s.render;
    settings.padded_sobol = k < 2 || k == 4;
    settings.first_bounce_branches = k == 4 ? 4 : 1;
    settings.seed = static_cast<std::uint64_t>(k);
    integrators.push_back(std::make_unique<render::Integrator>(s.camera, s.eye, s.leds, tracer, s.materials, settings));
  }
  const truth::GroundTruth t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {});
  const Vec2 pupil = t.pupil.ellipse->ellipse.centre;
  const Vec2 iris = 0.5 * (t.pupil.ellipse->ellipse.point_at(2.0) + t.iris.ellipse->ellipse.point_at(2.0));
  for (const Vec2& c : {pupil, iris, Vec2(330.0, 420.0)}) {
    const bool noise_held = c != iris;
    double sum = 0.0, sum2 = 0.0, mean_off = 0.0, var_on = 0.0, var_off = 0.0, sum_b = 0.0, sum2_b = 0.0;
    int n = 0;
    for (int y = static_cast<int>(c.y()) - 8; y < static_cast<int>(c.y()) + 8; ++y)
      for (int x = static_cast<int>(c.x()) - 8; x < static_cast<int>(c.x()) + 8; ++x) {
        double v[5];
        for (int k = 0; k < 5; ++k) v[k] = integrators[k]->pixel(x, y);
        const double d = 0.5 * (v[0] + v[1]) - 0.5 * (v[2] + v[3]);
        const double d_b = v[4] - 0.5 * (v[2] + v[3]);
        sum_b += d_b;
        sum2_b += d_b * d_b;
        sum += d;
        sum2 += d * d;
        mean_off += 0.5 * (v[2] + v[3]);
        var_on += 0.5 * (v[0] - v[1]) * (v[0] - v[1]);
        var_off += 0.5 * (v[2] - v[3]) * (v[2] - v[3]);
        ++n;
      }
    mean_off /= n;
    const double mean = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
    std::cout << "block at (" << c.x() << ", " << c.y() << "): PCG32 " << mean_off << ", difference " << mean
              << " +- " << se << "; relative noise per pixel " << std::sqrt(var_on / n) / mean_off << " padded, "
              << std::sqrt(var_off / n) / mean_off << " PCG32\n";
    ASSERT_GT(mean_off, 0.0);
    EXPECT_LT(std::abs(mean), 4.0 * se + 1e-9) << c.transpose();
    if (noise_held) {
      EXPECT_LT(var_on, var_off) << c.transpose();
    }
    const double mean_b = sum_b / n, se_b = std::sqrt(std::max(0.0, sum2_b / n - mean_b * mean_b) / n);
    std::cout << "  4 branches: difference " << mean_b << " +- " << se_b << "\n";
    EXPECT_LT(std::abs(mean_b), 4.0 * se_b + 1e-9) << c.transpose();
  }
}

// Light branches of the first bounce (render.first_bounce_light_branches, L): L bounce
// directions gather the light at their next diffuse vertex and one goes on, its continuation
// weighted L. Unbiased: against one branch (L = 1), the mean over a region's pixels of the
// difference of the two estimates is within 4 standard errors of 0 (pixels independent:
// their own seeds' streams and scrambles), on the skin, the sclera and the iris of a face
// with two LEDs and a bright graded environment (the indirect light a large share: a
// continuation weighted 1 instead of L, i.e. losing (L - 1) / L of the light beyond the
// second vertex, fails this by many standard errors). The same for 2 full branches of 2 light
// branches each. Less noisy: the per-pixel variance (two seeds, E (a - b)^2 / 2) on skin and
// sclera and iris falls below 0.7 of one branch's (the skin's, at lashes and edges, 0.95). And bit-identical on one and two threads. The direct
// light at every camera sample (render.direct_light_every_sample; 8 of 32 samples shading) is
// unbiased in the same way, and not noisier.
// The iris's direct light at every camera sample (render.iris_direct_light_every_sample)
// against the shading samples alone: the same mean over 400 iris pixels of a bare eye with
// its relief (two seeds each, within 4 standard errors of the paired difference), less
// variance (the relief's detail within a pixel integrated over spp positions, not K), and
// bit-identical on one and two threads.
TEST(Render, IrisDirectLightAtEverySampleIsUnbiasedAndLessNoisy) {
  auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [320, 240],
        "focal_length_mm": 1.4, "pixel_pitch_um": 3, "f_number": 4},
      "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
      "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}, {"position_mm": [24, -16, 30], "radius_mm": 0.5}],
      "render": {"samples_per_pixel": 32, "shading_samples_per_pixel": 8}})");
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const render::CoverageImage coverage =
      render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 2);
  const auto& in = s.camera.intrinsics();
  constexpr int runs = 4;  // off: seeds 0, 1; on: seeds 2, 3
  std::vector<std::unique_ptr<render::Integrator>> integrators;
  for (int k = 0; k < runs; ++k) {
    render::RenderSettings settings = s.render;
    settings.iris_direct_light_every_sample = k >= 2;
    settings.seed = static_cast<std::uint64_t>(k);
    integrators.push_back(std::make_unique<render::Integrator>(s.camera, s.eye, s.leds, tracer, s.materials, settings));
  }
  std::vector<std::pair<int, int>> pixels;
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x)
      if (coverage.at(render::Label::iris, x, y) == 1.0f &&
          coverage.glint[static_cast<std::size_t>(y) * in.width_px + x] == 0.0f && (x + y) % 3 == 0)
        pixels.emplace_back(x, y);
  if (pixels.size() > 400) pixels.resize(400);
  ASSERT_GT(pixels.size(), 200u);
  std::vector<std::array<double, runs>> v(pixels.size());
  tbb::parallel_for(std::size_t(0), pixels.size(), [&](std::size_t i) {
    for (int k = 0; k < runs; ++k) v[i][k] = integrators[k]->pixel(pixels[i].first, pixels[i].second);
  });
  double mean_off = 0.0, var_off = 0.0, var_on = 0.0, sum = 0.0, sum2 = 0.0;
  for (const auto& p : v) {
    const double d = 0.5 * (p[2] + p[3]) - 0.5 * (p[0] + p[1]);
    sum += d, sum2 += d * d;
    mean_off += 0.5 * (p[0] + p[1]);
    var_off += 0.5 * (p[0] - p[1]) * (p[0] - p[1]);
    var_on += 0.5 * (p[2] - p[3]) * (p[2] - p[3]);
  }
  const double n = static_cast<double>(v.size());
  const double m = sum / n, se = std::sqrt(std::max(0.0, sum2 / n - m * m) / n);
  std::cout << "iris (" << v.size() << " px): mean " << mean_off / n << ", every sample differs by " << m << " +- " << se
            << "; variance ratio " << var_on / var_off << "\n";
  ASSERT_GT(mean_off, 0.0);
  EXPECT_LT(std::abs(m), 4.0 * se + 1e-12);
  EXPECT_LT(var_on, 0.8 * var_off);  // (measured 0.67)
  auto crop = [&](int threads) {
    std::vector<float> image(24 * 16);
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::parallel_for(0, 16, [&](int j) {
        for (int i = 0; i < 24; ++i)
          image[static_cast<std::size_t>(j) * 24 + i] =
              static_cast<float>(integrators[2]->pixel(pixels[0].first - 12 + i, pixels[0].second - 8 + j));
      });
    });
    return image;
  };
  EXPECT_EQ(crop(1), crop(2));
}

TEST(Render, FirstBounceLightBranchesAreUnbiasedAndLessNoisy) {
  auto s = make_scene(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [160, 120],
        "focal_length_mm": 0.7, "pixel_pitch_um": 3, "f_number": 1.4},
      "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5}, {"position_mm": [16, 8, 36], "radius_mm": 0.5}],
      "eyelids": {"closedness": 0.2}, "face": {},
      "render": {"samples_per_pixel": 32, "shading_samples_per_pixel": 8, "max_bounces": 4,
                 "environment": {"zenith_radiance": 0.003, "nadir_radiance": 0.001}}})");
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const double n_eye = s.eye.geometry().cornea_refractive_index;
  const render::CoverageImage coverage = render::render_coverage(s.camera, tracer, n_eye, {}, 2);
  const auto& in = s.camera.intrinsics();
  // One branch seeds 0, 1; four light branches seeds 2, 3; two by two seed 4; one branch with
  // the direct light at every sample seeds 5, 6.
  constexpr int runs = 7;
  std::vector<std::unique_ptr<render::Integrator>> integrators;
  for (int k = 0; k < runs; ++k) {
    render::RenderSettings settings = s.render;
    settings.first_bounce_light_branches = k == 2 || k == 3 ? 4 : k == 4 ? 2 : 1;
    settings.first_bounce_branches = k == 4 ? 2 : 1;
    settings.direct_light_every_sample = k >= 5;
    settings.seed = static_cast<std::uint64_t>(k);
    integrators.push_back(std::make_unique<render::Integrator>(s.camera, s.eye, s.leds, tracer, s.materials, settings));
  }
  for (const render::Label label : {render::Label::skin, render::Label::sclera, render::Label::iris}) {
    // The region's pixels wholly of the label, every third one (at most 400; every one of the
    // sclera, which the lids and lashes leave small here).
    const int stride = label == render::Label::sclera ? 1 : 3;
    std::vector<std::pair<int, int>> pixels;
    for (int y = 0; y < in.height_px; ++y)
      for (int x = 0; x < in.width_px; ++x)
        if (coverage.at(label, x, y) == 1.0f && coverage.glint[static_cast<std::size_t>(y) * in.width_px + x] == 0.0f &&
            (x + y) % stride == 0)
          pixels.emplace_back(x, y);
    if (pixels.size() > 400) pixels.resize(400);
    ASSERT_GT(pixels.size(), 40u) << render::label_name(label);
    std::vector<std::array<double, runs>> v(pixels.size());
    tbb::parallel_for(std::size_t(0), pixels.size(), [&](std::size_t i) {
      for (int k = 0; k < runs; ++k) v[i][k] = integrators[k]->pixel(pixels[i].first, pixels[i].second);
    });
    double mean_one = 0.0, var_one = 0.0, var_light = 0.0, var_direct = 0.0;
    double sum4 = 0.0, sum4_2 = 0.0, sum22 = 0.0, sum22_2 = 0.0, sum_d = 0.0, sum_d2 = 0.0;
    for (const auto& p : v) {
      const double one = 0.5 * (p[0] + p[1]);
      const double d4 = 0.5 * (p[2] + p[3]) - one, d22 = p[4] - one, d_direct = 0.5 * (p[5] + p[6]) - one;
      sum4 += d4, sum4_2 += d4 * d4, sum22 += d22, sum22_2 += d22 * d22, sum_d += d_direct, sum_d2 += d_direct * d_direct;
      mean_one += one;
      var_one += 0.5 * (p[0] - p[1]) * (p[0] - p[1]);
      var_light += 0.5 * (p[2] - p[3]) * (p[2] - p[3]);
      var_direct += 0.5 * (p[5] - p[6]) * (p[5] - p[6]);
    }
    const double n = static_cast<double>(v.size());
    mean_one /= n;
    const double m4 = sum4 / n, se4 = std::sqrt(std::max(0.0, sum4_2 / n - m4 * m4) / n);
    const double m22 = sum22 / n, se22 = std::sqrt(std::max(0.0, sum22_2 / n - m22 * m22) / n);
    const double md = sum_d / n, se_d = std::sqrt(std::max(0.0, sum_d2 / n - md * md) / n);
    std::cout << render::label_name(label) << " (" << v.size() << " px): one branch " << mean_one
              << "; 4 light branches differ by " << m4 << " +- " << se4 << ", 2 x 2 by " << m22 << " +- " << se22
              << ", direct light at every sample by " << md << " +- " << se_d << "; variance ratios: 4 light / 1 "
              << var_light / var_one << ", direct at every sample / not " << var_direct / var_one << "\n";
    ASSERT_GT(mean_one, 0.0);
    EXPECT_LT(std::abs(m4), 4.0 * se4 + 1e-12) << render::label_name(label);
    EXPECT_LT(std::abs(m22), 4.0 * se22 + 1e-12) << render::label_name(label);
    EXPECT_LT(std::abs(md), 4.0 * se_d + 1e-12) << render::label_name(label);
    // (Measured: 4 light branches 0.80 of the variance on this small render's skin, whose
    // pixels straddle lashes and edges, 0.77 on the sclera (55 pixels), 0.54 on the iris; the
    // direct light at every sample 0.79 on the skin, 0.64 on the sclera.)
    EXPECT_LT(var_light, (label == render::Label::iris ? 0.7 : 0.9) * var_one) << render::label_name(label);
    if (label != render::Label::iris) {
      EXPECT_LT(var_direct, var_one) << render::label_name(label);
    }
  }
  // Bit-identical on one and two threads (a face crop, four light branches).
  auto crop = [&](int threads) {
    std::vector<float> image(40 * 30);
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::parallel_for(0, 30, [&](int j) {
        for (int i = 0; i < 40; ++i) image[static_cast<std::size_t>(j) * 40 + i] = static_cast<float>(integrators[2]->pixel(60 + i, 45 + j));
      });
    });
    return image;
  };
  const auto one = crop(1), two = crop(2);
  EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(float)));
}

// Thin lens: the rays of one pixel from all over the aperture meet on the plane of focus at
// the pinhole ray's point, and spread on another plane into the closed-form circle of
// confusion, radius R_lens |1 - z / z_f| (lens radius f / (2 N)).
TEST(Render, ThinLensFocusesAndBlursAsTheClosedForm) {
  const auto s = make_scene(R"({"camera": {"position_mm": [0, 0, 50], "focal_length_mm": 8,
      "pixel_pitch_um": 5, "f_number": 2, "focus_distance_mm": 40, "distortion": [-0.1, 0, 0, 0, 0]}})");
  const auto& cam = s.camera;
  const Vec2 p_img(400.3, 100.7);
  const auto pinhole = render::camera_ray(cam, p_img, {0.5, 0.5}, false);
  const double lens_radius = 8.0 / (2.0 * 2.0);
  for (const double z : {40.0, 30.0, 55.0}) {
    // The pinhole ray's point on the plane z (camera frame).
    const Vec3 d0 = cam.direction_to_camera(pinhole->direction);
    const Vec3 on_plane = d0 * (z / d0.z());
    for (int i = 0; i < 64; ++i) {
      const Vec2 u((i % 8 + 0.5) / 8, (i / 8 + 0.5) / 8);
      const auto ray = render::camera_ray(cam, p_img, u, true);
      const Vec3 o = cam.to_camera(ray->origin), d = cam.direction_to_camera(ray->direction);
      EXPECT_NEAR(o.z(), 0.0, 1e-12);
      // The lens point is the concentric disc sample scaled by f / (2 N).
      const Vec2 lens = render::sample_concentric_disc(u) * lens_radius;
      EXPECT_NEAR(o.x(), lens.x(), 1e-12);
      EXPECT_NEAR(o.y(), lens.y(), 1e-12);
      // Through the in-focus point: on the plane z the ray is off the pinhole ray's point by
      // the lens offset times (1 - z / z_focus), the circle of confusion.
      const Vec3 hit = o + d * ((z - o.z()) / d.z());
      const Vec3 expected = on_plane + Vec3(lens.x(), lens.y(), 0.0) * (1.0 - z / 40.0);
      EXPECT_LT((hit - expected).norm(), 1e-9) << "z " << z;
    }
  }
  // In focus, the point is imaged exactly at p_img through the distortion model.
  const Vec3 p_focus = pinhole->origin + pinhole->direction * (40.0 / cam.direction_to_camera(pinhole->direction).z());
  const auto back = cam.project_world_point(p_focus);
  ASSERT_TRUE(back.has_value());
  EXPECT_LT((*back - p_img).norm(), 1e-9);
}

// ---- float precision far from the origin -------------------------------------------------

/// The mean radiance of a scene (every camera sample shading, 4 per pixel), rendered as
/// `eyeray render` does (the face's meshes in Embree's single precision).
double mean_radiance(const scene::Json& document) {
  const auto d = scene::parse_scene(document, std::filesystem::path(EYERAY_SOURCE_DIR) / "examples");
  const auto s = scene::build_scene(d);
  const eyeray::pipeline::SceneRenderer renderer(d, s);
  const auto image = renderer.render();
  double sum = 0.0;
  for (const float v : image) sum += v;
  return sum / static_cast<double>(image.size());
}

/// An example at 80 x 60 pixels (the same field of view), 4 samples, no lens and no sensor.
scene::Json small_example(const std::string& name) {
  scene::Json d = scene::read_json_file(std::filesystem::path(EYERAY_SOURCE_DIR) / "examples" / name);
  auto& c = d["camera"];
  c["pixel_pitch_um"] = c.value("pixel_pitch_um", 3.0) * c["resolution_px"][0].get<double>() / 80.0;
  c["resolution_px"] = {80, 60};
  c.erase("f_number");
  d.erase("sensor");
  d["render"] = {{"samples_per_pixel", 4}, {"shading_samples_per_pixel", 0}, {"max_bounces", 2}};
  return d;
}

// The face's triangles and hairs are single precision: far from the origin a hit is off the
// surface by float roundings of its coordinates, and rays that leave it from 1e-4 mm off fell
// back onto it (a face 1e4 mm from the origin rendered 36 % darker, one at 1e5 mm 45 %). The
// offset grows with the coordinates: the same face anywhere in the world renders the same.
TEST(FloatPrecision, AFaceFarFromTheOriginRendersAsAtTheOrigin) {
  const scene::Json base = small_example("near-eye-face.json");
  const double at_origin = mean_radiance(base);
  ASSERT_GT(at_origin, 0.0);
  for (const double shift : {1e4, 99000.0}) {
    scene::Json d = base;
    auto add = [&](scene::Json& v) {
      for (auto& x : v) x = x.get<double>() + shift;
    };
    add(d["eye"]["position_mm"]);
    add(d["eye"]["gaze"]["target_mm"]);
    add(d["camera"]["position_mm"]);
    add(d["camera"]["look_at_mm"]);
    for (auto& led : d["leds"]) add(led["position_mm"]);
    const double shifted = mean_radiance(d);
    EXPECT_NEAR(shifted / at_origin, 1.0, 0.02) << "shifted by " << shift << " mm in x, y and z";
  }
}

// The same from the camera's side: a camera 30 times as far (18 m, with a 30 times longer
// lens, the LEDs as far and as much brighter) sees the face as the one at 600 mm does (a
// 1e-4 mm offset rendered it 45 % darker).
TEST(FloatPrecision, AFarCameraSeesTheFaceAsANearOne) {
  const scene::Json base = small_example("remote-face.json");
  auto farther = [&](double k) {
    scene::Json d = base;
    const auto& look = d["camera"]["look_at_mm"];
    auto away = [&](scene::Json& p) {
      for (int i = 0; i < 3; ++i) p[i] = look[i].get<double>() + k * (p[i].get<double>() - look[i].get<double>());
    };
    away(d["camera"]["position_mm"]);
    d["camera"]["focal_length_mm"] = k * d["camera"]["focal_length_mm"].get<double>();
    for (auto& led : d["leds"]) {
      away(led["position_mm"]);
      led["radiant_intensity_mw_sr"] = k * k * led.value("radiant_intensity_mw_sr", 5.0);
    }
    return d;
  };
  const double near = mean_radiance(farther(1.0)), far = mean_radiance(farther(30.0));
  ASSERT_GT(near, 0.0);
  EXPECT_NEAR(far / near, 1.0, 0.03);
}

}  // namespace
