// The camera's sensor (issue 5): the EMVA 1288 linear camera model (EMVA Standard 1288,
// release 4.0 "Linear", 2021, sec. 2) applied to the rendered radiance, with the radiometric
// chain from scene radiance to photons spelled out (docs/sensor.md):
//   image-plane irradiance  E = pi tau L cos^4(theta) / (4 N_w^2)   (the camera equation;
//                           N_w = N (1 + m) the working f-number at magnification m, cos^4
//                           the natural vignetting at field angle theta)
//   photons per pixel       mu_p = E A t_exp lambda / (h c)
//   electrons               mu_e = eta mu_p (1 + prnu_ij)
//   dark electrons          mu_d = I_dark t_exp;  the charge ~ Poisson(mu_e + mu_d) + dsnu_ij
//   the lens PSF            the image-plane irradiance (photons) convolved with the pixel-
//                           integrated PSF (optics.hpp), before the electrons and the noise
//   blooming                charge above the full well spills to the neighbours or drains
//   signal (e-)             full well for a full pixel, else min(charge + read noise + row
//                           noise (normal), full well)
//   digital number          y = clamp(round(K signal + black), 0, 2^bits - 1)
// so that var(y) = K^2 (sigma_d^2 + mu_e) + sigma_q^2 and mu_y = K (mu_e + mu_d + dsnu) + black,
// EMVA 1288's eqs. (6) and (9). The fixed patterns (PRNU, DSNU) are drawn from the camera's
// seed, once per sensor, the same in every frame; the temporal noise (shot, dark shot, read,
// row) from the noise seed and the image index, one stream per pixel (and per row), so a
// frame's noise can be re-drawn without rendering again, and is the same on any number of
// threads.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "eyeray/model/camera.hpp"
#include "eyeray/sensor/optics.hpp"
#include "eyeray/sensor/sensor_parameters.hpp"

namespace eyeray::sensor {

class Sensor {
 public:
  /// Throws std::invalid_argument when the pixel pitch is unknown (pixel_pitch_um 0 and a
  /// camera without a physical focal length) or the camera has no f-number (a pinhole has no
  /// aperture to collect light through).
  Sensor(const SensorParameters& params, const model::Camera& camera);
  const SensorParameters& parameters() const { return params_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double pixel_pitch_um() const { return pitch_um_; }
  /// N_w = N (1 + m), the working f-number at the focus distance's magnification m.
  double working_f_number() const { return working_f_number_; }
  /// The pixel-integrated PSF (a single tap of 1 when psf_enabled is false).
  const PsfKernel& psf() const { return psf_; }
  /// Mean photons per pixel and unit radiance (1 mW / (sr mm^2)) at exposure_ms, without
  /// PRNU: the radiometric chain's factor for pixel (x, y).
  double photons_per_radiance(int x, int y) const { return photons_per_radiance_[static_cast<std::size_t>(y) * width_ + x]; }
  /// The fixed patterns: PRNU (relative gain - 1) and DSNU (e-), per pixel.
  const std::vector<float>& prnu_pattern() const { return prnu_; }
  const std::vector<float>& dsnu_pattern() const { return dsnu_; }
  /// The largest digital number (2^bits - 1) and the saturation value, min(that,
  /// round(K full well + black)).
  int max_dn() const { return (1 << params_.adc_bits) - 1; }
  double saturation_dn() const;

  /// The frame's digital numbers for a radiance image (mW / (sr mm^2), width x height), at
  /// `exposure_ms`, with the temporal noise of frame `image_index`.
  std::vector<std::uint16_t> expose(const std::vector<float>& radiance, double exposure_ms, std::uint64_t image_index) const;
  /// The noise-free mean digital number of a pixel (clipped at saturation) in a field of
  /// uniform radiance (which the PSF leaves as it is; no blooming).
  double mean_dn(double radiance, int x, int y, double exposure_ms) const;
  /// The mean photons per pixel of a radiance image at exposure_ms, after the PSF (radiance
  /// below 0 or not a number counts as 0; means are capped far above saturation).
  std::vector<double> mean_photons(const std::vector<float>& radiance) const;
  /// The exposure (ms) of auto-exposure for this radiance image: bisection on the mean
  /// noise-free signal above black over the image (after the PSF, without blooming) towards
  /// the target, within the allowed range.
  double auto_exposure_ms(const std::vector<float>& radiance) const;

 private:
  SensorParameters params_;
  int width_ = 0, height_ = 0;
  double pitch_um_ = 0.0;
  double working_f_number_ = 0.0;
  PsfKernel psf_;
  std::vector<double> photons_per_radiance_;  // at exposure_ms
  std::vector<float> prnu_, dsnu_;
  double photon_cap_ = 0.0;  // the largest mean photons per pixel before the PSF
  /// The noise-free mean DN of pixel k for `photons` at exposure_ms, at `exposure_ms`.
  double mean_dn_of_photons(double photons, std::size_t k, double exposure_ms) const;
};

}  // namespace eyeray::sensor
