#pragma once
// Internal to the report module: what reproduction.cpp (model facts, compensators, the table) and
// reproduction_margins.cpp (the rows read from the study's margin curves) share.

#include <optional>
#include <string>
#include <vector>

#include "report/reproduction.hpp"

namespace rths::report::reproduction_detail {

// A margin counts as "100 %" when it is within this of 1: the margins are exact crossings or
// roots of quadratics, so 1 is returned exactly when no loss of stability occurs in [0, 1].
inline constexpr double kFullRatioTolerance = 1e-9;

// Grids given as start/stop/count land on the statements' frequencies (1.8, 5, 15, 20 Hz) up to
// the rounding of start + i * step, some 1e-15 Hz; anything closer than this is the same frequency.
inline constexpr double kSameFrequencyHz = 1e-6;

// A threshold read from a grid reaches `hz` (1.7999999999999998 reaches 1.8).
inline bool Reaches(double threshold_hz, double hz) { return threshold_hz >= hz - kSameFrequencyHz; }

// "12.3 %".
std::string Percent(double ratio, int digits = 1);

// Fills the rows of a summary by claim id.
class RowBuilder {
 public:
  explicit RowBuilder(ReproductionSummary* s) : s_(s) {}
  // A number, agreement by the claim's rule.
  void Set(const std::string& id, double ours, const std::string& text, const std::string& reading);
  // A yes/no claim with the number it rests on.
  void SetHolds(const std::string& id, bool holds, double ours, const std::string& text, const std::string& reading);
  // No analysis of the study computes what the row needs: the row says so, and what it needs.
  void NotComputed(const std::vector<std::string>& ids, const std::string& needs);

 private:
  ReproductionRow& Row(const std::string& id);
  ReproductionSummary* s_;
};

// Numbers the conclusions need beside the rows; empty when no analysis of the study computed them.
struct Findings {
  std::optional<double> robust_full_envelope_hz;  // last fn with 100 % robust stiffness, all three compensators, envelope
  std::optional<double> robust_full_paper_hz;     // the same with Eq. 15's W
};

// The margin rows of Sections 3.2, 4.3, 5.2 and 6 and the contradiction of the two weights, read
// from the study's margin curves (inputs.margin_curves) and weight coverages (inputs.coverages).
void MarginRows(const ReproductionOptions& o, const ReproductionInputs& inputs, RowBuilder& rows, ReproductionSummary& s,
                Findings* findings);

}  // namespace rths::report::reproduction_detail
