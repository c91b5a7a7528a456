#pragma once
/// @file
/// The conservatism of robust weights, for any SDOF loop: each weight's robust margin (Eq. 8) is
/// set against the margin over the loop's box. On the Eq. 1 family (ChooseEngine) that margin is
/// exact (the Edge Theorem), and a weight's conservatism is 1 - r/p_exact; on any other loop it is
/// known by its certified bounds [lower, upper] (robust_bounds.hpp), so the conservatism lies in
/// [1 - r/lower, 1 - r/upper]. The certified bounds and the corners' margin are computed on every
/// loop, so that the result has the same keys whichever engine ran. The weights are the paper's
/// (Eq. 14 from the actuator's poles), the box's true envelope (box-envelope, proven at every
/// frequency: the floor of the disk model) and Ipopt's fits of each order to it (fitted once for
/// the loop, reused by every term and point), optionally also fitted over a band around each
/// point's tightest frequency (FitBand::kAuto); the minimum-conservatism margin is the largest
/// robust margin of a weight that covers the box (never the envelope itself).

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "stability/margin_analysis.hpp"
#include "uncertainty/weight_fit.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::stability {

/// Which band the fitted weights minimise their mean gap over.
enum class FitBand {
  kUniform,  ///< one band for every point (WeightFitOptions::band_low_hz..band_high_hz)
  kAuto,     ///< also, per point, a band around the frequency where the envelope's robust condition is tightest
};
/// uniform | auto.
std::string to_string(FitBand band);
/// Parses "uniform" or "auto"; throws std::invalid_argument naming the value.
FitBand ParseFitBand(const std::string& text);

/// Options of ComputeConservatism.
struct ConservatismOptions {
  std::vector<model::SpecimenTerm> terms = model::AllSpecimenTerms();  // the specimen terms, each once
  std::vector<int> orders{1, 2, 3, 4};  // orders of the fitted weights, increasing, each in 1..4
  MarginOptions margins;                // natural frequencies, damping and margin settings
  uncertainty::WeightFitOptions fit;    // the uniform fit's band and coverage (its `order` is ignored: `orders` rules)
  FitBand fit_band = FitBand::kUniform; // kAuto adds the auto-band fits
  /// The auto band spans [f_c / factor, f_c * factor] around the critical frequency f_c of the
  /// envelope's robust margin, cut to the coverage range; > 1.
  double auto_band_factor = 2.0;
  /// f_c is rounded to this step in log10(f) so that points with nearly the same f_c share one
  /// fit [decades], > 0.
  double auto_band_step_decades = 0.1;
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// One weight's robust margin at one point.
struct WeightMargin {
  std::string weight;  ///< paper | box-envelope | fitted:N
  int order = 0;       ///< N of fitted:N (0 otherwise)
  RobustMargin robust;
  /// The weight covers the box: the envelope itself, proven; the paper's weight and a fit, on the
  /// fit's dense certification grid against the box's true envelope.
  bool covers_box = false;
  std::string coverage;     ///< what the coverage is checked against
  /// 1 - ratio/p_exact for both on the Eq. 1 family; else 1 - ratio/lower_bound (the least it
  /// can be) and 1 - ratio/upper_bound (the most), NaN when the bounds are not certified.
  double conservatism = std::numeric_limits<double>::quiet_NaN();
  double conservatism_at_most = std::numeric_limits<double>::quiet_NaN();
  double mean_gap_db = std::numeric_limits<double>::quiet_NaN();  ///< a fit's mean gap over its band
};

/// All weights at one natural frequency.
struct ConservatismPoint {
  double fn_hz = 0.0;
  std::optional<ParametricMargin> exact;     ///< the exact margin over the box (the Eq. 1 family only)
  RobustBoundSummary reference;              ///< the certified bounds of the ratio margin over the box
  std::optional<VertexMargin> vertex_bound;  ///< the corners' smallest margin (not certified)
  WeightMargin paper, envelope;
  std::vector<WeightMargin> fitted;          ///< one per order, fitted over the uniform band
  /// With FitBand::kAuto: the band [Hz] around the envelope's critical frequency over which the
  /// weights of `fitted_auto` minimise their mean gap (their coverage spans the whole range).
  double auto_band_low_hz = 0.0, auto_band_high_hz = 0.0;
  std::vector<WeightMargin> fitted_auto;
  /// With FitBand::kAuto: the best covering auto-band fit beats the best covering uniform fit by
  /// more than the margins' resolution.
  bool auto_beats_uniform = false;
  /// The minimum-conservatism margin: -1 in best_ratio (and best_weight "none") when no weight
  /// covers the box.
  double best_ratio = -1.0;
  std::string best_weight = "none";  ///< paper | fitted | fitted_auto_band | none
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
  /// The paper weight's mean gap and coverage against the box's true envelope, on the fits' grids.
  uncertainty::WeightFigures paper_figures;
  double fit_time_s = 0.0;  ///< the chained fits of every order together [s]
};
/// The paper weight, the box envelope and Ipopt's chained fits of `orders` (increasing, in 1..4)
/// to the box's true envelope over `fit`'s band. Throws std::invalid_argument when nothing is
/// uncertain.
ConservatismWeights ChooseConservatismWeights(const model::LoopDescription& loop, const std::vector<int>& orders,
                                              const uncertainty::WeightFitOptions& fit = {});

/// The weights fitted over one auto band.
struct AutoBandFits {
  double band_low_hz = 0.0, band_high_hz = 0.0;  ///< [Hz]
  std::vector<uncertainty::WeightChoice> choices;  ///< one per order
};

/// The conservatism of a loop's weights for several terms.
struct ConservatismResult {
  bool exact = false;                       ///< the reference is the exact box margin (the Eq. 1 family)
  std::string compensator;                  ///< its name
  FitBand fit_band = FitBand::kUniform;
  ConservatismWeights weights;              ///< the uniform fits and the paper's figures
  std::vector<AutoBandFits> auto_fits;      ///< one per distinct auto band (FitBand::kAuto)
  std::vector<ConservatismSummary> terms;   ///< one per options.terms, in order
  int fit_runs = 0;                         ///< chained fit runs: the uniform one and one per auto band
  int weights_fitted = 0;
  int points_auto_better = 0;               ///< points where auto_beats_uniform
  double fit_time_s = 0.0, margin_time_s = 0.0;  ///< [s]
  /// What the reference and "covers the box" mean, for the JSON and the report.
  std::string Certification() const;
  /// A table per term, one row per natural frequency.
  std::string FullReport() const;
};

/// For each term and natural frequency of `options` (SDOF loops only; throws std::invalid_argument
/// for an MDOF loop, one with nothing uncertain, or bad options): the reference (exact margin or
/// certified bounds), and every weight's robust margin and conservatism. `compensator` is the
/// continuous equivalent before the actuator.
ConservatismResult ComputeConservatism(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                       const std::string& compensator_name, const ConservatismOptions& options);
/// The same with the uniform weights given (ChooseConservatismWeights' shape: paper, box-envelope,
/// then one fit per options.orders); the auto-band fits are still fitted here.
ConservatismResult ComputeConservatism(const model::LoopDescription& loop, ConservatismWeights weights,
                                       const std::optional<lti::TransferFunction>& compensator, const std::string& compensator_name,
                                       const ConservatismOptions& options);

}  // namespace rths::stability
