#pragma once
/// @file
/// The minimum-conservatism robust margin: the robust margin of Eq. (8) with rational weights of
/// order 1-4 fitted to the vertex envelope (uncertainty::FitWeight), the least conservative
/// certified one, and the conservatism that remains against the exact parametric margin,
/// @f$ 1 - p_\mathrm{robust} / p_\mathrm{parametric} @f$, beside the paper weight's (Eq. 14).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/rths_loop.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_fit.hpp"

namespace rths::stability {

/// Options of ComputeMinConservatismMargin.
struct MinConservatismOptions {
  std::vector<double> natural_frequencies_hz{1.0};  // the structure's natural frequencies [Hz], each > 0
  double damping_ratio = 0.02;                       // the structure's damping ratio xi, in (0, 1)
  uncertainty::PaperWeightOptions paper;             // the reference weight of Eq. (14)
  RobustMarginOptions robust;                        // robust margin settings, the same for every weight
  ParametricMarginOptions parametric;                // exact parametric margin settings
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// The robust margin with one fitted weight at one natural frequency.
struct FittedWeightMargin {
  int order = 0;
  bool certified = false;    ///< the weight's coverage was certified (WeightFitSummary::certified)
  RobustMargin robust;
  double conservatism = 0.0; ///< 1 - robust / parametric_exact
};

/// All margins at one natural frequency.
struct MinConservatismPoint {
  double fn_hz = 0.0;
  ParametricMargin parametric;          ///< the exact margin over the box
  RobustMargin paper;                   ///< robust margin with the paper's weight
  double paper_conservatism = 0.0;      ///< 1 - paper.ratio / parametric.ratio
  /// Robust margin with the vertex envelope itself as the weight: no weight covering the envelope
  /// can do better, so 1 - envelope.ratio / parametric.ratio is the conservatism of the disk model
  /// itself, the floor the fitted weights approach.
  RobustMargin envelope;
  double envelope_conservatism = 0.0;
  std::vector<FittedWeightMargin> fitted;  ///< one per fit, in the fits' order
  int best_order = 0;                   ///< order of the least conservative certified fitted weight (0: none)
  double best_ratio = 0.0;              ///< its robust ratio (the paper's when no fit is certified)
  double best_conservatism = 0.0;       ///< its conservatism
};

/// The minimum-conservatism margin curve for one specimen term.
struct MinConservatismSummary {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::array<double, 4> servo{};       ///< nominal {a3, a2, a1, a0}
  double relative_half_width = 0.10;
  double damping_ratio = 0.02;
  std::vector<uncertainty::WeightFitSummary> fits;  ///< the fitted weights used
  uncertainty::WeightFigures paper_figures;        ///< the paper weight's gap and coverage on the fits' grids
  std::vector<MinConservatismPoint> points;
  double solve_time_s = 0.0;           ///< margins only (the fits carry their own times) [s]
  /// One line: term, number of points, range of remaining conservatism (paper vs best fitted).
  std::string BriefReport() const;
  /// A table with one row per natural frequency.
  std::string FullReport() const;
};

/// For each natural frequency: the exact parametric margin over `box`, the robust margin with
/// the paper's weight and with each fitted weight in `fits` (computed once for the box by
/// uncertainty::FitWeights), the least conservative certified fitted weight and the
/// conservatism of each. `compensator`, when given, is the continuous equivalent placed before
/// the actuator. Throws std::invalid_argument for bad options or when `fits` is empty.
MinConservatismSummary ComputeMinConservatismMargin(const model::ServoModel& servo, model::SpecimenTerm term,
                                                    const model::ParameterBox& box,
                                                    const std::vector<uncertainty::WeightFitSummary>& fits,
                                                    const std::optional<lti::TransferFunction>& compensator = std::nullopt,
                                                    const MinConservatismOptions& options = {});

}  // namespace rths::stability
