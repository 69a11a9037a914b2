// Reading a user's head mesh (OBJ, PLY, glTF 2.0 / GLB, and the other formats of the Open
// Asset Import Library, assimp): every mesh of the file with its node transforms applied,
// triangulated, identical vertices joined, smooth normals where the file has none.
#pragma once

#include <cstdint>
#include <filesystem>

#include "eyeray/model/face_geometry.hpp"

namespace eyeray::io {

/// What reading a user's mesh may take (mesh_file.cpp: the importer runs in a child process
/// held to these limits).
struct MeshReadOptions {
  std::uint64_t max_file_bytes = std::uint64_t{1} << 30;    ///< 1 GiB on disk
  std::uint64_t max_memory_bytes = std::uint64_t{8} << 30;  ///< the importer's address space, beyond what it inherits
  int max_seconds = 60;                                     ///< the importer's CPU (and wall) time
  /// The triangles as the importer sends them (48 bytes a vertex, 12 a triangle): 2 GiB is
  /// about 30 million vertices with 60 million triangles.
  std::uint64_t max_answer_bytes = std::uint64_t{2} << 30;
  /// References of the file to other files (glTF buffers and images, OBJ material libraries)
  /// are opened only inside the mesh's own folder, and only regular files.
  bool confine_references = true;
};

/// The file's triangles in its own frame and units. Throws std::runtime_error with the reason
/// when the file is not a regular file within the limits, cannot be read (assimp's message),
/// makes the importer crash, hang or run out of memory, holds an index or a number out of
/// range, or holds no triangle.
model::TriangleMesh read_mesh_file(const std::filesystem::path& path, const MeshReadOptions& options = {});

}  // namespace eyeray::io
