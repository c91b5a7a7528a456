#include <catch2/catch.hpp>

#include <cctype>
#include <cmath>
#include <complex>
#include <map>
#include <random>
#include <stdexcept>
#include <string>

#include "compensation/compensator.hpp"

using namespace rths;
using compensation::CompensatorKind;
using compensation::CompensatorOptions;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kDt = 0.5e-3;  // Section 4: 2000 Hz

CompensatorOptions Options(CompensatorKind kind) {
  CompensatorOptions o;
  o.kind = kind;
  return o;
}

// A small evaluator for the LaTeX GiNaC prints (sums, implicit products, powers in braces,
// \frac, the symbols \beta \gamma \tau \Delta t), written independently of the symbolic module
// so that the printed formula itself is checked.
class LatexEvaluator {
 public:
  LatexEvaluator(std::string text, std::map<std::string, double> values) : s_(std::move(text)), values_(std::move(values)) {}
  double Evaluate() {
    const double v = Sum();
    Skip();
    if (i_ != s_.size()) throw std::runtime_error("trailing LaTeX at " + s_.substr(i_));
    return v;
  }

 private:
  void Skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool Peek(char c) {
    Skip();
    return i_ < s_.size() && s_[i_] == c;
  }
  double Sum() {
    double v = 0.0;
    double sign = 1.0;
    if (Peek('-')) { ++i_; sign = -1.0; } else if (Peek('+')) { ++i_; }
    v = sign * Product();
    while (true) {
      if (Peek('+')) { ++i_; v += Product(); }
      else if (Peek('-')) { ++i_; v -= Product(); }
      else return v;
    }
  }
  bool StartsFactor() {
    Skip();
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    return std::isdigit(static_cast<unsigned char>(c)) || c == '\\' || c == '{' || c == '(' || std::isalpha(static_cast<unsigned char>(c));
  }
  double Product() {
    double v = Power();
    while (true) {
      Skip();
      if (s_.compare(i_, 5, "\\cdot") == 0) { i_ += 5; v *= Power(); continue; }
      if (!StartsFactor()) return v;
      v *= Power();
    }
  }
  double Power() {
    double base = Primary();
    if (Peek('^')) {
      ++i_;
      return std::pow(base, Primary());
    }
    return base;
  }
  double Primary() {
    Skip();
    const char c = s_[i_];
    if (c == '{' || c == '(') {
      ++i_;
      const double v = Sum();
      Skip();
      ++i_;  // the matching } or )
      return v;
    }
    if (std::isdigit(static_cast<unsigned char>(c))) {
      std::size_t used = 0;
      const double v = std::stod(s_.substr(i_), &used);
      i_ += used;
      return v;
    }
    if (s_.compare(i_, 5, "\\frac") == 0) {
      i_ += 5;
      const double a = Primary();
      return a / Primary();
    }
    for (const auto& [name, value] : values_)
      if (s_.compare(i_, name.size(), name) == 0) {
        i_ += name.size();
        return value;
      }
    throw std::runtime_error("unknown LaTeX at " + s_.substr(i_));
  }
  std::string s_;
  std::map<std::string, double> values_;
  std::size_t i_ = 0;
};

// Table 2 as printed in the paper, typed in directly (descending powers z^4..z^0).
void PaperTable2(double b, double g, double dt, double tau, double num[5], double den[5]) {
  const double d3 = dt * dt * dt, d2 = dt * dt;
  num[0] = 0.0;
  num[1] = (4 * b + 2 * g + 1) * d3 + (6 * b + 2 * g + 2) * tau * d2 + (6 * b + 1) * tau * tau * dt + 2 * b * tau * tau * tau;
  num[2] = (-10 * b - 2 * g + 1) * d3 - (18 * b + 4 * g + 2) * tau * d2 - (18 * b + 2) * tau * tau * dt - 6 * b * tau * tau * tau;
  num[3] = 8 * b * d3 + (18 * b + 2 * g) * tau * d2 + (18 * b + 1) * tau * tau * dt + 6 * b * tau * tau * tau;
  num[4] = -2 * b * d3 - 6 * b * tau * d2 - 6 * b * tau * tau * dt - 2 * b * tau * tau * tau;
  den[0] = 2 * b * d3;
  den[1] = (-4 * b + 2 * g + 1) * d3;
  den[2] = (2 * b - 2 * g + 1) * d3;
  den[3] = 0.0;
  den[4] = 0.0;
}

}  // namespace

TEST_CASE("LAE from Table 2 with the estimated tau of Eq. 12 meets Eq. 17's b2 and b0 at their printed precision, not b1") {
  CompensatorOptions o = Options(CompensatorKind::kLae);
  // tau = 11.849 ms, the estimated delay of Eq. 12 (EstimateDelay; NOTES.md back-derives ~11.85
  // ms from Eq. 17 itself, so this value is not printed in the paper).
  o.delay_s = compensation::EstimateDelay(model::ServoModel::Preset("tang2018")).delay_s;
  const auto c = compensation::MakeCompensator(o);
  // Eq. 17 prints one decimal: a printed value agrees when ours is within half a unit of it.
  constexpr double kHalfUnit = 0.05;
  const auto num = c.discrete().num().Descending();
  const auto den = c.discrete().den().Descending();
  REQUIRE(num.size() == 3);  // minimal realisation: z^2 ... over z^2
  REQUIRE(den.size() == 3);
  CHECK_THAT(num[0], WithinAbs(317.3, kHalfUnit));
  CHECK_THAT(num[2], WithinAbs(292.6, kHalfUnit));
  // Ours is -609.0: b1 does not agree at its printed precision (the reproduction table says so).
  CHECK_FALSE(std::abs(num[1] - (-608.8)) <= kHalfUnit);
  constexpr double kDcRel = 1e-12;  // C(1) = 1 by construction, to rounding of sums of order 1e3
  CHECK_THAT(num[0] + num[1] + num[2], WithinAbs(1.0, kDcRel * 1e3));
  // Back-derived from Eq. 17 (not printed): b1 = -(n^2 + 2n) = -608.8 gives n = tau/dt = 23.6946
  // (tau = 11.847 ms), at which all three printed coefficients agree at half a unit.
  o.delay_s = 23.6946 / o.sample_rate_hz;
  const auto back = compensation::MakeCompensator(o).discrete().num().Descending();
  CHECK_THAT(back[0], WithinAbs(317.3, kHalfUnit));
  CHECK_THAT(back[1], WithinAbs(-608.8, kHalfUnit));
  CHECK_THAT(back[2], WithinAbs(292.6, kHalfUnit));
  CHECK(den[0] == 1.0);
  CHECK(den[1] == 0.0);
  CHECK(den[2] == 0.0);
}

TEST_CASE("LAE with exactly 24 delay steps is (325 z^2 - 624 z + 300)/z^2") {
  const auto c = compensation::MakeCompensator(Options(CompensatorKind::kLae));
  constexpr double kRoundingRel = 1e-12;  // integers from a few double products
  const auto num = c.discrete().num().Descending();
  REQUIRE(num.size() == 3);
  CHECK_THAT(num[0], WithinRel(325.0, kRoundingRel));
  CHECK_THAT(num[1], WithinRel(-624.0, kRoundingRel));
  CHECK_THAT(num[2], WithinRel(300.0, kRoundingRel));
  CHECK(c.discrete().den().Descending() == std::vector<double>{1.0, 0.0, 0.0});
  CHECK(c.discrete().sample_time_s() == kDt);
}

TEST_CASE("LAE keeps its full order when beta > 0 (no coefficient vanishes)") {
  CompensatorOptions o = Options(CompensatorKind::kLae);
  // Table 2's denominator is z^2 (2 beta z^2 + (2 gamma + 1 - 4 beta) z + 2 beta - 2 gamma + 1): its
  // root product is 1 for gamma = 1/2 (never strictly stable) and it has a root at z = -1 when
  // beta = gamma / 2, so a stable beta > 0 needs gamma > 1/2 and beta > gamma / 2.
  o.beta = 0.4;
  o.gamma = 0.6;
  const auto c = compensation::MakeCompensator(o);
  CHECK(c.discrete().num().degree() == 3);  // Table 2 has no z^4 term in the numerator
  CHECK(c.discrete().den().degree() == 4);
  CHECK(c.is_stable());
  o.beta = 1.0 / 6.0;  // linear acceleration with gamma = 1/2: a pole at -3.73
  o.gamma = 0.5;
  CHECK_THROWS_AS(compensation::MakeCompensator(o), std::invalid_argument);
}

TEST_CASE("IC is Eq. 18 and PLC is Eq. 20 with W1 = 3, W2 = 2, alpha = 24") {
  constexpr double kRoundingRel = 1e-12;
  const auto ic = compensation::MakeCompensator(Options(CompensatorKind::kIc));
  CHECK(ic.discrete().num().Descending() == std::vector<double>{25.0, -24.0});
  CHECK(ic.discrete().den().Descending() == std::vector<double>{1.0, 0.0});
  const auto plc = compensation::MakeCompensator(Options(CompensatorKind::kPlc));
  // C(z) is stored with a monic denominator: Eq. 20 divided by W1 = 3.
  const auto num = plc.discrete().num().Descending();
  const auto den = plc.discrete().den().Descending();
  REQUIRE(num.size() == 3);
  REQUIRE(den.size() == 3);
  const double eq20_num[3] = {147.0, -142.0, 1.0}, eq20_den[3] = {3.0, 2.0, 1.0};
  for (int i = 0; i < 3; ++i) {
    CHECK_THAT(3.0 * num[i], WithinRel(eq20_num[i], kRoundingRel));
    CHECK_THAT(3.0 * den[i], WithinRel(eq20_den[i], kRoundingRel));
  }
  CHECK(plc.is_stable());
}

TEST_CASE("Every compensator has unit DC gain, for random settings too") {
  std::mt19937_64 gen(20260317);
  std::uniform_real_distribution<double> beta(0.0, 0.5), gamma(0.5, 1.0), tau(1e-3, 30e-3), w(1.5, 6.0);
  constexpr double kDcRel = 1e-9;  // rounding in sums of coefficients of order 1e3
  for (int trial = 0; trial < 20; ++trial) {
    for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
      CompensatorOptions o = Options(kind);
      o.beta = beta(gen);
      o.gamma = gamma(gen);
      o.delay_s = tau(gen);
      o.w1 = w(gen);
      o.w2 = 0.3 * o.w1;
      o.allow_unstable = true;  // some random Newmark pairs give a marginal denominator
      const auto c = compensation::MakeCompensator(o);
      INFO(compensation::to_string(kind) << " trial " << trial);
      CHECK_THAT(c.dc_gain(), WithinRel(1.0, kDcRel));
      CHECK_THAT(c.continuous().DcGain(), WithinRel(1.0, kDcRel));
    }
  }
}

TEST_CASE("Table 2's printed LaTeX evaluates to the paper's formulas at random parameters") {
  const auto formulas = compensation::LaeTable2Formulas();
  REQUIRE(formulas.numerator_latex.size() == 5);
  REQUIRE(formulas.denominator_latex.size() == 5);
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> beta(0.0, 0.5), gamma(0.5, 1.0), dt(1e-4, 2e-3), tau(1e-3, 30e-3);
  // Each coefficient is a sum of at most ~10 terms of like magnitude: a few ulps.
  constexpr double kRel = 1e-12;
  for (int trial = 0; trial < 10; ++trial) {
    const double b = beta(gen), g = gamma(gen), d = dt(gen), t = tau(gen);
    double num[5], den[5];
    PaperTable2(b, g, d, t, num, den);
    const std::map<std::string, double> values{{"\\beta", b}, {"\\gamma", g}, {"\\Delta t", d}, {"\\tau", t}};
    const double scale = d * d * d + t * t * t;  // magnitude of the coefficients
    for (int k = 0; k < 5; ++k) {
      INFO("z^" << 4 - k << ": " << formulas.numerator_latex[k] << " | " << formulas.denominator_latex[k]);
      CHECK_THAT(LatexEvaluator(formulas.numerator_latex[k], values).Evaluate(), WithinAbs(num[k], kRel * 100 * scale));
      CHECK_THAT(LatexEvaluator(formulas.denominator_latex[k], values).Evaluate(), WithinAbs(den[k], kRel * scale));
    }
    std::vector<double> n, dd;
    compensation::LaeTable2Coefficients(b, g, d, t, &n, &dd);
    for (int k = 0; k < 5; ++k) {
      CHECK_THAT(n[k], WithinAbs(num[k], kRel * 100 * scale));
      CHECK_THAT(dd[k], WithinAbs(den[k], kRel * scale));
    }
  }
}

TEST_CASE("The symbolic Tustin equivalent equals lti::TransferFunction::TustinToContinuous") {
  // Both are the same substitution; they differ by rounding only.
  constexpr double kCrossCheck = 1e-9;
  for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
    const auto c = compensation::MakeCompensator(Options(kind));
    INFO(compensation::to_string(kind));
    CHECK(c.tustin_cross_check() < kCrossCheck);
    const auto numeric = c.discrete().TustinToContinuous();
    const auto a = c.continuous().num().Descending(), b = numeric.num().Descending();
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) CHECK_THAT(a[i], WithinRel(b[i], kCrossCheck));
    // Tustin is exact at the warped frequency (2/T) tan(w T / 2).
    for (double f : {10.0, 100.0, 600.0}) {
      const double w = 2.0 * M_PI * f, warped = 2.0 / kDt * std::tan(w * kDt / 2.0);
      const auto d = c.discrete().FrequencyResponse(w);
      CHECK(std::abs(c.continuous().FrequencyResponse(warped) - d) < kCrossCheck * std::abs(d));
    }
  }
}

TEST_CASE("Tustin and discrete responses agree within 1 dB and 5 degrees up to at least 250 Hz (Section 4.2)") {
  for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
    const auto c = compensation::MakeCompensator(Options(kind));
    INFO(compensation::to_string(kind) << " agreement limit " << c.agreement_limit_hz() << " Hz");
    CHECK(c.agreement_limit_hz() >= 250.0);  // the paper: "fits well when the frequency is smaller than 250 Hz"
    CHECK(c.agreement_limit_hz() < 1000.0);  // they part before Nyquist
    // Just above the limit one of the two bounds is exceeded.
    const double w = 2.0 * M_PI * c.agreement_limit_hz() * 1.001;
    const auto d = c.discrete().FrequencyResponse(w), s = c.continuous().FrequencyResponse(w);
    const double gain_db = std::abs(20.0 * std::log10(std::abs(s) / std::abs(d)));
    const double phase_deg = std::abs(std::arg(s / d)) * 180.0 / M_PI;
    CHECK((gain_db > 1.0 || phase_deg > 5.0));
  }
  const auto none = compensation::MakeCompensator(Options(CompensatorKind::kNone));
  CHECK(none.agreement_limit_hz() == 1000.0);
  // What the sweep finds for C = 1, which MakeCompensator no longer runs for it.
  CHECK(none.agreement_limit_hz() == compensation::AgreementLimitHz(none.discrete(), none.continuous()));
  CHECK(none.tustin_cross_check() == 0.0);
}

TEST_CASE("Delay estimation: the largest phase delay over 0.1-30 Hz gives Eq. 17's 11.85 ms / 24 steps and Eq. 22's 18 steps") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto e = compensation::EstimateDelay(servo);
  // Section 4.1 prints 11.83 ms; at half a unit of its last digit (0.005 ms) ours, 11.849 ms,
  // does not agree. The 11.85 ms here is back-derived from Eq. 17 (NOTES.md), not printed:
  // compared at half a unit of its own last digit.
  constexpr double kHalfUnitS = 0.005e-3;
  CHECK_FALSE(std::abs(e.delay_s - 11.83e-3) <= kHalfUnitS);
  CHECK_THAT(e.delay_s, WithinAbs(11.85e-3, kHalfUnitS));
  CHECK(e.delay_steps == 24);
  CHECK(e.rule.find("largest phase delay") != std::string::npos);
  constexpr double kPeakHz = 1.0;  // the maximum is flat; NOTES.md: "near 20 Hz"
  CHECK_THAT(e.max_phase_delay_frequency_hz, WithinAbs(20.0, kPeakHz));
  compensation::DelayEstimateOptions at20;
  at20.rule = compensation::DelayRule::kPhaseDelayAtFrequency;
  CHECK_THAT(compensation::EstimateDelay(servo, at20).delay_s, WithinAbs(11.85e-3, kHalfUnitS));
  // The phase delay tends to a1/a0 at DC.
  constexpr double kLowFrequencyRel = 1e-4;
  CHECK_THAT(compensation::PhaseDelayS(servo, 2.0 * M_PI * 0.01), WithinRel(servo.a1() / servo.a0(), kLowFrequencyRel));
  CHECK(e.min_phase_delay_s <= e.delay_s);
  CHECK(e.max_phase_delay_s >= e.delay_s);
  // The experimental plant (Eq. 22): "approximate constant delay of 18 time steps" (Section 5.1).
  compensation::DelayEstimateOptions band;
  band.rule = compensation::DelayRule::kBandMean;
  const auto x = compensation::EstimateDelay(model::ServoModel::Preset("experimental"));
  CHECK(x.delay_steps == 18);
  const auto xb = compensation::EstimateDelay(model::ServoModel::Preset("experimental"), band);
  CHECK(xb.rule.find("mean") != std::string::npos);
  CHECK(xb.delay_s < x.delay_s);
}

TEST_CASE("Bad compensator settings are refused with the field named") {
  auto throws_naming = [](CompensatorOptions o, const std::string& what) {
    try {
      compensation::MakeCompensator(o);
      FAIL("no exception for " << what);
    } catch (const std::invalid_argument& e) {
      CHECK(std::string(e.what()).find(what) != std::string::npos);
    }
  };
  CompensatorOptions o = Options(CompensatorKind::kLae);
  o.delay_steps = 0;
  throws_naming(o, "delay_steps");
  o = Options(CompensatorKind::kIc);
  o.delay_s = -1e-3;
  throws_naming(o, "delay_s");
  o = Options(CompensatorKind::kIc);
  o.sample_rate_hz = 0.0;
  throws_naming(o, "sample_rate_hz");
  o = Options(CompensatorKind::kLae);
  o.beta = -0.1;
  throws_naming(o, "beta");
  o.beta = 0.6;
  throws_naming(o, "beta");
  o = Options(CompensatorKind::kLae);
  o.gamma = 0.4;
  throws_naming(o, "gamma");
  CHECK_THROWS_AS(compensation::ParseCompensatorKind("smith"), std::invalid_argument);
  CHECK(compensation::ParseCompensatorKind("plc") == CompensatorKind::kPlc);
}

TEST_CASE("An unstable PLC is refused unless allowed, and is then reported as unstable") {
  CompensatorOptions o = Options(CompensatorKind::kPlc);
  o.w1 = 0.5;  // 0.5 z^2 + 2 z + 1 has a root at z = -3.41
  o.w2 = 2.0;
  try {
    compensation::MakeCompensator(o);
    FAIL("unstable PLC accepted");
  } catch (const std::invalid_argument& e) {
    CHECK(std::string(e.what()).find("unstable") != std::string::npos);
  }
  o.allow_unstable = true;
  const auto c = compensation::MakeCompensator(o);
  CHECK_FALSE(c.is_stable());
  constexpr double kDcRel = 1e-12;
  CHECK_THAT(c.dc_gain(), WithinRel(1.0, kDcRel));
}

TEST_CASE("A compensator built without its description has the full build's C(z) and C(s) and refuses the description") {
  // The forms behind C(z) and C(s) are kept per kind (LAE: per beta and gamma). Interleaving
  // settings checks that a kept form is never another setting's: each build equals the full
  // build of the same options, and the LAE of another beta differs.
  auto same = [](const lti::TransferFunction& a, const lti::TransferFunction& b) {
    REQUIRE(a.num().degree() == b.num().degree());
    REQUIRE(a.den().degree() == b.den().degree());
    for (int i = 0; i <= a.num().degree(); ++i) CHECK(a.num()[i] == b.num()[i]);
    for (int i = 0; i <= a.den().degree(); ++i) CHECK(a.den()[i] == b.den()[i]);
  };
  std::vector<CompensatorOptions> settings;
  for (double beta : {0.0, 0.25, 1.0 / 6.0})
    for (int steps : {18, 24}) {
      CompensatorOptions o;
      o.kind = CompensatorKind::kLae;
      o.beta = beta;
      o.delay_steps = steps;
      o.allow_unstable = true;  // beta = 1/4 puts two poles on z = -1
      settings.push_back(o);
    }
  for (CompensatorKind kind : {CompensatorKind::kIc, CompensatorKind::kPlc, CompensatorKind::kNone}) {
    CompensatorOptions o;
    o.kind = kind;
    o.delay_steps = 12;
    settings.push_back(o);
  }
  CompensatorOptions custom;
  custom.kind = CompensatorKind::kCustom;
  custom.numerator_z = {2.5, -1.5};
  custom.denominator_z = {1.0, 0.0};
  settings.push_back(custom);
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& o : settings) {
      INFO(compensation::to_string(o.kind) << " beta " << o.beta << " steps " << o.delay_steps << " pass " << pass);
      const auto numbers = compensation::MakeCompensator(o, compensation::CompensatorDetail::kTransferFunctions);
      const auto full = compensation::MakeCompensator(o);
      same(numbers.discrete(), full.discrete());
      same(numbers.continuous(), full.continuous());
      CHECK(numbers.is_stable() == full.is_stable());
      CHECK(full.described());
      CHECK_FALSE(numbers.described());
      CHECK_THROWS_AS(numbers.latex(), std::logic_error);
      CHECK_THROWS_AS(numbers.latex_numeric(), std::logic_error);
      CHECK_THROWS_AS(numbers.agreement_limit_hz(), std::logic_error);
      CHECK_THROWS_AS(numbers.tustin_cross_check(), std::logic_error);
      // The same C(z) written as a custom compensator (built from its coefficients, never kept)
      // has the same Tustin equivalent.
      CompensatorOptions as_custom;
      as_custom.kind = CompensatorKind::kCustom;
      as_custom.allow_unstable = true;
      const auto& d = full.discrete();
      for (int i = d.num().degree(); i >= 0; --i) as_custom.numerator_z.push_back(d.num()[i]);
      for (int i = d.den().degree(); i >= 0; --i) as_custom.denominator_z.push_back(d.den()[i]);
      const auto reference = compensation::MakeCompensator(as_custom, compensation::CompensatorDetail::kTransferFunctions);
      for (double w : {1.0, 10.0, 100.0}) {
        const std::complex<double> a = numbers.continuous().FrequencyResponse(w), b = reference.continuous().FrequencyResponse(w);
        CHECK(std::abs(a - b) <= 1e-9 * std::abs(b));
      }
    }
  // LAE of another beta is another compensator: the kept forms are per beta.
  const double w = 2.0 * 3.141592653589793 * 50.0;
  CHECK(std::abs(compensation::MakeCompensator(settings[0]).continuous().FrequencyResponse(w) -
                 compensation::MakeCompensator(settings[2]).continuous().FrequencyResponse(w)) > 1e-3);
}
