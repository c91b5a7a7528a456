#pragma once
/// @file
/// The frequency search of the robust margin (Eq. 8), shared by the Eq. 1 loop and loops with an
/// exact delay or an MDOF substructure.

#include <complex>
#include <functional>
#include <vector>

#include "uncertainty/weight.hpp"

namespace rths::stability::detail {

/// The characteristic function chi(jw; p) = a + p b and the loop numerator per unit scale at one
/// frequency (b includes any e^{-j w tau}).
struct LoopAtFrequency {
  std::complex<double> a, b, loop_num;
};
using LoopEvaluator = std::function<LoopAtFrequency(double omega_rad_s)>;

/// The first scale at which |W| |loop_num| p = |a + p b| (infinity if never; 0 when the weight
/// magnitude or a value is not finite, or the quadratic overflows: a non-finite value proves nothing).
double RobustRatioAt(const LoopAtFrequency& value, double weight_magnitude);

struct RobustSearch {
  double ratio = 0.0;        ///< infimum over frequency of the first failing scale (may be infinite)
  double omega_rad_s = 0.0;  ///< where
};
/// Grid minima refined by golden-section search, and windows narrower than the grid found from
/// the smooth window indicator (see ComputeRobustMargin).
RobustSearch MinimizeRobustRatio(const LoopEvaluator& loop_at, const uncertainty::Weight& weight, const std::vector<double>& grid,
                                 int refine_candidates);

}  // namespace rths::stability::detail
