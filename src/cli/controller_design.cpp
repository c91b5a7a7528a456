#include "cli/controller_design.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "lti/check.hpp"
#include "model/loop_file.hpp"
#include "report/result_json.hpp"

namespace rths::cli {

namespace {

namespace fs = std::filesystem;
using report::JsonNumber;

// The command-line flag of a constraint named by the library.
std::string ConstraintFlag(const std::string& name, bool tracking_error_given) {
  if (name == "max_tracking_error") return "--max-tracking-error";
  if (name == "tracking_no_worse") return tracking_error_given ? "" : "--max-tracking-error (default: no worse than the baseline at every frequency of --tracking-band-hz)";
  if (name == "min_phase_margin") return "--min-phase-margin";
  if (name == "max_pole_radius") return "--max-pole-radius";
  if (name == "max_hf_gain") return "--max-hf-gain";
  return "";  // a stable, valid tracking loop: no flag bounds it (--range says where the search looks)
}

nlohmann::json Values(const design::ControllerDesignSummary& s, const std::vector<double>& values) {
  nlohmann::json v = nlohmann::json::object();
  for (std::size_t i = 0; i < s.parameters.size(); ++i) v[design::to_string(s.parameters[i])] = values[i];
  return v;
}

nlohmann::json PointJson(const design::ControllerDesignSummary& s, const design::ControllerDesignPoint& p) {
  nlohmann::json loops = nlohmann::json::array();
  for (const auto& r : p.per_loop) {
    loops.push_back({{"loop", r.loop},
                     {"margin", r.mdof ? "specimen_scale_margin" : "ratio"},
                     {"certified_lower_bound", JsonNumber(r.certified_margin)},
                     {"upper_bound", JsonNumber(r.upper_bound)},
                     {"certified", r.certified},
                     {"margin_method", r.margin_method},
                     {"critical_fn_hz", JsonNumber(r.critical_fn_hz)},
                     {"nominal_margin", JsonNumber(r.nominal_margin)},
                     {"tracking_error", JsonNumber(r.tracking_error)},
                     {"tracking_excess", JsonNumber(r.tracking_excess)},
                     {"phase_margin_deg", JsonNumber(r.phase_margin_deg)},
                     {"tracking_stable", r.tracking_stable},
                     {"tracking_box_stable", r.tracking_box_stable ? nlohmann::json(*r.tracking_box_stable) : nlohmann::json(nullptr)},
                     {"pole_radius", JsonNumber(r.pole_radius)},
                     {"hf_gain", JsonNumber(r.hf_gain)},
                     {"feasible", r.feasible},
                     {"violated", r.violated},
                     {"message", r.message}});
  }
  return {{"values", Values(s, p.values)},
          {"objective", JsonNumber(p.objective)},
          {"upper_bound", JsonNumber(p.upper_bound)},
          {"feasible", p.feasible},
          {"per_loop", loops}};
}

nlohmann::json SummaryJson(const design::ControllerDesignSummary& s, const ControllerDesignRequest& request) {
  const auto& k = request.options.constraints;
  nlohmann::json loops = nlohmann::json::array();
  for (const auto& l : request.loops) loops.push_back(l.source);
  nlohmann::json free = nlohmann::json::array();
  for (const auto& r : s.ranges)
    free.push_back({{"name", design::to_string(r.parameter)}, {"lower", r.lower}, {"upper", r.upper}, {"scale", r.log_scale ? "log" : "linear"}});
  const bool mdof = request.loops.front().is_mdof();
  nlohmann::json out = {{"command", "design"}, {"target", "controller"}, {"loops", loops}};
  out["inputs"] = {{"objective", mdof ? "the smallest certified lower bound of specimen_scale_margin over the loops"
                                      : "the smallest certified lower bound of the ratio margin over the loops and natural frequencies"},
                   {"fn_hz", mdof ? nlohmann::json(nullptr) : nlohmann::json(request.options.natural_frequencies_hz)},
                   {"max_evaluations", request.options.max_evaluations},
                   {"constraints",
                    {{"max_tracking_error", JsonNumber(s.max_tracking_error)},
                     {"max_tracking_error_source", request.tracking_error_given ? "given" : "baseline"},
                     {"tracking_bound", request.tracking_error_given
                                            ? "max over the band of |C T - 1| <= max_tracking_error"
                                            : "|C T - 1|(f) <= max(baseline's |C T - 1|(f), tracking_floor) at every frequency of the band"},
                     {"tracking_floor", k.tracking_floor},
                     {"tracking_band_hz", k.tracking_band_hz},
                     {"min_phase_margin_deg", JsonNumber(k.min_phase_margin_deg)},
                     {"max_pole_radius", JsonNumber(k.max_pole_radius)},
                     {"max_hf_gain", JsonNumber(k.max_hf_gain)}}}};
  out["free"] = free;
  out["design"] = PointJson(s, s.design);
  out["baseline"] = PointJson(s, s.baseline);
  // Each loop's series compensator at the point: its design delay [s] (null without lae, ic or plc).
  for (const auto& [key, point] : {std::pair<const char*, const design::ControllerDesignPoint*>{"design", &s.design}, {"baseline", &s.baseline}})
    for (std::size_t i = 0; i < request.loops.size() && i < out[key]["per_loop"].size(); ++i) {
      const std::string& kind = request.loops[i].compensator.kind;
      out[key]["per_loop"][i]["compensator_delay_s"] =
          kind == "lae" || kind == "ic" || kind == "plc"
              ? nlohmann::json(design::CompensatorDesignDelayS(design::WithDesignValues(request.loops[i], s.parameters, point->values)))
              : nlohmann::json(nullptr);
    }
  out["better"] = s.better;
  out["certified_better"] = s.certified_better;
  out["active_constraints"] = s.active_constraints;
  out["evaluations"] = s.evaluations;
  out["candidates"] = s.candidates;
  out["status"] = design::to_string(s.status);
  out["message"] = s.message;
  out["solve_time_s"] = s.solve_time_s;
  return out;
}

// Where --write-loop puts each loop's file, checked before the design runs.
std::vector<fs::path> WrittenPaths(const ControllerDesignRequest& request) {
  std::vector<fs::path> out;
  if (request.write_loop.empty()) return out;
  const fs::path dir(request.write_loop);
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw UsageError("--write-loop " + request.write_loop + ": exists and is not a folder");
  std::set<std::string> names;
  for (const auto& loop : request.loops) {
    const fs::path target = dir / fs::path(loop.source).filename();
    if (!names.insert(target.filename().string()).second)
      throw UsageError(fmt::format("--write-loop: two loops are named {}: their designed files would overwrite each other", target.filename().string()));
    if (fs::exists(target, ec) && fs::equivalent(target, loop.source, ec))
      throw UsageError(fmt::format("--write-loop {}: would overwrite the loop file {} itself; give another folder", request.write_loop, loop.source));
    out.push_back(target);
  }
  return out;
}

}  // namespace

std::vector<design::ControllerParameterRange> ParseControllerRanges(const std::vector<std::string>& ranges,
                                                                    const std::vector<design::ControllerParameter>& free) {
  std::vector<design::ControllerParameterRange> out;
  for (const auto& text : ranges) {
    const std::size_t eq = text.find('='), colon = text.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == std::string::npos || colon == std::string::npos)
      throw UsageError(fmt::format("--range = '{}': must be NAME=LO:HI, e.g. feedback.kp=0.5:20", text));
    design::ControllerParameter p;
    try {
      p = design::ParseControllerParameters(text.substr(0, eq)).front();
    } catch (const std::invalid_argument& e) {
      throw UsageError(fmt::format("--range = '{}': {}", text, e.what()));
    }
    if (std::find(free.begin(), free.end(), p) == free.end()) {
      std::string names;
      for (auto q : free) names += (names.empty() ? "" : ",") + design::to_string(q);
      throw UsageError(fmt::format("--range = '{}': {} is not free (the free parameters are {}; --tune names them)", text, design::to_string(p), names));
    }
    const double lo = ParseNumber(text.substr(eq + 1, colon - eq - 1), "--range " + design::to_string(p) + " LO");
    const double hi = ParseNumber(text.substr(colon + 1), "--range " + design::to_string(p) + " HI");
    if (!(lo < hi)) throw UsageError(fmt::format("--range = '{}': the lower end {:g} must be below the upper {:g}", text, lo, hi));
    for (const auto& r : out)
      if (r.parameter == p) throw UsageError(fmt::format("--range = '{}': {} has a range already", text, design::to_string(p)));
    // One sign: searched in log scale, like the default ranges; across 0: linearly.
    out.push_back({p, lo, hi, lo > 0.0 || hi < 0.0});
  }
  return out;
}

void RunControllerDesign(const ControllerDesignRequest& request) {
  const std::vector<fs::path> written = WrittenPaths(request);
  const design::ControllerDesignSummary s = [&] {
    try {
      return design::DesignController(request.loops, request.options);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--loop: ") + e.what());
    }
  }();
  if (!s.IsUsable()) {
    std::string flags;
    for (const auto& u : s.unmet) {
      const std::string flag = ConstraintFlag(u, request.tracking_error_given);
      if (!flag.empty() && flags.find(flag) == std::string::npos) flags += (flags.empty() ? "" : ", ") + flag;
    }
    throw UsageError(fmt::format("{}: the controller design is infeasible: {}", flags.empty() ? "--range" : flags, s.message));
  }
  // The designed loop files, each read back before anything is written (nothing half written).
  std::vector<std::string> texts;
  for (std::size_t i = 0; i < written.size(); ++i) {
    const model::LoopDescription& loop = request.loops[i];
    std::map<std::string, double> values;
    std::string list;
    bool compensator = false;
    for (std::size_t d = 0; d < s.parameters.size(); ++d) {
      list += fmt::format("{}{} = {}", list.empty() ? "" : ", ", design::to_string(s.parameters[d]), s.design.values[d]);
      if (s.parameters[d] == design::ControllerParameter::kCompensatorDelayScale)
        compensator = true;
      else
        values[design::to_string(s.parameters[d])] = s.design.values[d];
    }
    // The designed loop: the controller's numbers, and with compensator.delay_scale its
    // compensator's delay_s (design::WithDesignValues, as the design evaluated it).
    const model::LoopDescription designed = design::WithDesignValues(loop, s.parameters, s.design.values);
    std::string body = model::ReadLoopFileText(loop.source);
    if (!values.empty()) body = model::WithControllerValues(body, loop.source, values);
    if (compensator) body = model::WithCompensatorDelay(body, loop.source, *designed.compensator.delay_s);
    const std::string text = fmt::format("# {}: {} with the tracking controller designed by `rths design` ({}); certified margin {:.6g} over "
                                         "the {} loops designed together (the loop file's own controller: {:.6g}).\n",
                                         written[i].filename().string(), loop.source, list, s.design.objective, request.loops.size(),
                                         s.baseline.objective) +
                             body;
    const model::LoopDescription back = model::ParseLoopText(text, written[i].string());
    for (std::size_t d = 0; d < s.parameters.size(); ++d)
      if (s.parameters[d] != design::ControllerParameter::kCompensatorDelayScale)
        RTHS_CHECK(design::ControllerValue(back.controller, s.parameters[d], back.source) == s.design.values[d]);
    if (compensator) RTHS_CHECK(back.compensator.delay_s == designed.compensator.delay_s && !back.compensator.delay_steps);
    texts.push_back(text);
  }
  nlohmann::json out = SummaryJson(s, request);
  out["written_loops"] = nlohmann::json::array();
  if (!written.empty()) fs::create_directories(request.write_loop);
  for (std::size_t i = 0; i < written.size(); ++i) {
    WriteFileAtomically(written[i].string(), texts[i]);
    out["written_loops"].push_back(written[i].string());
  }
  if (!request.json.empty()) WriteJson(request.json, out);
  if (request.json == "-") return;
  std::cout << s.FullReport();
  const std::string bound =
      request.tracking_error_given
          ? fmt::format("max |C T - 1| <= {:.4g} over 0-{:g} Hz (--max-tracking-error)", s.max_tracking_error, request.options.constraints.tracking_band_hz)
          : fmt::format("|C T - 1| no worse than the baseline's at every frequency of 0-{:g} Hz (or {:g}), the default",
                        request.options.constraints.tracking_band_hz, request.options.constraints.tracking_floor);
  std::cout << fmt::format("  tracking: {}; objective: the smallest certified lower bound of the {} over the loops{}\n", bound,
                           request.loops.front().is_mdof() ? "specimen scale margin" : "ratio margin",
                           request.loops.front().is_mdof() ? "" : " and natural frequencies");
  for (const auto& p : written) std::cout << "  wrote " << p.string() << "\n";
}

}  // namespace rths::cli
