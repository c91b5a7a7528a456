#pragma once
/// @file
/// The reproduction table: each numeric statement of the paper (paper_reference.hpp) beside the
/// number this toolkit computes for it, and the paper's self-contradictions, recomputed.

#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "report/paper_reference.hpp"

namespace rths::report {

/// Options of ComputeReproduction.
struct ReproductionOptions {
  double damping_ratio = 0.02;    // structural damping ratio xi (Section 3.2: 2 % throughout)
  double sample_rate_hz = 2000.0; // controller rate [Hz] (Section 4.1)
  /// Compensator delays [samples] of the study's servos of Eq. 12 (IC, PLC) and Eq. 22 (all three),
  /// as the study's [[servo]] tables give them; 0 = the servo's estimated delay (24 and 18 steps,
  /// the paper's values of Sections 4.1 and 5.1).
  int tang2018_delay_steps = 0;
  int experimental_delay_steps = 0;
  /// Natural frequencies scanned for "over 0-20 Hz" statements: this many equal steps on (0, 20] Hz.
  int frequency_steps = 200;
  /// Resolution of the frequency thresholds found by bisection [Hz].
  double threshold_resolution_hz = 1e-3;
  void Validate() const;
};

/// One row: the paper's claim and ours.
struct ReproductionRow {
  PaperClaim claim;
  bool computed = false;     ///< false when the analysis it needs is not in the study
  double ours = 0.0;         ///< our number, in the claim's units (NaN for pure yes/no checks)
  std::string ours_text;     ///< our number as shown in the table
  bool agrees = false;       ///< the agreement rule of claim.kind applied to ours (only when computed)
  std::string reading;       ///< which reading / weight / settings produced `ours`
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

/// Results of other analyses of the study that some claims need (Table 1, the virtual RTHS).
struct ReproductionInputs {
  std::vector<Table1Computed> table1;          ///< empty when no monte_carlo analysis ran
  std::string table1_reading;                  ///< the weight and sampling used for Table 1
  /// Verdicts of virtual RTHS runs by claim id (s52_sim_*): true = the claim holds.
  std::map<std::string, bool> simulation_verdicts;
  std::map<std::string, std::string> simulation_texts;  ///< what was simulated, by claim id
};

/// Applies a claim's agreement rule (ClaimKind) to a number.
bool Agrees(const PaperClaim& claim, double ours);

/// Computes every row of PaperClaims() that this build can compute, and the contradictions.
ReproductionSummary ComputeReproduction(const ReproductionOptions& options = {}, const ReproductionInputs& inputs = {});

}  // namespace rths::report
