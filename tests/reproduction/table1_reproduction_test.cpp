// Table 1 of the paper (Section 3.2) recomputed and compared with the printed table, which the
// report module holds (report/paper_reference).
#include <catch2/catch.hpp>

#include "report/paper_reference.hpp"
#include "stability/table1.hpp"
#include "uncertainty/weight.hpp"

namespace {

using rths::model::ParameterBox;
using rths::model::ServoModel;
using rths::stability::ComputeTable1;
using rths::stability::Table1Options;

// With the envelope weight, the mean absolute difference from the paper's 100 cells is at most
// 1.5 percentage points. The sampling error of one cell is at most sqrt(0.25/10000) = 0.5 pp for
// us and as much for the paper, so 1.5 pp leaves room for both samples and for the paper's own
// weight, which is not exactly the envelope.
constexpr double kMaxMeanAbsoluteDifferencePp = 1.5;

}  // namespace

TEST_CASE("Table 1 is reproduced with the envelope weight: p_ku column 0 % and mean difference within 1.5 pp") {
  // Paper, Section 3.2, Table 1 (Eq. 12 servo, stiffness, xi = 0.02, 10,000 samples per cell).
  const ParameterBox box(ServoModel::Preset("tang2018"), 0.10);
  Table1Options o;
  o.monte_carlo.progress = false;
  o.monte_carlo.find_worst_sample = false;
  REQUIRE(rths::report::IsPaperTable1Setup(box.nominal().coefficients(), 0.10, o.term, o.damping_ratio, false));
  o.reference = rths::report::PaperTable1();
  const auto summary = ComputeTable1(box, rths::uncertainty::VertexEnvelopeWeight(box), std::nullopt, "none", o);
  INFO(summary.FullReport());
  REQUIRE(summary.rows.size() == 20);
  CHECK(summary.compared_cells == 100);
  CHECK(summary.robust_column_all_stable);
  for (const auto& row : summary.rows) CHECK(row.cells[0].unstable == 0);
  CHECK(summary.mean_absolute_difference_pp <= kMaxMeanAbsoluteDifferencePp);
  // "none of the 10,000 test cases ... is unstable" also just below the exact parametric margin,
  // where the Edge-Theorem test confirms the whole box stable.
  REQUIRE(summary.parametric_all_stable.has_value());
  CHECK(*summary.parametric_all_stable);
  for (const auto& row : summary.rows) {
    // The robust margin is conservative with respect to the exact one, which is below the nominal.
    CHECK(row.robust.ratio <= row.parametric->ratio);
    CHECK(row.parametric->ratio <= row.nominal.ratio);
  }
  CHECK(summary.checks == 100 * 10000 + 20 * 10000);
}

