#include "report/reproduction.hpp"

#include <cmath>

#include <catch2/catch.hpp>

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
