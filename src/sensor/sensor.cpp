// The EMVA 1288 linear sensor model (see sensor.hpp and docs/sensor.md).
#include "eyeray/sensor/sensor.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "eyeray/core/rng.hpp"
#include "eyeray/sensor/random_variates.hpp"

namespace eyeray::sensor {

namespace {

constexpr double planck_J_s = 6.62607015e-34;
constexpr double light_speed_m_s = 299792458.0;
// Stream keys of the fixed patterns (the "image" index of their PCG32 streams), and the tag
// mixed into the noise seed so that the sensor's streams are never the renderer's (which
// are keyed by render.seed, image and pixel alike).
constexpr std::uint64_t prnu_stream = 0x50524e55ull, dsnu_stream = 0x44534e55ull;
constexpr std::uint64_t noise_tag = 0x53454e534f52ull;  // "SENSOR"

/// Digital numbers: rounded half up, clipped to the ADC's range (the one rounding of both the
/// frames and the saturation value).
double to_dn(double analog_dn, double top) { return std::clamp(std::floor(analog_dn + 0.5), 0.0, top); }

}  // namespace

std::vector<std::string> sensor_preset_names() { return {"machine_vision_nir", "webcam_nir"}; }

std::optional<SensorParameters> sensor_preset(const std::string& name) {
  SensorParameters p;
  p.preset = name;
  if (name == "machine_vision_nir") {
    // A global-shutter machine-vision CMOS with NIR-enhanced pixels, as EMVA 1288 datasheets
    // of that class give it: QE about 35 % at 850 nm, 32 ke- full well, 7 e- temporal dark
    // noise, 12-bit output at K = 0.125 DN/e- (4096 DN over 32 ke-).
    return p;  // the defaults
  }
  if (name == "webcam_nir") {
    // A consumer webcam's small rolling-shutter CMOS with its IR-cut filter removed: QE about
    // 12 % at 850 nm (silicon's response falls steeply there), 4.5 ke- full well, 3 e-
    // read noise but more dark current, non-uniformity and line noise, 8-bit output.
    p.quantum_efficiency = 0.12;
    p.lens_transmittance = 0.85;
    p.dark_current_e_per_s = 60.0;
    p.read_noise_e = 3.0;
    p.dsnu_e = 4.0;
    p.prnu = 0.015;
    p.row_noise_e = 2.0;
    p.full_well_e = 4500.0;
    p.gain_dn_per_e = 255.0 / 4500.0;
    p.black_level_dn = 8.0;
    p.adc_bits = 8;
    p.exposure_ms = 16.0;
    return p;
  }
  return std::nullopt;
}

Sensor::Sensor(const SensorParameters& params, const model::Camera& camera) : params_(params) {
  const auto& in = camera.intrinsics();
  const auto& cp = camera.parameters();
  width_ = in.width_px;
  height_ = in.height_px;
  if (params_.pixel_pitch_um > 0.0) {
    pitch_um_ = params_.pixel_pitch_um;
  } else if (cp.focal_length_mm > 0.0) {
    // The pixel's sides f / fx and f / fy (not square when fx != fy); its area's root.
    pitch_um_ = 1e3 * cp.focal_length_mm / std::sqrt(in.fx_px * in.fy_px);
  } else {
    throw std::invalid_argument("sensor: the pixel pitch is unknown (give sensor.pixel_pitch_um, or the camera's focal length)");
  }
  if (!(cp.f_number > 0.0))
    throw std::invalid_argument("sensor: the camera has no f-number (a pinhole collects no light; set camera.f_number)");
  // The working f-number at the focus distance's magnification m = f / (s - f).
  double magnification = 0.0;
  if (cp.focal_length_mm > 0.0 && cp.focus_distance_mm > cp.focal_length_mm)
    magnification = cp.focal_length_mm / (cp.focus_distance_mm - cp.focal_length_mm);
  const double n_working = cp.f_number * (1.0 + magnification);
  working_f_number_ = n_working;
  if (params_.psf_enabled) {
    PsfSpec spec;
    spec.wavelength_um = 1e-3 * params_.wavelength_nm;
    spec.working_f_number = n_working;
    spec.pixel_pitch_um = pitch_um_;
    spec.aberration_sigma_um = params_.psf_aberration_sigma_um;
    spec.encircled_energy = params_.psf_encircled_energy;
    psf_ = make_psf_kernel(spec);
  } else {
    psf_.weights = {1.0};
  }
  // Means far beyond saturation need no exact draw: the electrons are capped at 10^4 full
  // wells + 10^6 (blooming spreads at most a few percent of them; a Poisson mean stays exact in
  // doubles), and so are the photons before the PSF (infinite radiance stays finite).
  photon_cap_ = (1e4 * params_.full_well_e + 1e6) / params_.quantum_efficiency;
  // Photons per pixel per unit radiance at the axis: E = pi tau L / (4 N_w^2) in mW / mm^2
  // for L in mW / (sr mm^2); times the pixel's area (mm^2) and the exposure (s), in J after
  // 1e-3; over the photon's energy h c / lambda.
  const double area_mm2 = (1e-3 * pitch_um_) * (1e-3 * pitch_um_);
  const double photon_J = planck_J_s * light_speed_m_s / (1e-9 * params_.wavelength_nm);
  const double on_axis = core::pi * params_.lens_transmittance / (4.0 * n_working * n_working) * area_mm2 *
                         (1e-3 * params_.exposure_ms) * 1e-3 / photon_J;
  photons_per_radiance_.assign(static_cast<std::size_t>(width_) * height_, on_axis);
  prnu_.assign(photons_per_radiance_.size(), 0.0f);
  dsnu_.assign(photons_per_radiance_.size(), 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, height_), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < width_; ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * width_ + x;
        if (params_.vignetting) {
          // cos^4 of the field angle of the pixel's centre, and the distortion's change of the
          // pixel's solid angle (the ideal lens's area fx fy per unit of normalised
          // coordinates over the distorted one's, |det J|).
          const auto m = camera.pixel_to_normalized({double(x), double(y)});
          if (!m) {
            photons_per_radiance_[k] = 0.0;
          } else {
            const double cos2 = 1.0 / (1.0 + m->squaredNorm());
            const double area_ratio = in.fx_px * in.fy_px / std::abs(camera.pixel_jacobian(*m).determinant());
            photons_per_radiance_[k] = on_axis * cos2 * cos2 * area_ratio;
          }
        }
        core::Pcg32 pr(params_.camera_seed, prnu_stream, k, 0), ds(params_.camera_seed, dsnu_stream, k, 0);
        prnu_[k] = static_cast<float>(params_.prnu * standard_normal(pr));
        dsnu_[k] = static_cast<float>(params_.dsnu_e * standard_normal(ds));
      }
  });
}

double Sensor::saturation_dn() const {
  return to_dn(params_.gain_dn_per_e * params_.full_well_e + params_.black_level_dn, max_dn());
}

double Sensor::mean_dn_of_photons(double photons, std::size_t k, double exposure_ms) const {
  const double scale = exposure_ms / params_.exposure_ms;
  const double electrons = params_.quantum_efficiency * photons * scale * (1.0 + prnu_[k]);
  const double dark = params_.dark_current_e_per_s * 1e-3 * exposure_ms + dsnu_[k];
  const double signal = std::min(params_.full_well_e, std::max(0.0, electrons) + dark);
  return std::clamp(params_.gain_dn_per_e * signal + params_.black_level_dn, 0.0, static_cast<double>(max_dn()));
}

double Sensor::mean_dn(double radiance, int x, int y, double exposure_ms) const {
  const std::size_t k = static_cast<std::size_t>(y) * width_ + x;
  return mean_dn_of_photons(photons_per_radiance_[k] * radiance, k, exposure_ms);
}

std::vector<double> Sensor::mean_photons(const std::vector<float>& radiance) const {
  if (radiance.size() != photons_per_radiance_.size())
    throw std::invalid_argument("Sensor: the radiance image is not the sensor's size");
  std::vector<double> photons(radiance.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, radiance.size()), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      // Radiance below 0 or not a number counts as 0.
      const double l = radiance[k] > 0.0f ? static_cast<double>(radiance[k]) : 0.0;
      photons[k] = std::min(photon_cap_, photons_per_radiance_[k] * l);
    }
  });
  if (psf_.radius_px == 0) return photons;
  return convolve(photons, width_, height_, psf_);
}

std::vector<std::uint16_t> Sensor::expose(const std::vector<float>& radiance, double exposure_ms,
                                          std::uint64_t image_index) const {
  if (radiance.size() != photons_per_radiance_.size())
    throw std::invalid_argument("Sensor::expose: the radiance image is not the sensor's size");
  // The image-plane irradiance as mean photons, after the PSF; then, in its place, the charge.
  std::vector<double> charge = mean_photons(radiance);
  std::vector<double> read_e(charge.size());
  const double scale = exposure_ms / params_.exposure_ms;
  const double dark_mean = params_.dark_current_e_per_s * 1e-3 * exposure_ms;
  const double mean_cap = 1e4 * params_.full_well_e + 1e6;
  const std::uint64_t noise_key = core::mix64(params_.noise_seed ^ noise_tag);
  tbb::parallel_for(tbb::blocked_range<int>(0, height_), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y)
      for (int x = 0; x < width_; ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * width_ + x;
        core::Pcg32 rng(noise_key, image_index, k, 0);
        const double mean_e = params_.quantum_efficiency * charge[k] * scale * (1.0 + prnu_[k]);
        // Photo-electrons and dark-current electrons, both Poisson: their sum is Poisson of
        // the summed means, drawn at once; the DSNU is the pixel's fixed offset on top.
        charge[k] = static_cast<double>(poisson(std::min(mean_cap, std::max(0.0, mean_e) + dark_mean), rng)) + dsnu_[k];
        read_e[k] = params_.read_noise_e * standard_normal(rng);
      }
  });
  // Charge above the full well spills to the neighbours or drains (one fixed order: the same
  // on any number of threads).
  bloom(charge, width_, height_, params_.full_well_e, params_.bloom_fraction);
  std::vector<std::uint16_t> dn(radiance.size());
  const double top = max_dn();
  tbb::parallel_for(tbb::blocked_range<int>(0, height_), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y) {
      // The row's offset, this frame (its own stream: sample 1 of the row's key).
      core::Pcg32 row_rng(noise_key, image_index, static_cast<std::uint64_t>(y), 1);
      const double row_offset = params_.row_noise_e * standard_normal(row_rng);
      for (int x = 0; x < width_; ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * width_ + x;
        // A full pixel reads as the full well; below, the read chain saturates at the full
        // well's signal, and the noise may take the signal under the black level (the ADC
        // clips at 0).
        const double signal = charge[k] >= params_.full_well_e ? params_.full_well_e
                                                               : std::min(charge[k] + read_e[k] + row_offset, params_.full_well_e);
        dn[k] = static_cast<std::uint16_t>(to_dn(params_.gain_dn_per_e * signal + params_.black_level_dn, top));
      }
    }
  });
  return dn;
}

double Sensor::auto_exposure_ms(const std::vector<float>& radiance) const {
  if (radiance.size() != photons_per_radiance_.size())
    throw std::invalid_argument("Sensor::auto_exposure_ms: the radiance image is not the sensor's size");
  if (!params_.auto_exposure_target_dn) return params_.exposure_ms;
  const double target = *params_.auto_exposure_target_dn;
  const std::vector<double> photons = mean_photons(radiance);
  auto level = [&](double t) {
    double sum = 0.0;
    for (std::size_t k = 0; k < photons.size(); ++k) sum += mean_dn_of_photons(photons[k], k, t) - params_.black_level_dn;
    return sum / static_cast<double>(photons.size());
  };
  double lo = params_.auto_exposure_min_ms, hi = params_.auto_exposure_max_ms;
  if (level(lo) >= target) return lo;
  if (level(hi) <= target) return hi;
  // The mean level grows monotonically with the exposure: bisection in log t.
  for (int i = 0; i < 48; ++i) {
    const double mid = std::sqrt(lo * hi);
    (level(mid) < target ? lo : hi) = mid;
  }
  return std::sqrt(lo * hi);
}

}  // namespace eyeray::sensor
