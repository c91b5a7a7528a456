#include "identification/diagnosis.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>

#include "identification/least_squares_detail.hpp"
#include "identification/residual_analysis.hpp"

namespace rths::identification {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Num(double v, const char* format = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

// The servo of Eq. (1) ZOH-discretised at fs, fixed-size for the time-domain fits.
struct FastServo {
  Eigen::Matrix4d phi;
  Eigen::Vector4d gamma;
  double c = 0.0;
};

FastServo Discretise(double a3, double a2, double a1, double a0, double fs) {
  // States z_k = x_k / w0^k of the canonical form (x_k the k-th derivative), w0 = a0^(1/4), so
  // that every entry is of order w0 and the exponential is well conditioned.
  const double w0 = std::pow(a0, 0.25);
  Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
  const double t = 1.0 / fs;
  m(0, 1) = m(1, 2) = m(2, 3) = w0 * t;
  m(3, 0) = -a0 / (w0 * w0 * w0) * t;
  m(3, 1) = -a1 / (w0 * w0) * t;
  m(3, 2) = -a2 / w0 * t;
  m(3, 3) = -a3 * t;
  m(3, 4) = w0 * t;  // input scaled by w0^4 / w0^3; the output gain a0 / w0^4 = 1 takes the rest
  const Eigen::MatrixXd e = Eigen::MatrixXd(m).exp();
  FastServo s;
  s.phi = e.topLeftCorner(4, 4);
  s.gamma = e.topRightCorner(4, 1);
  s.c = a0 / (w0 * w0 * w0 * w0);
  return s;
}

// The record's timing (out[k] before command[k] acts), then the play operator of total width w.
void SimulateBacklash(const FastServo& s, double width, const std::vector<double>& u, std::size_t n,
                      std::vector<double>& out) {
  out.resize(n);
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  double play = 0.0;
  const double half = 0.5 * width;
  for (std::size_t k = 0; k < n; ++k) {
    const double y = s.c * x(0);
    if (width > 0.0) {
      play = std::min(std::max(play, y - half), y + half);
      out[k] = play;
    } else {
      out[k] = y;
    }
    x = s.phi * x + s.gamma * u[k];
  }
}

// 1 + 2 sum_{k=1..lags} |rho_k| of a residual: how many samples one independent sample is worth.
double CorrelationInflation(const std::vector<double>& e, int lags) {
  double mean = 0.0;
  for (double v : e) mean += v;
  mean /= e.size();
  double r0 = 0.0;
  for (double v : e) r0 += (v - mean) * (v - mean);
  if (!(r0 > 0.0)) return 1.0;
  double sum = 0.0;
  for (int k = 1; k <= lags; ++k) {
    double r = 0.0;
    for (std::size_t t = k; t < e.size(); ++t) r += (e[t] - mean) * (e[t - k] - mean);
    sum += std::abs(r / r0);
  }
  return 1.0 + 2.0 * sum;
}

// What the four-pole residual looks like (for the evidence text).
std::string Signature(const FitBand& band, const ModelFit& plain) {
  const FrfResiduals r = ComputeFrfResiduals(band, plain);
  // Weighted least-squares slope of the phase residual against frequency, and the largest |dB|.
  double sw = 0, sf = 0, sp = 0, sff = 0, sfp = 0, sdb = 0;
  std::size_t peak = 0;
  for (std::size_t i = 0; i < r.frequency_hz.size(); ++i) {
    const double w = 1.0 / (band.relative_std_error[i] * band.relative_std_error[i]);
    sw += w;
    sf += w * r.frequency_hz[i];
    sp += w * r.phase_deg[i];
    sff += w * r.frequency_hz[i] * r.frequency_hz[i];
    sfp += w * r.frequency_hz[i] * r.phase_deg[i];
    sdb += w * r.magnitude_db[i];
    if (std::abs(r.magnitude_db[i]) > std::abs(r.magnitude_db[peak])) peak = i;
  }
  const double slope = (sw * sfp - sf * sp) / (sw * sff - sf * sf);
  return "four-pole residual: weighted RMS " + Num(r.rms_db) + " dB / " + Num(r.rms_deg) +
         " deg, phase trend " + Num(slope) + " deg/Hz, mean magnitude " + Num(sdb / sw) + " dB, largest " +
         Num(r.magnitude_db[peak]) + " dB at " + Num(r.frequency_hz[peak]) + " Hz";
}

// Inverse of the standard normal upper tail by bisection on erfc (monotone, 200 halvings).
double NormalUpperQuantile(double p) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

void DiagnosisOptions::Validate() const {
  if (!(false_alarm > 0.0 && false_alarm < 0.5))
    throw std::invalid_argument("DiagnosisOptions::false_alarm = " + Num(false_alarm) + " must be in (0, 0.5)");
  if (backlash_samples < 1024)
    throw std::invalid_argument("DiagnosisOptions::backlash_samples = " + std::to_string(backlash_samples) +
                                " must be >= 1024");
  if (transient_samples < 0 || transient_samples >= backlash_samples / 2)
    throw std::invalid_argument("DiagnosisOptions::transient_samples = " + std::to_string(transient_samples) +
                                " must be in [0, backlash_samples / 2)");
  if (correlation_lags < 1)
    throw std::invalid_argument("DiagnosisOptions::correlation_lags must be >= 1");
  if (time_max_iterations < 1)
    throw std::invalid_argument("DiagnosisOptions::time_max_iterations must be >= 1");
}

double ChiSquareQuantile(int dof, double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("ChiSquareQuantile: alpha must be in (0, 1)");
  if (dof == 1) {
    const double z = NormalUpperQuantile(alpha / 2.0);
    return z * z;
  }
  if (dof == 2) return -2.0 * std::log(alpha);
  throw std::invalid_argument("ChiSquareQuantile: degrees of freedom " + std::to_string(dof) + " must be 1 or 2");
}

Diagnosis Diagnose(const FitBand& band, const ModelFit& plain, const MeasuredData& data,
                   const FrequencyFitOptions& fit_options, const DiagnosisOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  Diagnosis out;
  out.servo = plain.servo;
  out.coefficient_std = plain.coefficient_std;
  const double kappa = band.bin_correlation_factor;

  // Linear candidates in the frequency domain.
  double best_scale = plain.scale;
  for (auto kind : {model::EffectKind::kTransportDelay, model::EffectKind::kExtraLag, model::EffectKind::kResonance,
                    model::EffectKind::kGainError}) {
    const ModelFit fit = FitAugmented(band, plain, kind, fit_options);
    CandidateResult c;
    c.kind = kind;
    c.domain = "frequency";
    c.effect = fit.effect;
    c.effect_std = fit.effect_std;
    c.servo = fit.servo;
    c.coefficient_std = fit.coefficient_std;
    c.physical = fit.status != FitStatus::kNotPhysical;
    c.chi_square = fit.chi_square;
    c.statistic = (plain.chi_square - fit.chi_square) / (kappa * fit.scale);
    c.threshold = ChiSquareQuantile(static_cast<int>(model::EffectParameterNames(kind).size()), options.false_alarm);
    c.significant = c.physical && c.statistic > c.threshold;
    c.note = fit.message;
    if (c.significant) best_scale = std::min(best_scale, fit.scale);
    out.candidates.push_back(c);
  }
  for (auto& c : out.candidates)
    if (c.significant) c.cost = c.chi_square / (kappa * best_scale) + c.threshold;

  int best_linear_index = -1;
  for (std::size_t i = 0; i < out.candidates.size(); ++i)
    if (out.candidates[i].significant &&
        (best_linear_index < 0 || out.candidates[i].cost < out.candidates[best_linear_index].cost))
      best_linear_index = static_cast<int>(i);
  const CandidateResult* best_linear = best_linear_index >= 0 ? &out.candidates[best_linear_index] : nullptr;

  // Backlash in the time domain.
  int chosen_index = best_linear_index;
  std::string backlash_evidence;
  if (options.include_backlash) {
    constexpr std::size_t kProfileSamples = 16384;  // stretch of the width profile and of the linear comparison
    constexpr int kProfileIterations = 8;           // LM iterations per profile point
    std::size_t n = std::min<std::size_t>(data.size(), static_cast<std::size_t>(options.backlash_samples));
    const std::size_t from = std::min<std::size_t>(options.transient_samples, n / 2);
    const double fs = data.sample_rate_hz;
    const double w = 2.0 * kPi * band.max_hz;
    double u_rms = 0.0;
    for (std::size_t k = 0; k < n; ++k) u_rms += data.command[k] * data.command[k];
    u_rms = std::sqrt(u_rms / n);
    if (!(u_rms > 0.0)) u_rms = 1.0;
    std::vector<double> sim;
    auto residual = [&](const Eigen::VectorXd& t) {
      const FastServo s = Discretise(std::exp(t(0)) * w, std::exp(t(1)) * w * w, std::exp(t(2)) * w * w * w,
                                     std::exp(t(3)) * w * w * w * w, fs);
      const double width = t.size() > 4 ? std::abs(t(4)) * u_rms : 0.0;
      SimulateBacklash(s, width, data.command, n, sim);
      Eigen::VectorXd r(n - from);
      for (std::size_t k = from; k < n; ++k) r(k - from) = data.measured[k] - sim[k];
      return r;
    };
    Eigen::VectorXd t0(4);
    t0 << std::log(plain.servo.a3() / w), std::log(plain.servo.a2() / (w * w)),
        std::log(plain.servo.a1() / (w * w * w)), std::log(plain.servo.a0() / (w * w * w * w));
    const detail::LmResult null_fit = detail::LevenbergMarquardt(residual, t0, options.time_max_iterations, 1e-10);
    // The servo compensates a wrong width, so the SSE in the width alone has false minima: profile
    // it instead, refitting the servo on a shorter stretch for each width on a grid.
    const std::size_t n_full = n;
    n = std::min(n_full, std::max(kProfileSamples, 4 * from));
    Eigen::VectorXd t1(5);
    double best_sse = std::numeric_limits<double>::infinity();
    Eigen::VectorXd servo_theta = null_fit.theta;
    for (double s : {0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.27, 0.35, 0.45, 0.6}) {
      const auto profile = [&](const Eigen::VectorXd& t4) {
        Eigen::VectorXd t(5);
        t.head(4) = t4;
        t(4) = s;
        return residual(t);
      };
      const detail::LmResult r = detail::LevenbergMarquardt(profile, servo_theta, kProfileIterations, 1e-8);
      if (r.chi2 < best_sse) {
        best_sse = r.chi2;
        t1.head(4) = r.theta;
        t1(4) = s;
        servo_theta = r.theta;  // continuation: the next width starts from the best servo so far
      }
    }
    n = n_full;
    const detail::LmResult bl = detail::LevenbergMarquardt(residual, t1, options.time_max_iterations, 1e-10);
    // Reference: the backlash-free four-pole model refitted on the same stretch.
    double reference = null_fit.chi2;
    std::string reference_name = "four-pole model refitted in the time domain";
    const Eigen::VectorXd rb = residual(bl.theta);
    // Against the best linear candidate: both refitted in the time domain (the servo part; the
    // effect held at its frequency-domain value) on the profile stretch, so that neither wins by
    // the difference between frequency- and time-domain weighting alone.
    bool beats_linear = true;
    std::string linear_text;
    if (best_linear != nullptr) {
      const std::size_t m = std::min(n, std::max(kProfileSamples, 4 * from));
      const std::vector<double> u(data.command.begin(), data.command.begin() + m);
      const model::ActuatorEffect effect = best_linear->effect;
      const auto linear_residual = [&](const Eigen::VectorXd& t) {
        Eigen::VectorXd r(m - from);
        try {
          const model::ServoModel servo(std::exp(t(0)) * w, std::exp(t(1)) * w * w, std::exp(t(2)) * w * w * w,
                                        std::exp(t(3)) * w * w * w * w);
          const auto ys = SimulateRecord(servo, {effect}, u, fs);
          for (std::size_t k = from; k < m; ++k) r(k - from) = data.measured[k] - ys[k];
        } catch (const std::invalid_argument&) {
          r.setConstant(std::numeric_limits<double>::infinity());
        }
        return r;
      };
      Eigen::VectorXd tl(4);
      tl << std::log(best_linear->servo.a3() / w), std::log(best_linear->servo.a2() / (w * w)),
          std::log(best_linear->servo.a1() / (w * w * w)), std::log(best_linear->servo.a0() / (w * w * w * w));
      const detail::LmResult lin = detail::LevenbergMarquardt(linear_residual, tl, kProfileIterations, 1e-8);
      const std::size_t n_keep = n;
      n = m;
      const double bl_short = residual(bl.theta).squaredNorm();
      n = n_keep;
      const double inflation_short = CorrelationInflation(std::vector<double>(rb.data(), rb.data() + (m - from)),
                                                          options.correlation_lags);
      const double lr = lin.chi2 > bl_short ? (m - from) / inflation_short * std::log(lin.chi2 / bl_short) : 0.0;
      beats_linear = lr > ChiSquareQuantile(1, options.false_alarm);
      linear_text = "; against " + effect.ToString() + " (both refitted on " + std::to_string(m - from) +
                    " samples): likelihood ratio " + Num(lr);
    }
    const double inflation = CorrelationInflation(std::vector<double>(rb.data(), rb.data() + rb.size()),
                                                  options.correlation_lags);
    const double n_eff = (n - from) / inflation;
    CandidateResult c;
    c.kind = model::EffectKind::kBacklash;
    c.domain = "time";
    c.time_sse = bl.chi2;
    const double width = std::abs(bl.theta(4)) * u_rms;
    c.physical = true;
    c.effect = model::ActuatorEffect::Make(model::EffectKind::kBacklash, {{"width", width}});
    try {
      c.servo = model::ServoModel(std::exp(bl.theta(0)) * w, std::exp(bl.theta(1)) * w * w,
                                  std::exp(bl.theta(2)) * w * w * w, std::exp(bl.theta(3)) * w * w * w * w,
                                  "time-domain fit");
    } catch (const std::invalid_argument&) {
      c.physical = false;
    }
    const double s2 = bl.chi2 / std::max<double>(1.0, (n - from) - 5.0);
    const Eigen::MatrixXd cov =
        bl.jtj.ldlt().solve(Eigen::MatrixXd::Identity(5, 5)) * (s2 * inflation);
    c.effect_std["width"] = std::sqrt(std::max(0.0, cov(4, 4))) * u_rms;
    if (c.physical)
      for (int k = 0; k < 4; ++k) c.coefficient_std[k] = c.servo.coefficients()[k] * std::sqrt(std::max(0.0, cov(k, k)));
    c.statistic = reference > bl.chi2 ? n_eff * std::log(reference / bl.chi2) : 0.0;
    c.threshold = ChiSquareQuantile(1, options.false_alarm);
    c.significant = c.physical && width > 0.0 && c.statistic > c.threshold && beats_linear;
    c.note = "time-domain fit of " + std::to_string(n - from) + " samples: SSE " + Num(bl.chi2) + " against " +
             Num(reference) + " (" + reference_name + "), N_eff = " + Num(n_eff) + linear_text;
    backlash_evidence = "backlash: time-domain likelihood ratio N_eff ln(SSE_ref/SSE) = " + Num(c.statistic) +
                        " (threshold " + Num(c.threshold) + ", N_eff = " + Num(n_eff) + " of " +
                        std::to_string(n - from) + " samples; reference " + reference_name + ")" + linear_text;
    out.candidates.push_back(c);
    if (out.candidates.back().significant) chosen_index = static_cast<int>(out.candidates.size()) - 1;
  }
  const CandidateResult* chosen = chosen_index >= 0 ? &out.candidates[chosen_index] : nullptr;

  const std::string signature = Signature(band, plain);
  const std::string scale_text = "kappa = " + Num(kappa) + ", false alarm " + Num(options.false_alarm);
  if (chosen == nullptr) {
    const CandidateResult* largest = nullptr;
    for (const auto& c : out.candidates)
      if (largest == nullptr || c.statistic / c.threshold > largest->statistic / largest->threshold) largest = &c;
    out.evidence = "none: no candidate is significant; largest statistic " +
                   (largest ? model::to_string(largest->kind) + " " + Num(largest->statistic) + " against threshold " +
                                  Num(largest->threshold)
                            : std::string("-")) +
                   " (" + scale_text + "); " + signature;
  } else {
    out.effect = chosen->effect;
    out.effect_std = chosen->effect_std;
    out.servo = chosen->servo;
    out.coefficient_std = chosen->coefficient_std;
    std::string others;
    for (const auto& c : out.candidates)
      if (&c != chosen)
        others += (others.empty() ? "" : ", ") + model::to_string(c.kind) + " " + Num(c.statistic) +
                  (c.significant ? "*" : "");
    if (chosen->kind == model::EffectKind::kBacklash) {
      out.evidence = backlash_evidence + "; " + signature + "; other statistics (* significant): " + others;
    } else {
      out.evidence = model::to_string(chosen->kind) + ": frequency-domain likelihood ratio " + Num(chosen->statistic) +
                     " > " + Num(chosen->threshold) + " (chi^2_" +
                     std::to_string(model::EffectParameterNames(chosen->kind).size()) + ", " + scale_text +
                     "), lowest penalised cost among significant candidates; " + signature +
                     "; other statistics (* significant): " + others;
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace rths::identification
