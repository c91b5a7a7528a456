// `rths evaluate`: the RTHS benchmark's procedure in one command. For every loop file and every
// ground motion: the virtual RTHS of the nominal plant (trial 1) and of N - 1 plants drawn from
// the loop file's distributions (simulation::TrialPlants), with the loop's sensors and converters,
// each judged by the benchmark's criteria J1-J9 over the record and by the stability verdict
// (simulation::EvaluateLoopRecord, which the study's `evaluation` analysis runs too; the JSON is
// report::RecordEvaluationJson's); beside them the loop's margins as `rths margin --loop` computes
// them (stability::ComputeMdofLoop), the certified bounds over the box with --certified.
//
// In every trial the numerical substructure stays the nominal partition (the reference structure
// minus the nominal specimen) while the physical plant and specimen vary; the benchmark's released
// code rebuilds the partition with each trial's drawn k_e instead. Keeping it nominal is what a lab
// does (it cannot know the specimen's true stiffness) and what the Monte Carlo of the margins does.

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "compensation/loop_compensator.hpp"
#include "report/result_json.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/evaluation.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/family_monte_carlo.hpp"

namespace rths::cli {

namespace {

// More trials than this would run for days at a few tens of milliseconds each.
constexpr long long kMaxTrials = 1000000;

struct EvaluateFlags {
  std::vector<std::string> loops, ground_motions;
  std::string ground_motion_units;  // empty: g for .AT2, required for two columns
  double ground_motion_scale = 1.0, pga_m_s2 = std::nan(""), pad_s = 20.0, growth_threshold_per_s = 0.0;
  long long trials = 1;
  std::uint64_t seed = 1, noise_seed = 0;
  bool no_instrumentation = false, certified = false;
  int threads = 0;
  std::string json;
  std::set<std::string> given;
};

// One loop file, read and set up once for every record.
struct EvaluatedLoop {
  model::LoopDescription loop;
  std::optional<lti::TransferFunction> discrete;  // the series compensator's C(z)
  std::vector<simulation::PhysicalPlant> plants;
  std::vector<model::ParameterValues> values;
  stability::MdofLoopSummary margins;
  double scale_searched_to = 0.0;
};

void CheckFlags(const EvaluateFlags& f) {
  if (f.loops.empty()) throw UsageError("--loop is required: one or more loop files (the benchmark's four cases, say)");
  if (f.ground_motions.empty())
    throw UsageError("--ground-motion is required: one or more records, PEER .AT2 or two columns (time s, acceleration)");
  if (f.trials < 1 || f.trials > kMaxTrials) throw UsageError(fmt::format("--trials = {}: must be from 1 to {}", f.trials, kMaxTrials));
  if (f.threads < 0) throw UsageError(fmt::format("--threads = {}: must be >= 0 (0 = all cores)", f.threads));
  if (!(std::isfinite(f.pad_s) && f.pad_s >= 0.0)) throw UsageError(fmt::format("--pad = {:g} s: must be >= 0", f.pad_s));
  CheckGroundMotionScaleFlags(f.pga_m_s2, f.ground_motion_scale, f.given.count("--pga") > 0, f.given.count("--ground-motion-scale") > 0);
}

EvaluatedLoop ReadLoop(const std::string& path, const EvaluateFlags& f) {
  EvaluatedLoop e;
  e.loop = LoopOfFlags("", "", path);
  if (!e.loop.is_mdof())
    throw UsageError("--loop " + path + ": an SDOF loop; rths evaluate runs the benchmark's MDOF procedure (structure.mass, damping and "
                     "stiffness with specimen.impedance), use rths simulate --loop for an SDOF one");
  if (f.given.count("--noise-seed")) e.loop.instrumentation.noise_seed = f.noise_seed;
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(e.loop);
  const bool compensated = built.compensated();
  if (compensated) e.discrete = built.compensator.discrete();
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  try {
    e.plants = simulation::TrialPlants(e.loop, static_cast<std::size_t>(f.trials), f.seed, &e.values);
  } catch (const std::invalid_argument& error) {
    const std::string what = error.what();
    if (what.find("no parameter is uncertain") != std::string::npos) throw UsageError("--trials: " + what);
    throw;
  }
  // The margins `rths margin --loop` gives: nominal scale and delay margins, and with --certified
  // the vertex bound and the certified bounds over the box.
  stability::MarginOptions options;
  options.compute_parametric = f.certified;
  options.compute_robust_parametric = f.certified;
  e.scale_searched_to = options.mdof_scale_max;
  e.margins = stability::ComputeMdofLoop(e.loop, continuous, compensation::to_string(built.compensator.kind()), options);
  return e;
}

std::string MarginsText(const EvaluatedLoop& e, bool certified) {
  const auto& m = e.margins;
  std::string out = fmt::format("  margins (nominal): {}; specimen scale margin {}, delay margin {}\n", m.stable ? "stable" : "UNSTABLE",
                                m.specimen_scale.limited ? fmt::format("{:.4g} (at {:.4g} Hz)", m.specimen_scale.scale,
                                                                       m.specimen_scale.crossing_frequency_hz)
                                                         : fmt::format("> {:g}", e.scale_searched_to),
                                m.delay.stable ? fmt::format("{:.4g} ms", 1e3 * m.delay.delay_margin_s) : std::string("-"));
  if (!certified) return out + "  certified bounds over the box: not computed (--certified)\n";
  if (m.robust_scale && m.robust_delay)
    out += fmt::format("  certified over the box: specimen scale margin >= {:.4g}{}, delay margin >= {:.4g} ms{}\n", m.robust_scale->lower_bound,
                       stability::IsCertified(*m.robust_scale) ? "" : " (NOT certified)", 1e3 * m.robust_delay->lower_bound,
                       stability::IsCertified(*m.robust_delay) ? "" : " (NOT certified)");
  return out;
}

void RunEvaluate(const EvaluateFlags& f) {
  CheckFlags(f);
  if (f.given.count("--noise-seed") && f.no_instrumentation)
    throw UsageError("--noise-seed: not with --no-instrumentation (there is no sensor noise to seed)");
  const auto start = std::chrono::steady_clock::now();
  std::vector<EvaluatedLoop> loops;
  for (const auto& path : f.loops) loops.push_back(ReadLoop(path, f));
  std::vector<simulation::GroundMotion> records;
  for (const auto& path : f.ground_motions) records.push_back(ReadGroundMotionFlag(path, f.ground_motion_units));
  nlohmann::json results = nlohmann::json::array();
  std::string text;
  for (const EvaluatedLoop& e : loops) {
    for (std::size_t r = 0; r < records.size(); ++r) {
      simulation::RecordEvaluationOptions ro;
      ro.ground_motion.target_pga_m_s2 = f.pga_m_s2;
      ro.ground_motion.scale = f.ground_motion_scale;
      ro.ground_motion.pad_s = f.pad_s;
      ro.instrumentation_enabled = !f.no_instrumentation;
      ro.growth_threshold_per_s = f.growth_threshold_per_s;
      ro.trials.threads = f.threads;
      const simulation::RecordEvaluation ev = simulation::EvaluateLoopRecord(e.loop, e.discrete, e.plants, records[r], ro);
      const simulation::EvaluationSummary& s = ev.summary;
      nlohmann::json j = report::RecordEvaluationJson(e.loop, f.ground_motions[r], ev, e.values,
                                                      report::EvaluationMarginsJson(e.margins, e.scale_searched_to, f.certified));
      results.push_back(std::move(j));
      text += fmt::format("loop {} under {} (scale {:.6g}, PGA {:.4g} m/s^2, {} record samples at {:g} Hz), {} trial{} (seed {}), "
                          "instrumentation {}\n",
                          e.loop.source, f.ground_motions[r], ev.ground_motion_scale, ev.pga_m_s2, ev.record_samples, ev.sample_rate_hz, s.trials,
                          s.trials == 1 ? "" : "s", f.seed, ev.instrumented ? "on" : "off");
      text += MarginsText(e, f.certified);
      text += fmt::format("  unstable {} of {} ({:.1f} %), force capacity exceeded {} of {} ({:.1f} %)\n", s.unstable, s.trials,
                          100.0 * s.unstable_fraction, s.capacity_exceeded, s.trials, 100.0 * s.capacity_exceeded_fraction);
      text += s.FullReport();
    }
  }
  nlohmann::json request = {{"loops", f.loops},
                            {"ground_motions", f.ground_motions},
                            {"ground_motion_units", f.ground_motion_units.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.ground_motion_units)},
                            {"ground_motion_scale", f.given.count("--pga") ? nlohmann::json(nullptr) : nlohmann::json(f.ground_motion_scale)},
                            {"pga_m_s2", report::JsonNumber(f.pga_m_s2)},
                            {"pad_s", f.pad_s},
                            {"trials", f.trials},
                            {"seed", f.seed},
                            {"instrumentation", !f.no_instrumentation},
                            {"noise_seed", f.given.count("--noise-seed") ? nlohmann::json(f.noise_seed) : nlohmann::json(nullptr)},
                            {"certified", f.certified},
                            {"growth_threshold_per_s", f.growth_threshold_per_s},
                            {"threads", f.threads}};
  nlohmann::json out = {{"command", "evaluate"},
                        {"request", request},
                        {"partition", "nominal: the numerical substructure is the reference structure minus the nominal specimen in every trial"},
                        {"results", results},
                        {"solve_time_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()}};
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << text;
}

}  // namespace

Command EvaluateCommand() {
  return {"evaluate", [](CLI::App& app) -> std::function<void()> {
            app.description("The RTHS benchmark's procedure: virtual RTHS of loop files under records, nominal and drawn plants, criteria "
                            "J1-J9, stability and force capacity, beside the loops' margins");
            auto f = std::make_shared<EvaluateFlags>();
            app.add_option("--loop", f->loops, "loop file (TOML, MDOF); repeat for several (the benchmark's four cases)");
            app.add_option("--ground-motion", f->ground_motions, "record: PEER .AT2, or two columns time [s], acceleration; repeatable");
            app.add_option("--ground-motion-units", f->ground_motion_units, "g | m/s2: the records' acceleration unit")
                ->default_str("g for .AT2; required for two columns");
            app.add_option("--ground-motion-scale", f->ground_motion_scale, "multiply every record by this (the benchmark's 0.4; not with --pga)");
            app.add_option("--pga", f->pga_m_s2, "scale every record to this peak ground acceleration [m/s^2]")->default_str("the record's own PGA");
            app.add_option("--pad", f->pad_s, "seconds of zeros after each record for the stability verdict (the criteria cover the record only)");
            app.add_option("--trials", f->trials, "trials per loop and record: trial 1 nominal, then plants drawn from the loop's distributions");
            app.add_option("--seed", f->seed, "seed of the drawn plants; trial t >= 2 is the loop Monte Carlo's sample t - 2 of it");
            app.add_flag("--no-instrumentation", f->no_instrumentation, "ideal sensors and converters: ignore the loops' [instrumentation]");
            app.add_option("--noise-seed", f->noise_seed, "seed of the sensor noise, over the loop files' noise_seed")->default_str("the loop file's");
            app.add_flag("--certified", f->certified,
                         "also the vertex bound and the certified bounds of the margins over the box (slow: about a minute a loop)");
            app.add_option("--growth-threshold", f->growth_threshold_per_s, "stable when the free vibration's growth rate is below this [1/s]");
            app.add_option("--threads", f->threads, "OpenMP threads (0 = all); results do not depend on it");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunEvaluate(*f);
            };
          }};
}

}  // namespace rths::cli
