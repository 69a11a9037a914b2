// Labels along the specular chain and stratified pixel coverage (see coverage.hpp).
#include "eyeray/render/coverage.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <stdexcept>

#include "eyeray/render/optics.hpp"

namespace eyeray::render {
namespace {

using core::Vec2;
using core::Mat2;
using core::Vec3;

}  // namespace

const char* label_name(Label label) {
  const auto i = static_cast<std::size_t>(label);
  return i < label_rows.size() ? label_rows[i].name : "unknown";
}

namespace {
/// The label of a ray that meets `hit` first (or through the cornea).
Label label_of(const SurfaceHit& hit) {
  const SurfaceRow& row = surface_row(hit.surface);
  return hit.mesh_part == model::MeshPart::lid_margin ? row.margin_label : row.label;
}
}  // namespace

ChainResult trace_chain(const RayTracer& tracer, double cornea_index, const Vec3& origin,
                        const Vec3& dir) {
  ChainResult out;
  const auto hit = tracer.intersect(origin, dir);
  if (!hit) return out;
  const SurfaceRow& row = surface_row(hit->surface);
  if (row.of_eye) out.eye = hit->eye_index;
  // Every surface but a dielectric (the cornea) labels the ray itself (the iris is not
  // reachable from outside).
  if (row.shading != Shading::dielectric) {
    out.label = label_of(*hit);
    return out;
  }
  // At the cornea from outside: the reflection (glint) and the refraction (what is seen).
  const Vec3 n = hit->normal;
  const Vec3 reflected = reflect(dir, n);
  const auto r = tracer.intersect(hit->point, reflected);
  if (r && surface_row(r->surface).shading == Shading::emitter) out.glint = true;
  const auto t = refract(dir, n, 1.0 / cornea_index);
  out.label = row.label;
  if (!t) return out;
  const auto inner = tracer.intersect(hit->point, *t);
  if (inner && surface_row(inner->surface).seen_through_cornea) out.label = label_of(*inner);
  return out;
}

CoverageImage render_coverage(const model::Camera& camera, const RayTracer& tracer,
                              double cornea_index, PixelRegion region, int samples_per_axis) {
  const auto& in = camera.intrinsics();
  if (samples_per_axis < 1 || samples_per_axis > 1024)
    throw std::invalid_argument("render_coverage: samples_per_axis must be in [1, 1024]");
  if (region.width <= 0 || region.height <= 0) region = {0, 0, in.width_px, in.height_px};
  CoverageImage img;
  img.region = region;
  img.samples_per_axis = samples_per_axis;
  const std::size_t count = static_cast<std::size_t>(region.width) * region.height;
  for (auto& c : img.coverage) c.assign(count, 0.0f);
  img.glint.assign(count, 0.0f);
  img.label.assign(count, 0);
  img.eye.assign(count, 0);
  const int s = samples_per_axis;
  const double weight = 1.0 / (s * s);
  const Vec3 origin = camera.position_world();
  tbb::parallel_for(tbb::blocked_range<int>(0, region.height), [&](const tbb::blocked_range<int>& rows) {
    for (int row = rows.begin(); row != rows.end(); ++row) {
      const int y = region.y0 + row;
      for (int col = 0; col < region.width; ++col) {
        const int x = region.x0 + col;
        std::array<double, label_count> sum{};
        std::array<int, 256> eye_samples{};
        double glint = 0.0;
        // The inverse at the pixel centre and its derivative start each stratum's Newton
        // iteration next to its root.
        const Vec2 centre(x, y);
        const auto m_centre = camera.pixel_to_normalized(centre);
        const Mat2 inverse_jacobian =
            m_centre ? Mat2(camera.pixel_jacobian(*m_centre).inverse()) : Mat2::Zero();
        for (int j = 0; j < s; ++j) {
          for (int i = 0; i < s; ++i) {
            // Stratum centres over the pixel's square [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
            const Vec2 p(x - 0.5 + (i + 0.5) / s, y - 0.5 + (j + 0.5) / s);
            const auto m = m_centre && inverse_jacobian.allFinite()
                               ? camera.pixel_to_normalized(p, *m_centre + inverse_jacobian * (p - centre))
                               : camera.pixel_to_normalized(p);
            if (!m) {
              sum[static_cast<int>(Label::background)] += weight;
              continue;
            }
            const Vec3 dir = camera.direction_to_world(Vec3(m->x(), m->y(), 1.0)).normalized();
            const ChainResult r = trace_chain(tracer, cornea_index, origin, dir);
            sum[static_cast<int>(r.label)] += weight;
            if (r.glint) glint += weight;
            if (r.eye >= 0 && r.eye < 255) ++eye_samples[r.eye];
          }
        }
        const std::size_t k = static_cast<std::size_t>(row) * region.width + col;
        int best = 0;
        for (int l = 0; l < label_count; ++l) {
          img.coverage[l][k] = static_cast<float>(sum[l]);
          if (sum[l] > sum[best]) best = l;
        }
        img.glint[k] = static_cast<float>(glint);
        int eye = -1;
        for (int e = 0; e < 255; ++e)
          if (eye_samples[e] > 0 && (eye < 0 || eye_samples[e] > eye_samples[eye])) eye = e;
        img.label[k] = static_cast<std::uint8_t>(glint >= 0.5 ? static_cast<int>(Label::glint) : best);
        // The eye only where the label is one of the eye's.
        if (!label_rows[img.label[k]].of_eye) eye = -1;
        img.eye[k] = static_cast<std::uint8_t>(eye + 1);
      }
    }
  });
  return img;
}

}  // namespace eyeray::render
