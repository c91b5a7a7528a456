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
#include "cli/compensator_flags.hpp"
#include "cli/loop_margin.hpp"
#include "cli/margin_json.hpp"
#include "compensation/compensator.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_curve.hpp"
#include "stability/sampled_data_margin.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

struct MarginFlags {
  std::string servo, servo_preset, term = "stiffness", fn = "1", weight = "paper", pole_rule = "least-damped-pair";
  std::string json, integrator = "central_difference";
  double uncertainty = 0.10, damping_ratio = 0.02;
  CompensatorFlags compensator;
  bool no_parametric = false, sampled_data = false, quiet = false;
  std::string loop;             // --loop FILE
  std::set<std::string> given;  // the flags given on the command line (they override the loop file)
};

// More natural frequencies than this would run for hours (each costs milliseconds to a second).
constexpr std::size_t kMaxMarginPoints = 10000;

void RunMargin(const MarginFlags& f);

// `--loop FILE`: flags given on the command line override the file's values. An SDOF loop whose
// actuator is Eq. 1 without delay runs the Eq. 1 engine (Edge Theorem, fitted weights, sampled
// data) exactly as --servo does; every other loop runs the general loop engine.
void RunMarginOfLoop(const MarginFlags& f) {
  if (!f.servo.empty() || !f.servo_preset.empty())
    throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
  model::LoopDescription loop = model::ReadLoopFile(f.loop);
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  const CompensatorFlags& cf = f.compensator;
  if (given("--uncertainty")) loop.relative_uncertainty = f.uncertainty;
  if (given("--damping-ratio") || !loop.damping_ratio) loop.damping_ratio = f.damping_ratio;
  ApplyCompensatorFlags(cf, f.given, &loop.compensator);
  const auto& c = loop.compensator;
  const std::string term = given("--term") || !loop.term ? f.term : model::to_string(*loop.term);
  const auto servo = loop.FourPoleServo();
  // The Eq. 1 engine's sampled-data margin has the default conventions only.
  const bool default_conventions = loop.sampled_data.computation_delay_steps == 0 && loop.sampled_data.specimen_force == "reconstructed";
  if (servo && !loop.is_mdof() && (default_conventions || !f.sampled_data)) {
    MarginFlags g = f;
    g.loop.clear();
    const auto& a = servo->coefficients();
    g.servo = fmt::format("{:.17g},{:.17g},{:.17g},{:.17g}", a[0], a[1], a[2], a[3]);
    g.uncertainty = loop.relative_uncertainty;
    g.damping_ratio = *loop.damping_ratio;
    g.term = term;
    CompensatorFlags& gc = g.compensator;
    gc.kind = c.kind;
    gc.sample_rate_hz = c.sample_rate_hz;
    gc.delay_steps = c.delay_steps ? *c.delay_steps : CompensatorFlags::kNotGiven;
    gc.delay = c.delay_s ? fmt::format("{:.17g}", *c.delay_s) : c.delay_auto ? "auto" : "";
    if (c.beta) gc.beta = *c.beta;
    if (c.gamma) gc.gamma = *c.gamma;
    if (c.w1) gc.w1 = *c.w1;
    if (c.w2) gc.w2 = *c.w2;
    gc.numerator_z = c.numerator_z;
    gc.denominator_z = c.denominator_z;
    RunMargin(g);
    return;
  }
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
  request.fn_hz = ParseList(f.fn, "--fn", kMaxMarginPoints);
  for (double fn : request.fn_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  request.weight = f.weight;
  request.damping_ratio = *loop.damping_ratio;
  request.parametric = !f.no_parametric;
  request.json = f.json;
  request.sampled_data = f.sampled_data;
  try {
    request.scheme = model::ParseIntegrationScheme(f.integrator);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--integrator: ") + e.what());
  }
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
  options.natural_frequencies_hz = ParseList(f.fn, "--fn", kMaxMarginPoints);
  options.progress = !f.quiet && f.json != "-";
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
  std::unique_ptr<uncertainty::WeightChoice> chosen;
  try {
    chosen = std::make_unique<uncertainty::WeightChoice>(uncertainty::ChooseWeight(f.weight, box, paper));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight: ") + e.what());
  }
  const ResolvedCompensator resolved = ResolveCompensator(f.compensator, &servo);
  const compensation::Compensator& compensator = resolved.compensator;
  const std::optional<compensation::DelayEstimate>& estimate = resolved.choice.estimate;
  const bool compensated = resolved.compensated();
  const std::string& compensator_name = f.compensator.kind;
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  stability::SampledDataOptions sampled;
  sampled.sample_rate_hz = f.compensator.sample_rate_hz;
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
                   {"compensator", compensator_name},
                   {"fn_hz", options.natural_frequencies_hz}};
  if (compensated) {
    out["compensator"] = CompensatorToJson(compensator);
    out["compensator"]["stable"] = compensator.is_stable();
    if (estimate)
      out["compensator"]["delay_estimate"] = {{"delay_s", estimate->delay_s},
                                              {"delay_steps", estimate->delay_steps},
                                              {"steps_exact", estimate->steps_exact},
                                              {"rule", estimate->rule}};
    out["compensator"]["delay_source"] = compensation::to_string(resolved.choice.source);
  }
  if (chosen->fit) {
    const auto& fit = *chosen->fit;
    out["weight_fit"] = {{"order", fit.order},
                         {"num", fit.NumeratorDescending()},
                         {"den", fit.DenominatorDescending()},
                         {"certified", fit.certified},
                         {"status", uncertainty::to_string(fit.status)},
                         {"fit_time_s", chosen->fit_time_s}};
  }
  out["curves"] = nlohmann::json::array();
  std::string text;
  if (chosen->fit) text += "weight " + chosen->fit->BriefReport() + "\n";
  for (auto term : terms) {
    auto summary = stability::ComputeMarginCurve(servo, term, box, chosen->weight, continuous, compensator_name, options);
    nlohmann::json curve = MarginCurveToJson(summary);
    // The header's time is the whole cost of the curve, the weight's fit included.
    summary.solve_time_s += chosen->fit_time_s;
    text += summary.FullReport();
    if (compensated) {
      text += fmt::format("compensator {}\n", resolved.choice.Describe());
      text += fmt::format("compensator {}: Tustin equivalent agrees with C(z) within 1 dB / 5 deg below {:.1f} Hz\n",
                          compensator_name, compensator.agreement_limit_hz());
      if (!compensator.is_stable())
        text += fmt::format("compensator {} is UNSTABLE (--allow-unstable): the open loop has an unstable pole, so the loop is "
                            "unstable at every ratio\n", compensator_name);
    }
    if (f.sampled_data) {
      // The exact sampled-data nominal margin beside the Tustin one.
      const auto comparison = stability::CompareWithSampledData(
          summary, servo, compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt, sampled);
      for (std::size_t i = 0; i < comparison.rows.size(); ++i) curve["points"][i]["sampled_data"] = SampledDataToJson(comparison.rows[i]);
      text += comparison.FullReport();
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
            app.add_option("--weight", f->weight, "paper | envelope | box-envelope | fitted:N (N = 1..4, fitted by Ipopt)");
            app.add_option("--weight-pole-rule", f->pole_rule, "least-damped-pair (reproduces Eq. 15) | smallest-real-part");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            AddCompensatorFlags(app, f->compensator);
            app.add_flag("--sampled-data", f->sampled_data, "add the exact sampled-data (z-domain) nominal margin");
            app.add_option("--integrator", f->integrator, "substructure integrator of --sampled-data: central_difference | newmark_average");
            app.add_flag("--no-parametric", f->no_parametric, "skip the exact parametric margin");
            app.add_flag("--quiet", f->quiet, "no progress bar on stderr (shown for 50 or more natural frequencies)");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunMargin(*f);
            };
          }};
}

}  // namespace rths::cli
