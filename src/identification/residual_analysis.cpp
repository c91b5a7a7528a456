#include "identification/residual_analysis.hpp"
#include "lti/constants.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace rths::identification {
namespace {
using lti::kPi;
// Two-sided 99 % point of the standard normal distribution (MATLAB resid's default confidence).
constexpr double kZ99 = 2.5758293035489;
constexpr double kDbPerNeper = 8.685889638065035;  // 20 / ln 10

double Correlation(const std::vector<double>& a, const std::vector<double>& b, int lag) {
  // sum_t a(t + lag) b(t) / N
  const long n = static_cast<long>(a.size());
  double s = 0.0;
  const long start = std::max(0L, -static_cast<long>(lag));
  const long stop = std::min(n, n - lag);
  for (long t = start; t < stop; ++t) s += a[t + lag] * b[t];
  return s / n;
}
}  // namespace

FrfResiduals ComputeFrfResiduals(const FitBand& band, const std::vector<std::complex<double>>& model) {
  FrfResiduals out;
  double sw = 0.0, sdb = 0.0, sdeg = 0.0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const std::complex<double> ratio = band.response[i] / model[i];
    const double eps = band.relative_std_error[i];
    out.frequency_hz.push_back(band.omega_rad_s[i] / (2.0 * kPi));
    out.magnitude_db.push_back(20.0 * std::log10(std::abs(ratio)));
    out.phase_deg.push_back(std::arg(ratio) * 180.0 / kPi);
    out.band_db.push_back(kDbPerNeper * kZ99 * eps);
    out.band_deg.push_back(kZ99 * eps * 180.0 / kPi);
    const double w = 1.0 / (eps * eps);
    sw += w;
    sdb += w * out.magnitude_db.back() * out.magnitude_db.back();
    sdeg += w * out.phase_deg.back() * out.phase_deg.back();
  }
  out.rms_db = std::sqrt(sdb / sw);
  out.rms_deg = std::sqrt(sdeg / sw);
  const double floor = std::sqrt(static_cast<double>(band.size()) / sw);
  out.noise_floor_db = kDbPerNeper * floor;
  out.noise_floor_deg = floor * 180.0 / kPi;
  return out;
}

double FrfResiduals::ExcessDb() const { return std::sqrt(std::max(0.0, rms_db * rms_db - noise_floor_db * noise_floor_db)); }
double FrfResiduals::ExcessDeg() const {
  return std::sqrt(std::max(0.0, rms_deg * rms_deg - noise_floor_deg * noise_floor_deg));
}

FrfResiduals ComputeFrfResiduals(const FitBand& band, const ModelFit& fit) {
  std::vector<std::complex<double>> model;
  for (double w : band.omega_rad_s) model.push_back(fit.Response(w) * band.Hold(w));
  return ComputeFrfResiduals(band, model);
}

TimeResiduals ComputeTimeResiduals(const std::vector<double>& y, const std::vector<double>& ys,
                                   const std::vector<double>& u, int max_lag) {
  if (y.size() != ys.size() || y.size() != u.size())
    throw std::invalid_argument("ComputeTimeResiduals: measured, simulated and command lengths differ");
  if (max_lag < 1 || y.size() < static_cast<std::size_t>(4 * max_lag))
    throw std::invalid_argument("ComputeTimeResiduals: max_lag = " + std::to_string(max_lag) +
                                " must be >= 1 with at least 4 max_lag samples");
  const std::size_t n = y.size();
  TimeResiduals out;
  std::vector<double> e(n), uc(n);
  const double ymean = std::accumulate(y.begin(), y.end(), 0.0) / n;
  const double umean = std::accumulate(u.begin(), u.end(), 0.0) / n;
  double num = 0.0, den = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    e[k] = y[k] - ys[k];
    uc[k] = u[k] - umean;
    num += e[k] * e[k];
    den += (y[k] - ymean) * (y[k] - ymean);
  }
  out.output_std = std::sqrt(den / n);
  out.nrmse = den > 0.0 ? std::sqrt(num / den) : std::numeric_limits<double>::infinity();
  const double emean = std::accumulate(e.begin(), e.end(), 0.0) / n;
  for (double& v : e) v -= emean;
  const double ree0 = Correlation(e, e, 0), ruu0 = Correlation(uc, uc, 0);
  std::vector<double> ree(max_lag + 1), ruu(max_lag + 1);
  for (int k = 0; k <= max_lag; ++k) {
    ree[k] = ree0 > 0.0 ? Correlation(e, e, k) / ree0 : 0.0;
    ruu[k] = ruu0 > 0.0 ? Correlation(uc, uc, k) / ruu0 : 0.0;
  }
  out.whiteness.bound = kZ99 / std::sqrt(static_cast<double>(n));
  for (int k = 1; k <= max_lag; ++k) {
    out.whiteness.lags.push_back(k);
    out.whiteness.values.push_back(ree[k]);
    if (std::abs(ree[k]) > out.whiteness.bound) ++out.whiteness.violations;
  }
  out.whiteness.passed = out.whiteness.violations == 0;
  double p = ree[0] * ruu[0];
  for (int k = 1; k <= max_lag; ++k) p += 2.0 * ree[k] * ruu[k];
  out.input_correlation.bound = kZ99 * std::sqrt(std::max(p, 0.0) / n);
  const double norm = std::sqrt(ree0 * ruu0);
  for (int k = -max_lag; k <= max_lag; ++k) {
    const double r = norm > 0.0 ? Correlation(e, uc, k) / norm : 0.0;  // e(t + k) u(t): e lags u for k > 0
    out.input_correlation.lags.push_back(k);
    out.input_correlation.values.push_back(r);
    if (std::abs(r) > out.input_correlation.bound) ++out.input_correlation.violations;
  }
  out.input_correlation.passed = out.input_correlation.violations == 0;
  return out;
}

}  // namespace rths::identification
