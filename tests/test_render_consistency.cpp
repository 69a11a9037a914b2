// The core promise, on noise-free renders: the 0.5 iso-line of the rendered pupil coverage
// (traced through Embree, refracted by vector Snell's law) fits an ellipse within 0.05 px
// (centre) and 0.1 px (axes) of the analytic ground-truth ellipse, over a sweep of gaze
// angles and camera positions. The ellipse of the iso-line is fitted by OpenCV.
#include <gtest/gtest.h>

#include <iostream>
#include <opencv2/imgproc.hpp>

#include "test_support.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec3;
using namespace eyeray::model;
namespace render = eyeray::render;
namespace truth = eyeray::truth;

struct View {
  const char* name;
  Vec3 camera;
  double fx_px;
  std::array<double, 5> distortion;
};

TEST(RenderConsistency, PupilCoverageIsoLineMatchesTheAnalyticEllipse) {
  const View views[] = {
      {"near-eye", {8.0, -24.0, 36.0}, 933.0, {-0.05, 0.01, 0.0, 0.0, 0.0}},
      {"frontal", {0.0, 0.0, 60.0}, 1200.0, {}},
      {"side", {-30.0, 6.0, 40.0}, 1100.0, {}},
  };
  double worst_centre = 0.0, worst_axes = 0.0, worst_iso = 0.0, worst_iso_rms = 0.0;
  int cases = 0, elliptic_cases = 0;
  for (const auto& view : views) {
    for (const auto& [gaze_h, gaze_v] : {std::pair{0.0, 0.0}, std::pair{20.0, 10.0},
                                         std::pair{-30.0, -10.0}, std::pair{40.0, 0.0}}) {
      CameraParameters c;
      c.position_mm = view.camera;
      c.rotation_world_from_camera = look_at_rotation(view.camera, {0.0, 0.0, 10.0}, Vec3::UnitY());
      c.intrinsics.fx_px = c.intrinsics.fy_px = view.fx_px;
      c.intrinsics.distortion = view.distortion;
      const Camera camera(c);
      EyeParameters e;
      e.geometry.pupil_radius_mm = 2.5;
      e.gaze.horizontal_deg = gaze_h;
      e.gaze.vertical_deg = gaze_v;
      const Eye eye = Eye::build(e);
      // A dense analytic contour: its ellipse and the curve itself for the pointwise check.
      truth::Options options;
      options.pupil_contour_points = 1024;
      const auto t = truth::compute_ground_truth(camera, eye, {}, options);
      if (t.pupil.valid_count < options.pupil_contour_points) continue;  // fully visible only
      ASSERT_TRUE(t.pupil.ellipse);
      const auto& expected = t.pupil.ellipse->ellipse;
      // Render a window around the analytic ellipse.
      const int margin = 4;
      const int half = static_cast<int>(std::ceil(expected.semi_major)) + margin;
      render::PixelRegion region{static_cast<int>(expected.centre.x()) - half,
                                 static_cast<int>(expected.centre.y()) - half, 2 * half + 1,
                                 2 * half + 1};
      const render::RayTracer tracer(eye, {});
      const auto cov = render::render_coverage(camera, tracer, eye.geometry().cornea_refractive_index,
                                               region, 12);
      const auto pts = eyeray::test_support::iso_points(cov, render::Label::pupil);
      ASSERT_GT(pts.size(), 50u);
      // Pointwise: every iso-line point lies on the analytic contour (distance to the dense
      // polyline through the 1024 exact contour points; chords sag < 1e-3 px).
      double worst_point = 0.0, sum2 = 0.0;
      std::vector<cv::Point2f> on_contour;  // the closest analytic contour point of each
      for (const auto& q : pts) {
        double best = 1e300;
        Eigen::Vector2d closest;
        const auto& cp = t.pupil.points;
        for (std::size_t i = 0; i < cp.size(); ++i) {
          const auto& p0 = *cp[i].p_img;
          const auto& p1 = *cp[(i + 1) % cp.size()].p_img;
          const Eigen::Vector2d d = p1 - p0, w = Eigen::Vector2d(q.x, q.y) - p0;
          const double s = std::clamp(w.dot(d) / d.squaredNorm(), 0.0, 1.0);
          if ((w - s * d).norm() < best) {
            best = (w - s * d).norm();
            closest = p0 + s * d;
          }
        }
        on_contour.emplace_back(static_cast<float>(closest.x()), static_cast<float>(closest.y()));
        worst_point = std::max(worst_point, best);
        sum2 += best * best;
      }
      const double rms_point = std::sqrt(sum2 / pts.size());
      worst_iso = std::max(worst_iso, worst_point);
      worst_iso_rms = std::max(worst_iso_rms, rms_point);
      EXPECT_LT(worst_point, 0.06) << view.name << " gaze " << gaze_h << "," << gaze_v;
      EXPECT_LT(rms_point, 0.02) << view.name << " gaze " << gaze_h << "," << gaze_v;

      // Ellipses: the iso-line's against the analytic contour's, sampled alike (the closest
      // contour points), so that the comparison measures rendering, not sampling.
      const cv::RotatedRect fit = cv::fitEllipse(pts);
      const cv::RotatedRect ref = cv::fitEllipse(on_contour);
      auto axes = [](const cv::RotatedRect& r) {
        return std::pair{0.5 * std::max(r.size.width, r.size.height), 0.5 * std::min(r.size.width, r.size.height)};
      };
      const auto [a, b] = axes(fit);
      const auto [ra, rb] = axes(ref);
      const double centre_err = std::hypot(fit.center.x - ref.center.x, fit.center.y - ref.center.y);
      const double axes_err = std::max(std::abs(a - ra), std::abs(b - rb));
      worst_centre = std::max(worst_centre, centre_err);
      worst_axes = std::max(worst_axes, axes_err);
      EXPECT_LT(centre_err, 0.05) << view.name << " gaze " << gaze_h << "," << gaze_v;
      EXPECT_LT(axes_err, 0.1) << view.name << " gaze " << gaze_h << "," << gaze_v;
      // Against the truth file's ellipse itself (fitted to points uniform in pupil angle):
      // the same wherever the refracted contour is an ellipse to 0.3 px rms. Beyond that the
      // best-fitting ellipse depends on how the contour is sampled (uniformly in pupil angle
      // for the truth file, uniformly along the boundary pixels here), and the difference,
      // which is not a rendering error, is only reported.
      const double truth_centre_err = std::hypot(fit.center.x - expected.centre.x(), fit.center.y - expected.centre.y());
      const double truth_axes_err = std::max(std::abs(a - expected.semi_major), std::abs(b - expected.semi_minor));
      if (t.pupil.ellipse->rms_distance_px < 0.3) {
        EXPECT_LT(truth_centre_err, 0.05) << view.name << " gaze " << gaze_h << "," << gaze_v;
        EXPECT_LT(truth_axes_err, 0.1) << view.name << " gaze " << gaze_h << "," << gaze_v;
        ++elliptic_cases;
      }
      std::cout << view.name << " gaze " << gaze_h << "," << gaze_v << ": contour non-ellipticity "
                << t.pupil.ellipse->rms_distance_px << " px rms; vs truth ellipse: centre "
                << truth_centre_err << ", axes " << truth_axes_err << " px\n";
      ++cases;
    }
  }
  EXPECT_GE(cases, 8);
  EXPECT_GE(elliptic_cases, 8);
  std::cout << cases << " views; worst centre error " << worst_centre << " px, worst axis error "
            << worst_axes << " px; iso-line to contour: worst " << worst_iso << " px, worst rms "
            << worst_iso_rms << " px\n";
}

}  // namespace

#include <tbb/global_control.h>

namespace {

TEST(RenderDeterminism, CoverageIsBitIdenticalOnOneAndTwoThreads) {
  CameraParameters c;
  c.position_mm = {8.0, -24.0, 36.0};
  c.rotation_world_from_camera = look_at_rotation(c.position_mm, {0.0, 0.0, 10.0}, Vec3::UnitY());
  c.intrinsics.fx_px = c.intrinsics.fy_px = 933.0;
  LedParameters l;
  l.position_mm = {-12.0, -20.0, 34.0};
  l.aim_direction = -l.position_mm.normalized();
  const Camera camera(c);
  const Eye eye = Eye::build(EyeParameters{});
  const render::RayTracer tracer(eye, {Led(l)});
  auto run = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return render::render_coverage(camera, tracer, 1.3375, {200, 150, 240, 180}, 4);
  };
  const auto one = run(1), two = run(2);
  for (int k = 0; k < render::label_count; ++k) EXPECT_EQ(one.coverage[k], two.coverage[k]);
  EXPECT_EQ(one.glint, two.glint);
  EXPECT_EQ(one.label, two.label);
  // The view is not trivial: it holds pupil, iris, sclera and a glint. (Coverage uses no
  // random numbers and sums each pixel serially; the radiance renderer's keyed random
  // samples will get their own test.)
  int glint_pixels = 0;
  for (const float g : one.glint) glint_pixels += g > 0.0f;
  EXPECT_GT(glint_pixels, 0);
  for (const auto l : {render::Label::pupil, render::Label::iris, render::Label::sclera}) {
    int pixels = 0;
    for (const auto v : one.label) pixels += v == static_cast<std::uint8_t>(l);
    EXPECT_GT(pixels, 100) << render::label_name(l);
  }
}

}  // namespace

namespace {

TEST(RenderConsistency, GlintCoverageCentroidAndAreaMatchTheAnalyticGlint) {
  CameraParameters c;
  c.position_mm = {8.0, -24.0, 36.0};
  c.rotation_world_from_camera = look_at_rotation(c.position_mm, {0.0, 0.0, 10.0}, Vec3::UnitY());
  c.intrinsics.fx_px = c.intrinsics.fy_px = 2000.0;  // glints several pixels wide
  c.intrinsics.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  const Camera camera(c);
  const Eye eye = Eye::build(EyeParameters{});
  std::vector<Led> leds;
  for (const Vec3& p : {Vec3(-12.0, -20.0, 34.0), Vec3(24.0, -16.0, 30.0)}) {
    LedParameters l;
    l.position_mm = p;
    l.aim_direction = -p.normalized();
    l.radius_mm = 1.5;
    leds.emplace_back(l);
  }
  const auto t = truth::compute_ground_truth(camera, eye, leds, truth::Options{});
  const render::RayTracer tracer(eye, leds);
  int checked = 0;
  for (const auto& g : t.glints) {
    ASSERT_TRUE(g.visible && g.image_ellipse);
    const int half = static_cast<int>(std::ceil(g.image_ellipse->semi_major)) + 3;
    const render::PixelRegion region{static_cast<int>(g.p_img->x()) - half,
                                     static_cast<int>(g.p_img->y()) - half, 2 * half + 1, 2 * half + 1};
    const auto cov = render::render_coverage(camera, tracer, 1.3375, region, 16);
    double area = 0.0, sx = 0.0, sy = 0.0;
    for (int y = 0; y < region.height; ++y)
      for (int x = 0; x < region.width; ++x) {
        const double w = cov.glint[y * region.width + x];
        area += w;
        sx += w * (region.x0 + x);
        sy += w * (region.y0 + y);
      }
    ASSERT_GT(area, 1.0);
    // The label image says `glint` well inside the truth's glint ellipse and not well
    // outside it (the first-order ellipse is within ~1 % of the true outline).
    int inside = 0;
    for (int y = 0; y < region.height; ++y)
      for (int x = 0; x < region.width; ++x) {
        const Eigen::Vector2d p(region.x0 + x, region.y0 + y);
        const double d = truth::distance_to_ellipse(*g.image_ellipse, p);
        const bool in = truth::conic_from_ellipse(*g.image_ellipse)(p) < 0.0;
        const bool labelled = cov.label[y * region.width + x] == static_cast<std::uint8_t>(render::Label::glint);
        if (in && d > 1.0) {
          EXPECT_TRUE(labelled) << "pixel " << p.transpose();
          ++inside;
        }
        if (!in && d > 1.0) {
          EXPECT_FALSE(labelled) << "pixel " << p.transpose();
        }
      }
    EXPECT_GT(inside, 0);
    const Eigen::Vector2d centroid(sx / area, sy / area);
    EXPECT_LT((centroid - *g.p_img).norm(), 0.3) << "led " << g.led_index;
    const double expected_area = M_PI * g.image_ellipse->semi_major * g.image_ellipse->semi_minor;
    EXPECT_NEAR(area, expected_area, 0.03 * expected_area) << "led " << g.led_index;
    std::cout << "glint " << g.led_index << ": centroid off by " << (centroid - *g.p_img).norm()
              << " px, area " << area << " vs " << expected_area << " px^2\n";
    ++checked;
  }
  EXPECT_EQ(checked, 2);
}

}  // namespace

#include <random>

namespace {

// Independent nearest hit against the eye's surfaces, written here from the definitions.
struct RefHit {
  render::Surface surface;
  double t;
};
std::optional<RefHit> reference_hit(const Eye& eye, const std::vector<Led>& leds, const Vec3& o,
                                    const Vec3& d, double t_min) {
  const auto& g = eye.geometry();
  std::optional<RefHit> best;
  auto offer = [&](render::Surface s, double t) {
    if (t > t_min && (!best || t < best->t)) best = RefHit{s, t};
  };
  auto roots = [&](const Vec3& c, double r, auto&& accept) {
    const Vec3 oc = o - c;
    const double b = oc.dot(d), disc = b * b - (oc.squaredNorm() - r * r);
    if (disc < 0.0) return;
    for (const double t : {-b - std::sqrt(disc), -b + std::sqrt(disc)}) accept(t, o + t * d);
  };
  roots(eye.cornea_centre_world(), g.cornea_radius_mm, [&](double t, const Vec3& p) {
    if (eye.to_eye(p).z() > g.limbus_plane_z_mm()) offer(render::Surface::cornea, t);
  });
  roots(eye.eyeball_centre_world(), g.eyeball_radius_mm, [&](double t, const Vec3& p) {
    if ((p - eye.cornea_centre_world()).norm() > g.cornea_radius_mm) offer(render::Surface::sclera, t);
  });
  const Vec3 o_eye = eye.to_eye(o), d_eye = eye.rotation_world_from_eye().transpose() * d;
  if (std::abs(d_eye.z()) > 0.0) {
    const double t = (g.iris_plane_z_mm() - o_eye.z()) / d_eye.z();
    const Vec3 q = o_eye + t * d_eye;
    const double rho = std::hypot(q.x(), q.y());
    if (rho <= g.iris_radius_mm)
      offer(rho < g.pupil_radius_mm ? render::Surface::pupil : render::Surface::iris, t);
  }
  for (const auto& led : leds)
    roots(led.position_world(), led.parameters().radius_mm,
          [&](double t, const Vec3&) { offer(render::Surface::led, t); });
  return best;
}

TEST(RayTracer, NearestHitsMatchAnIndependentComputation) {
  EyeParameters ep;
  ep.gaze.horizontal_deg = 15.0;
  ep.gaze.vertical_deg = -5.0;
  const Eye eye = Eye::build(ep);
  LedParameters lp;
  lp.position_mm = {20.0, 0.0, 40.0};
  const std::vector<Led> leds{Led(lp)};
  const render::RayTracer tracer(eye, leds);
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::array<int, 5> seen{};
  for (int i = 0; i < 20000; ++i) {
    // Half the rays from outside (camera-like), half from inside the eye (as after refraction).
    const bool inside = i % 2 == 1;
    const Vec3 origin = inside ? eye.to_world(Vec3(3.0 * gauss(rng), 3.0 * gauss(rng), 10.0 + 0.2 * gauss(rng)))
                               : Vec3(30.0 * gauss(rng), 30.0 * gauss(rng), 60.0 + 10.0 * gauss(rng));
    const Vec3 target = (i % 10 == 0)  // some rays towards the LED
                            ? Vec3(lp.position_mm + 1.5 * Vec3(gauss(rng), gauss(rng), gauss(rng)))
                            : eye.to_world(Vec3(6.0 * gauss(rng), 6.0 * gauss(rng), 8.0 + 4.0 * gauss(rng)));
    const Vec3 d = (target - origin).normalized();
    const auto hit = tracer.intersect(origin, d);
    const auto ref = reference_hit(eye, leds, origin, d, 1e-7);
    ASSERT_EQ(hit.has_value(), ref.has_value()) << "ray " << i;
    EXPECT_EQ(tracer.occluded(origin, d), ref.has_value());
    if (!hit) continue;
    EXPECT_EQ(static_cast<int>(hit->surface), static_cast<int>(ref->surface)) << "ray " << i;
    EXPECT_NEAR(hit->t, ref->t, 1e-9 * (1.0 + ref->t)) << "ray " << i;
    EXPECT_FALSE(tracer.occluded(origin, d, 1e-7, ref->t - 1e-7)) << "ray " << i;
    ++seen[static_cast<int>(ref->surface)];
  }
  // Every kind of surface is exercised.
  for (int k = 0; k < 5; ++k) EXPECT_GT(seen[k], 20) << "surface " << k;
}

}  // namespace
