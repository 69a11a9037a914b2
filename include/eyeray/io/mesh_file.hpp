// Reading a user's head mesh (OBJ, PLY, glTF 2.0 / GLB, and the other formats of the Open
// Asset Import Library, assimp): every mesh of the file with its node transforms applied,
// triangulated, identical vertices joined, smooth normals where the file has none.
#pragma once

#include <filesystem>

#include "eyeray/model/face_geometry.hpp"

namespace eyeray::io {

/// The file's triangles in its own frame and units. Throws std::runtime_error with assimp's
/// message when the file cannot be read, or holds no triangle.
model::TriangleMesh read_mesh_file(const std::filesystem::path& path);

}  // namespace eyeray::io
