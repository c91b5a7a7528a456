#include "identification/identify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "identification/loop_file_writer.hpp"
#include "identification/time_domain_detail.hpp"
#include "model/loop_file.hpp"
#include "model/rths_loop.hpp"
#include "lti/constants.hpp"
#include "stability/margin_analysis.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::identification {
namespace {

using lti::kPi;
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
  if (model == "loop") {
    if (grey_box_loop_file.empty()) throw std::invalid_argument("--model loop needs --loop FILE.toml (the loop file whose parameters are fitted)");
    if (fit_parameters.empty()) throw std::invalid_argument("--model loop needs --fit NAME,... (the loop file's parameters to fit)");
  } else if (model != "four-pole" && model != "auto") {
    ParseModelStructure(model);
  }
  if (model != "loop" && (!grey_box_loop_file.empty() || !fit_parameters.empty()))
    throw std::invalid_argument("--loop and --fit are for --model loop (the grey box)");
  if (domain != "auto" && domain != "frequency" && domain != "time")
    throw std::invalid_argument("--domain = '" + domain + "': accepted: auto, frequency, time");
  if (domain == "time" && model == "four-pole")
    throw std::invalid_argument("the time-domain fit is for the structures and the grey box (--model auto, lag-delay, tf:NP,NZ, loop): "
                                "four-pole is fitted in the frequency domain");
  welch.Validate();
  fit.Validate();
  diagnosis.Validate();
  loop.Validate();
  if (correlation_lags < 1)
    throw std::invalid_argument("IdentifyOptions::correlation_lags = " + std::to_string(correlation_lags) +
                                " must be >= 1");
}

std::vector<double> SimulateLinearModel(const ModelFit& model, const FitBand& band, const std::vector<double>& command,
                                        double fs) {
  return detail::FilterByResponse(
      command, command.size(), [&](double om) { return model.Response(om) * band.Hold(om); }, fs);
}

std::vector<double> SimulateStructure(const StructureFit& fit, const FitBand& band, const std::vector<double>& command,
                                      double fs) {
  return SimulateStructureTime(fit, band, command, fs);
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

lti::TransferFunction EffectTransferFunction(const IdentifiedEffect& e, int pade_order) {
  if (e.kind == Candidate::kResonance && e.params.count("zero_freq_hz")) {
    const double wr = 2.0 * kPi * e.Param("freq_hz"), z = e.Param("damping_ratio");
    const double wz = 2.0 * kPi * e.Param("zero_freq_hz"), zz = e.Param("zero_damping_ratio");
    return lti::TransferFunction(lti::Polynomial{1.0, 2.0 * zz / wz, 1.0 / (wz * wz)},
                                 lti::Polynomial{1.0, 2.0 * z / wr, 1.0 / (wr * wr)});
  }
  const auto m = e.ModelEffect();
  return m ? EffectTransferFunction(*m, pade_order) : lti::TransferFunction();
}

LoopMargins ComputeLoopMargins(const model::ServoModel& servo, const std::vector<IdentifiedEffect>& effects,
                               const LoopScenario& scenario) {
  scenario.Validate();
  LoopMargins out;
  std::optional<lti::TransferFunction> factor;
  for (const auto& e : effects) {
    if (!IsLinear(e.kind)) continue;
    const lti::TransferFunction tf = EffectTransferFunction(e, scenario.pade_order);
    if (e.kind == Candidate::kTransportDelay && e.Param("delay_s") > 0.0)
      out.pade_order = scenario.pade_order > 0 ? scenario.pade_order : AutomaticPadeOrder(e.Param("delay_s"));
    factor = factor ? *factor * tf : tf;
  }
  const model::RthsLoop loop(model::Structure{scenario.fn_hz, scenario.damping_ratio}, scenario.term, servo, factor);
  out.nominal = stability::ComputeNominalMargin(loop.Affine());
  // The weight as every command chooses it for this servo's loop.
  const uncertainty::Weight weight = stability::ChooseLoopWeight(scenario.weight, model::LoopDescription::FromServo(servo, scenario.box_half_width)).weight;
  out.robust = stability::ComputeRobustMargin(loop, weight);
  return out;
}

LoopMargins ComputeLoopMargins(const model::ServoModel& servo, const std::vector<model::ActuatorEffect>& effects,
                               const LoopScenario& scenario) {
  std::vector<IdentifiedEffect> linear;
  for (const auto& e : effects) {
    IdentifiedEffect i;
    switch (e.kind) {
      case model::EffectKind::kTransportDelay: i.kind = Candidate::kTransportDelay; break;
      case model::EffectKind::kExtraLag: i.kind = Candidate::kExtraLag; break;
      case model::EffectKind::kResonance: i.kind = Candidate::kResonance; break;
      case model::EffectKind::kGainError: i.kind = Candidate::kGainError; break;
      default: continue;  // none, noise and backlash have no transfer function
    }
    i.params = e.params;
    linear.push_back(i);
  }
  return ComputeLoopMargins(servo, linear, scenario);
}

namespace {

// The margins of the loop file `text` (the model identified; `what` names it) in the scenario, by
// the loop engine, with the crossings outside the identified band flagged.
StructureMargins MarginsOfLoopText(std::string text, const std::string& what, const IdentifyOptions& options,
                                   double band_min_hz, double band_max_hz) {
  StructureMargins out;
  out.weight = options.loop.weight;
  out.loop_text = std::move(text);
  try {
    const model::LoopDescription loop = model::ParseLoopText(out.loop_text, what);
    const uncertainty::WeightChoice weight = stability::ChooseLoopWeight(options.loop.weight, loop);
    stability::MarginOptions lo;
    lo.natural_frequencies_hz = {options.loop.fn_hz};
    lo.damping_ratio = options.loop.damping_ratio;
    const stability::MarginCurve curve =
        stability::ComputeMarginCurve(loop, options.loop.term, weight.weight, std::nullopt, "none", lo);
    out.point = curve.points.front();
    out.weight_covers_box = curve.weight_covers_box;
    out.computed = true;
  } catch (const std::invalid_argument& e) {
    out.note = "the margins of " + what + " are not computed: " + e.what();
    return out;
  }
  const auto outside = [&](double f) { return std::isfinite(f) && (f < band_min_hz || f > band_max_hz); };
  out.nominal_extrapolated = outside(out.point.nominal.crossing_frequency_hz);
  out.robust_extrapolated = out.point.robust && outside(out.point.robust->critical_frequency_hz);
  out.note = "margins of " + what + " by the loop engine (exact delay)";
  if (out.nominal_extrapolated || out.robust_extrapolated)
    out.note += "; the crossing lies outside the identified band " + Num(band_min_hz) + "-" + Num(band_max_hz) +
                " Hz: the margin rests on the model's extrapolation";
  return out;
}

// The margins "after" of a model other than the diagnosed four-pole one (`model` its name).
LoopMargins AsLoopMargins(const StructureMargins& m, const std::string& model) {
  LoopMargins out;
  out.computed = m.computed;
  out.model = model;
  out.note = m.note;
  out.nominal.ratio = out.robust.ratio = std::numeric_limits<double>::quiet_NaN();
  if (!m.computed) return out;
  out.nominal.ratio = m.point.nominal.scale;
  out.nominal.crossing_frequency_hz = m.point.nominal.crossing_frequency_hz;
  out.nominal.limited = m.point.nominal.limited;
  out.nominal.status = m.point.nominal.status;
  if (m.point.robust) out.robust = *m.point.robust;
  return out;
}

}  // namespace

StructureMargins ComputeStructureMargins(const StructureFit& fit, const IdentifyOptions& options, double band_min_hz,
                                         double band_max_hz, const std::string& source) {
  if (!fit.fitted || !fit.stable) {
    StructureMargins out;
    out.weight = options.loop.weight;
    out.note = "the structure " + fit.structure.Name() + " has no stable fit (" + fit.message + ")";
    return out;
  }
  return MarginsOfLoopText(FormatStructureLoopFile(fit, options, source, band_min_hz, band_max_hz),
                           "the identified " + fit.structure.Name(), options, band_min_hz, band_max_hz);
}

namespace {

std::string ModelName(const std::vector<IdentifiedEffect>& effects) {
  std::string name = "four-pole";
  for (const auto& e : effects) name += "+" + to_string(e.kind);
  return name;
}

// Each half of the record with its own estimate, selected over the whole band's edges, given to
// `refit(half_band, h)`; false (out.message saying why) when a half cannot be estimated or fitted.
template <class Refit>
bool RefitHalves(const MeasuredData& data, const FitBand& band, const IdentifyOptions& options, StationarityCheck& out,
                 const Refit& refit) {
  const std::size_t half = data.size() / 2;
  try {
    for (int h = 0; h < 2; ++h) {
      const std::vector<double> u(data.command.begin() + h * half, data.command.begin() + (h + 1) * half);
      const std::vector<double> y(data.measured.begin() + h * half, data.measured.begin() + (h + 1) * half);
      WelchOptions welch = options.welch;
      if (welch.fft_length > 0) welch.fft_length = std::min<int>(welch.fft_length, static_cast<int>(half / 2));
      const auto est = EstimateFrequencyResponse(u, y, data.sample_rate_hz, welch);
      FrequencyFitOptions fo = options.fit;
      fo.band_min_hz = band.min_hz;
      fo.band_max_hz = band.max_hz;
      refit(SelectFitBand(est, fo), h, fo);
    }
  } catch (const std::invalid_argument& e) {
    out.message = std::string("halves not compared: ") + e.what();
    return false;
  }
  return true;
}

// The verdict on the compared parameters: Bonferroni over the m parameters, two-sided at 1e-3.
void Conclude(StationarityCheck& out, std::vector<StationarityCheck::Difference> d) {
  out.checked = true;
  const double z = NormalUpperQuantile(0.5e-3 / d.size());
  std::string worst;
  for (const auto& x : d)
    if (!(x.z <= z)) {
      out.stationary = false;
      worst += (worst.empty() ? "" : ", ") + x.parameter + " " + Num(x.first) + " then " + Num(x.second) + " (" +
               Num(x.z) + " std apart)";
    }
  out.differences = std::move(d);
  out.message = out.stationary ? "the two halves agree within " + Num(z) + " standard deviations"
                               : "non-stationary record: the two halves differ beyond their uncertainty (> " + Num(z) +
                                     " std): " + worst;
}

// The halves of the record, each with its own estimate, the chosen linear model refitted.
StationarityCheck CheckStationarity(const MeasuredData& data, const FitBand& band, const ModelFit& model,
                                    const IdentifyOptions& options) {
  StationarityCheck out;
  std::vector<ModelFit> fits;
  if (!RefitHalves(data, band, options, out, [&](const FitBand& half, int, const FrequencyFitOptions& fo) {
        fits.push_back(RefitModel(half, model, fo));
      }))
    return out;
  std::vector<StationarityCheck::Difference> d;
  static const char* names[] = {"a3", "a2", "a1", "a0"};
  for (int k = 0; k < 4; ++k) {
    const double s = std::hypot(fits[0].coefficient_std[k], fits[1].coefficient_std[k]);
    d.push_back({names[k], fits[0].servo.coefficients()[k], fits[1].servo.coefficients()[k],
                 std::abs(fits[0].servo.coefficients()[k] - fits[1].servo.coefficients()[k]) / s});
  }
  for (std::size_t i = 0; i < model.effects.size() && i < fits[0].effects.size() && i < fits[1].effects.size(); ++i)
    for (const auto& [name, value] : fits[0].effects[i].params) {
      if (!fits[1].effects[i].params.count(name)) continue;
      const double b = fits[1].effects[i].params.at(name);
      const double s = std::hypot(fits[0].effects[i].std.at(name), fits[1].effects[i].std.at(name));
      d.push_back({to_string(model.effects[i].kind) + "." + name, value, b, std::abs(value - b) / s});
    }
  Conclude(out, std::move(d));
  return out;
}

// The same for an identified structure: its identified parameters compared. Halves that excite
// different bands (a sweep's) are not compared: their parameters would differ by the model's error
// between the bands, not by a change of the rig.
StationarityCheck CheckStructureStationarity(const MeasuredData& data, const FitBand& band, const StructureFit& model,
                                             const IdentifyOptions& options) {
  StationarityCheck out;
  std::vector<StructureFit> fits;
  if (!RefitHalves(data, band, options, out, [&](const FitBand& half, int h, const FrequencyFitOptions& fo) {
        const double lo = half.omega_rad_s.front() / (2.0 * kPi), hi = half.omega_rad_s.back() / (2.0 * kPi);
        if (hi - lo < 0.5 * (band.max_hz - band.min_hz))
          throw std::invalid_argument("half " + std::to_string(h + 1) + " excites only " + Num(lo) + "-" + Num(hi) +
                                      " Hz of the band (a sweep?)");
        fits.push_back(RefitStructure(half, model, fo));
        if (!fits.back().fitted) throw std::invalid_argument("half " + std::to_string(h + 1) + ": " + fits.back().message);
      }))
    return out;
  std::vector<StationarityCheck::Difference> d;
  for (const auto& p : model.parameters) {
    if (!p.identified) continue;  // a pole the data cannot place moves between halves freely
    const auto& a = fits[0].Parameter(p.name);
    const auto& b = fits[1].Parameter(p.name);
    d.push_back({p.name, a.value, b.value, std::abs(a.value - b.value) / std::hypot(a.std, b.std)});
  }
  if (d.empty()) {
    out.message = "halves not compared: no identified parameter";
    return out;
  }
  Conclude(out, std::move(d));
  return out;
}

// A time-domain model's prediction with the measurement's offset and drift fitted to it (after the
// transient), as the fits fit them; the preprocessing note says their values.
std::vector<double> WithFittedLine(const MeasuredData& data, std::vector<double> prediction, std::size_t from,
                                   IdentificationSummary& s) {
  const std::vector<double> line = detail::LineOfDifference(data.measured, prediction, from);
  for (std::size_t k = 0; k < prediction.size() && k < line.size(); ++k) prediction[k] += line[k];
  if (line.size() >= 2)
    s.preprocessing += " (offset " + Num(line[0]) + ", drift " + Num((line[1] - line[0]) * data.sample_rate_hz) + " /s)";
  return prediction;
}

// The diagnosis on a chosen structure (DiagnoseStructure): with a nonlinear effect found, the
// structure as refitted with it replaces the chosen one, with its margins.
void RunStructureDiagnosis(const MeasuredData& data, const FitBand& band, const IdentifyOptions& options,
                           const std::string& source, IdentificationSummary& s) {
  StructureFit refitted;
  const Diagnosis d = DiagnoseStructure(data, band, s.structure->model, options.diagnosis, &refitted,
                                        &s.structure_diagnosis_simulation);
  s.structure_diagnosis_run = true;
  s.diagnosis.effects = d.effects;
  s.diagnosis.candidates = d.candidates;
  s.diagnosis.explained = d.explained;
  s.diagnosis.unexplained_by = d.unexplained_by;
  s.diagnosis.unexplained_statistic = d.unexplained_statistic;
  s.diagnosis.unexplained_threshold = d.unexplained_threshold;
  s.diagnosis.chi_square_z = d.chi_square_z;
  s.diagnosis.nonlinearity_statistic = d.nonlinearity_statistic;
  s.diagnosis.nonlinearity_threshold = d.nonlinearity_threshold;
  s.diagnosis.evidence = d.evidence;
  s.diagnosis.seconds = d.seconds;
  s.diagnosis_note = "on the chosen structure " + s.structure->model.structure.Name() + ": " + d.Name() +
                     (d.explained ? "" : " (not everything is explained: the " + d.unexplained_by + " test fails)");
  if (!d.effects.empty() && refitted.stable) {
    s.structure->model = refitted;
    s.structure_margins = ComputeStructureMargins(refitted, options, s.identified_band_min_hz, s.identified_band_max_hz, source);
  } else if (!d.effects.empty()) {
    s.diagnosis_note += "; the structure refitted with it is not stable: the model and its margins are the structure without it";
  }
}

}  // namespace

IdentificationSummary Identify(const MeasuredData& record, const IdentifyOptions& options, const IdentifyProgress& progress) {
  options.Validate();
  std::size_t stages = 0;
  auto stage_done = [&] {
    ++stages;
    if (progress) progress(stages, kIdentifyStages);
  };
  const auto start = std::chrono::steady_clock::now();
  IdentificationSummary s;
  DetrendedData detrended;
  if (options.remove_offset_and_drift) {
    detrended = RemoveOffsetAndDrift(record);
    s.preprocessing = detrended.message;
  } else {
    detrended.data = record;
    s.preprocessing = "none (offsets and drift kept)";
  }
  s.model_request = options.model;
  bool time_domain = options.domain == "time";
  if (!time_domain) {
    try {
      const MeasuredData& d = detrended.data;
      s.estimate = EstimateFrequencyResponse(d.command, d.measured, d.sample_rate_hz, options.welch);
      s.band = SelectFitBand(s.estimate, options.fit);
    } catch (const std::invalid_argument& e) {
      if (options.model == "four-pole" || options.domain == "frequency") throw;
      time_domain = true;
      s.domain_note = std::string("the frequency-domain fit is not possible (") + e.what() + "): fitted in the time domain";
    }
    // A band of a few bins rests the choice among structures (and a grey box's parameters) on
    // too few residuals: each of the interleaved estimation and validation halves holds about half
    // of them, and a transient or periodic record's few bins carry the window's leakage (the
    // estimate's error bars then understate its error, so a structure with more parameters absorbs
    // the bias and a grey box's parameters move to absorb it). Below kMinFrequencyDomainBins, two
    // per parameter of the largest structure of the ladder, the time-domain fit, which uses every
    // sample, is the better one.
    if (!time_domain && options.domain == "auto" && options.model != "four-pole" &&
        s.band.size() < kMinFrequencyDomainBins) {
      time_domain = true;
      s.domain_note = "the band holds " + std::to_string(s.band.size()) + " excited bins, fewer than " +
                      std::to_string(kMinFrequencyDomainBins) +
                      " (two per parameter of the largest structure of the ladder): fitted in the time domain";
    }
  } else {
    s.domain_note = "the time domain was asked for";
  }
  // The time-domain fits simulate the model from rest before the record (the command 0 before
  // it, as the frequency domain's zero padding assumes) and fit the measurement's offset and drift
  // with it: each signal detrended on its own line would not be the response of the detrended
  // command. The record is therefore used as read.
  MeasuredData timed;
  if (time_domain) {
    timed = record;
    s.preprocessing = "time domain: none before the fit; the measurement's offset and drift fitted with the model";
  }
  const MeasuredData& data = time_domain ? timed : detrended.data;
  if (time_domain) {
    s.domain = "time";
    stage_done();
    TimeStructureOptions to;
    to.intersample = options.fit.intersample;
    to.transient_samples = std::min(options.diagnosis.transient_samples, static_cast<int>(data.size() / 8));
    to.correlation_lags = options.correlation_lags;
    FitBand hold;
    hold.sample_time_s = 1.0 / data.sample_rate_hz;
    hold.intersample = options.fit.intersample;
    s.margins_before.computed = false;
    s.margins_before.model = "four-pole";
    s.margins_before.note = "no four-pole fit: the record was identified in the time domain";
    s.margins_before.nominal.ratio = s.margins_before.robust.ratio = std::numeric_limits<double>::quiet_NaN();
    s.before.frf_rms_db = s.before.frf_rms_deg = s.before.time_nrmse = std::numeric_limits<double>::quiet_NaN();
    s.after.frf_rms_db = s.after.frf_rms_deg = std::numeric_limits<double>::quiet_NaN();
    s.diagnosis_run = false;
    if (options.model == "loop") {
      // The grey box in the time domain: the loop file's named parameters by output error.
      const std::string text = model::ReadLoopFileText(options.grey_box_loop_file);
      s.grey_box = FitLoopParametersTime(data, model::ParseLoopText(text, options.grey_box_loop_file), options.fit_parameters,
                                         to, s.identified_band_min_hz, s.identified_band_max_hz);
      if (!s.grey_box->fitted)
        throw std::invalid_argument(s.domain_note + "; the grey box could not be fitted in the time domain: " + s.grey_box->message);
      stage_done();
      s.diagnosis_note = "not run: the grey box fits the loop file's own model";
      s.diagnosis.evidence = s.diagnosis_note;
      if (s.grey_box->stable) {
        s.structure_margins = MarginsOfLoopText(FormatGreyBoxLoopFile(text, *s.grey_box, record.source, options.grey_box_loop_file),
                                                options.grey_box_loop_file + " with the fitted parameters", options,
                                                s.identified_band_min_hz, s.identified_band_max_hz);
      } else {
        s.structure_margins.weight = options.loop.weight;
        s.structure_margins.note = "the fitted actuator is not stable";
      }
      const GreyBoxFit& g = *s.grey_box;
      const auto sim = WithFittedLine(data, SimulateGreyBox(g, hold, data.command, data.sample_rate_hz),
                                      static_cast<std::size_t>(to.transient_samples), s);
      s.time_after = ComputeTimeResiduals(data.measured, sim, data.command, options.correlation_lags);
      s.after.time_nrmse = s.time_after.nrmse;
      s.time_prediction = sim;
      s.margins_after = AsLoopMargins(s.structure_margins, "loop");
      s.stationarity.message = "halves not compared: the grey box is not refitted to the halves";
      while (stages < kIdentifyStages) stage_done();
      s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return s;
    }
    const std::vector<ModelStructure> ladder =
        options.model == "auto" ? AutoLadder() : std::vector<ModelStructure>{ParseModelStructure(options.model)};
    s.structure = SelectStructureTime(data, ladder, to, s.identified_band_min_hz, s.identified_band_max_hz);
    if (s.structure->chosen < 0)
      throw std::invalid_argument(s.domain_note + "; no structure could be fitted in the time domain: " + s.structure->message);
    stage_done();
    s.structure_margins = ComputeStructureMargins(s.structure->model, options, s.identified_band_min_hz,
                                                  s.identified_band_max_hz, record.source);
    // The nonlinear candidates on the chosen structure, as in the frequency domain; the test of
    // "explained" against the estimate's variance is not made (there are no bins), the
    // motion-dependence of the time residual is.
    hold.min_hz = s.identified_band_min_hz;
    hold.max_hz = s.identified_band_max_hz;
    RunStructureDiagnosis(data, hold, options, record.source, s);
    const StructureFit& m = s.structure->model;  // chosen >= 0: checked above; refitted with the effect when one was found
    const auto sim = WithFittedLine(data, s.diagnosis.effects.empty() ? SimulateStructure(m, hold, data.command, data.sample_rate_hz)
                                                                      : s.structure_diagnosis_simulation,
                                    static_cast<std::size_t>(to.transient_samples), s);
    s.time_after = ComputeTimeResiduals(data.measured, sim, data.command, options.correlation_lags);
    s.after.time_nrmse = s.time_after.nrmse;
    s.time_prediction = sim;
    s.margins_after = AsLoopMargins(s.structure_margins, m.structure.Name());
    s.stationarity.message = "halves not compared: the record was identified in the time domain";
    while (stages < kIdentifyStages) stage_done();
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s;
  }
  stage_done();
  s.identified_band_min_hz = s.band.min_hz;
  s.identified_band_max_hz = s.band.max_hz;
  s.plain = FitFourPole(s.band, options.fit);
  if (options.model == "loop") {
    const std::string text = model::ReadLoopFileText(options.grey_box_loop_file);
    s.grey_box = FitLoopParameters(s.band, model::ParseLoopText(text, options.grey_box_loop_file), options.fit_parameters,
                                   options.fit);
    if (s.grey_box->fitted && s.grey_box->stable) {
      s.structure_margins =
          MarginsOfLoopText(FormatGreyBoxLoopFile(text, *s.grey_box, record.source, options.grey_box_loop_file),
                            options.grey_box_loop_file + " with the fitted parameters", options, s.band.min_hz, s.band.max_hz);
    } else {
      s.structure_margins.weight = options.loop.weight;
      s.structure_margins.note = s.grey_box->fitted ? "the fitted actuator is not stable" : s.grey_box->message;
    }
  } else if (options.model != "four-pole") {
    StructureSelectionOptions so;
    so.welch = options.welch;
    so.fit = options.fit;
    if (options.model != "auto") so.ladder = {ParseModelStructure(options.model)};
    s.structure = SelectStructure(data, s.band, so);
    if (s.structure->chosen >= 0)
      s.structure_margins = ComputeStructureMargins(s.structure->model, options, s.band.min_hz, s.band.max_hz, record.source);
    else
      s.structure_margins.note = s.structure->message;
  }
  const bool four_pole_chosen =
      !s.grey_box && (!s.structure || (s.structure->chosen >= 0 && s.structure->model.structure.four_pole));
  stage_done();
  if (four_pole_chosen) {
    s.diagnosis = Diagnose(s.band, s.plain, data, options.fit, options.diagnosis);
  } else {
    s.diagnosis_run = false;
    s.diagnosis_note = s.grey_box                  ? "not run: the grey box fits the loop file's own model"
                       : s.structure->chosen >= 0 ? "not run: the diagnosis of missing effects augments the four-pole structure, and " +
                                                        s.structure->model.structure.Name() + " was chosen"
                                                  : "not run: no structure gave a stable fit";
    s.diagnosis.linear = s.plain;
    s.diagnosis.servo = s.plain.servo;
    s.diagnosis.coefficient_std = s.plain.coefficient_std;
    s.diagnosis.evidence = s.diagnosis_note;
    if (!s.grey_box && s.structure->chosen >= 0) RunStructureDiagnosis(data, s.band, options, record.source, s);
  }
  stage_done();
  const Diagnosis& d = s.diagnosis;

  s.frf_before = ComputeFrfResiduals(s.band, s.plain);
  const auto sim_before = SimulateLinearModel(s.plain, s.band, data.command, data.sample_rate_hz);
  s.time_before = ComputeTimeResiduals(data.measured, sim_before, data.command, options.correlation_lags);
  const bool nonlinear = std::any_of(d.effects.begin(), d.effects.end(),
                                     [](const DiagnosedEffect& e) { return !IsLinear(e.effect.kind); });
  const auto sim_after = nonlinear ? SimulateDiagnosis(d, s.band.intersample, data.command, data.sample_rate_hz)
                                   : SimulateLinearModel(d.linear, s.band, data.command, data.sample_rate_hz);
  s.time_after = ComputeTimeResiduals(data.measured, sim_after, data.command, options.correlation_lags);
  if (!nonlinear) {
    s.frf_after = ComputeFrfResiduals(s.band, d.linear);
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
  if (!s.diagnosis_run && (s.grey_box ? s.grey_box->fitted : s.structure->chosen >= 0)) {
    // The chosen structure (or the grey box) is the model "after": its residuals and its simulation.
    std::function<std::complex<double>(double)> response_of;
    if (s.grey_box) {
      const GreyBoxFit& g = *s.grey_box;
      response_of = [&](double om) { return GreyBoxSampledResponse(g, s.band, om); };
    } else {
      const StructureFit& m = s.structure->model;
      response_of = [&](double om) { return m.SampledResponse(s.band, om); };
    }
    std::vector<std::complex<double>> response;
    for (double w : s.band.omega_rad_s) response.push_back(response_of(w));
    s.frf_after = ComputeFrfResiduals(s.band, response);
    // The simulation with the response built once (not once per FFT bin, as response_of would).
    const auto sim = s.grey_box ? SimulateGreyBox(*s.grey_box, s.band, data.command, data.sample_rate_hz)
                                : SimulateStructure(s.structure->model, s.band, data.command, data.sample_rate_hz);
    s.time_after = ComputeTimeResiduals(data.measured, sim, data.command, options.correlation_lags);
  }
  if (s.structure_diagnosis_run && !s.diagnosis.effects.empty()) {
    // The structure with its nonlinear effect: its prediction, and as its "frequency response"
    // the H1 estimate of that prediction (as for the four-pole diagnosis's nonlinear model).
    s.time_after = ComputeTimeResiduals(data.measured, s.structure_diagnosis_simulation, data.command, options.correlation_lags);
    WelchOptions same = options.welch;
    same.fft_length = s.estimate.fft_length;
    const auto model_estimate =
        EstimateFrequencyResponse(data.command, s.structure_diagnosis_simulation, data.sample_rate_hz, same);
    std::vector<std::complex<double>> model;
    for (double w : s.band.omega_rad_s) {
      const auto bin = static_cast<std::size_t>(std::lround(w / (2.0 * kPi) * s.estimate.fft_length / data.sample_rate_hz));
      model.push_back(model_estimate.response[bin - 1]);
    }
    s.frf_after = ComputeFrfResiduals(s.band, model);
  }
  s.before = ErrorsOf(s.frf_before, s.time_before);
  s.after = ErrorsOf(s.frf_after, s.time_after);
  stage_done();
  if (s.plain.status == FitStatus::kNotPhysical) {
    s.margins_before.computed = false;
    s.margins_before.nominal.ratio = s.margins_before.robust.ratio = std::numeric_limits<double>::quiet_NaN();
    s.margins_before.note = "the four-pole fit is not a stable model with positive coefficients (" + s.plain.message + ")";
  } else {
    s.margins_before = ComputeLoopMargins(s.plain.servo, std::vector<IdentifiedEffect>{}, options.loop);
  }
  s.margins_before.model = "four-pole";
  const std::vector<IdentifiedEffect> effects = d.Effects();
  if (!s.diagnosis_run) {
    // The margins "after" are the chosen structure's or the grey box's (by the loop engine).
    s.margins_after = AsLoopMargins(s.structure_margins, s.grey_box                  ? "loop"
                                                         : s.structure->chosen >= 0 ? s.structure->model.structure.Name()
                                                                                    : "none");
    if (s.structure_diagnosis_run && !s.diagnosis.effects.empty()) {
      s.margins_after.model += "+" + to_string(s.diagnosis.effects.front().effect.kind);
      s.margins_after.note += std::string(s.margins_after.note.empty() ? "" : "; ") +
                              "the nonlinear effect has no transfer function: the margins are of the structure refitted with it";
    }
  } else if (d.linear.status == FitStatus::kNotPhysical && !nonlinear) {
    s.margins_after.computed = false;
    s.margins_after.nominal.ratio = s.margins_after.robust.ratio = std::numeric_limits<double>::quiet_NaN();
    s.margins_after.note = "the augmented model is not a stable model with positive coefficients";
    s.margins_after.model = ModelName(effects);
  } else {
    s.margins_after = ComputeLoopMargins(d.servo, effects, options.loop);
    s.margins_after.model = ModelName(effects);
  }
  s.after_model = d.linear;
  s.after_model.servo = d.servo;
  s.after_model.coefficient_std = d.coefficient_std;
  for (const auto& alt : s.diagnosis_run ? d.ambiguous_models : std::vector<ModelFit>{}) {
    if (alt.status == FitStatus::kNotPhysical) continue;
    LoopMargins m = ComputeLoopMargins(alt.servo, alt.effects, options.loop);
    if (!s.margins_after.computed || m.nominal.ratio < s.margins_after.nominal.ratio ||
        m.robust.ratio < s.margins_after.robust.ratio) {
      const std::string chosen = s.margins_after.model;
      m.model = ModelName(alt.effects);
      // Each margin from the more pessimistic of the two explanations.
      if (s.margins_after.computed) {
        if (s.margins_after.nominal.ratio < m.nominal.ratio) m.nominal = s.margins_after.nominal;
        if (s.margins_after.robust.ratio < m.robust.ratio) m.robust = s.margins_after.robust;
        m.pade_order = std::max(m.pade_order, s.margins_after.pade_order);
      }
      const std::string other = m.model;
      const bool alt_lower = !s.margins_after.computed || m.nominal.ratio < s.margins_after.nominal.ratio;
      if (alt_lower) s.after_model = alt;
      m.model = alt_lower ? other : chosen;  // the model of the nominal margin
      m.note = "the more pessimistic of the equally good explanations " + chosen + " and " + other;
      s.margins_after = m;
    }
  }
  stage_done();
  if (options.check_stationarity && !s.diagnosis_run && s.structure && s.structure->chosen >= 0) {
    s.stationarity = CheckStructureStationarity(data, s.band, s.structure->model, options);
    if (!s.stationarity.stationary) s.warnings.push_back(s.stationarity.message);
  } else if (options.check_stationarity && !s.diagnosis_run) {
    s.stationarity.message = "halves not compared: the grey box is not refitted to the halves";
  } else if (options.check_stationarity && d.linear.status != FitStatus::kNotPhysical) {
    s.stationarity = CheckStationarity(data, s.band, d.linear, options);
    if (!s.stationarity.stationary) s.warnings.push_back(s.stationarity.message);
  }
  stage_done();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string IdentificationSummary::BriefReport() const {
  std::string effects;
  for (const auto& e : diagnosis.effects) effects += (effects.empty() ? "" : " + ") + e.effect.ToString();
  std::string head;
  if (structure)
    head = "model " + (structure->chosen >= 0 ? structure->model.structure.Name() : std::string("none")) + " (" + domain + " domain); ";
  const std::string found = " (" + (effects.empty() ? std::string("no effect") : effects) + ")";
  head += diagnosis_run              ? "diagnosis " + diagnosis.Name() + found
          : structure_diagnosis_run ? "diagnosis on the structure " + diagnosis.Name() + found
                                    : std::string("diagnosis not run");
  return head + "; error " + Num(before.frf_rms_db) + " dB / " +
         Num(before.frf_rms_deg) + " deg / NRMSE " + Num(before.time_nrmse) + " -> " + Num(after.frf_rms_db) +
         " dB / " + Num(after.frf_rms_deg) + " deg / NRMSE " + Num(after.time_nrmse) + "; nominal margin " +
         Num(margins_before.nominal.ratio) + " -> " + Num(margins_after.nominal.ratio) + ", robust margin " +
         Num(margins_before.robust.ratio) + " -> " + Num(margins_after.robust.ratio) + " (" + Num(seconds) + " s)";
}

}  // namespace rths::identification
