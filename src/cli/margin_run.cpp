#include "cli/margin_run.hpp"

#include <cmath>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/command_common.hpp"
#include "report/result_json.hpp"
#include "compensation/loop_compensator.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "stability/sampled_data_margin.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_curve.hpp"
#include "stability/tracking_margins.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::cli {

namespace {

nlohmann::json ConventionsJson(const model::LoopDescription& loop, const stability::SampledDataMargin& m) {
  return {{"status", stability::to_string(m.status)},
          {"scheme", m.scheme},
          {"sample_rate_hz", m.sample_rate_hz},
          {"computation_delay_steps", loop.sampled_data.computation_delay_steps},
          {"specimen_force", loop.sampled_data.specimen_force},
          {"conventions", stability::DescribeConventions(loop.sampled_data)}};
}

}  // namespace

void RunMargin(const model::LoopDescription& loop, const MarginRequest& request) {
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const bool compensated = built.compensated();
  const std::optional<lti::TransferFunction> continuous =
      compensated ? std::optional<lti::TransferFunction>(compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(compensator.kind());
  const stability::EngineChoice engine = stability::ChooseEngine(loop);
  nlohmann::json out = {{"command", "margin"},
                        {"loop", report::LoopJson(loop)},
                        {"engine", report::EngineJson(engine)}};
  nlohmann::json terms = nlohmann::json::array();
  for (auto t : request.terms) terms.push_back(model::to_string(t));
  out["request"] = {{"terms", loop.is_mdof() ? nlohmann::json(nullptr) : terms},
                    {"fn_hz", loop.is_mdof() ? nlohmann::json(nullptr) : nlohmann::json(request.fn_hz)},
                    {"weight", request.weight},
                    {"weight_pole_rule", uncertainty::to_string(request.paper.pole_rule)},
                    {"parametric", request.parametric},
                    {"sampled_data", request.sampled_data}};
  out["compensator"] = report::LoopCompensatorJson(built);
  std::string text;
  if (compensator.kind() == compensation::CompensatorKind::kCustom)
    text += fmt::format("compensator custom: C(z) of the loop file, Tustin equivalent agrees within 1 dB / 5 deg below {:.1f} Hz\n",
                        compensator.agreement_limit_hz());
  else if (compensated)
    text += fmt::format("compensator {}\ncompensator {}: Tustin equivalent agrees with C(z) within 1 dB / 5 deg below {:.1f} Hz\n",
                        built.choice.Describe(), cname, compensator.agreement_limit_hz());
  if (compensated && !compensator.is_stable())
    text += fmt::format("compensator {} is UNSTABLE (--allow-unstable): the open loop has an unstable pole, so the loop is unstable at every "
                        "ratio\n", cname);
  const stability::LoopSampledDataOptions sampled =
      stability::SampledDataOptionsOf(loop, loop.is_mdof() ? model::IntegrationScheme::kCentralDifference : request.scheme);
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  const std::string sampled_header =
      request.sampled_data ? fmt::format("sampled-data margin (z-domain at {:g} Hz, exact ZOH of the actuator with its delay, exact C(z){}, {} "
                                         "substructure): {}\n",
                                         sampled.sample_rate_hz, loop.controller.present() ? ", the discrete tracking controller around the actuator" : "",
                                         model::to_string(sampled.scheme), stability::DescribeConventions(loop.sampled_data))
                           : std::string();
  stability::MarginOptions options;
  options.compute_parametric = request.parametric;
  options.compute_robust_parametric = request.parametric;
  options.damping_ratio = request.damping_ratio;
  options.progress = request.progress;
  if (loop.is_mdof()) {
    const auto s = stability::ComputeMdofLoop(loop, continuous, cname, options);
    out.update(report::MdofLoopJson(s, options.mdof_scale_max));
    text += s.FullReport();
    if (!s.specimen_scale.limited)
      text += fmt::format("  (no scale up to {:g} destabilises: specimen_scale_margin is null in the JSON)\n", options.mdof_scale_max);
    if (request.sampled_data) {
      stability::SampledDataScaleOptions so;
      so.scale_max = options.mdof_scale_max;
      const auto m = stability::NamingTheLoopFile(loop, [&] {
        return stability::ComputeSampledDataScaleMargin(
            stability::BuildMdofSampledDataLoop(loop.PlantAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), discrete, sampled), so);
      });
      const bool stable = m.status != stability::MarginStatus::kUnstableAtZero && !(m.limited && m.ratio <= 1.0);
      nlohmann::json j = ConventionsJson(loop, m);
      j["specimen_scale_margin"] = m.limited ? nlohmann::json(m.ratio) : nlohmann::json(nullptr);
      j["stable"] = stable;
      j["crossing_frequency_hz"] = report::JsonNumber(m.crossing_frequency_hz);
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
    const uncertainty::WeightChoice chosen = [&] {
      try {
        return stability::ChooseLoopWeight(request.weight, loop, request.paper);
      } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("--weight: ") + e.what());
      }
    }();
    const uncertainty::Weight& weight = chosen.weight;
    if (chosen.fit) {
      out["weight_fit"] = report::WeightFitJson(chosen);
      text += "weight " + chosen.fit->BriefReport() + "\n";
    }
    out["curves"] = nlohmann::json::array();
    const lti::TransferFunction plant = loop.PlantAt();  // the sampled-data loop closes a [controller] around it in z
    for (auto term : request.terms) {
      const auto c = stability::ComputeMarginCurve(loop, term, weight, continuous, cname, options);
      std::string sampled_text;
      if (request.sampled_data) {
        sampled_text = sampled_header;
        sampled_text += fmt::format("{:>9}  {:>10}  {:>12}  {:>10}  {:>14}\n", "fn [Hz]", "continuous", "sampled_data", "diff [%]", "crossing [Hz]");
      }
      nlohmann::json curve = report::MarginCurveJson(c, request.damping_ratio);
      for (std::size_t i = 0; i < c.points.size(); ++i) {
        const auto& p = c.points[i];
        nlohmann::json& q = curve["points"][i];
        if (request.sampled_data) {
          const model::Structure structure{p.fn_hz, request.damping_ratio};
          const auto m = stability::NamingTheLoopFile(loop, [&] {
            return stability::ComputeSampledDataScaleMargin(
                stability::BuildSdofSampledDataLoop(plant, loop.actuator.delay_s, structure, term, discrete, sampled));
          });
          const double diff = stability::RelativeDisagreement(m.ratio, p.nominal.scale);
          nlohmann::json j = ConventionsJson(loop, m);
          j["ratio"] = m.ratio;
          j["crossing_frequency_hz"] = report::JsonNumber(m.crossing_frequency_hz);
          j["limited"] = m.limited;
          j["relative_difference_from_continuous"] = diff;
          j["disagrees_over_5_percent"] = !(diff <= 0.05);
          q["sampled_data"] = j;
          sampled_text += fmt::format("{:>9.3f}  {:>10.4f}  {:>12.4f}  {:>10.2f}  {:>14}\n", p.fn_hz, p.nominal.scale, m.ratio, 100.0 * diff,
                                      std::isfinite(m.crossing_frequency_hz) ? fmt::format("{:.3f}", m.crossing_frequency_hz) : "-");
        }
      }
      out["curves"].push_back(curve);
      text += c.FullReport();
      text += sampled_text;
    }
    text += "vertex_bound: the smallest margin over the corners of the uncertainty box, an upper bound of the margin over the box (not certified)\n";
    text += engine.exact_box_margin() ? "parametric_exact: the exact margin over the Eq. 13 box (Edge Theorem)\n"
                                      : "parametric_exact: - (exact only for the Eq. 1 family over its Eq. 13 box; this loop has " + engine.why_not_eq1 +
                                            "; certified_lo is the proven bound)\n";
  }
  if (loop.controller.feedback) {
    stability::RobustBoundOptions tracking_options;
    const auto tracking = stability::ComputeTrackingMargins(loop, tracking_options);
    out["tracking_margins"] = report::TrackingMarginsJson(tracking);
    text += tracking->FullReport();
  } else {
    out["tracking_margins"] = nullptr;
  }
  if (!request.json.empty()) WriteJson(request.json, out);
  if (request.json != "-") std::cout << text;
}

}  // namespace rths::cli
