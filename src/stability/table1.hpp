#pragma once
/// @file
/// Table 1 of the paper (Section 3.2): the unstable probability of RTHS at five stiffness ratios
/// between the robust margin p_ku and the nominal margin p_kn, for natural frequencies 1-20 Hz,
/// each from 10,000 random servo models; computed here and set beside the paper's printed table.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"
#include "stability/margins.hpp"
#include "stability/monte_carlo.hpp"
#include "uncertainty/weight.hpp"

namespace rths::stability {

/// Number of ratio columns of Table 1: p_ku, the three quartiles between p_ku and p_kn, p_kn.
inline constexpr int kTable1Columns = 5;

/// A row of a printed Table 1 to set beside the computed one: the unstable probability [%] in
/// the five columns at one natural frequency (the paper's is report::PaperTable1()).
struct Table1ReferenceRow {
  double fn_hz = 0.0;
  std::array<double, kTable1Columns> unstable_percent{};
};

/// Column labels: p_ku, q1, q2, q3, p_kn.
const std::array<std::string, kTable1Columns>& Table1ColumnNames();

/// Options of ComputeTable1.
struct Table1Options {
  std::vector<double> natural_frequencies_hz{1,  2,  3,  4,  5,  6,  7,  8,  9,  10,
                                             11, 12, 13, 14, 15, 16, 17, 18, 19, 20};  // rows [Hz], each > 0
  double damping_ratio = 0.02;  // structural damping ratio xi, in (0, 1); the paper uses 0.02
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;  // Table 1 is the stiffness term
  /// Samples, seed, distribution and kernel of each cell; `case_index` is set per cell
  /// (row * 5 + column), `threads` and `progress` are those of the whole table.
  Eq1MonteCarloOptions monte_carlo;
  RobustMarginOptions robust;
  /// The same validation at the exact parametric margin: Monte Carlo at p_exact * (1 - offset),
  /// where no sample may be unstable, and the Edge-Theorem family test there.
  bool validate_parametric = true;
  double parametric_relative_offset = 1e-3;  // relative offset below p_exact, in (0, 1)
  ParametricMarginOptions parametric;
  /// The rows to compare with (matched by natural frequency); empty: no comparison. The caller
  /// gives the paper's only for the paper's set-up (report::IsPaperTable1Setup).
  std::vector<Table1ReferenceRow> reference;
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// One row of Table 1.
struct Table1Row {
  double fn_hz = 0.0;
  NominalMargin nominal;  ///< p_kn
  RobustMargin robust;    ///< p_ku
  std::array<double, kTable1Columns> ratios{};
  std::array<Eq1MonteCarloSummary, kTable1Columns> cells;
  std::array<double, kTable1Columns> unstable_percent{};  ///< ours [%]
  /// The reference value [%] and ours minus it [percentage points], when the row has a reference.
  std::optional<std::array<double, kTable1Columns>> paper_percent;
  std::optional<std::array<double, kTable1Columns>> difference_pp;
  std::optional<ParametricMargin> parametric;     ///< p_exact
  std::optional<Eq1MonteCarloSummary> parametric_check;  ///< Monte Carlo at p_exact * (1 - offset)
  std::optional<bool> family_stable_below_exact;  ///< Edge-Theorem test at p_exact * (1 - offset)
};

/// Table 1 as computed, with the comparison.
struct Table1Summary {
  std::string weight;  ///< weight used for p_ku
  std::string compensator = "none";
  std::array<double, 4> servo{};
  double relative_half_width = 0.10;
  double damping_ratio = 0.02;
  std::size_t samples_per_cell = 0;
  std::uint64_t seed = 0;
  SamplingDistribution distribution = SamplingDistribution::kUniform;
  std::vector<Table1Row> rows;
  int compared_cells = 0;              ///< cells with a reference value
  double mean_absolute_difference_pp = 0.0;  ///< over compared cells [percentage points]
  double max_absolute_difference_pp = 0.0;
  bool robust_column_all_stable = false;     ///< no unstable sample in any p_ku cell
  std::optional<bool> parametric_all_stable; ///< no unstable sample at p_exact * (1 - offset), and every family stable there
  std::size_t checks = 0;  ///< closed-loop stability checks performed
  int threads = 0;
  double margins_time_s = 0.0;      ///< p_kn and p_ku of every row
  double monte_carlo_time_s = 0.0;  ///< the Table 1 cells
  double parametric_time_s = 0.0;   ///< p_exact and its validation
  double total_time_s = 0.0;
  /// One line: mean absolute difference, p_ku column, timing.
  std::string BriefReport() const;
  /// The table, beside the reference cell by cell with differences when there is one.
  std::string FullReport() const;
  /// CSV, one line per row: fn_hz, p_kn, p_ku, the five ratios, ours, paper, difference, p_exact and its check.
  std::string Csv() const;
};

/// Table 1 for a servo model, box and weight (the weight gives p_ku). `compensator`, when
/// given, is a continuous (Tustin) compensator placed before the actuator and kept fixed.
Table1Summary ComputeTable1(const model::ParameterBox& box, const uncertainty::Weight& weight,
                            const std::optional<lti::TransferFunction>& compensator, const std::string& compensator_name,
                            const Table1Options& options = {});

}  // namespace rths::stability
