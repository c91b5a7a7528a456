#pragma once
/// @file
/// The minimum-conservatism robust margin: the robust margin of Eq. (8) with rational weights of
/// order 1-4 fitted to the vertex envelope (uncertainty::FitWeight), the least conservative
/// certified one, and the conservatism that remains against the exact parametric margin,
/// @f$ 1 - p_\mathrm{robust} / p_\mathrm{parametric} @f$, beside the paper weight's (Eq. 14).
/// ComputeEq1Conservatism does it for several specimen terms from weights fitted once per actuator.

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
  /// The weight covers the 16-vertex envelope over the whole coverage range, checked on the fit's
  /// dense certification grid with every local maximum of r/|W| refined (WeightFitSummary::certified).
  /// It is a dense-grid check against the vertices, not an interval proof over the whole box.
  bool certified = false;
  double mean_gap_db = 0.0;  ///< the weight's mean gap over its fit band [dB] (WeightFigures::mean_gap_db)
  RobustMargin robust;
  double conservatism = 0.0; ///< 1 - robust / parametric_exact
};

/// Where the least conservative certified weight of a point comes from.
enum class BestWeightSource {
  kNone,          ///< no weight is certified: there is no minimum-conservatism margin
  kPaper,         ///< the paper's weight (Eq. 14), which covers the envelope on the certification grid
  kFitted,        ///< a weight fitted over the uniform band
  kFittedAutoBand ///< a weight fitted over the band around this point's critical frequency (FitBand::kAuto)
};
/// none | paper | fitted | fitted_auto_band.
std::string to_string(BestWeightSource source);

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
  /// With FitBand::kAuto: the band [Hz] around the envelope's critical frequency over which the
  /// weights of `fitted_auto` minimise their mean gap (their coverage spans the whole range).
  double auto_band_low_hz = 0.0, auto_band_high_hz = 0.0;
  std::vector<FittedWeightMargin> fitted_auto;  ///< one per order (empty with FitBand::kUniform)
  /// The minimum-conservatism margin: the largest robust ratio among the certified weights (the
  /// certified fits, and the paper's weight when it covers the envelope). With no certified weight,
  /// source is kNone, best_order -1, and best_ratio 0 (no claim), never the paper's ratio.
  BestWeightSource best_source = BestWeightSource::kNone;
  int best_order = -1;                  ///< order of that weight (0: the paper's; -1: none)
  double best_ratio = 0.0;              ///< its robust ratio
  double best_conservatism = 0.0;       ///< its conservatism
  /// With FitBand::kAuto: the best auto-band fit beats the best uniform fit at this point by more
  /// than the margins' resolution.
  bool auto_beats_uniform = false;
};

/// The minimum-conservatism margin curve for one specimen term.
struct MinConservatismSummary {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::array<double, 4> servo{};       ///< nominal {a3, a2, a1, a0}
  double relative_half_width = 0.10;
  double damping_ratio = 0.02;
  std::vector<uncertainty::WeightFitSummary> fits;  ///< the fitted weights used
  uncertainty::WeightFigures paper_figures;        ///< the paper weight's gap and coverage on the fits' grids
  bool paper_certified = false;        ///< paper_figures.max_coverage_ratio <= 1
  std::vector<MinConservatismPoint> points;
  double solve_time_s = 0.0;           ///< margins only (the fits carry their own times) [s]
  /// One line: term, number of points, range of remaining conservatism (paper vs best fitted).
  std::string BriefReport() const;
  /// A table with one row per natural frequency.
  std::string FullReport() const;
};

/// For each natural frequency: the exact parametric margin over `box`, the robust margin with
/// the paper's weight, with the vertex envelope and with each fitted weight in `fits` (computed
/// once for the box by uncertainty::FitWeights), the conservatism of each, and the
/// minimum-conservatism margin: the largest robust margin among the certified weights (the
/// certified fits, and the paper's weight where it covers the envelope; never an uncertified one). `compensator`, when given, is the continuous equivalent placed before
/// the actuator. Throws std::invalid_argument for bad options or when `fits` is empty.
MinConservatismSummary ComputeMinConservatismMargin(const model::ServoModel& servo, model::SpecimenTerm term,
                                                    const model::ParameterBox& box,
                                                    const std::vector<uncertainty::WeightFitSummary>& fits,
                                                    const std::optional<lti::TransferFunction>& compensator = std::nullopt,
                                                    const MinConservatismOptions& options = {});

/// Which band the fitted weights minimise their mean gap over.
enum class FitBand {
  kUniform,  ///< one band for every point (WeightFitOptions::band_low_hz..band_high_hz)
  kAuto,     ///< also, per point, a band around the frequency where the robust condition is tightest
};
/// uniform | auto.
std::string to_string(FitBand band);
/// Parses "uniform" or "auto"; throws std::invalid_argument naming the value.
FitBand ParseFitBand(const std::string& text);

/// Options of ComputeEq1Conservatism.
struct Eq1ConservatismOptions {
  std::vector<model::SpecimenTerm> terms = model::AllSpecimenTerms();  // the specimen terms, each once
  std::vector<int> orders{1, 2, 3, 4};  // orders of the fitted weights, increasing, each in 1..4
  MinConservatismOptions margins;       // natural frequencies, damping and margin settings
  uncertainty::WeightFitOptions fit;    // the uniform fit (its `order` is ignored: `orders` rules)
  FitBand fit_band = FitBand::kUniform; // kAuto adds the auto-band fits
  /// The auto band spans [f_c / factor, f_c * factor] around the critical frequency f_c of the
  /// envelope's robust margin (the disk model's own tightest frequency), cut to the coverage range;
  /// > 1.
  double auto_band_factor = 2.0;
  /// f_c is rounded to this step in log10(f) so that points with nearly the same f_c share one
  /// fit [decades], > 0.
  double auto_band_step_decades = 0.1;
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// The weights fitted over one auto band.
struct AutoBandFits {
  double band_low_hz = 0.0, band_high_hz = 0.0;  ///< [Hz]
  std::vector<uncertainty::WeightFitSummary> fits;
};

/// The minimum-conservatism margins of one actuator for several terms.
struct Eq1ConservatismSummary {
  std::vector<MinConservatismSummary> terms;                ///< one per options.terms, in order
  std::vector<uncertainty::WeightFitSummary> uniform_fits;  ///< fitted once, used by every term and point
  std::vector<AutoBandFits> auto_fits;                      ///< one per distinct auto band (FitBand::kAuto)
  FitBand fit_band = FitBand::kUniform;
  int fit_runs = 0;        ///< calls of uncertainty::FitWeights (1 per actuator, + 1 per auto band)
  int weights_fitted = 0;  ///< weights those calls returned
  int points_auto_better = 0;  ///< points where an auto-band fit beats the uniform fits
  double fit_time_s = 0.0;     ///< wall time of all fits [s]
  double margin_time_s = 0.0;  ///< wall time of all margins [s]
  /// One line: terms, points, fits, range of the remaining conservatism, times.
  std::string BriefReport() const;
  /// The brief report, the fits and each term's table.
  std::string FullReport() const;
};

/// Fits the weights of `options.orders` once for `box` (and, with FitBand::kAuto, once per
/// distinct auto band, reused across points and terms), then computes for each term the
/// minimum-conservatism margin (ComputeMinConservatismMargin). Throws std::invalid_argument for
/// bad options.
Eq1ConservatismSummary ComputeEq1Conservatism(const model::ServoModel& servo, const model::ParameterBox& box,
                                              const std::optional<lti::TransferFunction>& compensator = std::nullopt,
                                              const Eq1ConservatismOptions& options = {});

}  // namespace rths::stability
