#pragma once
/// @file
/// The reproduction table: each numeric statement of the paper (paper_reference.hpp) beside the
/// number the study's own analyses computed for it, and the paper's self-contradictions.
///
/// The margins are never recomputed here: each row reads the margin curves, Monte Carlo cells,
/// weight coverages and virtual RTHS verdicts the study's analyses produced (ReproductionInputs),
/// names the analysis it read, and says "not computed by this study" when no analysis of the
/// study computes what it needs. Only model facts of the paper's Eq. 12 (the Eq. 13 box, Eq. 15's
/// pole) and the paper's own formulas in its contradictions are evaluated here.

#include <array>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "compensation/compensator.hpp"
#include "report/paper_reference.hpp"
#include "stability/margin_analysis.hpp"

namespace rths::report {

/// Options of ComputeReproduction.
struct ReproductionOptions {
  double damping_ratio = 0.02;    // structural damping ratio xi (Section 3.2: 2 %); only margin curves computed with it are read
  double sample_rate_hz = 2000.0; // controller rate [Hz] (Section 4.1), for Table 2 at exactly 24 steps (a contradiction)
  void Validate() const;
};

/// The reading of a row that no analysis of the study computes, followed by what it needs.
inline constexpr const char* kNotComputedByStudy = "not computed by this study";

/// One row: the paper's claim and ours.
struct ReproductionRow {
  PaperClaim claim;
  bool computed = false;     ///< false when no analysis of the study computes what it needs
  double ours = 0.0;         ///< our number, in the claim's units (NaN for pure yes/no checks)
  std::string ours_text;     ///< our number as shown in the table
  bool agrees = false;       ///< the agreement rule of claim.kind applied to ours (only when computed)
  std::string reading;       ///< which analysis, point, weight and settings produced `ours`
  /// "yes", "no" or "n/a" (not computed).
  std::string AgreementText() const;
};

/// One place where the paper contradicts itself, with the toolkit's numbers for each reading.
struct Contradiction {
  std::string title;   ///< plain text
  std::string latex;   ///< the recomputed explanation, LaTeX
};

/// The outcome of ComputeReproduction.
struct ReproductionSummary {
  std::vector<ReproductionRow> rows;
  std::vector<Contradiction> contradictions;
  /// The conclusions drawn from the computed rows (which weight reproduces which statement), LaTeX.
  std::string conclusions;
  double solve_time_s = 0.0;
  int agreeing() const;
  int computed() const;
  std::string BriefReport() const;
};

/// Table 1 as computed: one natural frequency, the five ratios and their unstable fractions.
struct Table1Computed {
  double fn_hz = 0.0;
  std::array<double, 5> ratios{};             ///< p_ku, the three quartiles, p_kn
  std::array<double, 5> unstable_fraction{};  ///< Monte Carlo unstable fraction at each ratio
  std::size_t samples = 0;
};

/// A margin curve that a margin_curve analysis of the study computed: the margins of a servo's
/// loop (model::LoopDescription::FromServo) through stability::ComputeMarginCurve, the one
/// margin engine of the command line.
struct MarginCurveResult {
  std::string analysis_id;          ///< the analysis that computed it
  std::string servo;                ///< the study's servo name
  std::string weight;               ///< the weight as the study names it: paper | envelope | fitted:N | ...
  std::string compensator = "none"; ///< none | lae | ic | plc
  std::string compensator_design;   ///< "LAE, tau = 11.85 ms (23.7 steps), estimated"; "none"
  std::array<double, 4> coefficients{};  ///< the servo's nominal {a3, a2, a1, a0}
  double relative_half_width = 0.10;     ///< its Eq. 13 box
  double damping_ratio = 0.02;
  stability::MarginCurve curve;  ///< term, compensator and the points
};

/// How far a weight is from covering the vertex envelope, as a perturbations analysis found it.
struct WeightCoverageResult {
  std::string analysis_id;
  std::array<double, 4> servo{};      ///< nominal {a3, a2, a1, a0}
  double relative_half_width = 0.10;  ///< the box
  std::string weight;                 ///< as the study names it
  double band_low_hz = 0.0;           ///< the frequencies checked [Hz]
  double band_high_hz = 0.0;
  int points = 0;
  double worst_ratio = 0.0;           ///< max r/|W| over the band (at most 1: W covers the envelope)
  double worst_frequency_hz = 0.0;
};

/// A compensator that a compensators analysis of the study built (Fig. 9).
struct CompensatorResult {
  std::string analysis_id;
  std::array<double, 4> servo{};  ///< nominal {a3, a2, a1, a0} of the servo it is designed for
  std::string name;               ///< lae | ic | plc
  std::string design;             ///< compensation::CompensatorChoice::Describe(): "IC, 24 steps = 12 ms, estimated"
  std::optional<compensation::DelayEstimate> estimate;  ///< the servo's delay estimate, when the delay was estimated
  compensation::Compensator compensator;
};

/// Results of the study's analyses that the claims read (margin curves, Table 1, the virtual RTHS).
struct ReproductionInputs {
  std::vector<MarginCurveResult> margin_curves;   ///< every margin_curve analysis' curves
  std::vector<WeightCoverageResult> coverages;    ///< every perturbations analysis' weights
  std::vector<CompensatorResult> compensators;    ///< every compensators analysis' compensators
  std::vector<Table1Computed> table1;          ///< empty when no monte_carlo analysis ran
  std::string table1_reading;                  ///< the weight and sampling used for Table 1
  /// Verdicts of virtual RTHS runs by claim id (s52_sim_*): true = the claim holds.
  std::map<std::string, bool> simulation_verdicts;
  std::map<std::string, std::string> simulation_texts;  ///< what was simulated, by claim id
  /// The growth rate [1/s] of the free-vibration tail each verdict rests on, by claim id (the
  /// largest of the runs that must all be stable, the smallest of those that must all be unstable).
  std::map<std::string, double> simulation_growth_rates;
};

/// Applies a claim's agreement rule (ClaimKind) to a number.
bool Agrees(const PaperClaim& claim, double ours);

/// Fills every row of PaperClaims() from the analyses' results in `inputs` (a row whose analysis
/// is not in the study says so), and the contradictions.
ReproductionSummary ComputeReproduction(const ReproductionOptions& options = {}, const ReproductionInputs& inputs = {});

}  // namespace rths::report
