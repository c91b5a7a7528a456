#include "report/reproduction.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "compensation/compensator.hpp"
#include "model/rths_loop.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"

using namespace rths::report;

TEST_CASE("A printed value agrees within half a unit of its last digit") {
  PaperClaim c;
  c.kind = ClaimKind::kEquals;
  c.value = 0.15;
  c.resolution = 0.01;
  CHECK(Agrees(c, 0.1476));
  CHECK(Agrees(c, 0.155));
  CHECK_FALSE(Agrees(c, 0.1449));
  CHECK_FALSE(Agrees(c, NAN));
  c.kind = ClaimKind::kMoreThan;
  c.value = 0.63;
  CHECK(Agrees(c, 0.6366));
  CHECK_FALSE(Agrees(c, 0.63));
  c.kind = ClaimKind::kLessThan;
  c.value = 0.75;
  CHECK(Agrees(c, 0.7489));
  CHECK_FALSE(Agrees(c, 0.76));
}

TEST_CASE("Every claim of the paper gets a row, computed or marked as needing another analysis") {
  const ReproductionSummary s = ComputeReproduction();
  REQUIRE(s.rows.size() == PaperClaims().size());
  for (const auto& r : s.rows) {
    INFO(r.claim.id);
    CHECK((r.computed || !r.reading.empty()));
    CHECK(r.AgreementText() == (!r.computed ? "n/a" : r.agrees ? "yes" : "no"));
  }
  // Without Table 1 and the virtual RTHS in the inputs, their rows stay uncomputed.
  for (const auto& r : s.rows)
    if (r.claim.id.rfind("s32_mc_", 0) == 0) CHECK_FALSE(r.computed);
  CHECK(s.contradictions.size() >= 2);
}

TEST_CASE("Table 1 inputs fill the Monte Carlo rows") {
  ReproductionInputs in;
  Table1Computed row;
  row.fn_hz = 1.0;
  row.unstable_fraction = {0.0, 0.02, 0.12, 0.29, 0.5};
  in.table1 = {row};
  const ReproductionSummary s = ComputeReproduction({}, in);
  for (const auto& r : s.rows)
    if (r.claim.id.rfind("s32_mc_", 0) == 0) {
      INFO(r.claim.id);
      CHECK(r.computed);
      CHECK(r.agrees);
    }
}

TEST_CASE("Each paper claim id is unique and has a printed form") {
  const auto& claims = PaperClaims();
  for (std::size_t i = 0; i < claims.size(); ++i) {
    CHECK(!claims[i].printed.empty());
    for (std::size_t j = i + 1; j < claims.size(); ++j) CHECK(claims[i].id != claims[j].id);
  }
  CHECK(FindPaperClaim("s52_nominal_5hz").value == 0.15);
  CHECK_THROWS(FindPaperClaim("nope"));
  CHECK(PaperTable1().size() == 20);
}

namespace {
const ReproductionRow& RowOf(const ReproductionSummary& s, const std::string& id) {
  for (const auto& r : s.rows)
    if (r.claim.id == id) return r;
  FAIL("no row " << id);
  return s.rows.front();
}
}  // namespace

TEST_CASE("Section 5.2's p = 0.20 rows store the computed margins, not the paper's 0.20") {
  const ReproductionSummary s = ComputeReproduction();
  // Independently: the robust margins of Eq. 22 with Eq. 14's W at 5 and 15 Hz, each compensator
  // with the estimated 18 steps (Section 5.1), through the stability module directly.
  const auto servo = rths::model::ServoModel::Preset("experimental");
  const auto w = rths::uncertainty::PaperWeight(servo);
  double min5 = 1.0, max15 = 0.0;
  for (const char* kind : {"lae", "ic", "plc"}) {
    rths::compensation::CompensatorOptions o;
    o.kind = rths::compensation::ParseCompensatorKind(kind);
    o.delay_steps = 18;
    const auto c = rths::compensation::MakeCompensator(o).continuous();
    const rths::model::RthsLoop at5({5.0, 0.02}, rths::model::SpecimenTerm::kStiffness, servo, c);
    const rths::model::RthsLoop at15({15.0, 0.02}, rths::model::SpecimenTerm::kStiffness, servo, c);
    min5 = std::min(min5, rths::stability::ComputeRobustMargin(at5, w).ratio);
    max15 = std::max(max15, rths::stability::ComputeRobustMargin(at15, w).ratio);
  }
  constexpr double kSameComputation = 1e-12;  // the same margins, computed twice
  const auto& r5 = RowOf(s, "s52_p020_compensated_5hz");
  CHECK_THAT(r5.ours, Catch::WithinAbs(min5, kSameComputation));
  CHECK(r5.agrees == (0.20 < min5));
  const auto& r15 = RowOf(s, "s52_p020_between_15hz");
  CHECK_THAT(r15.ours, Catch::WithinAbs(max15, kSameComputation));
  // The delay of Eq. 22's servo as a study gives it is used: 18 given equals 18 estimated.
  ReproductionOptions o;
  o.experimental_delay_steps = 18;
  CHECK(ComputeReproduction(o).rows.size() == s.rows.size());
  CHECK(RowOf(ComputeReproduction(o), "s52_p020_compensated_5hz").ours == r5.ours);
}

TEST_CASE("The conclusions name the weight that is closer to each statement from the computed rows") {
  const ReproductionSummary s = ComputeReproduction();
  CHECK_THAT(s.conclusions, Catch::Contains("1.8~Hz statement"));
  CHECK_THAT(s.conclusions, Catch::Contains("is the closer to 1.8~Hz"));
  // The sentence names no weight as reproducing Table 1 unless a Table 1 was computed.
  CHECK_THAT(s.conclusions, !Catch::Contains("Table~1"));
  CHECK_THAT(s.conclusions, Catch::Contains("Section~6's robust mass and damping statements"));
  // LaTeX: every percent sign is escaped (a bare % would hide the rest of the line).
  for (std::size_t i = 0; i < s.conclusions.size(); ++i)
    if (s.conclusions[i] == '%') CHECK((i > 0 && s.conclusions[i - 1] == '\\'));
}
