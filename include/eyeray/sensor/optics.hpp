// The camera's optics and the pixels' charge overflow (issue 15, item 6; docs/sensor.md "The
// optics"): the lens point-spread function, integrated over each pixel, and blooming.
//   PSF = Airy pattern of the circular aperture at the working f-number N_w (intensity
//         [2 J1(v)/v]^2, v = pi r / (lambda N_w); its encircled energy 1 - J0(v)^2 - J1(v)^2:
//         M. Born & E. Wolf, Principles of Optics, 7th ed. 1999, sec. 8.5.2, eqs. (14), (20))
//         convolved with a Gaussian aberration blur of sigma_um, and with the pixel's box
//         (the kernel is the PSF integrated over each pixel's area), cut to a square whose
//         inscribed circle holds the requested encircled energy of the Airy pattern and the
//         Gaussian, and renormalised to sum 1.
//   blooming: charge above the full well leaves the pixel; a fraction spills equally to the 4
//         side neighbours, the rest is taken by the anti-blooming drain; repeated until no
//         pixel is above the full well.
// Both are deterministic and the same on any number of threads (no reduction whose order
// depends on how the work is split).
#pragma once

#include <cstddef>
#include <vector>

namespace eyeray::sensor {

/// The Airy pattern's encircled energy within v = pi r / (lambda N): 1 - J0(v)^2 - J1(v)^2.
double airy_encircled_energy(double v);
/// The smallest v at which airy_encircled_energy(v) reaches `fraction` (in (0, 1)).
double airy_v_for_encircled_energy(double fraction);

struct PsfSpec {
  double wavelength_um = 0.85;
  double working_f_number = 2.8;     ///< N_w = N (1 + m)
  double pixel_pitch_um = 3.0;       ///< square pixels of 100 % fill factor
  double aberration_sigma_um = 0.0;  ///< the Gaussian's sigma (0: none)
  bool diffraction = true;           ///< false: no Airy pattern (the Gaussian and the pixel only)
  /// The support holds at least this much of the Airy pattern's and the Gaussian's energy
  /// (each: the radii add in quadrature), up to `max_radius_px`.
  double encircled_energy = 0.99;
  int max_radius_px = 50;
};

/// The pixel-integrated PSF: (2 radius + 1)^2 weights, row-major, centred, summing to 1.
struct PsfKernel {
  int radius_px = 0;
  std::vector<double> weights;
  /// The continuous PSF's energy on the kernel's square before the renormalisation (1 minus
  /// what the truncation lost).
  double captured_energy = 1.0;
  int size() const { return 2 * radius_px + 1; }
  double at(int dx, int dy) const {
    return weights[static_cast<std::size_t>(dy + radius_px) * size() + (dx + radius_px)];
  }
};

/// The kernel for `spec` (std::invalid_argument for a non-positive pitch, wavelength or
/// f-number, a negative sigma or an energy outside (0, 1)).
PsfKernel make_psf_kernel(const PsfSpec& spec);

/// `image` (width x height, row-major) convolved with the kernel, clamp-to-edge (the pixels
/// beyond the edge repeat the edge's). Each output pixel sums its taps in one fixed order.
std::vector<double> convolve(const std::vector<double>& image, int width, int height, const PsfKernel& kernel);

struct BloomReport {
  double drained_e = 0.0;  ///< taken by the drain, or spilled off the sensor's edge
  int sweeps = 0;          ///< rounds of spilling
  std::size_t overflowing_pixels = 0;  ///< pixels above the full well before blooming
};

/// Blooming in place: while a pixel holds more than `full_well_e`, its excess leaves it;
/// `spill_fraction` of the excess goes to its 4 side neighbours in equal parts (a share
/// beyond the sensor's edge is lost), the rest drains. After it, no pixel is above the full
/// well, and the charge before = the charge after + drained_e.
BloomReport bloom(std::vector<double>& charge_e, int width, int height, double full_well_e, double spill_fraction);

}  // namespace eyeray::sensor
