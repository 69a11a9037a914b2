// Normal and Poisson variates (see random_variates.hpp).
#include "eyeray/sensor/random_variates.hpp"

#include <cmath>

#include "eyeray/core/math.hpp"

namespace eyeray::sensor {

double standard_normal(core::Pcg32& rng) {
  // u1 in (0, 1]: never log(0).
  const double u1 = 1.0 - rng.next_double(), u2 = rng.next_double();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * core::pi * u2);
}

std::uint64_t poisson(double mean, core::Pcg32& rng) {
  if (!(mean > 0.0)) return 0;
  if (mean < 10.0) {
    // Multiply uniforms until the product falls below exp(-mean).
    const double limit = std::exp(-mean);
    std::uint64_t k = 0;
    double product = rng.next_double();
    while (product > limit) {
      ++k;
      product *= rng.next_double();
    }
    return k;
  }
  // PTRS: a transformed-rejection proposal, an easy acceptance region, the exact test.
  const double slam = std::sqrt(mean), loglam = std::log(mean);
  const double b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double u = rng.next_double() - 0.5, v = rng.next_double();
    const double us = 0.5 - std::abs(u);
    const double k = std::floor((2.0 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= vr) return static_cast<std::uint64_t>(k);
    if (k < 0.0 || (us < 0.013 && v > us)) continue;
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <= -mean + k * loglam - std::lgamma(k + 1.0))
      return static_cast<std::uint64_t>(k);
  }
}

}  // namespace eyeray::sensor
