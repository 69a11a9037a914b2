// Scene section `sensor` (docs/sensor.md; EMVA Standard 1288): a preset's parameters, each key
// overriding it, and the auto-exposure; the defaults are the preset's (sensor::sensor_preset).
#include "sections.hpp"

namespace eyeray::scene::sections {

namespace {
constexpr Range exposure_range_ms{1e-3, 1e5};
}  // namespace

sensor::SensorParameters parse_sensor(ObjectReader r) {
  const auto names = sensor::sensor_preset_names();
  const std::string preset = r.choice("preset", sensor::SensorParameters{}.preset, names);
  sensor::SensorParameters p = sensor::sensor_preset(preset).value_or(sensor::SensorParameters{});
  // Exposures from 1 us (the shortest of global-shutter sensors) up.
  p.exposure_ms = r.number("exposure_ms", p.exposure_ms, exposure_range_ms);
  p.adc_bits = r.integer("adc_bits", p.adc_bits, 8, 16);  // first: auto-exposure's default target is a quarter of its range
  if (r.has("auto_exposure")) {
    ObjectReader a = r.object("auto_exposure");
    p.auto_exposure_target_dn = a.number("target_dn", 0.25 * ((1 << p.adc_bits) - 1), {1.0, 65535.0});
    p.auto_exposure_min_ms = a.number("min_ms", p.auto_exposure_min_ms, exposure_range_ms);
    p.auto_exposure_max_ms = a.number("max_ms", p.auto_exposure_max_ms, exposure_range_ms);
    if (!(p.auto_exposure_min_ms < p.auto_exposure_max_ms))
      a.problems().add(a.path_of("min_ms") + " = " + show_number(p.auto_exposure_min_ms) + ": must be below max_ms (" +
                       show_number(p.auto_exposure_max_ms) + ")");
    a.finish();
  }
  p.wavelength_nm = r.number("wavelength_nm", p.wavelength_nm, {380.0, 1100.0});
  // Efficiencies of real parts (a sensor's QE in the near infrared, a lens's transmittance)
  // are percents, not fractions of a percent.
  p.quantum_efficiency = r.number("quantum_efficiency", p.quantum_efficiency, {1e-3, 1.0});
  p.lens_transmittance = r.number("lens_transmittance", p.lens_transmittance, {0.01, 1.0});
  // 0: the camera's pitch; else at least 0.1 um, as camera.pixel_pitch_um.
  if (const Json* pitch = r.get("pixel_pitch_um")) {
    const bool ok = pitch->is_number() && (pitch->get<double>() == 0.0 ||
                                           (pitch->get<double>() >= 0.1 && pitch->get<double>() <= 100.0));
    if (ok) p.pixel_pitch_um = pitch->get<double>();
    else r.problems().add(r.path_of("pixel_pitch_um") + " = " + show(*pitch) + ": must be 0 (the camera's) or in [0.1, 100]");
  }
  p.dark_current_e_per_s = r.number("dark_current_e_per_s", p.dark_current_e_per_s, {0.0, 1e7});
  p.read_noise_e = r.number("read_noise_e", p.read_noise_e, {0.0, 1e4});
  p.dsnu_e = r.number("dsnu_e", p.dsnu_e, {0.0, 1e4});
  p.prnu = r.number("prnu", p.prnu, {0.0, 0.5});
  p.row_noise_e = r.number("row_noise_e", p.row_noise_e, {0.0, 1e4});
  p.full_well_e = r.number("full_well_e", p.full_well_e, {1.0, 1e8});
  // At least 1e-4 DN/e-: the largest full well (1e8 e-) still spans 1e4 DN.
  p.gain_dn_per_e = r.number("gain_dn_per_e", p.gain_dn_per_e, {1e-4, 1e3});
  p.black_level_dn = r.number("black_level_dn", p.black_level_dn, {0.0, static_cast<double>((1 << p.adc_bits) - 2)});
  p.vignetting = r.boolean("vignetting", p.vignetting);
  p.camera_seed = static_cast<std::uint64_t>(r.integer("camera_seed", static_cast<int>(p.camera_seed), 0, 2147483647));
  p.noise_seed = static_cast<std::uint64_t>(r.integer("noise_seed", static_cast<int>(p.noise_seed), 0, 2147483647));
  // The optics (docs/sensor.md "The optics"): the lens PSF and blooming.
  {
    ObjectReader psf = r.object("psf");
    p.psf_enabled = psf.boolean("enabled", p.psf_enabled);
    // Up to 50 um: ten times the blur of the poorest small lens, and the kernel's 50 px reach.
    p.psf_aberration_sigma_um = psf.number("aberration_sigma_um", p.psf_aberration_sigma_um, {0.0, 50.0});
    // From 90 % (the first rings) to 99.9 % (the Airy pattern's tail falls as 1 / r^3).
    p.psf_encircled_energy = psf.number("encircled_energy", p.psf_encircled_energy, {0.9, 0.999});
    psf.finish();
  }
  // Below 1: some of the excess always drains (at 1 it would bloom without end).
  p.bloom_fraction = r.number("bloom_fraction", p.bloom_fraction, {0.0, 1.0, false, true});
  r.finish();
  return p;
}

}  // namespace eyeray::scene::sections
