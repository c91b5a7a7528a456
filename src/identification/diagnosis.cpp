#include "identification/diagnosis.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

#include "identification/frequency_response_estimate.hpp"
#include "identification/least_squares_detail.hpp"
#include "identification/time_domain_detail.hpp"
#include "lti/check.hpp"
#include "lti/constants.hpp"

namespace rths::identification {
namespace {

using lti::kPi;
// Stretch of the backlash width profile [samples].
constexpr std::size_t kProfileSamples = 16384;
// LM iterations per profile point and of the joint friction refinement (at most
// DiagnosisOptions::time_max_iterations).
constexpr int kShortIterations = 8;
// Relative gain below which the time-domain LM stops: 1e-8 of the SSE moves the likelihood ratio
// N_eff ln(SSE_0 / SSE) by N_eff 1e-8, far below the thresholds (> 20).
constexpr double kTimeTolerance = 1e-8;
// Fewest samples in the time-domain cost (after the transient): many more than the six parameters
// of the friction fit, so that the fit is overdetermined and its residual says something.
constexpr std::size_t kMinTimeCostSamples = 128;
// A time-domain SSE below this fraction of the measurement's energy on the stretch is round-off (a
// residual of 1e-15 of the signal's RMS, a few units of a double's last place): the SSEs of the
// likelihood ratio are floored there, so that a noise-free record gives a large but finite
// statistic rather than ln(x / 0).
constexpr double kSseRoundOff = 1e-30;

std::string Num(double v, const char* format = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

// Upper tail Q(a, x) of the regularised incomplete gamma function (series / continued fraction).
double GammaUpperTail(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double log_prefactor = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1.0) {
    double sum = 1.0 / a, term = sum;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < 1e-16 * std::abs(sum)) break;
    }
    return 1.0 - sum * std::exp(log_prefactor);
  }
  // Lentz's continued fraction.
  double b = x + 1.0 - a, c = 1e300, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::abs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return std::exp(log_prefactor) * h;
}

// The servo of a theta[0..3] = ln(a_k / w^(4-k)); nullopt where it cannot be discretised.
std::optional<detail::FastServo> ServoOfTheta(const Eigen::VectorXd& t, double w, double fs) {
  return detail::Discretise(std::exp(t(0)) * w, std::exp(t(1)) * w * w, std::exp(t(2)) * w * w * w,
                            std::exp(t(3)) * w * w * w * w, fs);
}
Eigen::VectorXd ThetaOfServo(const model::ServoModel& s, double w) {
  Eigen::VectorXd t(4);
  t << std::log(s.a3() / w), std::log(s.a2() / (w * w)), std::log(s.a1() / (w * w * w)),
      std::log(s.a0() / (w * w * w * w));
  return t;
}
bool ServoOfTheta(const Eigen::VectorXd& t, double w, model::ServoModel& out) {
  try {
    out = model::ServoModel(std::exp(t(0)) * w, std::exp(t(1)) * w * w, std::exp(t(2)) * w * w * w,
                            std::exp(t(3)) * w * w * w * w, "time-domain fit");
    return out.IsStable();
  } catch (const std::invalid_argument&) {
    return false;
  }
}

enum class TimeKind { kLinear, kBacklash, kFriction };

// The time-domain data: the first n samples, the cost from `from` on, the command filtered by the
// linear effects held fixed and by the ratio of the record's intersample factor to the zero-order
// hold of the fast servo.
struct Stretch {
  const MeasuredData* data = nullptr;
  std::size_t from = 0, n = 0;
  double fs = 0.0, w = 0.0, u_rms = 1.0;
  std::vector<double> u;
};

Stretch MakeStretch(const MeasuredData& data, const FitBand& band, const std::vector<IdentifiedEffect>& effects,
                    const DiagnosisOptions& options, std::size_t n) {
  Stretch s;
  s.data = &data;
  s.n = std::min<std::size_t>(data.size(), n);
  s.from = std::min<std::size_t>(options.transient_samples, s.n / 2);
  s.fs = data.sample_rate_hz;
  s.w = 2.0 * kPi * band.max_hz;
  double u2 = 0.0;
  for (std::size_t k = 0; k < s.n; ++k) u2 += data.command[k] * data.command[k];
  s.u_rms = u2 > 0.0 ? std::sqrt(u2 / s.n) : 1.0;
  const double t = 1.0 / s.fs;
  const bool plain = effects.empty() && band.intersample == InterSample::kZeroOrderHold;
  if (plain) {
    s.u.assign(data.command.begin(), data.command.begin() + s.n);
  } else {
    s.u = detail::FilterByResponse(
        data.command, s.n,
        [&](double om) {
          if (om == 0.0) return CombinedFactor(effects, om);
          const std::complex<double> jwt(0.0, om * t);
          return CombinedFactor(effects, om) * band.Hold(om) / ((1.0 - std::exp(-jwt)) / jwt);
        },
        s.fs);
  }
  return s;
}

// Samples the time-domain cost needs: kMinTimeCostSamples, and 4 per correlation lag so that the
// N_eff estimate sees many more samples than lags.
std::size_t MinTimeCostSamples(const DiagnosisOptions& options) {
  return std::max<std::size_t>(kMinTimeCostSamples, 4 * static_cast<std::size_t>(options.correlation_lags));
}

// Why the stretch is too short for the time-domain fits, or empty.
std::string StretchTooShort(const Stretch& s, const DiagnosisOptions& options) {
  const std::size_t cost = s.n - s.from, need = MinTimeCostSamples(options);
  if (cost >= need) return "";
  return "the record's " + std::to_string(s.n) + " samples leave " + std::to_string(cost) + " after the " +
         std::to_string(s.from) + " transient samples, fewer than the " + std::to_string(need) +
         " the time-domain fits need";
}

// The measurement's energy on the cost of the stretch (the scale of the SSE floor).
double MeasuredEnergy(const Stretch& s) {
  double e = 0.0;
  for (std::size_t k = s.from; k < s.n; ++k) e += s.data->measured[k] * s.data->measured[k];
  return e;
}

// The model's output on the stretch for parameters t (servo theta, then width or the two
// friction amplitudes); x and v receive the servo's displacement and velocity.
void TimeModel(const Stretch& s, TimeKind kind, const Eigen::VectorXd& t, std::vector<double>& y,
               std::vector<double>* v_out = nullptr) {
  const auto servo = ServoOfTheta(t, s.w, s.fs);
  std::vector<double> v;
  detail::SimulateServo(servo, s.u, s.n, y, kind == TimeKind::kFriction || v_out ? &v : nullptr);
  if (kind == TimeKind::kBacklash) detail::ApplyBacklash(y, std::abs(t(4)) * s.u_rms);
  if (kind == TimeKind::kFriction) {
    const double c = t(4) * s.u_rms, d = t(5) / s.w, eps = detail::SignWidth(v);
    for (std::size_t k = 0; k < y.size(); ++k) y[k] -= c * std::tanh(v[k] / eps) + d * v[k];
  }
  if (v_out) *v_out = std::move(v);
}

Eigen::VectorXd TimeResidual(const Stretch& s, TimeKind kind, const Eigen::VectorXd& t) {
  std::vector<double> y;
  TimeModel(s, kind, t, y);
  Eigen::VectorXd r(s.n - s.from);
  for (std::size_t k = s.from; k < s.n; ++k) r(k - s.from) = s.data->measured[k] - y[k];
  return r;
}

// Friction with its two amplitudes solved linearly for each servo (variable projection): returns
// the residual and sets the amplitudes (scaled as in TimeModel).
Eigen::VectorXd FrictionProjected(const Stretch& s, const Eigen::VectorXd& t4, double& c_scaled, double& d_scaled) {
  std::vector<double> x, v;
  detail::SimulateServo(ServoOfTheta(t4, s.w, s.fs), s.u, s.n, x, &v);
  const double eps = detail::SignWidth(v);
  Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (std::size_t k = s.from; k < s.n; ++k) {
    const double g0 = -std::tanh(v[k] / eps) * s.u_rms, g1 = -v[k] / s.w;
    const double target = s.data->measured[k] - x[k];
    a(0, 0) += g0 * g0;
    a(0, 1) += g0 * g1;
    a(1, 1) += g1 * g1;
    b(0) += g0 * target;
    b(1) += g1 * target;
  }
  a(1, 0) = a(0, 1);
  const Eigen::Vector2d p = a.ldlt().solve(b);
  c_scaled = p(0);
  d_scaled = p(1);
  Eigen::VectorXd r(s.n - s.from);
  for (std::size_t k = s.from; k < s.n; ++k)
    r(k - s.from) = s.data->measured[k] - x[k] + p(0) * std::tanh(v[k] / eps) * s.u_rms + p(1) * v[k] / s.w;
  return r;
}

struct TimeFit {
  Eigen::VectorXd theta;
  double sse = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd jtj;
  double inflation = 1.0;
  std::string failure;  // why the fit cannot be used; empty when it can
  // The one test of whether the numbers above mean anything: a finite SSE, a finite J^T J of the
  // parameters' size and a finite N_eff.
  bool IsUsable() const { return failure.empty(); }
};

TimeFit FitTime(const Stretch& s, TimeKind kind, const Eigen::VectorXd& servo_start, const DiagnosisOptions& options) {
  TimeFit out;
  out.theta = servo_start;
  out.failure = StretchTooShort(s, options);
  if (!out.failure.empty()) return out;
  if (!servo_start.allFinite()) {
    out.failure = "the servo to start from has no finite log-coefficients";
    return out;
  }
  const int short_iterations = std::min(kShortIterations, options.time_max_iterations);
  detail::LmResult lm;
  if (kind == TimeKind::kLinear) {
    lm = detail::LevenbergMarquardt([&](const Eigen::VectorXd& t) { return TimeResidual(s, kind, t); }, servo_start,
                                    options.time_max_iterations, kTimeTolerance, true);
  } else if (kind == TimeKind::kBacklash) {
    // The servo compensates a wrong width, so the SSE in the width alone has false minima: profile
    // it instead, refitting the servo on a shorter stretch for each width on a grid.
    Stretch shorter = s;
    shorter.n = std::min(s.n, std::max(kProfileSamples, 4 * s.from));
    shorter.u.resize(shorter.n);
    Eigen::VectorXd t1(5);
    t1.head(4) = servo_start;
    t1(4) = 0.0;
    double best = std::numeric_limits<double>::infinity();
    Eigen::VectorXd servo_theta = servo_start;
    for (double width : {0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.27, 0.35, 0.45, 0.6}) {
      const auto profile = [&](const Eigen::VectorXd& t4) {
        Eigen::VectorXd t(5);
        t.head(4) = t4;
        t(4) = width;
        return TimeResidual(shorter, kind, t);
      };
      const detail::LmResult r = detail::LevenbergMarquardt(profile, servo_theta, short_iterations, 1e-8, true);
      if (r.chi2 < best) {
        best = r.chi2;
        t1.head(4) = r.theta;
        t1(4) = width;
        servo_theta = r.theta;  // continuation: the next width starts from the best servo so far
      }
    }
    lm = detail::LevenbergMarquardt([&](const Eigen::VectorXd& t) { return TimeResidual(s, kind, t); }, t1,
                                    options.time_max_iterations, kTimeTolerance, true);
  } else {
    double c = 0.0, d = 0.0;
    const detail::LmResult projected = detail::LevenbergMarquardt(
        [&](const Eigen::VectorXd& t4) { return FrictionProjected(s, t4, c, d); }, servo_start,
        options.time_max_iterations, kTimeTolerance, true);
    FrictionProjected(s, projected.theta, c, d);
    Eigen::VectorXd t(6);
    t.head(4) = projected.theta;
    t(4) = c;
    t(5) = d;
    lm = detail::LevenbergMarquardt([&](const Eigen::VectorXd& x) { return TimeResidual(s, kind, x); }, t,
                                    short_iterations, kTimeTolerance, true);
  }
  out.theta = lm.theta;
  out.sse = lm.chi2;
  out.jtj = lm.jtj;
  // A start whose simulation is not finite (an unstable or unphysical servo) ends the LM at once,
  // without a Jacobian: nothing below may then be read.
  if (!std::isfinite(out.sse)) {
    out.failure = "the time-domain simulation is not finite (SSE " + Num(out.sse) +
                  "): the servo it starts from diverges or cannot be discretised";
    return out;
  }
  const Eigen::Index np = out.theta.size();
  if (out.jtj.rows() != np || out.jtj.cols() != np || !out.jtj.allFinite()) {
    out.failure = "the time-domain fit's Jacobian is not finite";
    return out;
  }
  const Eigen::VectorXd r = TimeResidual(s, kind, lm.theta);
  out.inflation = detail::CorrelationInflation(r.data(), r.size(), options.correlation_lags);
  if (!std::isfinite(out.inflation) || !(out.inflation >= 1.0)) {
    out.failure = "the residual's correlation inflation is not finite";
    return out;
  }
  // The floor of the SSE (see kSseRoundOff): finite likelihood ratios on noise-free records.
  out.sse = std::max(out.sse, kSseRoundOff * MeasuredEnergy(s) + std::numeric_limits<double>::min());
  return out;
}

// What the current residual looks like (for the evidence text).
std::string Signature(const FitBand& band, const ModelFit& fit) {
  double sw = 0, sf = 0, sp = 0, sff = 0, sfp = 0, sdb = 0, peak_db = 0, peak_hz = 0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const double om = band.omega_rad_s[i];
    const std::complex<double> ratio = band.response[i] / (fit.Response(om) * band.Hold(om));
    const double f = om / (2.0 * kPi), db = 20.0 * std::log10(std::abs(ratio)), deg = std::arg(ratio) * 180.0 / kPi;
    const double w = 1.0 / (band.relative_std_error[i] * band.relative_std_error[i]);
    sw += w;
    sf += w * f;
    sp += w * deg;
    sff += w * f * f;
    sfp += w * f * deg;
    sdb += w * db;
    if (std::abs(db) > std::abs(peak_db)) peak_db = db, peak_hz = f;
  }
  const double slope = (sw * sfp - sf * sp) / (sw * sff - sf * sf);
  return "residual phase trend " + Num(slope) + " deg/Hz, mean magnitude " + Num(sdb / sw) + " dB, largest " +
         Num(peak_db) + " dB at " + Num(peak_hz) + " Hz";
}

// The nonlinear effect of a usable time-domain fit (FitTime: theta and J^T J of 5 parameters for
// backlash, 6 for friction). A standard deviation that J^T J does not determine (a singular or
// indefinite inverse) is NaN, never 0, so that the candidate is not taken as physical.
IdentifiedEffect TimeEffect(TimeKind kind, const TimeFit& fit, const Stretch& s) {
  IdentifiedEffect e;
  e.kind = kind == TimeKind::kBacklash ? Candidate::kBacklash : Candidate::kFriction;
  const Eigen::Index np = kind == TimeKind::kBacklash ? 5 : 6;
  RTHS_CHECK(fit.IsUsable() && fit.theta.size() == np && fit.jtj.rows() == np && fit.jtj.cols() == np);
  const std::size_t m = s.n - s.from;
  const double s2 = fit.sse / std::max<double>(1.0, static_cast<double>(m) - static_cast<double>(np));
  const Eigen::MatrixXd cov = fit.jtj.ldlt().solve(Eigen::MatrixXd::Identity(np, np)) * (s2 * fit.inflation);
  const auto sd = [&](Eigen::Index i) {
    const double c = cov(i, i);
    return std::isfinite(c) && c >= 0.0 ? std::sqrt(c) : std::numeric_limits<double>::quiet_NaN();
  };
  if (kind == TimeKind::kBacklash) {
    e.params["width"] = std::abs(fit.theta(4)) * s.u_rms;
    e.std["width"] = sd(4) * s.u_rms;
  } else {
    e.params["coulomb"] = fit.theta(4) * s.u_rms;
    e.params["viscous_s"] = fit.theta(5) / s.w;
    e.std["coulomb"] = sd(4) * s.u_rms;
    e.std["viscous_s"] = sd(5) / s.w;
  }
  return e;
}

// Why a fitted nonlinear effect is not physical, or empty: its parameters must be finite with
// finite standard deviations, the width or the Coulomb amplitude > 0, the viscous term not
// significantly negative.
std::string NotPhysical(const IdentifiedEffect& e) {
  for (const auto& [name, value] : e.params) {
    if (!std::isfinite(value)) return name + " = " + Num(value) + " is not finite";
    if (!std::isfinite(e.std.at(name))) return "the uncertainty of " + name + " is not determined (singular J^T J)";
  }
  if (e.kind == Candidate::kBacklash) return e.Param("width") > 0.0 ? "" : "width " + Num(e.Param("width")) + " is not > 0";
  if (!(e.Param("coulomb") > 0.0)) return "Coulomb amplitude " + Num(e.Param("coulomb")) + " is not > 0";
  if (!(e.Param("viscous_s") > -3.0 * e.std.at("viscous_s")))
    return "viscous term " + Num(e.Param("viscous_s")) + " s is significantly negative";
  return "";
}

std::string EffectList(const std::vector<DiagnosedEffect>& effects) {
  std::string out;
  for (const auto& e : effects) out += (out.empty() ? "" : " + ") + e.effect.ToString();
  return out.empty() ? "none" : out;
}

}  // namespace

bool CoulombSignificant(const IdentifiedEffect& friction, double false_alarm) {
  const double c = friction.Param("coulomb");
  const auto it = friction.std.find("coulomb");
  if (it == friction.std.end() || !std::isfinite(it->second)) return false;
  return c > NormalUpperQuantile(false_alarm / 2.0) * it->second;
}

double NormalUpperQuantile(double p) {
  double lo = -40.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

void DiagnosisOptions::Validate() const {
  if (!(false_alarm > 0.0 && false_alarm < 0.5))
    throw std::invalid_argument("DiagnosisOptions::false_alarm = " + Num(false_alarm) + " must be in (0, 0.5)");
  if (max_effects < 1 || max_effects > 4)
    throw std::invalid_argument("DiagnosisOptions::max_effects = " + std::to_string(max_effects) + " must be in 1..4");
  if (time_samples < 1024)
    throw std::invalid_argument("DiagnosisOptions::time_samples = " + std::to_string(time_samples) +
                                " must be >= 1024");
  if (transient_samples < 0 || transient_samples >= time_samples / 2)
    throw std::invalid_argument("DiagnosisOptions::transient_samples = " + std::to_string(transient_samples) +
                                " must be in [0, time_samples / 2)");
  if (correlation_lags < 1) throw std::invalid_argument("DiagnosisOptions::correlation_lags must be >= 1");
  if (time_max_iterations < 1) throw std::invalid_argument("DiagnosisOptions::time_max_iterations must be >= 1");
}

double ChiSquareQuantile(int dof, double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("ChiSquareQuantile: alpha must be in (0, 1)");
  if (dof == 1) {
    const double z = NormalUpperQuantile(alpha / 2.0);
    return z * z;
  }
  if (dof == 2) return -2.0 * std::log(alpha);
  if (dof < 1) throw std::invalid_argument("ChiSquareQuantile: degrees of freedom " + std::to_string(dof) + " must be >= 1");
  double lo = 0.0, hi = 10.0 * dof + 200.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (GammaUpperTail(0.5 * dof, 0.5 * mid) > alpha) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

std::string Diagnosis::Name() const {
  if (!effects.empty()) return to_string(effects.front().effect.kind);
  return explained ? "none" : "unexplained";
}

std::vector<IdentifiedEffect> Diagnosis::Effects() const {
  std::vector<IdentifiedEffect> out;
  for (const auto& e : effects) out.push_back(e.effect);
  return out;
}

std::vector<double> SimulateDiagnosis(const Diagnosis& d, InterSample intersample, const std::vector<double>& command,
                                      double fs) {
  FitBand band;
  band.intersample = intersample;
  band.sample_time_s = 1.0 / fs;
  band.max_hz = 1.0;
  const IdentifiedEffect* nonlinear = nullptr;
  for (const auto& e : d.effects)
    if (!IsLinear(e.effect.kind)) nonlinear = &e.effect;
  std::vector<IdentifiedEffect> linear;
  for (const auto& e : d.effects)
    if (IsLinear(e.effect.kind)) linear.push_back(e.effect);
  MeasuredData data;
  data.command = command;
  data.measured.assign(command.size(), 0.0);
  data.sample_rate_hz = fs;
  DiagnosisOptions o;
  o.transient_samples = 0;
  const Stretch s = MakeStretch(data, band, linear, o, command.size());
  Eigen::VectorXd t = ThetaOfServo(d.servo, s.w);
  TimeKind kind = TimeKind::kLinear;
  if (nonlinear != nullptr && nonlinear->kind == Candidate::kBacklash) {
    kind = TimeKind::kBacklash;
    t.conservativeResize(5);
    t(4) = nonlinear->Param("width") / s.u_rms;
  } else if (nonlinear != nullptr) {
    kind = TimeKind::kFriction;
    t.conservativeResize(6);
    t(4) = nonlinear->Param("coulomb") / s.u_rms;
    t(5) = nonlinear->Param("viscous_s") * s.w;
  }
  std::vector<double> y;
  TimeModel(s, kind, t, y);
  return y;
}

Diagnosis Diagnose(const FitBand& band, const ModelFit& plain, const MeasuredData& data,
                   const FrequencyFitOptions& fit_options, const DiagnosisOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  Diagnosis out;
  const double kappa = band.bin_correlation_factor;
  const double alpha = options.false_alarm;
  ModelFit current = plain;
  std::string reasoning;
  TimeFit nonlinear_fit;
  Stretch nonlinear_stretch;
  bool have_nonlinear = false;
  bool nonlinear_pending = false;  // a nonlinear candidate was significant but lost to a linear one
  for (int round = 0; round < options.max_effects; ++round) {
    std::vector<CandidateResult> results;
    std::vector<ModelFit> fits;
    double best_scale = current.scale;
    for (Candidate kind : {Candidate::kTransportDelay, Candidate::kExtraLag, Candidate::kResonance,
                           Candidate::kGainError}) {
      if (std::any_of(current.effects.begin(), current.effects.end(),
                      [&](const IdentifiedEffect& e) { return e.kind == kind; }))
        continue;
      ModelFit fit = FitAugmented(band, current, kind, fit_options);
      int dof = kind == Candidate::kResonance ? 2 : 1;
      std::string note = fit.message;
      if (kind == Candidate::kResonance) {
        // The resonance's zero is kept when it is significant against the resonance without it.
        const ModelFit zero = FitAugmented(band, current, kind, fit_options, true);
        const bool both = fit.status != FitStatus::kNotPhysical;
        const double lr = (fit.chi_square - zero.chi_square) / (kappa * zero.scale);
        if (zero.status != FitStatus::kNotPhysical && (!both || lr > ChiSquareQuantile(2, alpha))) {
          fit = zero;
          dof = 4;
          note = fit.message + "; with its zero (likelihood ratio " + Num(lr) + " against the resonance alone)";
        }
      }
      CandidateResult c;
      c.kind = kind;
      c.round = round;
      c.domain = "frequency";
      c.effect = fit.effects.back();
      c.servo = fit.servo;
      c.physical = fit.status != FitStatus::kNotPhysical;
      c.chi_square = fit.chi_square;
      c.statistic = (current.chi_square - fit.chi_square) / (kappa * fit.scale);
      c.threshold = ChiSquareQuantile(dof, alpha);
      c.significant = c.physical && c.statistic > c.threshold;
      c.note = note;
      if (kind == Candidate::kExtraLag && c.physical && c.effect.Confidence95("pole_hz").second > band.max_hz) {
        // At or beyond the band edge the lag is seen only through a phase slope, which a delay gives
        // as well: the band does not bound the pole.
        c.effect.identified = false;
        c.effect.note = "lag pole " + Num(c.effect.Param("pole_hz")) + " Hz, 95 % interval reaching past the band edge " +
                        Num(band.max_hz) + " Hz: not identified (only its phase slope is seen)";
        fit.effects.back() = c.effect;
      }
      if (c.significant) best_scale = std::min(best_scale, fit.scale);
      results.push_back(c);
      fits.push_back(fit);
    }
    int best = -1;
    for (std::size_t i = 0; i < results.size(); ++i) {
      auto& c = results[i];
      if (!c.significant) continue;
      c.cost = c.chi_square / (kappa * best_scale) + c.threshold;
      if (best < 0 || c.cost < results[best].cost) best = static_cast<int>(i);
    }
    // Nonlinear candidates, in the time domain, while nothing nonlinear has been found.
    int best_time = -1;
    TimeFit best_time_fit;
    Stretch stretch;
    // A nonlinear candidate that is not significant against the simpler model of round 1 is not
    // tried again (test (b) of the final model still looks for motion-dependence).
    if ((options.include_backlash || options.include_friction) && (round == 0 || nonlinear_pending)) {
      stretch = MakeStretch(data, band, current.effects, options, static_cast<std::size_t>(options.time_samples));
      const Eigen::VectorXd t0 = ThetaOfServo(current.servo, stretch.w);
      const TimeFit reference = FitTime(stretch, TimeKind::kLinear, t0, options);
      for (TimeKind kind : {TimeKind::kBacklash, TimeKind::kFriction}) {
        if (kind == TimeKind::kBacklash && !options.include_backlash) continue;
        if (kind == TimeKind::kFriction && !options.include_friction) continue;
        CandidateResult c;
        c.kind = kind == TimeKind::kBacklash ? Candidate::kBacklash : Candidate::kFriction;
        c.round = round;
        c.domain = "time";
        c.effect.kind = c.kind;
        c.threshold = ChiSquareQuantile(kind == TimeKind::kBacklash ? 1 : 2, alpha);
        // Fail closed: a candidate whose fit, or whose reference, cannot be used is neither
        // physical nor significant, and its note says why.
        if (!reference.IsUsable()) {
          c.note = "not tested: the current model refitted in the time domain is not usable (" + reference.failure + ")";
          results.push_back(c);
          continue;
        }
        const TimeFit fit = FitTime(stretch, kind, reference.theta, options);
        c.time_sse = fit.sse;
        if (!fit.IsUsable()) {
          c.note = "not physical: " + fit.failure;
          results.push_back(c);
          continue;
        }
        c.effect = TimeEffect(kind, fit, stretch);
        const std::string why = NotPhysical(c.effect);
        const bool stable = ServoOfTheta(fit.theta, stretch.w, c.servo);
        c.physical = stable && why.empty();
        const double n_eff = (stretch.n - stretch.from) / fit.inflation;
        double reference_sse = reference.sse;
        c.statistic = reference_sse > fit.sse ? n_eff * std::log(reference_sse / fit.sse) : 0.0;
        if (c.physical && c.statistic > c.threshold) {
          // The likelihood ratio compares two optima: the linear model is refitted once more from
          // the candidate's servo, so that a candidate is not credited with what its extra
          // iterations gained for the shared parameters (the reference's own LM may have stopped
          // short of the optimum that the candidate's fit reached).
          const TimeFit again = FitTime(stretch, TimeKind::kLinear, fit.theta.head(4), options);
          if (again.IsUsable() && again.sse < reference_sse) reference_sse = again.sse;
          c.statistic = reference_sse > fit.sse ? n_eff * std::log(reference_sse / fit.sse) : 0.0;
        }
        const bool coulomb_ok = kind != TimeKind::kFriction || CoulombSignificant(c.effect, alpha);
        c.significant = c.physical && c.statistic > c.threshold && coulomb_ok;
        c.note = "time-domain fit of " + std::to_string(stretch.n - stretch.from) + " samples: SSE " + Num(fit.sse) +
                 " against " + Num(reference_sse) + " (current model refitted on the same stretch), N_eff = " +
                 Num(n_eff);
        if (!coulomb_ok && c.physical && c.statistic > c.threshold)
          c.note += "; not significant: the Coulomb amplitude is within its test of zero, and the viscous term alone is linear";
        if (!stable) c.note += "; not physical: the refitted servo is not a stable model with positive coefficients";
        if (!why.empty()) c.note += "; not physical: " + why;
        if (c.significant && best >= 0) {
          // Against the best linear candidate: both refitted in the time domain on the same stretch.
          const Stretch lin = MakeStretch(data, band, fits[best].effects, options, stretch.n);
          const TimeFit l = FitTime(lin, TimeKind::kLinear, ThetaOfServo(fits[best].servo, stretch.w), options);
          if (!l.IsUsable()) {
            c.significant = false;
            c.note += "; not compared with " + fits[best].effects.back().ToString() + ": its time-domain refit is not usable (" +
                      l.failure + ")";
          } else {
            const double lr = l.sse > fit.sse ? n_eff * std::log(l.sse / fit.sse) : 0.0;
            c.significant = lr > ChiSquareQuantile(1, alpha);
            c.note += "; against " + fits[best].effects.back().ToString() + " (both refitted): likelihood ratio " + Num(lr);
          }
        }
        if (c.significant && (best_time < 0 || c.time_sse < results[best_time].time_sse)) {
          best_time = static_cast<int>(results.size());
          best_time_fit = fit;
        }
        if (c.physical && c.statistic > c.threshold) nonlinear_pending = true;
        results.push_back(c);
      }
    }
    const std::string signature = Signature(band, current);
    out.candidates.insert(out.candidates.end(), results.begin(), results.end());
    int chosen = best_time >= 0 ? best_time : best;
    if (chosen == best && best >= 0 && !results[best].effect.identified) {
      // An effect the record does not resolve is not named first when an identified one explains
      // the data as well.
      for (std::size_t i = 0; i < fits.size(); ++i) {
        const auto& o = results[i];
        if (static_cast<int>(i) == best || !o.significant || !o.effect.identified) continue;
        if (std::abs(o.chi_square - results[best].chi_square) / (kappa * best_scale) < ChiSquareQuantile(1, alpha) &&
            (chosen == best || o.cost < results[chosen].cost))
          chosen = static_cast<int>(i);
      }
    }
    if (chosen < 0) {
      const CandidateResult* largest = nullptr;
      for (const auto& c : results)
        if (largest == nullptr || c.statistic / c.threshold > largest->statistic / largest->threshold) largest = &c;
      reasoning += std::string(round == 0 ? "" : "; ") + "round " + std::to_string(round + 1) +
                   ": no candidate is significant (largest " +
                   (largest ? to_string(largest->kind) + " " + Num(largest->statistic) + " against " +
                                  Num(largest->threshold)
                            : std::string("-")) +
                   "; " + signature + ")";
      break;
    }
    DiagnosedEffect found;
    const CandidateResult& c = results[chosen];
    found.effect = c.effect;
    found.statistic = c.statistic;
    found.threshold = c.threshold;
    if (c.domain == "frequency") {
      found.evidence = to_string(c.kind) + ": frequency-domain likelihood ratio " + Num(c.statistic) + " > " +
                       Num(c.threshold) + " (kappa = " + Num(kappa) + ", false alarm " + Num(alpha) + "), " +
                       "lowest penalised cost of round " + std::to_string(round + 1) + "; before it: " + signature;
      for (std::size_t i = 0; i < fits.size(); ++i) {
        const auto& o = results[i];
        if (static_cast<int>(i) == chosen || !o.significant) continue;
        const double gap = std::abs(o.chi_square - c.chi_square) / (kappa * best_scale);
        if (gap < ChiSquareQuantile(1, alpha)) {
          found.ambiguous_with.push_back(to_string(o.kind));
          out.ambiguous_models.push_back(fits[i]);
          found.evidence += "; " + o.effect.ToString() + " explains the data as well (chi^2 " + Num(gap) +
                            " apart, within the threshold " + Num(ChiSquareQuantile(1, alpha)) + ")";
        }
      }
      current = fits[chosen];
    } else {
      found.evidence = to_string(c.kind) + ": time-domain likelihood ratio N_eff ln(SSE_ref/SSE) = " +
                       Num(c.statistic) + " > " + Num(c.threshold) + " (" + c.note + "); before it: " + signature;
      have_nonlinear = true;
      nonlinear_fit = best_time_fit;
      nonlinear_stretch = stretch;
    }
    reasoning += std::string(round == 0 ? "" : "; ") + "round " + std::to_string(round + 1) + ": " + found.evidence;
    out.effects.push_back(found);
    if (have_nonlinear) break;  // linear effects are not fitted jointly with a nonlinear one
  }

  // The augmented model. Each linear effect is reported at its value in the final model, where
  // all of them and the servo were refitted jointly: the value of the round that found it was
  // fitted without the effects found after it, which it partly absorbed.
  for (auto& found : out.effects) {
    if (!IsLinear(found.effect.kind)) continue;
    for (const auto& e : current.effects)
      if (e.kind == found.effect.kind) found.effect = e;
  }
  out.linear = current;
  out.servo = current.servo;
  out.coefficient_std = current.coefficient_std;
  if (have_nonlinear) {
    model::ServoModel servo = out.servo;
    if (ServoOfTheta(nonlinear_fit.theta, nonlinear_stretch.w, servo)) out.servo = servo;
  }

  // (a) chi^2 of the final model against the estimate's own variance.
  double chi2 = current.chi_square;
  double nu = std::max(1, current.residual_count - current.parameter_count);
  std::vector<double> simulated;
  if (have_nonlinear) {
    simulated = SimulateDiagnosis(out, band.intersample, data.command, data.sample_rate_hz);
    chi2 = detail::PredictionChiSquare(band, data.command, simulated, data.sample_rate_hz);
    nu = std::max(1.0, 2.0 * band.size() - nonlinear_fit.theta.size() - 1.0);
  }
  out.chi_square_z = detail::ChiSquareZ(band, chi2, nu);
  const double z_limit = NormalUpperQuantile(alpha);
  const bool chi2_ok = out.chi_square_z < z_limit && current.status != FitStatus::kNotPhysical;
  // (b) no motion-dependence left in the time-domain residual. A test that cannot be made (a
  // record too short for the stretch, a model whose simulation diverges) does not pass: the record
  // is then not called explained.
  std::string nonlinearity_not_tested;
  {
    const Stretch s = MakeStretch(data, band, have_nonlinear ? current.effects : out.linear.effects, options,
                                  static_cast<std::size_t>(options.time_samples));
    out.nonlinearity_threshold = ChiSquareQuantile(3, alpha);
    nonlinearity_not_tested = StretchTooShort(s, options);
    if (nonlinearity_not_tested.empty()) {
      std::vector<double> x, v;
      TimeModel(s, TimeKind::kLinear, ThetaOfServo(out.servo, s.w), x, &v);
      std::vector<double> e(s.n);
      const std::vector<double> model =
          have_nonlinear ? std::vector<double>(simulated.begin(), simulated.begin() + s.n) : x;
      for (std::size_t k = 0; k < s.n; ++k) e[k] = data.measured[k] - model[k];
      const std::optional<double> statistic = detail::NonlinearityStatistic(e, x, v, s.from, options.correlation_lags);
      if (statistic) out.nonlinearity_statistic = *statistic;
      else nonlinearity_not_tested = "the model's time-domain simulation is not finite";
    }
  }
  detail::ConcludeExplained(out, chi2_ok, z_limit, detail::ChiSquareText(out.chi_square_z, z_limit), nonlinearity_not_tested,
                            EffectList(out.effects), reasoning,
                            current.status == FitStatus::kNotPhysical ? "; the linear part is not a stable positive model" : "");
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

namespace detail {

double PredictionChiSquare(const FitBand& band, const std::vector<double>& command, const std::vector<double>& prediction,
                           double sample_rate_hz) {
  WelchOptions same;
  same.fft_length = band.fft_length;
  const auto est = EstimateFrequencyResponse(command, prediction, sample_rate_hz, same);
  double chi2 = 0.0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const auto bin =
        static_cast<std::size_t>(std::lround(band.omega_rad_s[i] / (2.0 * kPi) * band.fft_length / sample_rate_hz));
    const std::complex<double> e =
        (band.response[i] - est.response[bin - 1]) / (band.relative_std_error[i] * std::abs(band.response[i]));
    chi2 += std::norm(e);
  }
  return chi2;
}

double ChiSquareZ(const FitBand& band, double chi2, double nu) {
  // eps is itself estimated from n_d averages: each term is then F-distributed rather than chi^2,
  // with mean 1 + 1/n_d and variance larger by 1 + 4/n_d (to first order in 1/n_d).
  const double n_d = band.effective_averages > 1.0 ? band.effective_averages : 1e300;
  return (chi2 - nu * (1.0 + 1.0 / n_d)) / std::sqrt(2.0 * band.bin_correlation_factor * nu * (1.0 + 4.0 / n_d));
}

std::string ChiSquareText(double z, double z_limit) {
  const bool below = z < z_limit;
  return "chi^2 test z = " + Num(z) + (below ? " < " : " >= ") + Num(z_limit) +
         (below ? " (at the noise floor)" : " (above the noise floor)");
}

void ConcludeExplained(Diagnosis& out, bool chi2_ok, double z_limit, const std::string& chi2_text,
                       const std::string& nonlinearity_not_tested, const std::string& model_text,
                       const std::string& reasoning, const std::string& remark) {
  const bool tested = nonlinearity_not_tested.empty();
  const bool nonlinearity_ok = tested && out.nonlinearity_statistic < out.nonlinearity_threshold;
  out.explained = chi2_ok && nonlinearity_ok;
  if (!chi2_ok) {
    out.unexplained_by = nonlinearity_ok ? "chi_square" : "chi_square,nonlinearity";
    out.unexplained_statistic = out.chi_square_z;
    out.unexplained_threshold = z_limit;
  } else if (!nonlinearity_ok) {
    out.unexplained_by = "nonlinearity";
    out.unexplained_statistic = out.nonlinearity_statistic;
    out.unexplained_threshold = out.nonlinearity_threshold;
  }
  const std::string verdict =
      "model " + model_text + ": " + chi2_text +
      (tested ? ", motion-dependence of the time residual " + Num(out.nonlinearity_statistic) +
                    (nonlinearity_ok ? " < " : " >= ") + Num(out.nonlinearity_threshold) + " (chi^2_3)"
              : ", motion-dependence of the time residual not tested (" + nonlinearity_not_tested + ")") +
      remark;
  out.evidence = (out.explained          ? ""
                  : out.effects.empty()   ? "unexplained: no candidate is significant and the residual stays above the noise floor; "
                                          : "not everything is explained (" + out.unexplained_by + " test " +
                                                Num(out.unexplained_statistic) + " >= " + Num(out.unexplained_threshold) +
                                                "): the effects found are named, something remains; ") +
                 reasoning + "; " + verdict;
}

// Test (b) of the file comment: N_eff ln(SSE_0 / SSE_1) of the residual regressed on [x, v] (H0)
// and on [x, v, sign v, v|v|, x^3] (H1), x and v the model's (normalised) motion. nullopt when the
// test cannot be made: a residual or a motion that is not finite (a model that diverges).
std::optional<double> NonlinearityStatistic(const std::vector<double>& e, const std::vector<double>& x,
                                            const std::vector<double>& v, std::size_t from, int lags) {
  const std::size_t n = e.size();
  if (x.size() < n || v.size() < n || from >= n) return std::nullopt;
  for (std::size_t k = from; k < n; ++k)
    if (!std::isfinite(e[k]) || !std::isfinite(x[k]) || !std::isfinite(v[k])) return std::nullopt;
  double xs = 0.0, vs = 0.0;
  for (std::size_t k = from; k < n; ++k) {
    xs += x[k] * x[k];
    vs += v[k] * v[k];
  }
  xs = std::sqrt(xs / (n - from)) + 1e-300;
  vs = std::sqrt(vs / (n - from)) + 1e-300;
  Eigen::MatrixXd a(n - from, 5);
  Eigen::VectorXd b(n - from);
  for (std::size_t k = from; k < n; ++k) {
    const double xn = x[k] / xs, vn = v[k] / vs;
    a.row(k - from) << xn, vn, (vn > 0.0) - (vn < 0.0), vn * std::abs(vn), xn * xn * xn;
    b(k - from) = e[k];
  }
  const auto sse = [&](int columns) {
    const Eigen::MatrixXd m = a.leftCols(columns);
    const Eigen::VectorXd c = (m.transpose() * m).ldlt().solve(m.transpose() * b);
    return (b - m * c).squaredNorm();
  };
  const double sse0 = sse(2), sse1 = sse(5);
  const std::vector<double> r(b.data(), b.data() + b.size());
  const double n_eff = (n - from) / detail::CorrelationInflation(r.data(), r.size(), lags);
  if (!std::isfinite(sse0) || !std::isfinite(sse1) || !std::isfinite(n_eff)) return std::nullopt;
  return sse1 > 0.0 && sse0 > sse1 ? n_eff * std::log(sse0 / sse1) : 0.0;
}

}  // namespace detail

}  // namespace rths::identification
