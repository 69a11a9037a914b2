// Random variates for the sensor's noise, from a PCG32 stream: the standard normal (the
// inverse CDF by P. J. Acklam's rational approximation, one uniform per variate) and the
// Poisson distribution (Knuth's multiplication method below a mean of
// 10; Hormann's transformed rejection with squeeze, PTRS, above: W. Hormann, "The transformed
// rejection method for generating Poisson random variables", Insurance: Mathematics and
// Economics 12, 1993, as numpy implements it). Written here rather than taken from <random>:
// the standard library's distributions are implementation-defined, and eyeray's frames must
// be the same from the same seeds wherever they are drawn.
#pragma once

#include <cstdint>

#include "eyeray/core/rng.hpp"

namespace eyeray::sensor {

/// A standard normal variate (inverse CDF of one uniform).
double standard_normal(core::Pcg32& rng);
/// The standard normal's quantile at p in (0, 1) (Acklam's approximation, relative error
/// below 1.2e-9).
double normal_quantile(double p);

/// A Poisson variate of mean `mean` (>= 0; 0 gives 0; above 2^52, or not finite:
/// std::invalid_argument).
std::uint64_t poisson(double mean, core::Pcg32& rng);

}  // namespace eyeray::sensor
