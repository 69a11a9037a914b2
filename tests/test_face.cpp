// The face (eyelids) in the scene, the ray tracer, the renderer and the ground truth: a
// closed eye shows no pupil point and no glint; the visible fraction of the pupil contour
// falls monotonically through a blink; the truth's occlusion flags agree with the rendered
// labels (a hidden pupil point lies under skin, a visible one does not); Embree's triangle
// hits agree with the truth's independent segment-triangle test; bad eyelid parameters are
// refused.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "test_support.hpp"
#include "eyeray/core/errors.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/model/face_geometry.hpp"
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

scene::Scene make(const std::string& json) { return eyeray::test_support::make_scene(json); }

TEST(Face, ClosedEyeShowsNoPupilAndNoGlint) {
  const auto s = make(near_eye(R"({"closedness": 1})"));
  ASSERT_EQ(s.face.meshes.size(), 4u);  // lids, tear menisci
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, s.truth, s.face);
  EXPECT_EQ(t.pupil.valid_count, 0);
  EXPECT_FALSE(t.pupil.ellipse.has_value());
  EXPECT_EQ(t.pupil_area.visible_area_px2, 0.0);
  EXPECT_GT(t.pupil_area.area_px2, 0.0);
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
  const auto [hidden, visible] = eyeray::test_support::check_occlusion_against_labels(
      t.pupil, cov, s.camera.intrinsics().width_px, s.camera.intrinsics().height_px, "near eye");
  std::cout << hidden << " hidden and " << visible << " visible pupil points checked\n";
  EXPECT_GT(hidden, 5);
  EXPECT_GT(visible, 5);
}

TEST(Face, BadEyelidParametersAreRefused) {
  auto messages = [](const std::string& json) { return eyeray::test_support::refusal_messages(json, false); };
  EXPECT_EQ(messages(R"({"eyelids": {"closedness": 1.5}})"),
            std::vector<std::string>{"eyelids.closedness = 1.5: must be in [0.0, 1.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"closedness": 0.5, "upper_openness": 1}})"),
            std::vector<std::string>{
                "eyelids.closedness: give either closedness or upper_openness/lower_openness, not both"});
  EXPECT_EQ(messages(R"({"eyelids": {"fissure_width_mm": 30}})"),
            std::vector<std::string>{"eyelids.fissure_width_mm = 30: must be in [10.0, 24.6)"});
  EXPECT_EQ(messages(R"({"eyelids": {"lashes": 3}})").size(), 1u);
  EXPECT_TRUE(messages(R"({"eyelids": {}})").empty());
}

// Nothing may sit inside a lid, and the margins must stay within the lids' extent (found in
// review: a camera at [0, 9.5, 10] sat inside the upper lid). The inside test (ray parity)
// is checked against points known to be inside and outside.
TEST(Face, CameraAndLedsInsideALidAreRefused) {
  auto build_messages = [](const std::string& json) { return eyeray::test_support::refusal_messages(json, true); };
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

namespace {

/// Sum of the face's coverage planes (skin and lid margin; lashes when asked).
std::vector<float> lid_coverage(const render::CoverageImage& cov, bool with_lashes) {
  std::vector<float> out(cov.coverage[0].size(), 0.0f);
  std::vector<render::Label> labels{render::Label::skin, render::Label::eyelid_margin};
  if (with_lashes) labels.push_back(render::Label::eyelash);
  for (const auto l : labels)
    for (std::size_t i = 0; i < out.size(); ++i) out[i] += cov.coverage[static_cast<int>(l)][i];
  return out;
}

// The margins' polylines against the rendered label boundary between lid and eye. Along a
// pixel column (a row, where the margin runs steeper than 45 degrees) a window of 9 pixels
// across the margin holds a lid length equal to the sum of its lid coverage, which puts the
// rendered edge at the column's centre to within the coverage grid's 1/16 px; the truth's
// polyline, interpolated to that centre, must lie within 0.5 px of it (the issue's bound).
// The polyline's points are dense (512 per lid, 1-2 px apart), so that its chords between
// them stay within 0.01 px of the curve.
void check_margins_on_label_boundaries(scene::Scene s, int& checked, double& worst) {
  s.truth.eyelid_margin_points = 512;
  const auto t = scene::scene_ground_truth(s);
  ASSERT_TRUE(t.eyelids.has_value());
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const int w = s.camera.intrinsics().width_px, h = s.camera.intrinsics().height_px;
  for (const auto* margin : {&t.eyelids->upper_margin, &t.eyelids->lower_margin}) {
    for (std::size_t k = 0; k + 1 < margin->size(); ++k) {
      const auto &p = (*margin)[k], &q = (*margin)[k + 1];
      if (!p.valid || !q.valid) continue;
      // Seen through a tear meniscus, the labels show the meniscus (the edge is behind it).
      if (p.through_tear_meniscus || q.through_tear_meniscus) continue;
      const Vec2 d = q.p_img - p.p_img;
      const bool by_column = std::abs(d.y()) <= std::abs(d.x());
      // The pixel centre between p and q on the scan axis, and the polyline there.
      const double along_p = by_column ? p.p_img.x() : p.p_img.y();
      const double along_q = by_column ? q.p_img.x() : q.p_img.y();
      const int c = static_cast<int>(std::lround(0.5 * (along_p + along_q)));
      if ((c - along_p) * (c - along_q) > 0.0) continue;  // no centre between them
      const double f = (c - along_p) / (along_q - along_p);
      const Vec2 m = p.p_img + f * d;
      const double across = by_column ? m.y() : m.x();
      const int first = static_cast<int>(std::lround(across)) - 4;
      if (c < 0 || c >= (by_column ? w : h) || first < 0 || first + 8 >= (by_column ? h : w)) continue;
      // The window's coverage (16 x 16 rays per pixel).
      const render::PixelRegion window = by_column ? render::PixelRegion{c, first, 1, 9} : render::PixelRegion{first, c, 9, 1};
      const auto lid = lid_coverage(
          render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, window, 16), false);
      double sum = 0.0;
      for (int i = 0; i < 9; ++i) sum += lid[i];
      const double head = lid[0], tail = lid[8];
      // Only clean edges: all lid at one end of the window, none at the other (the other lid
      // near the canthi, or the background, spoil it).
      double edge;
      if (head > 0.999 && tail < 0.001) {
        edge = first - 0.5 + sum;
      } else if (head < 0.001 && tail > 0.999) {
        edge = first + 8.5 - sum;
      } else {
        continue;
      }
      worst = std::max(worst, std::abs(edge - across));
      EXPECT_LT(std::abs(edge - across), 0.5) << "margin point s = " << p.s << " at " << m.transpose();
      ++checked;
    }
  }
}

}  // namespace

TEST(Face, EyelidMarginsLieOnTheLabelBoundaries) {
  const std::string no_lashes = R"("eyelashes": {"upper": {"count": 0}, "lower": {"count": 0}})";
  int checked = 0;
  double worst = 0.0;
  // The near-eye camera below the eye, and a frontal one, at two openings.
  check_margins_on_label_boundaries(make(near_eye(R"({"closedness": 0.3, )" + no_lashes + "}")), checked, worst);
  const std::string frontal = R"({"camera": {"position_mm": [0, 5, 60], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 6, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [-60, -30, 1000]}},
    "leds": [{"position_mm": [-12, -20, 50], "radius_mm": 0.5}],
    "eyelids": {"closedness": 0.1, )" + no_lashes + "}}";
  check_margins_on_label_boundaries(make(frontal), checked, worst);
  std::cout << checked << " margin points checked, worst " << worst << " px\n";
  // 1256 without the tear meniscus; the margin seen through its meniscus is left out (the
  // upper lid's edge from below, the lower's from above).
  EXPECT_GT(checked, 500);
}

// The visible pupil area against the rendered coverage: the pupil coverage summed over the
// image equals the truth's visible area with lids and lashes, and its whole refracted area
// without a face.
TEST(Face, VisiblePupilAreaAgreesWithTheCoverage) {
  const auto with_face = make(near_eye(R"({"closedness": 0.45})"));
  auto bare_description = scene::parse_scene(scene::Json::parse(near_eye(R"({"closedness": 0.45})")));
  bare_description.eyelids.reset();
  bare_description.eyelashes.reset();
  const auto bare = scene::build_scene(bare_description);
  const auto t = scene::scene_ground_truth(with_face);
  const auto t_bare = scene::scene_ground_truth(bare);
  // Over the bare pupil's bounding box, 4 px wider.
  for (const auto& p : t_bare.pupil.points) ASSERT_TRUE(p.valid);
  const render::PixelRegion region = eyeray::test_support::contour_region(t_bare.pupil, 4);
  auto pupil_sum = [&](const scene::Scene& s) {
    const render::RayTracer tracer(s.eye, s.leds, s.face);
    const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, region, 8);
    double sum = 0.0;
    for (const float c : cov.coverage[static_cast<int>(render::Label::pupil)]) sum += c;
    return sum;
  };
  const double rendered = pupil_sum(with_face), rendered_bare = pupil_sum(bare);
  std::cout << "pupil area: truth " << t.pupil_area.visible_area_px2 << " of " << t.pupil_area.area_px2
            << " px^2 (fraction " << t.pupil_area.visible_fraction << "), rendered " << rendered << " of "
            << rendered_bare << "\n";
  EXPECT_NEAR(t_bare.pupil_area.visible_fraction, 1.0, 1e-12);
  EXPECT_NEAR(t_bare.pupil_area.area_px2, t.pupil_area.area_px2, 1e-9 * t.pupil_area.area_px2);
  EXPECT_NEAR(rendered_bare, t_bare.pupil_area.area_px2, 0.005 * rendered_bare);
  EXPECT_NEAR(rendered, t.pupil_area.visible_area_px2, 0.002 * rendered_bare);
  EXPECT_GT(t.pupil_area.visible_fraction, 0.2);
  EXPECT_LT(t.pupil_area.visible_fraction, 0.9);
}

// The visible pupil area (adaptive cells along the occluders' outlines) against the fixed
// polar grid at 256 x 2048 cells, which shares only the per-point refraction and occlusion
// tests: they agree within the area's own error estimate plus the grid's (its change from
// half the resolution; it converges to first order). Lids alone, lids with lashes, and a
// frontal view whose lashes cross the pupil.
TEST(Face, VisiblePupilAreaAgreesWithAFineGrid) {
  const std::string no_lashes = R"("eyelashes": {"upper": {"count": 0}, "lower": {"count": 0}})";
  const std::string frontal = R"({"camera": {"position_mm": [0, 5, 60], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 6, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [0, 200, 1000]}},
    "leds": [{"position_mm": [-12, -20, 50], "radius_mm": 0.5}],
    "eyelids": {"closedness": 0.5}})";
  int checked = 0;
  for (const std::string& json : {near_eye(R"({"closedness": 0.45, )" + no_lashes + "}"),
                                  near_eye(R"({"closedness": 0.45})"), near_eye(R"({"closedness": 0.7})"), frontal}) {
    const auto s = make(json);
    const truth::PupilArea a = truth::compute_pupil_area(s.camera, s.eye, s.face, s.truth);
    const truth::PupilArea fine = truth::compute_pupil_area_grid(s.camera, s.eye, s.face, 256, 2048);
    const truth::PupilArea half = truth::compute_pupil_area_grid(s.camera, s.eye, s.face, 128, 1024);
    ASSERT_EQ(a.method, truth::PupilAreaMethod::cells);
    const double grid_error = std::abs(fine.visible_area_px2 - half.visible_area_px2);
    EXPECT_NEAR(a.area_px2, fine.area_px2, 1e-5 * a.area_px2);
    EXPECT_NEAR(a.visible_area_px2, fine.visible_area_px2, a.visible_area_error_px2 + grid_error);
    // The estimate stays within the tolerance (plus the quadratures' small share).
    EXPECT_LE(a.visible_area_error_px2, 1.1 * s.truth.pupil_area_tolerance * a.area_px2);
    EXPECT_GT(a.visible_fraction, 0.02);
    EXPECT_LT(a.visible_fraction, 0.98);
    std::cout << "visible " << a.visible_area_px2 << " of " << a.area_px2 << " px^2 (estimated error "
              << a.visible_area_error_px2 << ", " << a.cells << " cells); grid 256 x 2048: " << fine.visible_area_px2
              << " (its change from 128 x 1024: " << grid_error << ")\n";
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

TEST(Face, VisiblePupilFractionFallsMonotonicallyThroughABlink) {
  double previous = 2.0;
  for (int k = 0; k <= 10; ++k) {
    const auto s = make(near_eye(R"({"closedness": )" + std::to_string(k / 10.0) + "}"));
    const double fraction = scene::scene_ground_truth(s).pupil_area.visible_fraction;
    EXPECT_LE(fraction, previous) << "closedness " << k / 10.0;
    previous = fraction;
  }
  EXPECT_EQ(previous, 0.0);
}

// The truth's mesh index against brute force over every triangle: the same first hit along
// random rays through the lids.
TEST(Face, MeshIndexAgreesWithBruteForce) {
  const auto s = make(near_eye(R"({"closedness": 0.5})"));
  const eyeray::model::MeshIndex index(s.face.meshes);
  eyeray::core::Pcg32 rng(11, 12, 13, 14);
  int hits = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Vec3 o(40 * rng.next_double() - 20, 40 * rng.next_double() - 20, 30 + 10 * rng.next_double());
    const Vec3 target(30 * rng.next_double() - 15, 30 * rng.next_double() - 15, 15 * rng.next_double());
    const Vec3 d = (target - o).normalized();
    double brute = 1e30;
    for (const auto& mesh : s.face.meshes)
      for (const auto& tri : mesh.triangles) {
        const auto t = eyeray::core::line_triangle_hit(o, d, mesh.positions[tri[0]], mesh.positions[tri[1]],
                                                       mesh.positions[tri[2]]);
        if (t && *t > 0.0) brute = std::min(brute, *t);
      }
    EXPECT_EQ(index.first_hit(o, d, 0.0, 1e30), brute) << trial;
    hits += brute < 1e30;
  }
  EXPECT_GT(hits, 100);
}

// The consistency of the rendering issue with the whole face present (lids, lashes, skin,
// caruncle): on the visible part of the pupil, the rendered coverage's 0.5 iso-line lies on
// the analytic refracted contour (points next to any face coverage are the face's edges, not
// the pupil's, and are left out), and the visible glints' coverage centroids match their
// analytic images.
TEST(Face, RenderConsistencyHoldsWithTheFace) {
  const auto s = make(R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 4, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [80, 40, 1000]}},
    "leds": [{"position_mm": [-14, -2, 38], "radius_mm": 1.0}, {"position_mm": [16, 4, 38], "radius_mm": 1.0}],
    "eyelids": {"closedness": 0.35}, "face": {}})");
  ASSERT_EQ(s.face.meshes.size(), 6u);  // lids, skin, caruncle, tear menisci
  ASSERT_FALSE(s.face.hairs.empty());
  auto options = s.truth;
  options.pupil_contour_points = 1024;
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, options, s.face);
  ASSERT_GT(t.pupil.valid_count, 100);
  ASSERT_LT(t.pupil.valid_count, 1024);  // partly hidden
  const render::PixelRegion region = eyeray::test_support::contour_region(t.pupil, 4);
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, region, 12);
  const auto face = lid_coverage(cov, true);
  auto face_at = [&](int x, int y) { return face[(y - region.y0) * region.width + (x - region.x0)]; };
  int checked = 0;
  double worst = 0.0;
  for (const auto& q : eyeray::test_support::iso_points(cov, render::Label::pupil)) {
    const int x = static_cast<int>(std::lround(q.x)), y = static_cast<int>(std::lround(q.y));
    bool near_face = false;
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) near_face |= face_at(x + dx, y + dy) > 0.0f;
    if (near_face) continue;
    // Distance to the analytic contour's polyline through its valid points.
    const double best = eyeray::test_support::distance_to_contour(t.pupil, Vec2(q.x, q.y), true);
    worst = std::max(worst, best);
    EXPECT_LT(best, 0.06) << "iso point " << q.x << " " << q.y;
    ++checked;
  }
  std::cout << checked << " visible pupil boundary points, worst " << worst << " px from the contour\n";
  EXPECT_GT(checked, 100);
  // Glints: the visible ones' coverage centroids.
  int glints = 0;
  for (const auto& g : t.glints) {
    if (!g.visible || !g.image_ellipse) continue;
    const int half = static_cast<int>(std::ceil(g.image_ellipse->semi_major)) + 3;
    const render::PixelRegion r{static_cast<int>(g.p_img->x()) - half, static_cast<int>(g.p_img->y()) - half,
                                2 * half + 1, 2 * half + 1};
    const auto gc = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, r, 16);
    double area = 0.0, sx = 0.0, sy = 0.0;
    for (int y = 0; y < r.height; ++y)
      for (int x = 0; x < r.width; ++x) {
        const double wgt = gc.glint[y * r.width + x];
        area += wgt;
        sx += wgt * (r.x0 + x);
        sy += wgt * (r.y0 + y);
      }
    ASSERT_GT(area, 0.5);
    // A glint whose centre is visible can still be cut by a lash crossing its image: its
    // visible part's centroid is then not the glint's. For those (covering less than 90 % of
    // the image ellipse's area) the check is what the truth says: the centre's pixel shows
    // the glint.
    const double expected_area = eyeray::core::pi * g.image_ellipse->semi_major * g.image_ellipse->semi_minor;
    if (area < 0.9 * expected_area) {
      std::cout << "glint of led " << g.led_index << " partly hidden: " << area << " of " << expected_area << " px^2\n";
      const int cx = static_cast<int>(std::floor(g.p_img->x())) - r.x0, cy = static_cast<int>(std::floor(g.p_img->y())) - r.y0;
      EXPECT_GT(gc.glint[cy * r.width + cx], 0.0f) << "led " << g.led_index;
      ++glints;
      continue;
    }
    EXPECT_LT((Vec2(sx / area, sy / area) - *g.p_img).norm(), 0.3) << "led " << g.led_index;
    ++glints;
  }
  EXPECT_GE(glints, 1);
}

// The periocular skin sits under the lids and behind the fissure: adding it to open lids
// hides no pupil point and no glint that the lids alone leave visible, from a frontal, a
// near-eye and a side camera, and across gaze; with a blink half-way it still hides nothing
// more. And the skin is there: it fills most of a wide frontal view.
TEST(Face, PeriocularSkinHidesNothingTheLidsShow) {
  const std::string cameras[] = {"[0, 5, 60]", "[8, -24, 36]", "[-30, 6, 40]"};
  const std::string gazes[] = {"[0, 0, 1000]", "[300, 200, 1000]", "[-400, -150, 1000]"};
  int compared = 0;
  for (const auto& camera : cameras)
    for (const auto& gaze : gazes)
      for (const char* lids : {R"({"closedness": 0})", R"({"closedness": 0.5})"}) {
        const std::string base = R"({"camera": {"position_mm": )" + camera + R"(, "look_at_mm": [0, 0, 10],
            "focal_length_mm": 4, "pixel_pitch_um": 3},
          "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": )" + gaze + R"(}},
          "leds": [{"position_mm": [-14, -2, 38], "radius_mm": 0.5}, {"position_mm": [16, 4, 38], "radius_mm": 0.5}],
          "eyelids": )" + lids;
        const auto without = make(base + "}");
        const auto with = make(base + R"(, "face": {}})");
        ASSERT_EQ(with.face.meshes.size(), without.face.meshes.size() + 2);
        const auto a = scene::scene_ground_truth(without), b = scene::scene_ground_truth(with);
        for (std::size_t i = 0; i < a.pupil.points.size(); ++i)
          EXPECT_EQ(a.pupil.points[i].valid, b.pupil.points[i].valid) << camera << " " << gaze << " " << lids << " point " << i;
        for (std::size_t i = 0; i < a.glints.size(); ++i) EXPECT_EQ(a.glints[i].visible, b.glints[i].visible);
        // Equal within the two areas' error estimates (the skin's outlines can change the cells).
        EXPECT_NEAR(a.pupil_area.visible_area_px2, b.pupil_area.visible_area_px2,
                    a.pupil_area.visible_area_error_px2 + b.pupil_area.visible_area_error_px2);
        compared += a.pupil.valid_count;
      }
  EXPECT_GT(compared, 500);
  // The skin fills a wide frontal view (no background between lids and face).
  const auto s = make(R"({"camera": {"position_mm": [0, 5, 80], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 2.5, "pixel_pitch_um": 3, "resolution_px": [160, 120]},
    "eye": {"pupil_radius_mm": 3}, "eyelids": {}, "face": {}})");
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, {}, 2);
  double background = 0.0;
  for (const float c : cov.coverage[static_cast<int>(render::Label::background)]) background += c;
  EXPECT_EQ(background, 0.0);
}

TEST(Face, BadFaceParametersAreRefused) {
  auto messages = [](const std::string& json) { return eyeray::test_support::refusal_messages(json, true); };
  EXPECT_EQ(messages(R"({"face": {}})"),
            std::vector<std::string>{"face: needs eyelids (the skin is set around them); add an \"eyelids\" section"});
  EXPECT_EQ(messages(R"({"eyelids": {}, "face": {"brow_height_mm": 3}})"),
            std::vector<std::string>{"face.brow_height_mm = 3: must be in [8.0, 30.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {}, "face": {"junction_down_mm": 13}})"),
            std::vector<std::string>{"face.junction_down_mm = 13.0: the skin's blend (1.15 times it) must end within the "
                                     "lids' reach, 13.61955415 mm from the eye's axis (raise eyelids.extent_deg or lower it)"});
  EXPECT_EQ(messages(R"({"head": {"rotation_deg": [0, 10, 0]}, "eye": {"position_mm": [1, 2, 3]}})"),
            std::vector<std::string>{"eye.position_mm: with a head section the head places the eye; give "
                                     "head.position_mm and head.eye_offset_mm instead"});
  EXPECT_EQ(messages(R"({"head": {"pose": 1}})"),
            std::vector<std::string>{"head.pose: unknown key (allowed here: eye_offset_mm, eyes, position_mm, rotation_deg)"});
  // An LED on the nose's slope whose lowest point clears the skin but whose side does not
  // (found in review: only the point straight below the centre was tested).
  bool slope_refused = false;
  for (const auto& m : messages(R"({"eyelids": {}, "face": {}, "leds": [{"position_mm": [19.5, 0, 17.5], "radius_mm": 3}]})"))
    slope_refused |= m.find("the LED's sphere reaches behind the face's skin") != std::string::npos;
  EXPECT_TRUE(slope_refused);
  const auto behind = messages(R"({"camera": {"position_mm": [0, 30, 5], "look_at_mm": [0, 0, 10]}, "eyelids": {}, "face": {}})");
  ASSERT_EQ(behind.size(), 1u);
  EXPECT_EQ(behind[0], "camera.position_mm = [0.0, 30.0, 5.0]: behind the face's skin (see face)");
}

// The skin changes nothing of the eye the lids leave in view, in the render itself: along
// every pixel's centre ray, a pixel that shows the eye (sclera, iris, pupil, cornea) with the
// lids alone shows the same with the periocular skin added (caruncle off). Found in review:
// the skin once sank through the lid-eye gap and the anterior chamber (323 such pixels in the
// near-eye view).
TEST(Face, SkinLeavesTheRenderedEyeAsTheLidsShowIt) {
  int compared = 0;
  for (const std::string camera : {"[0, 5, 60]", "[8, -24, 36]", "[25, 0, 30]", "[-30, 6, 40]"})
    for (const char* lids : {R"({"closedness": 0})", R"({"closedness": 0.5})"}) {
      const std::string base = R"({"camera": {"position_mm": )" + camera + R"(, "look_at_mm": [0, 0, 10],
          "focal_length_mm": 3, "pixel_pitch_um": 3, "resolution_px": [320, 240]},
        "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": [100, 50, 1000]}},
        "leds": [{"position_mm": [-14, -2, 38], "radius_mm": 0.5}],
        "eyelids": )" + lids;
      const auto without = make(base + "}");
      const auto with = make(base + R"(, "face": {"caruncle": false}})");
      const render::RayTracer a(without.eye, without.leds, without.face), b(with.eye, with.leds, with.face);
      EXPECT_EQ(eyeray::test_support::eye_label_mismatches(with.camera, a, b, with.eye.geometry().cornea_refractive_index,
                                                           compared),
                0)
          << camera << " " << lids;
    }
  EXPECT_GT(compared, 20000);
}

// The head's pose: turning and moving the whole scene (head, camera, LEDs, gaze target) by one
// rigid motion changes nothing in the image. The pupil contour, the glints, the visible pupil
// area, the lid margins and the canthi all land on the same pixels, and the Fick angles
// (relative to the head) are the same. The motion is written out here, independent of the
// scene's own head transform.
TEST(Face, RigidMotionOfTheWholeSceneLeavesTheImageUnchanged) {
  const Vec3 angles(10.0, 25.0, -8.0), shift(40.0, -15.0, 120.0);
  const eyeray::core::Mat3 R = eyeray::core::rotation_z(eyeray::core::deg_to_rad(angles.z())) *
                               eyeray::core::rotation_y(eyeray::core::deg_to_rad(angles.y())) *
                               eyeray::core::rotation_x(eyeray::core::deg_to_rad(angles.x()));
  auto json_vec = [](const Vec3& v) { return scene::Json::array({v.x(), v.y(), v.z()}).dump(); };  // full precision
  auto build = [&](const eyeray::core::Mat3& r, const Vec3& t, const Vec3& head_angles) {
    auto at = [&](const Vec3& p) { return json_vec(r * p + t); };
    return make(R"({"head": {"position_mm": )" + json_vec(t) + R"(, "rotation_deg": )" + json_vec(head_angles) + R"(},
      "camera": {"position_mm": )" + at({-23, -24, 36}) + R"(, "look_at_mm": )" + at({-31, 0, 10}) +
                R"(, "up": )" + json_vec(r * Vec3(0, 1, 0)) + R"(, "focal_length_mm": 4, "pixel_pitch_um": 3},
      "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": )" + at({50, 40, 1000}) + R"(}},
      "leds": [{"position_mm": )" + at({-45, 10, 36}) + R"(, "radius_mm": 0.5, "aim_target_mm": )" + at({-31, 0, 10}) + R"(},
               {"position_mm": )" + at({-15, 8, 36}) + R"(, "radius_mm": 0.5, "aim_target_mm": )" + at({-31, 0, 10}) + R"(}],
      "eyelids": {"closedness": 0.3}, "face": {}})");
  };
  const auto a = build(eyeray::core::Mat3::Identity(), Vec3::Zero(), Vec3::Zero());
  const auto b = build(R, shift, angles);
  EXPECT_NEAR((b.eye.eyeball_centre_world() - (R * a.eye.eyeball_centre_world() + shift)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(a.eye.horizontal_deg(), b.eye.horizontal_deg(), 1e-7);
  EXPECT_NEAR(a.eye.vertical_deg(), b.eye.vertical_deg(), 1e-7);
  const auto ta = scene::scene_ground_truth(a), tb = scene::scene_ground_truth(b);
  ASSERT_EQ(ta.pupil.points.size(), tb.pupil.points.size());
  int visible = 0;
  for (std::size_t i = 0; i < ta.pupil.points.size(); ++i) {
    const auto &p = ta.pupil.points[i], &q = tb.pupil.points[i];
    EXPECT_EQ(p.valid, q.valid) << i;
    if (p.p_img && q.p_img) {
      EXPECT_LT((*p.p_img - *q.p_img).norm(), 1e-6) << i;
    }
    visible += p.valid;
  }
  EXPECT_GT(visible, 10);
  EXPECT_LT(visible, static_cast<int>(ta.pupil.points.size()));  // the lids hide some
  for (std::size_t i = 0; i < ta.glints.size(); ++i) {
    EXPECT_EQ(ta.glints[i].visible, tb.glints[i].visible);
    EXPECT_LT((*ta.glints[i].p_img - *tb.glints[i].p_img).norm(), 1e-6);
  }
  EXPECT_NEAR(ta.pupil_area.visible_fraction, tb.pupil_area.visible_fraction, 1e-9);
  ASSERT_TRUE(ta.eyelids && tb.eyelids);
  EXPECT_GT(eyeray::test_support::expect_same_margins(*ta.eyelids, *tb.eyelids, 1e-5, 1e-6), 60);
}

// No window through the face: from cameras close to the eye, rays aimed at points around the
// eye (a 16 mm sphere about its centre, within 60 degrees of forward) meet a surface. Found by
// looking at a render: cutting the skin over the fissure by its projection onto the lids'
// outer shell opened windows beside the canthi (dozens of rays here). Known and left: beyond
// the canthi the two rounded margins meet in a V-groove under the skin, and a ray grazing the
// eye through the fissure's corner can run along that groove and out behind the face; at most
// 2 rays of the 3721 per view do so (docs/face.md).
TEST(Face, NoWindowThroughTheFaceAroundTheEye) {
  int worst = 0;
  for (const std::string camera : {"[8, -24, 36]", "[25, 0, 30]", "[-30, 6, 40]", "[0, 5, 60]", "[-20, -20, 30]"})
    for (const char* lids : {R"({"closedness": 0})", R"({"closedness": 0.6})"}) {
      const auto s = make(R"({"camera": {"position_mm": )" + camera + R"(, "look_at_mm": [0, 0, 10]},
          "eye": {"gaze": {"target_mm": [100, 50, 1000]}}, "eyelids": )" + lids + R"(, "face": {}})");
      const render::RayTracer tracer(s.eye, s.leds, s.face);
      int misses = 0, rays = 0;
      for (int i = -30; i <= 30; ++i)
        for (int j = -30; j <= 30; ++j) {
          const double phi = eyeray::core::deg_to_rad(2.0 * i), theta = eyeray::core::deg_to_rad(2.0 * j);
          const Vec3 target = s.eye.eyeball_centre_world() + 16.0 * eyeray::model::orbit_direction(phi, theta);
          const Vec3 o = s.camera.position_world();
          ++rays;
          if (!tracer.intersect(o, (target - o).normalized())) ++misses;
        }
      EXPECT_LE(misses, 2) << camera << " " << lids << " of " << rays;
      worst = std::max(worst, misses);
    }
  std::cout << "at most " << worst << " of 3721 rays per view pass through the face\n";
}
