// Tracking-controller design: a one-parameter design against a brute-force scan of that parameter,
// the objective recomputed through the analyses for every loop designed together, the baseline
// never beaten by a worse design, tightened constraints met on grids written here, SDOF loops,
// infeasible constraints, and the inputs refused.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "compensation/loop_compensator.hpp"
#include "design/controller_design.hpp"
#include "lti/stability_tests.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/tracking_margins.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;
using design::ControllerParameter;

namespace {

constexpr double kPi = 3.14159265358979323846;
// The certified lower bounds stop within the robust bounds' relative tolerance of the true margin
// (stability::RobustBoundOptions::relative_tolerance, 1 %): two nearly equal controllers' bounds
// can differ by that much, so a brute-force point may beat the design by up to it.
constexpr double kBoundTolerance = 0.01;
// The design's tracking error refines the largest of 200 grid points by golden-section search;
// the grid here is 100 times denser, so the two maxima agree to the golden section's tolerance.
constexpr double kTrackingSlack = 1e-6;
// The same function of the same inputs: only the summation order of nothing differs.
constexpr double kSame = 1e-12;

const std::string kLoops = std::string(RTHS_SOURCE_DIR) + "/studies/loops/";

model::LoopDescription BenchmarkCase(int c) { return model::ReadLoopFile(kLoops + fmt::format("benchmark_case{}_sample_controller.toml", c)); }

// The loop with the PI's and the lead's numbers set here, field by field.
model::LoopDescription WithController(model::LoopDescription loop, const std::vector<ControllerParameter>& free, const std::vector<double>& v) {
  for (std::size_t i = 0; i < free.size(); ++i) {
    auto& fb = *loop.controller.feedback;
    auto& ff = *loop.controller.feedforward;
    using Name = ControllerParameter::Name;
    switch (free[i].name) {
      case Name::kFeedbackKp: fb.kp = v[i]; break;
      case Name::kFeedbackKi: fb.ki = v[i]; break;
      case Name::kFeedforwardGain: ff.gain = v[i]; break;
      case Name::kFeedforwardZero: ff.zero = v[i]; break;
      case Name::kFeedforwardPole: ff.pole = v[i]; break;
      default: FAIL("not a parameter of the PI and lead");
    }
  }
  return loop;
}

// max over a uniform grid of (0, band] of |T(jw) - 1|, T = C_ff C_fb G / (1 + C_fb G) from the
// PI's and the lead's formulas and the plant's frequency response.
double DenseTrackingError(const model::LoopDescription& loop, double band_hz, int points = 20000) {
  const lti::TransferFunction g = loop.PlantAt();
  const auto& fb = *loop.controller.feedback;
  const auto& ff = *loop.controller.feedforward;
  double worst = 0.0;
  for (int k = 1; k <= points; ++k) {
    const double w = 2.0 * kPi * band_hz * k / points;
    const std::complex<double> s(0.0, w);
    const std::complex<double> c = fb.kp + fb.ki / s, f = ff.gain * (s + ff.zero) / (s + ff.pole), p = g.FrequencyResponse(w);
    worst = std::max(worst, std::abs(f * c * p / (1.0 + c * p) - 1.0));
  }
  return worst;
}

// The specimen scale margin's certified lower bound, as `rths margin --loop` computes it (without
// the delay margin's bounds, which it does not need).
double CertifiedScale(const model::LoopDescription& loop) {
  stability::MarginOptions o;
  o.compute_robust_delay = false;
  const auto s = stability::ComputeMdofLoop(loop, std::nullopt, "none", o);
  REQUIRE(s.robust_scale);
  REQUIRE(stability::IsCertified(*s.robust_scale));
  return s.robust_scale->lower_bound;
}

// |T(jw) - 1| from the formulas at the frequencies f_k = band k / points, k = 1..points.
std::vector<double> TrackingCurve(const model::LoopDescription& loop, double band_hz, int points) {
  const lti::TransferFunction g = loop.PlantAt();
  const auto& fb = *loop.controller.feedback;
  const auto& ff = *loop.controller.feedforward;
  std::vector<double> out;
  for (int k = 1; k <= points; ++k) {
    const double w = 2.0 * kPi * band_hz * k / points;
    const std::complex<double> s(0.0, w);
    const std::complex<double> c = fb.kp + fb.ki / s, f = ff.gain * (s + ff.zero) / (s + ff.pole), p = g.FrequencyResponse(w);
    out.push_back(std::abs(f * c * p / (1.0 + c * p) - 1.0));
  }
  return out;
}
// The default tracking bound: no worse than the baseline at each of the design's 200 frequencies
// of the band (or 1 %).
bool NoWorse(const model::LoopDescription& loop, const model::LoopDescription& baseline, double band_hz, double slack = 1e-9) {
  const auto d = TrackingCurve(loop, band_hz, 200), b = TrackingCurve(baseline, band_hz, 200);
  for (std::size_t k = 0; k < d.size(); ++k)
    if (d[k] > std::max(b[k], 0.01) * (1.0 + slack)) return false;
  return true;
}
// Feasible here: the continuous closed tracking loop D_fb D_g + N_fb N_g Hurwitz (PI: s D_g +
// (kp s + ki) N_g), the discrete one stable and the box certified (the analysis of the tracking
// loop), and the tracking error on the dense grid within the bound.
bool Feasible(const model::LoopDescription& loop, double max_error, double band_hz) {
  const lti::TransferFunction g = loop.PlantAt();
  const auto& fb = *loop.controller.feedback;
  if (!lti::IsHurwitz(lti::Polynomial{0.0, 1.0} * g.den() + lti::Polynomial{fb.ki, fb.kp} * g.num())) return false;
  const auto t = stability::ComputeTrackingMargins(loop);
  if (!t->discrete.stable || !t->box.certified_stable) return false;
  return DenseTrackingError(loop, band_hz) <= max_error;
}

// The benchmark's plant without a delay on an SDOF structure, with the sample controller.
const char* kSdofLoop = R"toml(
[parameters]
gain = 1.0261
a1b0 = 2.1283e13
a2 = 4.2297e6
a3 = { nominal = 3.3, sigma = 1.3 }
beta1 = { nominal = 425, sigma = 3.3 }
beta2 = { nominal = 9.9976e4, sigma = 3.3e3 }
me = 29.13
ce = 114.6
ke = { nominal = 1.19e6, sigma = 5.0e4 }
[actuator]
expression = "gain*a1b0/((s^2+beta1*s+beta2)*((s+a3)*(me*s^2+ce*s+ke)+a2*s)+a1b0)"
[uncertainty]
box_sigmas = 1.6
[structure]
damping_ratio = 0.02
[specimen]
term = "stiffness"
[controller]
sample_rate_hz = 4096
feedback = { kind = "pi", kp = 2, ki = 95 }
feedforward = { kind = "lead", gain = 50.8316336, zero = 168.6036181, pole = 8570.397339 }
)toml";

}  // namespace

TEST_CASE("A one-parameter design of feedback.kp reaches the best of a brute-force scan of kp") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(1)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp};
  o.max_evaluations = 40;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  REQUIRE(s.IsUsable());
  CHECK(s.evaluations <= o.max_evaluations);
  // The default bound: no worse than the baseline at every frequency of the band (no bound on the
  // largest error alone, which would let the feedforward's low-frequency gain fall).
  CHECK(std::isinf(s.max_tracking_error));
  CHECK(NoWorse(WithController(loops[0], o.free, s.design.values), loops[0], o.constraints.tracking_band_hz));
  // The brute force: kp over its whole default range [0.2, 20] in log steps, and densely where
  // the scan finds the feasible set (kp of 2 to 3.6: the tracking bound below, instability above).
  std::vector<double> kps;
  for (int i = 0; i <= 20; ++i) kps.push_back(0.2 * std::pow(100.0, i / 20.0));
  for (int i = 0; i <= 32; ++i) kps.push_back(2.0 + 1.6 * i / 32.0);
  double best = 0.0, best_kp = 0.0;
  for (double kp : kps) {
    const auto loop = WithController(loops[0], o.free, {kp});
    if (!Feasible(loop, std::numeric_limits<double>::infinity(), o.constraints.tracking_band_hz) ||
        !NoWorse(loop, loops[0], o.constraints.tracking_band_hz))
      continue;
    const double m = CertifiedScale(loop);
    if (m > best) best = m, best_kp = kp;
  }
  INFO("brute force: " << best << " at kp = " << best_kp);
  REQUIRE(best > 0.0);
  CHECK(s.design.objective >= best * (1.0 - kBoundTolerance));
  // The design's margin is the analysis's for its kp.
  CHECK_THAT(CertifiedScale(WithController(loops[0], o.free, s.design.values)), Catch::Matchers::WithinRel(s.design.objective, kSame));
}

TEST_CASE("Designed over two loops at once, the objective is the smaller certified margin and never below the baseline's") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(1), BenchmarkCase(4)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp, ControllerParameter::kFeedbackKi};
  o.constraints.tracking_band_hz = 5.0;
  o.max_evaluations = 20;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  REQUIRE(s.IsUsable());
  REQUIRE(s.baseline.feasible);
  CHECK(s.evaluations <= o.max_evaluations);
  // Baseline and design recomputed through the analysis, loop by loop.
  const double base_1 = CertifiedScale(loops[0]), base_4 = CertifiedScale(loops[1]);
  CHECK_THAT(s.baseline.objective, Catch::Matchers::WithinRel(std::min(base_1, base_4), kSame));
  const double design_1 = CertifiedScale(WithController(loops[0], o.free, s.design.values));
  const double design_4 = CertifiedScale(WithController(loops[1], o.free, s.design.values));
  CHECK_THAT(s.design.per_loop[0].certified_margin, Catch::Matchers::WithinRel(design_1, kSame));
  CHECK_THAT(s.design.per_loop[1].certified_margin, Catch::Matchers::WithinRel(design_4, kSame));
  CHECK_THAT(s.design.objective, Catch::Matchers::WithinRel(std::min(design_1, design_4), kSame));
  CHECK(s.design.objective >= s.baseline.objective);
  CHECK(s.better == (s.design.objective > s.baseline.objective));
  CHECK(s.certified_better == (s.design.objective > s.baseline.upper_bound));
  // Both loops under one controller: the values each loop's controller got are the design's.
  REQUIRE(s.controllers.size() == 2);
  for (const auto& c : s.controllers) {
    CHECK(c.feedback->kp == s.design.values[0]);
    CHECK(c.feedback->ki == s.design.values[1]);
  }
  for (const auto& loop : loops)
    CHECK(DenseTrackingError(WithController(loop, o.free, s.design.values), 5.0) <= s.max_tracking_error * (1.0 + kTrackingSlack));
}

TEST_CASE("A tracking-error bound the baseline breaks gives a design that meets it on a dense grid") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(1)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp, ControllerParameter::kFeedbackKi};
  o.constraints.max_tracking_error = 0.05;  // the sample controller's is 0.144 over 0-5 Hz
  o.constraints.tracking_band_hz = 5.0;
  o.max_evaluations = 30;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  CHECK_FALSE(s.baseline.feasible);
  CHECK(s.baseline.per_loop[0].violated == std::vector<std::string>{"max_tracking_error"});
  CHECK(DenseTrackingError(loops[0], 5.0) > 0.05);
  REQUIRE(s.IsUsable());
  const auto designed = WithController(loops[0], o.free, s.design.values);
  CHECK(DenseTrackingError(designed, 5.0) <= 0.05 * (1.0 + kTrackingSlack));
  CHECK_THAT(s.design.per_loop[0].tracking_error, Catch::Matchers::WithinRel(DenseTrackingError(designed, 5.0), kTrackingSlack));
  CHECK(Feasible(designed, 0.05 * (1.0 + kTrackingSlack), 5.0));
  CHECK_THAT(s.design.objective, Catch::Matchers::WithinRel(CertifiedScale(designed), kSame));
}

TEST_CASE("A phase-margin bound: every gain crossover of the designed discrete tracking loop meets it") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(1)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp};
  o.constraints.min_phase_margin_deg = -40.0;  // the sample controller's crossover at 62.7 Hz has -43.3 deg
  o.max_evaluations = 20;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  CHECK_FALSE(s.baseline.feasible);
  REQUIRE(s.IsUsable());
  const auto t = stability::ComputeTrackingMargins(WithController(loops[0], o.free, s.design.values));
  REQUIRE(t);
  REQUIRE_FALSE(t->discrete.crossovers.empty());
  double smallest = 1e9;
  for (const auto& c : t->discrete.crossovers) smallest = std::min(smallest, c.phase_margin_deg);
  CHECK(smallest >= -40.0);
  CHECK(s.design.per_loop[0].phase_margin_deg == smallest);
}

TEST_CASE("An SDOF loop: the objective is the smallest certified ratio margin over the natural frequencies") {
  const std::vector<model::LoopDescription> loops{model::ParseLoopText(kSdofLoop, "sdof_controller.toml")};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp};
  o.natural_frequencies_hz = {2.0, 5.0};
  o.max_evaluations = 15;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  REQUIRE(s.IsUsable());
  CHECK_FALSE(s.design.per_loop[0].mdof);
  const auto designed = WithController(loops[0], o.free, s.design.values);
  stability::MarginOptions m;
  m.natural_frequencies_hz = o.natural_frequencies_hz;
  const auto curve = stability::ComputeMarginCurve(designed, model::SpecimenTerm::kStiffness, stability::MakeLoopWeight("paper", designed),
                                                   std::nullopt, "none", m);
  double smallest = 1e9, at = 0.0;
  for (const auto& p : curve.points) {
    REQUIRE(p.robust_parametric);
    REQUIRE(stability::IsCertified(*p.robust_parametric));
    if (p.robust_parametric->lower_bound < smallest) smallest = p.robust_parametric->lower_bound, at = p.fn_hz;
  }
  CHECK_THAT(s.design.objective, Catch::Matchers::WithinRel(smallest, kSame));
  CHECK(s.design.per_loop[0].critical_fn_hz == at);
  CHECK(s.design.objective >= s.baseline.objective);
  CHECK(s.design.objective <= 1.0);  // a ratio margin
}

TEST_CASE("With a series compensator its noise gain is bounded and the tracking error is that of C T") {
  std::string text = model::ReadLoopFileText(kLoops + "benchmark_case1_sample_controller.toml");
  const std::string none = "[compensator]\nkind = \"none\"";
  REQUIRE(text.find(none) != std::string::npos);
  text.replace(text.find(none), none.size(), "[compensator]\nkind = \"lae\"\ndelay_steps = 4");
  const std::vector<model::LoopDescription> loops{model::ParseLoopText(text, "case1_lae.toml")};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp};
  o.constraints.tracking_band_hz = 5.0;
  o.max_evaluations = 4;
  const auto s = design::DesignController(loops, o);
  INFO(s.FullReport());
  REQUIRE(s.IsUsable());
  // C(z) of LAE at 4 steps: its own coefficients, evaluated here by Horner's rule.
  const auto c = compensation::MakeLoopCompensator(loops[0]).compensator.discrete();
  auto at = [&c](std::complex<double> z) {
    std::complex<double> n = 0.0, d = 0.0;
    for (double x : c.num().Descending()) n = n * z + x;
    for (double x : c.den().Descending()) d = d * z + x;
    return n / d;
  };
  CHECK_THAT(s.baseline.per_loop[0].hf_gain, Catch::Matchers::WithinRel(std::abs(at(-1.0)), kSame));
  CHECK(s.baseline.per_loop[0].pole_radius == 0.0);  // LAE is an FIR predictor
  const auto designed = WithController(loops[0], o.free, s.design.values);
  const lti::TransferFunction g = designed.PlantAt();
  const auto& fb = *designed.controller.feedback;
  const auto& ff = *designed.controller.feedforward;
  double worst = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    const double w = 2.0 * kPi * 5.0 * k / 20000;
    const std::complex<double> j(0.0, w), z = std::exp(std::complex<double>(0.0, w / 4096.0));
    const std::complex<double> pi = fb.kp + fb.ki / j, lead = ff.gain * (j + ff.zero) / (j + ff.pole), p = g.FrequencyResponse(w);
    worst = std::max(worst, std::abs(at(z) * lead * pi * p / (1.0 + pi * p) - 1.0));
  }
  CHECK_THAT(s.design.per_loop[0].tracking_error, Catch::Matchers::WithinRel(worst, kTrackingSlack));
  // A noise-gain bound below the compensator's |C(-1)|: nothing the controller does can meet it.
  o.constraints.max_hf_gain = 2.0;
  const auto capped = design::DesignController(loops, o);
  CHECK_FALSE(capped.IsUsable());
  CHECK(capped.unmet == std::vector<std::string>{"max_hf_gain"});
}

TEST_CASE("Constraints no candidate meets make the design infeasible, naming them") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(1)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp};
  o.constraints.max_tracking_error = 1e-4;
  o.max_evaluations = 3;
  const auto s = design::DesignController(loops, o);
  CHECK_FALSE(s.IsUsable());
  CHECK(s.status == design::ControllerDesignStatus::kInfeasible);
  CHECK(s.unmet == std::vector<std::string>{"max_tracking_error"});
  CHECK_THAT(s.message, Catch::Contains("max_tracking_error = 0.0001"));
  CHECK_THAT(s.BriefReport(), Catch::Contains("infeasible"));
}

TEST_CASE("The design is deterministic: the same inputs give the same design and the same counts") {
  const std::vector<model::LoopDescription> loops{BenchmarkCase(2)};
  design::ControllerDesignOptions o;
  o.free = {ControllerParameter::kFeedbackKp, ControllerParameter::kFeedforwardZero};
  o.max_evaluations = 8;
  const auto a = design::DesignController(loops, o);
  const auto b = design::DesignController(loops, o);
  REQUIRE(a.IsUsable());
  CHECK(a.status == design::ControllerDesignStatus::kBudgetExhausted);
  CHECK(a.evaluations == o.max_evaluations);
  CHECK(a.design.values == b.design.values);
  CHECK(a.design.objective == b.design.objective);
  CHECK(a.evaluations == b.evaluations);
  CHECK(a.candidates == b.candidates);
}

TEST_CASE("The controller's numbers by name, the default free set and the default ranges") {
  CHECK(design::ParseControllerParameters("feedback.kp,feedforward.pole,feedback.kp") ==
        std::vector<ControllerParameter>{ControllerParameter::kFeedbackKp, ControllerParameter::kFeedforwardPole});
  CHECK_THROWS_WITH(design::ParseControllerParameters("feedback.kx"), Catch::Contains("feedback.kx") && Catch::Contains("feedforward.zero"));
  const auto loop = BenchmarkCase(1);
  CHECK(design::DefaultControllerParameters(loop.controller) ==
        std::vector<ControllerParameter>{ControllerParameter::kFeedbackKp, ControllerParameter::kFeedbackKi, ControllerParameter::kFeedforwardGain,
                                         ControllerParameter::kFeedforwardZero});
  model::ControllerDescription pid = loop.controller;
  pid.feedback->kind = "pid";
  CHECK(design::DefaultControllerParameters(pid).size() == 5);
  CHECK(design::ControllerValue(loop.controller, ControllerParameter::kFeedforwardPole, "x") == 8570.397339);
  CHECK_THROWS_WITH(design::ControllerValue(loop.controller, ControllerParameter::kFeedbackKd, "case1.toml"),
                    Catch::Contains("case1.toml") && Catch::Contains("feedback.kd") && Catch::Contains("\"pi\""));
  const auto r = design::DefaultControllerRange(ControllerParameter::kFeedbackKi, 95.0);
  CHECK(r.lower == 9.5);
  CHECK(r.upper == 950.0);
  CHECK(r.log_scale);
  const auto n = design::DefaultControllerRange(ControllerParameter::kFeedforwardZero, -10.0);
  CHECK(n.lower == -100.0);
  CHECK(n.upper == -1.0);
  CHECK_THROWS_WITH(design::DefaultControllerRange(ControllerParameter::kFeedbackKi, 0.0), Catch::Contains("feedback.ki"));
}

TEST_CASE("Loops that cannot share a controller and bad options are refused naming the loop or the field") {
  const auto a = BenchmarkCase(1);
  auto slow = BenchmarkCase(2);
  slow.source = "case2_at_2048.toml";
  slow.controller.sample_rate_hz = 2048.0;
  CHECK_THROWS_WITH(design::CheckSharedController({a, slow}), Catch::Contains("case2_at_2048.toml") && Catch::Contains("sample_rate_hz"));
  auto bare = a;
  bare.source = "bare.toml";
  bare.controller = {};
  CHECK_THROWS_WITH(design::CheckSharedController({a, bare}), Catch::Contains("bare.toml") && Catch::Contains("[controller]"));
  const auto sdof = model::ParseLoopText(kSdofLoop, "sdof.toml");
  CHECK_THROWS_WITH(design::CheckSharedController({a, sdof}), Catch::Contains("sdof.toml") && Catch::Contains("SDOF"));
  auto other = BenchmarkCase(3);
  other.source = "kp3.toml";
  other.controller.feedback->kp = 3.0;
  CHECK_THROWS_WITH(design::ControllerStart({a, other}, {ControllerParameter::kFeedbackKp}), Catch::Contains("kp3.toml") && Catch::Contains("feedback.kp"));
  CHECK(design::ControllerStart({a, other}, {ControllerParameter::kFeedbackKi}) == std::vector<double>{95.0});

  design::ControllerDesignOptions o;
  o.ranges = {{ControllerParameter::kFeedbackKp, 3.0, 1.0, true}};
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("feedback.kp") && Catch::Contains("lower < upper"));
  o.ranges = {{ControllerParameter::kFeedbackKp, -1.0, 1.0, true}};
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("must not contain 0"));
  o.ranges.clear();
  o.max_evaluations = 0;
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("max_evaluations"));
  o.max_evaluations = 10;
  o.constraints.max_tracking_error = 0.0;
  CHECK_THROWS_WITH(o.Validate(), Catch::Contains("max_tracking_error"));
  o.constraints.max_tracking_error.reset();
  o.constraints.tracking_band_hz = 3000.0;  // above 4096 Hz's Nyquist frequency
  CHECK_THROWS_WITH(design::DesignController({a}, o), Catch::Contains("tracking_band_hz") && Catch::Contains("2048"));
  o.constraints.tracking_band_hz = 20.0;
  o.free = {ControllerParameter::kFeedbackKp};
  o.ranges = {{ControllerParameter::kFeedforwardPole, 1000.0, 9000.0, true}};
  CHECK_THROWS_WITH(design::DesignController({a}, o), Catch::Contains("feedforward.pole") && Catch::Contains("not free"));
  o.ranges.clear();
  design::ControllerDesignOptions sdof_options;
  CHECK_THROWS_WITH(design::DesignController({sdof}, sdof_options), Catch::Contains("natural_frequencies_hz"));
}
