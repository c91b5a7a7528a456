#pragma once
/// @file
/// The conservatism of robust weights for a loop outside the Eq. 1 family (another actuator form,
/// a delay, named uncertain parameters, a tracking controller), which has no exact box margin:
/// each weight's robust margin (Eq. 8) is set against the certified bounds of the margin over the
/// box (robust_bounds.hpp). The true margin p lies in [lower, upper], so a weight's conservatism
/// 1 - r/p lies in [1 - r/upper, 1 - r/lower]. The weights are the paper's (Eq. 14 from the
/// actuator's poles), the box's true envelope (box-envelope, proven at every frequency: the floor of
/// the disk model) and Ipopt's fits of each order to it; the minimum-conservatism margin is the
/// largest robust margin of a weight that covers the box (never the envelope itself).

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "stability/margin_analysis.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::stability {

/// One weight's robust margin at one point.
struct WeightMargin {
  std::string weight;  ///< paper | box-envelope | fitted:N
  int order = 0;       ///< N of fitted:N (0 otherwise)
  RobustMargin robust;
  bool covers_box = false;  ///< the weight covers the box (a fit: also certified on its dense grid)
  std::string coverage;     ///< what the coverage is checked against
  /// 1 - ratio/upper_bound and 1 - ratio/lower_bound; NaN when the bounds are not certified.
  double conservatism = std::numeric_limits<double>::quiet_NaN();
  double conservatism_at_most = std::numeric_limits<double>::quiet_NaN();
  double mean_gap_db = std::numeric_limits<double>::quiet_NaN();  ///< a fit's mean gap over its band
};

/// All weights at one natural frequency.
struct ConservatismPoint {
  double fn_hz = 0.0;
  RobustBoundSummary reference;              ///< the certified bounds of the ratio margin over the box
  std::optional<VertexMargin> vertex_bound;  ///< the corners' smallest margin (not certified)
  WeightMargin paper, envelope;
  std::vector<WeightMargin> fitted;
  /// The minimum-conservatism margin: -1 in best_ratio (and best_weight "none") when no weight
  /// covers the box.
  double best_ratio = -1.0;
  std::string best_weight = "none";  ///< paper | fitted | none
  int best_order = -1;
  double best_conservatism = std::numeric_limits<double>::quiet_NaN();
  double best_conservatism_at_most = std::numeric_limits<double>::quiet_NaN();
};

/// One specimen term.
struct ConservatismSummary {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::vector<ConservatismPoint> points;
  double solve_time_s = 0.0;
};

/// The weights compared, chosen once per loop (the fits run once and serve every term and point).
struct ConservatismWeights {
  std::vector<std::string> specs;                    ///< paper, box-envelope, fitted:N...
  std::vector<uncertainty::WeightChoice> choices;    ///< in the order of specs
};
ConservatismWeights ChooseConservatismWeights(const model::LoopDescription& loop, const std::vector<int>& orders);

/// For each term and natural frequency of `options` (SDOF loops only; throws std::invalid_argument
/// for an MDOF loop or one with nothing uncertain): the certified bounds, and every weight's robust
/// margin and conservatism. `compensator` is the continuous equivalent before the actuator.
std::vector<ConservatismSummary> ComputeConservatism(const model::LoopDescription& loop, const std::vector<model::SpecimenTerm>& terms,
                                                     const ConservatismWeights& weights,
                                                     const std::optional<lti::TransferFunction>& compensator,
                                                     const std::string& compensator_name, const MarginOptions& options);

}  // namespace rths::stability
