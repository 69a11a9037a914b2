// Procedural iris texture (see iris_texture.hpp). Value noise from hashed lattice values with
// smoothstep interpolation, periodic in angle so that the texture closes around the iris.
#include "eyeray/render/iris_texture.hpp"

#include <cmath>
#include <limits>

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

/// phi - centre wrapped into [-pi, pi].
double wrapped(double phi, double centre) { return std::remainder(phi - centre, 2.0 * core::pi); }

}  // namespace

ProceduralIris::ProceduralIris(IrisPreset preset, std::uint64_t seed, double pigment_contrast)
    : preset_(preset), seed_(seed), pigment_contrast_(pigment_contrast) {
  // Light irises: strong, open fibres and slender crypts; dark ones: a flatter, finer stroma
  // with fewer, rounder crypts (by appearance, after the seed paper's two textures).
  const bool light = preset == IrisPreset::light;
  fibre_contrast_ = light ? 0.9 : 0.5;
  collarette_s_ = light ? 0.3 : 0.34;
  collarette_contrast_ = light ? 0.3 : 0.22;
  ruff_depth_ = 0.3;
  core::Pcg32 rng(seed, 0x1715, 0, 0);
  for (double& phase : collarette_phase_) phase = 2.0 * core::pi * rng.next_double();
  const int crypt_count = light ? 16 : 12;  // <= max_crypts
  for (int i = 0; i < crypt_count; ++i) {
    Crypt c;
    c.s = collarette_s_ + 0.08 + 0.3 * rng.next_double();
    c.phi = 2.0 * core::pi * rng.next_double();
    c.half_width_s = (light ? 0.08 : 0.06) + 0.06 * rng.next_double();
    c.half_width_phi = (light ? 0.06 : 0.1) + 0.08 * rng.next_double();
    c.depth = (light ? 0.45 : 0.35) * (0.6 + 0.4 * rng.next_double());
    crypts_.push_back(c);
  }
  const int furrow_count = light ? 4 : 5;  // <= max_furrows
  for (int i = 0; i < furrow_count; ++i) {
    Furrow f;
    f.s = 0.72 + 0.2 * rng.next_double();
    f.phi = 2.0 * core::pi * rng.next_double();
    f.half_extent = 0.5 + 1.2 * rng.next_double();
    f.depth = (light ? 0.35 : 0.4) * (0.6 + 0.4 * rng.next_double());
    f.wave_phase = 2.0 * core::pi * rng.next_double();
    furrows_.push_back(f);
  }
  // Normalise to mean 1 over the (s, phi) square (midpoint rule, 128 x 1024).
  double sum = 0.0;
  constexpr int ns = 128, nphi = 1024;
  for (int i = 0; i < ns; ++i)
    for (int j = 0; j < nphi; ++j) sum += raw((i + 0.5) / ns, 2.0 * core::pi * (j + 0.5) / nphi);
  scale_ = static_cast<double>(ns) * nphi / sum;
}

double ProceduralIris::value_noise(int octave, double x, double y, LatticeCell* cell) const {
  // x is periodic with period `period` lattice cells (the angle), y is not.
  const int period = 1 << (octave + 5);  // 32, 64, 128, ... cells around the iris
  const double fx = std::floor(x), fy = std::floor(y);
  const long long i0 = static_cast<long long>(fx), j0 = static_cast<long long>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  auto at = [&](long long i, long long j) {
    return lattice(seed_, octave, ((i % period) + period) % period, j);
  };
  LatticeCell here;
  if (cell && cell->i0 == i0 && cell->j0 == j0) {
    here = *cell;
  } else {
    here = {i0, j0, at(i0, j0), at(i0 + 1, j0), at(i0, j0 + 1), at(i0 + 1, j0 + 1)};
    if (cell) *cell = here;
  }
  const double a = here.v00 + tx * (here.v10 - here.v00);
  const double b = here.v01 + tx * (here.v11 - here.v01);
  return a + ty * (b - a);
}

double ProceduralIris::raw(double s, double phi) const {
  Angle a = angle(phi);
  return evaluate(s, a, nullptr);
}

ProceduralIris::Angle ProceduralIris::angle(double phi) const {
  Angle a{};
  a.phi = phi;
  a.u = phi / (2.0 * core::pi);  // in [0, 1)
  // The wavy collarette, a third of the way out (periodic in phi).
  a.collarette_s = collarette_s_ + 0.03 * std::sin(7.0 * phi + collarette_phase_[0]) +
                   0.02 * std::sin(12.0 * phi + collarette_phase_[1]) +
                   0.012 * std::sin(23.0 * phi + collarette_phase_[2]);
  // Each crypt's offset when first needed (evaluate: only radii near the crypt need it).
  for (std::size_t k = 0; k < crypts_.size(); ++k) a.crypt_dphi[k] = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < furrows_.size(); ++k) {
    const Furrow& f = furrows_[k];
    auto& t = a.furrows[k];
    t.dphi = wrapped(phi, f.phi);
    if (std::abs(t.dphi) >= f.half_extent) continue;  // not over this furrow's arc
    t.centre_s = f.s + 0.008 * std::sin(6.0 * phi + f.wave_phase);
    t.taper = std::cos(0.5 * core::pi * t.dphi / f.half_extent);
  }
  // The pupillary ruff's crenellated edge.
  a.ruff_edge = 0.035 + 0.015 * value_noise(1, a.u * 64.0, 0.5);
  return a;
}

double ProceduralIris::evaluate(double s, Angle& a, double* height) const {
  const double phi = a.phi, u = a.u, collarette = a.collarette_s;
  const bool pupillary_zone = s < collarette;
  // Radial fibres that wave: the angle is displaced by a slow noise field that changes along
  // the radius, then thin ridges of noise stretched along the radius (many cells around, few
  // radially) are the fibres; finer in the pupillary zone.
  const double wave = 0.005 * (value_noise(0, u * 32.0, s * 2.5, &a.wave_cell) - 0.5) + 0.002 * std::sin(2.0 * core::pi * 3.0 * s + 5.0 * phi);
  const double uw = u + wave;
  double fibres = 0.0;
  for (int octave = 2; octave < 4; ++octave) {
    const int period = 1 << (octave + 5);  // 128, 256 cells around
    const double n = value_noise(octave, uw * period, s * (pupillary_zone ? 6.0 : 3.0) * (octave - 1), &a.fibre_cells[octave - 2]);
    const double ridge = 1.0 - std::abs(2.0 * n - 1.0);  // 1 on the fibre's axis
    fibres += (octave == 2 ? 0.6 : 0.4) * ridge * ridge * ridge;
  }
  double value = 0.55 + fibre_contrast_ * fibres;
  // The relief (relative units, a crypt about 1 deep): the fibres are raised strands, the
  // collarette a ridge, crypts pits with a raised lip, furrows grooves, the ruff a raised rim.
  double fibre_relief = relief_fibres * fibres;
  double relief = 0.0;
  // The collarette: a bright ridge; the pupillary zone inside it darker (pigment).
  const double d = (s - collarette) / 0.035;
  value += collarette_contrast_ * std::exp(-d * d);
  if (height) relief += relief_collarette * std::exp(-0.5 * d * d);
  if (pupillary_zone) value -= pigment_contrast_ * 0.12 * (1.0 - s / collarette);
  // Crypts beyond the collarette: dark lacunae (fibres fade in them) with brighter rims.
  for (std::size_t k = 0; k < crypts_.size(); ++k) {
    const Crypt& c = crypts_[k];
    if (std::abs(s - c.s) >= 1.4 * c.half_width_s) continue;
    if (std::isnan(a.crypt_dphi[k])) a.crypt_dphi[k] = wrapped(phi, c.phi);
    const double dphi = a.crypt_dphi[k];
    const double r2 = std::pow((s - c.s) / c.half_width_s, 2) + std::pow(dphi / c.half_width_phi, 2);
    if (r2 < 1.0) value -= c.depth * std::pow(1.0 - r2, 0.5) + 0.5 * fibre_contrast_ * fibres * (1.0 - r2);
    else if (r2 < 1.96) value += 0.4 * c.depth * std::exp(-std::pow((std::sqrt(r2) - 1.0) / 0.12, 2));
    if (height) {
      const double depth = c.depth / 0.45;  // the deepest crypts 1
      if (r2 < 1.0) {
        relief -= depth * std::pow(1.0 - r2, 1.5);
        fibre_relief *= r2;  // the fibres fade in the pit
      }
      if (r2 < 1.96) relief += relief_crypt_lip * depth * std::exp(-std::pow((std::sqrt(r2) - 1.0) / 0.2, 2));
    }
  }
  // Contraction furrows: thin dark concentric arcs near the outer edge, tapering at their ends.
  for (std::size_t k = 0; k < furrows_.size(); ++k) {
    const Furrow& f = furrows_[k];
    if (std::abs(a.furrows[k].dphi) >= f.half_extent) continue;
    const double ds = (s - a.furrows[k].centre_s) / 0.01;
    const double taper = a.furrows[k].taper;
    value -= f.depth * std::exp(-ds * ds) * taper;
    if (height) relief -= relief_furrow * (f.depth / 0.4) * std::exp(-0.25 * ds * ds) * taper;
  }
  // The pupillary ruff: a dark crenellated rim at the pupil's edge.
  const double ruff_edge = a.ruff_edge;
  if (s < ruff_edge + 0.02)
    value *= 1.0 - pigment_contrast_ * ruff_depth_ * std::clamp((ruff_edge + 0.02 - s) / 0.02, 0.0, 1.0);
  if (height) {
    const double t = std::clamp((ruff_edge + 0.03 - s) / 0.03, 0.0, 1.0);
    relief += relief_ruff * t * t * (3.0 - 2.0 * t);
    // The iris's root: the relief fades into the limbus over its last 8 %.
    const double root = std::clamp((1.0 - s) / 0.08, 0.0, 1.0);
    *height = (relief + fibre_relief) * root * root * (3.0 - 2.0 * root);
  }
  // A darker rim at the iris's edge (the limbal ring).
  if (s > 0.88) value -= pigment_contrast_ * 0.45 * std::pow((s - 0.88) / 0.12, 1.5);
  return std::max(0.02, value);
}

double ProceduralIris::relative_height(double s, double phi) const {
  Angle a = angle(phi);
  return relative_height(s, a);
}

double ProceduralIris::relative_height(double s, Angle& a) const {
  double height = 0.0;
  evaluate(std::clamp(s, 0.0, 1.0), a, &height);
  return height;
}

double ProceduralIris::relative_reflectance(double s, double phi) const {
  return scale_ * raw(std::clamp(s, 0.0, 1.0), phi);
}

}  // namespace eyeray::render
