#include "cli/loop_margin.hpp"

#include <cmath>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "cli/margin_json.hpp"
#include "compensation/loop_compensator.hpp"
#include "stability/loop_analysis.hpp"

namespace rths::cli {

namespace {

nlohmann::json Number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json ScaleMarginJson(const stability::ScaleMargin& m) {
  return {{"ratio", m.scale},
          {"crossing_frequency_hz", Number(m.crossing_frequency_hz)},
          {"limited", m.limited},
          {"status", stability::to_string(m.status)},
          {"method", m.method}};
}

nlohmann::json VertexJson(const stability::VertexMargin& v) {
  nlohmann::json worst = nlohmann::json::object();
  for (const auto& [k, x] : v.worst_parameters) worst[k] = x;
  return {{"ratio", v.scale},
          {"crossing_frequency_hz", Number(v.crossing_frequency_hz)},
          {"worst_parameters", v.limited ? worst : nlohmann::json(nullptr)},
          {"vertices", v.vertices},
          {"certified", v.certified},
          {"method", v.method}};
}

nlohmann::json LoopJson(const model::LoopDescription& loop) {
  nlohmann::json params = nlohmann::json::object();
  for (const auto& p : loop.parameters) {
    nlohmann::json q = {{"nominal", p.nominal}};
    if (std::isfinite(p.sigma)) q["sigma"] = p.sigma;
    if (std::isfinite(p.lower)) q["range"] = {p.lower, p.upper};
    params[p.name] = q;
  }
  const auto g = loop.ActuatorAt();
  return {{"source", loop.source},
          {"actuator_form", model::to_string(loop.actuator.form)},
          {"actuator", {{"num", g.num().Descending()}, {"den", g.den().Descending()}}},
          {"delay_s", loop.actuator.delay_s},
          {"parameters", params},
          {"mdof", loop.is_mdof()},
          {"sampled_data", {{"computation_delay_steps", loop.sampled_data.computation_delay_steps},
                            {"specimen_force", loop.sampled_data.specimen_force}}}};
}

}  // namespace

void RunLoopMargin(const model::LoopDescription& loop, const LoopMarginRequest& request) {
  std::optional<compensation::DelayEstimate> estimate;
  const compensation::Compensator compensator = compensation::MakeLoopCompensator(loop, &estimate);
  const bool compensated = compensator.kind() != compensation::CompensatorKind::kNone;
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(compensator.kind());
  nlohmann::json out = {{"command", "margin"}, {"loop", LoopJson(loop)}};
  if (compensated) {
    out["compensator"] = CompensatorToJson(compensator);
    out["compensator"]["stable"] = compensator.is_stable();
    if (estimate)
      out["compensator"]["delay_estimate"] = {
          {"delay_s", estimate->delay_s}, {"delay_steps", estimate->delay_steps}, {"steps_exact", estimate->steps_exact}, {"rule", estimate->rule}};
  }
  std::string text;
  if (compensated)
    text += fmt::format("compensator {}: {} = {:.4g} ms{}\n", cname,
                        compensator.kind() == compensation::CompensatorKind::kCustom ? "custom C(z), delay not used" : "delay",
                        1e3 * compensator.options().DelayS(), estimate ? " (estimated from the actuator)" : "");
  stability::LoopMarginOptions options;
  options.compute_parametric = request.parametric;
  options.damping_ratio = request.damping_ratio;
  if (loop.is_mdof()) {
    const auto s = stability::ComputeMdofLoop(loop, continuous, cname, options);
    out["stable"] = s.stable;
    out["specimen_scale_margin"] = s.specimen_scale.limited ? nlohmann::json(s.specimen_scale.scale) : nlohmann::json(nullptr);
    out["specimen_scale_crossing_frequency_hz"] = Number(s.specimen_scale.crossing_frequency_hz);
    out["specimen_scale_searched_to"] = options.mdof_scale_max;
    out["specimen_scale_method"] = s.specimen_scale.method;
    out["delay_margin_s"] = s.delay.stable ? Number(s.delay.delay_margin_s) : nlohmann::json(nullptr);
    out["delay_margin_frequency_hz"] = Number(s.delay.frequency_hz);
    out["phase_margin_deg"] = Number(s.delay.phase_margin_deg);
    if (s.parametric) out["vertex_bound"] = VertexJson(*s.parametric);
    if (s.robust_scale && s.robust_delay)
      out["robust_parametric"] = {{"specimen_scale_margin", RobustParametricToJson(*s.robust_scale)},
                                  {"delay_margin_s", RobustParametricToJson(*s.robust_delay)}};
    out["solve_time_s"] = s.solve_time_s;
    text += s.FullReport();
    if (!s.specimen_scale.limited)
      text += fmt::format("  (no scale up to {:g} destabilises: specimen_scale_margin is null in the JSON)\n", options.mdof_scale_max);
  } else {
    options.natural_frequencies_hz = request.fn_hz;
    uncertainty::Weight weight = stability::MakeLoopWeight(request.weight, loop);
    out["curves"] = nlohmann::json::array();
    for (auto term : request.terms) {
      const auto c = stability::ComputeLoopMarginCurve(loop, term, weight, continuous, cname, options);
      nlohmann::json curve = {{"term", model::to_string(term)}, {"weight", c.weight},   {"weight_covers_box", c.weight_covers_box},
                              {"weight_coverage", c.weight_coverage}, {"compensator", c.compensator},
                              {"delay_s", c.delay_s},           {"solve_time_s", c.solve_time_s}};
      curve["points"] = nlohmann::json::array();
      for (const auto& p : c.points) {
        nlohmann::json q = {{"fn_hz", p.fn_hz}, {"nominal", ScaleMarginJson(p.nominal)}};
        if (p.robust)
          q["robust"] = {{"ratio", p.robust->ratio}, {"weight", p.robust->weight}, {"critical_frequency_hz", Number(p.robust->critical_frequency_hz)}};
        q["parametric"] = p.parametric ? VertexJson(*p.parametric) : nlohmann::json(nullptr);
        q["robust_parametric"] = p.robust_parametric ? RobustParametricToJson(*p.robust_parametric) : nlohmann::json(nullptr);
        curve["points"].push_back(q);
      }
      out["curves"].push_back(curve);
      text += c.FullReport();
    }
    text += "vertex_bound: the smallest margin over the corners of the uncertainty box, an upper bound of the margin over the box (not certified)\n";
  }
  if (!request.json.empty()) WriteJson(request.json, out);
  if (request.json != "-") std::cout << text;
}

}  // namespace rths::cli
