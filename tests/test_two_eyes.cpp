// A head with two eyes (head.eyes = "both"): the second eye is the mirror image of the first
// across the head's midline; its truth equals that of a scene holding it alone (where the
// first eye hides nothing of it); a camera on the midline sees the two pupils as mirror
// images; the render's coverage of the second pupil lies on its analytic contour (Embree's
// second set of eye primitives); the first eye hides the second in a side view, in the truth
// and the render alike.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "test_support.hpp"
#include "eyeray/core/errors.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;

scene::Scene make(const std::string& json) { return eyeray::test_support::make_scene(json); }

const char* kHead = R"("head": {"position_mm": [0, 0, 0], "eyes": "both"},
    "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": [0, 0, 600]}},
    "leds": [{"position_mm": [-40, -60, 600], "radius_mm": 2.5}, {"position_mm": [40, -60, 600], "radius_mm": 2.5}])";

TEST(TwoEyes, SecondEyeIsTheMirrorImage) {
  const auto s = make(std::string(R"({"camera": {"position_mm": [0, -60, 600], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 35, "pixel_pitch_um": 5}, )") + kHead + "}");
  ASSERT_TRUE(s.second_eye.has_value());
  EXPECT_EQ(s.eye.parameters().side, eyeray::model::EyeSide::right);
  EXPECT_EQ(s.second_eye->parameters().side, eyeray::model::EyeSide::left);
  EXPECT_NEAR((s.eye.eyeball_centre_world() - Vec3(-31, 0, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.second_eye->eyeball_centre_world() - Vec3(31, 0, 0)).norm(), 0.0, 1e-12);
  // Vergence: both visual axes pass through the target; the Fick angles mirror.
  EXPECT_NEAR(s.eye.horizontal_deg(), -s.second_eye->horizontal_deg(), 1e-9);
  EXPECT_NEAR(s.eye.vertical_deg(), s.second_eye->vertical_deg(), 1e-9);
  // Camera on the midline: the pupils' images mirror about the principal point's column.
  const auto a = scene::scene_ground_truth(s, 0), b = scene::scene_ground_truth(s, 1);
  ASSERT_TRUE(a.pupil.ellipse && b.pupil.ellipse);
  const double cx = s.camera.intrinsics().cx_px;
  EXPECT_NEAR(a.pupil.ellipse->ellipse.centre.x() - cx, -(b.pupil.ellipse->ellipse.centre.x() - cx), 1e-6);
  EXPECT_NEAR(a.pupil.ellipse->ellipse.centre.y(), b.pupil.ellipse->ellipse.centre.y(), 1e-6);
  EXPECT_NEAR(a.pupil.ellipse->ellipse.semi_major, b.pupil.ellipse->ellipse.semi_major, 1e-6);
  for (std::size_t i = 0; i < a.glints.size(); ++i) {
    // LED 0 is LED 1's mirror image.
    const auto& ga = a.glints[i];
    const auto& gb = b.glints[a.glints.size() - 1 - i];
    EXPECT_NEAR(ga.p_img->x() - cx, -(gb.p_img->x() - cx), 1e-6);
    EXPECT_NEAR(ga.p_img->y(), gb.p_img->y(), 1e-6);
  }
}

// The images tell the eyes apart: the eyes image (coverage.eye) is 1 over the first eye and 2
// over the second, wherever the labels show an eye part, and 0 elsewhere; from a midline
// camera, the pixels of each eye lie on its side of the principal point's column, and each
// analytic pupil centre lies on its eye's pixels. Each eye has its own procedural iris.
TEST(TwoEyes, ImagesTellTheEyesApart) {
  const auto s = make(std::string(R"({"camera": {"position_mm": [0, -60, 600], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 35, "pixel_pitch_um": 5, "resolution_px": [800, 300]}, )") + kHead + "}");
  const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 2);
  const int width = s.camera.intrinsics().width_px;
  const double cx = s.camera.intrinsics().cx_px;
  int counts[3] = {0, 0, 0}, wrong_side = 0, unlabelled = 0;
  for (std::size_t k = 0; k < cov.eye.size(); ++k) {
    const int e = cov.eye[k];
    ASSERT_LE(e, 2);
    ++counts[e];
    const auto l = static_cast<render::Label>(cov.label[k]);
    const bool eye_label = l == render::Label::sclera || l == render::Label::iris || l == render::Label::pupil ||
                           l == render::Label::cornea_other || l == render::Label::glint;
    unlabelled += eye_label != (e > 0);
    const double x = static_cast<double>(k % width);
    // The right eye (the first) is at -x in the world: a camera facing the subject sees it on
    // the image's left.
    if (e == 1) wrong_side += x > cx;
    if (e == 2) wrong_side += x < cx;
  }
  EXPECT_EQ(wrong_side, 0);
  EXPECT_EQ(unlabelled, 0);
  EXPECT_GT(counts[1], 1000);
  EXPECT_GT(counts[2], 1000);
  for (const int eye : {0, 1}) {
    const auto t = scene::scene_ground_truth(s, eye);
    const auto c = t.pupil.ellipse->ellipse.centre;
    EXPECT_EQ(cov.eye[static_cast<std::size_t>(std::lround(c.y())) * width + std::lround(c.x())], eye + 1);
  }
  // Each eye its own iris texture: the first from the scene's seed, the second another.
  const render::Integrator integrator(s.camera, scene::scene_eyes(s), s.leds, tracer, s.materials, s.render);
  const render::IrisTexture first(s.materials);
  double same_as_scene = 0.0, differ = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double r = (i % 20 + 0.5) / 20.0, phi = 0.0314 * i;
    same_as_scene = std::max(same_as_scene, std::abs(integrator.iris_texture(0).relative_reflectance(r, phi) -
                                                     first.relative_reflectance(r, phi)));
    differ += std::abs(integrator.iris_texture(1).relative_reflectance(r, phi) - first.relative_reflectance(r, phi));
  }
  EXPECT_EQ(same_as_scene, 0.0);
  EXPECT_GT(differ / 200.0, 0.02);
}

// The second eye's truth against a scene holding that eye alone (a left eye at the same
// place with the same gaze), from a frontal camera where the first eye hides nothing of it.
TEST(TwoEyes, SecondEyesTruthEqualsTheEyeAlone) {
  const std::string camera = R"("camera": {"position_mm": [10, -40, 500], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 35, "pixel_pitch_um": 5})";
  const auto both = make("{" + camera + ", " + kHead + "}");
  const auto alone = make("{" + camera + R"(, "eye": {"side": "left", "position_mm": [31, 0, 0], "pupil_radius_mm": 3,
      "gaze": {"target_mm": [0, 0, 600]}},
    "leds": [{"position_mm": [-40, -60, 600], "radius_mm": 2.5}, {"position_mm": [40, -60, 600], "radius_mm": 2.5}]})");
  const auto t2 = scene::scene_ground_truth(both, 1), t1 = scene::scene_ground_truth(alone);
  ASSERT_EQ(t2.pupil.points.size(), t1.pupil.points.size());
  for (std::size_t i = 0; i < t1.pupil.points.size(); ++i) {
    EXPECT_EQ(t2.pupil.points[i].valid, t1.pupil.points[i].valid);
    EXPECT_LT((*t2.pupil.points[i].p_img - *t1.pupil.points[i].p_img).norm(), 1e-9);
  }
  for (std::size_t i = 0; i < t1.glints.size(); ++i)
    EXPECT_LT((*t2.glints[i].p_img - *t1.glints[i].p_img).norm(), 1e-9);
}

// Rendered coverage of the second pupil: its 0.5 iso-line lies on the second eye's analytic
// contour (Embree's second set of eye primitives, the labels along the refracted ray).
TEST(TwoEyes, SecondPupilCoverageLiesOnItsContour) {
  const auto s = make(std::string(R"({"camera": {"position_mm": [20, -40, 300], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 35, "pixel_pitch_um": 5, "resolution_px": [1600, 600]}, )") + kHead + "}");
  auto options = s.truth;
  options.pupil_contour_points = 1024;
  const auto t = truth::compute_ground_truth(s.camera, *s.second_eye, s.leds, options, s.face, nullptr, {&s.eye});
  ASSERT_EQ(t.pupil.valid_count, 1024);
  const auto& e = t.pupil.ellipse->ellipse;
  const int half = static_cast<int>(std::ceil(e.semi_major)) + 4;
  const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
  std::size_t count = 0;
  const double worst = eyeray::test_support::worst_pupil_iso_distance(
      s.camera, tracer, s.eye.geometry().cornea_refractive_index, t.pupil, false, count);
  ASSERT_GT(count, 50u);
  std::cout << count << " iso points of the second pupil, worst " << worst << " px from its contour\n";
  EXPECT_LT(worst, 0.06);
  // And the render of both eyes is deterministic and lights the second iris.
  auto r = s.render;
  r.samples_per_pixel = 4;
  const render::Integrator integrator(s.camera, scene::scene_eyes(s), s.leds, tracer, s.materials, r);
  const Vec2 iris_point = e.centre + Vec2(0.8 * e.semi_major + 0.2 * half, 0.0);
  EXPECT_GT(integrator.pixel(static_cast<int>(iris_point.x()), static_cast<int>(iris_point.y())), 0.0);
}

// From the side, the first eye hides the second: the far eye's limbus (seen directly on its
// surface) behind the near eyeball. The truth's flag (the other eye as an occluder) agrees
// with Embree's first hit along each point's ray, and some points are hidden.
TEST(TwoEyes, TheNearEyeHidesTheFarOneFromTheSide) {
  const auto s = make(std::string(R"({"camera": {"position_mm": [-400, 0, 20], "look_at_mm": [31, 0, 8],
      "focal_length_mm": 35, "pixel_pitch_um": 5}, )") + kHead + "}");
  const auto t = scene::scene_ground_truth(s, 1);
  const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
  int hidden = 0, checked = 0;
  for (const auto& p : t.limbus.points) {
    if (!p.unoccluded || !p.p_img) continue;  // hidden by its own eye
    const Vec3 o = s.camera.position_world();
    const auto hit = tracer.intersect(o, (p.surface_world - o).normalized());
    ASSERT_TRUE(hit.has_value());
    const bool near_eye_first = hit->eye_index == 0 && hit->t < (p.surface_world - o).norm() - 1e-6;
    EXPECT_EQ(near_eye_first, !p.unoccluded_by_face) << p.angle_deg;
    hidden += !p.unoccluded_by_face;
    ++checked;
  }
  std::cout << hidden << " of " << checked << " far limbus points hidden by the near eye\n";
  EXPECT_GT(hidden, 3);
  EXPECT_LT(hidden, checked);  // partly hidden: both cases occur
}

}  // namespace

namespace {

// With lids and the face (found in review: nothing tested the second eye's face). The second
// eye's lid margins and canthi equal those of that eye alone with its own face (the second
// eye's lids are meshes 2 and 3); no background shows at the midline where the skins meet,
// whatever the eyes' distance; from the side the near eye hides the far pupil's area and
// margins as Embree sees it; a second eye on the wrong side or in an LED is refused.
std::string head_with_face(const std::string& camera, const std::string& offset = "[-31, 0, 0]",
                           const std::string& gaze = R"({"target_mm": [0, 0, 600]})") {
  return R"({"camera": )" + camera + R"(, "head": {"position_mm": [0, 0, 0], "eyes": "both", "eye_offset_mm": )" +
         offset + R"(}, "eye": {"pupil_radius_mm": 3, "gaze": )" + gaze + R"(},
    "leds": [{"position_mm": [-40, -60, 600], "radius_mm": 2.5}],
    "eyelids": {"closedness": 0.2}, "face": {}})";
}

TEST(TwoEyes, SecondEyesMarginsEqualTheEyeAloneWithItsFace) {
  const std::string camera = R"({"position_mm": [40, -30, 400], "look_at_mm": [31, 0, 10], "focal_length_mm": 35, "pixel_pitch_um": 5})";
  const auto both = make(head_with_face(camera));
  ASSERT_EQ(both.face.meshes.size(), 12u);  // 2 x (2 lids, skin, caruncle, 2 tear menisci)
  const auto alone = make(R"({"camera": )" + camera + R"(, "eye": {"side": "left", "position_mm": [31, 0, 0],
      "pupil_radius_mm": 3, "gaze": {"target_mm": [0, 0, 600]}},
    "leds": [{"position_mm": [-40, -60, 600], "radius_mm": 2.5}], "eyelids": {"closedness": 0.2}, "face": {}})");
  const auto t2 = scene::scene_ground_truth(both, 1), t1 = scene::scene_ground_truth(alone);
  ASSERT_TRUE(t2.eyelids && t1.eyelids);
  EXPECT_GT(eyeray::test_support::expect_same_margins(*t2.eyelids, *t1.eyelids, 1e-6, 1e-9), 60);
  // The first eye's margins are its own: they differ from the second eye's.
  const auto t0 = scene::scene_ground_truth(both, 0);
  EXPECT_GT((*t0.eyelids->nasal_canthus.p_img - *t2.eyelids->nasal_canthus.p_img).norm(), 10.0);
}

TEST(TwoEyes, SkinsMeetAtTheMidlineWithoutAGap) {
  for (const std::string offset : {"[-31, 0, 0]", "[-34, 0, 0]", "[-28, 0, 0]"}) {
    const auto s = make(head_with_face(R"({"position_mm": [0, 0, 300], "look_at_mm": [0, 0, 10]})", offset));
    const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
    int misses = 0;
    for (int i = -20; i <= 20; ++i)
      for (int j = -20; j <= 20; ++j) {
        const Vec3 target(0.25 * i, 1.0 * j, 15.0);
        const Vec3 o = s.camera.position_world();
        misses += !tracer.intersect(o, (target - o).normalized()).has_value();
      }
    EXPECT_EQ(misses, 0) << offset;
  }
}

TEST(TwoEyes, NearEyeHidesTheFarPupilsAreaAndMargins) {
  const auto s = make(head_with_face(R"({"position_mm": [-300, 0, 120], "look_at_mm": [31, 0, 8]})", "[-31, 0, 0]",
                                     R"({"horizontal_deg": -60})"));
  const auto t = scene::scene_ground_truth(s, 1);
  // The area agrees with the contour: every contour point hidden means nothing visible.
  int valid = 0;
  for (const auto& p : t.pupil.points) valid += p.valid;
  if (valid == 0) {
    EXPECT_EQ(t.pupil_area.visible_fraction, 0.0);
  }
  EXPECT_LE(t.pupil_area.visible_fraction, static_cast<double>(valid) / t.pupil.points.size() + 0.1);
  // Margins: a valid point's pixel ray meets nothing of the near eye before it.
  const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
  const Vec3 o = s.camera.position_world();
  int checked = 0;
  for (const auto* margin : {&t.eyelids->upper_margin, &t.eyelids->lower_margin})
    for (const auto& m : *margin) {
      if (!m.valid) continue;
      const auto hit = tracer.intersect(o, (m.p_world - o).normalized());
      // The point lies on the lid's silhouette, so the single-precision ray aimed at it can
      // graze past everything: then nothing of the near eye lies before it either.
      if (!hit) {
        ++checked;
        continue;
      }
      const bool near_eye_first = (hit->surface == render::Surface::sclera || hit->surface == render::Surface::cornea) &&
                                  hit->eye_index == 0 && hit->t < (m.p_world - o).norm() - 1e-3;
      EXPECT_FALSE(near_eye_first);
      ++checked;
    }
  EXPECT_GT(checked, 20);
  std::cout << valid << " far pupil points visible, area fraction " << t.pupil_area.visible_fraction << "; "
            << checked << " far margin points valid\n";
}

TEST(TwoEyes, BadSecondEyesAreRefused) {
  auto messages = [](const std::string& json) { return eyeray::test_support::refusal_messages(json, true); };
  const auto wrong_side = messages(R"({"head": {"eyes": "both", "eye_offset_mm": [31, 0, 0]}})");
  ASSERT_EQ(wrong_side.size(), 1u);
  EXPECT_NE(wrong_side[0].find("head.eye_offset_mm = [31.0, 0.0, 0.0]: with two eyes the right eye's x must be below -"),
            std::string::npos);
  EXPECT_FALSE(messages(R"({"head": {"eyes": "both", "eye_offset_mm": [-5, 0, 0]}})").empty());
  const auto led = messages(R"({"head": {"eyes": "both"}, "leds": [{"position_mm": [31, 0, 14], "radius_mm": 1}]})");
  ASSERT_FALSE(led.empty());
  EXPECT_NE(led[0].find("leds[0].position_mm = [31.0, 0.0, 14.0]: must be more than"), std::string::npos);
}

}  // namespace
