// A ball that contains part of a scene's geometry (world, mm): the ray tracer's bounds of
// its surfaces, and what the renderer's conservative pixel test (pixel_bundle_misses) reads.
#pragma once

#include "eyeray/core/math.hpp"

namespace eyeray::render {

struct BoundingBall {
  core::Vec3 centre;
  double radius;
};

}  // namespace eyeray::render
