#include "stability/tracking_margins.hpp"

#include <cmath>

#include <fmt/format.h>

#include "stability/delayed_zero_order_hold.hpp"
#include "stability/margin_analysis.hpp"

namespace rths::stability {

namespace {

std::string Describe(const char* name, const AllMargins& m) {
  std::string out = fmt::format("  {:<10} {}: gain margin {}{}, delay margin {}{}\n", name, m.stable ? "stable" : "UNSTABLE",
                                std::isfinite(m.gain_margin) ? fmt::format("{:.4g}", m.gain_margin) : "inf",
                                std::isfinite(m.gm_frequency_hz) ? fmt::format(" at {:.3f} Hz", m.gm_frequency_hz) : "",
                                std::isfinite(m.delay_margin_s) ? fmt::format("{:.4g} ms", 1e3 * m.delay_margin_s) : "inf",
                                std::isfinite(m.dm_frequency_hz) ? fmt::format(" at {:.3f} Hz", m.dm_frequency_hz) : "");
  for (const auto& c : m.crossovers)
    out += fmt::format("    gain crossover  {:>9.3f} Hz  phase margin {:>8.2f} deg  delay margin {:.4g} ms\n", c.frequency_hz, c.phase_margin_deg,
                       1e3 * c.delay_margin_s);
  for (const auto& c : m.phase_crossovers)
    out += fmt::format("    phase crossover {:>9.3f} Hz  gain margin {:.4g}\n", c.frequency_hz, c.gain_margin);
  return out;
}

}  // namespace

std::string TrackingMargins::FullReport() const {
  std::string out = "tracking loop C_fb G (the feedback controller and the plant), as allmargin:\n";
  out += Describe("continuous", continuous);
  out += Describe("discrete", discrete);
  if (box.checked)
    out += fmt::format("  over the parameter box: {}\n", box.certified_stable ? "stable for every plant (certified)"
                                                                                : "NOT proven stable for every plant (" + box.bound.message + ")");
  else
    out += "  over the parameter box: - (nothing is uncertain)\n";
  return out;
}

std::optional<lti::TransferFunction> DiscreteTrackingLoop(const model::LoopDescription& loop) {
  const model::ControllerDescription& c = loop.controller;
  if (!c.feedback) return std::nullopt;
  const lti::TransferFunction gz = DelayedZeroOrderHold(loop.PlantAt(), loop.DelayAt(), 1.0 / c.sample_rate_hz).Discretize();
  return c.Discrete(c.feedback) * gz;
}

std::optional<TrackingMargins> ComputeTrackingMargins(const model::LoopDescription& loop, const RobustBoundOptions& options) {
  const model::ControllerDescription& c = loop.controller;
  if (!c.feedback) return std::nullopt;
  TrackingMargins out;
  const lti::TransferFunction g = loop.PlantAt();
  const double delay_s = loop.DelayAt();  // 0: model::LoopDescription::Validate refuses feedback around a delay
  out.continuous = ComputeAllMargins(c.Continuous(c.feedback) * g, delay_s);
  out.discrete = ComputeAllMargins(*DiscreteTrackingLoop(loop));
  const model::UncertaintyBox box = loop.Box();
  if (box.size() == 0) return out;
  out.box.checked = true;
  const lti::TransferFunction fb = c.Continuous(c.feedback);
  const ParametricLoopFamily family = LoopBoxFamily(loop, [&loop, fb](const model::ParameterValues& v) {
    const lti::TransferFunction p = loop.PlantPolynomialsAt(v);
    DelayedAffineLoop l;
    l.a = fb.den() * p.den() + fb.num() * p.num();
    l.b_free = lti::Polynomial{0.0};
    l.b_delayed = lti::Polynomial{0.0};
    return l;
  });
  ScaleMarginOptions scale;
  scale.scale_max = 1.0;
  out.box.bound = ComputeRobustScaleBound(family, scale, options);
  out.box.certified_stable = IsCertified(out.box.bound) && out.box.bound.lower_bound >= scale.scale_max;
  return out;
}

}  // namespace rths::stability
