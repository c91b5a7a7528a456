// `rths design`: a compensator's free parameters tuned for the largest certified margin under the
// lab's constraints, beside the paper setting; or, for loops with a `[controller]`, their shared
// tracking controller tuned for the largest certified margin over all of them.

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/controller_design.hpp"
#include "compensation/compensator_settings.hpp"
#include "design/compensator_design.hpp"
#include "design/controller_design.hpp"
#include "model/loop_file.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

constexpr double kNotGiven = std::numeric_limits<double>::quiet_NaN();

struct DesignFlags {
  std::string servo, servo_preset, compensator, fn, term = "stiffness", weight = "paper", objective = "robust", free, json;
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  double max_pole_radius = kNotGiven, max_hf_gain = kNotGiven, max_tracking_error = kNotGiven, tracking_band_hz = 20.0;
  int delay_steps = std::numeric_limits<int>::min();  // not given: the actuator's estimated delay
  std::vector<std::string> loops;   // --loop FILE, repeated: one for the compensator design, any number for the controller design
  bool uncertainty_given = false;   // --uncertainty overrides the loop file's
  bool damping_ratio_given = false; // --damping-ratio overrides the loop file's
  // The controller design (loops with a [controller], no --compensator).
  std::string tune, write_loop;
  std::vector<std::string> ranges;
  double min_phase_margin = kNotGiven;
  int max_evaluations = 200;
  std::set<std::string> given;  // the flags given on the command line
};

// Flags of one design only, refused by the other with a line that says so.
constexpr const char* kCompensatorOnlyFlags[] = {"--weight", "--objective", "--free", "--delay-steps", "--sample-rate"};
constexpr const char* kControllerOnlyFlags[] = {"--tune", "--range", "--min-phase-margin", "--max-evaluations", "--write-loop"};

// The command-line flag of a constraint named by the library.
std::string ConstraintFlag(const std::string& name) {
  if (name == "max_pole_radius") return "--max-pole-radius";
  if (name == "max_hf_gain") return "--max-hf-gain";
  if (name == "max_tracking_error") return "--max-tracking-error";
  return name;
}

double Bound(double value, double none) { return std::isnan(value) ? none : value; }

// The controller design's request from the flags, each checked naming its flag.
ControllerDesignRequest ControllerRequestOf(const DesignFlags& f, std::vector<model::LoopDescription> loops) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  for (const char* flag : kCompensatorOnlyFlags)
    if (given(flag))
      throw UsageError(std::string(flag) + ": applies to the compensator design (--compensator); the controller design keeps the loop files' "
                                           "compensators and maximises the certified margin");
  for (const auto& loop : loops)
    if (!loop.controller.present())
      throw UsageError(given("--tune") ? fmt::format("--tune: {} has no [controller] table to tune", loop.source)
                                       : fmt::format("--loop {}: has no [controller] table: with several loops and no --compensator, `rths "
                                                     "design` tunes the loops' shared tracking controller",
                                                     loop.source));
  try {
    design::CheckSharedController(loops);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--loop: ") + e.what());
  }
  const bool mdof = loops.front().is_mdof();
  ControllerDesignRequest r;
  design::ControllerDesignOptions& o = r.options;
  for (auto& loop : loops) {
    if (given("--uncertainty")) ApplyUncertaintyFlag(f.uncertainty, &loop);
    if (mdof) continue;
    ApplyDampingRatioFlag(f.damping_ratio, given("--damping-ratio"), &loop);
    if (given("--term")) {
      try {
        loop.term = model::ParseSpecimenTerm(f.term);
      } catch (const std::invalid_argument&) {
        throw UsageError("--term = '" + f.term + "': must be stiffness, mass or damping");
      }
    }
  }
  if (mdof) {
    for (const char* flag : {"--fn", "--term", "--damping-ratio"})
      if (given(flag))
        throw UsageError(std::string(flag) + ": the loops are MDOF: their margin is the specimen scale margin of their own structure (no "
                                             "natural frequency, specimen term or damping ratio to give)");
  } else {
    if (f.fn.empty()) throw UsageError("--fn: required for SDOF loops, natural frequencies [Hz] as 1,5,10 or START:STOP:COUNT");
    o.natural_frequencies_hz = ParseList(f.fn, "--fn");
    for (double fn : o.natural_frequencies_hz)
      if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  }
  if (!f.tune.empty()) {
    try {
      o.free = design::ParseControllerParameters(f.tune);
    } catch (const std::invalid_argument& e) {
      throw UsageError("--tune = '" + f.tune + "': " + e.what());
    }
  } else {
    o.free = design::DefaultControllerParameters(loops.front().controller);
    if (o.free.empty())
      throw UsageError(fmt::format("--tune: {}'s controller has no named numbers tuned by default (its blocks are rational): name "
                                   "them, e.g. --tune feedback.kp,feedback.ki",
                                   loops.front().source));
  }
  std::vector<double> start;
  try {
    start = design::ControllerStart(loops, o.free);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(given("--tune") ? "--tune: " : "--loop: ") + e.what());
  }
  o.ranges = ParseControllerRanges(f.ranges, o.free);
  for (std::size_t d = 0; d < o.free.size(); ++d) {
    const bool has_range = std::any_of(o.ranges.begin(), o.ranges.end(), [&](const auto& x) { return x.parameter == o.free[d]; });
    if (!has_range && start[d] == 0.0)
      throw UsageError(fmt::format("--range: {} = 0 in {}: its default range [value/10, 10 value] is empty; give --range {}=LO:HI",
                                   design::to_string(o.free[d]), loops.front().source, design::to_string(o.free[d])));
  }
  const double nyquist_hz = 0.5 * loops.front().controller.sample_rate_hz;
  auto& k = o.constraints;
  if (!std::isnan(f.max_tracking_error)) {
    if (!(f.max_tracking_error > 0.0 && std::isfinite(f.max_tracking_error)))
      throw UsageError(fmt::format("--max-tracking-error = {:g}: must be finite and > 0", f.max_tracking_error));
    k.max_tracking_error = f.max_tracking_error;
    r.tracking_error_given = true;
  }
  if (!(f.tracking_band_hz > 0.0 && f.tracking_band_hz < nyquist_hz))
    throw UsageError(fmt::format("--tracking-band-hz = {:g}: must be > 0 and below the controller's Nyquist frequency {:g} Hz", f.tracking_band_hz,
                                 nyquist_hz));
  k.tracking_band_hz = f.tracking_band_hz;
  if (!std::isnan(f.min_phase_margin)) {
    if (!(f.min_phase_margin > -180.0 && f.min_phase_margin <= 180.0))
      throw UsageError(fmt::format("--min-phase-margin = {:g} deg: must be in (-180, 180] (phase margins are wrapped there)", f.min_phase_margin));
    k.min_phase_margin_deg = f.min_phase_margin;
  }
  const bool compensated = std::any_of(loops.begin(), loops.end(), [](const auto& l) { return l.compensator.kind != "none"; });
  for (const char* flag : {"--max-pole-radius", "--max-hf-gain"})
    if (given(flag) && !compensated)
      throw UsageError(std::string(flag) + ": none of the loops has a series [compensator]; the bound is on its C(z)");
  if (!std::isnan(f.max_pole_radius)) {
    if (!(f.max_pole_radius > 0.0 && f.max_pole_radius < 1.0))
      throw UsageError(fmt::format("--max-pole-radius = {:g}: must be in (0, 1) (a pole on or outside the unit circle is unstable)", f.max_pole_radius));
    k.max_pole_radius = f.max_pole_radius;
  }
  if (!std::isnan(f.max_hf_gain)) {
    if (!(f.max_hf_gain >= 1.0 && std::isfinite(f.max_hf_gain)))
      throw UsageError(fmt::format("--max-hf-gain = {:g}: must be finite and >= 1", f.max_hf_gain));
    k.max_hf_gain = f.max_hf_gain;
  }
  if (!(f.max_evaluations >= 1 && f.max_evaluations <= 100000))
    throw UsageError(fmt::format("--max-evaluations = {}: must be in 1..100000", f.max_evaluations));
  o.max_evaluations = f.max_evaluations;
  r.loops = std::move(loops);
  r.json = f.json;
  r.write_loop = f.write_loop;
  return r;
}

void RunDesign(DesignFlags f) {
  // Loops with a [controller] and no --compensator: the controller design (any number of loops).
  if (f.compensator.empty() && f.servo.empty() && f.servo_preset.empty() && !f.loops.empty()) {
    std::vector<model::LoopDescription> loops;
    for (const auto& path : f.loops) loops.push_back(ReadLoop(path));
    if (f.given.count("--tune") || loops.size() > 1 || loops.front().controller.present()) {
      RunControllerDesign(ControllerRequestOf(f, std::move(loops)));
      return;
    }
  }
  for (const char* flag : kControllerOnlyFlags)
    if (f.given.count(flag))
      throw UsageError(std::string(flag) + ": applies to the controller design (loop files with a [controller], without --compensator)");
  if (f.loops.size() > 1)
    throw UsageError(fmt::format("--loop: the compensator design (--compensator) takes one loop file, {} were given", f.loops.size()));
  const std::string loop_file = f.loops.empty() ? "" : f.loops.front();
  // One input model: --servo and --servo-preset build the loop --loop reads.
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, loop_file);
  if (f.uncertainty_given) ApplyUncertaintyFlag(f.uncertainty, &loop);
  f.uncertainty = loop.relative_uncertainty;
  if (loop.is_mdof()) throw UsageError("--loop " + loop_file + ": `rths design` tunes a compensator for an SDOF loop (a specimen term at --fn)");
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
    out["designs"].push_back(report::CompensatorDesignJson(s, o));
    text += s.FullReport();
  }
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

}  // namespace

Command DesignCommand() {
  return {"design", [](CLI::App& app) -> std::function<void()> {
            app.description("Compensator design: free parameters tuned for the largest certified margin under constraints; for loop "
                            "files with a [controller] (--loop, repeatable), their shared tracking controller");
            auto f = std::make_shared<DesignFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loops,
                           "loop file (TOML): any SDOF rig, its own box; flags override it. Repeat it for loops with a [controller]: their "
                           "shared tracking controller is designed");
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
            app.add_option("--max-tracking-error", f->max_tracking_error,
                           "max over 0 < f <= F of |C G - 1| <= E, E > 0 (controller design: G the closed tracking loop; default its "
                           "loop files' own)");
            app.add_option("--tracking-band-hz", f->tracking_band_hz, "F, the tracking band's upper end [Hz] (default 20)");
            app.add_option("--delay-steps", f->delay_steps, "the fixed delay (PLC alpha) and the paper setting, in samples")
                ->default_str("the estimated delay of the servo, rounded to samples");
            app.add_option("--free", f->free, "extra free parameters: beta,gamma (lae) | alpha (plc)");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--tune", f->tune,
                           "controller design: the free parameters, e.g. feedback.kp,feedback.ki,feedforward.gain,feedforward.zero,"
                           "feedforward.pole,compensator.delay_scale, feedback.numerator[i] (rational blocks) (default: feedback kp, ki (kd), feedforward gain, zero)");
            app.add_option("--range", f->ranges, "controller design: NAME=LO:HI, the range searched (default [v/10, 10 v]); repeatable");
            app.add_option("--min-phase-margin", f->min_phase_margin,
                           "controller design: the smallest phase margin over the discrete tracking loop's gain crossovers >= DEG");
            app.add_option("--max-evaluations", f->max_evaluations, "controller design: the budget of candidates whose margins are computed")
                ->default_str("200");
            app.add_option("--write-loop", f->write_loop, "controller design: write each loop file with the designed controller into DIR");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              f->uncertainty_given = app.count("--uncertainty") > 0;
              f->damping_ratio_given = app.count("--damping-ratio") > 0;
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunDesign(*f);
            };
          }};
}

}  // namespace rths::cli
