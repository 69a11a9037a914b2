// The tear meniscus along the lid margins (issue 15, item 1; docs/eyelids.md#tear-meniscus,
// docs/ground-truth.md#spurious_reflectionsi): its parametric free surface against its own
// definition (an arc tangent to the eye at the height beyond the margin's edge, ending on the
// margin tube), its closed mesh, the truth's spurious reflections (sclera, meniscus) against
// brute-force searches, the renderer's labels and spurious glints against the truth, the
// thin dielectric's energy balance, and the scene keys.
#include <gtest/gtest.h>

#include <map>

#include "test_support.hpp"
#include "eyeray/model/sphere_paths.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/integrator.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
using namespace eyeray::model;
namespace render = eyeray::render;
namespace truth = eyeray::truth;
using eyeray::test_support::make_scene;
using eyeray::test_support::refusal_messages;

constexpr double pi = 3.14159265358979323846;

/// The near-eye camera and LEDs of examples/near-eye-face.json, and a third LED beside the
/// camera, below the eye: the upper meniscus, under its lid's rounded margin, shows its
/// reflection only to a camera and an LED both below (the lower one, both above).
const char* near_eye_scene(const std::string& eyelids, const std::string& extra = "") {
  static std::string json;
  json = R"({"camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [640, 480],
      "focal_length_mm": 2.8, "pixel_pitch_um": 3.0},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"target_mm": [40, 20, 1000]}},
    "leds": [{"position_mm": [-14, 10, 36], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [16, 8, 36], "radius_mm": 0.5, "viewing_angle_deg": 60},
             {"position_mm": [12, -22, 36], "radius_mm": 0.5, "viewing_angle_deg": 60}],
    "eyelids": )" + eyelids + extra + "}";
  return json.c_str();
}

/// Elevation (rad) of a world point about the eyeball centre, in the lids' orbit frame.
double elevation_of(const Eye& eye, const Vec3& p) {
  const Vec3 d = eye.rotation_world_from_head().transpose() * (p - eye.eyeball_centre_world()).normalized();
  return std::asin(d.y());
}

// The free surface's definition, checked from outside: E on the eye, (bulge + h) / rho_m beyond
// the margin's elevation, h = height (1 - s^2); the arc tangent to the eye at E; every point
// at the arc's radius from C; M on the margin tube; the normal perpendicular to both partial
// derivatives (and agreeing with a coarser independent difference); concave (the chord's
// midpoint nearer C than the arc). For both lids, three gazes and two openness settings.
TEST(TearMeniscus, FreeSurfaceFollowsItsDefinition) {
  int checked = 0, on_cornea = 0;
  double worst_tangent = 0.0, worst_normal = 0.0, worst_lid_angle = 0.0;
  for (const double vertical : {-20.0, 0.0, 15.0})
    for (const double openness : {1.0, 0.6}) {
      EyeParameters e;
      e.gaze.vertical_deg = vertical;
      const Eye eye = Eye::build(e);
      EyelidParameters p;
      p.upper_openness = p.lower_openness = openness;
      const Eyelids lids(p, eye);
      const auto& g = eye.geometry();
      for (const Lid lid : {Lid::upper, Lid::lower}) {
        ASSERT_TRUE(lids.has_meniscus(lid));
        const auto range = lids.meniscus_phi_range(lid);
        ASSERT_LT(range[0] < range[1] ? range[0] : range[1], range[0] < range[1] ? range[1] : range[0]);
        for (int i = 0; i <= 8; ++i) {
          const double phi = range[0] + (range[1] - range[0]) * i / 8.0;
          const auto prof = lids.meniscus_profile(lid, phi);
          const double s = 2.0 * (phi - lids.nasal_canthus_azimuth()) /
                               (lids.temporal_canthus_azimuth() - lids.nasal_canthus_azimuth()) - 1.0;
          EXPECT_NEAR(prof.height_mm, p.tear_meniscus_height_mm * (1.0 - s * s), 1e-12);
          // E on the eye: on the eyeball sphere outside the corneal ball, or on the cornea.
          const Vec3& E = prof.eye_contact;
          const double r_ball = (E - eye.eyeball_centre_world()).norm();
          const double r_cornea = (E - eye.cornea_centre_world()).norm();
          const bool cornea = r_cornea <= g.cornea_radius_mm + 1e-9 && r_ball > g.eyeball_radius_mm + 1e-9;
          on_cornea += cornea;
          if (cornea) EXPECT_NEAR(r_cornea, g.cornea_radius_mm, 1e-9);
          else EXPECT_NEAR(r_ball, g.eyeball_radius_mm, 1e-9);
          // E's elevation: (t/2 + h) / rho_m beyond the margin's, into the fissure.
          const double theta_m = lids.margin_elevation(lid, phi);
          const double rho_m = lids.eye_extent_mm(lids.direction_world(phi, theta_m)) + p.gap_mm;
          const double into = lid == Lid::upper ? -1.0 : 1.0;
          EXPECT_NEAR(elevation_of(eye, E), theta_m + into * (p.margin_bulge_mm + prof.height_mm) / rho_m, 1e-9);
          // The eye's outward normal at E, from its own sphere.
          const Vec3 n_eye = cornea ? Vec3((E - eye.cornea_centre_world()).normalized())
                                    : Vec3((E - eye.eyeball_centre_world()).normalized());
          const auto s0 = lids.meniscus_surface(lid, phi, 0.0);
          EXPECT_LT((s0.point - E).norm(), 1e-12);
          worst_tangent = std::max(worst_tangent, std::abs(s0.d_v.normalized().dot(n_eye)));
          EXPECT_LT(std::abs(s0.d_v.normalized().dot(n_eye)), 1e-6) << "tangent to the eye at E";
          // M on the margin tube, at the arc's end.
          const auto tube = lids.margin_tube(lid, phi, prof.psi_lid);
          EXPECT_LT((lids.meniscus_surface(lid, phi, 1.0).point - tube.point).norm(), 1e-9);
          EXPECT_LT((prof.lid_contact - tube.point).norm(), 1e-12);
          // Nearly tangent to the tube: the arc's direction at M within 20 degrees of the
          // tube's tangent (the flat fillet's contact, on the curved eye and tube).
          const auto s1 = lids.meniscus_surface(lid, phi, 1.0);
          const double lid_angle = std::asin(std::min(1.0, std::abs(s1.d_v.normalized().dot(tube.normal))));
          worst_lid_angle = std::max(worst_lid_angle, lid_angle);
          EXPECT_LT(lid_angle, 20.0 * pi / 180.0);
          // The chord's midpoint nearer the centre than the arc: concave towards the air.
          const Vec3 mid_chord = 0.5 * (E + prof.lid_contact);
          EXPECT_LT((mid_chord - prof.centre).norm(), prof.radius_mm - 1e-3);
          for (const double v : {0.0, 0.2, 0.5, 0.8, 1.0}) {
            const auto m = lids.meniscus_surface(lid, phi, v);
            EXPECT_NEAR((m.point - prof.centre).norm(), prof.radius_mm, 1e-12);
            EXPECT_LT(std::abs(m.normal.dot(m.d_phi.normalized())), 1e-9);
            EXPECT_LT(std::abs(m.normal.dot(m.d_v.normalized())), 1e-9);
            EXPECT_GT(m.normal.dot(prof.centre - m.point), 0.0) << "the normal points to the air side (C)";
            // An independent normal: coarser differences of the surface's points alone.
            const double dp = 1e-4, dv = 1e-4;
            const Vec3 a = (lids.meniscus_surface(lid, phi + dp, v).point - lids.meniscus_surface(lid, phi - dp, v).point);
            const Vec3 b = (lids.meniscus_surface(lid, phi, v + dv).point - lids.meniscus_surface(lid, phi, v - dv).point);
            Vec3 n = a.cross(b).normalized();
            if (n.dot(m.normal) < 0.0) n = -n;
            worst_normal = std::max(worst_normal, std::acos(std::min(1.0, n.dot(m.normal))));
            EXPECT_LT(std::acos(std::min(1.0, n.dot(m.normal))), 1e-5);
            // Outside the eye.
            EXPECT_GT((m.point - eye.eyeball_centre_world()).norm() - lids.eye_extent_mm((m.point - eye.eyeball_centre_world()).normalized()), -1e-9);
            ++checked;
          }
        }
      }
    }
  std::cout << checked << " surface points; worst |d_v . n_eye| at E " << worst_tangent << ", worst normal angle "
            << worst_normal << " rad; contact angle at the lid " << worst_lid_angle * 180.0 / pi << " deg at worst; "
            << on_cornea << " eye contacts on the cornea\n";
}

// The mesh: closed and consistently oriented (every directed edge once, its reverse once),
// positive volume, all triangles tear_meniscus, unit normals; its vertices clear of the eye
// (ray-cast radius), its free surface outside the lid's mesh; its cross-section largest at the middle and
// shrinking towards the canthi (the height 1 - s^2).
// The fillet's contact on the margin's half ellipse: for a round margin (b = a) against the
// circle's closed form (|C - O| = rho + a: rho = ((a + h)^2 + (g + a)^2 - a^2) / (2 (g + 2a)),
// the contact on the line of centres); for flatter margins, the circle of centre (b + h, rho)
// is tangent to the ellipse: the least distance from its centre to 200 000 points of the
// ellipse is its radius, reached at the returned psi.
TEST(TearMeniscus, FilletMeetsTheMarginTangentially) {
  for (const double h : {0.05, 0.215, 0.35, 0.6})
    for (const double g : {0.05, 0.3, 1.0}) {
      const double a = 0.9;
      const double rho = ((a + h) * (a + h) + (g + a) * (g + a) - a * a) / (2.0 * (g + 2.0 * a));
      const double psi = std::atan2((a + h) / (rho + a), (rho - g - a) / (rho + a));
      EXPECT_NEAR(eyeray::model::meniscus_fillet_psi(a, a, g, h), psi, 1e-12) << h << " " << g;
      for (const double b : {0.05, 0.2, 0.4, 0.9}) {
        const double psi_m = eyeray::model::meniscus_fillet_psi(a, b, g, h);
        auto point = [&](double q) { return Eigen::Vector2d(b * std::sin(q), g + a * (1.0 + std::cos(q))); };
        const Eigen::Vector2d n = Eigen::Vector2d(a * std::sin(psi_m), b * std::cos(psi_m)).normalized();
        const double r = (g + a * (1.0 + std::cos(psi_m))) / (1.0 - n.y());
        const Eigen::Vector2d centre(b + h, r);
        EXPECT_NEAR((centre - point(psi_m) - r * n).norm(), 0.0, 1e-9) << b << " " << h << " " << g;
        double least = 1e30, at = 0.0;
        for (int k = 0; k <= 200000; ++k) {
          const double q = pi * k / 200000;
          const double dist = (centre - point(q)).norm();
          if (dist < least) least = dist, at = q;
        }
        EXPECT_NEAR(least, r, 1e-9 + 1e-9 * r) << b << " " << h << " " << g;
        EXPECT_NEAR(at, psi_m, 2e-4) << b << " " << h << " " << g;
      }
    }
}

TEST(TearMeniscus, MeshIsClosedOrientedAndTapers) {
  const Eye eye = Eye::build({});
  const Eyelids lids({}, eye);
  for (const Lid lid : {Lid::upper, Lid::lower}) {
    const int columns = 40, arc = 12;
    const TriangleMesh m = lids.meniscus_mesh(lid, columns, arc);
    ASSERT_FALSE(m.triangles.empty());
    std::map<std::pair<int, int>, int> edges;
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
    for (const auto& [e, count] : edges) {
      EXPECT_EQ(count, 1);
      EXPECT_EQ(edges.count({e.second, e.first}), 1u) << "open or inconsistent edge";
    }
    double volume = 0.0;
    for (const auto& t : m.triangles) volume += m.positions[t[0]].dot(m.positions[t[1]].cross(m.positions[t[2]])) / 6.0;
    EXPECT_GT(volume, 0.0);
    for (std::size_t t = 0; t < m.triangles.size(); ++t) EXPECT_EQ(m.part(t), MeshPart::tear_meniscus);
    const TriangleMesh lid_mesh = lids.mesh(lid);
    int tested = 0;
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
      EXPECT_NEAR(m.normals[v].norm(), 1.0, 1e-12);
      const Vec3 rel = m.positions[v] - eye.eyeball_centre_world();
      EXPECT_GT(rel.norm() - lids.eye_extent_mm(rel.normalized()), -1e-9) << "vertex inside the eye";
      // The free surface (each ring's first arc + 1 vertices) outside the lid's mesh.
      const int profile = static_cast<int>(m.positions.size()) / columns;
      if (static_cast<int>(v) % profile <= arc && v % 3 == 0) {
        EXPECT_FALSE(point_inside_mesh(lid_mesh, m.positions[v])) << "free-surface vertex inside the lid";
        ++tested;
      }
    }
    EXPECT_GT(tested, 50);
    // Cross-section areas (each column's ring, shoelace in its plane).
    const int profile = static_cast<int>(m.positions.size()) / columns;
    std::vector<double> area;
    for (int i = 0; i < columns; ++i) {
      Vec3 sum = Vec3::Zero();
      for (int k = 0; k < profile; ++k)
        sum += m.positions[i * profile + k].cross(m.positions[i * profile + (k + 1) % profile]);
      area.push_back(0.5 * sum.norm());
    }
    // The cross-section shrinks from the middle towards both ends (but does not vanish: the
    // fluid bridges the lid's gap, 0.3 mm, to the tube), and the height tapers as 1 - s^2.
    const auto top = std::max_element(area.begin(), area.end());
    const double middle = *top;
    for (auto it = top; it + 1 != area.end(); ++it) EXPECT_LE(*(it + 1), *it + 1e-12);
    for (auto it = top; it != area.begin(); --it) EXPECT_LE(*(it - 1), *it + 1e-12);
    EXPECT_LT(area.front(), 0.9 * middle);
    EXPECT_LT(area.back(), 0.9 * middle);
    const auto range = lids.meniscus_phi_range(lid);
    const double h0 = lids.parameters().tear_meniscus_height_mm;
    EXPECT_LT(lids.meniscus_profile(lid, range[0]).height_mm, 0.25 * h0);
    EXPECT_LT(lids.meniscus_profile(lid, range[1]).height_mm, 0.25 * h0);
    std::cout << (lid == Lid::upper ? "upper" : "lower") << ": cross-section " << middle << " mm^2 at most, "
              << area.front() << " and " << area.back() << " at the ends (heights "
              << lids.meniscus_profile(lid, range[0]).height_mm << ", " << lids.meniscus_profile(lid, range[1]).height_mm << " mm)\n";
  }
  // Closed lids: a short hidden piece, same topology (a blink keeps the meshes).
  EyelidParameters closed;
  closed.upper_openness = closed.lower_openness = 0.0;
  const Eyelids shut(closed, eye);
  const auto open_mesh = lids.meniscus_mesh(Lid::lower, 40, 12), shut_mesh = shut.meniscus_mesh(Lid::lower, 40, 12);
  EXPECT_EQ(open_mesh.triangles, shut_mesh.triangles);
  const auto r = shut.meniscus_phi_range(Lid::lower);
  EXPECT_LT(std::abs(r[1] - r[0]), 0.03 * std::abs(lids.temporal_canthus_azimuth() - lids.nasal_canthus_azimuth()));
}

// The scleral reflection: the corneal glint's solver on the eyeball sphere. The law of
// reflection holds, and a brute-force search over the sphere (a global grid, then finer
// grids around its best point) for the point whose reflected camera ray points nearest the
// LED finds the same point.
TEST(SpuriousReflections, ScleralReflectionAgreesWithBruteForce) {
  // The eye turned far to the side so that the LED's reflection falls on the sclera.
  CameraParameters c;
  c.position_mm = {0.0, 0.0, 40.0};
  c.rotation_world_from_camera = look_at_rotation(c.position_mm, {0.0, 0.0, 0.0}, Vec3::UnitY());
  const Camera camera(c);
  EyeParameters e;
  e.gaze.horizontal_deg = 40.0;
  const Eye eye = Eye::build(e);
  LedParameters lp;
  lp.position_mm = {-25.0, 5.0, 30.0};
  lp.aim_direction = (-lp.position_mm).normalized();
  const Led led(lp);
  const auto r = truth::compute_scleral_reflection(camera, eye, led, 0);
  ASSERT_TRUE(r.path_found);
  EXPECT_TRUE(r.on_surface) << "outside the corneal sphere";
  EXPECT_TRUE(r.front_facing);
  EXPECT_TRUE(r.visible);
  EXPECT_EQ(r.surface, "sclera");
  const Vec3 o = eye.eyeball_centre_world();
  const double radius = eye.geometry().eyeball_radius_mm;
  EXPECT_NEAR((r.p_world - o).norm(), radius, 1e-9);
  EXPECT_LT(reflection_residual(camera.position_world(), r.p_world, led.position_world(), r.normal_world), 1e-9);
  auto miss = [&](double theta, double phi) {
    const Vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const Vec3 p = o + radius * n;
    // Only points facing both camera and LED (the reflection proper).
    if (n.dot(camera.position_world() - p) <= 0.0 || n.dot(led.position_world() - p) <= 0.0) return 10.0;
    const Vec3 d = (p - camera.position_world()).normalized();
    const Vec3 reflected = d - 2.0 * d.dot(n) * n;
    return std::acos(std::clamp(reflected.dot((led.position_world() - p).normalized()), -1.0, 1.0));
  };
  double best_theta = 0.0, best_phi = 0.0, best = 1e9;
  double span_theta = pi, span_phi = 2.0 * pi, centre_theta = 0.5 * pi, centre_phi = 0.0;
  for (int level = 0; level < 6; ++level) {
    const int n = level == 0 ? 400 : 60;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) {
        const double theta = centre_theta + span_theta * (static_cast<double>(i) / n - 0.5);
        const double phi = centre_phi + span_phi * (static_cast<double>(j) / n - 0.5);
        if (theta < 0.0 || theta > pi) continue;
        const double m = miss(theta, phi);
        if (m < best) {
          best = m;
          best_theta = theta;
          best_phi = phi;
        }
      }
    centre_theta = best_theta;
    centre_phi = best_phi;
    span_theta *= 8.0 / (level == 0 ? 400.0 : 60.0);
    span_phi *= 8.0 / (level == 0 ? 400.0 : 60.0);
  }
  const Vec3 brute = o + radius * Vec3(std::sin(best_theta) * std::cos(best_phi),
                                       std::sin(best_theta) * std::sin(best_phi), std::cos(best_theta));
  std::cout << "scleral reflection " << r.p_world.transpose() << ", brute force " << brute.transpose()
            << ": " << (brute - r.p_world).norm() << " mm apart (miss " << best << " rad)\n";
  EXPECT_LT((brute - r.p_world).norm(), 1e-4);
  // A frontal LED's scleral reflection lies under the cornea: not on the sclera.
  EyeParameters ahead;
  const Eye frontal = Eye::build(ahead);
  LedParameters front;
  front.position_mm = {3.0, 0.0, 40.0};
  front.aim_direction = (-front.position_mm).normalized();
  const auto under = truth::compute_scleral_reflection(camera, frontal, Led(front), 0);
  EXPECT_TRUE(under.path_found);
  EXPECT_FALSE(under.on_surface);
  EXPECT_FALSE(under.visible);
}

// The meniscus reflection (Newton on (phi, v)) against a brute-force search on its
// parameters (a 400 x 40 grid, then four finer 40 x 40 grids around the best) by the angle
// between the reflected camera ray and the direction to the LED; the law of reflection at
// the point, in the near-eye view.
TEST(SpuriousReflections, MeniscusReflectionAgreesWithBruteForce) {
  const auto s = make_scene(near_eye_scene("{}"));
  ASSERT_TRUE(s.eyelids);
  const Eyelids lids(*s.eyelids, s.eye);
  int found = 0;
  for (const Lid lid : {Lid::upper, Lid::lower})
    for (std::size_t i = 0; i < s.leds.size(); ++i) {
      const auto all = truth::compute_meniscus_reflections(s.camera, s.eye, lids, lid, s.leds[i], static_cast<int>(i));
      const Vec3 cam = s.camera.position_world(), l = s.leds[i].position_world();
      auto miss = [&](double phi, double v) {
        const auto m = lids.meniscus_surface(lid, phi, v);
        const Vec3 d = (m.point - cam).normalized();
        const Vec3 reflected = d - 2.0 * d.dot(m.normal) * m.normal;
        return std::acos(std::clamp(reflected.dot((l - m.point).normalized()), -1.0, 1.0));
      };
      const auto range = lids.meniscus_phi_range(lid);
      double c_phi = 0.5 * (range[0] + range[1]), c_v = 0.5, span_phi = range[1] - range[0], span_v = 1.0;
      double best = 1e9, b_phi = c_phi, b_v = c_v;
      for (int level = 0; level < 9; ++level) {
        const int n_phi = level == 0 ? 400 : 40, n_v = 40;
        for (int a = 0; a <= n_phi; ++a)
          for (int b = 0; b <= n_v; ++b) {
            const double phi = c_phi + span_phi * (static_cast<double>(a) / n_phi - 0.5);
            const double v = std::clamp(c_v + span_v * (static_cast<double>(b) / n_v - 0.5), 0.0, 1.0);
            const double m = miss(phi, v);
            if (m < best) {
              best = m;
              b_phi = phi;
              b_v = v;
            }
          }
        c_phi = b_phi;
        c_v = b_v;
        span_phi *= 6.0 / n_phi;
        span_v *= 6.0 / n_v;
      }
      const bool brute_on_strip = best < 1e-8 && b_v > 1e-3 && b_v < 1.0 - 1e-3;
      std::cout << (lid == Lid::upper ? "upper" : "lower") << " led " << i << ": " << all.size() << " found by Newton";
      for (const auto& r : all) std::cout << " (phi " << r.phi_rad << ", v " << r.arc_v << ")";
      std::cout << "; brute force phi " << b_phi << " v " << b_v << " miss " << best << " rad\n";
      for (const auto& r : all) {
        EXPECT_TRUE(r.path_found && r.on_surface);
        EXPECT_LT(reflection_residual(cam, r.p_world, l, r.normal_world), 1e-9);
      }
      if (!brute_on_strip) continue;
      ++found;
      const Vec3 brute = lids.meniscus_surface(lid, b_phi, b_v).point;
      // The brute force's global best is one of Newton's solutions.
      ASSERT_FALSE(all.empty());
      const truth::SpuriousReflection* nearest = &all.front();
      for (const auto& r : all)
        if ((r.p_world - brute).norm() < (nearest->p_world - brute).norm()) nearest = &r;
      const auto& r = *nearest;
      std::cout << "  " << (brute - r.p_world).norm() << " mm apart, reflection residual "
                << reflection_residual(cam, r.p_world, l, r.normal_world) << "\n";
      EXPECT_LT((brute - r.p_world).norm(), 1e-6) << (brute - r.p_world).norm() << " mm";
      EXPECT_LT(reflection_residual(cam, r.p_world, l, r.normal_world), 1e-9);
    }
  EXPECT_GE(found, 2) << "the view should show meniscus reflections";
}

// The truth file: spurious_reflections per LED (sclera, upper, lower meniscus), and the
// meniscus does not disturb the margin points (each within 0.01 px of the truth without it).
TEST(SpuriousReflections, GroundTruthListsThemAndKeepsTheMarginPoints) {
  const auto with = make_scene(near_eye_scene("{}"));
  const auto without = make_scene(near_eye_scene(R"({"tear_meniscus": {"enabled": false}})"));
  const Eyelids lids_with(*with.eyelids, with.eye), lids_without(*without.eyelids, without.eye);
  const auto t = truth::compute_ground_truth(with.camera, with.eye, with.leds, {}, with.face, &lids_with);
  const auto u = truth::compute_ground_truth(without.camera, without.eye, without.leds, {}, without.face, &lids_without);
  ASSERT_GT(t.spurious_reflections.size(), with.leds.size());
  ASSERT_EQ(u.spurious_reflections.size(), without.leds.size());
  for (std::size_t i = 0; i < with.leds.size(); ++i) EXPECT_EQ(t.spurious_reflections[0].surface, "sclera");
  EXPECT_EQ(with.face.meshes.size(), without.face.meshes.size() + 2);
  int visible = 0;
  for (const auto& r : t.spurious_reflections) visible += r.visible;
  std::cout << visible << " visible spurious reflections\n";
  EXPECT_GT(visible, 0);
  ASSERT_TRUE(t.eyelids && u.eyelids);
  // The menisci are transparent to the lid's edge: every margin point the same with and
  // without them, those seen through one flagged.
  int compared = 0, through = 0;
  for (int k = 0; k < 2; ++k) {
    const auto& a = k == 0 ? t.eyelids->upper_margin : t.eyelids->lower_margin;
    const auto& b = k == 0 ? u.eyelids->upper_margin : u.eyelids->lower_margin;
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].valid, b[i].valid) << i;
      EXPECT_FALSE(b[i].through_tear_meniscus);
      through += a[i].through_tear_meniscus;
      if (!a[i].valid) continue;
      EXPECT_LT((a[i].p_img - b[i].p_img).norm(), 1e-9);
      ++compared;
    }
  }
  std::cout << compared << " margin points the same with and without the meniscus, " << through
            << " seen through it\n";
  EXPECT_GT(compared, 20);
  EXPECT_GT(through, 0);
}

// Rendered labels against the truth, in a frontal view (fx 1500 px, the meniscus ~9 px
// wide) with the upper lid's meniscus across the pupil: the truth's pupil points hidden by the
// meniscus alone (hidden with it, visible without it) lie on pixels labelled tear_meniscus,
// not pupil; the menisci's free-surface points (v = 0.5) that the rest of the face leaves
// visible lie on pixels with meniscus coverage; pixels 3 px from every strip point have none.
TEST(TearMeniscusRender, LabelsAgreeWithTheTruth) {
  const std::string view = R"({"camera": {"position_mm": [0, 0, 45], "look_at_mm": [0, 0, 0], "resolution_px": [640, 480], "fx_px": 1500},
      "eye": {"pupil_radius_mm": 2.5}, "eyelids": )";
  const auto s = make_scene(view + R"({"upper_height_mm": 2.6}})");
  const auto bare = make_scene(view + R"({"upper_height_mm": 2.6, "tear_meniscus": {"enabled": false}}})");
  truth::Options options;
  options.pupil_contour_points = 2048;
  options.pupil_area_rings = 0;
  const auto t = truth::compute_ground_truth(s.camera, s.eye, {}, options, s.face);
  const auto u = truth::compute_ground_truth(bare.camera, bare.eye, {}, options, bare.face);
  const render::RayTracer tracer(s.eye, {}, s.face);
  const auto region = eyeray::test_support::contour_region(t.pupil, 6);
  const auto cov = render::render_coverage(s.camera, tracer, s.eye.geometry().cornea_refractive_index, region, 8);
  auto inside = [&](int x, int y) {
    return x >= region.x0 && y >= region.y0 && x < region.x0 + region.width && y < region.y0 + region.height;
  };
  int by_meniscus = 0;
  for (std::size_t i = 0; i < t.pupil.points.size(); ++i) {
    const auto& p = t.pupil.points[i];
    if (!p.p_img || p.unoccluded_by_face || !u.pupil.points[i].unoccluded_by_face) continue;
    const int x = static_cast<int>(std::lround(p.p_img->x())), y = static_cast<int>(std::lround(p.p_img->y()));
    if (!inside(x, y)) continue;
    // Pixels along the meniscus's outline (mixed coverage around) are left out.
    bool mixed = false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!inside(x + dx, y + dy)) continue;
        const float c = cov.at(render::Label::tear_meniscus, x + dx, y + dy);
        mixed |= c > 1e-6f && c < 1.0f - 1e-6f;
      }
    if (mixed) continue;
    ++by_meniscus;
    EXPECT_EQ(cov.at(render::Label::pupil, x, y), 0.0f) << "hidden by the meniscus at " << p.p_img->transpose();
    EXPECT_EQ(cov.at(render::Label::tear_meniscus, x, y), 1.0f) << "at " << p.p_img->transpose();
  }
  int hidden_with = 0, hidden_without = 0;
  for (std::size_t i = 0; i < t.pupil.points.size(); ++i) {
    hidden_with += !t.pupil.points[i].unoccluded_by_face;
    hidden_without += !u.pupil.points[i].unoccluded_by_face;
  }
  std::cout << by_meniscus << " pupil points hidden by the meniscus alone (" << hidden_with << " hidden with it, "
            << hidden_without << " without)\n";
  EXPECT_GT(by_meniscus, 20);
  // The strips where the truth sees them.
  const Eyelids lids_model(*s.eyelids, s.eye);
  eyeray::model::Face rest;
  for (const auto& mesh : s.face.meshes)
    if (mesh.parts.empty() || mesh.parts.front() != MeshPart::tear_meniscus) rest.meshes.push_back(mesh);
  rest.hairs = s.face.hairs;
  std::vector<Vec2> strip;
  int seen = 0;
  for (const Lid lid : {Lid::upper, Lid::lower}) {
    const auto range = lids_model.meniscus_phi_range(lid);
    for (int i = 0; i <= 600; ++i) {
      const double phi = range[0] + (range[1] - range[0]) * i / 600.0;
      for (int k = 0; k <= 16; ++k) {
        const auto m = lids_model.meniscus_surface(lid, phi, k / 16.0);
        if (const auto q = s.camera.project_world_point(m.point)) strip.push_back(*q);
      }
      const auto m = lids_model.meniscus_surface(lid, phi, 0.5);
      const auto q = s.camera.project_world_point(m.point);
      if (!q || m.normal.dot(s.camera.position_world() - m.point) <= 0.0) continue;
      if (truth::segment_hits_face(m.point, s.camera.position_world(), rest)) continue;
      const int x = static_cast<int>(std::lround(q->x())), y = static_cast<int>(std::lround(q->y()));
      if (!inside(x, y)) continue;
      ++seen;
      EXPECT_GT(cov.at(render::Label::tear_meniscus, x, y), 0.0f) << "strip point at " << q->transpose();
    }
  }
  EXPECT_GT(seen, 20);
  // Pixels within 3 px of a strip point: a mask over the region.
  std::vector<char> near(static_cast<std::size_t>(region.width) * region.height, 0);
  for (const auto& q : strip)
    for (int y = static_cast<int>(std::floor(q.y() - 3.0)); y <= static_cast<int>(std::ceil(q.y() + 3.0)); ++y)
      for (int x = static_cast<int>(std::floor(q.x() - 3.0)); x <= static_cast<int>(std::ceil(q.x() + 3.0)); ++x)
        if (inside(x, y) && (q - Vec2(x, y)).norm() < 3.0)
          near[static_cast<std::size_t>(y - region.y0) * region.width + (x - region.x0)] = 1;
  int far_pixels = 0;
  for (int y = region.y0; y < region.y0 + region.height; ++y)
    for (int x = region.x0; x < region.x0 + region.width; ++x) {
      if (near[static_cast<std::size_t>(y - region.y0) * region.width + (x - region.x0)]) continue;
      ++far_pixels;
      EXPECT_EQ(cov.at(render::Label::tear_meniscus, x, y), 0.0f) << x << "," << y;
    }
  std::cout << seen << " visible strip points checked, " << far_pixels << " pixels away from the strips\n";
  EXPECT_GT(far_pixels, 1000);
}

// A rendered spurious glint: around a visible truth meniscus reflection, the brightest blob
// (pixels above half the window's peak, with the window's median subtracted) has its
// centroid within 1.5 px of the truth's p_img_px (the LED's image on the strip is a short
// streak along it, symmetric about the centre's reflection to first order).
TEST(TearMeniscusRender, SpuriousGlintLiesWhereTheTruthSaysIt) {
  const auto s = make_scene(near_eye_scene("{}", R"(, "render": {"samples_per_pixel": 64, "shading_samples_per_pixel": 1, "max_bounces": 0})"));
  const Eyelids lids(*s.eyelids, s.eye);
  const auto t = truth::compute_ground_truth(s.camera, s.eye, s.leds, {}, s.face, &lids);
  const render::RayTracer tracer(eyeray::scene::scene_eyes(s), s.leds, s.face);
  const render::Integrator integrator(s.camera, eyeray::scene::scene_eyes(s), s.leds, tracer, s.materials, s.render);
  int checked = 0;
  for (const auto& r : t.spurious_reflections) {
    if (!r.visible || r.surface == "sclera" || !r.in_image) continue;
    // Away from every corneal glint.
    bool near_glint = false;
    for (const auto& g : t.glints)
      if (g.p_img && (*g.p_img - *r.p_img).norm() < 15.0) near_glint = true;
    if (near_glint) continue;
    const int half = 6;
    const int x0 = static_cast<int>(std::lround(r.p_img->x())) - half, y0 = static_cast<int>(std::lround(r.p_img->y())) - half;
    std::vector<double> values;
    for (int y = y0; y <= y0 + 2 * half; ++y)
      for (int x = x0; x <= x0 + 2 * half; ++x) values.push_back(integrator.pixel(x, y));
    std::vector<double> sorted = values;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double peak = *std::max_element(values.begin(), values.end());
    ASSERT_GT(peak, 3.0 * median) << r.surface << ": no bright blob";
    double sw = 0.0, sx = 0.0, sy = 0.0;
    for (int k = 0; k < static_cast<int>(values.size()); ++k) {
      const double w = values[k] - median;
      if (w < 0.5 * (peak - median)) continue;
      sw += w;
      sx += w * (x0 + k % (2 * half + 1));
      sy += w * (y0 + k / (2 * half + 1));
    }
    const Vec2 centroid(sx / sw, sy / sw);
    const double error = (centroid - *r.p_img).norm();
    std::cout << r.surface << " led " << r.led_index << ": truth " << r.p_img->transpose() << ", blob centroid "
              << centroid.transpose() << ", " << error << " px apart (peak / median " << peak / median << ")\n";
    EXPECT_LT(error, 1.5);
    ++checked;
  }
  EXPECT_GE(checked, 1);
}

// The thin dielectric's energy balance: a closed box marked tear_meniscus floating in a
// uniform environment, away from the eye, returns the environment's radiance exactly
// (F reflected + (1 - F) transmitted, passed through on leaving), at normal and oblique
// incidence; its faces are no shadow (occluded() passes through them), but intersect() meets them.
TEST(TearMeniscusRender, ThinDielectricFurnace) {
  // Flat faces (each face its own four vertices and normal), so that every reflection leaves
  // the box's side and meets neither the box nor the eye again.
  TriangleMesh box;
  const Vec3 centre(0.0, 30.0, 20.0);
  std::vector<Vec3> corners;
  for (int i = 0; i < 8; ++i) corners.push_back(centre + Vec3(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1));
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    const int base = static_cast<int>(box.positions.size());
    const Vec3 n = (corners[f[1]] - corners[f[0]]).cross(corners[f[2]] - corners[f[0]]).normalized();
    for (int k = 0; k < 4; ++k) {
      box.positions.push_back(corners[f[k]]);
      box.normals.push_back(n);
    }
    box.triangles.push_back({base, base + 1, base + 2});
    box.triangles.push_back({base, base + 2, base + 3});
  }
  box.parts.assign(box.triangles.size(), MeshPart::tear_meniscus);
  double volume = 0.0;
  for (const auto& t : box.triangles) volume += (box.positions[t[0]] - centre).dot((box.positions[t[1]] - centre).cross(box.positions[t[2]] - centre));
  ASSERT_GT(volume, 0.0) << "outward faces";
  Face face;
  face.meshes.push_back(box);
  const Eye eye = Eye::build({});
  const render::RayTracer tracer(eye, {}, face);
  EXPECT_TRUE(tracer.has_specular_face());
  render::RenderSettings settings;
  settings.environment.zenith_radiance = settings.environment.nadir_radiance = 0.37;
  const Camera camera = eyeray::test_support::flat_camera();
  const render::Integrator integrator(camera, eye, {}, tracer, {}, settings);
  for (const Vec3& dir : {Vec3(0, 0, 1), Vec3(0.6, 0.1, 1).normalized(), Vec3(-0.2, 0.9, 1).normalized()}) {
    const Vec3 origin = centre - 10.0 * dir;
    const auto hit = tracer.intersect(origin, dir);
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->surface, render::Surface::tear_meniscus);
    EXPECT_FALSE(tracer.occluded(origin, dir, 1e-7, 20.0));
    eyeray::core::Pcg32 rng(1, 2, 3, 4);
    EXPECT_NEAR(integrator.radiance(origin, dir, rng), 0.37, 1e-12) << dir.transpose();
  }
}

// The keys: eyelids.tear_meniscus {enabled, height_mm}; bad values refused with path, value
// and rule; the height reaches the model.
TEST(TearMeniscusScene, KeysAreReadAndBadValuesRefused) {
  const auto s = make_scene(near_eye_scene(R"({"tear_meniscus": {"height_mm": 0.3}})"));
  ASSERT_TRUE(s.eyelids);
  EXPECT_EQ(s.eyelids->tear_meniscus_height_mm, 0.3);
  EXPECT_TRUE(s.eyelids->tear_meniscus);
  int menisci = 0;
  for (const auto& m : s.face.meshes) menisci += !m.parts.empty() && m.parts.front() == MeshPart::tear_meniscus;
  EXPECT_EQ(menisci, 2);
  auto refused = [](const std::string& lids, const std::string& expected) {
    const auto messages = refusal_messages(near_eye_scene(lids));
    std::string all;
    for (const auto& m : messages) all += m + "\n";
    EXPECT_NE(all.find(expected), std::string::npos) << all;
  };
  refused(R"({"tear_meniscus": {"height_mm": 0.01}})", "eyelids.tear_meniscus.height_mm = 0.01");
  refused(R"({"tear_meniscus": {"height_mm": 0.8}})", "[0.05, 0.6]");
  refused(R"({"tear_meniscus": {"enabled": "yes"}})", "eyelids.tear_meniscus.enabled");
  refused(R"({"tear_meniscus": {"height": 0.2}})", "eyelids.tear_meniscus.height");
  refused(R"({"tear_meniscus": 3})", "eyelids.tear_meniscus");
}

}  // namespace
