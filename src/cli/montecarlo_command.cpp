// `rths montecarlo`: Monte Carlo validation of a ratio with random plants from the loop's box (one
// path for --servo, --servo-preset and --loop), and `rths montecarlo --table1` for the paper's
// Table 1 beside our computation (the Eq. 1 family over its Eq. 13 box only).

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/montecarlo_run.hpp"
#include "cli/compensator_flags.hpp"
#include "compensation/compensator.hpp"
#include "compensation/loop_compensator.hpp"
#include "model/loop_file.hpp"
#include "report/paper_reference.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margins.hpp"
#include "stability/monte_carlo.hpp"
#include "stability/table1.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

// Each row of --table1 is six Monte Carlo runs of --samples each: more rows than this is a mistake.
constexpr std::size_t kMaxTable1Rows = 1000;

struct MonteCarloFlags {
  std::string servo, servo_preset, term = "stiffness", fn, ratio, distribution = "uniform";
  std::string weight, pole_rule = "least-damped-pair", json, csv, loop;
  double uncertainty = 0.10, damping_ratio = 0.02, sigma = std::numeric_limits<double>::quiet_NaN();
  CompensatorFlags compensator;
  int threads = 0;
  long long samples = 10000;
  unsigned long long seed = 1;
  bool table1 = false, no_worst = false, no_parametric = false, quiet = false;
  std::set<std::string> given;  // the flags given on the command line (compensator flags override a loop file's)
};

nlohmann::json ServoJson(const std::array<double, 4>& a) {
  return {{"a3", a[0]}, {"a2", a[1]}, {"a1", a[2]}, {"a0", a[3]}};
}

// The loop of the command line: --loop reads one, --servo and --servo-preset build the one
// model::LoopDescription::FromServo describes (the Eq. 1 family with its Eq. 13 box), and the flags
// given on the command line override its values (as `rths margin` does).
model::LoopDescription LoopOf(const MonteCarloFlags& f) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (given("--uncertainty")) ApplyUncertaintyFlag(f.uncertainty, &loop);
  ApplyDampingRatioFlag(f.damping_ratio, given("--damping-ratio"), &loop);
  if (given("--term") || !loop.term) {
    try {
      loop.term = model::ParseSpecimenTerm(f.term);
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + f.term + "': must be stiffness, mass or damping");
    }
  }
  // The flags' own checks (they name the flag), then the given ones override the file.
  if (f.compensator.kind != "custom") CompensatorSettingsOf(f.compensator);
  ApplyCompensatorFlags(f.compensator, f.given, &loop.compensator);
  if (given("--allow-unstable")) loop.compensator.allow_unstable = f.compensator.allow_unstable;
  return loop;
}

// --table1: the paper's Table 1, defined on the Eq. 13 box, so only for the Eq. 1 family over it.
void RunTable1(const MonteCarloFlags& f, const model::LoopDescription& loop) {
  const stability::EngineChoice engine = stability::ChooseEngine(loop);
  if (!engine.eq1())
    throw UsageError("--table1: the paper's Table 1 is defined on the Eq. 13 box of an Eq. 1 actuator, and " + loop.source + " has " +
                     engine.why_not_eq1);
  if (!f.ratio.empty()) throw UsageError("--ratio: not with --table1 (the table's ratios come from the margins)");
  if (f.given.count("--no-worst")) throw UsageError("--no-worst: not with --table1 (the table reports fractions, never a worst sample)");
  if (f.samples < 1 || f.samples > 1000000000LL)
    throw UsageError(fmt::format("--samples = {}: must be from 1 to 1000000000", f.samples));
  if (f.threads < 0) throw UsageError(fmt::format("--threads = {}: must be >= 0 (0 = all cores)", f.threads));
  const model::ParameterBox& box = *engine.eq1_box;
  const model::ServoModel& servo = box.nominal();
  const model::SpecimenTerm term = *loop.term;
  const double damping_ratio = *loop.damping_ratio;
  stability::Eq1MonteCarloOptions mc;
  mc.samples = static_cast<std::size_t>(f.samples);
  mc.seed = f.seed;
  mc.threads = f.threads;
  mc.find_worst_sample = false;  // Table 1 reports fractions; the worst sample costs eigenvalues
  mc.progress = !f.quiet;
  try {
    mc.distribution = stability::ParseSamplingDistribution(f.distribution);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--distribution: ") + e.what());
  }
  if (!std::isnan(f.sigma)) {
    if (mc.distribution != stability::SamplingDistribution::kNormal) throw UsageError("--sigma: only with --distribution normal");
    if (!(f.sigma > 0.0)) throw UsageError(fmt::format("--sigma = {:g}: must be > 0", f.sigma));
    mc.normal_relative_sigma = f.sigma;
  }
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const bool compensated = built.compensated();
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  nlohmann::json inputs = {{"servo", ServoJson(servo.coefficients())},
                           {"term", model::to_string(term)},
                           {"uncertainty", box.relative_half_width()},
                           {"damping_ratio", damping_ratio},
                           {"compensator", compensation::to_string(compensator.kind())},
                           {"samples", mc.samples},
                           {"seed", mc.seed},
                           {"distribution", f.distribution}};
  inputs["delay_steps"] = compensated ? nlohmann::json(compensator.options().DelaySteps()) : nlohmann::json(nullptr);
  inputs["delay_s"] = compensated ? nlohmann::json(compensator.options().DelayS()) : nlohmann::json(nullptr);
  inputs["sample_rate_hz"] = compensated ? nlohmann::json(compensator.options().sample_rate_hz) : nlohmann::json(nullptr);
  inputs["delay_source"] = compensated ? nlohmann::json(compensation::to_string(built.choice.source)) : nlohmann::json(nullptr);
  stability::Table1Options t;
  t.term = term;
  t.damping_ratio = damping_ratio;
  t.monte_carlo = mc;
  t.validate_parametric = !f.no_parametric;
  if (!f.fn.empty()) {
    t.natural_frequencies_hz = ParseList(f.fn, "--fn", kMaxTable1Rows);
    for (double fn : t.natural_frequencies_hz)
      if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  }
  uncertainty::PaperWeightOptions paper;
  try {
    paper.pole_rule = uncertainty::ParsePaperWeightPoleRule(f.pole_rule);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight-pole-rule: ") + e.what());
  }
  const std::string weight_spec = f.weight.empty() ? "envelope" : f.weight;
  std::unique_ptr<uncertainty::Weight> weight;
  try {
    weight = std::make_unique<uncertainty::Weight>(stability::ChooseLoopWeight(weight_spec, loop, paper).weight);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight: ") + e.what());
  }
  inputs["weight"] = weight_spec;
  inputs["weight_pole_rule"] = f.pole_rule;
  // The paper's printed Table 1 is a reference for its own set-up only (Eq. 12's actuator, ...).
  const bool paper_setup = report::IsPaperTable1Setup(servo.coefficients(), box.relative_half_width(), term, damping_ratio, compensated);
  if (paper_setup) t.reference = report::PaperTable1();
  inputs["compared_with_paper"] = paper_setup;
  const auto table = stability::ComputeTable1(box, *weight, continuous, compensation::to_string(compensator.kind()), t);
  nlohmann::json out = {{"command", "montecarlo"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(engine)}};
  out["inputs"] = inputs;
  out["table1"] = report::Table1Json(table);
  if (!f.csv.empty()) WriteFileAtomically(f.csv, table.Csv());
  std::string text = table.FullReport();
  if (compensated) text = fmt::format("compensator {}\n", built.choice.Describe()) + text;
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

void RunMonteCarloCommand(const MonteCarloFlags& f) {
  const model::LoopDescription loop = LoopOf(f);
  if (f.table1) {
    RunTable1(f, loop);
    return;
  }
  if (!f.weight.empty()) throw UsageError("--weight: only with --table1");
  if (!f.csv.empty()) throw UsageError("--csv: only with --table1");
  if (f.no_parametric) throw UsageError("--no-parametric: only with --table1");
  MonteCarloRequest r;
  r.term = *loop.term;
  r.fn = f.fn;
  r.ratio = f.ratio;
  if (f.given.count("--distribution")) r.distribution = f.distribution;
  r.sigma = f.sigma;
  r.samples = f.samples;
  r.seed = f.seed;
  r.threads = f.threads;
  r.find_worst_sample = !f.no_worst;
  r.json = f.json;
  RunMonteCarlo(loop, r);
}

}  // namespace

Command MonteCarloCommand() {
  return {"montecarlo", [](CLI::App& app) -> std::function<void()> {
            app.description("Monte Carlo validation with random plants from the loop's box; --table1 for the paper's Table 1");
            auto f = std::make_shared<MonteCarloFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--loop", f->loop, "loop file (TOML): draws its parameters from their own laws (normal for sigma, uniform over range); flags override it");
            app.add_option("--term", f->term, "stiffness | mass | damping");
            app.add_option("--fn", f->fn, "natural frequency [Hz]; with --table1 the rows (list or START:STOP:COUNT, default 1..20)");
            app.add_option("--ratio", f->ratio, "specimen ratio p in [0, 1], or nominal | parametric (that margin: exact on the Eq. 1 box, else the certified lower bound); MDOF: lambda");
            app.add_option("--samples", f->samples, "random plants (per cell with --table1)");
            app.add_option("--seed", f->seed, "seed; each sample is a function of (seed, case, index)");
            app.add_option("--distribution", f->distribution, "Eq. 13 coefficient box: uniform (in the box; Table 1) | normal (untruncated); default: the loop's own laws");
            app.add_option("--sigma", f->sigma, "relative standard deviation of normal sampling (default half-width / 3)");
            app.add_option("--threads", f->threads, "OpenMP threads (0 = all); results do not depend on it");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            AddCompensatorFlags(app, f->compensator);
            app.add_flag("--no-worst", f->no_worst, "skip the most destabilising sample (eigenvalues of every sample)");
            app.add_flag("--table1", f->table1, "the paper's Table 1: p_ku, quartiles, p_kn at each fn, beside the printed table");
            app.add_option("--weight", f->weight, "with --table1: weight for p_ku, envelope (default; reproduces Table 1) | paper | fitted:N");
            app.add_option("--weight-pole-rule", f->pole_rule, "least-damped-pair (reproduces Eq. 15) | smallest-real-part");
            app.add_flag("--no-parametric", f->no_parametric, "with --table1: skip the validation at the exact parametric margin");
            app.add_option("--csv", f->csv, "with --table1: write the table as CSV to FILE");
            app.add_flag("--quiet", f->quiet, "no progress bar on stderr (--table1)");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunMonteCarloCommand(*f);
            };
          }};
}

}  // namespace rths::cli
