#include "cli/montecarlo_run.hpp"

#include <cmath>
#include <iostream>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "compensation/loop_compensator.hpp"
#include "model/interface_receptance.hpp"
#include "model/rths_loop.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/scale_margins.hpp"
#include "stability/family_monte_carlo.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "stability/margins.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::cli {

namespace {

// Normal sampling of the Eq. 13 box without --sigma: +/- 3 sigma spans the box.
constexpr double kBoxSigmas = 3.0;

// The laws of the loop's parameters, or of the Eq. 13 coefficient box as --distribution asks.
std::vector<stability::ParameterDistribution> Distributions(const model::LoopDescription& loop, const MonteCarloRequest& r) {
  std::vector<stability::ParameterDistribution> laws = stability::LoopDistributions(loop);
  if (laws.empty())
    throw UsageError(loop.source + ": nothing is uncertain (give parameters a sigma, range or relative, or an Eq. 1 actuator with [uncertainty] relative)");
  if (!std::isnan(r.sigma) && r.distribution != "normal") throw UsageError("--sigma: only with --distribution normal");
  if (r.distribution.empty()) return laws;
  if (r.distribution != "uniform" && r.distribution != "normal")
    throw UsageError("--distribution = '" + r.distribution + "': must be uniform or normal");
  if (!loop.Box().coefficient_box)
    throw UsageError("--distribution: " + loop.source +
                     " draws its named parameters from their own laws (sigma: normal, range or relative: uniform); --distribution "
                     "re-draws the Eq. 13 coefficient box of a preset or coefficient actuator");
  if (r.distribution == "uniform") return laws;  // the coefficient box's own law
  if (!std::isnan(r.sigma) && !(r.sigma > 0.0)) throw UsageError(fmt::format("--sigma = {:g}: must be > 0", r.sigma));
  const double relative_sigma = std::isnan(r.sigma) ? loop.relative_uncertainty / kBoxSigmas : r.sigma;
  for (auto& d : laws) {
    d.law = "normal";
    d.sigma = relative_sigma * std::abs(d.nominal);
    d.lower = -std::numeric_limits<double>::infinity();
    d.upper = std::numeric_limits<double>::infinity();
  }
  return laws;
}

// The SDOF ratio of --ratio: a number, or the loop's nominal or parametric margin at the structure.
double ResolveRatio(const model::LoopDescription& loop, const MonteCarloRequest& r, const model::Structure& structure,
                    const std::optional<lti::TransferFunction>& continuous, nlohmann::json* source) {
  if (r.ratio.empty()) throw UsageError("--ratio: give the specimen ratio p (a number, or nominal | parametric)");
  if (r.ratio == "nominal") {
    const stability::ScaleMargin m =
        stability::ComputeScaleMargin(stability::MakeSdofLoop(loop.ActuatorAt(), loop.actuator.delay_s, structure, r.term, continuous));
    *source = {{"rule", "nominal"}, {"kind", "nominal"}, {"margin", report::ScaleMarginJson(m)}};
    return m.scale;
  }
  if (r.ratio == "parametric") {
    const stability::EngineChoice engine = stability::ChooseEngine(loop);
    if (engine.exact_box_margin()) {
      const stability::ParametricMargin p =
          stability::ComputeParametricMargin(model::RthsLoop(structure, r.term, engine.eq1_box->nominal(), continuous), *engine.eq1_box);
      *source = {{"rule", "parametric"}, {"kind", "parametric_exact"}, {"margin", report::ExactBoxMarginJson(p)}};
      return p.ratio;
    }
    // Not the Eq. 1 family: no exact margin over the box, but a proven lower bound of it.
    const stability::RobustBoundSummary b = stability::ComputeRobustScaleBound(stability::MakeSdofFamily(loop, structure, r.term, continuous));
    if (!stability::IsCertified(b))
      throw UsageError("--ratio parametric: " + loop.source + " has no exact margin over its box (" + engine.why_not_eq1 +
                       ") and its certified lower bound was not proven (" + b.message + "); give --ratio a number");
    *source = {{"rule", "parametric"}, {"kind", "certified_lower_bound"}, {"margin", report::RobustBoundJson(b)}};
    return b.lower_bound;
  }
  const double ratio = ParseNumber(r.ratio, "--ratio");
  if (!(ratio >= 0.0 && ratio <= 1.0)) throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1]", ratio));
  *source = {{"rule", "number"}, {"kind", "given"}, {"margin", nullptr}};
  return ratio;
}

}  // namespace

void RunMonteCarlo(const model::LoopDescription& loop, const MonteCarloRequest& r) {
  if (r.samples < 1 || r.samples > 1000000000LL) throw UsageError(fmt::format("--samples = {}: must be from 1 to 1000000000", r.samples));
  if (r.threads < 0) throw UsageError(fmt::format("--threads = {}: must be >= 0 (0 = all cores)", r.threads));
  const auto distributions = Distributions(loop, r);
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const bool compensated = built.compensated();
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  stability::MonteCarloOptions o;
  o.samples = static_cast<std::size_t>(r.samples);
  o.seed = r.seed;
  o.threads = r.threads;
  o.find_worst_sample = r.find_worst_sample;
  nlohmann::json out = {{"command", "montecarlo"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(stability::ChooseEngine(loop))}};
  out["compensator"] = report::LoopCompensatorJson(built);
  std::string text = compensated ? fmt::format("compensator {}\n", built.choice.Describe()) : std::string();
  stability::MonteCarloSummary s;
  nlohmann::json request = {{"distribution", r.distribution.empty() ? nlohmann::json("loop") : nlohmann::json(r.distribution)},
                            {"find_worst_sample", r.find_worst_sample}};
  if (loop.is_mdof()) {
    if (!r.fn.empty()) throw UsageError("--fn: an MDOF loop takes its structure from the loop file");
    if (r.ratio == "nominal" || r.ratio == "parametric")
      throw UsageError("--ratio " + r.ratio + ": an MDOF loop takes the specimen scale lambda as a number (default 1)");
    const double lambda = r.ratio.empty() ? 1.0 : ParseNumber(r.ratio, "--ratio");
    if (!(lambda >= 0.0)) throw UsageError(fmt::format("--ratio = {:g}: the specimen scale must be >= 0", lambda));
    const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
    s = stability::RunMonteCarlo(stability::MakeMdofFamily(loop, h, continuous), distributions, lambda, o,
                                 stability::MakeMdofSampledDataTest(loop, discrete));
    out["fn_hz"] = nullptr;
    out["term"] = nullptr;
    out["ratio"] = nullptr;
    out["ratio_source"] = nullptr;
    out["specimen_scale"] = lambda;
  } else {
    if (r.fn.empty()) throw UsageError("--fn: give the structure's natural frequency [Hz]");
    const double fn = ParseNumber(r.fn, "--fn");
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: must be > 0", fn));
    const model::Structure structure{fn, loop.damping_ratio.value_or(0.02)};
    nlohmann::json source;
    const double ratio = ResolveRatio(loop, r, structure, continuous, &source);
    s = stability::RunMonteCarlo(stability::MakeSdofFamily(loop, structure, r.term, continuous), distributions, ratio, o,
                                 stability::MakeSdofSampledDataTest(loop, structure, r.term, discrete));
    out["fn_hz"] = fn;
    out["term"] = model::to_string(r.term);
    out["ratio"] = ratio;
    out["ratio_source"] = source;
    out["specimen_scale"] = nullptr;
    if (source["kind"] != "given") text += fmt::format("ratio {} = {:.6g} ({})\n", r.ratio, ratio, source["kind"].get<std::string>());
  }
  out["request"] = request;
  out.update(report::MonteCarloJson(s, loop));
  text += s.FullReport();
  if (!r.json.empty()) WriteJson(r.json, out);
  if (r.json != "-") std::cout << text;
}

}  // namespace rths::cli
