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
#include "cli/margin_run.hpp"
#include "model/loop_file.hpp"
#include "stability/progress_bar.hpp"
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

// One path for every description of the rig: --servo and --servo-preset build the loop that
// model::LoopDescription::FromServo describes (the Eq. 1 family with the Eq. 13 box), --loop reads
// one, and the flags given on the command line override its values. stability::ChooseEngine then
// decides what computes each quantity, from the loop alone.
void RunMargin(const MarginFlags& f) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (given("--uncertainty")) ApplyUncertaintyFlag(f.uncertainty, &loop);
  ApplyDampingRatioFlag(f.damping_ratio, given("--damping-ratio"), &loop);
  // The flags' own checks (they name the flag), then the given ones override the file.
  if (f.compensator.kind != "custom") CompensatorSettingsOf(f.compensator);
  ApplyCompensatorFlags(f.compensator, f.given, &loop.compensator);
  if (given("--allow-unstable")) loop.compensator.allow_unstable = f.compensator.allow_unstable;
  const std::string term = given("--term") || !loop.term ? f.term : model::to_string(*loop.term);
  MarginRequest request;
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
  try {
    request.paper.pole_rule = uncertainty::ParsePaperWeightPoleRule(f.pole_rule);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight-pole-rule: ") + e.what());
  }
  request.damping_ratio = *loop.damping_ratio;
  request.parametric = !f.no_parametric;
  request.json = f.json;
  // An in-process caller gets the JSON through --json - and the bar through its progress sink
  // (stability::detail::ScopedProgressSink), never on stderr.
  request.progress = !f.quiet && (f.json != "-" || stability::detail::ProgressSinkInstalled());
  request.sampled_data = f.sampled_data;
  try {
    request.scheme = model::ParseIntegrationScheme(f.integrator);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--integrator: ") + e.what());
  }
  RunMargin(loop, request);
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
