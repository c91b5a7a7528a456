#include "uncertainty/weight_fit.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <catch2/catch.hpp>

using namespace rths;
using uncertainty::FitWeight;
using uncertainty::WeightFitOptions;
using uncertainty::WeightFitStatus;

namespace {

/// The order-2 fit must improve the mean gap by at least this much over Eq. (14) [dB].
constexpr double kRequiredGapImprovementDb = 2.0;
/// Gradients given to Ipopt must match central differences to this relative error;
/// relative to the largest entry of the gradient (row), since single entries can be ~1e-10.
constexpr double kGradientRelTol = 1e-6;
/// Central-difference step in the log parameters: truncation error ~h^2 ~ 1e-10, rounding
/// ~1e-16/h ~ 1e-10, both well inside kGradientRelTol.
constexpr double kFiniteDifferenceStep = 1e-5;
constexpr double kTwoPi = 6.283185307179586;

model::ParameterBox Box(const std::string& preset) { return model::ParameterBox(model::ServoModel::Preset(preset), 0.10); }

uncertainty::detail::FitProblem SmallProblem(int order) {
  const auto box = Box("tang2018");
  uncertainty::detail::FitProblem p;
  p.order = order;
  for (double f : {0.1, 1.0, 10.0, 50.0, 100.0}) {
    p.band_omega.push_back(kTwoPi * f);
    p.band_log_r.push_back(std::log(uncertainty::VertexEnvelope(box, kTwoPi * f).value));
  }
  for (double f : {1e-3, 0.3, 3.0, 30.0, 300.0, 3000.0}) {
    p.constraint_omega.push_back(kTwoPi * f);
    p.constraint_log_r.push_back(std::log(uncertainty::VertexEnvelope(box, kTwoPi * f).value));
  }
  return p;
}

std::vector<double> RandomPoint(int order, std::mt19937_64& gen) {
  std::uniform_real_distribution<double> g(-3.0, 1.0), root(std::log(0.01), std::log(5000.0));
  std::vector<double> x(2 * order + 1);
  x[0] = g(gen);
  for (int i = 1; i <= 2 * order; ++i) x[i] = root(gen);
  return x;
}

template <class F>
std::vector<double> CentralDifference(F&& f, std::vector<double> x) {
  std::vector<double> d(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double x0 = x[k];
    x[k] = x0 + kFiniteDifferenceStep;
    const double fp = f(x);
    x[k] = x0 - kFiniteDifferenceStep;
    const double fm = f(x);
    x[k] = x0;
    d[k] = (fp - fm) / (2.0 * kFiniteDifferenceStep);
  }
  return d;
}

void RequireClose(const std::vector<double>& exact, const std::vector<double>& fd) {
  double scale = 0.0;
  for (double v : exact) scale = std::max(scale, std::abs(v));
  REQUIRE(scale > 0.0);
  for (std::size_t k = 0; k < exact.size(); ++k) CHECK(std::abs(exact[k] - fd[k]) <= kGradientRelTol * scale);
}

}  // namespace

TEST_CASE("Objective gradient given to Ipopt matches central differences") {
  std::mt19937_64 gen(4001);
  for (int order = 1; order <= 4; ++order) {
    const auto p = SmallProblem(order);
    for (int trial = 0; trial < 5; ++trial) {
      const auto x = RandomPoint(order, gen);
      RequireClose(p.ObjectiveGradient(x), CentralDifference([&](const std::vector<double>& y) { return p.Objective(y); }, x));
    }
  }
}

TEST_CASE("Constraint Jacobian given to Ipopt matches central differences") {
  std::mt19937_64 gen(4002);
  for (int order = 1; order <= 4; ++order) {
    const auto p = SmallProblem(order);
    const auto x = RandomPoint(order, gen);
    const auto jac = p.ConstraintJacobian(x);
    const std::size_t nv = x.size();
    for (std::size_t i = 0; i < p.constraint_omega.size(); ++i) {
      const std::vector<double> row(jac.begin() + static_cast<std::ptrdiff_t>(i * nv),
                                    jac.begin() + static_cast<std::ptrdiff_t>((i + 1) * nv));
      RequireClose(row, CentralDifference([&](const std::vector<double>& y) { return p.Constraints(y)[i]; }, x));
    }
  }
}

TEST_CASE("Hessian diagonal given to Ipopt matches central differences of the gradient, and is diagonal") {
  std::mt19937_64 gen(4003);
  const auto p = SmallProblem(3);
  const auto x = RandomPoint(3, gen);
  const std::vector<double> lambda{0.3, 0.0, 1.2, 0.7, 0.1, 2.0};
  const double sigma = 0.8;
  auto lagrangian_grad = [&](const std::vector<double>& y, std::size_t k) {
    double g = sigma * p.ObjectiveGradient(y)[k];
    const auto jac = p.ConstraintJacobian(y);
    for (std::size_t i = 0; i < lambda.size(); ++i) g += lambda[i] * jac[i * y.size() + k];
    return g;
  };
  const auto h = p.LagrangianHessianDiagonal(x, sigma, lambda);
  for (std::size_t k = 0; k < x.size(); ++k) {
    const auto column = CentralDifference([&](const std::vector<double>& y) { return lagrangian_grad(y, k); }, x);
    double scale = 1e-12;
    for (double v : column) scale = std::max(scale, std::abs(v));
    for (std::size_t j = 0; j < x.size(); ++j)
      CHECK(std::abs((j == k ? h[k] : 0.0) - column[j]) <= kGradientRelTol * std::max(scale, std::abs(h[k])));
  }
}

TEST_CASE("Log-magnitude of the parametrisation equals that of the transfer function it stands for") {
  // log|W| is evaluated in a log-sum form; check it against the rational W of the fit itself.
  constexpr double kLogMagnitudeAbsTol = 1e-12;  // nepers; double-precision evaluation of both forms
  WeightFitOptions o;
  o.order = 2;
  const auto s = FitWeight(Box("tang2018"), o);
  std::vector<double> x{std::log(s.gain)};
  for (double z : s.zeros_rad_s) x.push_back(std::log(z));
  for (double pl : s.poles_rad_s) x.push_back(std::log(pl));
  for (double f : {1e-3, 0.1, 5.0, 60.0, 1e4}) {
    const double w = kTwoPi * f;
    CHECK_THAT(uncertainty::detail::LogMagnitude(x, w),
               Catch::Matchers::WithinAbs(std::log(std::abs(s.transfer_function.FrequencyResponse(w))), kLogMagnitudeAbsTol));
  }
}

TEST_CASE("Paper weight (Eq. 15) covers the vertex envelope of Eq. 12 over 0.001-1000 Hz") {
  const auto box = Box("tang2018");
  const auto fig = uncertainty::EvaluateWeight(uncertainty::PaperWeight(box.nominal()), box, 0.1, 100.0, 1e-3, 1e3);
  CHECK(fig.max_coverage_ratio <= 1.0);
  CHECK(fig.max_coverage_ratio > 0.5);  // and the envelope was really evaluated (r/|W| ~ 0.92 near 32 Hz)
}

TEST_CASE("Order-2 fitted weight is at least 2 dB tighter than Eq. 14 over 0.1-100 Hz and certified, for Eqs. 12 and 22") {
  for (const std::string preset : {"tang2018", "experimental"}) {
    const auto box = Box(preset);
    WeightFitOptions o;
    o.order = 2;
    const auto s = FitWeight(box, o);
    INFO(preset << ": " << s.FullReport());
    CHECK(s.status == WeightFitStatus::kSolved);
    CHECK(s.certified);
    CHECK(s.figures.max_coverage_ratio <= 1.0);
    // The paper weight's figures on the same grids as the fit's certification.
    const int ppd = o.constraint_points_per_decade * o.certification_factor;
    const auto paper = uncertainty::EvaluateWeight(uncertainty::PaperWeight(box.nominal()), box, 0.1, 100.0,
                                                   o.coverage_low_hz, o.coverage_high_hz, ppd, ppd);
    CHECK(s.figures.mean_gap_db <= paper.mean_gap_db - kRequiredGapImprovementDb);
    // Stable and minimum-phase by construction: every pole and zero in the open left half-plane.
    CHECK(s.transfer_function.IsStable());
    for (const auto& z : s.transfer_function.Zeros()) CHECK(z.real() < 0.0);
  }
}

TEST_CASE("Certification is independent: an independent denser grid confirms coverage of every fitted order") {
  const auto box = Box("tang2018");
  for (int order = 1; order <= 4; ++order) {
    WeightFitOptions o;
    o.order = order;
    const auto s = FitWeight(box, o);
    INFO(s.FullReport());
    CHECK(s.certified);
    // A grid not aligned with the fit's (about 3x denser than the certification grid) over the
    // coverage range, its local maxima refined off the grid, evaluating W from its polynomials.
    const auto check = uncertainty::EvaluateWeight(s.weight(), box, 0.1, 100.0, 1e-3, 1e4, 50, 613);
    // The fit certifies refined maxima of r/|W| evaluated in log-sum form; the polynomial form
    // agrees to rounding (~1e-13), so nothing beyond that may show up here.
    constexpr double kBetweenGridRatioTol = 1e-12;
    CHECK(check.max_coverage_ratio <= 1.0 + kBetweenGridRatioTol);
    CHECK(s.weight().name() == "fitted:" + std::to_string(order));
  }
}

TEST_CASE("Ipopt iteration limit comes back as a status with a certified weight, not a crash") {
  const auto box = Box("experimental");
  WeightFitOptions o;
  o.order = 3;
  o.max_iterations = 2;
  const auto s = FitWeight(box, o);
  INFO(s.FullReport());
  CHECK(s.status == WeightFitStatus::kIterationLimit);
  CHECK(s.ipopt_status == "Maximum_Iterations_Exceeded");
  CHECK(s.certified);
  CHECK(std::isfinite(s.figures.mean_gap_db));
}

TEST_CASE("An infeasible start is handled: Ipopt either recovers or the best certified weight comes back") {
  const auto box = Box("tang2018");
  WeightFitOptions o;
  o.order = 2;
  o.feasible_start = false;
  const auto converged = FitWeight(box, o);
  INFO(converged.FullReport());
  CHECK(converged.certified);
  o.max_iterations = 1;
  const auto stopped = FitWeight(box, o);
  INFO(stopped.FullReport());
  CHECK(stopped.status == WeightFitStatus::kIterationLimit);
  CHECK(stopped.certified);
}

TEST_CASE("Limited-memory Hessian gives a certified weight of comparable gap") {
  constexpr double kGapAgreementDb = 0.5;  // both reach a local optimum of the same problem; 0.5 dB is well below the 2 dB gain
  const auto box = Box("tang2018");
  WeightFitOptions o;
  o.order = 2;
  const auto exact = FitWeight(box, o);
  o.exact_hessian = false;
  const auto lbfgs = FitWeight(box, o);
  INFO(lbfgs.FullReport());
  CHECK(lbfgs.certified);
  CHECK(std::abs(lbfgs.figures.mean_gap_db - exact.figures.mean_gap_db) <= kGapAgreementDb);
}

TEST_CASE("Bad weight-fit input is rejected with a clear error") {
  const auto box = Box("tang2018");
  WeightFitOptions o;
  o.order = 0;
  CHECK_THROWS_AS(FitWeight(box, o), std::invalid_argument);
  o.order = 5;
  CHECK_THROWS_WITH(FitWeight(box, o), Catch::Contains("order") && Catch::Contains("1..4"));
  o = {};
  o.band_low_hz = 100.0;
  o.band_high_hz = 0.1;
  CHECK_THROWS_WITH(FitWeight(box, o), Catch::Contains("band"));
  o = {};
  o.band_high_hz = o.band_low_hz;
  CHECK_THROWS_AS(FitWeight(box, o), std::invalid_argument);
  CHECK_THROWS_WITH(FitWeight(model::ParameterBox(model::ServoModel::Preset("tang2018"), 0.0)), Catch::Contains("(0, 1)"));
  CHECK_THROWS_AS(model::ParameterBox(model::ServoModel::Preset("tang2018"), 1.0), std::invalid_argument);
  // Positive coefficients but unstable: s^4 + s^3 + s^2 + s + 1 has two right-half-plane poles.
  CHECK_THROWS_AS(FitWeight(model::ParameterBox(model::ServoModel(1.0, 1.0, 1.0, 1.0), 0.1)), std::invalid_argument);
}

TEST_CASE("An envelope that is unbounded or NaN somewhere is never fitted, and never counts as covered") {
  // |G/G0 - 1| of a box whose plants cross the imaginary axis is unbounded near the crossing: a
  // branch and bound's bound is infinite wherever a sub-box straddles it, over a band.
  WeightFitOptions o;
  o.order = 1;
  const uncertainty::EnvelopeFunction band = [](double w) {
    const double f = w / kTwoPi;
    return f > 20.0 && f < 40.0 ? std::numeric_limits<double>::infinity() : 0.1;
  };
  CHECK_THROWS_WITH(FitWeight(band, o), Catch::Contains("finite and > 0") && Catch::Contains("no weight of finite gain"));
  const uncertainty::EnvelopeFunction nan = [](double w) {
    const double f = w / kTwoPi;
    return f > 20.0 && f < 40.0 ? std::numeric_limits<double>::quiet_NaN() : 0.1;
  };
  CHECK_THROWS_WITH(FitWeight(nan, o), Catch::Contains("finite and > 0"));
  // A weight checked against such an envelope does not cover it: a NaN is not a pass.
  const uncertainty::Weight flat("flat", lti::TransferFunction(lti::Polynomial{10.0}, lti::Polynomial{1.0}));
  const auto fig = uncertainty::EvaluateWeight(flat, nan, 0.1, 100.0, 0.001, 1e4, 100, 100);
  CHECK_FALSE(fig.max_coverage_ratio <= 1.0);
  CHECK(uncertainty::EvaluateWeight(flat, band, 0.1, 100.0, 0.001, 1e4, 100, 100).max_coverage_ratio > 1.0);
}
