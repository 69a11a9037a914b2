// Tests of the analytic ground truth against independent computations: a brute-force search
// over a dense fan of camera rays traced forward by separate code (intersection, vector
// Snell's law, plane hit), OpenCV's projectPoints for the final pixels, the paraxial
// single-surface refraction formula, and sampling of the glint's extent.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <iostream>
#include <random>

#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::deg_to_rad;
using eyeray::core::Vec2;
using eyeray::core::Vec3;
using namespace eyeray::model;
namespace truth = eyeray::truth;

struct EyeScene {
  Camera camera;
  Eye eye;
  std::vector<Led> leds;
};

EyeScene make_setup(const Vec3& camera_position, const Vec3& look_at, double fx_px,
                 std::array<double, 5> distortion, double gaze_h_deg, double gaze_v_deg,
                 std::vector<Vec3> led_positions = {}, EyeGeometry geometry = legrand_geometry()) {
  CameraParameters c;
  c.position_mm = camera_position;
  c.rotation_world_from_camera = look_at_rotation(camera_position, look_at, Vec3::UnitY());
  c.intrinsics.width_px = 640;
  c.intrinsics.height_px = 480;
  c.intrinsics.fx_px = c.intrinsics.fy_px = fx_px;
  c.intrinsics.cx_px = 319.5;
  c.intrinsics.cy_px = 239.5;
  c.intrinsics.distortion = distortion;
  EyeParameters e;
  e.geometry = geometry;
  e.gaze.horizontal_deg = gaze_h_deg;
  e.gaze.vertical_deg = gaze_v_deg;
  std::vector<Led> leds;
  for (const auto& p : led_positions) {
    LedParameters l;
    l.position_mm = p;
    l.aim_direction = (Vec3::Zero() - p).normalized();
    l.radius_mm = 1.0;
    leds.emplace_back(l);
  }
  return {Camera(c), Eye::build(e), leds};
}

// ---- independent forward tracing (no code shared with src/truth) ---------------------------

std::optional<double> sphere_entry(const Vec3& o, const Vec3& d, const Vec3& centre, double r) {
  const Vec3 oc = o - centre;
  const double b = oc.dot(d), c = oc.dot(oc) - r * r;
  const double disc = b * b - c;
  if (disc < 0.0) return std::nullopt;
  const double s = -b - std::sqrt(disc);
  if (s <= 0.0) return std::nullopt;
  return s;
}

Vec3 refract(const Vec3& d, const Vec3& n, double eta) {
  const double cos_i = -d.dot(n);
  const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  return eta * d + (eta * cos_i - std::sqrt(k)) * n;
}

Vec3 ray_direction(const Camera& camera, const Vec2& m) {
  return (camera.rotation_world_from_camera() * Vec3(m.x(), m.y(), 1.0)).normalized();
}

struct CorneaHit {
  Vec3 point, normal, dir;
};

// The camera ray through normalised image point m, where it enters the cornea (not the
// sclera, not behind the eyeball).
std::optional<CorneaHit> hit_cornea(const EyeScene& s, const Vec2& m) {
  const auto& g = s.eye.geometry();
  const Vec3 o = s.camera.position_world();
  const Vec3 d = ray_direction(s.camera, m);
  const Vec3 k = s.eye.cornea_centre_world();
  const auto t = sphere_entry(o, d, k, g.cornea_radius_mm);
  if (!t) return std::nullopt;
  const Vec3 p = o + *t * d;
  if (s.eye.to_eye(p).z() <= g.limbus_plane_z_mm()) return std::nullopt;  // sclera region
  if (const auto te = sphere_entry(o, d, s.eye.eyeball_centre_world(), g.eyeball_radius_mm);
      te && *te < *t)
    return std::nullopt;  // the eyeball is in the way
  return CorneaHit{p, (p - k) / g.cornea_radius_mm, d};
}

// Where the refracted camera ray through m meets the iris plane, in eye coordinates (x, y).
std::optional<Vec2> trace_to_iris_plane(const EyeScene& s, const Vec2& m) {
  const auto hit = hit_cornea(s, m);
  if (!hit) return std::nullopt;
  const auto& g = s.eye.geometry();
  const Vec3 t = refract(hit->dir, hit->normal, 1.0 / g.cornea_refractive_index);
  const Vec3 p_eye = s.eye.to_eye(hit->point);
  const Vec3 t_eye = s.eye.rotation_world_from_eye().transpose() * t;
  const double lambda = (g.iris_plane_z_mm() - p_eye.z()) / t_eye.z();
  if (!(lambda > 0.0)) return std::nullopt;
  const Vec3 q = p_eye + lambda * t_eye;
  return Vec2(q.x(), q.y());
}

// Offset of the reflected camera ray through m from the LED centre (closest approach).
std::optional<Vec3> glint_offset(const EyeScene& s, const Vec2& m, const Vec3& led) {
  const auto hit = hit_cornea(s, m);
  if (!hit) return std::nullopt;
  const Vec3 r = hit->dir - 2.0 * hit->dir.dot(hit->normal) * hit->normal;
  const Vec3 w = led - hit->point;
  return hit->point + w.dot(r) * r - led;
}

// Brute force: the normalised image point whose forward image is `target` (2-D), by a dense
// grid search around `m_guess` followed by Newton iterations. Returns it with the residual.
template <typename Forward>
std::optional<std::pair<Vec2, double>> invert(const Forward& forward, const Vec2& target,
                                              const Vec2& m_guess, double half_width, int steps) {
  Vec2 best = m_guess;
  double best_err = 1e300;
  for (int i = -steps; i <= steps; ++i) {
    for (int j = -steps; j <= steps; ++j) {
      const Vec2 m = m_guess + half_width * Vec2(double(i) / steps, double(j) / steps);
      if (const auto f = forward(m)) {
        const double err = (*f - target).norm();
        if (err < best_err) {
          best_err = err;
          best = m;
        }
      }
    }
  }
  if (best_err > 1e299) return std::nullopt;
  Vec2 m = best;
  for (int it = 0; it < 30; ++it) {
    const auto f0 = forward(m);
    if (!f0) return std::nullopt;
    const Vec2 r = *f0 - target;
    best_err = r.norm();
    if (best_err < 1e-13) break;
    const double h = 1e-7;
    const auto fx = forward(m + Vec2(h, 0)), fy = forward(m + Vec2(0, h));
    if (!fx || !fy) break;
    Eigen::Matrix2d j;
    j.col(0) = (*fx - *f0) / h;
    j.col(1) = (*fy - *f0) / h;
    m -= j.inverse() * r;
  }
  const auto f_final = forward(m);
  if (!f_final) return std::nullopt;
  return std::make_pair(m, (*f_final - target).norm());
}

// Pixel of normalised image point m by OpenCV's projectPoints (independent distortion code).
Vec2 opencv_pixel(const Camera& camera, const Vec2& m) {
  const auto& in = camera.intrinsics();
  const cv::Matx33d k(in.fx_px, 0, in.cx_px, 0, in.fy_px, in.cy_px, 0, 0, 1);
  std::vector<double> dist(in.distortion.begin(), in.distortion.end());
  std::vector<cv::Point3d> obj{{m.x(), m.y(), 1.0}};
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, img);
  return {img[0].x, img[0].y};
}

Vec2 unrefracted_normalised(const Camera& camera, const Vec3& p_world) {
  const Vec3 p = camera.to_camera(p_world);
  return {p.x() / p.z(), p.y() / p.z()};
}

// ---- the pupil contour against the brute force -------------------------------------------

struct SweepCase {
  const char* name;
  Vec3 camera;
  Vec3 look_at;
  double fx_px;
  std::array<double, 5> distortion;
};

const SweepCase sweep_cases[] = {
    {"near-eye-below", {8.0, -24.0, 36.0}, {0.0, 0.0, 10.0}, 933.0, {-0.05, 0.01, 0.001, -0.002, 0.0}},
    {"on-axis", {0.0, 0.0, 60.0}, {0.0, 0.0, 10.0}, 1200.0, {0.0, 0.0, 0.0, 0.0, 0.0}},
    {"temporal-side", {-35.0, 5.0, 30.0}, {0.0, 0.0, 10.0}, 900.0, {0.02, 0.0, 0.0, 0.0, 0.0}},
    {"remote", {0.0, -80.0, 600.0}, {0.0, 0.0, 10.0}, 7000.0, {0.0, 0.0, 0.0, 0.0, 0.0}},
};

TEST(PupilAndIrisContours, MatchBruteForceForwardTracing) {
  int checked = 0, checked_invalid = 0;
  double worst_px = 0.0;
  for (const auto& sc : sweep_cases) {
    for (const double gaze_h : {0.0, 20.0, 40.0}) {
      for (const double gaze_v : {-15.0, 10.0}) {
        const EyeScene s = make_setup(sc.camera, sc.look_at, sc.fx_px, sc.distortion, gaze_h, gaze_v);
        truth::Options opt;
        opt.pupil_contour_points = 16;
        opt.iris_contour_points = 16;
        opt.limbus_contour_points = 8;
        const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, opt);
        const auto& g = s.eye.geometry();
        for (const auto* contour : {&t.pupil, &t.iris}) {
        const double radius_mm = contour == &t.pupil ? g.pupil_radius_mm : g.iris_radius_mm;
        for (const auto& p : contour->points) {
          const Vec3 q_eye = s.eye.to_eye(p.p_world);
          const Vec2 target(q_eye.x(), q_eye.y());
          ASSERT_NEAR(std::hypot(q_eye.x(), q_eye.y()), radius_mm, 1e-12);
          const Vec2 guess = unrefracted_normalised(s.camera, p.p_world);
          const auto forward = [&](const Vec2& m) { return trace_to_iris_plane(s, m); };
          auto found = invert(forward, target, guess, 0.08, 120);
          if (p.valid && !(found && found->second < 1e-9)) {
            // Near grazing the visible set of rays is a thin sliver that the coarse grid can
            // miss: search finely (+-3 px) around the ray the truth reports, then verify by
            // the same forward tracing.
            const Vec2 m_truth = unrefracted_normalised(s.camera, p.surface_world);
            found = invert(forward, target, m_truth, 3.0 / sc.fx_px, 60);
          }
          const bool brute_visible = found && found->second < 1e-9;
          if (p.valid) {
            ASSERT_TRUE(brute_visible) << sc.name << " gaze " << gaze_h << "," << gaze_v
                                       << " angle " << p.angle_deg;
            const Vec2 brute_px = opencv_pixel(s.camera, found->first);
            worst_px = std::max(worst_px, (brute_px - *p.p_img).norm());
            EXPECT_LT((brute_px - *p.p_img).norm(), 0.01)
                << sc.name << " gaze " << gaze_h << "," << gaze_v << " angle " << p.angle_deg;
            ++checked;
          } else {
            ++checked_invalid;
            EXPECT_FALSE(brute_visible) << sc.name << " gaze " << gaze_h << "," << gaze_v
                                        << " angle " << p.angle_deg;
          }
        }
        }
      }
    }
  }
  EXPECT_GT(checked, 200);
  EXPECT_GT(checked_invalid, 10);  // the sweep includes hidden points too
  std::cout << "valid points " << checked << ", hidden " << checked_invalid
            << ", worst disagreement " << worst_px << " px\n";
}

TEST(PupilContour, SnellsLawHoldsAtEverySolvedPoint) {
  const EyeScene s = make_setup({8.0, -24.0, 36.0}, {0.0, 0.0, 10.0}, 933.0, {}, 15.0, 5.0);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
  const double n = s.eye.geometry().cornea_refractive_index;
  int valid = 0;
  for (const auto* contour : {&t.pupil, &t.iris}) {
    for (const auto& p : contour->points) {
      if (!p.valid) continue;
      ++valid;
      const Vec3 normal = (p.surface_world - s.eye.cornea_centre_world()).normalized();
      const Vec3 d_in = (p.surface_world - s.camera.position_world()).normalized();
      const Vec3 d_out = (p.p_world - p.surface_world).normalized();
      // Sine law with sign (tangential components) and coplanarity, as one vector identity.
      EXPECT_LT((d_in.cross(normal) - n * d_out.cross(normal)).norm(), 1e-9);
      EXPECT_NEAR((p.surface_world - s.eye.cornea_centre_world()).norm(),
                  s.eye.geometry().cornea_radius_mm, 1e-12);
    }
  }
  EXPECT_GT(valid, 80);
}

// ---- paraxial limit ------------------------------------------------------------------------

// Single spherical surface (light from the pupil, in the aqueous of index n, out to air):
// n / s_o + 1 / s_i = (1 - n) / R with R = -r (centre of curvature on the incoming side).
// The virtual image lies |s_i| behind the apex, magnified m = -(n s_i) / s_o.
struct Paraxial {
  double magnification, image_depth_mm;
};
Paraxial paraxial(const EyeGeometry& g) {
  const double n = g.cornea_refractive_index, s_o = g.iris_depth_mm;
  const double inv_si = (1.0 - n) / (-g.cornea_radius_mm) - n / s_o;
  const double s_i = 1.0 / inv_si;
  return {-(n * s_i) / s_o, -s_i};
}

TEST(PupilContour, FarOnAxisCameraSeesTheParaxialMagnification) {
  const Paraxial px = paraxial(legrand_geometry());
  EXPECT_NEAR(px.magnification, 1.13, 0.005);  // the "about 1.13"
  const double distance_mm = 1e6;
  const double fx = 1e9;  // keeps a tiny pupil many pixels wide
  for (const double pupil_mm : {1e-3, 2.0}) {
    EyeGeometry g = legrand_geometry();
    g.pupil_radius_mm = pupil_mm;
    const EyeScene s = make_setup({0.0, 0.0, g.apex_z_mm() + distance_mm}, {0.0, 0.0, 0.0},
                               pupil_mm < 1.0 ? fx : fx * 1e-3, {}, 0.0, 0.0, {}, g);
    truth::Options opt;
    const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, opt);
    ASSERT_EQ(t.pupil.valid_count, 64);
    ASSERT_TRUE(t.pupil.ellipse);
    const auto& e = t.pupil.ellipse->ellipse;
    EXPECT_NEAR(e.semi_major / e.semi_minor, 1.0, 1e-9);
    EXPECT_NEAR(e.centre.x(), 319.5, 1e-6);
    EXPECT_NEAR(e.centre.y(), 239.5, 1e-6);
    const double f = s.camera.intrinsics().fx_px;
    const double apparent_mm = e.semi_major / f * (distance_mm + px.image_depth_mm);
    const double m = apparent_mm / pupil_mm;
    if (pupil_mm < 1.0) {
      EXPECT_NEAR(m, px.magnification, 1e-6 * px.magnification);
    } else {
      // A 2 mm pupil is not paraxial; spherical aberration changes m by well under 2 %.
      EXPECT_NEAR(m, px.magnification, 0.02 * px.magnification);
    }
    // On the axis the refracted pupil centre is the ellipse centre.
    ASSERT_TRUE(t.pupil_centre_refracted.p_img);
    EXPECT_NEAR((*t.pupil_centre_refracted.p_img - e.centre).norm(), 0.0, 1e-6);
  }
}

TEST(PupilContour, ObliqueViewSeparatesRefractedCentreFromEllipseCentre) {
  const EyeScene s = make_setup({8.0, -24.0, 36.0}, {0.0, 0.0, 10.0}, 933.0, {}, 0.0, 0.0);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
  ASSERT_TRUE(t.pupil.ellipse);
  ASSERT_TRUE(t.pupil_centre_refracted.valid);
  // Perspective and refraction both move the centre of the imaged ellipse off the image of
  // the circle's centre; at 35 degrees and 44 mm the gap is a sizeable fraction of a pixel.
  EXPECT_GT((*t.pupil_centre_refracted.p_img - t.pupil.ellipse->ellipse.centre).norm(), 0.05);
  // The fitted ellipse describes the contour closely but not exactly (refraction).
  EXPECT_GT(t.pupil.ellipse->rms_distance_px, 0.0);
  EXPECT_LT(t.pupil.ellipse->rms_distance_px, 0.5);
}

// ---- visibility ----------------------------------------------------------------------------

TEST(Visibility, CameraBehindTheEyeSeesNoPupilAndNoGlint) {
  const EyeScene s = make_setup({0.0, 0.0, -60.0}, {0.0, 0.0, 0.0}, 900.0, {}, 0.0, 0.0,
                             {{10.0, 0.0, -60.0}});
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
  EXPECT_EQ(t.pupil.valid_count, 0);
  EXPECT_EQ(t.iris.valid_count, 0);
  EXPECT_EQ(t.limbus.valid_count, 0);
  EXPECT_FALSE(t.pupil.ellipse.has_value());
  ASSERT_EQ(t.glints.size(), 1u);
  EXPECT_FALSE(t.glints[0].visible);
}

TEST(Visibility, FrontalCameraSeesTheWholePupilIrisAndLimbus) {
  const EyeScene s = make_setup({0.0, 0.0, 80.0}, {0.0, 0.0, 0.0}, 1500.0, {}, 0.0, 0.0);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
  EXPECT_EQ(t.pupil.valid_count, 64);
  EXPECT_EQ(t.iris.valid_count, 64);
  EXPECT_EQ(t.limbus.valid_count, 64);
  // The limbus is on the surface: its image is the plain projection of the circle.
  ASSERT_TRUE(t.limbus.ellipse);
  const auto& g = s.eye.geometry();
  const double expected_px = 1500.0 * g.limbus_radius_mm() / (80.0 - g.limbus_plane_z_mm());
  EXPECT_NEAR(t.limbus.ellipse->ellipse.semi_major, expected_px, 1e-9 * expected_px);
  EXPECT_NEAR(t.limbus.ellipse->ellipse.semi_minor, expected_px, 1e-9 * expected_px);
}

// Every limbus point against independent ray casting and brute force: where the straight
// line of sight enters neither sphere the point is seen directly, at its plain projection
// (OpenCV); otherwise it can only be seen refracted, from inside the anterior chamber, and
// a brute-force search over camera rays traced into the cornea decides whether it is.
TEST(Visibility, LimbusAgreesWithRayCastingAndBruteForce) {
  int direct = 0, refracted_visible = 0, hidden = 0;
  const std::pair<Vec3, double> views[] = {{{-35.0, 5.0, 30.0}, 30.0}, {{0.0, -35.0, 40.0}, 0.0},
                                           {{8.0, -24.0, 36.0}, 0.0},  {{-30.0, 0.0, 25.0}, 0.0},
                                           // 100 and 105 degrees off the optical axis, 40 mm
                                           // from the corneal centre: the eyeball blocks the
                                           // straight view of part of the limbus
                                           {{40.0 * std::sin(deg_to_rad(100.0)), 0.0,
                                             5.6 + 40.0 * std::cos(deg_to_rad(100.0))}, 0.0},
                                           {{40.0 * std::sin(deg_to_rad(105.0)), 0.0,
                                             5.6 + 40.0 * std::cos(deg_to_rad(105.0))}, 0.0}};
  for (const auto& [camera, gaze_h] : views) {
    const EyeScene s = make_setup(camera, {0.0, 0.0, 5.0}, 900.0, {}, gaze_h, 0.0);
    truth::Options opt;
    opt.limbus_contour_points = 90;
    const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, opt);
    const auto& g = s.eye.geometry();
    const Vec3 k = s.eye.cornea_centre_world();
    for (const auto& p : t.limbus.points) {
      const Vec3 o = s.camera.position_world();
      const Vec3 d = (p.p_world - o).normalized();
      const double dist = (p.p_world - o).norm();
      const auto a = sphere_entry(o, d, k, g.cornea_radius_mm);
      const auto b = sphere_entry(o, d, s.eye.eyeball_centre_world(), g.eyeball_radius_mm);
      const bool clear = std::min(a.value_or(1e300), b.value_or(1e300)) > dist - 1e-6;
      if (clear) {
        ++direct;
        EXPECT_FALSE(p.through_cornea);
        ASSERT_TRUE(p.valid) << "angle " << p.angle_deg;
        EXPECT_LT((opencv_pixel(s.camera, unrefracted_normalised(s.camera, p.p_world)) - *p.p_img).norm(), 1e-9);
        continue;
      }
      EXPECT_TRUE(p.through_cornea);
      const Vec3 l_eye = s.eye.to_eye(p.p_world);
      auto exit_point = [&](const Vec2& m) -> std::optional<Vec2> {
        const auto hit = hit_cornea(s, m);
        if (!hit) return std::nullopt;
        const Vec3 dir = refract(hit->dir, hit->normal, 1.0 / g.cornea_refractive_index);
        const double along = -(hit->point - k).dot(dir);  // second hit of the corneal sphere
        const Vec3 out = s.eye.to_eye(hit->point + 2.0 * along * dir);
        if (out.z() < g.limbus_plane_z_mm() - 0.5) return std::nullopt;
        return Vec2(out.x(), out.y());
      };
      auto found = invert(exit_point, Vec2(l_eye.x(), l_eye.y()),
                          unrefracted_normalised(s.camera, p.p_world), 0.15, 150);
      if (p.valid && !(found && found->second < 1e-9))  // thin slivers: search near the claim
        found = invert(exit_point, Vec2(l_eye.x(), l_eye.y()),
                       unrefracted_normalised(s.camera, p.surface_world), 3.0 / 900.0, 60);
      const bool brute_visible = found && found->second < 1e-9;
      EXPECT_EQ(p.valid, brute_visible) << "camera " << camera.transpose() << " angle " << p.angle_deg;
      if (p.valid && brute_visible) {
        ++refracted_visible;
        EXPECT_LT((opencv_pixel(s.camera, found->first) - *p.p_img).norm(), 0.01);
      } else {
        ++hidden;
      }
    }
  }
  EXPECT_GT(direct, 100);
  EXPECT_GT(refracted_visible, 10);  // the 100/105-degree views see part of it refracted
  EXPECT_GT(hidden, 20);
  std::cout << "limbus: direct " << direct << ", refracted " << refracted_visible << ", hidden "
            << hidden << "\n";
}

// ---- glints --------------------------------------------------------------------------------

TEST(Glints, MatchBruteForceForwardReflection) {
  int checked = 0, checked_hidden = 0;
  for (const auto& sc : sweep_cases) {
    for (const double gaze_h : {-20.0, 0.0, 25.0}) {
      const std::vector<Vec3> leds = {sc.camera + Vec3(-15.0, 3.0, -2.0),
                                      sc.camera + Vec3(18.0, 6.0, -4.0),
                                      sc.camera + Vec3(0.0, 30.0, -10.0)};
      const EyeScene s = make_setup(sc.camera, sc.look_at, sc.fx_px, sc.distortion, gaze_h, 5.0, leds);
      const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
      for (const auto& gl : t.glints) {
        const Vec3 led = s.leds[gl.led_index].position_world();
        // The reflection law at the solved point, by separate vector code.
        const Vec3 d_in = (gl.surface_world - s.camera.position_world()).normalized();
        const Vec3 n = (gl.surface_world - s.eye.cornea_centre_world()).normalized();
        const Vec3 r = d_in - 2.0 * d_in.dot(n) * n;
        EXPECT_LT((r - (led - gl.surface_world).normalized()).norm(), 1e-9);
        if (!gl.visible) {
          // A hidden glint: no camera ray reflected by the cornea proper (inside the limbus,
          // not behind the eyeball) passes through the LED centre. Unbiased search over the
          // whole cornea's image.
          if (gl.relative_intensity <= 0.0 || !gl.in_front_of_camera) continue;
          const Vec3 w = (led - s.eye.cornea_centre_world()).normalized();
          const Vec3 f1 = w.unitOrthogonal(), f2 = w.cross(f1);
          const double dist = (s.eye.cornea_centre_world() - s.camera.position_world()).norm();
          const auto none = invert(
              [&](const Vec2& m) -> std::optional<Vec2> {
                const auto o = glint_offset(s, m, led);
                if (!o) return std::nullopt;
                return Vec2(o->dot(f1), o->dot(f2));
              },
              Vec2::Zero(), unrefracted_normalised(s.camera, s.eye.apex_world()), 9.0 / dist, 150);
          EXPECT_FALSE(none && none->second < 1e-9 && glint_offset(s, none->first, led)->norm() < 1e-9)
              << sc.name << " led " << gl.led_index << " hidden glint found by brute force";
          ++checked_hidden;
          continue;
        }
        // Forward: the camera ray whose reflection passes through the LED centre.
        const Vec2 guess = unrefracted_normalised(s.camera, gl.surface_world);
        const Vec3 e1 = (led - gl.surface_world).normalized().unitOrthogonal();
        const Vec3 e2 = (led - gl.surface_world).normalized().cross(e1);
        const auto found = invert(
            [&](const Vec2& m) -> std::optional<Vec2> {
              const auto o = glint_offset(s, m, led);
              if (!o) return std::nullopt;
              return Vec2(o->dot(e1), o->dot(e2));
            },
            Vec2::Zero(), guess, 0.01, 40);
        ASSERT_TRUE(found && found->second < 1e-9) << sc.name << " led " << gl.led_index;
        EXPECT_LT((opencv_pixel(s.camera, found->first) - *gl.p_img).norm(), 0.01)
            << sc.name << " led " << gl.led_index;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 20);
  EXPECT_GT(checked_hidden, 0);
  std::cout << "glints: visible " << checked << ", hidden " << checked_hidden << "\n";
}

TEST(Glints, ImageEllipseMatchesSampledReflectionOfTheLedSphere) {
  // No distortion, so pixels map linearly to camera rays. The LED is well off to the side,
  // making the glint clearly elliptical.
  for (const double led_radius_mm : {0.5, 2.0}) {
    const Vec3 camera(10.0, -20.0, 40.0);
    const EyeScene base = make_setup(camera, {0.0, 0.0, 10.0}, 2500.0, {}, 10.0, 0.0,
                                  {{45.0, 15.0, 5.0}});
    LedParameters lp = base.leds[0].parameters();
    lp.radius_mm = led_radius_mm;
    const EyeScene s{base.camera, base.eye, {Led(lp)}};
    const auto gl = truth::compute_glint(s.camera, s.eye, s.leds[0], 0);
    ASSERT_TRUE(gl.visible);
    ASSERT_TRUE(gl.image_ellipse);
    const auto& e = *gl.image_ellipse;
    // Sample pixels around the glint; a sample is lit when its reflected ray meets the LED
    // sphere (closest approach to the centre within the radius, LED ahead of the mirror).
    const auto& in = s.camera.intrinsics();
    const double half = 2.0 * e.semi_major, step = e.semi_major / 300.0;
    double count = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (double dy = -half; dy <= half; dy += step) {
      for (double dx = -half; dx <= half; dx += step) {
        const Vec2 p = e.centre + Vec2(dx, dy);
        const Vec2 m((p.x() - in.cx_px) / in.fx_px, (p.y() - in.cy_px) / in.fy_px);
        const auto o = glint_offset(s, m, lp.position_mm);
        if (!o || o->norm() > led_radius_mm) continue;
        count += 1;
        sx += dx; sy += dy; sxx += dx * dx; syy += dy * dy; sxy += dx * dy;
      }
    }
    const double area = count * step * step;
    EXPECT_NEAR(area, M_PI * e.semi_major * e.semi_minor, 0.01 * area) << led_radius_mm;
    // Second moments of a uniform ellipse: eigenvalues a^2 / 4 and b^2 / 4.
    const double mx = sx / count, my = sy / count;
    Eigen::Matrix2d cov;
    cov << sxx / count - mx * mx, sxy / count - mx * my, sxy / count - mx * my,
        syy / count - my * my;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const double a = 2.0 * std::sqrt(eig.eigenvalues()(1)), b = 2.0 * std::sqrt(eig.eigenvalues()(0));
    // First order in the LED radius: a 2 mm LED is allowed a larger error than a 0.5 mm one.
    const double tol = led_radius_mm < 1.0 ? 0.01 : 0.03;
    EXPECT_NEAR(a, e.semi_major, tol * e.semi_major);
    EXPECT_NEAR(b, e.semi_minor, tol * e.semi_minor);
    EXPECT_GT(e.semi_major / e.semi_minor, 1.05);  // the case is genuinely elliptical
    const Eigen::Vector2d major = eig.eigenvectors().col(1);
    double angle = std::fmod(eyeray::core::rad_to_deg(std::atan2(major.y(), major.x())) + 360.0, 180.0);
    double diff = std::abs(angle - e.angle_deg);
    diff = std::min(diff, 180.0 - diff);
    EXPECT_LT(diff, 2.0);
    // The sampled centroid is the analytic glint position to a small fraction of a pixel.
    EXPECT_LT(std::hypot(mx, my), 0.02 * e.semi_major + 0.01);
  }
}

TEST(Glints, LedProfileAndConeFlags) {
  const Vec3 camera(0.0, 0.0, 60.0);
  const EyeScene s = make_setup(camera, {0.0, 0.0, 0.0}, 1200.0, {}, 0.0, 0.0, {{20.0, 0.0, 60.0}});
  LedParameters aimed = s.leds[0].parameters();
  LedParameters away = aimed;
  away.aim_direction = -aimed.aim_direction;
  LedParameters sideways = aimed;
  sideways.aim_direction = aimed.aim_direction.unitOrthogonal();
  const EyeScene s2{s.camera, s.eye, {Led(aimed), Led(away), Led(sideways)}};
  const auto t = truth::compute_ground_truth(s2.camera, s2.eye, s2.leds, truth::Options{});
  ASSERT_EQ(t.glints.size(), 3u);
  // Independent profile: cos^m with m from the half-intensity angle.
  const double theta = std::acos(aimed.aim_direction.dot((t.glints[0].surface_world - aimed.position_mm).normalized()));
  const double m = std::log(0.5) / std::log(std::cos(deg_to_rad(22.5)));
  EXPECT_NEAR(t.glints[0].relative_intensity, std::pow(std::cos(theta), m), 1e-12);
  EXPECT_TRUE(t.glints[0].within_viewing_cone);
  EXPECT_TRUE(t.glints[0].visible);
  EXPECT_EQ(t.glints[1].relative_intensity, 0.0);
  EXPECT_FALSE(t.glints[1].visible);
  EXPECT_FALSE(t.glints[2].within_viewing_cone);
  // The same geometric glint whatever the aim.
  EXPECT_NEAR((t.glints[0].surface_world - t.glints[1].surface_world).norm(), 0.0, 1e-15);
}

TEST(Glints, ProfileHitsHalfIntensityAtHalfTheViewingAngle) {
  for (const double viewing : {10.0, 45.0, 120.0}) {
    LedParameters p;
    p.aim_direction = Vec3::UnitZ();
    p.viewing_angle_deg = viewing;
    const Led led(p);
    const double half = deg_to_rad(viewing / 2.0);
    EXPECT_NEAR(led.relative_intensity(Vec3(std::sin(half), 0.0, std::cos(half))), 0.5, 1e-12);
    EXPECT_NEAR(led.relative_intensity(Vec3::UnitZ()), 1.0, 1e-15);
  }
  LedParameters lambertian;
  lambertian.viewing_angle_deg = 120.0;
  EXPECT_NEAR(Led(lambertian).profile_exponent(), 1.0, 1e-12);
}

}  // namespace

namespace {

TEST(Axes, VanishingPointsLieOnTheProjectedAxisLine) {
  // Independent: project points far along each axis; they approach the vanishing point, and
  // every projected point of the axis is collinear with origin_img and the vanishing point.
  const EyeScene s = make_setup({8.0, -24.0, 36.0}, {0.0, 0.0, 10.0}, 933.0, {}, 10.0, 5.0);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, truth::Options{});
  for (const auto* a : {&t.optical_axis, &t.visual_axis}) {
    ASSERT_TRUE(a->origin_img && a->vanishing_point_img);
    const Vec2 o = *a->origin_img, v = *a->vanishing_point_img;
    for (const double s_mm : {5.0, 20.0, 30.0}) {
      const auto p = s.camera.project_world_point(a->origin_world + s_mm * a->direction_world);
      ASSERT_TRUE(p);
      const Vec2 u = (v - o).normalized();
      EXPECT_LT(std::abs(u.x() * (*p - o).y() - u.y() * (*p - o).x()), 1e-6) << s_mm;
    }
    // The eye looks towards the camera: points along +direction head away from the
    // vanishing point; points along -direction (behind the eye) run towards it.
    const auto far_behind = s.camera.project_world_point(a->origin_world - 1e7 * a->direction_world);
    ASSERT_TRUE(far_behind);
    EXPECT_LT((*far_behind - v).norm(), 1e-2);
  }
}

// The refracted pupil's area from the Fourier series of its contour against an independent
// computation: the shoelace of 8192 and 16384 contour vertices (a polygon errs by O(N^-2)),
// Richardson-extrapolated ((4 S_2N - S_N) / 3, O(N^-4): ~1e-14 relative here). The plain
// shoelace of 64 vertices, for comparison, is off by about 1e-3.
TEST(PupilArea, ContourAreaConvergesSpectrally) {
  auto shoelace = [](const EyeScene& s, int n) {
    const auto c = truth::refracted_pupil_contour(s.camera, s.eye, n);
    double twice = 0.0;
    for (int k = 0; k < n; ++k) {
      const Vec2 &u = *c.points[k].p_img, &v = *c.points[(k + 1) % n].p_img;
      twice += u.x() * v.y() - u.y() * v.x();
    }
    return 0.5 * std::abs(twice);
  };
  int checked = 0;
  for (const auto& [gaze_h, gaze_v] : {std::pair{0.0, 0.0}, {15.0, 5.0}, {-20.0, 10.0}, {25.0, -15.0}})
    for (const auto& distortion : {std::array<double, 5>{}, std::array<double, 5>{-0.05, 0.01, 0.0, 0.0, 0.0}}) {
      const EyeScene s = make_setup({8.0, -24.0, 36.0}, {0.0, 0.0, 10.0}, 933.0, distortion, gaze_h, gaze_v);
      const auto contour = truth::refracted_pupil_contour(s.camera, s.eye, 64);
      ASSERT_EQ(contour.valid_count, 64);
      const truth::PupilArea a = truth::compute_pupil_area(s.camera, s.eye, {}, truth::Options{});
      ASSERT_EQ(a.method, truth::PupilAreaMethod::contour);
      const double reference = (4.0 * shoelace(s, 16384) - shoelace(s, 8192)) / 3.0;
      EXPECT_NEAR(a.area_px2, reference, 1e-10 * reference + a.visible_area_error_px2);
      EXPECT_LE(a.visible_area_error_px2, 1e-9 * reference);
      EXPECT_EQ(a.visible_area_px2, a.area_px2);
      EXPECT_EQ(a.visible_fraction, 1.0);
      const double off_64 = std::abs(shoelace(s, 64) - reference) / reference;
      EXPECT_GT(off_64, 1e-4);  // why the polygon will not do
      std::cout << "gaze " << gaze_h << ", " << gaze_v << ": area " << a.area_px2 << " px^2, against the reference "
                << (a.area_px2 - reference) / reference << " relative; 64-vertex shoelace " << off_64 << "\n";
      ++checked;
    }
  EXPECT_EQ(checked, 8);
}

// Where part of the refracted pupil has no valid image (seen nearly edge-on, behind the
// corneal limb), the area falls back to the fixed grid and says so.
TEST(PupilArea, FallsBackToTheGridWhereThePupilIsPartlyHidden) {
  int found = 0;
  for (double gaze_h = 30.0; gaze_h < 90.0 && found < 3; gaze_h += 1.0) {
    const EyeScene s = make_setup({0.0, 0.0, 60.0}, {0.0, 0.0, 0.0}, 900.0, {}, gaze_h, 0.0);
    const auto contour = truth::refracted_pupil_contour(s.camera, s.eye, 64);
    if (contour.valid_count == 64 || contour.valid_count == 0) continue;
    ++found;
    const truth::Options options;
    const truth::PupilArea a = truth::compute_pupil_area(s.camera, s.eye, {}, options);
    const truth::PupilArea grid =
        truth::compute_pupil_area_grid(s.camera, s.eye, {}, options.pupil_area_rings, options.pupil_area_sectors);
    EXPECT_EQ(a.method, truth::PupilAreaMethod::grid);
    EXPECT_EQ(a.area_px2, grid.area_px2);
    EXPECT_EQ(a.visible_area_px2, grid.visible_area_px2);
    EXPECT_EQ(a.visible_area_error_px2, -1.0);
    EXPECT_GT(a.area_px2, 0.0);
    std::cout << "gaze " << gaze_h << " deg: " << contour.valid_count << " of 64 contour points valid, grid area "
              << a.area_px2 << " px^2\n";
  }
  EXPECT_EQ(found, 3);
}

}  // namespace
