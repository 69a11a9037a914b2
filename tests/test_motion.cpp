// Motion during the exposure against independent computations: the saccade's kinematics
// against numerical integration and differentiation and the main sequence's published
// numbers; zero motion against the still render, bit for bit; the blurred pupil's centroid
// against the time average of the analytic ellipse centre (0.2 px); a rolling shutter's rows
// against each row's own analytic ellipse; the tracer in motion against the still scene at
// the same time (exact at the keys and for a translating head, within the interpolation's
// bound between the keys); the exactness of the empty-pixel shortcuts in motion; the
// refusals of bad motion sections.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>

#include "eyeray/model/motion.hpp"
#include "eyeray/pipeline/scene_renderer.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/scene/scene.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace model = eyeray::model;
namespace pipeline = eyeray::pipeline;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
using eyeray::test_support::refusal_messages;

scene::SceneDescription describe(const std::string& json) { return scene::parse_scene(scene::Json::parse(json)); }

std::vector<float> render_description(const scene::SceneDescription& d) {
  const scene::Scene s = scene::build_scene(d);
  const pipeline::SceneRenderer renderer(d, s);
  return renderer.render();
}

bool bit_identical(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(Saccade, MinimumJerkProfileAgainstNumericalCalculus) {
  // s(0) = 0, s(1) = 1; the rate is the derivative (central differences) and integrates to 1
  // (Simpson); its peak is 15/8 at the middle; symmetric about it.
  EXPECT_EQ(model::minimum_jerk(0.0), 0.0);
  EXPECT_EQ(model::minimum_jerk(1.0), 1.0);
  EXPECT_EQ(model::minimum_jerk(-0.3), 0.0);
  EXPECT_EQ(model::minimum_jerk(1.7), 1.0);
  double integral = 0.0;
  const int n = 1000;
  for (int i = 0; i <= n; ++i) {
    const double tau = static_cast<double>(i) / n;
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    integral += w * model::minimum_jerk_rate(tau) / (3.0 * n);
    if (i > 0 && i < n) {
      const double h = 1e-6;
      const double numeric = (model::minimum_jerk(tau + h) - model::minimum_jerk(tau - h)) / (2.0 * h);
      EXPECT_NEAR(model::minimum_jerk_rate(tau), numeric, 1e-7) << tau;
      EXPECT_NEAR(model::minimum_jerk(tau) + model::minimum_jerk(1.0 - tau), 1.0, 1e-14) << tau;
    }
  }
  EXPECT_NEAR(integral, 1.0, 1e-10);  // Simpson's error on the quartic rate: 4 h^4
  EXPECT_NEAR(model::minimum_jerk_rate(0.5), 1.875, 1e-15);
}

TEST(Saccade, MainSequenceDurationAndPeakVelocity) {
  // Carpenter (1988): D = 2.2 A + 21 ms, e.g. 43 ms for 10 deg and 65 ms for 20 deg.
  EXPECT_DOUBLE_EQ(model::main_sequence_duration_ms(10.0), 43.0);
  EXPECT_DOUBLE_EQ(model::main_sequence_duration_ms(20.0), 65.0);
  // The peak velocity of the position profile, by differentiating the Fick offset
  // numerically over the saccade, against 1.875 A / D; and the offset reaches the amplitude
  // along the direction.
  for (const double amplitude : {2.0, 10.0, 30.0}) {
    model::EyeMotionParameters m;
    m.saccade = model::SaccadeParameters{amplitude, 30.0, 5.0, 0.0};
    const double duration = m.saccade->resolved_duration_ms();
    double peak = 0.0;
    for (int i = 0; i <= 2000; ++i) {
      const double t = 5.0 + duration * i / 2000.0, h = 1e-4;
      const double speed = (m.fick_offset_deg(t + h) - m.fick_offset_deg(t - h)).norm() / (2.0 * h * 1e-3);
      peak = std::max(peak, speed);
    }
    EXPECT_NEAR(peak, m.saccade->peak_velocity_deg_s(), 1e-3 * peak);
    EXPECT_NEAR(peak, 1875.0 * amplitude / duration, 1e-3 * peak);
    const Vec2 end = m.fick_offset_deg(5.0 + duration + 1.0);
    EXPECT_NEAR(end.x(), amplitude * std::cos(M_PI / 6.0), 1e-12);
    EXPECT_NEAR(end.y(), amplitude * std::sin(M_PI / 6.0), 1e-12);
    EXPECT_EQ(m.fick_offset_deg(4.9).norm(), 0.0);
  }
  // The published spread: 10-degree saccades peak at 300-500 deg/s (Bahill, Clark & Stark
  // 1975; Baloh et al. 1975).
  const model::SaccadeParameters ten{10.0, 0.0, 0.0, 0.0};
  EXPECT_GT(ten.peak_velocity_deg_s(), 300.0);
  EXPECT_LT(ten.peak_velocity_deg_s(), 500.0);
}

TEST(HeadMotion, RotationIsTheExponentialOfTheAngularVelocity) {
  model::HeadMotionParameters h;
  h.angular_velocity_deg_s = Vec3(30.0, -40.0, 120.0);
  const eyeray::core::Mat3 r = h.rotation_at(10.0);
  // The rotation's axis is omega's and its angle |omega| t.
  const Eigen::AngleAxisd aa(r);
  EXPECT_NEAR(aa.angle(), eyeray::core::deg_to_rad(130.0 * 0.01), 1e-12);
  EXPECT_NEAR(aa.axis().dot(h.angular_velocity_deg_s.normalized()), 1.0, 1e-12);
  // Composition: R(t1 + t2) = R(t1) R(t2) for a constant axis.
  EXPECT_LT((h.rotation_at(7.0) - h.rotation_at(3.0) * h.rotation_at(4.0)).norm(), 1e-14);
  model::RigidDisplacement d{r, Vec3(1, 2, 3), Vec3(-4, 5, 0.5)};
  const Vec3 p(7, -3, 11);
  EXPECT_LT((d.to_start(d.apply(p)) - p).norm(), 1e-13);
}

// A bare eye lit by a uniform environment alone, with a black iris and sclera and a white
// fundus (reflectance 1) behind the pupil, seen by a pinhole: the image of the pupil is the
// fundus's glow, everything else is the cornea's faint mirror image of the environment, which
// a render with a black fundus (the same seeds, so the same camera paths) removes exactly.
std::string bright_pupil_scene(const std::string& motion, int width = 200, int height = 160, int spp = 64) {
  return R"({"camera": {"position_mm": [6, -4, 70], "look_at_mm": [0, 0, 10], "resolution_px": [)" +
         std::to_string(width) + ", " + std::to_string(height) +
         R"(], "focal_length_mm": 10, "pixel_pitch_um": 10, "f_number": 0},
    "eye": {"pupil_radius_mm": 2.0, "gaze": {"horizontal_deg": -4, "vertical_deg": 2}},
    "leds": [],
    "render": {"samples_per_pixel": )" + std::to_string(spp) +
         R"(, "shading_samples_per_pixel": 0, "background_radiance": 1.0, "max_bounces": 1,
               "materials": {"iris_albedo": 0.0, "sclera_albedo": 0.0, "fundus_reflectance": PUPIL}})" +
         (motion.empty() ? "" : ", \"motion\": " + motion) + "}";
}

std::string with_pupil(std::string json, double albedo) {
  const auto at = json.find("PUPIL");
  json.replace(at, 5, std::to_string(albedo));
  return json;
}

/// The pupil's image: the white-fundus render minus the black-fundus render.
std::vector<double> pupil_image(const std::string& json) {
  const auto white = render_description(describe(with_pupil(json, 1.0)));
  const auto black = render_description(describe(with_pupil(json, 0.0)));
  std::vector<double> d(white.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<double>(white[i]) - black[i];
  return d;
}

Vec2 centroid(const std::vector<double>& image, int width, int height) {
  double sum = 0.0;
  Vec2 moment = Vec2::Zero();
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double v = image[static_cast<std::size_t>(y) * width + x];
      sum += v;
      moment += v * Vec2(x, y);
    }
  return moment / sum;
}

TEST(MotionBlur, BlurredPupilCentroidIsTheTimeAveragedEllipseCentre) {
  // Still: the bright pupil's centroid on its analytic ellipse's centre.
  const int w = 200, h = 160;
  const std::string still = bright_pupil_scene("");
  const auto still_truth = scene::scene_ground_truth(scene::build_scene(describe(with_pupil(still, 1.0))));
  const Vec2 still_centroid = centroid(pupil_image(still), w, h);
  const double still_error = (still_centroid - still_truth.pupil.ellipse->ellipse.centre).norm();
  std::cout << "still: centroid " << still_centroid.transpose() << ", ellipse centre "
            << still_truth.pupil.ellipse->ellipse.centre.transpose() << " (" << still_error << " px)\n";
  EXPECT_LT(still_error, 0.1);
  // In the middle of a 10-degree saccade down and to the left, over an 8 ms exposure: the
  // pupil sweeps ~10 px, and the blurred pupil's centroid is the mean over the exposure of
  // the analytic ellipse centre (the motion truth's), not its centre at mid-exposure.
  const std::string moving = bright_pupil_scene(
      R"({"exposure_ms": 8, "eye": {"saccade": {"amplitude_deg": 10, "direction_deg": 200, "onset_ms": -17.5}}})");
  const auto d = describe(with_pupil(moving, 1.0));
  const scene::SceneMotion motion(d);
  const auto built = scene::build_scene(d);
  const scene::MotionTruth truth = scene::motion_truth(motion, built.camera, 64);
  const Vec2 sweep = truth.end.ellipse[0]->ellipse.centre - truth.start.ellipse[0]->ellipse.centre;
  const Vec2 blurred = centroid(pupil_image(moving), w, h);
  const Vec2 mean = *truth.mean_centre_px[0];
  const double error = (blurred - mean).norm();
  std::cout << "saccade: sweep " << sweep.norm() << " px, centroid " << blurred.transpose() << ", mean centre "
            << mean.transpose() << " (" << error << " px)\n";
  EXPECT_GT(sweep.norm(), 8.0);
  EXPECT_LT(error, 0.2);
  // And the render does move it: at t = 0 the centre lies half a sweep away.
  EXPECT_GT((blurred - truth.start.ellipse[0]->ellipse.centre).norm(), 3.0);
}

TEST(MotionBlur, ZeroMotionReproducesTheStillImageExactly) {
  // The bright-pupil eye, and the near-eye face with lids, lashes and skin (target gaze, a
  // thin lens, two LEDs): a motion section that moves nothing renders through the motion's
  // path (a time per sample, the eyes posed per sample, the key scenes) to the same bits.
  const std::string face = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [96, 72],
      "focal_length_mm": 1.4, "pixel_pitch_um": 6, "f_number": 4},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [40, 20, 1000]}},
    "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5}, {"position_mm": [16, 8, 36], "radius_mm": 0.5}],
    "eyelids": {"closedness": 0.15}, "face": {},
    "render": {"samples_per_pixel": 16, "shading_samples_per_pixel": 4, "max_bounces": 3}MOTION})";
  auto with_motion = [](std::string json, const std::string& motion) {
    json.replace(json.find("MOTION"), 6, motion);
    return json;
  };
  const auto still = render_description(describe(with_motion(face, "")));
  const auto zero = render_description(describe(with_motion(
      face, R"(, "motion": {"exposure_ms": 5, "eye": {"horizontal_deg_s": 0}, "rolling_shutter": {"row_time_us": 30}})")));
  EXPECT_TRUE(bit_identical(still, zero));
  const auto moving = render_description(describe(with_motion(face, R"(, "motion": {"exposure_ms": 5, "eye": {"horizontal_deg_s": 200}})")));
  EXPECT_FALSE(bit_identical(still, moving));
  const std::string bare = bright_pupil_scene("", 64, 48, 8);
  EXPECT_TRUE(bit_identical(render_description(describe(with_pupil(bare, 1.0))),
                            render_description(describe(with_pupil(
                                bright_pupil_scene(R"({"exposure_ms": 2, "head": {"velocity_mm_s": [0, 0, 0]}})", 64, 48, 8), 1.0)))));
}

TEST(MotionBlur, RollingShutterRowsMatchEachRowsEllipse) {
  // A fast smooth rotation (300 deg/s to the right) read out row by row (60 us a row, 0.2 ms
  // exposure; 160 samples a pixel, so that a row's centroid has ~0.035 px of noise): the
  // pupil shears. In each row through the pupil's middle, the bright pupil's
  // centroid lies on its chord's midpoint of that row's analytic ellipse (at the row's
  // mid-exposure), and not on the global-shutter ellipse's.
  const int w = 200, h = 160;
  const std::string json = bright_pupil_scene(
      R"({"exposure_ms": 0.2, "eye": {"horizontal_deg_s": 300}, "rolling_shutter": {"row_time_us": 60}})", w, h, 160);
  const auto d = describe(with_pupil(json, 1.0));
  const scene::SceneMotion motion(d);
  const auto built = scene::build_scene(d);
  const scene::MotionTruth truth = scene::motion_truth(motion, built.camera, 64);
  ASSERT_EQ(static_cast<int>(truth.rows.size()), h);
  const auto image = pupil_image(json);
  // The chord's midpoint of the conic A x^2 + B x y + C y^2 + D x + E y + F = 0 on row y.
  auto chord_mid = [](const eyeray::truth::EllipseFit& fit, double y, double& half_length) {
    const auto& q = fit.conic;
    const double a = q.a, b = q.b * y + q.d, c = q.c * y * y + q.e * y + q.f;
    const double disc = b * b - 4.0 * a * c;
    half_length = disc > 0.0 ? std::sqrt(disc) / (2.0 * std::abs(a)) : 0.0;
    return -b / (2.0 * a);
  };
  // The still scene's ellipse at the frame's mid-point, as a global shutter would show it.
  std::vector<model::Eye> eyes;
  motion.eyes_at(motion.frame_mid_ms(), eyes);
  const auto global = eyeray::truth::refracted_pupil_contour(built.camera, eyes[0], 64).ellipse;
  int rows = 0;
  double worst = 0.0, largest_shear = 0.0, signed_sum = 0.0, square_sum = 0.0;
  for (int y = 0; y < h; ++y) {
    const auto& fit = *truth.rows[y].ellipse[0];
    double half = 0.0;
    const double expected = chord_mid(fit, y, half);
    if (half < 0.75 * fit.ellipse.semi_minor) continue;  // the rows through the pupil's middle
    double sum = 0.0, moment = 0.0;
    for (int x = 0; x < w; ++x) {
      const double v = image[static_cast<std::size_t>(y) * w + x];
      sum += v;
      moment += v * x;
    }
    worst = std::max(worst, std::abs(moment / sum - expected));
    signed_sum += moment / sum - expected;
    square_sum += std::pow(moment / sum - expected, 2);
    double half_global = 0.0;
    largest_shear = std::max(largest_shear, std::abs(expected - chord_mid(*global, y, half_global)));
    ++rows;
  }
  std::cout << rows << " rows: centroid to chord midpoint: mean " << signed_sum / rows << " px, rms "
            << std::sqrt(square_sum / rows) << " px, worst " << worst << " px; the rows' truth departs from the "
            << "global shutter's by up to " << largest_shear << " px\n";
  EXPECT_GT(rows, 30);
  EXPECT_LT(worst, 0.2);
  EXPECT_LT(std::abs(signed_sum / rows), 0.03);
  EXPECT_GT(largest_shear, 1.0);
}

// The near-eye face with lids, lashes and skin, in the middle of a saccade that also lifts the
// upper lid (a vertical component), over a rolling-shutter frame.
const char* face_in_motion = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [96, 72],
    "focal_length_mm": 1.4, "pixel_pitch_um": 6, "f_number": 4},
  "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [40, 20, 1000]}},
  "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5}, {"position_mm": [16, 8, 36], "radius_mm": 0.5}],
  "eyelids": {"closedness": 0.15}, "face": {},
  "render": {"samples_per_pixel": 16, "shading_samples_per_pixel": 4, "max_bounces": 3},
  "motion": {"exposure_ms": 6, "rolling_shutter": {"row_time_us": 100},
             "eye": {"saccade": {"amplitude_deg": 15, "direction_deg": 60, "onset_ms": -10}}}})";

render::Instant instant_at(const scene::SceneMotion& motion, double t_ms) {
  std::vector<model::Eye> eyes;
  motion.eyes_at(t_ms, eyes);
  render::Instant at;
  at.key_time = t_ms / motion.span_ms();
  at.eye_count = static_cast<int>(eyes.size());
  for (std::size_t k = 0; k < eyes.size(); ++k) at.eyes[k] = render::EyePose::of(eyes[k]);
  return at;
}

struct HitComparison {
  int rays = 0, compared = 0, surface_mismatches = 0, eye_hits = 0;
  int apart = 0;                       ///< the same surface, but apart along its normal beyond the tolerance
  double worst_eye_distance_mm = 0.0;  ///< along the ray, on the eye's surfaces
};

/// The tracer in motion at time t against the still scene's own tracer at t, along the
/// pinhole rays through every pixel centre.
HitComparison compare_with_still(const pipeline::SceneRenderer& renderer, const scene::SceneMotion& motion, double t_ms,
                                 double tolerance_mm = 1e-3) {
  const scene::Scene still = pipeline::build_scene_at(motion, t_ms);
  const render::RayTracer still_tracer(scene::scene_eyes(still), still.leds, still.face);
  const render::Instant at = instant_at(motion, t_ms);
  HitComparison c;
  const auto& in = still.camera.intrinsics();
  for (int y = 0; y < in.height_px; ++y)
    for (int x = 0; x < in.width_px; ++x) {
      const auto ray = render::camera_ray(still.camera, {double(x), double(y)}, {0.5, 0.5}, false);
      if (!ray) continue;
      ++c.rays;
      const auto a = renderer.tracer().intersect(ray->origin, ray->direction, 1e-7, 1e30, &at);
      const auto b = still_tracer.intersect(ray->origin, ray->direction);
      if (a.has_value() != b.has_value() || (a && a->surface != b->surface)) {
        ++c.surface_mismatches;
        continue;
      }
      if (!a) continue;
      ++c.compared;
      // How far apart the two surfaces are, along the normal (a grazing ray turns the
      // vertices' float rounding into a long distance along itself).
      // Single-precision triangles and curves, intersected by Embree's motion-blur code at
      // an interpolated pose, land within ~1e-5 of the distance; a ray that grazes a lash
      // can meet its far side instead.
      c.apart += std::abs((a->t - b->t) * ray->direction.dot(b->normal)) > tolerance_mm;
      if (a->surface != render::Surface::skin && a->surface != render::Surface::hair &&
          a->surface != render::Surface::tear_meniscus) {
        ++c.eye_hits;
        c.worst_eye_distance_mm = std::max(c.worst_eye_distance_mm, std::abs(a->t - b->t));
      }
    }
  return c;
}

TEST(MotionTracer, AtTheKeysItIsTheStillSceneAndBetweenThemTheEyeIsExact) {
  const auto d = describe(face_in_motion);
  const auto s = scene::build_scene(d);
  const pipeline::SceneRenderer renderer(d, s);
  const scene::SceneMotion& motion = *renderer.motion();
  ASSERT_TRUE(renderer.tracer().face_moves());
  const auto keys = motion.key_times_ms();
  // The automatic keys: the saccade turns the eye by some 5 deg over the 13.1 ms, half a
  // degree at most between keys.
  std::cout << keys.size() << " keys over " << motion.span_ms() << " ms\n";
  EXPECT_GE(keys.size(), 10u);
  for (const double t : keys) {
    const HitComparison c = compare_with_still(renderer, motion, t);
    std::cout << "key t = " << t << " ms: " << c.surface_mismatches << " of " << c.rays << " rays on another surface, "
              << c.apart << " more apart by over 1e-3 mm\n";
    EXPECT_LE(c.surface_mismatches + c.apart, c.rays / 1000);
    EXPECT_GT(c.eye_hits, 500);
  }
  // Between two keys the face is interpolated (its vertices move along chords), the eye is
  // posed exactly: its hits agree to rounding; the face's within the interpolation's error,
  // which is bounded by the largest distance of an interpolated vertex from its true place.
  const double t = 0.5 * (keys[1] + keys[2]);
  const scene::Scene truth_at = pipeline::build_scene_at(motion, t);
  const scene::Scene before = pipeline::build_scene_at(motion, keys[1]), after = pipeline::build_scene_at(motion, keys[2]);
  // The tear menisci apart: their strips' ends follow the aperture, so their columns slide
  // along the margin and interpolate less well (14 um here, within 0.02 mm).
  double vertex_error = 0.0, meniscus_error = 0.0;
  for (std::size_t m = 0; m < truth_at.face.meshes.size(); ++m) {
    const auto& parts = truth_at.face.meshes[m].parts;
    const bool meniscus = !parts.empty() && parts.front() == model::MeshPart::tear_meniscus;
    double& error = meniscus ? meniscus_error : vertex_error;
    for (std::size_t v = 0; v < truth_at.face.meshes[m].positions.size(); ++v)
      error = std::max(error, (0.5 * (before.face.meshes[m].positions[v] + after.face.meshes[m].positions[v]) -
                               truth_at.face.meshes[m].positions[v]).norm());
  }
  EXPECT_LT(vertex_error, 0.005);
  EXPECT_LT(meniscus_error, 0.02);
  vertex_error = std::max(vertex_error, meniscus_error);
  const HitComparison c = compare_with_still(renderer, motion, t, vertex_error + 1e-3);
  std::cout << "between keys t = " << t << " ms: " << c.surface_mismatches << " of " << c.rays
            << " rays on another surface, " << c.apart << " more apart beyond the vertices' error; eye "
            << c.worst_eye_distance_mm << " mm over " << c.eye_hits << " hits; vertex interpolation error "
            << vertex_error << " mm\n";
  EXPECT_LT(c.worst_eye_distance_mm, 1e-9);
  EXPECT_GT(c.eye_hits, 500);
  EXPECT_LE(c.surface_mismatches + c.apart, c.rays / 200);
}

TEST(MotionTracer, ATranslatingHeadIsExactAtEveryTime) {
  // Linear interpolation is exact for a translation: at any time the tracer in motion is the
  // still scene there, the face too (the skin's detail rides along with it).
  std::string json = face_in_motion;
  const std::string from = R"("eye": {"saccade": {"amplitude_deg": 15, "direction_deg": 60, "onset_ms": -10}})";
  json.replace(json.find(from), from.size(), R"("head": {"velocity_mm_s": [300, -200, 150]})");
  const auto d = describe(json);
  const auto s = scene::build_scene(d);
  const pipeline::SceneRenderer renderer(d, s);
  const scene::SceneMotion& motion = *renderer.motion();
  for (const double t : {1.3, 5.55, 9.0}) {
    const HitComparison c = compare_with_still(renderer, motion, t);
    std::cout << "t = " << t << " ms: " << c.surface_mismatches << " of " << c.rays << " rays on another surface, "
              << c.apart << " more apart by over 1e-3 mm\n";
    EXPECT_LE(c.surface_mismatches + c.apart, c.rays / 1000);
  }
}

TEST(MotionBlur, EmptyPixelShortcutsStayExactInMotion) {
  // The swept bounds of the eye and of the face's keys are conservative: skipping pixels and
  // searching the eyes first changes no bit of a render in motion.
  auto d = describe(face_in_motion);
  const auto skipping = render_description(d);
  d.render.skip_empty_pixels = false;
  EXPECT_TRUE(bit_identical(skipping, render_description(d)));
}

TEST(MotionBlur, BitIdenticalOnOneAndTwoThreads) {
  const auto d = describe(face_in_motion);
  std::vector<float> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = render_description(d);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = render_description(d);
  }
  EXPECT_TRUE(bit_identical(one, two));
}

TEST(MotionScene, RefusesBadMotionNamingTheField) {
  const std::string base = R"({"camera": {"position_mm": [0, 0, 60], "resolution_px": [64, 48], "fx_px": 80}, MOTION})";
  auto refused = [&](const std::string& motion, const std::string& expected) {
    std::string json = base;
    json.replace(json.find("MOTION"), 6, motion);
    const auto messages = refusal_messages(json);
    bool found = false;
    for (const auto& m : messages) found = found || m.find(expected) != std::string::npos;
    EXPECT_TRUE(found) << motion << " -> " << (messages.empty() ? "accepted" : messages.front());
  };
  refused(R"("motion": {})", "motion.exposure_ms: required");
  refused(R"("motion": {"exposure_ms": 0})", "motion.exposure_ms = 0");
  refused(R"("motion": {"exposure_ms": 4, "speed": 3})", "motion.speed");
  refused(R"("motion": {"exposure_ms": 4, "eye": {"saccade": {"amplitude_deg": -2}}})", "motion.eye.saccade.amplitude_deg = -2");
  refused(R"("motion": {"exposure_ms": 4, "eye": {"saccade": {"amplitude_deg": 5, "duration_ms": 0}}})",
          "motion.eye.saccade.duration_ms = 0");
  refused(R"("motion": {"exposure_ms": 4, "eye": {"saccade": {"duration_ms": 1000.5}}})",
          "motion.eye.saccade.duration_ms = 1000.5: must be in [1.0, 1000.0]");
  // Unknown keys are refused listing every allowed one, those only asked about too.
  refused(R"("motion": {"exposure_ms": 4, "foo": 1})", "rolling_shutter");
  refused(R"("motion": {"exposure_ms": 4, "eye": {"bogus": 1}})", "saccade");
  refused(R"("motion": {"exposure_ms": 4, "eye": {"horizontal_deg_s": 5000}})", "motion.eye.horizontal_deg_s = 5000");
  refused(R"("motion": {"exposure_ms": 4, "rolling_shutter": {}})", "motion.rolling_shutter.row_time_us: required");
  refused(R"("motion": {"exposure_ms": 4, "face_keys": 1})", "motion.face_keys = 1");
  refused(R"("motion": {"exposure_ms": 4, "head": {"velocity_mm_s": [1, 2]}})", "motion.head.velocity_mm_s");
  refused(R"("motion": {"exposure_ms": 4, "eye": "fast"})", "motion.eye");
  // One exposure: the sensor's, fixed.
  const std::string lens = R"("camera": {"position_mm": [0, 0, 60], "resolution_px": [64, 48], "focal_length_mm": 4, "pixel_pitch_um": 3, "f_number": 2})";
  auto refused_with_sensor = [&](const std::string& rest, const std::string& expected) {
    const auto messages = refusal_messages("{" + lens + ", " + rest + "}");
    bool found = false;
    for (const auto& m : messages) found = found || m.find(expected) != std::string::npos;
    EXPECT_TRUE(found) << rest << " -> " << (messages.empty() ? "accepted" : messages.front());
  };
  refused_with_sensor(R"("sensor": {}, "motion": {"exposure_ms": 4})", "motion.exposure_ms = 4");
  refused_with_sensor(R"("sensor": {"auto_exposure": {}}, "motion": {})", "sensor.auto_exposure");
  EXPECT_TRUE(refusal_messages("{" + lens + R"(, "sensor": {"exposure_ms": 3}, "motion": {}})").empty());
  EXPECT_EQ(describe("{" + lens + R"(, "sensor": {"exposure_ms": 3}, "motion": {}})").motion->exposure_ms, 3.0);
}

TEST(MotionScene, AKeyThatIsNotValidIsRefusedNamingItsTime) {
  // The head moves the eye (13.4 mm reach) to 10 mm from the camera by the end of the exposure.
  const auto d = describe(R"({"camera": {"position_mm": [0, 0, 40], "resolution_px": [32, 24], "fx_px": 40},
      "motion": {"exposure_ms": 10, "head": {"velocity_mm_s": [0, 0, 3000]}}})");
  const auto s = scene::build_scene(d);
  try {
    const pipeline::SceneRenderer renderer(d, s);
    ADD_FAILURE() << "accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_NE(e.messages().front().find("motion: at t = "), std::string::npos) << e.messages().front();
    EXPECT_NE(e.messages().front().find("camera"), std::string::npos) << e.messages().front();
  }
}

TEST(MotionScene, TruthIsAtTheFramesMidPoint) {
  // truth.json's truth is the still scene's at the frame's mid-point: the eye turned by the
  // saccade's offset there, from its angles at t = 0; the motion truth's start and end are
  // the ellipses at 0 and at the span's end.
  const auto d = describe(face_in_motion);
  const scene::SceneMotion motion(d);
  const double span = 6.0 + 71 * 0.1;
  EXPECT_DOUBLE_EQ(motion.span_ms(), span);
  EXPECT_DOUBLE_EQ(motion.frame_mid_ms(), 0.5 * span);
  const auto start = model::Eye::build(d.eye);
  // The minimum-jerk position and rate, written out, over 2.2 * 15 + 21 = 54 ms.
  const double tau = (0.5 * span + 10.0) / 54.0;
  const double s = 15.0 * tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
  const auto document = pipeline::truth_document(d, scene::build_scene(d));
  EXPECT_NEAR(document["eye"]["horizontal_deg"].get<double>(), start.horizontal_deg() + s * 0.5, 1e-9);
  EXPECT_NEAR(document["eye"]["vertical_deg"].get<double>(), start.vertical_deg() + s * std::sqrt(3.0) / 2.0, 1e-9);
  const auto& m = document["motion"];
  EXPECT_EQ(m["shutter"], "rolling");
  EXPECT_DOUBLE_EQ(m["truth_time_ms"].get<double>(), 0.5 * span);
  EXPECT_EQ(m["eyes"][0]["rows"].size(), 72u);
  EXPECT_DOUBLE_EQ(m["eyes"][0]["rows"][10]["time_ms"].get<double>(), 10 * 0.1 + 3.0);
  // The angular speed at the mid-point against the saccade's own rate there.
  const double rate = 15.0 * 30.0 * tau * tau * (1 - tau) * (1 - tau) / 54.0 * 1e3;
  EXPECT_NEAR(m["eyes"][0]["angular_speed_deg_s"].get<double>(), rate, 0.02 * rate);
}

// The kinematics as rendered, against formulas written out here: a two-eye head (a head
// section, eyes on a target at t = 0) turning and moving while the eyes make a saccade. At
// any t each eye's optical axis is R_head(t) R_head(0) Ry(h) Rx(-v) Rz(0) e_z with
// h = h0 + A cos(phi) s(tau), v = v0 + A sin(phi) s(tau), s the minimum-jerk polynomial, and
// its centre R_head(t) (c0 - head origin) + head origin + velocity t; R_head(t) =
// exp(t [omega]) by Rodrigues' formula.
TEST(MotionScene, EyesFollowTheKinematicsWrittenOut) {
  const auto d = describe(R"({"camera": {"position_mm": [0, -80, 600], "look_at_mm": [0, -15, 10], "resolution_px": [64, 48],
      "focal_length_mm": 12, "pixel_pitch_um": 50},
    "eye": {"gaze": {"target_mm": [60, 40, 600]}},
    "head": {"position_mm": [5, -3, 2], "rotation_deg": [0, 8, 0], "eyes": "both"},
    "motion": {"exposure_ms": 20, "eye": {"saccade": {"amplitude_deg": 12, "direction_deg": 35, "onset_ms": 2}},
               "head": {"velocity_mm_s": [40, -10, 25], "angular_velocity_deg_s": [20, -60, 10]}}})");
  const scene::SceneMotion motion(d);
  std::vector<model::Eye> start;
  start.push_back(model::Eye::build(d.eye));
  start.push_back(model::Eye::build(*d.second_eye));
  const Vec3 omega = Vec3(20, -60, 10) * (M_PI / 180.0);
  auto rodrigues = [&](double t_s) {
    const double angle = omega.norm() * t_s;
    const Vec3 k = omega.normalized();
    Eigen::Matrix3d K;
    K << 0, -k.z(), k.y(), k.z(), 0, -k.x(), -k.y(), k.x(), 0;
    return Eigen::Matrix3d(Eigen::Matrix3d::Identity() + std::sin(angle) * K + (1 - std::cos(angle)) * K * K);
  };
  const double duration = 2.2 * 12 + 21;
  for (const double t : {0.0, 1.0, 7.5, 13.0, 20.0}) {
    const double tau = std::clamp((t - 2.0) / duration, 0.0, 1.0);
    const double s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
    std::vector<model::Eye> now;
    motion.eyes_at(t, now);
    ASSERT_EQ(now.size(), 2u);
    const Eigen::Matrix3d r_head = rodrigues(t * 1e-3);
    for (int k = 0; k < 2; ++k) {
      const double h = eyeray::core::deg_to_rad(start[k].horizontal_deg() + 12 * std::cos(35 * M_PI / 180) * s);
      const double v = eyeray::core::deg_to_rad(start[k].vertical_deg() + 12 * std::sin(35 * M_PI / 180) * s);
      const Eigen::Matrix3d fick = Eigen::AngleAxisd(h, Vec3::UnitY()).toRotationMatrix() *
                                   Eigen::AngleAxisd(-v, Vec3::UnitX()).toRotationMatrix();
      const Vec3 axis = r_head * start[k].rotation_world_from_head() * fick * Vec3::UnitZ();
      const Vec3 pivot(5, -3, 2);
      const Vec3 centre = r_head * (start[k].eyeball_centre_world() - pivot) + pivot + Vec3(40, -10, 25) * t * 1e-3;
      EXPECT_LT((now[k].optical_axis_world() - axis).norm(), 1e-12) << "eye " << k << " t " << t;
      EXPECT_LT((now[k].eyeball_centre_world() - centre).norm(), 1e-12) << "eye " << k << " t " << t;
    }
  }
  // In motion a target is not followed: at t = 0 the eyes (as Fick angles) look where the
  // target-built eyes look, and with the head turning alone they turn with it.
  std::vector<model::Eye> at_start;
  motion.eyes_at(0.0, at_start);
  for (int k = 0; k < 2; ++k)
    EXPECT_LT((at_start[k].visual_axis_world() - start[k].visual_axis_world()).norm(), 1e-12);
}

TEST(MotionTracer, AnEyeThatMovesOnlyBetweenKeysIsStillBounded) {
  // Found in review: a smooth rotation that cancels a saccade at both keys (0 at t = 0 and at
  // t = 10 ms) moved the eye only between them, where its still bounds cut it off. The eye's
  // bounds come from its sweep now: two keys render as many do, bit for bit, and at t = 6 ms
  // every ray from inside the anterior chamber meets what the still scene there shows.
  const std::string json = R"({"camera": {"position_mm": [0, 0, 60], "resolution_px": [80, 64], "fx_px": 400},
      "leds": [{"position_mm": [10, 5, 55], "radius_mm": 1}],
      "render": {"samples_per_pixel": 8},
      "motion": {"exposure_ms": 10, "face_keys": KEYS, "eye": {"horizontal_deg_s": -1000,
                 "saccade": {"amplitude_deg": 10, "onset_ms": 2, "duration_ms": 5}}}})";
  auto with_keys = [&](int keys) {
    std::string j = json;
    j.replace(j.find("KEYS"), 4, std::to_string(keys));
    return describe(j);
  };
  EXPECT_TRUE(bit_identical(render_description(with_keys(2)), render_description(with_keys(0))));
  const auto d = with_keys(2);
  const auto s = scene::build_scene(d);
  const pipeline::SceneRenderer renderer(d, s);
  const scene::SceneMotion& motion = *renderer.motion();
  const scene::Scene still = pipeline::build_scene_at(motion, 6.0);
  const render::RayTracer still_tracer(scene::scene_eyes(still), still.leds, still.face);
  const render::Instant at = instant_at(motion, 6.0);
  eyeray::core::Pcg32 rng(5, 0, 0, 0);
  int differ = 0;
  const int rays = 20000;
  for (int i = 0; i < rays; ++i) {
    // From points in the anterior chamber (just behind the apex) in all directions.
    const Vec3 o = still.eye.to_world(Vec3(0.3 * (rng.next_double() - 0.5), 0.3 * (rng.next_double() - 0.5), 12.5));
    const double z = 2.0 * rng.next_double() - 1.0, phi = 2.0 * M_PI * rng.next_double();
    const Vec3 dir(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
    const auto a = renderer.tracer().intersect(o, dir, 1e-7, 1e30, &at);
    const auto b = still_tracer.intersect(o, dir);
    differ += a.has_value() != b.has_value() || (a && (a->surface != b->surface || std::abs(a->t - b->t) > 1e-9));
  }
  EXPECT_EQ(differ, 0) << " of " << rays;
}

TEST(MotionBlur, SkippedPixelsStayExactWithAMovingHead) {
  // The eye's swept bounds in use: a head translating and turning in a wide view whose corners
  // see nothing; skipping those pixels (and, with a face, the eye-only samples) changes no bit.
  for (const std::string& face : {std::string(), std::string(R"(, "eyelids": {"closedness": 0.2}, "face": {})")}) {
    auto d = describe(R"({"camera": {"position_mm": [6, -10, 45], "look_at_mm": [0, 0, 5], "resolution_px": [96, 72],
        "focal_length_mm": 2, "pixel_pitch_um": 20, "f_number": 2.8},
      "leds": [{"position_mm": [-12, -8, 40], "radius_mm": 0.5}],
      "render": {"samples_per_pixel": 8, "shading_samples_per_pixel": 2})" + face + R"(,
      "motion": {"exposure_ms": 8, "eye": {"horizontal_deg_s": 300},
                 "head": {"velocity_mm_s": [400, 150, 0], "angular_velocity_deg_s": [0, 90, 30]}}})");
    const auto s = scene::build_scene(d);
    const pipeline::SceneRenderer renderer(d, s);
    int skipped = 0;
    const auto& balls = renderer.tracer().bounding_balls();
    const auto& in = s.camera.intrinsics();
    for (int y = 0; y < in.height_px; ++y)
      for (int x = 0; x < in.width_px; ++x)
        skipped += render::pixel_bundle_misses(s.camera, render::PixelLensInverse(s.camera, x, y), true, balls);
    std::cout << (face.empty() ? "bare eye: " : "face: ") << skipped << " of " << in.width_px * in.height_px
              << " pixels skipped\n";
    if (face.empty()) EXPECT_GT(skipped, 500);
    const auto skipping = render_description(d);
    d.render.skip_empty_pixels = false;
    EXPECT_TRUE(bit_identical(skipping, render_description(d)));
  }
}

TEST(MotionScene, TheWholeSpanIsCheckedNotOnlyTheKeys) {
  // Found in review: the eye passing through the camera between two keys 159 ms apart, and
  // Fick angles beyond 90 degrees mid-exposure, were accepted.
  auto refusal = [](const std::string& json) -> std::string {
    try {
      pipeline::validate_motion(describe(json));
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages().front();
    }
    return "accepted";
  };
  const std::string through = refusal(R"({"camera": {"position_mm": [0, 0, 60], "resolution_px": [32, 24], "fx_px": 40},
      "motion": {"exposure_ms": 10000, "face_keys": 64, "head": {"velocity_mm_s": [0, 0, 10000]}}})");
  EXPECT_NE(through.find("motion: at t = "), std::string::npos) << through;
  EXPECT_NE(through.find("reaches the camera"), std::string::npos) << through;
  const std::string spin = refusal(R"({"camera": {"position_mm": [0, 0, 60], "resolution_px": [32, 24], "fx_px": 40},
      "motion": {"exposure_ms": 100, "eye": {"vertical_deg_s": 2000}}})");
  EXPECT_NE(spin.find("Fick angles reach"), std::string::npos) << spin;
  EXPECT_EQ(refusal(R"({"camera": {"position_mm": [0, 0, 60], "resolution_px": [32, 24], "fx_px": 40},
      "motion": {"exposure_ms": 10, "eye": {"vertical_deg_s": 2000}}})"), "accepted");
}

}  // namespace
