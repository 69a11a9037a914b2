// The et_simul export against et_simul's own formulas, applied to the numbers the script
// writes (parsed back from its text): e.trans maps the exported eye-frame points onto
// eyeray's eye in the world (metres), et_simul's optical axis (-z) onto eyeray's; et_simul's
// projection (p = c.trans \ P, x = f p1 / -p3, y = f p2 / -p3) of any world point, taken back
// to pixels, is eyeray's projection; the expected glints and pupil centre written for the
// comparison are eyeray's truth; and cameras et_simul cannot hold are refused.
#include <gtest/gtest.h>

#include <regex>

#include "eyeray/core/errors.hpp"
#include "eyeray/exchange/etsimul.hpp"
#include "eyeray/truth/ground_truth.hpp"
#include "test_support.hpp"

namespace {

using eyeray::core::Vec2;
using eyeray::core::Vec3;
namespace etsimul = eyeray::exchange::etsimul;
using eyeray::test_support::make_scene;

/// The numbers of `name = [...]` in the script, row by row.
std::vector<double> numbers_of(const std::string& script, const std::string& name) {
  // `name = [...]` or a cell array on one line, `name = {[...], [...]}`.
  const std::regex line("\\n" + std::regex_replace(name, std::regex("\\."), "\\.") + " = (\\{[^\\n]*\\}|\\[[^\\]]*\\])");
  std::smatch m;
  if (!std::regex_search(script, m, line)) return {};
  std::vector<double> out;
  const std::string body = m[1];
  const std::regex number("[-+0-9.eE]+");
  for (auto it = std::sregex_iterator(body.begin(), body.end(), number); it != std::sregex_iterator(); ++it)
    out.push_back(std::stod(it->str()));
  return out;
}

Eigen::Matrix4d matrix_of(const std::string& script, const std::string& name) {
  const auto v = numbers_of(script, name);
  EXPECT_EQ(v.size(), 16u) << name;
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (int i = 0; i < 16 && i < static_cast<int>(v.size()); ++i) m(i / 4, i % 4) = v[i];
  return m;
}

Eigen::Vector4d vector_of(const std::string& script, const std::string& name) {
  const auto v = numbers_of(script, name);
  EXPECT_EQ(v.size(), 4u) << name;
  return v.size() == 4 ? Eigen::Vector4d(v[0], v[1], v[2], v[3]) : Eigen::Vector4d::Zero();
}

const char* kScenes[] = {
    // et_simul's own eye (Fick angles), a remote camera, two LEDs.
    R"({"camera": {"position_mm": [0, -40, 550], "look_at_mm": [0, 0, 0], "resolution_px": [1280, 1024], "fx_px": 2880},
        "eye": {"preset": "boehme2008", "gaze": {"horizontal_deg": 10, "vertical_deg": 5}, "kappa_horizontal_deg": 0, "kappa_vertical_deg": 0},
        "leds": [{"position_mm": [-200, 0, 550]}, {"position_mm": [200, 0, 550]}]})",
    // Le Grand, off the origin, a target gaze, an oblique near camera with its principal point off centre.
    R"({"camera": {"position_mm": [30, -60, 80], "look_at_mm": [5, 2, 12], "resolution_px": [640, 480], "fx_px": 900,
                   "cx_px": 300.25, "cy_px": 250.75},
        "eye": {"position_mm": [5, 2, -3], "gaze": {"target_mm": [100, 80, 900]}},
        "leds": [{"position_mm": [10, -50, 80]}, {"position_mm": [60, -30, 70]}, {"position_mm": [-30, -60, 75]}]})"};

TEST(EtSimul, TheScriptsFramesReprojectOntoEyeraysPixels) {
  for (const char* json : kScenes) {
    const auto s = make_scene(json);
    const std::string script = etsimul::script(s, "test.json");
    const Eigen::Matrix4d e_trans = matrix_of(script, "e.trans"), c_trans = matrix_of(script, "c.trans");
    // Proper rigid transforms.
    const Eigen::Matrix3d re = e_trans.block(0, 0, 3, 3), rc = c_trans.block(0, 0, 3, 3);
    EXPECT_NEAR(re.determinant(), 1.0, 1e-12);
    EXPECT_NEAR(rc.determinant(), 1.0, 1e-12);
    EXPECT_LT((re.transpose() * re - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    // The eye's points, through e.trans, land on eyeray's (metres); et_simul's optical axis
    // (-z) is eyeray's.
    auto world_mm = [&](const std::string& name) {
      const Eigen::Vector4d p = e_trans * vector_of(script, name);
      return Vec3(p.head<3>() * 1e3);
    };
    EXPECT_LT((world_mm("e.pos_pupil") - s.eye.pupil_centre_world()).norm(), 1e-12);
    EXPECT_LT((world_mm("e.pos_cornea") - s.eye.cornea_centre_world()).norm(), 1e-12);
    EXPECT_LT((world_mm("e.pos_apex") - s.eye.apex_world()).norm(), 1e-12);
    EXPECT_LT((Vec3((e_trans * Eigen::Vector4d(0, 0, -1, 0)).head<3>()) - s.eye.optical_axis_world()).norm(), 1e-14);
    // The pupil's rim: pos_pupil + across (et_simul's +x is eyeray's -x) lies on eyeray's rim.
    const Vec3 rim = world_mm("e.pos_pupil") + 1e3 * (e_trans * vector_of(script, "e.across_pupil")).head<3>();
    EXPECT_LT((rim - s.eye.to_world(s.eye.circle_point_eye(s.eye.geometry().pupil_radius_mm,
                                                           s.eye.geometry().iris_plane_z_mm(), M_PI))).norm(), 1e-12);
    // et_simul's projection of world points around the eye, back to pixels.
    std::smatch m;
    ASSERT_TRUE(std::regex_search(script, m, std::regex("c\\.focal_length = ([-+0-9.eE]+);")));
    const double focal = std::stod(m[1]);
    double worst = 0.0;
    for (int i = 0; i < 200; ++i) {
      const Vec3 p_mm = s.eye.eyeball_centre_world() + Vec3(std::sin(1.3 * i) * 14.0, std::cos(0.7 * i) * 12.0, std::sin(0.3 * i + 1) * 13.0);
      const Eigen::Vector4d p = c_trans.colPivHouseholderQr().solve(Eigen::Vector4d(p_mm.x() * 1e-3, p_mm.y() * 1e-3, p_mm.z() * 1e-3, 1.0));
      const Vec2 et(focal * p[0] / -p[2], focal * p[1] / -p[2]);
      const auto expected = s.camera.project_world_point(p_mm);
      ASSERT_TRUE(expected.has_value());
      worst = std::max(worst, (etsimul::pixel_from_image(s.camera, et) - *expected).norm());
      EXPECT_LT((etsimul::image_from_pixel(s.camera, *expected) - et).norm(), 1e-8);
    }
    EXPECT_LT(worst, 1e-8) << json;
    // The expected values written for the comparison are eyeray's truth.
    const auto truth = eyeray::truth::compute_ground_truth(s.camera, s.eye, s.leds, s.truth);
    const auto cr = numbers_of(script, "expected_cr_e");
    ASSERT_EQ(cr.size(), 2 * s.leds.size());
    for (std::size_t k = 0; k < s.leds.size(); ++k) {
      ASSERT_TRUE(truth.glints[k].p_img.has_value());
      EXPECT_LT((etsimul::pixel_from_image(s.camera, {cr[2 * k], cr[2 * k + 1]}) - *truth.glints[k].p_img).norm(), 1e-9);
    }
    const auto pc = numbers_of(script, "expected_pc_e");
    ASSERT_EQ(pc.size(), 2u);
    EXPECT_LT((etsimul::pixel_from_image(s.camera, {pc[0], pc[1]}) - truth.pupil.ellipse->ellipse.centre).norm(), 1e-9);
    EXPECT_NE(script.find("FEAT_REFRACTION = 1;"), std::string::npos);
    EXPECT_NE(script.find("camimg_e = camera_take_image(c, e, lights);"), std::string::npos);
  }
}

TEST(EtSimul, TheRestPositionIsThePrimaryPositionInTheHead) {
  // A turned head, the eye turned in it: rest_pos maps et_simul's eye axes onto the head's
  // (its -z onto the head's forward), e.trans onto the eye's actual ones.
  const auto s = make_scene(R"({"camera": {"position_mm": [0, 0, 600], "resolution_px": [640, 480], "fx_px": 2000},
      "eye": {"gaze": {"horizontal_deg": 12, "vertical_deg": -6}}, "head": {"rotation_deg": [5, 20, -3]}})");
  const std::string script = etsimul::script(s, "x");
  const auto rest = numbers_of(script, "e.rest_pos");
  ASSERT_EQ(rest.size(), 9u);
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = rest[i];
  EXPECT_LT((r * Vec3(0, 0, -1) - s.eye.rotation_world_from_head().col(2)).norm(), 1e-15);
  EXPECT_LT((r * Vec3(0, 1, 0) - s.eye.rotation_world_from_head().col(1)).norm(), 1e-15);
  const Eigen::Matrix4d e_trans = matrix_of(script, "e.trans");
  EXPECT_LT((Vec3((e_trans * Eigen::Vector4d(0, 0, -1, 0)).head<3>()) - s.eye.optical_axis_world()).norm(), 1e-15);
  EXPECT_GT((r * Vec3(0, 0, -1) - s.eye.optical_axis_world()).norm(), 0.1);
}

TEST(EtSimul, CamerasEtSimulCannotHoldAreRefused) {
  const auto distorted = make_scene(R"({"camera": {"position_mm": [0, 0, 60], "fx_px": 900, "distortion": [-0.1, 0, 0, 0, 0]}})");
  const auto anisotropic = make_scene(R"({"camera": {"position_mm": [0, 0, 60], "fx_px": 900, "fy_px": 910}})");
  try {
    etsimul::script(distorted, "x");
    ADD_FAILURE() << "accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_EQ(e.messages().front().rfind("camera.distortion[0] (k1) = -0.1: ", 0), 0u) << e.messages().front();
  }
  try {
    etsimul::script(anisotropic, "x");
    ADD_FAILURE() << "accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_NE(e.messages().front().find("camera.fy_px = 910.0"), std::string::npos) << e.messages().front();
  }
}

TEST(EtSimul, TheRefusalNamesTheFirstNonZeroDistortionCoefficient) {
  // OpenCV's distCoeffs order (calib3d, "Camera Calibration and 3D Reconstruction").
  const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int k = 0; k < 5; ++k) {
    std::string d = "[0, 0, 0, 0, 0]";
    d[1 + 3 * k] = '9';  // the k-th entry
    const std::string json = R"({"camera": {"position_mm": [0, 0, 60], "fx_px": 900, "distortion": )" +
                             std::regex_replace(d, std::regex("9"), "0.003") + "}}";
    const auto s = make_scene(json);
    const std::string expected = "camera.distortion[" + std::to_string(k) + "] (" + names[k] + ") = 0.003: ";
    try {
      etsimul::script(s, "x");
      ADD_FAILURE() << "accepted " << json;
    } catch (const eyeray::core::ValidationError& e) {
      ASSERT_EQ(e.messages().size(), 1u);
      EXPECT_EQ(e.messages().front().rfind(expected, 0), 0u) << e.messages().front();
    }
  }
  // Tangential and a later radial term: the first non-zero one, p1, is named.
  try {
    etsimul::script(make_scene(R"({"camera": {"position_mm": [0, 0, 60], "fx_px": 900, "distortion": [0, 0, -0.002, 0.001, 0.01]}})"), "x");
    ADD_FAILURE() << "accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_EQ(e.messages().front().rfind("camera.distortion[2] (p1) = -0.002: ", 0), 0u) << e.messages().front();
  }
}

TEST(EtSimul, ASquarePixelCameraGivenBySensorSizeIsExported) {
  // 1920 x 1080 on 2.688 x 1.512 mm at f = 2.8 mm: square 1.4 um pixels, fx = fy = 2000 px
  // exactly in real numbers, 1 ulp apart once rounded.
  const auto s = make_scene(R"({"camera": {"position_mm": [0, -10, 60], "look_at_mm": [0, 0, 0], "resolution_px": [1920, 1080],
      "focal_length_mm": 2.8, "sensor_size_mm": [2.688, 1.512]}, "leds": [{"position_mm": [20, -30, 55]}]})");
  const auto& in = s.camera.intrinsics();
  EXPECT_NE(in.fx_px, in.fy_px);  // the case this is about
  EXPECT_NEAR(in.fx_px, 2000.0, 1e-12);
  EXPECT_NEAR(in.fy_px, 2000.0, 1e-12);
  std::string script;
  ASSERT_NO_THROW(script = etsimul::script(s, "x"));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(script, m, std::regex("c\\.focal_length = ([-+0-9.eE]+);")));
  const double focal = std::stod(m[1]);
  EXPECT_NEAR(focal, 2000.0, 1e-12);
  // et_simul's projection with that one focal length lands on eyeray's pixels (the corners'
  // rays included) within the bound of etsimul.hpp: 0.5 * focal_tolerance * the distance
  // from the principal point, plus the 1e-8 px the other scenes are held to.
  const Eigen::Matrix4d c_trans = matrix_of(script, "c.trans");
  for (int i = 0; i < 100; ++i) {
    const Vec3 p_mm(std::sin(1.3 * i) * 25.0, std::cos(0.7 * i) * 14.0, std::sin(0.3 * i + 1) * 13.0);
    const Eigen::Vector4d p = c_trans.colPivHouseholderQr().solve(Eigen::Vector4d(p_mm.x() * 1e-3, p_mm.y() * 1e-3, p_mm.z() * 1e-3, 1.0));
    const Vec2 et(focal * p[0] / -p[2], focal * p[1] / -p[2]);
    const auto expected = s.camera.project_world_point(p_mm);
    ASSERT_TRUE(expected.has_value());
    EXPECT_LT((etsimul::pixel_from_image(s.camera, et) - *expected).norm(), 1e-8 + 0.5 * etsimul::focal_tolerance * et.norm());
  }
}

TEST(EtSimul, FocalLengthsFurtherApartThanTheToleranceAreRefused) {
  auto refused = [](double relative) {
    const double fy = 2000.0 * (1.0 + relative);
    char json[200];
    std::snprintf(json, sizeof json, R"({"camera": {"position_mm": [0, 0, 60], "fx_px": 2000, "fy_px": %.17g}})", fy);
    try {
      etsimul::script(make_scene(json), "x");
      return std::string();
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages().front();
    }
  };
  EXPECT_EQ(refused(0.0), "");
  EXPECT_EQ(refused(0.1 * etsimul::focal_tolerance), "");
  EXPECT_EQ(refused(-0.1 * etsimul::focal_tolerance), "");
  EXPECT_NE(refused(10 * etsimul::focal_tolerance).find("must be equal to a relative 1e-12 (they differ by "), std::string::npos)
      << refused(10 * etsimul::focal_tolerance);
  EXPECT_NE(refused(-10 * etsimul::focal_tolerance), "");
}

}  // namespace
