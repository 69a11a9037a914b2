// Random variates for the sensor's noise, from a PCG32 stream: the standard normal
// (Box-Muller) and the Poisson distribution (Knuth's multiplication method below a mean of
// 10; Hormann's transformed rejection with squeeze, PTRS, above: W. Hormann, "The transformed
// rejection method for generating Poisson random variables", Insurance: Mathematics and
// Economics 12, 1993, as numpy implements it).
#pragma once

#include <cstdint>

#include "eyeray/core/rng.hpp"

namespace eyeray::sensor {

/// A standard normal variate (Box-Muller, the cosine branch; two uniforms per variate).
double standard_normal(core::Pcg32& rng);

/// A Poisson variate of mean `mean` (>= 0; 0 gives 0).
std::uint64_t poisson(double mean, core::Pcg32& rng);

}  // namespace eyeray::sensor
