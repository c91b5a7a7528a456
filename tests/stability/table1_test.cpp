#include "stability/table1.hpp"

#include <algorithm>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "uncertainty/weight.hpp"

namespace {

using rths::model::ParameterBox;
using rths::model::ServoModel;
using rths::stability::ComputeTable1;
using rths::stability::kTable1Columns;
using rths::stability::Table1Options;

ParameterBox Box() { return ParameterBox(ServoModel::Preset("tang2018"), 0.10); }

Table1Options Quiet() {
  Table1Options o;
  o.monte_carlo.progress = false;
  o.monte_carlo.find_worst_sample = false;
  return o;
}

}  // namespace

TEST_CASE("Table 1 ratios step in quarters from p_ku to p_kn and the cells grow with the ratio") {
  Table1Options o = Quiet();
  o.natural_frequencies_hz = {2.0, 12.0};
  o.monte_carlo.samples = 4000;
  o.validate_parametric = false;
  const ParameterBox box = Box();
  const auto summary = ComputeTable1(box, rths::uncertainty::VertexEnvelopeWeight(box), std::nullopt, "none", o);
  for (const auto& row : summary.rows) {
    CHECK(row.ratios[0] == row.robust.ratio);
    CHECK(row.ratios[kTable1Columns - 1] == row.nominal.ratio);
    for (int c = 1; c < kTable1Columns; ++c) {
      CHECK(row.ratios[c] > row.ratios[c - 1]);
      CHECK(row.unstable_percent[c] >= row.unstable_percent[c - 1]);
      CHECK(row.cells[c].case_index != row.cells[c - 1].case_index);  // independent samples per cell
    }
  }
  CHECK_FALSE(summary.parametric_all_stable.has_value());
  CHECK(summary.compared_cells == 0);  // no reference given
}

TEST_CASE("Table 1 is deterministic for a seed and any thread count") {
  Table1Options o = Quiet();
  o.natural_frequencies_hz = {5.0, 15.0};
  o.monte_carlo.samples = 3000;
  o.validate_parametric = false;
  o.monte_carlo.seed = 123;
  const ParameterBox box = Box();
  const auto w = rths::uncertainty::VertexEnvelopeWeight(box);
  o.monte_carlo.threads = 1;
  const auto a = ComputeTable1(box, w, std::nullopt, "none", o);
  o.monte_carlo.threads = 2;
  const auto b = ComputeTable1(box, w, std::nullopt, "none", o);
  o.monte_carlo.seed = 124;
  const auto c = ComputeTable1(box, w, std::nullopt, "none", o);
  bool seed_matters = false;
  for (std::size_t r = 0; r < a.rows.size(); ++r)
    for (int k = 0; k < kTable1Columns; ++k) {
      CHECK(a.rows[r].cells[k].unstable == b.rows[r].cells[k].unstable);
      if (a.rows[r].cells[k].unstable != c.rows[r].cells[k].unstable) seed_matters = true;
    }
  CHECK(seed_matters);
  CHECK(a.Csv() == b.Csv());
}

TEST_CASE("Table 1 CSV has a header and one line per row with matching column counts") {
  Table1Options o = Quiet();
  o.natural_frequencies_hz = {1.0, 2.5};  // 2.5 Hz is not a row of the reference
  o.monte_carlo.samples = 500;
  o.reference = {{1.0, {0, 2.58, 12.37, 29.07, 50.09}}, {3.0, {0, 1.41, 10.79, 27.98, 49.22}}};  // rows 1 and 3 Hz of the paper's
  const ParameterBox box = Box();
  const auto summary = ComputeTable1(box, rths::uncertainty::VertexEnvelopeWeight(box), std::nullopt, "none", o);
  CHECK(summary.rows[0].paper_percent.has_value());
  CHECK_FALSE(summary.rows[1].paper_percent.has_value());
  CHECK(summary.compared_cells == 5);
  std::istringstream in(summary.Csv());
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  REQUIRE(lines.size() == 3);
  const auto commas = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  CHECK(lines[0].rfind("fn_hz,p_kn,p_ku", 0) == 0);
  CHECK(commas(lines[1]) == commas(lines[0]));
  CHECK(commas(lines[2]) == commas(lines[0]));
}

TEST_CASE("Table 1 options are validated") {
  Table1Options o;
  o.natural_frequencies_hz = {};
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o = {};
  o.natural_frequencies_hz = {-1.0};
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o = {};
  o.parametric_relative_offset = 0.0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
}

TEST_CASE("Table 1 compares with nothing when no reference is given") {
  Table1Options o = Quiet();
  o.natural_frequencies_hz = {1.0};
  o.monte_carlo.samples = 200;
  const ParameterBox box = Box();
  const auto summary = ComputeTable1(box, rths::uncertainty::VertexEnvelopeWeight(box), std::nullopt, "none", o);
  CHECK_FALSE(summary.rows[0].paper_percent.has_value());
  CHECK(summary.compared_cells == 0);
  CHECK_THAT(summary.FullReport(), Catch::Contains("no reference table"));
}
