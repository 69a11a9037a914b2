// Head meshes through assimp (see mesh_file.hpp).
#include "eyeray/io/mesh_file.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <stdexcept>

namespace eyeray::io {

model::TriangleMesh read_mesh_file(const std::filesystem::path& path) {
  Assimp::Importer importer;
  // Points and lines are dropped; everything else becomes triangles in one frame.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                         aiProcess_GenSmoothNormals | aiProcess_SortByPType | aiProcess_FindDegenerates);
  if (scene == nullptr) throw std::runtime_error(importer.GetErrorString());
  model::TriangleMesh out;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    const int base = static_cast<int>(out.positions.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      const core::Vec3 position(p.x, p.y, p.z);
      if (!position.allFinite()) throw std::runtime_error("a vertex is not finite");
      out.positions.push_back(position);
      core::Vec3 n = core::Vec3::Zero();
      if (mesh->mNormals) n = core::Vec3(mesh->mNormals[v].x, mesh->mNormals[v].y, mesh->mNormals[v].z);
      out.normals.push_back(n.allFinite() && n.norm() > 0.0 ? core::Vec3(n.normalized()) : core::Vec3::UnitZ());
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      out.triangles.push_back({base + static_cast<int>(face.mIndices[0]), base + static_cast<int>(face.mIndices[1]),
                               base + static_cast<int>(face.mIndices[2])});
    }
  }
  if (out.triangles.empty()) throw std::runtime_error("the file holds no triangle");
  out.parts.assign(out.triangles.size(), model::MeshPart::skin);
  return out;
}

}  // namespace eyeray::io
