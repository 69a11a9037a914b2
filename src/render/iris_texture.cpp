// Procedural iris texture (see iris_texture.hpp). Value noise from hashed lattice values with
// smoothstep interpolation, periodic in angle so that the texture closes around the iris.
#include "eyeray/render/iris_texture.hpp"

#include <cmath>

#include "eyeray/core/math.hpp"
#include "eyeray/core/rng.hpp"

namespace eyeray::render {
namespace {

double lattice(std::uint64_t seed, int octave, long long i, long long j) {
  const std::uint64_t h = core::mix64(seed ^ core::mix64(static_cast<std::uint64_t>(octave) * 0x9e37u +
                                                        core::mix64(static_cast<std::uint64_t>(i) * 0x632be59bd9b4e019ull +
                                                                    static_cast<std::uint64_t>(j))));
  return (h >> 11) * 0x1.0p-53;  // uniform in [0, 1)
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

}  // namespace

ProceduralIris::ProceduralIris(IrisPreset preset, std::uint64_t seed, double pigment_contrast)
    : preset_(preset), seed_(seed), pigment_contrast_(pigment_contrast) {
  // Light irises show deep crypts and strong fibres; dark ones a flatter, finer stroma.
  fibre_contrast_ = preset == IrisPreset::light ? 0.45 : 0.25;
  collarette_s_ = 0.3;
  collarette_contrast_ = preset == IrisPreset::light ? 0.35 : 0.2;
  core::Pcg32 rng(seed, 0x1715, 0, 0);
  const int count = preset == IrisPreset::light ? 18 : 8;
  for (int i = 0; i < count; ++i) {
    Crypt c;
    c.s = collarette_s_ + 0.05 + 0.35 * rng.next_double();
    c.phi = 2.0 * core::pi * rng.next_double();
    c.half_width_s = 0.05 + 0.08 * rng.next_double();
    c.half_width_phi = 0.08 + 0.14 * rng.next_double();
    c.depth = (preset == IrisPreset::light ? 0.5 : 0.3) * (0.5 + 0.5 * rng.next_double());
    crypts_.push_back(c);
  }
  // Normalise to mean 1 over the (s, phi) square (midpoint rule, 128 x 1024).
  double sum = 0.0;
  constexpr int ns = 128, nphi = 1024;
  for (int i = 0; i < ns; ++i)
    for (int j = 0; j < nphi; ++j) sum += raw((i + 0.5) / ns, 2.0 * core::pi * (j + 0.5) / nphi);
  scale_ = static_cast<double>(ns) * nphi / sum;
}

double ProceduralIris::value_noise(int octave, double x, double y) const {
  // x is periodic with period `period` lattice cells (the angle), y is not.
  const int period = 1 << (octave + 5);  // 32, 64, 128, ... cells around the iris
  const double fx = std::floor(x), fy = std::floor(y);
  const long long i0 = static_cast<long long>(fx), j0 = static_cast<long long>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  auto at = [&](long long i, long long j) {
    return lattice(seed_, octave, ((i % period) + period) % period, j);
  };
  const double a = at(i0, j0) + tx * (at(i0 + 1, j0) - at(i0, j0));
  const double b = at(i0, j0 + 1) + tx * (at(i0 + 1, j0 + 1) - at(i0, j0 + 1));
  return a + ty * (b - a);
}

double ProceduralIris::raw(double s, double phi) const {
  const double u = phi / (2.0 * core::pi);  // in [0, 1)
  // Radial fibres: noise stretched along the radius (few cells radially, many around).
  double fibres = 0.0, weight = 0.0;
  for (int octave = 0; octave < 3; ++octave) {
    const double w = 1.0 / (1 << octave);
    const int period = 1 << (octave + 5);
    fibres += w * value_noise(octave, u * period + 0.6 * std::sin(3.0 * s + octave), s * (2 << octave));
    weight += w;
  }
  fibres = fibres / weight - 0.5;  // about zero mean
  double value = 1.0 + 2.0 * fibre_contrast_ * fibres;
  // The collarette: a brighter, wavy ridge a third of the way out; darker pupillary zone.
  const double ridge_s = collarette_s_ + 0.025 * std::sin(9.0 * phi) + 0.015 * std::sin(23.0 * phi + 1.0);
  const double d = (s - ridge_s) / 0.05;
  value += collarette_contrast_ * std::exp(-d * d);
  if (s < ridge_s) value -= pigment_contrast_ * 0.5 * collarette_contrast_ * (1.0 - s / ridge_s);
  // Crypts: smooth dark lacunae beyond the collarette.
  for (const auto& c : crypts_) {
    if (std::abs(s - c.s) >= c.half_width_s) continue;
    double dphi = phi - c.phi;  // wrapped into [-pi, pi] (phi, c.phi in [-pi, 2 pi))
    while (dphi > core::pi) dphi -= 2.0 * core::pi;
    while (dphi < -core::pi) dphi += 2.0 * core::pi;
    const double r2 = std::pow((s - c.s) / c.half_width_s, 2) + std::pow(dphi / c.half_width_phi, 2);
    if (r2 < 1.0) value -= c.depth * std::pow(1.0 - r2, 2);
  }
  // A darker rim at the iris edge (the limbal ring).
  if (s > 0.9) value -= pigment_contrast_ * 0.4 * (s - 0.9) / 0.1;
  return std::max(0.02, value);
}

double ProceduralIris::relative_reflectance(double s, double phi) const {
  return scale_ * raw(std::clamp(s, 0.0, 1.0), phi);
}

}  // namespace eyeray::render
