// Eyelashes: the exact hair tests of model/face_geometry against brute-force sampling of the
// swept spheres; Embree's round linear curves against those tests; the randomisation is the
// same for the same seed and different for another; lashes stay outside the eye and root in
// the lid margin; the truth's lash occlusion agrees with Embree's first hit along the exact
// rays; bad lash parameters are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "eyeray/core/errors.hpp"
#include "test_support.hpp"
#include "eyeray/core/rng.hpp"
#include "eyeray/model/eyelashes.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec3;
namespace model = eyeray::model;
namespace render = eyeray::render;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;

std::string scene_json(const std::string& camera, const std::string& extra = "",
                       const std::string& lids = R"("closedness": 0.1)") {
  return R"({"camera": {"position_mm": )" + camera + R"(, "look_at_mm": [0, 0, 10],
      "focal_length_mm": 4, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 3, "gaze": {"target_mm": [0, 0, 1000]}},
    "leds": [{"position_mm": [-12, -20, 40], "radius_mm": 0.5}],
    "eyelids": {)" + lids + extra + "}}";
}

scene::Scene make(const std::string& json) { return eyeray::test_support::make_scene(json); }

model::Hair random_hair(eyeray::core::Pcg32& rng) {
  model::Hair h;
  Vec3 p(rng.next_double(), rng.next_double(), rng.next_double());
  double r = 0.05 + 0.1 * rng.next_double();
  for (int i = 0; i < 4; ++i) {
    h.points.push_back(p);
    h.radii_mm.push_back(r);
    p += Vec3(rng.next_double() - 0.5, rng.next_double() - 0.5, rng.next_double() - 0.5);
    r *= 0.6 + 0.5 * rng.next_double();
  }
  return h;
}

// Brute force: the distance to the union of spheres sampled densely along each segment.
double brute_distance(const model::Hair& h, const Vec3& p) {
  double best = 1e30;
  for (std::size_t i = 0; i + 1 < h.points.size(); ++i)
    for (int k = 0; k <= 4000; ++k) {
      const double u = k / 4000.0;
      const Vec3 c = h.points[i] + u * (h.points[i + 1] - h.points[i]);
      best = std::min(best, (p - c).norm() - (h.radii_mm[i] + u * (h.radii_mm[i + 1] - h.radii_mm[i])));
    }
  return best;
}

TEST(Eyelashes, HairDistanceAgreesWithBruteForce) {
  eyeray::core::Pcg32 rng(1, 2, 3, 4);
  for (int trial = 0; trial < 40; ++trial) {
    const model::Hair h = random_hair(rng);
    const Vec3 p(2 * rng.next_double() - 0.5, 2 * rng.next_double() - 0.5, 2 * rng.next_double() - 0.5);
    // Sampling at 1/4000 of a segment (< 0.5 mm) overestimates by at most ~1e-7 mm.
    EXPECT_NEAR(model::hair_signed_distance(h, p), brute_distance(h, p), 2e-6) << trial;
  }
}

TEST(Eyelashes, SegmentTestAgreesWithBruteForce) {
  eyeray::core::Pcg32 rng(5, 6, 7, 8);
  int hits = 0, misses = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const model::Hair h = random_hair(rng);
    // Segments passing near the hair: between jittered points about two of its vertices.
    auto near = [&](int k) {
      return Vec3(h.points[k] + 0.4 * Vec3(rng.next_double() - 0.5, rng.next_double() - 0.5, rng.next_double() - 0.5));
    };
    const int k = static_cast<int>(rng.next_uint() % 4);
    const Vec3 a = near(k), b = near((k + 1 + static_cast<int>(rng.next_uint() % 3)) % 4);
    // Brute force: the smallest hair distance of points densely along the segment.
    double gap = 1e30;
    for (int k = 0; k <= 2000; ++k) gap = std::min(gap, model::hair_signed_distance(h, a + (k / 2000.0) * (b - a)));
    const double step = (b - a).norm() / 2000.0;
    const double exact = model::segment_hair_gap(a, b, h);
    // Sampling overestimates the gap by at most half a step (the distance is 1-Lipschitz).
    EXPECT_LE(exact, gap + 1e-9) << trial;
    EXPECT_GE(exact, gap - 0.5 * step - 1e-9) << trial;
    if (std::abs(gap) < step) continue;  // too close to decide by sampling
    EXPECT_EQ(model::segment_hits_hair(a, b, h), gap < 0.0) << trial;
    (gap < 0.0 ? hits : misses)++;
  }
  EXPECT_GT(hits, 30);
  EXPECT_GT(misses, 30);
}

TEST(Eyelashes, SameSeedSameLashesOtherSeedOtherLashes) {
  const std::string json = scene_json("[0, 5, 70]", R"(, "eyelashes": {})");
  auto with_seed = [&](int seed) {
    auto d = scene::parse_scene(scene::Json::parse(json));
    d.render.seed = static_cast<std::uint64_t>(seed);
    return scene::build_scene(d).face.hairs;
  };
  const auto a = with_seed(7), b = with_seed(7), c = with_seed(8);
  ASSERT_EQ(a.size(), 185u);  // 110 upper + 75 lower by default
  ASSERT_EQ(c.size(), a.size());
  int differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].points.size(), b[i].points.size());
    for (std::size_t k = 0; k < a[i].points.size(); ++k) {
      EXPECT_EQ(a[i].points[k], b[i].points[k]);
      EXPECT_EQ(a[i].radii_mm[k], b[i].radii_mm[k]);
    }
    differing += (a[i].points.back() - c[i].points.back()).norm() > 1e-3;
  }
  EXPECT_EQ(differing, static_cast<int>(a.size()));  // every lash is drawn anew
}

TEST(Eyelashes, LashesRootInTheMarginAndStayOutsideTheEye) {
  const auto s = make(scene_json("[0, 5, 70]"));
  const model::Eyelids lids(*s.eyelids, s.eye);
  const auto lashes = model::make_eyelashes(*s.eyelashes, lids, 0);
  ASSERT_FALSE(lashes.empty());
  const auto& mesh_upper = s.face.meshes[0];
  const auto& mesh_lower = s.face.meshes[1];
  for (const auto& lash : lashes) {
    const auto& mesh = lash.lid == model::Lid::upper ? mesh_upper : mesh_lower;
    // The root inside the lid (buried), the tip outside it; no point inside the eye's extent.
    EXPECT_TRUE(model::point_inside_mesh(mesh, lash.hair.points.front()));
    EXPECT_FALSE(model::point_inside_mesh(mesh, lash.hair.points.back()));
    for (const auto& p : lash.hair.points) {
      const Vec3 d = (p - s.eye.eyeball_centre_world()).normalized();
      EXPECT_GT((p - s.eye.eyeball_centre_world()).norm(), lids.eye_extent_mm(d)) << p.transpose();
    }
    // Length (the polyline's) within the spreads' bounds, radii tapering.
    double length = 0.0;
    for (std::size_t i = 0; i + 1 < lash.hair.points.size(); ++i)
      length += (lash.hair.points[i + 1] - lash.hair.points[i]).norm();
    const double mean = lash.lid == model::Lid::upper ? s.eyelashes->upper.length_mm : s.eyelashes->lower.length_mm;
    EXPECT_GT(length, 0.4 * 0.55 * mean);
    EXPECT_LT(length, 1.6 * mean);
    EXPECT_LT(lash.hair.radii_mm.back(), lash.hair.radii_mm.front());
  }
}

// Embree's round linear curves against the independent segment test: the segment to just
// before the reported hit is clear of every hair, the segment to just beyond it is not.
TEST(Eyelashes, CurveHitsAgreeWithTheIndependentTest) {
  const auto s = make(scene_json("[0, 5, 70]"));
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const model::Face hairs_only{{}, s.face.hairs};
  int hits = 0;
  const auto& in = s.camera.intrinsics();
  for (int j = 0; j < in.height_px; j += 3)
    for (int i = 0; i < in.width_px; i += 3) {
      const auto m = s.camera.pixel_to_normalized({i + 0.5, j + 0.5});
      const Vec3 d = s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
      const Vec3 o = s.camera.position_world();
      const auto hit = tracer.intersect(o, d);
      if (!hit || hit->surface != render::Surface::hair) continue;
      ++hits;
      // Single-precision curves: 1e-3 mm either side.
      EXPECT_FALSE(truth::segment_hits_face(o, o + (hit->t - 1e-3) * d, hairs_only)) << i << " " << j;
      EXPECT_TRUE(truth::segment_hits_face(o, o + (hit->t + 1e-3) * d, hairs_only)) << i << " " << j;
      // The normal is the swept sphere's: the hit lies on the surface, the normal radial.
      double nearest = 1e30;
      for (const auto& h : s.face.hairs) nearest = std::min(nearest, std::abs(model::hair_signed_distance(h, hit->point)));
      EXPECT_LT(nearest, 1e-3);
      EXPECT_LT(hit->normal.dot(d), 0.0);
    }
  std::cout << hits << " lash hits checked\n";
  EXPECT_GT(hits, 200);
}

// The truth's occlusion by lashes against Embree along the exact rays: a camera above the
// eye looks through the upper lashes at the pupil. Each pupil contour point's pixel ray meets
// a lash first exactly when the truth says a lash hides it (rays within 1e-3 mm of a lash's
// surface are too close for single-precision curves and skipped).
TEST(Eyelashes, TruthOcclusionAgreesWithEmbreeAlongTheExactRays) {
  const auto s = make(scene_json("[0, 22, 45]", "", R"("upper_openness": 1, "lower_openness": 1)"));
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {720, 0, 0}, s.face);
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  const model::Face meshes_only{s.face.meshes, {}};
  int by_lash = 0, clear = 0;
  for (const auto& p : t.pupil.points) {
    if (!p.p_img || !p.path_found || !p.front_facing || !p.inside_limbus) continue;
    const Vec3 o = s.camera.position_world();
    if (truth::segment_hits_face(p.surface_world, o, meshes_only)) continue;  // a lid hides it
    double gap = 1e30;
    for (const auto& h : s.face.hairs) gap = std::min(gap, model::segment_hair_gap(p.surface_world, o, h));
    if (std::abs(gap) < 1e-3) continue;
    const Vec3 d = (p.surface_world - o).normalized();
    const auto hit = tracer.intersect(o, d);
    ASSERT_TRUE(hit.has_value());
    const bool lash_first = hit->surface == render::Surface::hair;
    EXPECT_EQ(lash_first, !p.unoccluded_by_face) << p.angle_deg;
    (lash_first ? by_lash : clear)++;
  }
  std::cout << by_lash << " pupil points behind a lash, " << clear << " clear\n";
  EXPECT_GT(by_lash, 20);
  EXPECT_GT(clear, 20);
}

TEST(Eyelashes, BadLashParametersAreRefused) {
  auto messages = [](const std::string& json) { return eyeray::test_support::refusal_messages(json, false); };
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"upper": {"count": -1}}}})"),
            std::vector<std::string>{"eyelids.eyelashes.upper.count = -1: must be an integer in [0, 400]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"lower": {"length_mm": 30}}}})"),
            std::vector<std::string>{"eyelids.eyelashes.lower.length_mm = 30: must be in [0.5, 20.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"curl": 3}}})"),
            std::vector<std::string>{"eyelids.eyelashes.curl: unknown key (allowed here: angle_spread_deg, curl_onset, curl_spread, fan_deg, "
                                     "length_spread, lower, mascara, middle_density, segments, thickness_spread, "
                                     "tip_fraction, upper)"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"upper": {"rows": 0}}}})"),
            std::vector<std::string>{"eyelids.eyelashes.upper.rows = 0: must be an integer in [1, 4]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"lower": {"clumping": 1.5}}}})"),
            std::vector<std::string>{"eyelids.eyelashes.lower.clumping = 1.5: must be in [0.0, 1.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"upper": {"clump_size": 0.5}}}})"),
            std::vector<std::string>{"eyelids.eyelashes.upper.clump_size = 0.5: must be in [1.0, 12.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"curl_onset": 0.5}}})"),
            std::vector<std::string>{"eyelids.eyelashes.curl_onset = 0.5: must be in [1.0, 4.0]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"middle_density": 1}}})"),
            std::vector<std::string>{"eyelids.eyelashes.middle_density = 1: must be in [0.0, 0.9]"});
  EXPECT_EQ(messages(R"({"eyelids": {"eyelashes": {"mascara": 1}}})"),
            std::vector<std::string>{"eyelids.eyelashes.mascara = 1: must be true or false"});
  // No lashes at all: both counts 0.
  const auto s = make(scene_json("[0, 5, 70]", R"(, "eyelashes": {"upper": {"count": 0}, "lower": {"count": 0}})"));
  EXPECT_TRUE(s.face.hairs.empty());
}

// Found in review: lashes turned back into the eye, or shorter than their taper, were
// accepted (the truth ignores lashes inside the cornea; Embree drops such cones).
TEST(Eyelashes, LashesIntoTheEyeOrStubbyLashesAreRefused) {
  auto message = [](const std::string& lashes) {
    try {
      make(scene_json("[0, 5, 70]", R"(, "eyelashes": )" + lashes));
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages().front();
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"upper": {"root_angle_deg": 80, "curl_deg": -90}})").find("a lash reaches into the eye"),
            std::string::npos);
  EXPECT_NE(message(R"({"upper": {"length_mm": 0.5, "root_radius_mm": 0.2}, "tip_fraction": 0.05, "length_spread": 0.5})")
                .find("a lash is shorter than its taper"),
            std::string::npos);
  EXPECT_EQ(message("{}"), "");
}

TEST(Eyelashes, CameraInsideALashIsRefused) {
  const auto probe = make(scene_json("[0, 5, 70]"));
  const Vec3 inside = probe.face.hairs[50].points[3];
  const std::string camera = scene::Json::array({inside.x(), inside.y(), inside.z()}).dump();
  try {
    make(scene_json(camera));
    FAIL() << "a camera inside a lash was accepted";
  } catch (const eyeray::core::ValidationError& e) {
    bool named = false;
    for (const auto& m : e.messages()) named |= m.find("inside an eyelash") != std::string::npos;
    EXPECT_TRUE(named);
  }
}

}  // namespace
