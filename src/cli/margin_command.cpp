// `rths margin`: nominal, robust and exact parametric margins over natural frequency.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/loop_margin.hpp"
#include "cli/margin_json.hpp"
#include "compensation/compensator.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_curve.hpp"
#include "stability/sampled_data_margin.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

constexpr int kNotGiven = std::numeric_limits<int>::min();

struct MarginFlags {
  std::string servo, servo_preset, term = "stiffness", fn = "1", weight = "paper", pole_rule = "least-damped-pair";
  std::string compensator = "none", json, delay, integrator = "central_difference";
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  double beta = 0.0, gamma = 0.5, w1 = 3.0, w2 = 2.0;
  int delay_steps = kNotGiven;  // 24 when a compensator is asked and neither --delay-steps nor --delay is given
  bool no_parametric = false, allow_unstable = false, sampled_data = false;
  std::string loop;                 // --loop FILE
  std::vector<double> custom_num, custom_den;  // a loop file's custom C(z), descending powers of z
  std::set<std::string> given;      // the flags given on the command line (they override the loop file)
};

// The compensator of the flags; `estimate` receives the delay estimate when --delay auto.
compensation::Compensator BuildCompensator(const MarginFlags& f, const model::ServoModel& servo,
                                           std::optional<compensation::DelayEstimate>* estimate) {
  compensation::CompensatorOptions o;
  try {
    o.kind = compensation::ParseCompensatorKind(f.compensator);
  } catch (const std::invalid_argument&) {
    throw UsageError("--compensator = '" + f.compensator + "': must be none, lae, ic, plc or custom (custom: a loop file's C(z))");
  }
  if (o.kind == compensation::CompensatorKind::kCustom && f.custom_num.empty())
    throw UsageError("--compensator custom: give the C(z) coefficients in a loop file's [compensator] table (numerator, denominator)");
  if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
  o.sample_rate_hz = f.sample_rate_hz;
  if (!f.delay.empty() && f.delay_steps != kNotGiven) throw UsageError("--delay and --delay-steps: give one of them, not both");
  o.delay_steps = f.delay_steps != kNotGiven ? f.delay_steps : 24;
  if (f.delay == "auto") {
    compensation::DelayEstimateOptions d;
    d.sample_rate_hz = f.sample_rate_hz;
    *estimate = compensation::EstimateDelay(servo, d);
    o.delay_s = (*estimate)->delay_s;
  } else if (!f.delay.empty()) {
    o.delay_s = ParseNumber(f.delay, "--delay");
    if (!(o.delay_s > 0.0)) throw UsageError(fmt::format("--delay = {:g} s: must be > 0 (or auto)", o.delay_s));
  }
  o.beta = f.beta;
  o.gamma = f.gamma;
  o.w1 = f.w1;
  o.w2 = f.w2;
  o.allow_unstable = f.allow_unstable;
  o.numerator_z = f.custom_num;
  o.denominator_z = f.custom_den;
  try {
    return compensation::MakeCompensator(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--compensator ") + f.compensator + ": " + e.what());
  }
}

void RunMargin(const MarginFlags& f);

// `--loop FILE`: flags given on the command line override the file's values. An SDOF loop whose
// actuator is Eq. 1 without delay runs the Eq. 1 engine (Edge Theorem, fitted weights, sampled
// data) exactly as --servo does; every other loop runs the general loop engine.
void RunMarginOfLoop(const MarginFlags& f) {
  if (!f.servo.empty() || !f.servo_preset.empty())
    throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
  model::LoopDescription loop = model::ReadLoopFile(f.loop);
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  if (given("--uncertainty")) loop.relative_uncertainty = f.uncertainty;
  if (given("--damping-ratio") || !loop.damping_ratio) loop.damping_ratio = f.damping_ratio;
  auto& c = loop.compensator;
  if (given("--compensator")) c.kind = f.compensator;
  if (given("--delay-steps") || given("--delay")) {
    c.delay_steps.reset();
    c.delay_s.reset();
    c.delay_auto = false;
  }
  if (given("--delay-steps")) c.delay_steps = f.delay_steps;
  if (given("--delay")) {
    if (f.delay == "auto") c.delay_auto = true;
    else c.delay_s = ParseNumber(f.delay, "--delay");
  }
  if (given("--sample-rate")) c.sample_rate_hz = f.sample_rate_hz;
  if (given("--beta")) c.beta = f.beta;
  if (given("--gamma")) c.gamma = f.gamma;
  if (given("--w1")) c.w1 = f.w1;
  if (given("--w2")) c.w2 = f.w2;
  const std::string term = given("--term") || !loop.term ? f.term : model::to_string(*loop.term);
  const auto servo = loop.FourPoleServo();
  if (servo && !loop.is_mdof()) {
    MarginFlags g = f;
    g.loop.clear();
    const auto& a = servo->coefficients();
    g.servo = fmt::format("{:.17g},{:.17g},{:.17g},{:.17g}", a[0], a[1], a[2], a[3]);
    g.uncertainty = loop.relative_uncertainty;
    g.damping_ratio = *loop.damping_ratio;
    g.term = term;
    g.compensator = c.kind;
    g.sample_rate_hz = c.sample_rate_hz;
    g.delay_steps = c.delay_steps ? *c.delay_steps : kNotGiven;
    g.delay = c.delay_s ? fmt::format("{:.17g}", *c.delay_s) : c.delay_auto ? "auto" : "";
    if (c.beta) g.beta = *c.beta;
    if (c.gamma) g.gamma = *c.gamma;
    if (c.w1) g.w1 = *c.w1;
    if (c.w2) g.w2 = *c.w2;
    g.custom_num = c.numerator_z;
    g.custom_den = c.denominator_z;
    RunMargin(g);
    return;
  }
  if (given("--sampled-data"))
    throw UsageError("--sampled-data: the sampled-data margin of this loop (an actuator outside Eq. 1, a transport delay or an MDOF "
                     "structure) is not available yet; the margins below are continuous-time");
  LoopMarginRequest request;
  if (term == "all") {
    request.terms = model::AllSpecimenTerms();
  } else {
    try {
      request.terms = {model::ParseSpecimenTerm(term)};
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + term + "': must be stiffness, mass, damping or all");
    }
  }
  request.fn_hz = ParseList(f.fn, "--fn");
  for (double fn : request.fn_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  request.weight = f.weight;
  request.damping_ratio = *loop.damping_ratio;
  request.parametric = !f.no_parametric;
  request.json = f.json;
  RunLoopMargin(loop, request);
}

void RunMargin(const MarginFlags& f) {
  if (!f.loop.empty()) {
    RunMarginOfLoop(f);
    return;
  }
  const model::ServoModel servo = ParseServo(f.servo, f.servo_preset);
  const std::vector<model::SpecimenTerm> terms = [&] {
    if (f.term == "all") return model::AllSpecimenTerms();
    try {
      return std::vector<model::SpecimenTerm>{model::ParseSpecimenTerm(f.term)};
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + f.term + "': must be stiffness, mass, damping or all");
    }
  }();
  if (!(f.uncertainty > 0.0 && f.uncertainty < 1.0))
    throw UsageError(fmt::format("--uncertainty = {:g}: must be in (0, 1)", f.uncertainty));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  stability::MarginCurveOptions options;
  options.natural_frequencies_hz = ParseList(f.fn, "--fn");
  for (double fn : options.natural_frequencies_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  options.damping_ratio = f.damping_ratio;
  options.compute_parametric = !f.no_parametric;
  options.compute_robust_parametric = !f.no_parametric;
  const model::ParameterBox box(servo, f.uncertainty);
  uncertainty::PaperWeightOptions paper;
  try {
    paper.pole_rule = uncertainty::ParsePaperWeightPoleRule(f.pole_rule);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight-pole-rule: ") + e.what());
  }
  std::unique_ptr<uncertainty::Weight> weight;
  try {
    weight = std::make_unique<uncertainty::Weight>(uncertainty::MakeWeight(f.weight, box, paper));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight: ") + e.what());
  }
  if (f.delay_steps != kNotGiven && f.delay_steps < 1)
    throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
  std::optional<compensation::DelayEstimate> estimate;
  const compensation::Compensator compensator = BuildCompensator(f, servo, &estimate);
  const bool compensated = compensator.kind() != compensation::CompensatorKind::kNone;
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  stability::SampledDataOptions sampled;
  sampled.sample_rate_hz = f.sample_rate_hz;
  try {
    sampled.scheme = model::ParseIntegrationScheme(f.integrator);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--integrator: ") + e.what());
  }
  nlohmann::json out = {{"command", "margin"}};
  out["inputs"] = {{"servo", {{"a3", servo.a3()}, {"a2", servo.a2()}, {"a1", servo.a1()}, {"a0", servo.a0()}}},
                   {"servo_preset", f.servo_preset},
                   {"uncertainty", f.uncertainty},
                   {"damping_ratio", f.damping_ratio},
                   {"weight", f.weight},
                   {"weight_pole_rule", f.pole_rule},
                   {"compensator", f.compensator},
                   {"fn_hz", options.natural_frequencies_hz}};
  if (compensated) {
    out["compensator"] = CompensatorToJson(compensator);
    out["compensator"]["stable"] = compensator.is_stable();
    if (estimate)
      out["compensator"]["delay_estimate"] = {{"delay_s", estimate->delay_s},
                                              {"delay_steps", estimate->delay_steps},
                                              {"steps_exact", estimate->steps_exact},
                                              {"rule", estimate->rule}};
  }
  out["curves"] = nlohmann::json::array();
  std::string text;
  for (auto term : terms) {
    const auto summary = stability::ComputeMarginCurve(servo, term, box, *weight, continuous, f.compensator, options);
    nlohmann::json curve = MarginCurveToJson(summary);
    text += summary.FullReport();
    if (compensated) {
      text += fmt::format("compensator {}: Tustin equivalent agrees with C(z) within 1 dB / 5 deg below {:.1f} Hz\n",
                          f.compensator, compensator.agreement_limit_hz());
      if (!compensator.is_stable())
        text += fmt::format("compensator {} is UNSTABLE (--allow-unstable): the open loop has an unstable pole, so the loop is "
                            "unstable at every ratio\n", f.compensator);
    }
    if (f.sampled_data) {
      // The exact sampled-data nominal margin beside the Tustin one (issue 3, item 5).
      text += fmt::format("sampled-data nominal margin (z-domain: ZOH servo at {:g} Hz, exact C(z), {} substructure)\n",
                          f.sample_rate_hz, sampled.scheme == model::IntegrationScheme::kCentralDifference
                                                ? "central-difference" : "Newmark average-acceleration");
      text += fmt::format("{:>9}  {:>8}  {:>12}  {:>10}  {:>14}\n", "fn [Hz]", "tustin", "sampled_data", "diff [%]", "crossing [Hz]");
      for (std::size_t i = 0; i < summary.points.size(); ++i) {
        const auto& point = summary.points[i];
        const model::Structure structure{point.fn_hz, f.damping_ratio};
        const auto m = stability::ComputeSampledDataMargin(
            structure, term, servo,
            compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt, sampled);
        const double diff = stability::RelativeDisagreement(m.ratio, point.nominal.ratio);
        const bool flag = diff > stability::kSampledDataDisagreementFlag;
        curve["points"][i]["sampled_data"] = {
            {"ratio", m.ratio},
            {"crossing_frequency_hz", std::isfinite(m.crossing_frequency_hz) ? nlohmann::json(m.crossing_frequency_hz) : nlohmann::json(nullptr)},
            {"status", stability::to_string(m.status)},
            {"scheme", m.scheme},
            {"sample_rate_hz", m.sample_rate_hz},
            {"relative_difference_from_tustin", diff},
            {"disagrees_over_5_percent", flag}};
        text += fmt::format("{:>9.3f}  {:>8.4f}  {:>12.4f}  {:>10.2f}  {:>14}{}\n", point.fn_hz, point.nominal.ratio, m.ratio, 100.0 * diff,
                            std::isfinite(m.crossing_frequency_hz) ? fmt::format("{:.3f}", m.crossing_frequency_hz) : "-",
                            flag ? "  > 5 %" : "");
      }
    }
    out["curves"].push_back(curve);
  }
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

}  // namespace

Command MarginCommand() {
  return {"margin", [](CLI::App& app) -> std::function<void()> {
            app.description("Allowable specimen ratio: nominal, robust (Eq. 8) and exact parametric margins");
            auto f = std::make_shared<MarginFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loop, "loop file (TOML): any actuator, delay, MDOF structure, compensator; flags override it");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--term", f->term, "stiffness | mass | damping | all");
            app.add_option("--fn", f->fn, "natural frequencies [Hz]: 1,5,10 or START:STOP:COUNT");
            app.add_option("--weight", f->weight, "paper | envelope | fitted:N (N = 1..4, fitted by Ipopt)");
            app.add_option("--weight-pole-rule", f->pole_rule, "least-damped-pair (reproduces Eq. 15) | smallest-real-part");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--compensator", f->compensator, "none | lae | ic | plc (Tustin equivalent in the loop)");
            app.add_option("--delay-steps", f->delay_steps, "compensator delay in samples (default 24)");
            app.add_option("--delay", f->delay, "compensator delay [s], or auto: the servo's largest phase delay over 0.1-30 Hz");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--beta", f->beta, "LAE Newmark beta (Table 2), [0, 0.5]");
            app.add_option("--gamma", f->gamma, "LAE Newmark gamma (Table 2), [0.5, 1]");
            app.add_option("--w1", f->w1, "PLC weighting W1 (Eq. 19)");
            app.add_option("--w2", f->w2, "PLC weighting W2 (Eq. 19)");
            app.add_flag("--allow-unstable", f->allow_unstable, "analyse an unstable compensator anyway");
            app.add_flag("--sampled-data", f->sampled_data, "add the exact sampled-data (z-domain) nominal margin");
            app.add_option("--integrator", f->integrator, "substructure integrator of --sampled-data: central_difference | newmark_average");
            app.add_flag("--no-parametric", f->no_parametric, "skip the exact parametric margin");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunMargin(*f);
            };
          }};
}

}  // namespace rths::cli
