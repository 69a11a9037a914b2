// The camera's sensor (issue 5): the EMVA 1288 linear camera model (EMVA Standard 1288,
// release 4.0 "Linear", 2021, sec. 2) applied to the rendered radiance, with the radiometric
// chain from scene radiance to photons spelled out (docs/sensor.md):
//   image-plane irradiance  E = pi tau L cos^4(theta) / (4 N_w^2)   (the camera equation;
//                           N_w = N (1 + m) the working f-number at magnification m, cos^4
//                           the natural vignetting at field angle theta)
//   photons per pixel       mu_p = E A t_exp lambda / (h c)
//   electrons               mu_e = eta mu_p (1 + prnu_ij)
//   dark electrons          mu_d = I_dark t_exp;  the charge ~ Poisson(mu_e + mu_d) + dsnu_ij
//   signal (e-)             min(e + d + read noise + row noise (normal), full well)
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

namespace eyeray::sensor {

struct SensorParameters {
  std::string preset = "machine_vision_nir";  ///< what the defaults came from
  double exposure_ms = 4.0;
  /// Auto-exposure: the exposure (within [min, max]) whose mean noise-free signal is this many
  /// digital numbers above the black level; nullopt: exposure_ms as given. A scene's
  /// sensor.auto_exposure without target_dn: a quarter of the ADC's range, 0.25 (2^adc_bits - 1)
  /// (derived from adc_bits by the parser).
  std::optional<double> auto_exposure_target_dn;
  double auto_exposure_min_ms = 0.01, auto_exposure_max_ms = 100.0;
  double wavelength_nm = 850.0;
  double quantum_efficiency = 0.35;     ///< eta at the wavelength
  double lens_transmittance = 0.9;      ///< tau
  double pixel_pitch_um = 0.0;          ///< 0: the camera's (focal length / fx)
  double dark_current_e_per_s = 5.0;
  double read_noise_e = 7.0;            ///< the read chain's temporal noise
  double dsnu_e = 1.5;                  ///< sigma of the dark signal non-uniformity
  double prnu = 0.005;                  ///< sigma of the photo-response non-uniformity (fraction)
  double row_noise_e = 0.7;             ///< sigma of a row's offset, per frame (line noise)
  double full_well_e = 32000.0;
  double gain_dn_per_e = 0.125;         ///< K, the overall system gain
  double black_level_dn = 64.0;
  int adc_bits = 12;
  bool vignetting = true;               ///< cos^4 natural vignetting
  std::uint64_t camera_seed = 1;        ///< the fixed patterns (one camera)
  std::uint64_t noise_seed = 1;         ///< the temporal noise (with the image index)
};

/// The presets' parameters, by name ("machine_vision_nir", "webcam_nir"); nullopt for an
/// unknown name. Exposure and seeds are left at their defaults.
std::optional<SensorParameters> sensor_preset(const std::string& name);
/// The presets' names, for messages.
std::vector<std::string> sensor_preset_names();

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
  /// The noise-free mean digital number of a pixel (clipped at saturation).
  double mean_dn(double radiance, int x, int y, double exposure_ms) const;
  /// The exposure (ms) of auto-exposure for this radiance image: bisection on the mean
  /// noise-free signal above black over the image towards the target, within the allowed
  /// range.
  double auto_exposure_ms(const std::vector<float>& radiance) const;

 private:
  SensorParameters params_;
  int width_ = 0, height_ = 0;
  double pitch_um_ = 0.0;
  std::vector<double> photons_per_radiance_;  // at exposure_ms
  std::vector<float> prnu_, dsnu_;
};

}  // namespace eyeray::sensor
