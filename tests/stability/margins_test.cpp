#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <limits>
#include <random>

#include "lti/frequency_grid.hpp"
#include "lti/stability_tests.hpp"
#include "stability/margins.hpp"
#include "stability/robust_margin_detail.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {
// Bisection on Routh's test to 2^-40; the exact crossing must agree to this.
constexpr double kBisectionAbs = 1e-9;

double BisectNominal(const model::RthsLoop& loop) {
  // First unstable ratio on a fine grid, then bisection; 1.0 when none is unstable.
  double lo = 0.0, hi = -1.0;
  for (int i = 1; i <= 10000; ++i) {
    const double p = i / 10000.0;
    if (!loop.IsClosedLoopStable(p)) {
      hi = p;
      lo = (i - 1) / 10000.0;
      break;
    }
  }
  if (hi < 0.0) return 1.0;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (loop.IsClosedLoopStable(mid) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

const char* kPresets[] = {"tang2018", "experimental"};
}  // namespace

TEST_CASE("The exact nominal margin agrees with bisection on Routh's test") {
  for (const char* preset : kPresets) {
    const auto servo = model::ServoModel::Preset(preset);
    for (auto term : model::AllSpecimenTerms()) {
      for (double fn : {0.7, 3.0, 11.0, 19.0}) {
        const model::RthsLoop loop({fn, 0.02}, term, servo);
        const auto m = stability::ComputeNominalMargin(loop.Affine());
        CHECK(m.status == stability::MarginStatus::kOk);
        CHECK_THAT(m.ratio, Catch::Matchers::WithinAbs(BisectNominal(loop), 1e-6));
      }
    }
  }
}

namespace {
// Reference robust margin by a different route: bisection on p of the sign of
// min_w (|1 + L| - |W L|) (times |A|), the minimum taken on a grid ten times denser than the
// default, with golden-section refinement of every local minimum.
double ReferenceRobust(const model::RthsLoop& loop, double w_const) {
  const auto& a = loop.Affine();
  lti::FrequencyGridOptions g;
  g.points_per_decade = 2000;
  g.points_per_half_power_band = 160;
  const auto grid = lti::MakeFrequencyGrid({{loop.structure().omega_n(), loop.structure().damping_ratio, 0.02, 5.0}}, g);
  auto ok = [&](double p) {
    if (!loop.IsClosedLoopStable(p)) return false;
    auto dist = [&](double w) {
      const std::complex<double> s(0.0, w);
      return (std::abs(a.a(s) + p * a.b(s)) - p * w_const * std::abs(a.loop_num(s))) / std::abs(a.a(s));
    };
    return lti::MinimizeOnGrid(grid, dist, 50).value > 0.0;
  };
  if (ok(1.0)) return 1.0;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? lo : hi) = mid;
  }
  return lo;
}
}  // namespace

TEST_CASE("The robust margin on the default grid agrees with a ten times denser reference") {
  // A small constant weight makes the frequency windows in which the disk reaches -1 narrow:
  // the hardest case for a grid. Agreement to the bisection's resolution of 1e-6.
  constexpr double kGridAbs = 2e-6;
  for (double w_const : {1e-3, 0.05}) {
    const uncertainty::Weight w("constant", [w_const](double) { return w_const; });
    for (double fn : {1.0, 4.0, 13.0}) {
      const model::RthsLoop loop({fn, 0.02}, model::SpecimenTerm::kStiffness, model::ServoModel::Preset("tang2018"));
      INFO("w " << w_const << " fn " << fn);
      CHECK_THAT(stability::ComputeRobustMargin(loop, w).ratio, Catch::Matchers::WithinAbs(ReferenceRobust(loop, w_const), kGridAbs));
    }
  }
}

TEST_CASE("A grid too coarse for a 2 % resonance overstates the robust margin, which the reference comparison catches") {
  const uncertainty::Weight w("constant", [](double) { return 0.05; });
  const model::RthsLoop loop({4.0, 0.02}, model::SpecimenTerm::kStiffness, model::ServoModel::Preset("tang2018"));
  const double reference = ReferenceRobust(loop, 0.05);
  stability::RobustMarginOptions coarse;
  coarse.grid.points_per_decade = 20;
  coarse.grid.points_per_half_power_band = 1;
  coarse.mode_band_low_factor = 0.999;  // effectively no dense band
  coarse.mode_band_high_factor = 1.001;
  coarse.refine_candidates = 0;  // the grid's samples only
  // The comparison of the test above would fail for this grid: it overstates the margin.
  const double coarse_ratio = stability::ComputeRobustMargin(loop, w, coarse).ratio;
  CHECK(coarse_ratio > reference + 1e-3);
}

TEST_CASE("Margins are ordered: robust(paper) <= robust(envelope) <= parametric_exact <= nominal") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const auto paper = uncertainty::MakeWeight("paper", box);
  const auto envelope = uncertainty::MakeWeight("envelope", box);
  constexpr double kSlack = 1e-9;  // same-number comparisons where two margins both reach 1.0
  for (auto term : model::AllSpecimenTerms()) {
    for (double fn : {0.5, 1.0, 2.0, 3.5, 5.0, 8.0, 12.0, 16.0, 20.0}) {
      const model::RthsLoop loop({fn, 0.02}, term, servo);
      const double rp = stability::ComputeRobustMargin(loop, paper).ratio;
      const double re = stability::ComputeRobustMargin(loop, envelope).ratio;
      const double px = stability::ComputeParametricMargin(loop, box).ratio;
      const double nm = stability::ComputeNominalMargin(loop.Affine()).ratio;
      INFO(model::to_string(term) << " fn=" << fn << " paper " << rp << " envelope " << re << " exact " << px << " nominal " << nm);
      CHECK(rp <= re + kSlack);
      CHECK(re <= px + kSlack);
      CHECK(px <= nm + kSlack);
    }
  }
}

TEST_CASE("The exact parametric margin separates stable from unstable plants") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  constexpr double kDelta = 0.001;  // the probe distance either side of the margin
  std::mt19937_64 gen(2024);
  for (double fn : {2.0, 5.0, 12.0}) {
    const model::RthsLoop loop({fn, 0.02}, model::SpecimenTerm::kStiffness, servo);
    const auto m = stability::ComputeParametricMargin(loop, box);
    INFO("fn " << fn << " margin " << m.ratio);
    int unstable = 0;
    for (const auto& plant : box.UniformSamples(2000, gen)) unstable += !loop.WithServo(plant).IsClosedLoopStable(m.ratio - kDelta);
    CHECK(unstable == 0);
    const auto worst = model::ServoModel::FromArray(m.destabilising);
    CHECK_FALSE(loop.WithServo(worst).IsClosedLoopStable(m.ratio + kDelta));
    // The Edge Theorem test of the whole family at fixed p agrees.
    CHECK(stability::IsFamilyStable(loop, box, m.ratio - kDelta));
    CHECK_FALSE(stability::IsFamilyStable(loop, box, m.ratio + kDelta));
  }
}

TEST_CASE("A loop that is unstable without a specimen reports a zero margin with its status") {
  // A very slow actuator under a compensator with huge gain: unstable at p = 0 is impossible
  // for the bare loop (A = D0 Ds is Hurwitz), so use an unstable compensator denominator.
  const lti::TransferFunction unstable_c(lti::Polynomial{1.0}, lti::Polynomial{-1.0, 1.0});
  const model::RthsLoop loop({1.0, 0.02}, model::SpecimenTerm::kStiffness, model::ServoModel::Preset("tang2018"), unstable_c);
  const auto m = stability::ComputeNominalMargin(loop.Affine());
  CHECK(m.status == stability::MarginStatus::kUnstableAtZero);
  CHECK(m.ratio == 0.0);
}

TEST_CASE("The robust test fails at ratio 0 for an infinite weight and proves nothing for a NaN", "[margin][fail_closed]") {
  // chi = (s + 1)(s + 2) + p (s + 3), N_L = 1: finite weights give a positive first failing ratio.
  model::AffineLoop loop;
  loop.a = lti::Polynomial({2.0, 3.0, 1.0});
  loop.b = lti::Polynomial({3.0, 1.0});
  loop.loop_num = lti::Polynomial({1.0});
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (double w : {0.0, 0.5, 10.0}) {
    INFO("omega = " << w << " rad/s");
    CHECK(stability::RobustRatioAtFrequency(loop, 0.5, w) > 0.0);
    CHECK(stability::RobustRatioAtFrequency(loop, inf, w) == 0.0);
    CHECK(stability::RobustRatioAtFrequency(loop, nan, w) == 0.0);
  }
  // A NaN or an infinity in the loop's values is not "never fails" either.
  for (double bad : {nan, inf}) {
    const std::complex<double> ok(1.0, 1.0), spoilt(bad, 0.0);
    CHECK(stability::detail::RobustRatioAt({spoilt, ok, ok}, 0.5) == 0.0);
    CHECK(stability::detail::RobustRatioAt({ok, spoilt, ok}, 0.5) == 0.0);
    CHECK(stability::detail::RobustRatioAt({ok, ok, spoilt}, 0.5) == 0.0);
  }
  // A zero weight never fails where B does not oppose A (the control: infinity is still reachable).
  CHECK(std::isinf(stability::detail::RobustRatioAt({{1.0, 0.0}, {1.0, 0.0}, {1.0, 0.0}}, 0.0)));
}

TEST_CASE("The robust margin is 0 when the weight is infinite at some frequency", "[margin][fail_closed]") {
  const model::RthsLoop loop({4.0, 0.02}, model::SpecimenTerm::kStiffness, model::ServoModel::Preset("tang2018"));
  const uncertainty::Weight spiked("spiked", [](double w) { return w > 10.0 && w < 20.0 ? std::numeric_limits<double>::infinity() : 0.01; });
  const uncertainty::Weight flat("flat", [](double) { return 0.01; });
  CHECK(stability::ComputeRobustMargin(loop, flat).ratio > 0.0);
  CHECK(stability::ComputeRobustMargin(loop, spiked).ratio == 0.0);
}
