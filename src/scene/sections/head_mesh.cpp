// Scene section `head_mesh` (docs/face.md#a-users-head-mesh): a user's mesh file, its unit, eye
// centre and rotation; the defaults are HeadMeshDescription's.
#include "eyeray/io/mesh_file.hpp"
#include "sections.hpp"

namespace eyeray::scene::sections {

std::optional<HeadMeshDescription> parse_head_mesh(ObjectReader r, const std::filesystem::path& base_directory) {
  HeadMeshDescription h;
  const auto file = r.optional_string("file");
  h.unit_mm = r.number("unit_mm", h.unit_mm, {1e-3, 1e6});  // from micrometres to kilometres
  h.eye_centre = r.vec3("eye_centre", h.eye_centre);
  const auto angles = r.optional_numbers("rotation_deg", 3, {-360.0, 360.0});
  if (angles) h.rotation_world_from_mesh = rotation_zyx_deg({(*angles)[0], (*angles)[1], (*angles)[2]});
  h.allow_references_outside_folder =
      r.boolean("allow_references_outside_folder", h.allow_references_outside_folder);
  bool ok = true;
  if (!file) {
    r.problems().add(r.path_of("file") + ": required (an OBJ, PLY, glTF or other mesh file, relative to the scene file)");
    ok = false;
  } else {
    h.file = std::filesystem::path(*file).is_absolute() ? std::filesystem::path(*file) : base_directory / *file;
    try {
      io::MeshReadOptions options;
      options.confine_references = !h.allow_references_outside_folder;
      h.mesh = io::read_mesh_file(h.file, options);
    } catch (const std::exception& e) {
      r.problems().add(r.path_of("file") + " = " + show(Json(*file)) + ": cannot be read as a mesh: " + printable(e.what()));
      ok = false;
    }
  }
  r.finish();
  if (!ok) return std::nullopt;
  return h;
}

}  // namespace eyeray::scene::sections
