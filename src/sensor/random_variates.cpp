// Normal and Poisson variates (see random_variates.hpp).
#include "eyeray/sensor/random_variates.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "eyeray/core/math.hpp"

namespace eyeray::sensor {

double standard_normal(core::Pcg32& rng) {
  return normal_quantile((rng.next_uint() + 0.5) * 0x1.0p-32);  // in (0, 1), never 0 or 1
}

double normal_quantile(double p) {
  // The inverse of the normal CDF (P. J. Acklam's rational approximation, relative error
  // below 1.2e-9): a rational function over the central 95 %, of sqrt(-2 log p) in the tails.
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                 1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                 6.680131188771972e+01, -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                 -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                 3.754408661907416e+00};
  constexpr double low = 0.02425;
  if (p < low || p > 1.0 - low) {
    const double q = std::sqrt(-2.0 * std::log(p < low ? p : 1.0 - p));
    const double x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
                     ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    return p < low ? x : -x;
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

std::uint64_t poisson(double mean, core::Pcg32& rng) {
  if (!(mean > 0.0)) return 0;
  if (!(mean <= 0x1.0p52))
    throw std::invalid_argument("poisson: the mean must be finite and at most 2^52 (got " + std::to_string(mean) + ")");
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
  // PTRS: a transformed-rejection proposal, an easy acceptance region (most samples), the
  // exact test (its constants only then).
  const double slam = std::sqrt(mean);
  const double b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  const double vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double u = rng.next_double() - 0.5, v = rng.next_double();
    const double us = 0.5 - std::abs(u);
    const double k = std::floor((2.0 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= vr) return static_cast<std::uint64_t>(k);
    if (k < 0.0 || (us < 0.013 && v > us)) continue;
    const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <= -mean + k * std::log(mean) - std::lgamma(k + 1.0))
      return static_cast<std::uint64_t>(k);
  }
}

}  // namespace eyeray::sensor
