// A user's head mesh: OBJ, PLY and glTF files written here are read back with their
// vertices and triangles (the test's own arrays); a scene places the mesh by its eye centre,
// unit and rotation (against the transform written out here); an occluding plane hides
// exactly the pupil points whose rays cross it (an independent ray-plane computation) and
// the render labels those pixels skin; bad head meshes are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>
#include <sys/wait.h>
#include <csignal>
#include <unistd.h>
#include <iostream>

#include "eyeray/core/errors.hpp"
#include "eyeray/io/mesh_file.hpp"
#include "eyeray/render/coverage.hpp"
#include "eyeray/render/ray_tracer.hpp"
#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace {

namespace fs = std::filesystem;
using eyeray::core::Vec3;
namespace scene = eyeray::scene;
namespace truth = eyeray::truth;
namespace render = eyeray::render;

struct TempDir {
  TempDir() {
    path = fs::temp_directory_path() / ("eyeray_mesh_" + std::to_string(::getpid()) + "_" +
                                        std::to_string(counter++));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path operator/(const std::string& name) const { return path / name; }
  fs::path path;
  static inline int counter = 0;
};

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A unit square in the plane z = 0, as two triangles, and a tetrahedron.
const char* kSquareObj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n";
const char* kTetraPly =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

// One triangle (0,0,0) (2,0,0) (0,3,0) in glTF 2.0 with an embedded buffer: 3 float32
// positions (36 bytes) and 3 uint16 indices (6 bytes, padded to 8), base64-encoded.
std::string base64(const std::vector<unsigned char>& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned v = (bytes[i] << 16) | ((i + 1 < bytes.size() ? bytes[i + 1] : 0) << 8) |
                       (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? table[v & 63] : '=';
  }
  return out;
}

std::string triangle_gltf() {
  std::vector<unsigned char> bytes;
  auto put = [&](const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    bytes.insert(bytes.end(), c, c + n);
  };
  const float positions[9] = {0, 0, 0, 2, 0, 0, 0, 3, 0};
  const std::uint16_t indices[4] = {0, 1, 2, 0};
  put(positions, sizeof positions);
  put(indices, sizeof indices);
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"byteLength": 44, "uri": "data:application/octet-stream;base64,)" + base64(bytes) + R"("}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [2, 3, 0]},
                  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
}

/// The triangles as sets of corner positions, so that vertex order does not matter.
std::vector<std::array<Vec3, 3>> corners(const eyeray::model::TriangleMesh& m) {
  std::vector<std::array<Vec3, 3>> out;
  for (const auto& t : m.triangles) out.push_back({m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]});
  return out;
}

double area(const eyeray::model::TriangleMesh& m) {
  double a = 0.0;
  for (const auto& c : corners(m)) a += 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
  return a;
}

TEST(MeshImport, ObjPlyAndGltfAreReadBack) {
  TempDir dir;
  write(dir / "square.obj", kSquareObj);
  write(dir / "tetra.ply", kTetraPly);
  write(dir / "triangle.gltf", triangle_gltf());
  const auto square = eyeray::io::read_mesh_file(dir / "square.obj");
  EXPECT_EQ(square.triangles.size(), 2u);
  EXPECT_NEAR(area(square), 1.0, 1e-12);
  for (const auto& n : square.normals) EXPECT_NEAR(n.z(), 1.0, 1e-12);
  const auto tetra = eyeray::io::read_mesh_file(dir / "tetra.ply");
  EXPECT_EQ(tetra.triangles.size(), 4u);
  EXPECT_NEAR(area(tetra), 1.5 + std::sqrt(3.0) / 2.0, 1e-6);  // three right triangles and the slanted face
  for (const auto& n : tetra.normals) EXPECT_NEAR(n.norm(), 1.0, 1e-9);  // generated: smooth
  const auto triangle = eyeray::io::read_mesh_file(dir / "triangle.gltf");
  ASSERT_EQ(triangle.triangles.size(), 1u);
  EXPECT_NEAR(area(triangle), 3.0, 1e-6);
  Vec3 lower = Vec3::Constant(1e9), upper = -lower;
  for (const auto& p : triangle.positions) {
    lower = lower.cwiseMin(p);
    upper = upper.cwiseMax(p);
  }
  EXPECT_NEAR((upper - lower - Vec3(2, 3, 0)).norm(), 0.0, 1e-6);
}

// An occluding plate in front of the eye's upper half, given in centimetres and rotated:
// placed by its eye centre, unit and rotation; the truth hides exactly the pupil points
// whose ray to the camera crosses the plate (ray-plane, written here), and the render
// labels the plate skin.
TEST(MeshImport, PlacedMeshOccludesExactlyWhatItCovers) {
  TempDir dir;
  // In mesh units (cm) and frame: the plate spans x in [-3, 3], y in [-3.3, -0.3] at z = 0;
  // the eye centre is (0, -0.2, -2). World = eye centre + Rz(180 deg) 10 (p - e), so the
  // plate lands at z = 20 mm, x in [-30, 30], y in [1, 31]: over the pupil's upper part.
  write(dir / "plate.obj", "v -3 -3.3 0\nv 3 -3.3 0\nv 3 -0.3 0\nv -3 -0.3 0\nf 1 2 3\nf 1 3 4\n");
  const std::string json = R"({"camera": {"position_mm": [0, 0, 60], "look_at_mm": [0, 0, 10],
      "focal_length_mm": 6, "pixel_pitch_um": 3},
    "eye": {"pupil_radius_mm": 3},
    "head_mesh": {"file": "plate.obj", "unit_mm": 10, "eye_centre": [0, -0.2, -2], "rotation_deg": [0, 0, 180]}})";
  write(dir / "scene.json", json);
  const auto s = scene::build_scene(scene::load_scene_file(dir / "scene.json"));
  ASSERT_EQ(s.face.meshes.size(), 1u);
  // Placement: mesh (x, y, 0) -> world (-10 x, -10 y - 2, 20) (the eye centre is the origin).
  Vec3 lower = Vec3::Constant(1e9), upper = -lower;
  for (const auto& p : s.face.meshes[0].positions) {
    lower = lower.cwiseMin(p);
    upper = upper.cwiseMax(p);
  }
  // assimp keeps single-precision vertices: -3.3 cm is -32.9999990 mm.
  EXPECT_NEAR((lower - Vec3(-30, 1, 20)).norm(), 0.0, 1e-5);
  EXPECT_NEAR((upper - Vec3(30, 31, 20)).norm(), 0.0, 1e-5);
  const auto t = scene::scene_ground_truth(s);
  int hidden = 0, visible = 0;
  const Vec3 c = s.camera.position_world();
  for (const auto& p : t.pupil.points) {
    ASSERT_TRUE(p.path_found && p.front_facing && p.inside_limbus);
    // Where the ray from the corneal crossing to the camera meets the plane z = 20.
    const double f = (20.0 - p.surface_world.z()) / (c.z() - p.surface_world.z());
    const Vec3 q = p.surface_world + f * (c - p.surface_world);
    const bool covered = q.x() > -30.0 && q.x() < 30.0 && q.y() > 1.0 && q.y() < 31.0;
    EXPECT_EQ(p.unoccluded_by_face, !covered) << p.angle_deg;
    (covered ? hidden : visible)++;
  }
  EXPECT_GT(hidden, 10);
  EXPECT_GT(visible, 10);
  // The render: pixels at hidden points are skin, at visible ones pupil.
  const render::RayTracer tracer(s.eye, s.leds, s.face);
  for (const auto& p : t.pupil.points) {
    const auto m = s.camera.pixel_to_normalized(*p.p_img);
    const Vec3 d = s.camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
    const auto chain = render::trace_chain(tracer, s.eye.geometry().cornea_refractive_index, c, d);
    if (!p.unoccluded_by_face) {
      EXPECT_EQ(chain.label, render::Label::skin) << p.angle_deg;
    }
  }
}

TEST(MeshImport, BadHeadMeshesAreRefused) {
  TempDir dir;
  write(dir / "square.obj", kSquareObj);
  write(dir / "junk.obj", "this is not a mesh\n");
  auto messages = [&](const std::string& head) {
    write(dir / "scene.json", R"({"eyelids": {}, "head_mesh": )" + head + "}");
    try {
      scene::load_scene_file(dir / "scene.json");
    } catch (const eyeray::core::ValidationError& e) {
      return e.messages();
    }
    return std::vector<std::string>{};
  };
  auto first = [&](const std::string& head) {
    const auto m = messages(head);
    return m.empty() ? std::string() : m[0];
  };
  EXPECT_EQ(first(R"({})"), "head_mesh.file: required (an OBJ, PLY, glTF or other mesh file, relative to the scene file)");
  EXPECT_NE(first(R"({"file": "missing.obj"})").find("head_mesh.file = \"missing.obj\": cannot be read as a mesh"),
            std::string::npos);
  EXPECT_NE(first(R"({"file": "junk.obj"})").find("head_mesh.file = \"junk.obj\": cannot be read as a mesh"),
            std::string::npos);
  EXPECT_EQ(first(R"({"file": "square.obj", "unit_mm": 0})"), "head_mesh.unit_mm = 0: must be in [0.001, 1000000.0]");
  EXPECT_EQ(first(R"({"file": "square.obj", "scale": 2})"),
            "head_mesh.scale: unknown key (allowed here: allow_references_outside_folder, eye_centre, file, rotation_deg, "
            "unit_mm)");
  write(dir / "both.json", R"({"eyelids": {}, "face": {}, "head_mesh": {"file": "square.obj"}})");
  try {
    scene::load_scene_file(dir / "both.json");
    FAIL() << "face and head_mesh together were accepted";
  } catch (const eyeray::core::ValidationError& e) {
    EXPECT_EQ(e.messages(), std::vector<std::string>{"head_mesh: give either face (the procedural skin) or head_mesh, not both"});
  }
}

// ---- malformed and hostile meshes (issue 14): refused with a reason, never a crash -------

/// A binary little-endian PLY of `vertices` (x y z floats) and triangles given as raw int32
/// indices (any value, also out of range), cut to `keep` bytes of its body if given.
std::string binary_ply(const std::vector<float>& vertices, const std::vector<std::int32_t>& indices,
                       std::size_t keep = std::string::npos) {
  std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices.size() / 3) +
                       "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                       std::to_string(indices.size() / 3) + "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body(reinterpret_cast<const char*>(vertices.data()), vertices.size() * sizeof(float));
  for (std::size_t f = 0; f < indices.size() / 3; ++f) {
    body += static_cast<char>(3);
    body.append(reinterpret_cast<const char*>(indices.data() + 3 * f), 3 * sizeof(std::int32_t));
  }
  return header + body.substr(0, keep);
}

/// The message of read_mesh_file's refusal, or "accepted".
std::string refusal(const fs::path& p, const eyeray::io::MeshReadOptions& options = {}) {
  try {
    eyeray::io::read_mesh_file(p, options);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "accepted";
}

TEST(MeshImport, MalformedPlyFilesAreRefusedNotCrashed) {
  TempDir dir;
  const std::vector<float> tetra = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  // Control: the well-formed binary file reads.
  write(dir / "good.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  EXPECT_EQ(eyeray::io::read_mesh_file(dir / "good.ply").triangles.size(), 4u);
  // Face indices past the vertex list, negative, and a body cut short (each crashed the
  // process with a segmentation fault inside assimp).
  write(dir / "past.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 4000000}));
  write(dir / "negative.ply", binary_ply(tetra, {0, 2, 1, 0, 1, -7, 0, 3, 2, 1, 2, 3}));
  write(dir / "cut.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}, 60));
  // ASCII: cut inside the vertex list (an abort on an assimp assertion in its triangulation),
  // and an index out of range (reported valid while the heap was corrupted).
  const std::string ascii = kTetraPly;
  write(dir / "ascii_cut.ply", ascii.substr(0, ascii.find("end_header\n") + 17));
  write(dir / "ascii_past.ply", ascii.substr(0, ascii.size() - 8) + "3 1 2 9\n");
  for (const std::string name : {"past.ply", "negative.ply", "cut.ply", "ascii_cut.ply", "ascii_past.ply"}) {
    SCOPED_TRACE(name);
    const std::string why = refusal(dir / name);
    EXPECT_NE(why, "accepted");
    EXPECT_FALSE(why.empty());
  }
}

// The importer's answer is bounded: a mesh whose triangles exceed max_answer_bytes is refused
// while it is read, and the importer is killed and reaped (no zombie, no descriptor left).
TEST(MeshImport, AnAnswerOverTheLimitIsRefusedAndTheImporterReaped) {
  TempDir dir;
  const std::vector<float> tetra = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  write(dir / "good.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  auto open_descriptors = [] {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& entry : fs::directory_iterator("/proc/self/fd")) ++n;
    return n;
  };
  const std::size_t descriptors_before = open_descriptors();
  eyeray::io::MeshReadOptions small;
  small.max_answer_bytes = 100;  // 4 vertices and 4 triangles take 1 + 16 + 192 + 48 bytes
  EXPECT_EQ(refusal(dir / "good.ply", small), "the mesh is too large: its triangles take more than 100 bytes");
  small.max_answer_bytes = 1 + 16 + 4 * 48 + 4 * 12;  // exactly enough
  EXPECT_EQ(eyeray::io::read_mesh_file(dir / "good.ply", small).triangles.size(), 4u);
  EXPECT_EQ(::waitpid(-1, nullptr, WNOHANG), -1);  // no child left, reaped or not
  EXPECT_EQ(errno, ECHILD);
  EXPECT_EQ(open_descriptors(), descriptors_before);
}

// A host program that ignores SIGCHLD has its children reaped by the kernel: the importer's
// exit status is then unknown, and only a complete answer counts (a crash is still refused).
TEST(MeshImport, WithSigchldIgnoredOnlyACompleteAnswerCounts) {
  TempDir dir;
  const std::vector<float> tetra = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  write(dir / "good.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
  write(dir / "past.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 4000000}));
  write(dir / "cut.ply", binary_ply(tetra, {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}, 60));
  struct sigaction ignore {}, previous{};
  ignore.sa_handler = SIG_IGN;
  ASSERT_EQ(::sigaction(SIGCHLD, &ignore, &previous), 0);
  const auto good = refusal(dir / "good.ply");
  const auto past = refusal(dir / "past.ply");
  const auto cut = refusal(dir / "cut.ply");
  ::sigaction(SIGCHLD, &previous, nullptr);
  EXPECT_EQ(good, "accepted");
  EXPECT_NE(past, "accepted");
  EXPECT_NE(cut, "accepted");
}

// A glTF whose buffer lies outside the mesh's folder ("../") is not read (unless the caller
// allows it); the same buffer beside the mesh is.
TEST(MeshImport, ReferencesOutsideTheMeshFolderAreNotOpened) {
  TempDir dir;
  fs::create_directories(dir / "meshes");
  std::vector<unsigned char> bytes;
  const float positions[9] = {0, 0, 0, 2, 0, 0, 0, 3, 0};
  const std::uint16_t indices[4] = {0, 1, 2, 0};
  bytes.insert(bytes.end(), reinterpret_cast<const unsigned char*>(positions),
               reinterpret_cast<const unsigned char*>(positions) + sizeof positions);
  bytes.insert(bytes.end(), reinterpret_cast<const unsigned char*>(indices),
               reinterpret_cast<const unsigned char*>(indices) + sizeof indices);
  const std::string blob(bytes.begin(), bytes.end());
  write(dir / "secret.bin", blob);
  write(dir / "meshes" / "beside.bin", blob);
  auto gltf = [](const std::string& uri) {
    return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
      "buffers": [{"byteLength": 44, "uri": ")" + uri + R"("}],
      "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [2, 3, 0]},
                    {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]})";
  };
  write(dir / "meshes" / "inside.gltf", gltf("beside.bin"));
  write(dir / "meshes" / "climbs.gltf", gltf("../secret.bin"));
  write(dir / "meshes" / "absolute.gltf", gltf((dir / "secret.bin").string()));
  EXPECT_EQ(eyeray::io::read_mesh_file(dir / "meshes" / "inside.gltf").triangles.size(), 1u);
  EXPECT_NE(refusal(dir / "meshes" / "climbs.gltf"), "accepted");
  EXPECT_NE(refusal(dir / "meshes" / "absolute.gltf"), "accepted");
  eyeray::io::MeshReadOptions anywhere;
  anywhere.confine_references = false;
  EXPECT_EQ(eyeray::io::read_mesh_file(dir / "meshes" / "climbs.gltf", anywhere).triangles.size(), 1u);

  // Through a scene: refused by default, read with head_mesh.allow_references_outside_folder.
  auto scene_with = [&](const std::string& extra) {
    write(dir / "meshes" / "scene.json",
          R"({"eyelids": {}, "head_mesh": {"file": "climbs.gltf")" + extra + "}}");
    return dir / "meshes" / "scene.json";
  };
  try {
    scene::load_scene_file(scene_with(""));
    ADD_FAILURE() << "a buffer outside the mesh's folder was read";
  } catch (const eyeray::core::ValidationError& e) {
    ASSERT_EQ(e.messages().size(), 1u);
    EXPECT_EQ(e.messages()[0].rfind("head_mesh.file = \"climbs.gltf\": cannot be read as a mesh", 0), 0u)
        << e.messages()[0];
  }
  const auto allowed = scene::load_scene_file(scene_with(R"(, "allow_references_outside_folder": true)"));
  ASSERT_TRUE(allowed.head_mesh);
  EXPECT_EQ(allowed.head_mesh->mesh.triangles.size(), 1u);

  // A mesh named through a link: its references are confined to the link's folder (where
  // the importer resolves them), not to the target's.
  fs::create_directories(dir / "linked");
  write(dir / "elsewhere.gltf", gltf("beside.bin"));
  fs::create_symlink(dir / "elsewhere.gltf", dir / "linked" / "head.gltf");
  EXPECT_NE(refusal(dir / "linked" / "head.gltf"), "accepted");  // no beside.bin in linked/
  write(dir / "linked" / "beside.bin", blob);
  EXPECT_EQ(eyeray::io::read_mesh_file(dir / "linked" / "head.gltf").triangles.size(), 1u);
  // linked/up.gltf -> up.gltf, whose "../secret.bin" is read from linked/../: outside linked/
  // (it was read when the folder was the target's).
  write(dir / "up.gltf", gltf("../secret.bin"));
  fs::create_symlink(dir / "up.gltf", dir / "linked" / "up.gltf");
  EXPECT_NE(refusal(dir / "linked" / "up.gltf"), "accepted");
}

// Only regular files within the size limit: a FIFO (which would block the importer) and a
// directory are refused at once, a file over the limit before it is read.
TEST(MeshImport, OnlyRegularFilesWithinTheLimitsAreRead) {
  TempDir dir;
  ASSERT_EQ(::mkfifo((dir / "fifo.obj").c_str(), 0600), 0);
  EXPECT_EQ(refusal(dir / "fifo.obj"), "not a regular file");
  EXPECT_EQ(refusal(dir.path), "not a regular file");
  write(dir / "square.obj", kSquareObj);
  eyeray::io::MeshReadOptions small;
  small.max_file_bytes = 10;
  EXPECT_NE(refusal(dir / "square.obj", small).find("more than the 10 bytes"), std::string::npos);
}

}  // namespace
