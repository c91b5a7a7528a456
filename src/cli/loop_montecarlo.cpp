#include "cli/loop_montecarlo.hpp"

#include <cmath>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "compensation/loop_compensator.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "report/result_json.hpp"
#include "stability/loop_analysis.hpp"
#include "stability/loop_monte_carlo.hpp"
#include "stability/loop_sampled_data.hpp"

namespace rths::cli {


void RunLoopMonteCarloCommand(const LoopMonteCarloRequest& r) {
  model::LoopDescription loop = model::ReadLoopFile(r.loop);
  if (r.compensator) r.compensator(&loop.compensator);
  if (r.samples < 1 || r.samples > 1000000000LL) throw UsageError(fmt::format("--samples = {}: must be in 1..1e9", r.samples));
  if (r.threads < 0) throw UsageError(fmt::format("--threads = {}: must be >= 0", r.threads));
  const auto distributions = stability::LoopDistributions(loop);
  if (distributions.empty())
    throw UsageError(r.loop + ": nothing is uncertain (give parameters a sigma, range or relative, or an Eq. 1 actuator with [uncertainty] relative)");
  const compensation::Compensator compensator = compensation::MakeLoopCompensator(loop).compensator;
  const bool compensated = compensator.kind() != compensation::CompensatorKind::kNone;
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  stability::LoopMonteCarloOptions o;
  o.samples = static_cast<std::size_t>(r.samples);
  o.seed = r.seed;
  o.threads = r.threads;
  nlohmann::json out = {{"command", "montecarlo"}, {"loop", loop.source}, {"compensator", compensation::to_string(compensator.kind())}};
  stability::LoopMonteCarloSummary s;
  if (loop.is_mdof()) {
    if (!r.fn.empty()) throw UsageError("--fn: an MDOF loop takes its structure from the loop file");
    const double lambda = r.ratio.empty() ? 1.0 : ParseNumber(r.ratio, "--ratio");
    if (!(lambda >= 0.0)) throw UsageError(fmt::format("--ratio = {:g}: the specimen scale must be >= 0", lambda));
    const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
    s = stability::RunLoopMonteCarlo(stability::MakeMdofFamily(loop, h, continuous), distributions, lambda, o,
                                     stability::MakeMdofSampledDataTest(loop, discrete));
    out["specimen_scale"] = lambda;
  } else {
    if (r.fn.empty()) throw UsageError("--fn: give the structure's natural frequency [Hz]");
    const double fn = ParseNumber(r.fn, "--fn");
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: must be > 0", fn));
    if (r.ratio.empty()) throw UsageError("--ratio: give the specimen ratio p");
    const double ratio = ParseNumber(r.ratio, "--ratio");
    if (!(ratio >= 0.0 && ratio <= 1.0)) throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1]", ratio));
    model::SpecimenTerm term = loop.term.value_or(model::SpecimenTerm::kStiffness);
    if (!r.term.empty()) {
      try {
        term = model::ParseSpecimenTerm(r.term);
      } catch (const std::invalid_argument&) {
        throw UsageError("--term = '" + r.term + "': must be stiffness, mass or damping");
      }
    }
    const model::Structure structure{fn, loop.damping_ratio.value_or(0.02)};
    s = stability::RunLoopMonteCarlo(stability::MakeSdofFamily(loop, structure, term, continuous), distributions, ratio, o,
                                     stability::MakeSdofSampledDataTest(loop, structure, term, discrete));
    out["fn_hz"] = fn;
    out["term"] = model::to_string(term);
    out["ratio"] = ratio;
  }
  out.update(report::LoopMonteCarloJson(s, loop));
  if (!r.json.empty()) WriteJson(r.json, out);
  if (r.json != "-") std::cout << s.FullReport();
}

}  // namespace rths::cli
