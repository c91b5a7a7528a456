// `rths margin`: nominal, robust and exact parametric margins over natural frequency.

#include <cmath>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/margin_json.hpp"
#include "stability/margin_curve.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

struct MarginFlags {
  std::string servo, servo_preset, term = "stiffness", fn = "1", weight = "paper", pole_rule = "least-damped-pair";
  std::string compensator = "none", json;
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  int delay_steps = 0;
  bool no_parametric = false;
};

void RunMargin(const MarginFlags& f) {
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
  if (f.compensator != "none")
    throw UsageError("--compensator = '" + f.compensator + "': must be none");
  nlohmann::json out = {{"command", "margin"}};
  out["inputs"] = {{"servo", {{"a3", servo.a3()}, {"a2", servo.a2()}, {"a1", servo.a1()}, {"a0", servo.a0()}}},
                   {"servo_preset", f.servo_preset},
                   {"uncertainty", f.uncertainty},
                   {"damping_ratio", f.damping_ratio},
                   {"weight", f.weight},
                   {"weight_pole_rule", f.pole_rule},
                   {"compensator", f.compensator},
                   {"fn_hz", options.natural_frequencies_hz}};
  out["curves"] = nlohmann::json::array();
  std::string text;
  for (auto term : terms) {
    const auto summary = stability::ComputeMarginCurve(servo, term, box, *weight, std::nullopt, f.compensator, options);
    out["curves"].push_back(MarginCurveToJson(summary));
    text += summary.FullReport();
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
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--term", f->term, "stiffness | mass | damping | all");
            app.add_option("--fn", f->fn, "natural frequencies [Hz]: 1,5,10 or START:STOP:COUNT");
            app.add_option("--weight", f->weight, "paper | envelope");
            app.add_option("--weight-pole-rule", f->pole_rule, "least-damped-pair (reproduces Eq. 15) | smallest-real-part");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--compensator", f->compensator, "none");
            app.add_option("--delay-steps", f->delay_steps, "compensator delay in samples");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_flag("--no-parametric", f->no_parametric, "skip the exact parametric margin");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f] { RunMargin(*f); };
          }};
}

}  // namespace rths::cli
