#pragma once
/// @file
/// Checks of the worst-case vertex envelope (Eq. 13): does any interior point of the box exceed
/// it, and the data of Fig. 7 (normalised perturbations of the vertices, Eq. 16, with weights).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// Options of CheckEnvelopeInterior.
struct InteriorCheckOptions {
  int samples = 2000;                  // interior plants drawn uniformly in the box (ParameterBox::UniformSamples)
  std::uint64_t seed = 20260413;       // seed of the std::mt19937_64 that draws them
  double frequency_low_hz = 1e-3;      // lower end of the logarithmic frequency grid [Hz]
  double frequency_high_hz = 1e3;      // upper end [Hz]
  int points_per_decade = 20;          // density of the grid
  /// An interior value counts as an excess only above envelope x (1 + relative_tolerance): below
  /// that the difference is rounding of two evaluations of the same formula.
  double relative_tolerance = 1e-12;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
};

/// One frequency at which an interior plant exceeds the vertex envelope.
struct EnvelopeExcess {
  double frequency_hz = 0.0;
  double envelope = 0.0;               ///< r(w), the vertex envelope
  double interior = 0.0;               ///< the largest |G/G0 - 1| over the samples
  double excess = 0.0;                 ///< interior - envelope
  double relative_excess = 0.0;        ///< interior / envelope - 1
  std::array<double, 4> plant{};       ///< {a3, a2, a1, a0} of the sample attaining `interior`
};

/// The outcome of the interior check.
struct InteriorCheckSummary {
  int samples = 0;
  std::uint64_t seed = 0;
  int frequencies = 0;                 ///< grid points checked
  std::vector<EnvelopeExcess> exceedances;  ///< every grid frequency with an excess, in increasing frequency
  double max_relative_excess = 0.0;    ///< largest relative excess (0 when none)
  double max_relative_excess_frequency_hz = 0.0;
  double solve_time_s = 0.0;
  /// True when no sample exceeds the envelope anywhere on the grid.
  bool vertices_suffice() const { return exceedances.empty(); }
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// Draws interior plants of `box` and reports the frequencies where one of them exceeds the vertex
/// envelope of Eq. (13), with the excess. The perturbation |G/G0 - 1| is not convex in the
/// coefficients, so the vertices need not bound it; this measures by how much they fail to.
/// Throws std::invalid_argument for bad options or a box of zero width.
InteriorCheckSummary CheckEnvelopeInterior(const model::ParameterBox& box, const InteriorCheckOptions& options = {});

}  // namespace rths::uncertainty
