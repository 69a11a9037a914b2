// Statistical helpers shared by the tests: the chi-square goodness-of-fit p-value (Pearson,
// bins with expected counts below 5 pooled) through the regularised upper incomplete gamma
// function; the one-sample Kolmogorov-Smirnov test (Numerical Recipes 14.3), also for
// distributions with atoms (the statistic taken on both sides of every jump, which keeps
// the continuous p-value conservative).
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace eyeray::test_statistics {

// Regularised upper incomplete gamma Q(a, x) (series / continued fraction, Numerical
// Recipes 6.2): the chi-square p-value is Q(dof / 2, chi2 / 2).
inline double gamma_q(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double gln = std::lgamma(a);
  if (x < a + 1.0) {
    double sum = 1.0 / a, del = sum, ap = a;
    for (int n = 0; n < 10000; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::abs(del) < std::abs(sum) * 1e-15) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
  }
  double b = x + 1.0 - a, c = 1.0 / 1e-300, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::abs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}

/// Pearson's test of observed counts against expected probabilities; bins with expected
/// count below 5 are pooled. Returns the p-value.
inline double chi_square_p(const std::vector<double>& observed, const std::vector<double>& probability,
                    double total) {
  double chi2 = 0.0, pooled_o = 0.0, pooled_e = 0.0;
  int dof = -1;
  for (std::size_t i = 0; i < observed.size(); ++i) {
    const double e = probability[i] * total;
    if (e < 5.0) {
      pooled_o += observed[i];
      pooled_e += e;
      continue;
    }
    chi2 += (observed[i] - e) * (observed[i] - e) / e;
    ++dof;
  }
  if (pooled_e >= 5.0) {
    chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
    ++dof;
  } else if (pooled_o > 0.0 && pooled_e == 0.0) {
    return 0.0;  // samples where the density is zero
  }
  return gamma_q(0.5 * dof, 0.5 * chi2);
}

/// The Kolmogorov distribution's tail Q_KS(lambda) = 2 sum (-1)^(j-1) exp(-2 j^2 lambda^2).
inline double kolmogorov_q(double lambda) {
  if (lambda < 0.2) return 1.0;
  double sum = 0.0, sign = 1.0;
  for (int j = 1; j <= 100; ++j) {
    const double term = sign * std::exp(-2.0 * j * j * lambda * lambda);
    sum += term;
    if (std::abs(term) < 1e-12 * std::abs(sum)) break;
    sign = -sign;
  }
  return std::clamp(2.0 * sum, 0.0, 1.0);
}

/// The one-sample KS p-value of `samples` against the distribution function `cdf` (right-
/// continuous, P(X <= x)) and its left limit `cdf_below` (P(X < x); the same function for a
/// continuous distribution). D is the largest gap between the empirical and the model
/// distribution on either side of every sample value; p by Stephens' approximation.
inline double ks_p(std::vector<double> samples, const std::function<double(double)>& cdf,
                   const std::function<double(double)>& cdf_below) {
  std::sort(samples.begin(), samples.end());
  const double n = static_cast<double>(samples.size());
  double d = 0.0;
  for (std::size_t i = 0; i < samples.size();) {
    std::size_t j = i;
    while (j < samples.size() && samples[j] == samples[i]) ++j;  // ties: one jump
    d = std::max({d, std::abs(j / n - cdf(samples[i])), std::abs(i / n - cdf_below(samples[i]))});
    i = j;
  }
  const double root_n = std::sqrt(n);
  return kolmogorov_q((root_n + 0.12 + 0.11 / root_n) * d);
}

inline double ks_p(const std::vector<double>& samples, const std::function<double(double)>& cdf) {
  return ks_p(samples, cdf, cdf);
}

}  // namespace eyeray::test_statistics
