// `rths design`: a compensator's free parameters tuned for the largest certified margin under the
// lab's constraints, beside the paper setting.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "compensation/compensator_settings.hpp"
#include "design/compensator_design.hpp"
#include "model/loop_file.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/loop_analysis.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

constexpr double kNotGiven = std::numeric_limits<double>::quiet_NaN();

struct DesignFlags {
  std::string servo, servo_preset, compensator, fn, term = "stiffness", weight = "paper", objective = "robust", free, json;
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  double max_pole_radius = kNotGiven, max_hf_gain = kNotGiven, max_tracking_error = kNotGiven, tracking_band_hz = 20.0;
  int delay_steps = std::numeric_limits<int>::min();  // not given: the actuator's estimated delay
  std::string loop;                 // --loop FILE (an Eq. 1 actuator)
  bool uncertainty_given = false;   // --uncertainty overrides the loop file's
  bool damping_ratio_given = false; // --damping-ratio overrides the loop file's
};

// The command-line flag of a constraint named by the library.
std::string ConstraintFlag(const std::string& name) {
  if (name == "max_pole_radius") return "--max-pole-radius";
  if (name == "max_hf_gain") return "--max-hf-gain";
  if (name == "max_tracking_error") return "--max-tracking-error";
  return name;
}

nlohmann::json Parameters(const design::DesignSummary& s, const std::vector<double>& values) {
  nlohmann::json p = nlohmann::json::object();
  for (std::size_t i = 0; i < s.parameters.size(); ++i) p[design::to_string(s.parameters[i])] = values[i];
  return p;
}

nlohmann::json DesignToJson(const design::DesignSummary& s, const design::DesignOptions& options) {
  const std::string margin = design::MarginName(s.objective);
  const auto paper = compensation::MakeCompensator(s.paper_compensator);
  nlohmann::json j = {{"compensator", design::to_string(s.family)},
                      {"fn_hz", s.fn_hz},
                      {"objective", design::to_string(s.objective)},
                      {"margin_method", s.margin_method},
                      {margin, s.best.margin},
                      {"parameters", Parameters(s, s.best.values)},
                      {"discrete", {{"num", s.discrete.num().Descending()}, {"den", s.discrete.den().Descending()}}},
                      {"pole_radius", s.best.pole_radius},
                      {"hf_gain", s.best.hf_gain},
                      {"tracking_error", s.best.tracking_error},
                      {"tracking_band_hz", options.constraints.tracking_band_hz},
                      {"active_constraints", s.active_constraints},
                      {"evaluations", s.evaluations},
                      {"candidates", s.candidates},
                      {"solve_time_s", s.solve_time_s}};
  nlohmann::json ranges = nlohmann::json::object();
  for (const auto& r : s.ranges) ranges[design::to_string(r.parameter)] = {r.lower, r.upper};
  j["ranges"] = ranges;
  j["default"] = {{margin, s.paper.margin},
                  {"parameters", Parameters(s, s.paper.values)},
                  {"discrete", {{"num", paper.discrete().num().Descending()}, {"den", paper.discrete().den().Descending()}}},
                  {"pole_radius", s.paper.pole_radius},
                  {"hf_gain", s.paper.hf_gain},
                  {"tracking_error", s.paper.tracking_error},
                  {"meets_constraints", s.paper.feasible}};
  return j;
}

double Bound(double value, double none) { return std::isnan(value) ? none : value; }

void RunDesign(DesignFlags f) {
  // One input model: --servo and --servo-preset build the loop --loop reads.
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (f.uncertainty_given) ApplyUncertaintyFlag(f.uncertainty, &loop);
  f.uncertainty = loop.relative_uncertainty;
  if (loop.is_mdof()) throw UsageError("--loop " + f.loop + ": `rths design` tunes a compensator for an SDOF loop (a specimen term at --fn)");
  ApplyDampingRatioFlag(f.damping_ratio, f.damping_ratio_given, &loop);
  f.damping_ratio = *loop.damping_ratio;
  design::DesignOptions o;
  if (f.compensator.empty()) throw UsageError("--compensator: required, one of lae, ic, plc, custom-family");
  try {
    o.family = design::ParseDesignFamily(f.compensator);
  } catch (const std::invalid_argument&) {
    throw UsageError("--compensator = '" + f.compensator + "': must be lae, ic, plc or custom-family (none has nothing to design)");
  }
  try {
    o.term = model::ParseSpecimenTerm(f.term);
  } catch (const std::invalid_argument&) {
    throw UsageError("--term = '" + f.term + "': must be stiffness, mass or damping");
  }
  try {
    o.objective = design::ParseDesignObjective(f.objective);
  } catch (const std::invalid_argument&) {
    throw UsageError("--objective = '" + f.objective + "': must be robust, parametric or nominal");
  }
  if (!f.free.empty()) {
    try {
      o.extra_free = design::ParseFreeParameters(f.free, o.family);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--free = '") + f.free + "': " + e.what());
    }
  }
  if (f.fn.empty()) throw UsageError("--fn: required, natural frequencies [Hz] as 1,5,10 or START:STOP:COUNT");
  const std::vector<double> fns = ParseList(f.fn, "--fn");
  for (double fn : fns)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  if (loop.UncertainParameters().empty() && !(f.uncertainty > 0.0 && f.uncertainty < 1.0))
    throw UsageError(fmt::format("--uncertainty = {:g}: must be in (0, 1)", f.uncertainty));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
  const bool delay_given = f.delay_steps != std::numeric_limits<int>::min();
  if (delay_given && f.delay_steps < 1) throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
  if (!delay_given) {
    // The one default of every command: the estimated delay of this actuator, in whole samples.
    compensation::CompensatorSettings lae;
    lae.kind = compensation::CompensatorKind::kLae;
    lae.sample_rate_hz = f.sample_rate_hz;
    f.delay_steps = compensation::CompensatorOptionsFor(loop.ActuatorAt(), loop.actuator.delay_s, lae).options.DelaySteps();
  }
  if (!std::isnan(f.max_pole_radius) && !(f.max_pole_radius > 0.0 && f.max_pole_radius < 1.0))
    throw UsageError(fmt::format("--max-pole-radius = {:g}: must be in (0, 1) (a pole on or outside the unit circle is unstable)",
                                 f.max_pole_radius));
  if (!std::isnan(f.max_hf_gain) && !(f.max_hf_gain >= 1.0 && std::isfinite(f.max_hf_gain)))
    throw UsageError(fmt::format("--max-hf-gain = {:g}: must be finite and >= 1 (a compensator with unit DC gain that leads in phase "
                                 "has |C(-1)| >= 1)", f.max_hf_gain));
  if (!std::isnan(f.max_tracking_error) && !(f.max_tracking_error > 0.0 && std::isfinite(f.max_tracking_error)))
    throw UsageError(fmt::format("--max-tracking-error = {:g}: must be finite and > 0", f.max_tracking_error));
  if (!(f.tracking_band_hz > 0.0 && f.tracking_band_hz < 0.5 * f.sample_rate_hz))
    throw UsageError(fmt::format("--tracking-band-hz = {:g}: must be > 0 and below the Nyquist frequency {:g} Hz", f.tracking_band_hz,
                                 0.5 * f.sample_rate_hz));
  o.delay_steps = f.delay_steps;
  o.sample_rate_hz = f.sample_rate_hz;
  o.damping_ratio = f.damping_ratio;
  o.constraints.max_pole_radius = Bound(f.max_pole_radius, o.constraints.max_pole_radius);
  o.constraints.max_hf_gain = Bound(f.max_hf_gain, o.constraints.max_hf_gain);
  o.constraints.max_tracking_error = Bound(f.max_tracking_error, o.constraints.max_tracking_error);
  o.constraints.tracking_band_hz = f.tracking_band_hz;
  std::unique_ptr<uncertainty::Weight> weight;
  try {
    weight = std::make_unique<uncertainty::Weight>(stability::MakeLoopWeight(f.weight, loop));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight: ") + e.what());
  }

  nlohmann::json out = {{"command", "design"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(stability::ChooseEngine(loop))}};
  out["inputs"] = {{"uncertainty", loop.UncertainParameters().empty() ? nlohmann::json(f.uncertainty) : nlohmann::json(nullptr)},
                   {"damping_ratio", f.damping_ratio},
                   {"term", f.term},
                   {"weight", f.weight},
                   {"objective", f.objective},
                   {"compensator", f.compensator},
                   {"delay_steps", f.delay_steps},
                   {"delay_source", delay_given ? "steps" : "estimated"},
                   {"sample_rate_hz", f.sample_rate_hz},
                   {"fn_hz", fns}};
  nlohmann::json constraints = nlohmann::json::object();
  auto bound = [&](const char* name, double v) { constraints[name] = std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  bound("max_pole_radius", f.max_pole_radius);
  bound("max_hf_gain", f.max_hf_gain);
  bound("max_tracking_error", f.max_tracking_error);
  constraints["tracking_band_hz"] = f.tracking_band_hz;
  out["inputs"]["constraints"] = constraints;
  out["designs"] = nlohmann::json::array();
  std::string text;
  for (double fn : fns) {
    const auto s = design::DesignCompensator(loop, *weight, fn, o);
    if (s.status != design::DesignStatus::kOk) {
      std::string flags;
      for (const auto& u : s.unmet) flags += (flags.empty() ? "" : ", ") + ConstraintFlag(u);
      throw UsageError(fmt::format("{}{}design --compensator {} at --fn {:g} Hz is infeasible: {}", flags, flags.empty() ? "" : ": ",
                                   f.compensator, fn, s.message));
    }
    out["designs"].push_back(DesignToJson(s, o));
    text += s.FullReport();
  }
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

}  // namespace

Command DesignCommand() {
  return {"design", [](CLI::App& app) -> std::function<void()> {
            app.description("Compensator design: free parameters tuned for the largest certified margin under constraints");
            auto f = std::make_shared<DesignFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loop, "loop file (TOML): any SDOF rig, its own box; flags override it");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--compensator", f->compensator, "lae | ic | plc | custom-family");
            app.add_option("--fn", f->fn, "natural frequencies [Hz]: 5,10,15 or START:STOP:COUNT");
            app.add_option("--term", f->term, "stiffness | mass | damping");
            app.add_option("--weight", f->weight, "paper | envelope | fitted:N (the robust objective's weight)");
            app.add_option("--objective", f->objective, "robust | parametric | nominal: the margin maximised");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--max-pole-radius", f->max_pole_radius, "every compensator pole inside |z| <= R, R in (0, 1)");
            app.add_option("--max-hf-gain", f->max_hf_gain, "|C(-1)| <= H (noise gain at Nyquist), H >= 1");
            app.add_option("--max-tracking-error", f->max_tracking_error, "max over 0 < f <= F of |C G - 1| <= E, E > 0");
            app.add_option("--tracking-band-hz", f->tracking_band_hz, "F, the tracking band's upper end [Hz] (default 20)");
            app.add_option("--delay-steps", f->delay_steps, "the fixed delay (PLC alpha) and the paper setting, in samples")
                ->default_str("the estimated delay of the servo, rounded to samples");
            app.add_option("--free", f->free, "extra free parameters: beta,gamma (lae) | alpha (plc)");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              f->uncertainty_given = app.count("--uncertainty") > 0;
              f->damping_ratio_given = app.count("--damping-ratio") > 0;
              RunDesign(*f);
            };
          }};
}

}  // namespace rths::cli
