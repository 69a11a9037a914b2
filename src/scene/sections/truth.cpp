// Scene section `truth` (docs/scene-format.md#truth): how densely the ground truth samples the
// contours, the lid margins and the pupil's area (its tolerance, and the grid of its fallback); the defaults are truth::Options'.
#include <string>
#include <utility>

#include "sections.hpp"

namespace eyeray::scene::sections {

truth::Options parse_truth(ObjectReader r) {
  const truth::Options defaults;
  truth::Options t;
  t.pupil_contour_points = r.integer("pupil_contour_points", defaults.pupil_contour_points, 8, 100000);
  // The iris and limbus contours can be switched off with 0 (for speed).
  const std::string off_or_range = "an integer, 0 (off) or in [8, 100000]";
  t.iris_contour_points = r.integer("iris_contour_points", defaults.iris_contour_points, 0, 100000, off_or_range);
  t.limbus_contour_points = r.integer("limbus_contour_points", defaults.limbus_contour_points, 0, 100000, off_or_range);
  for (const auto& [key, value] : {std::pair{"iris_contour_points", t.iris_contour_points},
                                   std::pair{"limbus_contour_points", t.limbus_contour_points}}) {
    if (value > 0 && value < 8)
      r.problems().add(r.path_of(key) + " = " + std::to_string(value) + ": must be " + off_or_range);
  }
  t.eyelid_margin_points = r.integer("eyelid_margin_points", defaults.eyelid_margin_points, 2, 100000);
  t.pupil_area_tolerance = r.number("pupil_area_tolerance", defaults.pupil_area_tolerance, {1e-6, 0.1});
  t.pupil_area_rings =
      r.integer("pupil_area_rings", defaults.pupil_area_rings, 0, 4096, "an integer, 0 (off) or in [1, 4096]");
  t.pupil_area_sectors = r.integer("pupil_area_sectors", defaults.pupil_area_sectors, 3, 65536);
  const long long cells = static_cast<long long>(t.pupil_area_rings) * t.pupil_area_sectors;
  if (cells > 1000000)
    r.problems().add(r.path_of("pupil_area_rings") + " x pupil_area_sectors = " + std::to_string(cells) +
                     ": must be at most 1000000 cells");
  r.finish();
  return t;
}

}  // namespace eyeray::scene::sections
