// The face (eyelids) in the scene, the ray tracer, the renderer and the ground truth: a
// closed eye shows no pupil point and no glint; the visible fraction of the pupil contour
// falls monotonically through a blink; the truth's occlusion flags agree with the rendered
// labels (a hidden pupil point lies under skin, a visible one does not); Embree's triangle
// hits agree with the truth's independent segment-triangle test; bad eyelid parameters are
// refused.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "eyeray/core/errors.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;

std::string near_eye(const std::string& eyelids) {
  return R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}, {"position_mm": [24, -16, 30], "radius_mm": 0.5}],
    "eyelids": )" + eyelids + "}";
}

scene::Scene make(const std::string& json) { return scene::build_scene(scene::parse_scene(scene::Json::parse(json))); }

TEST(Face, ClosedEyeShowsNoPupilAndNoGlint) {
  const auto s = make(near_eye(R"({"closedness": 1})"));
  ASSERT_EQ(s.face.meshes.size(), 2u);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, s.truth, s.face);
  EXPECT_EQ(t.pupil.valid_count, 0);
  EXPECT_FALSE(t.pupil.ellipse.has_value());
  EXPECT_EQ(t.iris.valid_count, 0);
  for (const auto& g : t.glints) EXPECT_FALSE(g.visible);
  // And the render agrees: no pupil, iris or glint coverage anywhere.
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 2);
  double pupil = 0.0, iris = 0.0, glint = 0.0, skin = 0.0;
  for (std::size_t k = 0; k < cov.glint.size(); ++k) {
    pupil += cov.coverage[static_cast<int>(render::Label::pupil)][k];
    iris += cov.coverage[static_cast<int>(render::Label::iris)][k];
    skin += cov.coverage[static_cast<int>(render::Label::skin)][k];
    glint += cov.glint[k];
  }
  EXPECT_EQ(pupil, 0.0);
  EXPECT_EQ(iris, 0.0);
  EXPECT_EQ(glint, 0.0);
  EXPECT_GT(skin, 1000.0);
}

TEST(Face, VisiblePupilFallsMonotonicallyThroughABlink) {
  int previous = 1 << 30;
  for (int k = 0; k <= 10; ++k) {
    const auto s = make(near_eye(R"({"closedness": )" + std::to_string(k / 10.0) + "}"));
    const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {256, 0, 0}, s.face);
    EXPECT_LE(t.pupil.valid_count, previous) << "closedness " << k / 10.0;
    previous = t.pupil.valid_count;
  }
  EXPECT_EQ(previous, 0);
}

// Embree's triangle hits against the truth's Moller-Trumbore test: the segment to just before
// the reported hit is clear, the segment to just beyond it is not.
TEST(Face, TriangleHitsAgreeWithAnIndependentTest) {
  const auto s = make(near_eye(R"({"closedness": 0.5})"));
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  int hits = 0;
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 64; ++i) {
      const auto m = s.camera.pixel_to_normalized({i * 10.0, j * 10.0});
      const Vec3 d = s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
      const Vec3 o = s.camera.position_world();
      const auto hit = tracer.intersect(o, d);
      if (!hit || hit->surface != render::Surface::skin) continue;
      ++hits;
      EXPECT_FALSE(truth::segment_hits_face(o, o + (hit->t - 1e-3) * d, s.face));
      EXPECT_TRUE(truth::segment_hits_face(o, o + (hit->t + 1e-3) * d, s.face));
    }
  EXPECT_GT(hits, 100);
}

// The truth's occlusion flags against the rendered labels: a pupil contour point hidden by a
// lid or a lash lies on a pixel covered by the face (skin, lid margin, eyelash), a visible
// one on a pixel with none of it (points within a pixel of the face's edge in the image are
// ambiguous and skipped).
TEST(Face, OcclusionFlagsAgreeWithTheLabels) {
  const auto s = make(near_eye(R"({"closedness": 0.55})"));
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {128, 0, 0}, s.face);
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 4);
  const int width = s.camera.intrinsics().width_px;
  std::vector<float> face(cov.coverage[0].size(), 0.0f);
  for (const auto l : {render::Label::skin, render::Label::eyelid_margin, render::Label::eyelash})
    for (std::size_t i = 0; i < face.size(); ++i) face[i] += cov.coverage[static_cast<int>(l)][i];
  int hidden = 0, visible = 0;
  for (const auto& p : t.pupil.points) {
    if (!p.p_img || !p.path_found || !p.front_facing || !p.inside_limbus) continue;
    const int x = static_cast<int>(std::lround(p.p_img->x())), y = static_cast<int>(std::lround(p.p_img->y()));
    if (x < 1 || y < 1 || x >= width - 1 || y >= s.camera.intrinsics().height_px - 1) continue;
    bool mixed = false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const float c = face[(y + dy) * width + (x + dx)];
        mixed |= c > 1e-6f && c < 1.0f - 1e-6f;
      }
    if (mixed) continue;
    const float c = face[y * width + x];
    if (p.unoccluded_by_face) {
      EXPECT_LT(c, 1e-6f) << "visible point at " << p.p_img->transpose();
      ++visible;
    } else {
      EXPECT_GT(c, 1.0f - 1e-6f) << "hidden point at " << p.p_img->transpose();
      ++hidden;
    }
  }
  std::cout << hidden << " hidden and " << visible << " visible pupil points checked\n";
  EXPECT_GT(hidden, 5);
  EXPECT_GT(visible, 5);
}

TEST(Face, BadEyelidParametersAreRefused) {
  auto messages = [](const std::string& json) {
    try {
      scene::parse_scene(scene::Json::parse(json));
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages();
    }
    return std::vector<std::string>{};
  };
  EXPECT_EQ(messages(R"({"eyelids": {"closedness": 1.5}})"),
            std::vector<std::string>{"eyelids.closedness = 1.5: must be in [0.0, 1.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"closedness": 0.5, "upper_openness": 1}})"),
            std::vector<std::string>{
                "eyelids.closedness: give either closedness or upper_openness/lower_openness, not both"});
  EXPECT_EQ(messages(R"({"eyelids": {"fissure_width_mm": 30}})"),
            std::vector<std::string>{"eyelids.fissure_width_mm = 30: must be in (0.0, 24.6)"});
  EXPECT_EQ(messages(R"({"eyelids": {"lashes": 3}})").size(), 1u);
  EXPECT_TRUE(messages(R"({"eyelids": {}})").empty());
}

// Nothing may sit inside a lid, and the margins must stay within the lids' extent (found in
// review: a camera at [0, 9.5, 10] sat inside the upper lid). The inside test (ray parity)
// is checked against points known to be inside and outside.
TEST(Face, CameraAndLedsInsideALidAreRefused) {
  auto build_messages = [](const std::string& json) {
    try {
      scene::build_scene(scene::parse_scene(scene::Json::parse(json)));
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages();
    }
    return std::vector<std::string>{};
  };
  EXPECT_EQ(build_messages(R"({"camera": {"position_mm": [0, 9.5, 10]}, "eyelids": {}})"),
            std::vector<std::string>{"camera.position_mm = [0.0, 9.5, 10.0]: inside the upper eyelid"});
  EXPECT_EQ(build_messages(R"({"leds": [{"position_mm": [0, -9.5, 10.2], "radius_mm": 0.5}], "eyelids": {}})"),
            std::vector<std::string>{
                "leds[0].position_mm = [0.0, -9.5, 10.2]: the LED's sphere reaches inside the lower eyelid"});
  const auto fold = build_messages(R"({"eyelids": {"upper_height_mm": 12, "extent_deg": 30}})");
  ASSERT_EQ(fold.size(), 1u);
  EXPECT_EQ(fold[0].rfind("eyelids.extent_deg = 30.0: the upper margin reaches ", 0), 0u) << fold[0];
  EXPECT_TRUE(build_messages(R"({"eyelids": {}})").empty());
  // The parity test: the midpoint between an inner and an outer vertex is inside the lid, a
  // point a millimetre off the outer skin is outside.
  const auto s = make(near_eye("{}"));
  const auto& mesh = s.face.meshes[0];
  const Vec3 c = s.eye.eyeball_centre_world();
  const std::size_t profile = mesh.positions.size() / 96;  // the default 96 columns
  for (const std::size_t v : {10 * profile + 5, 40 * profile + 12, 80 * profile + 20}) {
    const Vec3 outer = mesh.positions[v];  // rows 0..31 of a column are the outer skin
    const Vec3 dir = (outer - c).normalized();
    EXPECT_TRUE(eyeray::model::point_inside_mesh(mesh, outer - 0.5 * s.eyelids->thickness_mm * dir)) << v;
    EXPECT_FALSE(eyeray::model::point_inside_mesh(mesh, outer + 1.0 * dir)) << v;
  }
}

}  // namespace
