// The camera sensor's inert parameters (scene file section `sensor`) and its presets; the
// model they drive (EMVA 1288): sensor.hpp and docs/sensor.md.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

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
  // The optics and the charge overflow (optics.hpp; docs/sensor.md "The optics"), the same for
  // both presets.
  bool psf_enabled = true;               ///< the lens PSF (diffraction, aberration, pixel box)
  /// sigma of the Gaussian aberration blur: a small M12 lens matched to 3 um pixels (50 %
  /// contrast at half their Nyquist frequency) at f/2 and 850 nm (docs/sensor.md)
  double psf_aberration_sigma_um = 2.0;
  double psf_encircled_energy = 0.99;    ///< the kernel's support holds this much of the PSF
  /// The fraction of the charge above the full well that spills to the 4 neighbours (the rest
  /// drains): blooming starts at ~100x overexposure, as measured on a CMOS sensor (docs).
  double bloom_fraction = 0.04;
};

/// The presets' parameters, by name ("machine_vision_nir", "webcam_nir"); nullopt for an
/// unknown name. Exposure and seeds are left at their defaults.
std::optional<SensorParameters> sensor_preset(const std::string& name);
/// The presets' names, for messages.
std::vector<std::string> sensor_preset_names();

}  // namespace eyeray::sensor
