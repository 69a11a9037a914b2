// The lens PSF integrated over the pixels, its clamp-to-edge convolution, and blooming (see
// optics.hpp and docs/sensor.md "The optics"; the Airy pattern and its encircled energy:
// Born & Wolf, Principles of Optics, 7th ed., sec. 8.5.2).
#include "eyeray/sensor/optics.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eyeray::sensor {

namespace {

constexpr double pi = 3.14159265358979323846;

/// The Airy pattern's intensity relative to its peak, [2 J1(v)/v]^2.
double airy_intensity(double v) {
  if (v < 1e-6) return 1.0 - v * v / 4.0;  // 2 J1(v)/v = 1 - v^2/8 + ...
  const double a = 2.0 * std::cyl_bessel_j(1.0, v) / v;
  return a * a;
}

/// A pixel's share of a Gaussian of sigma centred at u: the integral over [(m - 1/2) p,
/// (m + 1/2) p].
double gaussian_in_pixel(int m, double u, double pitch, double sigma) {
  const double a = ((m - 0.5) * pitch - u) / sigma, b = ((m + 0.5) * pitch - u) / sigma;
  if (a > 9.0 || b < -9.0) return 0.0;  // beyond 9 sigma: below 1e-19
  return 0.5 * (std::erf(b / std::sqrt(2.0)) - std::erf(a / std::sqrt(2.0)));
}

}  // namespace

double airy_encircled_energy(double v) {
  if (v <= 0.0) return 0.0;
  const double j0 = std::cyl_bessel_j(0.0, v), j1 = std::cyl_bessel_j(1.0, v);
  return 1.0 - j0 * j0 - j1 * j1;
}

double airy_v_for_encircled_energy(double fraction) {
  if (!(fraction > 0.0 && fraction < 1.0)) throw std::invalid_argument("airy_v_for_encircled_energy: fraction not in (0, 1)");
  // EE grows monotonically (dEE/dv = 2 J1(v)^2 / v >= 0) and 1 - EE ~ 2 / (pi v): bracket, then
  // bisect.
  double lo = 0.0, hi = 1.0;
  while (airy_encircled_energy(hi) < fraction) {
    lo = hi;
    hi *= 2.0;
  }
  for (int i = 0; i < 100 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (airy_encircled_energy(mid) < fraction ? lo : hi) = mid;
  }
  return hi;
}

PsfKernel make_psf_kernel(const PsfSpec& s) {
  if (!(s.pixel_pitch_um > 0.0) || !(s.wavelength_um > 0.0) || !(s.working_f_number > 0.0) || !(s.aberration_sigma_um >= 0.0) ||
      !(s.encircled_energy > 0.0 && s.encircled_energy < 1.0) || s.max_radius_px < 0)
    throw std::invalid_argument("make_psf_kernel: a pitch, wavelength or f-number that is not positive, a negative sigma, "
                                "or an encircled energy outside (0, 1)");
  const double p = s.pixel_pitch_um, sigma = s.aberration_sigma_um;
  const double lambda_n = s.wavelength_um * s.working_f_number;
  // The radii that hold the energy: the Airy pattern's from its closed form, the Gaussian's
  // from 1 - exp(-r^2 / (2 sigma^2)); together in quadrature.
  const double r_airy = s.diffraction ? airy_v_for_encircled_energy(s.encircled_energy) * lambda_n / pi : 0.0;
  const double r_gauss = sigma * std::sqrt(-2.0 * std::log1p(-s.encircled_energy));
  const double r_um = std::hypot(r_airy, r_gauss);
  PsfKernel k;
  k.radius_px = static_cast<int>(std::min<double>(s.max_radius_px, std::ceil(r_um / p)));
  const int size = k.size();

  // The Airy pattern sampled at cell centres u_i (the midpoint rule) over the kernel's pixels
  // and the Gaussian's reach beyond them (the pattern outside adds to no tap): cells of width
  // h <= lambda N / 8 where the size allows, aligned with the pixels without a Gaussian (n_sub
  // cells per pixel). Without diffraction: one point at the centre.
  std::vector<double> u;      // cell centres (um)
  std::vector<int> cell_pixel;  // the pixel (offset) a cell lies in
  std::vector<double> a;      // the Airy pattern's energy per cell pair (i, j), row-major n x n
  if (s.diffraction) {
    const int reach = k.radius_px + (sigma > 0.0 ? static_cast<int>(std::min(1e4, std::ceil(9.0 * sigma / p))) : 0);
    const int pixels = 2 * reach + 1;
    // At most about 2000 cells a side; with a Gaussian the cells need not be aligned with the
    // pixels (its box integrals are exact at any point), and are then at most 2001.
    int n_sub = static_cast<int>(std::min(1e4, std::ceil(8.0 * p / lambda_n)));
    int n = 0;
    if (sigma > 0.0) {
      n = static_cast<int>(std::min<long long>(static_cast<long long>(pixels) * n_sub, 2001));
    } else {
      n_sub = std::clamp(n_sub, 1, std::max(1, 2000 / pixels));
      n = pixels * n_sub;
    }
    const double h = pixels * p / n;
    u.resize(n);
    cell_pixel.resize(n);
    for (int i = 0; i < n; ++i) {
      u[i] = (i - 0.5 * (n - 1)) * h;
      cell_pixel[i] = sigma > 0.0 ? 0 : i / n_sub - reach;  // (used only without a Gaussian)
    }
    // The intensity normalised to unit energy, pi / (4 (lambda N)^2) [2 J1(v)/v]^2, times the
    // cell's area; by symmetry only |u_i| >= |u_j| >= 0 are evaluated.
    const double scale = pi / (4.0 * lambda_n * lambda_n) * h * h;
    const int first = n / 2;  // the cells with u >= 0 (u = 0 itself when n is odd)
    const int half = n - first;
    std::vector<double> quarter(static_cast<std::size_t>(half) * half);
    for (int i = 0; i < half; ++i)
      for (int j = 0; j <= i; ++j) {
        const double v = pi * std::hypot(u[first + i], u[first + j]) / lambda_n;
        quarter[static_cast<std::size_t>(i) * half + j] = quarter[static_cast<std::size_t>(j) * half + i] = scale * airy_intensity(v);
      }
    auto folded = [&](int i) { return i >= first ? i - first : (n - 1 - i) - first; };
    a.resize(static_cast<std::size_t>(n) * n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) a[static_cast<std::size_t>(i) * n + j] = quarter[static_cast<std::size_t>(folded(i)) * half + folded(j)];
  } else {
    u = {0.0};
    cell_pixel = {0};
    a = {1.0};
  }
  const int n = static_cast<int>(u.size());
  // b(m, i): the share of a point at u_i that the Gaussian and the pixel box give to pixel
  // offset m (the box alone without a Gaussian: the cell's own pixel).
  std::vector<double> b(static_cast<std::size_t>(size) * n, 0.0);
  for (int m = -k.radius_px; m <= k.radius_px; ++m)
    for (int i = 0; i < n; ++i)
      b[static_cast<std::size_t>(m + k.radius_px) * n + i] =
          sigma > 0.0 ? gaussian_in_pixel(m, u[i], p, sigma) : (cell_pixel[i] == m ? 1.0 : 0.0);
  // The kernel K(mx, my) = sum_ij b(mx, i) a(i, j) b(my, j), as t = a b^T, then b t.
  std::vector<double> t(static_cast<std::size_t>(n) * size, 0.0);  // t(i, my)
  for (int i = 0; i < n; ++i)
    for (int my = 0; my < size; ++my) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) {
        const double bj = b[static_cast<std::size_t>(my) * n + j];
        if (bj != 0.0) sum += a[static_cast<std::size_t>(i) * n + j] * bj;
      }
      t[static_cast<std::size_t>(i) * size + my] = sum;
    }
  k.weights.assign(static_cast<std::size_t>(size) * size, 0.0);
  for (int mx = 0; mx < size; ++mx)
    for (int i = 0; i < n; ++i) {
      const double bi = b[static_cast<std::size_t>(mx) * n + i];
      if (bi == 0.0) continue;
      for (int my = 0; my < size; ++my) k.weights[static_cast<std::size_t>(my) * size + mx] += bi * t[static_cast<std::size_t>(i) * size + my];
    }
  double captured = 0.0;
  for (const double w : k.weights) captured += w;
  k.captured_energy = captured;
  for (double& w : k.weights) w /= captured;
  return k;
}

std::vector<double> convolve(const std::vector<double>& image, int width, int height, const PsfKernel& kernel) {
  if (width <= 0 || height <= 0 || image.size() != static_cast<std::size_t>(width) * height)
    throw std::invalid_argument("convolve: the image is not width x height");
  const int r = kernel.radius_px, size = kernel.size();
  if (r == 0) {
    std::vector<double> out(image);
    for (double& v : out) v *= kernel.weights[0];
    return out;
  }
  // The rows padded by r columns each side with their edge values (clamp-to-edge); rows beyond
  // the top and bottom are the edge rows.
  const int padded_width = width + 2 * r;
  std::vector<double> padded(static_cast<std::size_t>(padded_width) * height);
  for (int y = 0; y < height; ++y) {
    const double* src = image.data() + static_cast<std::size_t>(y) * width;
    double* dst = padded.data() + static_cast<std::size_t>(y) * padded_width;
    for (int x = 0; x < padded_width; ++x) dst[x] = src[std::clamp(x - r, 0, width - 1)];
  }
  std::vector<double> out(image.size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y) {
      double* o = out.data() + static_cast<std::size_t>(y) * width;
      // out(x, y) = sum over the taps (dx, dy) of K(dx, dy) in(x - dx, y - dy), each pixel's
      // taps summed in the order (dy, dx), whatever the rows' split.
      for (int dy = -r; dy <= r; ++dy) {
        const double* row = padded.data() + static_cast<std::size_t>(std::clamp(y - dy, 0, height - 1)) * padded_width;
        const double* w = kernel.weights.data() + static_cast<std::size_t>(dy + r) * size;
        for (int j = 0; j < size; ++j) {  // dx = j - r
          const double wk = w[j];
          if (wk == 0.0) continue;
          const double* src = row + (size - 1 - j);  // padded x + r - dx: the image's x - dx
          for (int x = 0; x < width; ++x) o[x] += wk * src[x];
        }
      }
    }
  });
  return out;
}

BloomReport bloom(std::vector<double>& charge_e, int width, int height, double full_well_e, double spill_fraction) {
  if (width <= 0 || height <= 0 || charge_e.size() != static_cast<std::size_t>(width) * height)
    throw std::invalid_argument("bloom: the image is not width x height");
  if (!(spill_fraction >= 0.0 && spill_fraction < 1.0)) throw std::invalid_argument("bloom: spill fraction not in [0, 1)");
  // A spill below this drains instead: the rounds end (each round's excess is at most the
  // spill fraction of the last's).
  constexpr double negligible_e = 1e-6;
  BloomReport report;
  std::vector<std::size_t> active, next;
  for (std::size_t k = 0; k < charge_e.size(); ++k)
    if (charge_e[k] > full_well_e) active.push_back(k);
  report.overflowing_pixels = active.size();
  std::vector<double> excess;
  const double share = 0.25 * spill_fraction;
  while (!active.empty()) {
    ++report.sweeps;
    excess.resize(active.size());
    for (std::size_t i = 0; i < active.size(); ++i) {
      excess[i] = charge_e[active[i]] - full_well_e;
      charge_e[active[i]] = full_well_e;
    }
    // In one fixed order (the pixels sorted, the neighbours left, right, up, down): the same
    // sums whatever the threads.
    next.clear();
    for (std::size_t i = 0; i < active.size(); ++i) {
      const double e = excess[i], spill = share * e;
      if (spill < negligible_e) {
        report.drained_e += e;
        continue;
      }
      report.drained_e += e - 4.0 * spill;
      const int x = static_cast<int>(active[i] % width), y = static_cast<int>(active[i] / width);
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int d = 0; d < 4; ++d) {
        if (nx[d] < 0 || nx[d] >= width || ny[d] < 0 || ny[d] >= height) {
          report.drained_e += spill;  // off the sensor's edge
          continue;
        }
        const std::size_t nk = static_cast<std::size_t>(ny[d]) * width + nx[d];
        charge_e[nk] += spill;
        if (charge_e[nk] > full_well_e) next.push_back(nk);
      }
    }
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    active.swap(next);
  }
  return report;
}

}  // namespace eyeray::sensor
