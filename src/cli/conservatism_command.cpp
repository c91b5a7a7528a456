// `rths conservatism`: how much margin the paper's weight (Eq. 14) throws away against the exact
// parametric margin, how much fitted weights win back, and the minimum-conservatism margin.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "compensation/compensator.hpp"
#include "compensation/compensator_settings.hpp"
#include "compensation/loop_compensator.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/conservatism.hpp"
#include "stability/min_conservatism.hpp"

namespace rths::cli {

namespace {

constexpr int kNotGiven = std::numeric_limits<int>::min();

struct ConservatismFlags {
  std::string servo, servo_preset, term = "all", fn, orders = "1-4", band = "0.1:100", fit_band = "uniform";
  std::string compensator = "none", json;
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  int delay_steps = kNotGiven;
  std::string loop;                 // --loop FILE (any SDOF loop)
  bool uncertainty_given = false;   // --uncertainty overrides the loop file's
  bool damping_ratio_given = false, compensator_given = false, sample_rate_given = false;
};

/// The actuator under study: its nominal model and the parameter box around it, with what the
/// JSON's `inputs` should say about where they came from. Every input route (the servo flags or
/// a loop file) ends here, so that the rest of the command sees one model and one box.
struct Actuator {
  model::ServoModel servo;
  model::ParameterBox box;
  nlohmann::json inputs;
};

Actuator ResolveActuator(const ConservatismFlags& f) {
  double uncertainty = f.uncertainty;
  model::ServoModel servo = ParseServoOrLoop(f.servo, f.servo_preset, f.loop, "conservatism", &uncertainty, f.uncertainty_given);
  if (!(uncertainty > 0.0 && uncertainty < 1.0))
    throw UsageError(fmt::format("--uncertainty = {:g}: must be in (0, 1)", uncertainty));
  model::ParameterBox box(servo, uncertainty);
  nlohmann::json inputs = {{"servo", {{"a3", servo.a3()}, {"a2", servo.a2()}, {"a1", servo.a1()}, {"a0", servo.a0()}}},
                           {"servo_preset", f.servo_preset},
                           {"loop", f.loop},
                           {"uncertainty", uncertainty}};
  return {servo, box, inputs};
}

/// "1-4" (a range of orders) or "2" (one order), each in 1..4.
std::vector<int> ParseOrders(const std::string& text) {
  auto order = [&](const std::string& part) {
    if (part.size() != 1 || part[0] < '1' || part[0] > '4')
      throw UsageError("--orders = '" + text + "': orders must be whole numbers in 1..4, as 1-4 or a single order like 2");
    return part[0] - '0';
  };
  const auto dash = text.find('-');
  if (dash == std::string::npos) return {order(text)};
  const int lo = order(text.substr(0, dash)), hi = order(text.substr(dash + 1));
  if (hi < lo) throw UsageError("--orders = '" + text + "': the range must increase (e.g. 1-4)");
  std::vector<int> out;
  for (int k = lo; k <= hi; ++k) out.push_back(k);
  return out;
}

std::optional<lti::TransferFunction> ContinuousCompensator(const ConservatismFlags& f, const model::ServoModel& servo, nlohmann::json* json) {
  compensation::CompensatorOptions o;
  try {
    o.kind = compensation::ParseCompensatorKind(f.compensator);
  } catch (const std::invalid_argument&) {
    throw UsageError("--compensator = '" + f.compensator + "': must be none, lae, ic or plc");
  }
  if (o.kind == compensation::CompensatorKind::kNone) return std::nullopt;
  if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
  if (f.delay_steps != kNotGiven && f.delay_steps < 1)
    throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
  // The one default of every command: the estimated delay of this actuator, in whole samples.
  compensation::CompensatorSettings settings;
  settings.kind = o.kind;
  settings.sample_rate_hz = f.sample_rate_hz;
  if (f.delay_steps != kNotGiven) settings.delay_steps = f.delay_steps;
  try {
    const compensation::CompensatorChoice choice = compensation::CompensatorOptionsFor(servo, settings);
    const auto c = compensation::MakeCompensator(choice.options);
    *json = {{"kind", f.compensator},
             {"delay_steps", choice.options.DelaySteps()},
             {"delay_source", compensation::to_string(choice.source)},
             {"sample_rate_hz", choice.options.sample_rate_hz}};
    return c.continuous();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--compensator ") + f.compensator + ": " + e.what());
  }
}

// A loop outside the Eq. 1 family (any actuator, a delay, named uncertain parameters, a tracking
// controller): there is no exact margin over its box, so each weight's robust margin is set against
// the certified bounds of the margin over the box (robust_bounds.hpp), computed once per point: the
// true margin p lies in [lower, upper], so the weight's conservatism 1 - r/p lies in
// [1 - r/upper, 1 - r/lower] (`conservatism` and `conservatism_at_most`). The weights are the
// paper's (Eq. 14 from the actuator's poles), the true envelope of the box (box-envelope, the floor
// of the disk model) and Ipopt's fits of each order to it; the minimum-conservatism margin is the
// largest robust margin among the weights that cover the box (Weight::covers_box).
void RunLoopConservatism(model::LoopDescription loop, const ConservatismFlags& f, const stability::EngineChoice& engine) {
  if (loop.is_mdof())
    throw UsageError("--loop " + f.loop + ": `rths conservatism` compares weights on the ratio margin of an SDOF loop at --fn; an MDOF loop's "
                     "certified bounds are in `rths margin --loop`");
  if (loop.UncertainParameters().empty() && !loop.Box().coefficient_box)
    throw UsageError("--loop " + f.loop + ": nothing is uncertain, so there is no weight to compare");
  std::vector<model::SpecimenTerm> terms = model::AllSpecimenTerms();
  if (f.term != "all") {
    try {
      terms = {model::ParseSpecimenTerm(f.term)};
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + f.term + "': must be stiffness, mass, damping or all");
    }
  } else if (loop.term) {
    terms = {*loop.term};
  }
  stability::MarginOptions options;
  options.natural_frequencies_hz = ParseList(f.fn, "--fn");
  for (double fn : options.natural_frequencies_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  if (f.damping_ratio_given || !loop.damping_ratio) loop.damping_ratio = f.damping_ratio;
  options.damping_ratio = *loop.damping_ratio;
  const std::vector<int> orders = ParseOrders(f.orders);
  if (f.compensator_given) {
    if (f.compensator != "none" && f.compensator != "lae" && f.compensator != "ic" && f.compensator != "plc")
      throw UsageError("--compensator = '" + f.compensator + "': must be none, lae, ic or plc");
    loop.compensator.kind = f.compensator;
  }
  if (f.delay_steps != kNotGiven) {
    if (f.delay_steps < 1) throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
    loop.compensator.delay_steps = f.delay_steps;
    loop.compensator.delay_s.reset();
    loop.compensator.delay_auto = false;
  }
  if (f.sample_rate_given) {
    if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
      throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
    loop.compensator.sample_rate_hz = f.sample_rate_hz;
  }
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const std::optional<lti::TransferFunction> compensator =
      built.compensated() ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(built.compensator.kind());
  const stability::ConservatismWeights weights = stability::ChooseConservatismWeights(loop, orders);
  const auto summaries = stability::ComputeConservatism(loop, terms, weights, compensator, cname, options);

  nlohmann::json out = {{"command", "conservatism"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(engine)}};
  out["inputs"] = {{"loop", f.loop}, {"fn_hz", options.natural_frequencies_hz}, {"orders", orders}, {"damping_ratio", options.damping_ratio},
                   {"compensator", cname}};
  out["inputs"]["terms"] = nlohmann::json::array();
  for (auto t : terms) out["inputs"]["terms"].push_back(model::to_string(t));
  out["compensator"] = report::LoopCompensatorJson(built);
  out["certification"] =
      "reference: the certified lower and upper bounds of the margin over the whole box (branch and bound; the loop is not the "
      "Eq. 1 family, so there is no exact box margin); conservatism = 1 - ratio/upper_bound (at least this), "
      "conservatism_at_most = 1 - ratio/lower_bound; certified (a weight): it covers the true envelope of the box (box-envelope: "
      "proven at every frequency; fitted: on the fit's dense certification grid)";
  out["fits"] = nlohmann::json::array();
  for (const auto& w : weights.choices)
    if (w.fit) out["fits"].push_back(report::WeightFitSummaryJson(*w.fit));
  out["terms"] = report::ConservatismJson(summaries);
  std::string text = fmt::format("conservatism of {} ({}), compensator {}: the robust margin of each weight against the certified bounds of "
                                 "the margin over the box\n",
                                 loop.source, engine.why_not_eq1, cname);
  for (const auto& s : summaries) {
    text += fmt::format("term {}\n{:>9}  {:>22}  {:>15}  {:>15}", model::to_string(s.term), "fn [Hz]", "certified [lo, up]", "paper", "box-envelope");
    for (int order : orders) text += fmt::format("  {:>15}", fmt::format("fitted:{}", order));
    text += fmt::format("  {:>12}\n", "min-cons.");
    for (const auto& p : s.points) {
      text += fmt::format("{:>9.3f}  {:>22}  {:>15.4f}  {:>15.4f}", p.fn_hz,
                          fmt::format("[{:.4f}, {:.4f}]{}", p.reference.lower_bound, p.reference.upper_bound,
                                      stability::IsCertified(p.reference) ? "" : "?"),
                          p.paper.robust.ratio, p.envelope.robust.ratio);
      for (const auto& m : p.fitted) text += fmt::format("  {:>15.4f}", m.robust.ratio);
      text += p.best_ratio < 0.0 ? fmt::format("  {:>12}\n", "-") : fmt::format("  {:>12.4f}\n", p.best_ratio);
    }
  }
  text += "certified [lo, up]: the margin over the whole box lies between the proven lower bound and a plant's margin (? = not proven); "
          "min-cons.: the largest robust margin of a weight covering the box\n";
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

void RunConservatism(const ConservatismFlags& f) {
  if (!f.loop.empty()) {
    model::LoopDescription loop = LoopOfFlags("", "", f.loop);
    const stability::EngineChoice engine = stability::ChooseEngine(loop);
    if (!engine.eq1()) {
      if (f.uncertainty_given) ApplyUncertaintyFlag(f.uncertainty, &loop);
      RunLoopConservatism(loop, f, engine);
      return;
    }
  }
  const Actuator actuator = ResolveActuator(f);
  stability::Eq1ConservatismOptions o;
  if (f.term != "all") {
    try {
      o.terms = {model::ParseSpecimenTerm(f.term)};
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + f.term + "': must be stiffness, mass, damping or all");
    }
  }
  o.margins.natural_frequencies_hz = ParseList(f.fn, "--fn");
  for (double fn : o.margins.natural_frequencies_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  o.margins.damping_ratio = f.damping_ratio;
  o.orders = ParseOrders(f.orders);
  const auto [band_lo, band_hi] = ParseBand(f.band);
  o.fit.band_low_hz = band_lo;
  o.fit.band_high_hz = band_hi;
  if (!(band_lo >= o.fit.coverage_low_hz && band_hi <= o.fit.coverage_high_hz))
    throw UsageError(fmt::format("--band = {:g}:{:g} Hz: must lie within the coverage range {:g}:{:g} Hz", band_lo, band_hi,
                                 o.fit.coverage_low_hz, o.fit.coverage_high_hz));
  if (f.fit_band != "auto" && f.fit_band != "uniform")
    throw UsageError("--fit-band = '" + f.fit_band + "': must be auto or uniform");
  o.fit_band = stability::ParseFitBand(f.fit_band);
  nlohmann::json compensator_json;
  const auto compensator = ContinuousCompensator(f, actuator.servo, &compensator_json);

  const auto s = stability::ComputeEq1Conservatism(actuator.servo, actuator.box, compensator, o);
  const bool with_auto = o.fit_band == stability::FitBand::kAuto;
  nlohmann::json out = {{"command", "conservatism"}};
  out["inputs"] = actuator.inputs;
  out["inputs"]["terms"] = nlohmann::json::array();
  for (auto t : o.terms) out["inputs"]["terms"].push_back(model::to_string(t));
  out["inputs"]["fn_hz"] = o.margins.natural_frequencies_hz;
  out["inputs"]["orders"] = o.orders;
  out["inputs"]["band_hz"] = {band_lo, band_hi};
  out["inputs"]["fit_band"] = f.fit_band;
  out["inputs"]["damping_ratio"] = f.damping_ratio;
  out["inputs"]["compensator"] = f.compensator;
  if (compensator) out["compensator"] = compensator_json;
  out.update(report::Eq1ConservatismJson(s, with_auto));
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << s.FullReport();
}

}  // namespace

Command ConservatismCommand() {
  return {"conservatism", [](CLI::App& app) -> std::function<void()> {
            app.description("Conservatism of the paper's, the envelope's and fitted weights against the exact parametric margin, "
                            "and the minimum-conservatism margin");
            auto f = std::make_shared<ConservatismFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loop, "loop file (TOML): any SDOF loop (outside Eq. 1: weights against its certified box bounds)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--term", f->term, "stiffness | mass | damping | all");
            app.add_option("--fn", f->fn, "natural frequencies [Hz]: 1,5,10 or START:STOP:COUNT")->required();
            app.add_option("--orders", f->orders, "orders of the fitted weights: 1-4, or one order such as 2");
            app.add_option("--band", f->band, "band of the fits' mean gap, LOW:HIGH [Hz]");
            app.add_option("--fit-band", f->fit_band,
                           "uniform | auto: also fit, per point, over the band around the frequency where the robust "
                           "condition is tightest (coverage kept over the whole range)");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--compensator", f->compensator, "none | lae | ic | plc (Tustin equivalent in the loop)");
            app.add_option("--delay-steps", f->delay_steps, "compensator delay in samples")
                ->default_str("the estimated delay of the servo, rounded to samples");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              f->uncertainty_given = app.count("--uncertainty") > 0;
              f->damping_ratio_given = app.count("--damping-ratio") > 0;
              f->compensator_given = app.count("--compensator") > 0;
              f->sample_rate_given = app.count("--sample-rate") > 0;
              RunConservatism(*f);
            };
          }};
}

}  // namespace rths::cli
