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
          {"certified", stability::IsCertified(r)},
          {"status", stability::to_string(r.status)},
          {"message", r.message},
          {"boxes", r.boxes},
          {"plants_evaluated", r.plants_evaluated}};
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
