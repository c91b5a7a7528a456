// Reproduction of the paper's printed statements on uncompensated margins (Sections 3.2, 5.2,
// 6.1, 6.2), each at the precision the paper prints.
#include <catch2/catch.hpp>

#include <cmath>

#include "stability/margins.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {
double Nominal(const char* preset, model::SpecimenTerm term, double fn) {
  const model::RthsLoop loop({fn, 0.02}, term, model::ServoModel::Preset(preset));
  return stability::ComputeNominalMargin(loop.Affine()).ratio;
}
double RobustPaper(const char* preset, model::SpecimenTerm term, double fn) {
  const auto servo = model::ServoModel::Preset(preset);
  const model::ParameterBox box(servo, 0.10);
  const model::RthsLoop loop({fn, 0.02}, term, servo);
  return stability::ComputeRobustMargin(loop, uncertainty::MakeWeight("paper", box)).ratio;
}
std::vector<double> Range(double a, double b, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(a + (b - a) * i / (n - 1));
  return v;
}
}  // namespace

TEST_CASE("Section 3.2: with Eq. (12) the whole stiffness can be tested below 0.5 Hz") {
  for (double fn : Range(0.01, 0.5, 50)) {
    INFO("fn " << fn);
    CHECK(Nominal("tang2018", model::SpecimenTerm::kStiffness, fn) == 1.0);
  }
  // ... and not above it (the statement is a boundary, not a bound far away).
  CHECK(Nominal("tang2018", model::SpecimenTerm::kStiffness, 0.6) < 1.0);
}

TEST_CASE("Section 3.2: with Eq. (12) less than 10 % of the stiffness above 6 Hz") {
  for (double fn : Range(6.0, 20.0, 141)) {
    INFO("fn " << fn);
    CHECK(Nominal("tang2018", model::SpecimenTerm::kStiffness, fn) < 0.10);
  }
}

TEST_CASE("Section 5.2: Eq. (22) at 5 Hz allows a nominal stiffness ratio of 0.15") {
  // Printed with two digits: 0.15 means [0.145, 0.155).
  const double p = Nominal("experimental", model::SpecimenTerm::kStiffness, 5.0);
  CHECK(p >= 0.145);
  CHECK(p < 0.155);
}

TEST_CASE("Section 6.1: less than 75 % of mass, more than 63 % at 20 Hz, more than 46 % robustly") {
  for (double fn : Range(0.1, 20.0, 100)) {
    INFO("fn " << fn);
    CHECK(Nominal("tang2018", model::SpecimenTerm::kMass, fn) < 0.75);
  }
  CHECK(Nominal("tang2018", model::SpecimenTerm::kMass, 20.0) > 0.63);
  CHECK(RobustPaper("tang2018", model::SpecimenTerm::kMass, 20.0) > 0.46);
}

TEST_CASE("Section 6.2: 100 % of damping nominally, robustly 100 % up to 16 Hz at its printed precision, 76 % at 20 Hz") {
  for (double fn : Range(0.1, 20.0, 100)) {
    INFO("fn " << fn);
    CHECK(Nominal("tang2018", model::SpecimenTerm::kDamping, fn) == 1.0);
  }
  // "Starts to decrease above 16 Hz", printed to whole hertz: the robust margin is 100 % up to
  // half a unit below (15.5 Hz) and below 100 % half a unit above (16.5 Hz).
  constexpr double kHalfUnitHz = 0.5;
  for (double fn : Range(0.1, 16.0 - kHalfUnitHz, 80)) {
    INFO("fn " << fn);
    CHECK(RobustPaper("tang2018", model::SpecimenTerm::kDamping, fn) == 1.0);
  }
  CHECK(RobustPaper("tang2018", model::SpecimenTerm::kDamping, 16.0 + kHalfUnitHz) < 1.0);
  // "More than 76 %" at 20 Hz.
  CHECK(RobustPaper("tang2018", model::SpecimenTerm::kDamping, 20.0) > 0.76);
}
