// `rths montecarlo`: Monte Carlo validation of a ratio with random servo models from the box, and
// `rths montecarlo --table1` for the paper's Table 1 beside our computation.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/loop_montecarlo.hpp"
#include "cli/compensator_flags.hpp"
#include "compensation/compensator.hpp"
#include "report/paper_reference.hpp"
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
  bool term_given = false;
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

nlohmann::json SummaryJson(const stability::MonteCarloSummary& s) {
  nlohmann::json j = {{"ratio", s.ratio},
                      {"unstable_fraction", s.unstable_fraction},
                      {"unstable", s.unstable},
                      {"ci95", {s.ci95[0], s.ci95[1]}},
                      {"samples", s.samples},
                      {"seed", s.seed},
                      {"case_index", s.case_index},
                      {"distribution", to_string(s.distribution)},
                      {"relative_half_width", s.relative_half_width},
                      {"characteristic_degree", s.degree},
                      {"threads", s.threads},
                      {"solve_time_s", s.solve_time_s}};
  if (s.distribution == stability::SamplingDistribution::kNormal) j["normal_relative_sigma"] = s.normal_relative_sigma;
  if (s.worst.available) {
    j["worst_sample"] = {{"index", s.worst.index},
                         {"servo", ServoJson(s.worst.servo)},
                         {"spectral_abscissa_rad_s", s.worst.spectral_abscissa_rad_s},
                         {"stable", s.worst.stable}};
  } else {
    j["worst_sample"] = nullptr;
  }
  return j;
}

nlohmann::json Table1Json(const stability::Table1Summary& t) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : t.rows) {
    nlohmann::json row = {{"fn_hz", r.fn_hz},
                          {"p_kn", r.nominal.ratio},
                          {"p_ku", r.robust.ratio},
                          {"ratios", r.ratios},
                          {"unstable_percent", r.unstable_percent},
                          {"unstable", nlohmann::json::array()},
                          {"ci95_percent", nlohmann::json::array()}};
    for (const auto& c : r.cells) {
      row["unstable"].push_back(c.unstable);
      row["ci95_percent"].push_back({100.0 * c.ci95[0], 100.0 * c.ci95[1]});
    }
    row["paper_percent"] = r.paper_percent ? nlohmann::json(*r.paper_percent) : nlohmann::json(nullptr);
    row["difference_pp"] = r.difference_pp ? nlohmann::json(*r.difference_pp) : nlohmann::json(nullptr);
    if (r.parametric) {
      row["p_exact"] = r.parametric->ratio;
      row["unstable_below_p_exact"] = r.parametric_check->unstable;
      row["family_stable_below_p_exact"] = *r.family_stable_below_exact;
    }
    rows.push_back(row);
  }
  nlohmann::json j = {{"weight", t.weight},
                      {"compensator", t.compensator},
                      {"servo", ServoJson(t.servo)},
                      {"relative_half_width", t.relative_half_width},
                      {"damping_ratio", t.damping_ratio},
                      {"samples_per_cell", t.samples_per_cell},
                      {"seed", t.seed},
                      {"distribution", to_string(t.distribution)},
                      {"columns", stability::Table1ColumnNames()},
                      {"compared_cells", t.compared_cells},
                      {"mean_absolute_difference_pp", t.mean_absolute_difference_pp},
                      {"max_absolute_difference_pp", t.max_absolute_difference_pp},
                      {"robust_column_all_stable", t.robust_column_all_stable},
                      {"checks", t.checks},
                      {"threads", t.threads},
                      {"margins_time_s", t.margins_time_s},
                      {"monte_carlo_time_s", t.monte_carlo_time_s},
                      {"parametric_time_s", t.parametric_time_s},
                      {"total_time_s", t.total_time_s},
                      {"rows", rows}};
  j["parametric_all_stable"] = t.parametric_all_stable ? nlohmann::json(*t.parametric_all_stable) : nlohmann::json(nullptr);
  return j;
}

void RunMonteCarloCommand(const MonteCarloFlags& f) {
  if (!f.loop.empty()) {
    if (!f.servo.empty() || !f.servo_preset.empty())
      throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
    if (f.table1) throw UsageError("--table1: not with --loop (the table is the paper's Eq. 1 box)");
    LoopMonteCarloRequest r{f.loop, f.term_given ? f.term : "", f.fn, f.ratio, f.samples, f.seed, f.threads, f.json, {}};
    r.compensator = [&f](model::CompensatorDescription* c) { ApplyCompensatorFlags(f.compensator, f.given, c); };
    RunLoopMonteCarloCommand(r);
    return;
  }
  const model::ServoModel servo = ParseServo(f.servo, f.servo_preset);
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  try {
    term = model::ParseSpecimenTerm(f.term);
  } catch (const std::invalid_argument&) {
    throw UsageError("--term = '" + f.term + "': must be stiffness, mass or damping");
  }
  if (!(f.uncertainty > 0.0 && f.uncertainty < 1.0))
    throw UsageError(fmt::format("--uncertainty = {:g}: must be in (0, 1)", f.uncertainty));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  if (f.samples < 1 || f.samples > 1000000000LL)
    throw UsageError(fmt::format("--samples = {}: must be from 1 to 1000000000", f.samples));
  if (f.threads < 0) throw UsageError(fmt::format("--threads = {}: must be >= 0 (0 = all cores)", f.threads));
  stability::MonteCarloOptions mc;
  mc.samples = static_cast<std::size_t>(f.samples);
  mc.seed = f.seed;
  mc.threads = f.threads;
  mc.find_worst_sample = !f.no_worst;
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
  const model::ParameterBox box(servo, f.uncertainty);
  const ResolvedCompensator resolved = ResolveCompensator(f.compensator, &servo);
  const compensation::Compensator& compensator = resolved.compensator;
  const bool compensated = resolved.compensated();
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  nlohmann::json inputs = {{"servo", ServoJson(servo.coefficients())},
                           {"servo_preset", f.servo_preset},
                           {"term", model::to_string(term)},
                           {"uncertainty", f.uncertainty},
                           {"damping_ratio", f.damping_ratio},
                           {"compensator", f.compensator.kind},
                           {"samples", mc.samples},
                           {"seed", mc.seed},
                           {"distribution", f.distribution}};
  if (compensated) {
    inputs["delay_steps"] = compensator.options().DelaySteps();
    inputs["delay_s"] = compensator.options().DelayS();
    inputs["sample_rate_hz"] = compensator.options().sample_rate_hz;
    inputs["delay_source"] = compensation::to_string(resolved.choice.source);
  }
  nlohmann::json out = {{"command", "montecarlo"}};
  std::string text;

  if (f.table1) {
    if (!f.ratio.empty()) throw UsageError("--ratio: not with --table1 (the table's ratios come from the margins)");
    stability::Table1Options t;
    t.term = term;
    t.damping_ratio = f.damping_ratio;
    t.monte_carlo = mc;
    t.monte_carlo.find_worst_sample = false;  // Table 1 reports fractions; the worst sample costs eigenvalues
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
      weight = std::make_unique<uncertainty::Weight>(uncertainty::MakeWeight(weight_spec, box, paper));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--weight: ") + e.what());
    }
    inputs["weight"] = weight_spec;
    inputs["weight_pole_rule"] = f.pole_rule;
    // The paper's printed Table 1 is a reference for its own set-up only (Eq. 12's actuator, ...).
    const bool paper_setup = report::IsPaperTable1Setup(servo.coefficients(), f.uncertainty, term, f.damping_ratio, compensated);
    if (paper_setup) t.reference = report::PaperTable1();
    inputs["compared_with_paper"] = paper_setup;
    const auto table = stability::ComputeTable1(box, *weight, continuous, f.compensator.kind, t);
    out["inputs"] = inputs;
    out["table1"] = Table1Json(table);
    if (!f.csv.empty()) WriteFileAtomically(f.csv, table.Csv());
    text = table.FullReport();
  } else {
    if (!f.weight.empty()) throw UsageError("--weight: only with --table1");
    if (!f.csv.empty()) throw UsageError("--csv: only with --table1");
    if (f.fn.empty()) throw UsageError("--fn: give the structure's natural frequency [Hz]");
    const double fn = ParseNumber(f.fn, "--fn");
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: must be > 0", fn));
    const model::RthsLoop loop(model::Structure{fn, f.damping_ratio}, term, servo, continuous);
    if (f.ratio.empty()) throw UsageError("--ratio: give the specimen ratio p (a number, or nominal | parametric)");
    double ratio = 0.0;
    if (f.ratio == "nominal") {
      ratio = stability::ComputeNominalMargin(loop.Affine()).ratio;
    } else if (f.ratio == "parametric") {
      ratio = stability::ComputeParametricMargin(loop, box).ratio;
    } else {
      ratio = ParseNumber(f.ratio, "--ratio");
      if (!(ratio >= 0.0 && ratio <= 1.0)) throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1]", ratio));
    }
    inputs["fn_hz"] = fn;
    inputs["ratio"] = f.ratio;
    const auto summary = stability::RunMonteCarlo(loop, box, ratio, mc);
    out["inputs"] = inputs;
    const nlohmann::json fields = SummaryJson(summary);
    for (const auto& [key, value] : fields.items()) out[key] = value;
    text = summary.FullReport();
  }
  if (compensated) text = fmt::format("compensator {}\n", resolved.choice.Describe()) + text;
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

}  // namespace

Command MonteCarloCommand() {
  return {"montecarlo", [](CLI::App& app) -> std::function<void()> {
            app.description("Monte Carlo validation with random servo models from the box; --table1 for the paper's Table 1");
            auto f = std::make_shared<MonteCarloFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--loop", f->loop, "a loop file: draws its parameters from their own distributions (normal for sigma, uniform over range)");
            app.add_option("--term", f->term, "stiffness | mass | damping")->each([f](const std::string&) { f->term_given = true; });
            app.add_option("--fn", f->fn, "natural frequency [Hz]; with --table1 the rows (list or START:STOP:COUNT, default 1..20)");
            app.add_option("--ratio", f->ratio, "specimen ratio p in [0, 1], or nominal | parametric (that margin)");
            app.add_option("--samples", f->samples, "random servo models (per cell with --table1)");
            app.add_option("--seed", f->seed, "seed; each sample is a function of (seed, case, index)");
            app.add_option("--distribution", f->distribution, "uniform (in the box; Table 1) | normal");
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
            app.add_flag("--quiet", f->quiet, "no progress bar on stderr");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunMonteCarloCommand(*f);
            };
          }};
}

}  // namespace rths::cli
