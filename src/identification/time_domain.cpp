#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <fftw3.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "identification/time_domain_detail.hpp"
#include "lti/constants.hpp"

namespace rths::identification::detail {
namespace {
using lti::kPi;
}  // namespace

CommandTransform::CommandTransform(const std::vector<double>& u, double sample_rate_hz)
    : n_(u.size()), fs_(sample_rate_hz) {
  while (length_ < 2 * n_) length_ *= 2;
  const std::size_t bins = Bins();
  real_ = fftw_alloc_real(length_);
  work_ = reinterpret_cast<double*>(fftw_alloc_complex(bins));
  fftw_complex* half = reinterpret_cast<fftw_complex*>(work_);
  fftw_plan forward = fftw_plan_dft_r2c_1d(static_cast<int>(length_), real_, half, FFTW_ESTIMATE);
  inverse_ = fftw_plan_dft_c2r_1d(static_cast<int>(length_), half, real_, FFTW_ESTIMATE);
  for (std::size_t k = 0; k < length_; ++k) real_[k] = k < n_ ? u[k] : 0.0;
  fftw_execute(forward);
  fftw_destroy_plan(forward);
  spectrum_.resize(bins);
  for (std::size_t b = 0; b < bins; ++b) spectrum_[b] = {work_[2 * b], work_[2 * b + 1]};
}

CommandTransform::~CommandTransform() {
  fftw_destroy_plan(static_cast<fftw_plan>(inverse_));
  fftw_free(work_);
  fftw_free(real_);
}

double CommandTransform::BinOmega(std::size_t b) const {
  return 2.0 * kPi * fs_ * static_cast<double>(b) / static_cast<double>(length_);
}

void CommandTransform::Inverse(std::vector<double>& y) {
  fftw_execute(static_cast<fftw_plan>(inverse_));  // c2r overwrites work_, which Filter refills
  y.assign(real_, real_ + n_);
}

void CommandBand(const CommandTransform& command, double fraction, double& min_hz, double& max_hz) {
  const std::size_t bins = command.Bins();
  std::vector<double> prefix(bins + 1, 0.0);
  for (std::size_t b = 0; b < bins; ++b) prefix[b + 1] = prefix[b] + std::norm(command.Spectrum(b));
  std::vector<double> smooth(bins, 0.0);
  double peak = 0.0;
  for (std::size_t b = 1; b < bins; ++b) {
    const std::size_t lo = std::max<std::size_t>(1, static_cast<std::size_t>(b / std::sqrt(2.0)));
    const std::size_t hi = std::min(bins - 1, static_cast<std::size_t>(b * std::sqrt(2.0)) + 1);
    smooth[b] = (prefix[hi + 1] - prefix[lo]) / static_cast<double>(hi + 1 - lo);
    peak = std::max(peak, smooth[b]);
  }
  std::size_t first = 0, last = 0;
  for (std::size_t b = 1; b < bins; ++b)
    if (peak > 0.0 && smooth[b] >= fraction * peak) {
      if (first == 0) first = b;
      last = b;
    }
  const double df = command.SampleRate() / static_cast<double>(command.Length());
  min_hz = static_cast<double>(first) * df;
  max_hz = static_cast<double>(last) * df;
}

std::vector<double> FilterByResponse(const std::vector<double>& u, std::size_t n,
                                     const std::function<std::complex<double>(double)>& response, double fs) {
  n = std::min(n, u.size());
  CommandTransform command(std::vector<double>(u.begin(), u.begin() + static_cast<std::ptrdiff_t>(n)), fs);
  std::vector<double> y;
  command.Filter([&](std::size_t b) { return response(command.BinOmega(b)); }, y);
  return y;
}

double SignWidth(const std::vector<double>& v) {
  double p = 0.0;
  for (double x : v) p += x * x;
  return kSignWidth * std::sqrt(p / static_cast<double>(std::max<std::size_t>(1, v.size()))) + 1e-300;
}

std::optional<FastServo> Discretise(double a3, double a2, double a1, double a0, double fs) {
  for (double v : {a3, a2, a1, a0, fs})
    if (!(std::isfinite(v) && v > 0.0)) return std::nullopt;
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
  if (!m.allFinite()) return std::nullopt;
  const Eigen::MatrixXd e = Eigen::MatrixXd(m).exp();
  if (!e.allFinite()) return std::nullopt;
  FastServo s;
  s.phi = e.topLeftCorner(4, 4);
  s.gamma = e.topRightCorner(4, 1);
  s.c = a0 / (w0 * w0 * w0 * w0);
  s.w0 = w0;
  return s;
}

void SimulateServo(const std::optional<FastServo>& s, const std::vector<double>& u, std::size_t n, std::vector<double>& x,
                   std::vector<double>* v) {
  n = std::min(n, u.size());
  x.resize(n);
  if (v != nullptr) v->resize(n);
  if (!s) {
    std::fill(x.begin(), x.end(), std::numeric_limits<double>::quiet_NaN());
    if (v != nullptr) std::fill(v->begin(), v->end(), std::numeric_limits<double>::quiet_NaN());
    return;
  }
  Eigen::Vector4d z = Eigen::Vector4d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    x[k] = s->c * z(0);
    if (v != nullptr) (*v)[k] = s->c * s->w0 * z(1);
    z = s->phi * z + s->gamma * u[k];
  }
}

void ApplyBacklash(std::vector<double>& x, double width) {
  if (!(width > 0.0)) return;
  const double half = 0.5 * width;
  double play = 0.0;
  for (double& y : x) {
    play = std::min(std::max(play, y - half), y + half);
    y = play;
  }
}

namespace {
// The least-squares line a + b (k - c) of e[0..n), c the mean index.
void LineOf(const double* e, std::size_t n, double& a, double& b, double& c) {
  a = b = 0.0;
  c = 0.5 * (static_cast<double>(n) - 1.0);
  if (n == 0) return;
  double stt = 0.0, ste = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) - c;
    a += e[k];
    ste += t * e[k];
    stt += t * t;
  }
  a /= static_cast<double>(n);
  b = stt > 0.0 ? ste / stt : 0.0;
}
}  // namespace

void RemoveLine(double* e, std::size_t n) {
  double a, b, c;
  LineOf(e, n, a, b, c);
  for (std::size_t k = 0; k < n; ++k) e[k] -= a + b * (static_cast<double>(k) - c);
}

std::vector<double> LineOfDifference(const std::vector<double>& measured, const std::vector<double>& model, std::size_t from) {
  const std::size_t n = std::min(measured.size(), model.size());
  std::vector<double> d(n > from ? n - from : 0);
  for (std::size_t k = from; k < n; ++k) d[k - from] = measured[k] - model[k];
  double a, b, c;
  LineOf(d.data(), d.size(), a, b, c);
  std::vector<double> line(n);
  for (std::size_t k = 0; k < n; ++k) line[k] = a + b * (static_cast<double>(k) - static_cast<double>(from) - c);
  return line;
}

std::optional<StepInvariant> StepInvariantOf(std::complex<double> static_gain, const std::vector<std::complex<double>>& poles,
                                             const std::vector<std::complex<double>>& residues, double delay_s,
                                             double sample_time_s) {
  if (poles.empty() || poles.size() != residues.size() || !(sample_time_s > 0.0) || !(delay_s >= 0.0)) return std::nullopt;
  StepInvariant out;
  out.static_gain = static_gain;
  out.m = static_cast<long>(std::ceil(delay_s / sample_time_s - 1e-12));
  const double delta = static_cast<double>(out.m) * sample_time_s - delay_s;
  const auto finite = [](std::complex<double> v) { return std::isfinite(v.real()) && std::isfinite(v.imag()); };
  for (std::size_t i = 0; i < poles.size(); ++i) {
    out.weight.push_back(residues[i] / poles[i] * std::exp(poles[i] * delta));
    out.pole_factor.push_back(std::exp(poles[i] * sample_time_s));
    if (!finite(out.weight.back()) || !finite(out.pole_factor.back())) return std::nullopt;
  }
  if (!finite(out.static_gain)) return std::nullopt;
  return out;
}

std::optional<StepInvariant> StepInvariantOf(const lti::TransferFunction& g, double delay_s, double sample_time_s) {
  const lti::Polynomial& num = g.num();
  const lti::Polynomial& den = g.den();
  if (den.degree() < 1 || num.degree() > den.degree()) return std::nullopt;
  const std::vector<std::complex<double>> poles = den.Roots();
  const lti::Polynomial slope = den.Derivative();
  std::vector<std::complex<double>> residues;
  for (const auto& p : poles) residues.push_back(num(p) / slope(p));  // simple poles: N(p) / D'(p)
  return StepInvariantOf(num(0.0) / den(0.0), poles, residues, delay_s, sample_time_s);
}

OutputErrorFit FitOutputError(const std::vector<double>& command, const std::vector<double>& measured,
                              CommandTransform& whole, std::size_t from, std::size_t screen_samples,
                              const OutputErrorModelFactory& model, const std::vector<Eigen::VectorXd>& starts,
                              int max_iterations, int lags) {
  OutputErrorFit out;
  const std::size_t n = whole.Samples();
  out.count = n - from;
  std::vector<double> centred(measured.begin() + static_cast<std::ptrdiff_t>(from), measured.begin() + static_cast<std::ptrdiff_t>(n));
  RemoveLine(centred.data(), centred.size());
  double y2 = 0.0;
  for (double v : centred) y2 += v * v;
  out.y_rms = y2 > 0.0 ? std::sqrt(y2 / static_cast<double>(n - from)) : 1.0;
  const double y_rms = out.y_rms;
  const auto residual_of = [&](const OutputErrorModel& simulate, std::size_t length, std::vector<double>& y) {
    return [&simulate, &y, &measured, length, from, y_rms](const Eigen::VectorXd& t) {
      Eigen::VectorXd r(static_cast<Eigen::Index>(length - from));
      if (!t.allFinite() || !simulate(t, y)) {
        r.setConstant(std::numeric_limits<double>::infinity());
        return r;
      }
      for (std::size_t k = from; k < length; ++k) r(static_cast<Eigen::Index>(k - from)) = (measured[k] - y[k]) / y_rms;
      if (!r.allFinite()) {
        r.setConstant(std::numeric_limits<double>::infinity());  // an unstable model's response
        return r;
      }
      RemoveLine(r.data(), static_cast<std::size_t>(r.size()));
      return r;
    };
  };
  std::vector<double> y, ys;
  const OutputErrorModel whole_model = model(whole);
  const Residual residual = residual_of(whole_model, n, y);
  out.screened_on = std::min(n, std::max(screen_samples, from + 16));
  CommandTransform short_command(std::vector<double>(command.begin(), command.begin() + static_cast<std::ptrdiff_t>(out.screened_on)),
                                 whole.SampleRate());
  const OutputErrorModel short_model = model(short_command);
  const Residual short_residual = residual_of(short_model, out.screened_on, ys);
  std::vector<std::pair<double, Eigen::VectorXd>> screened;
  for (const auto& start : starts) {
    const LmResult r = LevenbergMarquardt(short_residual, start, 15, 1e-6, true);
    if (std::isfinite(r.chi2)) screened.emplace_back(r.chi2, r.theta);
  }
  const auto first = std::min_element(screened.begin(), screened.end(),
                                      [](const auto& a, const auto& b) { return a.first < b.first; });
  if (first == screened.end()) {
    out.failure = "no start reached a finite optimum on the record's first " + std::to_string(out.screened_on) + " samples";
    return out;
  }
  out.best = BestOfStarts(residual, {first->second}, max_iterations, 1e-9, true);
  if (!std::isfinite(out.best.chi2)) {
    out.failure = "no start reached a finite optimum";
    return out;
  }
  out.residual = residual(out.best.theta);
  out.inflation = CorrelationInflation(out.residual.data(), static_cast<std::size_t>(out.residual.size()), lags);
  out.fitted = true;
  return out;
}

double CorrelationInflation(const double* e, std::size_t n, int lags) {
  double mean = 0.0;
  for (std::size_t k = 0; k < n; ++k) mean += e[k];
  mean /= static_cast<double>(n);
  double r0 = 0.0;
  for (std::size_t k = 0; k < n; ++k) r0 += (e[k] - mean) * (e[k] - mean);
  if (!(r0 > 0.0)) return 1.0;
  double sum = 0.0;
  for (int k = 1; k <= lags; ++k) {
    double r = 0.0;
    for (std::size_t t = k; t < n; ++t) r += (e[t] - mean) * (e[t - k] - mean);
    sum += std::abs(r / r0);
  }
  return 1.0 + 2.0 * sum;
}

}  // namespace rths::identification::detail
