#include "identification/identify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "model/rths_loop.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::identification {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Upper end of the band where the Pade approximant must follow the delay's phase [Hz].
constexpr double kPadeBandHz = 50.0;

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

ModelErrors ErrorsOf(const FrfResiduals& frf, const TimeResiduals& time) {
  return {frf.rms_db, frf.rms_deg, time.nrmse};
}

}  // namespace

void LoopScenario::Validate() const {
  model::Structure{fn_hz, damping_ratio}.Validate();
  if (!(box_half_width >= 0.0 && box_half_width < 1.0))
    throw std::invalid_argument("LoopScenario::box_half_width = " + Num(box_half_width) + " must be in [0, 1)");
  if (pade_order < 0 || pade_order > 12)
    throw std::invalid_argument("LoopScenario::pade_order = " + std::to_string(pade_order) +
                                " must be 0 (automatic) or 1..12");
}

void IdentifyOptions::Validate() const {
  welch.Validate();
  fit.Validate();
  diagnosis.Validate();
  loop.Validate();
  if (correlation_lags < 1)
    throw std::invalid_argument("IdentifyOptions::correlation_lags = " + std::to_string(correlation_lags) +
                                " must be >= 1");
}

int AutomaticPadeOrder(double delay_s) {
  const int n = static_cast<int>(std::ceil(2.0 * kPi * kPadeBandHz * delay_s)) + 3;
  return std::clamp(n, 3, 10);
}

lti::TransferFunction PadeDelay(double tau, int n) {
  if (!(tau >= 0.0) || n < 1) throw std::invalid_argument("PadeDelay: need delay >= 0 and order >= 1");
  Eigen::VectorXd num(n + 1), den(n + 1);
  // c_k = (2n - k)! n! / ((2n)! k! (n - k)!), by the recursion c_{k+1} = c_k (n - k) / ((2n - k)(k + 1)).
  double c = 1.0;
  for (int k = 0; k <= n; ++k) {
    num(k) = c * std::pow(-tau, k);
    den(k) = c * std::pow(tau, k);
    c *= static_cast<double>(n - k) / ((2.0 * n - k) * (k + 1.0));
  }
  return lti::TransferFunction(lti::Polynomial(num), lti::Polynomial(den));
}

lti::TransferFunction EffectTransferFunction(const model::ActuatorEffect& e, int pade_order) {
  switch (e.kind) {
    case model::EffectKind::kTransportDelay: {
      const double tau = e.Param("delay_s");
      if (tau == 0.0) return lti::TransferFunction();
      return PadeDelay(tau, pade_order > 0 ? pade_order : AutomaticPadeOrder(tau));
    }
    case model::EffectKind::kExtraLag: {
      const double wp = 2.0 * kPi * e.Param("pole_hz");
      return lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0, 1.0 / wp});
    }
    case model::EffectKind::kResonance: {
      const double wr = 2.0 * kPi * e.Param("freq_hz");
      const double z = e.Param("damping_ratio");
      return lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0, 2.0 * z / wr, 1.0 / (wr * wr)});
    }
    case model::EffectKind::kGainError:
      return lti::TransferFunction(lti::Polynomial{e.Param("gain")}, lti::Polynomial{1.0});
    default: return lti::TransferFunction();
  }
}

LoopMargins ComputeLoopMargins(const model::ServoModel& servo, const std::vector<model::ActuatorEffect>& effects,
                               const LoopScenario& scenario) {
  scenario.Validate();
  LoopMargins out;
  std::optional<lti::TransferFunction> factor;
  for (const auto& e : effects) {
    if (!e.IsLinear() || e.kind == model::EffectKind::kNone || e.kind == model::EffectKind::kNoise) continue;
    const lti::TransferFunction tf = EffectTransferFunction(e, scenario.pade_order);
    if (e.kind == model::EffectKind::kTransportDelay && e.Param("delay_s") > 0.0)
      out.pade_order = scenario.pade_order > 0 ? scenario.pade_order : AutomaticPadeOrder(e.Param("delay_s"));
    factor = factor ? *factor * tf : tf;
  }
  const model::RthsLoop loop(model::Structure{scenario.fn_hz, scenario.damping_ratio}, scenario.term, servo, factor);
  out.nominal = stability::ComputeNominalMargin(loop.Affine());
  const model::ParameterBox box(servo, scenario.box_half_width);
  out.robust = stability::ComputeRobustMargin(loop, uncertainty::MakeWeight(scenario.weight, box));
  return out;
}

IdentificationSummary Identify(const MeasuredData& data, const IdentifyOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  IdentificationSummary s;
  s.estimate = EstimateFrequencyResponse(data.command, data.measured, data.sample_rate_hz, options.welch);
  s.band = SelectFitBand(s.estimate, options.fit);
  s.plain = FitFourPole(s.band, options.fit);
  if (s.plain.status == FitStatus::kNotPhysical)
    throw std::invalid_argument(data.source + ": the four-pole fit to " + std::to_string(s.band.size()) +
                                " bins in [" + Num(s.band.min_hz) + ", " + Num(s.band.max_hz) +
                                "] Hz is not a stable model with positive coefficients (" + s.plain.message +
                                "); the record is too short or too noisy to identify it");
  s.diagnosis = Diagnose(s.band, s.plain, data, options.fit, options.diagnosis);

  s.frf_before = ComputeFrfResiduals(s.band, s.plain);
  const auto sim_before = SimulateRecord(s.plain.servo, {}, data.command, data.sample_rate_hz);
  s.time_before = ComputeTimeResiduals(data.measured, sim_before, data.command, options.correlation_lags);

  std::vector<model::ActuatorEffect> effects;
  if (s.diagnosis.effect.kind != model::EffectKind::kNone) effects.push_back(s.diagnosis.effect);
  const auto sim_after = SimulateRecord(s.diagnosis.servo, effects, data.command, data.sample_rate_hz);
  s.time_after = ComputeTimeResiduals(data.measured, sim_after, data.command, options.correlation_lags);
  if (s.diagnosis.effect.IsLinear()) {
    ModelFit after;
    after.servo = s.diagnosis.servo;
    after.effect = s.diagnosis.effect;
    s.frf_after = ComputeFrfResiduals(s.band, after);
  } else {
    // A nonlinear model has no transfer function: its "frequency response" is the H1 estimate of
    // its own simulated output with the same Welch settings, compared bin by bin.
    WelchOptions same = options.welch;
    same.fft_length = s.estimate.fft_length;
    const auto model_estimate = EstimateFrequencyResponse(data.command, sim_after, data.sample_rate_hz, same);
    std::vector<std::complex<double>> model;
    for (double w : s.band.omega_rad_s) {
      const auto bin = static_cast<std::size_t>(std::lround(w / (2.0 * kPi) * s.estimate.fft_length /
                                                            data.sample_rate_hz));
      model.push_back(model_estimate.response[bin - 1]);
    }
    s.frf_after = ComputeFrfResiduals(s.band, model);
  }
  s.before = ErrorsOf(s.frf_before, s.time_before);
  s.after = ErrorsOf(s.frf_after, s.time_after);
  s.margins_before = ComputeLoopMargins(s.plain.servo, {}, options.loop);
  s.margins_after = ComputeLoopMargins(s.diagnosis.servo, effects, options.loop);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string IdentificationSummary::BriefReport() const {
  return "effect " + diagnosis.effect.ToString() + "; error " + Num(before.frf_rms_db) + " dB / " +
         Num(before.frf_rms_deg) + " deg / NRMSE " + Num(before.time_nrmse) + " -> " + Num(after.frf_rms_db) +
         " dB / " + Num(after.frf_rms_deg) + " deg / NRMSE " + Num(after.time_nrmse) + "; nominal margin " +
         Num(margins_before.nominal.ratio) + " -> " + Num(margins_after.nominal.ratio) + ", robust margin " +
         Num(margins_before.robust.ratio) + " -> " + Num(margins_after.robust.ratio) + " (" + Num(seconds) + " s)";
}

}  // namespace rths::identification
