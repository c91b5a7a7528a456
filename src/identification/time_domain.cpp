#include <algorithm>
#include <cmath>
#include <limits>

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
