// The procedural head (face.head): its body mesh is closed and consistently oriented, and
// agrees with the implicit body it is extracted from (ray parity against the signed
// distance's sign, at random points); the face's height fields end inside the body, so no
// edge of them shows; from every side, what a camera sees first is the outside of a surface
// (Embree's hits against the triangles' orientation); the head hides nothing of the eyes that
// the lids leave in view, in the render and in the truth; the rendered pupil lies on its
// analytic contour with the whole head present; bad heads are refused with the field named.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <random>

#include "test_support.hpp"
#include "eyeray/model/head_shape.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace model = eyeray::model;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;
using eyeray::test_support::make_scene;
using eyeray::test_support::refusal_messages;

std::string head_scene(const std::string& camera, const std::string& face = R"({"head": {}})",
                       const std::string& lids = R"({"closedness": 0.2})") {
  std::string s = R"({"camera": )" + camera + R"(, "head": {"position_mm": [0, 0, 0], "eyes": "both"},
    "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": [0, 0, 600]}},
    "leds": [{"position_mm": [-40, -60, 600], "radius_mm": 2.5}], "eyelids": )" + lids;
  if (!face.empty()) s += R"(, "face": )" + face;
  return s + "}";
}

std::string camera_at(const std::string& position, const std::string& look_at = "[0, -10, -60]",
                      double focal_mm = 8.0, const std::string& resolution = "[160, 120]") {
  return R"({"position_mm": )" + position + R"(, "look_at_mm": )" + look_at + R"(, "focal_length_mm": )" +
         std::to_string(focal_mm) + R"(, "pixel_pitch_um": 5, "resolution_px": )" + resolution + "}";
}

TEST(Head, BodyMeshIsClosedAndConsistentlyOriented) {
  struct Case {
    const char* name;
    model::HeadShapeParameters p;
  };
  std::vector<Case> cases;
  cases.push_back({"defaults", {}});
  {
    model::HeadShapeParameters p;
    p.breadth_mm = 120.0;
    p.neck_radius_mm = 70.0;  // the neck wider than the cranium
    cases.push_back({"narrow head, wide neck", p});
  }
  {
    model::HeadShapeParameters p;
    p.breadth_mm = 180.0;
    p.length_mm = 160.0;
    p.vertex_mm = 90.0;
    p.resolution_mm = 2.0;
    cases.push_back({"short, broad, low, fine grid", p});
  }
  {
    model::HeadShapeParameters p;
    p.chin_mm = 145.0;
    p.resolution_mm = 5.0;
    cases.push_back({"long chin, coarse grid", p});
  }
  for (const auto& c : cases) {
    const model::HeadShape head(c.p, {Vec3(-31, 0, 0), Vec3(31, 0, 0)}, 12.0);
    const auto m = head.body_mesh(eyeray::core::Mat3::Identity(), Vec3::Zero());
    // Every directed edge once, and its reverse once: closed, two-manifold along every edge,
    // with neighbouring triangles turned the same way.
    std::map<std::pair<int, int>, int> directed;
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
    int bad = 0;
    for (const auto& [edge, count] : directed) {
      const auto reverse = directed.find({edge.second, edge.first});
      bad += count != 1 || reverse == directed.end() || reverse->second != 1;
    }
    EXPECT_EQ(bad, 0) << c.name;
    EXPECT_GT(m.triangles.size(), 10000u);
    // Outward by winding: each triangle's normal from its vertices' order points the way the
    // signed distance grows (its gradient by central differences at the centroid); slivers
    // of marching tetrahedra where the surface grazes a grid point (below 0.01 mm^2, too
    // small to see) may lie either way.
    int flipped = 0;
    for (const auto& t : m.triangles) {
      const Vec3 n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
      const Vec3 c3 = (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0;
      Vec3 g;
      for (int a = 0; a < 3; ++a)
        g[a] = head.body_signed_distance(c3 + 1e-3 * Vec3::Unit(a)) - head.body_signed_distance(c3 - 1e-3 * Vec3::Unit(a));
      flipped += n.dot(g) <= 0.0 && 0.5 * n.norm() >= 0.01;
    }
    EXPECT_EQ(flipped, 0) << c.name << " of " << m.triangles.size();
    // And the vertex normals (the gradient) agree with the winding around them.
    int inward = 0;
    for (const auto& t : m.triangles) {
      const Vec3 n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
      for (const int v : t) inward += n.dot(m.normals[v]) <= 0.0;
    }
    EXPECT_LT(inward, static_cast<int>(m.triangles.size() / 1000)) << c.name;
  }
}

TEST(Head, BodyMeshAgreesWithItsSignedDistance) {
  const model::HeadShape head(model::HeadShapeParameters{}, {Vec3(-31, 0, 0), Vec3(31, 0, 0)}, 12.0);
  const auto m = head.body_mesh(eyeray::core::Mat3::Identity(), Vec3::Zero());
  const model::MeshIndex index({m});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> x(-80, 80), y(-320, 120), z(-200, 40);
  int compared = 0, disagree = 0, inside = 0;
  for (int i = 0; i < 6000; ++i) {
    const Vec3 q(x(rng), y(rng), z(rng));
    const double d = head.body_signed_distance(q);
    if (std::abs(d) < 0.3) continue;  // within the grid's chord error of the surface
    ++compared;
    inside += d < 0.0;
    disagree += index.inside(q) != (d < 0.0);
  }
  EXPECT_EQ(disagree, 0) << "of " << compared;
  EXPECT_GT(inside, 500);
  EXPECT_GT(compared - inside, 500);
  // Points in the orbits around the eyes (outside the body) and in the cranium (inside).
  EXPECT_FALSE(index.inside(Vec3(-31, 0, -13.5)));
  EXPECT_FALSE(index.inside(Vec3(31, 13.5, 0)));
  EXPECT_TRUE(index.inside(Vec3(0, 30, -90)));
}

TEST(Head, FaceEdgesLieInsideTheBody) {
  const auto s = make_scene(head_scene(camera_at("[0, -20, 600]")));
  ASSERT_EQ(s.face.meshes.size(), 13u);  // 2 x (2 lids), 2 x (skin, caruncle, 2 tear menisci), the body
  const model::MeshIndex body({s.face.meshes[12]});
  int edges = 0, outside = 0;
  for (const std::size_t k : {std::size_t{4}, std::size_t{8}}) {
    const auto& sheet = s.face.meshes[k];
    std::map<std::pair<int, int>, int> uses;
    for (const auto& t : sheet.triangles)
      for (int e = 0; e < 3; ++e) ++uses[{std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])}];
    for (const auto& [edge, count] : uses) {
      if (count != 1) continue;
      const Vec3 mid = 0.5 * (sheet.positions[edge.first] + sheet.positions[edge.second]);
      // Not the midline, where the other side's sheet goes on, nor the hole over the fissure.
      if (std::abs(sheet.positions[edge.first].x()) < 1e-9 && std::abs(sheet.positions[edge.second].x()) < 1e-9) continue;
      if ((mid - s.eye.eyeball_centre_world()).norm() < 20.0 || (mid - s.second_eye->eyeball_centre_world()).norm() < 20.0)
        continue;
      ++edges;
      outside += !body.inside(mid);
    }
  }
  EXPECT_GT(edges, 500);
  EXPECT_EQ(outside, 0) << "of " << edges << " edges";
  // The two sides' sheets share their midline vertices.
  std::vector<Vec3> mid_a, mid_b;
  for (const auto& p : s.face.meshes[4].positions)
    if (std::abs(p.x()) < 1e-9) mid_a.push_back(p);
  for (const auto& p : s.face.meshes[8].positions)
    if (std::abs(p.x()) < 1e-9) mid_b.push_back(p);
  ASSERT_EQ(mid_a.size(), mid_b.size());
  ASSERT_GT(mid_a.size(), 100u);
  double worst = 0.0;
  for (std::size_t i = 0; i < mid_a.size(); ++i) worst = std::max(worst, (mid_a[i] - mid_b[i]).norm());
  EXPECT_LT(worst, 1e-9);
}

// From front, sides, back, above and below, every pixel's first hit on a triangle is on its
// outer side (Embree's geometric normal against the ray): no edge of the face shows its back,
// and nothing of the body's inside is seen. The head fills much of each view.
TEST(Head, EveryViewSeesOnlyOuterSurfaces) {
  struct View {
    std::string position, face, offset;
  };
  std::vector<View> views;
  for (const char* position : {"[0, -20, 600]", "[420, 0, 400]", "[-600, 0, -60]", "[0, 0, -700]", "[0, 450, 300]",
                               "[0, -450, 300]", "[-300, -200, 450]"})
    views.push_back({position, R"({"head": {}})", "[-31, 0, 0]"});
  // An extreme head (short, broad, low, the eyes far apart and forward) from three sides.
  for (const char* position : {"[0, -20, 600]", "[-600, 0, -60]", "[-300, -200, 450]"})
    views.push_back({position, R"({"head": {"breadth_mm": 180, "length_mm": 160, "vertex_mm": 90, "chin_mm": 145}})",
                     "[-45, 5, 4]"});
  for (const auto& v : views) {
    auto json = head_scene(camera_at(v.position), v.face);
    json.replace(json.find(R"("eyes": "both")"), 14, R"("eyes": "both", "eye_offset_mm": )" + v.offset);
    const auto s = make_scene(json);
    const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
    const auto& in = s.camera.intrinsics();
    int hits = 0, backs = 0;
    for (int y = 0; y < in.height_px; ++y)
      for (int x = 0; x < in.width_px; ++x) {
        const auto m = s.camera.pixel_to_normalized({x + 0.5, y + 0.5});
        if (!m) continue;
        const Vec3 o = s.camera.position_world();
        const Vec3 d = s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
        const auto hit = tracer.intersect(o, d);
        if (!hit || hit->surface != render::Surface::skin) continue;
        ++hits;
        backs += hit->geometric_normal.dot(d) >= 0.0;
      }
    EXPECT_EQ(backs, 0) << v.position << " " << v.face << ": " << backs << " of " << hits;
    EXPECT_GT(hits, in.width_px * in.height_px / 5) << v.position;
  }
}

// Seen from the front, the head leaves the eyes as the lids show them: along every pixel's
// ray that meets the eye (sclera, iris, pupil, cornea) with the lids alone, the head's scene
// meets the same part; and the truth's visibility of each pupil point and glint is the same.
// (The caruncle is left out: it lies on the eye by design. From below or aside, cheek and
// nose do hide the eye; the next test holds the truth to the render there.)
TEST(Head, HidesNothingOfTheEyesTheLidsShowFromTheFront) {
  int compared = 0, points = 0;
  const std::string cameras[] = {camera_at("[0, -20, 400]", "[-31, 0, 0]", 35.0, "[320, 240]"),
                                 camera_at("[60, 30, 450]", "[-31, 0, 0]", 35.0, "[320, 240]"),
                                 camera_at("[-90, -40, 400]", "[31, 0, 0]", 35.0, "[320, 240]")};
  for (const auto& camera : cameras)
    for (const char* lids : {R"({"closedness": 0})", R"({"closedness": 0.5})"}) {
      const auto without = make_scene(head_scene(camera, "", lids));
      const auto with = make_scene(head_scene(camera, R"({"head": {}, "caruncle": false})", lids));
      ASSERT_EQ(with.face.meshes.size(), without.face.meshes.size() + 3);  // two skins, the body
      const render::RayTracer a(scene::scene_eyes(without), without.leds, without.face);
      const render::RayTracer b(scene::scene_eyes(with), with.leds, with.face);
      EXPECT_EQ(eyeray::test_support::eye_label_mismatches(with.camera, a, b, with.eye.geometry().cornea_refractive_index,
                                                           compared),
                0)
          << camera << " " << lids;
      for (const int eye : {0, 1}) {
        const auto ta = scene::scene_ground_truth(without, eye), tb = scene::scene_ground_truth(with, eye);
        for (std::size_t i = 0; i < ta.pupil.points.size(); ++i)
          EXPECT_EQ(ta.pupil.points[i].valid, tb.pupil.points[i].valid) << camera << " " << lids << " point " << i;
        for (std::size_t i = 0; i < ta.glints.size(); ++i) EXPECT_EQ(ta.glints[i].visible, tb.glints[i].visible);
        points += ta.pupil.valid_count;
      }
    }
  EXPECT_GT(compared, 20000);
  EXPECT_GT(points, 400);  // over 500 without the tear menisci, which hide the contour seen through them
}

// Where the head does hide the pupil (the nose, seen from the other side), the truth's flags
// agree with the rendered labels: each hidden contour point on
// a pixel wholly covered by skin, lid or lash, each visible one on a pixel with none of them.
TEST(Head, OcclusionFlagsAgreeWithTheLabels) {
  for (const std::string position : {"[60, 0, 120]", "[100, 0, 60]"}) {
    const auto s = make_scene(head_scene(camera_at(position, "[-31, 0, 0]", 8.0, "[320, 240]"), R"({"head": {}})",
                                         R"({"closedness": 0.3})"));
    const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {128, 0, 0}, s.face, nullptr, {&*s.second_eye});
    const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
    const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 4);
    const auto [hidden, visible] = eyeray::test_support::check_occlusion_against_labels(
        t.pupil, cov, s.camera.intrinsics().width_px, s.camera.intrinsics().height_px, position);
    std::cout << position << ": " << hidden << " hidden and " << visible << " visible pupil points checked\n";
    EXPECT_GT(hidden, 10) << position;
    EXPECT_GT(visible, 10) << position;
  }
}

// The consistency of the render with the truth holds with the whole head present: the
// coverage's iso-line of the pupil lies on the analytic contour (visible part).
TEST(Head, RenderedPupilLiesOnItsContour) {
  // Without the tear menisci, which would cut the pupil's rendered outline under the upper lid
  // (seen from below): the test is about the pupil's outline with the head.
  const auto s = make_scene(head_scene(camera_at("[-20, -40, 300]", "[-31, 0, 10]", 35.0, "[800, 600]"), R"({"head": {}})",
                                       R"({"closedness": 0.2, "tear_meniscus": {"enabled": false}})"));
  auto options = s.truth;
  options.pupil_contour_points = 1024;
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, options, s.face, nullptr, {&*s.second_eye});
  ASSERT_GT(t.pupil.valid_count, 900);
  const render::RayTracer tracer(scene::scene_eyes(s), s.leds, s.face);
  std::size_t count = 0;
  const double worst = eyeray::test_support::worst_pupil_iso_distance(
      s.camera, tracer, s.eye.geometry().cornea_refractive_index, t.pupil, true, count);
  ASSERT_GT(count, 50u);
  std::cout << count << " iso points of the pupil with the head, worst " << worst << " px from its contour\n";
  EXPECT_LT(worst, 0.06);
}

TEST(Head, BadHeadsAreRefused) {
  auto has = [](const std::vector<std::string>& messages, const std::string& part) {
    for (const auto& m : messages)
      if (m.find(part) != std::string::npos) return true;
    return false;
  };
  const std::string camera = camera_at("[0, -20, 600]");
  // One eye.
  const auto one = refusal_messages(R"({"camera": )" + camera + R"(, "head": {"position_mm": [0, 0, 0]},
      "eyelids": {}, "face": {"head": {}}})");
  EXPECT_TRUE(has(one, "face.head") && has(one, "head.eyes")) << (one.empty() ? "" : one[0]);
  // Unknown key, out of range.
  EXPECT_TRUE(has(refusal_messages(head_scene(camera, R"({"head": {"ears": true}})")), "face.head.ears"));
  const auto wide = refusal_messages(head_scene(camera, R"({"head": {"breadth_mm": 300}})"));
  EXPECT_TRUE(has(wide, "face.head.breadth_mm") && has(wide, "300"));
  // Eyes sunk into the skull, off the eyes' level or beside the head; the camera inside
  // the head; an LED's sphere partly inside it.
  auto with_offset = [&](const std::string& offset) {
    auto json = head_scene(camera);
    json.replace(json.find(R"("eyes": "both")"), 14, R"("eyes": "both", "eye_offset_mm": )" + offset);
    return json;
  };
  for (const char* offset : {"[-31, 0, -10]", "[-31, -40, 0]", "[-60, 0, 0]", "[-15, 0, 0]"})
    EXPECT_TRUE(has(refusal_messages(with_offset(offset)), "head.eye_offset_mm")) << offset;
  EXPECT_TRUE(refusal_messages(with_offset("[-31, 0, -5]"), true).empty());
  EXPECT_TRUE(refusal_messages(with_offset("[-47, 10, 5]"), true).empty());
  const model::HeadShape shape(model::HeadShapeParameters{}, {Vec3(-31, 0, 0), Vec3(31, 0, 0)}, 12.0);
  double top = 150.0;  // the top of the head above the cranium's centre, by bisection on the distance
  for (double lo = 20.0, hi = 150.0; hi - lo > 1e-6; top = 0.5 * (lo + hi))
    (shape.body_signed_distance(Vec3(0, 0.5 * (lo + hi), -92.5)) < 0.0 ? lo : hi) = 0.5 * (lo + hi);
  auto with_led = [&](double above_mm) {
    auto json = head_scene(camera);
    json.replace(json.find("[-40, -60, 600]"), 15, "[0, " + std::to_string(top + above_mm) + ", -92.5]");
    return json;
  };
  EXPECT_TRUE(has(refusal_messages(with_led(2.0), true), "the LED's sphere reaches inside the head"));
  EXPECT_TRUE(refusal_messages(with_led(3.5), true).empty());
  const auto inside = refusal_messages(head_scene(camera_at("[0, 20, -100]", "[0, 20, 600]")), true);
  EXPECT_TRUE(has(inside, "camera.position_mm") && has(inside, "inside the head")) << (inside.empty() ? "" : inside[0]);
  // The defaults build.
  EXPECT_TRUE(refusal_messages(head_scene(camera), true).empty());
}

}  // namespace
