#pragma once
/// @file
/// The options and the outcome of the interior check of the corners' envelope (Eq. 16 on the Eq. 13
/// box): does any interior point of the box exceed it (CheckCornerEnvelopeInterior, corner_envelope.hpp).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// Options of CheckCornerEnvelopeInterior.
struct InteriorCheckOptions {
  int samples = 2000;                  // interior plants drawn uniformly in the box
  std::uint64_t seed = 20260413;       // seed of the std::mt19937_64 that draws them
  double frequency_low_hz = 1e-3;      // lower end of the logarithmic frequency grid [Hz]
  double frequency_high_hz = 1e3;      // upper end [Hz]
  int points_per_decade = 20;          // density of the grid
  /// An interior value counts as an excess only above envelope x (1 + relative_tolerance): below
  /// that the difference is rounding of two evaluations of the same formula.
  double relative_tolerance = 1e-12;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
  /// The logarithmic grid of the check [Hz], both ends included.
  std::vector<double> FrequenciesHz() const;
};

/// One frequency at which an interior plant exceeds the vertex envelope.
struct EnvelopeExcess {
  double frequency_hz = 0.0;
  double envelope = 0.0;               ///< r(w), the vertex envelope
  double interior = 0.0;               ///< the largest |G/G0 - 1| over the samples
  double excess = 0.0;                 ///< interior - envelope
  double relative_excess = 0.0;        ///< interior / envelope - 1
  std::map<std::string, double> parameters;  ///< the parameter values of the sample attaining `interior` (named parameters, or a3..a0)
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

}  // namespace rths::uncertainty
