#include "cli/loop_margin.hpp"

#include <chrono>
#include <cmath>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "cli/margin_json.hpp"
#include "compensation/loop_compensator.hpp"
#include "stability/loop_analysis.hpp"
#include "stability/loop_sampled_data.hpp"
#include "stability/sampled_data_margin.hpp"
#include "uncertainty/weight_spec.hpp"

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

nlohmann::json ConventionsJson(const model::LoopDescription& loop, const stability::SampledDataMargin& m) {
  return {{"status", stability::to_string(m.status)},
          {"scheme", m.scheme},
          {"sample_rate_hz", m.sample_rate_hz},
          {"computation_delay_steps", loop.sampled_data.computation_delay_steps},
          {"specimen_force", loop.sampled_data.specimen_force},
          {"conventions", stability::DescribeConventions(loop.sampled_data)}};
}

}  // namespace

void RunLoopMargin(const model::LoopDescription& loop, const LoopMarginRequest& request) {
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const std::optional<compensation::DelayEstimate>& estimate = built.choice.estimate;
  const bool compensated = built.compensated();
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
    out["compensator"]["delay_source"] = compensation::to_string(built.choice.source);
  }
  std::string text;
  if (compensator.kind() == compensation::CompensatorKind::kCustom)
    text += fmt::format("compensator custom: C(z) of the loop file, Tustin equivalent agrees within 1 dB / 5 deg below {:.1f} Hz\n",
                        compensator.agreement_limit_hz());
  else if (compensated)
    text += fmt::format("compensator {}\n", built.choice.Describe());
  stability::LoopSampledDataOptions sampled;
  sampled.sample_rate_hz = loop.compensator.sample_rate_hz;
  sampled.scheme = loop.is_mdof() ? model::IntegrationScheme::kCentralDifference : request.scheme;
  sampled.conventions = loop.sampled_data;
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  const std::string sampled_header =
      request.sampled_data ? fmt::format("sampled-data margin (z-domain at {:g} Hz, exact ZOH of the actuator with its delay, exact C(z), {} "
                                         "substructure): {}\n",
                                         sampled.sample_rate_hz, model::to_string(sampled.scheme), stability::DescribeConventions(loop.sampled_data))
                           : std::string();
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
    if (request.sampled_data) {
      stability::SampledDataScaleOptions so;
      so.scale_max = options.mdof_scale_max;
      const auto m = stability::NamingTheLoopFile(loop, [&] {
        return stability::ComputeSampledDataScaleMargin(
            stability::BuildMdofSampledDataLoop(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), discrete, sampled), so);
      });
      const bool stable = m.status != stability::MarginStatus::kUnstableAtZero && !(m.limited && m.ratio <= 1.0);
      nlohmann::json j = ConventionsJson(loop, m);
      j["specimen_scale_margin"] = m.limited ? nlohmann::json(m.ratio) : nlohmann::json(nullptr);
      j["stable"] = stable;
      j["crossing_frequency_hz"] = Number(m.crossing_frequency_hz);
      j["specimen_scale_searched_to"] = options.mdof_scale_max;
      out["sampled_data"] = j;
      text += sampled_header;
      text += fmt::format("  stable at lambda = 1: {}; specimen_scale_margin {}{}\n", stable ? "yes" : "NO",
                          m.status == stability::MarginStatus::kUnstableAtZero ? "0 (unstable without the specimen)"
                          : m.limited                                          ? fmt::format("{:.4f}", m.ratio)
                                                                               : fmt::format("> {:g} (null in the JSON)", options.mdof_scale_max),
                          m.limited ? fmt::format("  (roots cross the unit circle at {:.3f} Hz)", m.crossing_frequency_hz) : "");
    }
  } else {
    options.natural_frequencies_hz = request.fn_hz;
    const auto fit_start = std::chrono::steady_clock::now();
    uncertainty::Weight weight = stability::MakeLoopWeight(request.weight, loop);
    const std::optional<int> fitted_order = uncertainty::FittedWeightOrder(request.weight);
    if (fitted_order && weight.rational())
      out["weight_fit"] = {{"order", *fitted_order},
                           {"num", weight.rational()->num().Descending()},
                           {"den", weight.rational()->den().Descending()},
                           {"certified", weight.covers_box()},
                           {"status", weight.coverage()},
                           {"fit_time_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - fit_start).count()}};
    out["curves"] = nlohmann::json::array();
    const lti::TransferFunction actuator = loop.ActuatorAt();
    for (auto term : request.terms) {
      const auto c = stability::ComputeLoopMarginCurve(loop, term, weight, continuous, cname, options);
      std::string sampled_text;
      if (request.sampled_data) {
        sampled_text = sampled_header;
        sampled_text += fmt::format("{:>9}  {:>10}  {:>12}  {:>10}  {:>14}\n", "fn [Hz]", "continuous", "sampled_data", "diff [%]", "crossing [Hz]");
      }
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
        if (request.sampled_data) {
          const model::Structure structure{p.fn_hz, request.damping_ratio};
          const auto m = stability::NamingTheLoopFile(loop, [&] {
            return stability::ComputeSampledDataScaleMargin(
                stability::BuildSdofSampledDataLoop(actuator, loop.actuator.delay_s, structure, term, discrete, sampled));
          });
          const double diff = stability::RelativeDisagreement(m.ratio, p.nominal.scale);
          nlohmann::json j = ConventionsJson(loop, m);
          j["ratio"] = m.ratio;
          j["crossing_frequency_hz"] = Number(m.crossing_frequency_hz);
          j["limited"] = m.limited;
          j["relative_difference_from_continuous"] = diff;
          q["sampled_data"] = j;
          sampled_text += fmt::format("{:>9.3f}  {:>10.4f}  {:>12.4f}  {:>10.2f}  {:>14}\n", p.fn_hz, p.nominal.scale, m.ratio, 100.0 * diff,
                                      std::isfinite(m.crossing_frequency_hz) ? fmt::format("{:.3f}", m.crossing_frequency_hz) : "-");
        }
        curve["points"].push_back(q);
      }
      out["curves"].push_back(curve);
      text += c.FullReport();
      text += sampled_text;
    }
    text += "vertex_bound: the smallest margin over the corners of the uncertainty box, an upper bound of the margin over the box (not certified)\n";
  }
  if (!request.json.empty()) WriteJson(request.json, out);
  if (request.json != "-") std::cout << text;
}

}  // namespace rths::cli
