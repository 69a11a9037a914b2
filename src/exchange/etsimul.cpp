// et_simul export (see etsimul.hpp; docs/etsimul.md). Facts of et_simul used: eye_make,
// camera_make, light_make, camera_project (x = f p1 / -p3, y = f p2 / -p3 for p = trans \ P)
// and camera_take_image (camimg.cr, camimg.pc with FEAT_REFRACTION), as in its sources.
#include "eyeray/exchange/etsimul.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "eyeray/core/errors.hpp"
#include "eyeray/scene/json_reader.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::exchange::etsimul {

namespace {
constexpr double m_per_mm = 1e-3;

std::string num(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

/// A matrix in MATLAB's row syntax, [a b; c d].
template <typename Matrix>
std::string matrix(const Matrix& m) {
  std::string s = "[";
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) s += (c ? " " : "") + num(m(r, c));
    s += r + 1 < m.rows() ? "; " : "]";
  }
  return s;
}

std::string column(const Eigen::Vector4d& v) {
  return "[" + num(v[0]) + "; " + num(v[1]) + "; " + num(v[2]) + "; " + num(v[3]) + "]";
}

Mat4 rigid(const core::Mat3& rotation, const core::Vec3& translation_m) {
  Mat4 t = Mat4::Identity();
  t.topLeftCorner<3, 3>() = rotation;
  t.topRightCorner<3, 1>() = translation_m;
  return t;
}
}  // namespace

core::Mat3 eye_frame_flip() { return core::Vec3(-1.0, 1.0, -1.0).asDiagonal(); }
core::Mat3 camera_frame_flip() { return core::Vec3(1.0, -1.0, -1.0).asDiagonal(); }

Mat4 eye_trans(const model::Eye& eye) {
  // p_world = R_world_from_eye F p_etsimul + c (F = F^-1: the flip maps et_simul's eye frame
  // onto eyeray's).
  return rigid(eye.rotation_world_from_eye() * eye_frame_flip(), eye.eyeball_centre_world() * m_per_mm);
}

Mat4 camera_trans(const model::Camera& camera) {
  return rigid(camera.rotation_world_from_camera() * camera_frame_flip(), camera.position_world() * m_per_mm);
}

Eigen::Vector4d eye_point(const core::Vec3& p_eye_mm) {
  const core::Vec3 p = eye_frame_flip() * p_eye_mm * m_per_mm;
  return {p.x(), p.y(), p.z(), 1.0};
}

core::Vec2 image_from_pixel(const model::Camera& camera, const core::Vec2& p_img) {
  const auto& in = camera.intrinsics();
  return {p_img.x() - in.cx_px, in.cy_px - p_img.y()};
}

core::Vec2 pixel_from_image(const model::Camera& camera, const core::Vec2& p) {
  const auto& in = camera.intrinsics();
  return {in.cx_px + p.x(), in.cy_px - p.y()};
}

double focal_length(const model::Intrinsics& in) { return 0.5 * (in.fx_px + in.fy_px); }

std::string script(const scene::Scene& scene, const std::string& scene_file) {
  const auto& in = scene.camera.intrinsics();
  std::vector<std::string> problems;
  // The first non-zero coefficient, by its name in OpenCV's order (camera.hpp).
  static constexpr const char* distortion_names[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (std::size_t k = 0; k < in.distortion.size(); ++k)
    if (in.distortion[k] != 0.0) {
      problems.push_back("camera.distortion[" + std::to_string(k) + "] (" + distortion_names[k] + ") = " +
                         scene::show_number(in.distortion[k]) +
                         ": et_simul's camera has no lens distortion; export a scene with distortion [0, 0, 0, 0, 0]");
      break;
    }
  // One focal length: fx and fy equal to a relative focal_tolerance, so that a square-pixel
  // camera given by sensor size (fx = f W / w and fy = f H / h, each rounded) is accepted.
  const double focal_difference = std::abs(in.fx_px - in.fy_px) / std::max(in.fx_px, in.fy_px);
  if (!(focal_difference <= focal_tolerance))
    problems.push_back("camera.fy_px = " + scene::show_number(in.fy_px) + ": et_simul's camera has one focal length; fx_px (" +
                       scene::show_number(in.fx_px) + ") and fy_px must be equal to a relative " +
                       scene::show_number(focal_tolerance) + " (they differ by " + scene::show_number(focal_difference) + ")");
  if (!problems.empty()) throw core::ValidationError(problems);

  std::ostringstream s;
  s << "% et_simul scene exported by eyeray " << EYERAY_VERSION << " from " << scene_file << "\n"
    << "% (docs/etsimul.md). Run it in MATLAB or Octave with et_simul on the path. Units: metres; image\n"
    << "% coordinates from the principal point, x right, y up; eyeray's pixel = (cx + x, cy - y), cx = "
    << num(in.cx_px) << ", cy = " << num(in.cy_px) << ".\n";
  if (!scene.face.meshes.empty() || !scene.face.hairs.empty())
    s << "% The scene's eyelids and face are not exported: et_simul has none. Its CRs and pupil are those\n"
      << "% of the bare eye (eyeray's expected values below are too).\n";
  s << "global FEAT_REFRACTION\nFEAT_REFRACTION = 1;\n\n";
  auto eye_block = [&](const model::Eye& eye, const std::string& name) {
    const auto& g = eye.geometry();
    s << "% " << (name == "e" ? "The eye" : "The second eye") << " (eyeray: " << (eye.parameters().side == model::EyeSide::right ? "right" : "left")
      << ", Fick angles " << num(eye.horizontal_deg()) << ", " << num(eye.vertical_deg()) << " deg).\n"
      << name << " = eye_make(" << num(g.cornea_radius_mm * m_per_mm) << ", eye(3));\n"
      << name << ".trans = " << matrix(eye_trans(eye)) << ";\n"
      << "% The rest (primary) position: the eye frame at Fick angles 0 in the head, for et_simul's\n"
      << "% Listing's-law torsion in eye_look_at.\n"
      << name << ".rest_pos = " << matrix(core::Mat3(eye.rotation_world_from_head() * eye_frame_flip())) << ";\n"
      << name << ".r_cornea = " << num(g.cornea_radius_mm * m_per_mm) << ";\n"
      << name << ".pos_cornea = " << column(eye_point(eye.cornea_centre_eye())) << ";\n"
      << "% One refracting surface, as in eyeray: the inner surface and the aqueous humour take the\n"
      << "% cornea's index, so they do not refract.\n"
      << name << ".n_cornea = " << num(g.cornea_refractive_index) << ";\n"
      << name << ".n_aqueous_humor = " << num(g.cornea_refractive_index) << ";\n"
      << name << ".r_cornea_inner = " << num(g.cornea_radius_mm * m_per_mm) << ";\n"
      << name << ".cornea_inner_center = " << name << ".pos_cornea;\n"
      << name << ".pos_apex = " << column(eye_point({0.0, 0.0, g.apex_z_mm()})) << ";\n"
      << name << ".depth_cornea = " << num((g.apex_z_mm() - g.limbus_plane_z_mm()) * m_per_mm) << ";\n"
      << name << ".pos_pupil = " << column(eye_point(eye.pupil_centre_eye())) << ";\n"
      << name << ".across_pupil = [" << num(g.pupil_radius_mm * m_per_mm) << "; 0; 0; 0];\n"
      << name << ".up_pupil = [0; " << num(g.pupil_radius_mm * m_per_mm) << "; 0; 0];\n\n";
  };
  eye_block(scene.eye, "e");
  if (scene.second_eye) eye_block(*scene.second_eye, "e2");
  s << "c = camera_make();\n"
    << "c.trans = " << matrix(camera_trans(scene.camera)) << ";\n"
    << "c.rest_trans = c.trans;\n"
    << "c.focal_length = " << num(focal_length(in)) << ";\n"
    << "c.resolution = [" << in.width_px << " " << in.height_px << "];\n"
    << "c.err = 0;\n\n";
  s << "lights = {};\n";
  for (std::size_t k = 0; k < scene.leds.size(); ++k) {
    const core::Vec3 p = scene.leds[k].position_world() * m_per_mm;
    s << "l = light_make();\nl.pos = [" << num(p.x()) << "; " << num(p.y()) << "; " << num(p.z()) << "; 1];\n"
      << "lights{end + 1} = l;\n";
  }
  // eyeray's analytic values in et_simul's image coordinates: each LED's glint (where its
  // centre's reflection lands; [] where the path has no corneal reflection facing both), and
  // the centre of the ellipse fitted to the whole refracted pupil.
  auto expected = [&](const model::Eye& eye, const std::string& name) {
    s << "\n% eyeray's analytic truth for " << name << " (docs/etsimul.md)\nexpected_cr_" << name << " = {";
    for (std::size_t k = 0; k < scene.leds.size(); ++k) {
      const truth::Glint g = truth::compute_glint(scene.camera, eye, scene.leds[k], static_cast<int>(k));
      // et_simul's eye_find_cr gives [] off the cornea; camera_project marks nothing outside
      // the image (its valid indices are never applied), so neither does this.
      const bool seen = g.path_found && g.front_facing && g.inside_limbus && g.in_front_of_camera && g.p_img;
      if (seen) {
        const core::Vec2 p = image_from_pixel(scene.camera, *g.p_img);
        s << (k ? ", " : "") << "[" << num(p.x()) << "; " << num(p.y()) << "]";
      } else {
        s << (k ? ", " : "") << "[]";
      }
    }
    s << "};\n";
    const auto pupil = truth::refracted_pupil_contour(scene.camera, eye, 64).ellipse;
    if (pupil) {
      const core::Vec2 p = image_from_pixel(scene.camera, pupil->ellipse.centre);
      s << "expected_pc_" << name << " = [" << num(p.x()) << "; " << num(p.y()) << "];\n";
    } else {
      s << "expected_pc_" << name << " = [];\n";
    }
    s << "camimg_" << name << " = camera_take_image(c, " << name << ", lights);\n"
      << "for k = 1:numel(lights)\n"
      << "  a = camimg_" << name << ".cr{k}; b = expected_cr_" << name << "{k};\n"
      << "  if isempty(a) || isempty(b)\n"
      << "    fprintf('" << name << " CR %d: et_simul %s, eyeray %s\\n', k, mat2str(a), mat2str(b));\n"
      << "  else\n"
      << "    fprintf('" << name << " CR %d: et_simul (%.4f, %.4f), eyeray (%.4f, %.4f): %.2g px apart\\n', k, a(1), a(2), b(1), b(2), norm(a(:) - b(:)));\n"
      << "  end\n"
      << "end\n"
      << "a = camimg_" << name << ".pc; b = expected_pc_" << name << ";\n"
      << "if isempty(a) || isempty(b)\n"
      << "  fprintf('" << name << " PC: et_simul %s, eyeray %s\\n', mat2str(a), mat2str(b));\n"
      << "else\n"
      << "  fprintf('" << name << " PC: et_simul (%.4f, %.4f), eyeray (%.4f, %.4f): %.2g px apart\\n', a(1), a(2), b(1), b(2), norm(a(:) - b(:)));\n"
      << "end\n";
  };
  expected(scene.eye, "e");
  if (scene.second_eye) expected(*scene.second_eye, "e2");
  return s.str();
}

}  // namespace eyeray::exchange::etsimul
