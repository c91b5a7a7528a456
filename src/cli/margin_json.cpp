#include "cli/margin_json.hpp"

#include <cmath>

namespace rths::cli {

namespace {
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
}  // namespace

nlohmann::json RobustParametricToJson(const stability::RobustBoundSummary& r) {
  nlohmann::json worst = nlohmann::json::object();
  for (const auto& [k, x] : r.worst_parameters) worst[k] = x;
  return {{"lower_bound", r.lower_bound},
          {"upper_bound", Number(r.upper_bound)},
          {"gap", Number(r.gap)},
          {"relative_gap", Number(r.relative_gap)},
          {"limited", r.limited},
          {"worst_parameters", worst},
          {"crossing_frequency_hz", Number(r.crossing_frequency_hz)},
          {"method", r.method},
          {"certified", r.certified},
          {"status", stability::to_string(r.status)},
          {"message", r.message},
          {"boxes", r.boxes},
          {"plants_evaluated", r.plants_evaluated}};
}

nlohmann::json MarginCurveToJson(const stability::MarginCurveSummary& s) {
  nlohmann::json j = {{"term", model::to_string(s.term)},
                      {"weight", s.weight},
                      {"weight_covers_box", s.weight_covers_box},
                      {"weight_coverage", s.weight_coverage},
                      {"compensator", s.compensator},
                      {"uncertainty", s.relative_half_width},
                      {"damping_ratio", s.damping_ratio},
                      {"solve_time_s", s.solve_time_s}};
  j["points"] = nlohmann::json::array();
  for (const auto& p : s.points) {
    nlohmann::json q = {{"fn_hz", p.fn_hz},
                        {"nominal", p.nominal.ratio},
                        {"nominal_crossing_hz", Number(p.nominal.crossing_frequency_hz)},
                        {"nominal_status", stability::to_string(p.nominal.status)}};
    if (p.robust) {
      // A margin of 1 means nothing in [0, 1] fails: there is no critical frequency to report.
      const nlohmann::json critical =
          stability::NothingFails(p.robust->ratio) ? nlohmann::json(nullptr) : Number(p.robust->critical_frequency_hz);
      q["robust"] = {{"ratio", p.robust->ratio},
                     {"weight", p.robust->weight},
                     {"critical_frequency_hz", critical},
                     {"grid_points", p.robust->grid_points}};
      q["critical_frequency_hz"] = critical;
    }
    if (p.parametric) {
      const auto& a = p.parametric->destabilising;
      const bool none = stability::NothingFails(p.parametric->ratio);
      q["parametric_exact"] = {
          {"ratio", p.parametric->ratio},
          {"crossing_frequency_hz", none ? nlohmann::json(nullptr) : Number(p.parametric->crossing_frequency_hz)},
          {"destabilising", none ? nlohmann::json(nullptr) : nlohmann::json({{"a3", a[0]}, {"a2", a[1]}, {"a1", a[2]}, {"a0", a[3]}})},
          {"vertex", !none && p.parametric->vertex >= 0 ? nlohmann::json(p.parametric->vertex) : nlohmann::json(nullptr)},
          {"margins_evaluated", p.parametric->margins_evaluated},
          {"certified", p.parametric->certified},
          {"certificate", p.parametric->certificate}};
    }
    if (p.robust_parametric) q["robust_parametric"] = RobustParametricToJson(*p.robust_parametric);
    j["points"].push_back(q);
  }
  return j;
}

nlohmann::json SampledDataToJson(const stability::SampledDataComparisonRow& r) {
  return {{"ratio", r.sampled.ratio},
          {"crossing_frequency_hz", Number(r.sampled.crossing_frequency_hz)},
          {"status", stability::to_string(r.sampled.status)},
          {"scheme", r.sampled.scheme},
          {"sample_rate_hz", r.sampled.sample_rate_hz},
          {"relative_difference_from_tustin", r.relative_difference},
          {"disagrees_over_5_percent", r.disagrees}};
}

nlohmann::json CompensatorToJson(const compensation::Compensator& c) {
  const auto& o = c.options();
  return {{"kind", compensation::to_string(c.kind())},
          {"inputs",
           {{"sample_rate_hz", o.sample_rate_hz},
            {"delay_steps", o.DelaySteps()},
            {"delay_s", o.DelayS()},
            {"beta", o.beta},
            {"gamma", o.gamma},
            {"w1", o.w1},
            {"w2", o.w2},
            {"allow_unstable", o.allow_unstable}}},
          {"discrete", {{"num", c.discrete().num().Descending()}, {"den", c.discrete().den().Descending()}}},
          {"continuous_tustin", {{"num", c.continuous().num().Descending()}, {"den", c.continuous().den().Descending()}}},
          {"dc_gain", c.dc_gain()},
          {"agreement_limit_hz", c.agreement_limit_hz()},
          {"latex", c.latex()}};
}

}  // namespace rths::cli
