#include "stability/delayed_zero_order_hold.hpp"

#include <cmath>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>
#include <fmt/format.h>

namespace rths::stability {

namespace {

// A delay within this many samples of a whole number of samples is that number (it was given in
// samples and converted to seconds).
constexpr double kWholeSampleSnap = 1e-9;

// The scaled companion coefficients of P(s)/den(s): s = k s', both divided by k^n.
Eigen::VectorXd ScaledAscending(const lti::Polynomial& p, int n, double k) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n + 1);
  for (int i = 0; i <= n; ++i) out[i] = p[i] * std::pow(k, i - n);
  return out;
}

}  // namespace

DelaySplit SplitDelay(double delay_s, double T) {
  if (!std::isfinite(T) || !(T > 0.0)) throw std::invalid_argument(fmt::format("delay split: sample time = {:g} s must be finite and > 0", T));
  if (!std::isfinite(delay_s) || delay_s < 0.0)
    throw std::invalid_argument(fmt::format("transport delay = {:g} s: must be finite and >= 0", delay_s));
  const double steps = delay_s / T;
  double whole = std::floor(steps);
  double fraction = steps - whole;
  if (fraction > 1.0 - kWholeSampleSnap) {
    whole += 1.0;
    fraction = 0.0;
  } else if (fraction < kWholeSampleSnap) {
    fraction = 0.0;
  }
  return {static_cast<int>(whole), fraction};
}

DelayedZeroOrderHold::DelayedZeroOrderHold(const lti::TransferFunction& actuator, double delay_s, double T)
    : sample_time_s_(T), split_(SplitDelay(delay_s, T)) {
  if (actuator.is_discrete()) throw std::invalid_argument("delayed ZOH: the actuator must be a continuous transfer function");
  const int n = actuator.den().degree();
  if (n < 1) throw std::invalid_argument("delayed ZOH: the actuator's denominator must have degree >= 1");
  if (actuator.num().degree() > n)
    throw std::invalid_argument(fmt::format("delayed ZOH: the actuator is improper (numerator degree {} > denominator degree {})",
                                            actuator.num().degree(), n));
  actuator_ = actuator.Normalized();
  poles_ = actuator_.Poles();
  // Any finite pole: the discretisation is exact for unstable poles too (their images e^{pT} lie
  // outside the unit circle, and the loop's Schur test counts them). A loop file refuses an
  // unstable nominal actuator, but a box may hold unstable plants, which Monte Carlo must count as
  // samples, not fail on.
  for (const auto& p : poles_)
    if (!(std::isfinite(p.real()) && std::isfinite(p.imag())))
      throw std::invalid_argument(fmt::format("delayed ZOH: the actuator has the non-finite pole {:g}{:+g}j", p.real(), p.imag()));
  const lti::Polynomial& den = actuator_.den();
  time_scale_ = den[0] != 0.0 ? std::pow(std::abs(den[0]), 1.0 / n) : 1.0;
  const double k = time_scale_;
  const Eigen::VectorXd d = ScaledAscending(den, n, k);  // monic: d[n] = 1
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 1, n + 1);
  for (int i = 0; i + 1 < n; ++i) m(i, i + 1) = 1.0;
  for (int i = 0; i < n; ++i) m(n - 1, i) = -d[i];
  m(n - 1, n) = 1.0;  // B = e_n
  const double f = split_.fraction;
  const Eigen::MatrixXd e0 = (m * (k * T * (1.0 - f))).exp();
  const Eigen::MatrixXd phi0 = e0.topLeftCorner(n, n);
  gamma0_ = e0.topRightCorner(n, 1);
  if (f > 0.0) {
    const Eigen::MatrixXd e1 = (m * (k * T * f)).exp();
    phi_ = phi0 * e1.topLeftCorner(n, n);
    gamma1_ = phi0 * e1.topRightCorner(n, 1);
  } else {
    phi_ = (m * (k * T)).exp().topLeftCorner(n, n);
    gamma1_ = Eigen::VectorXd::Zero(n);
  }
}

void DelayedZeroOrderHold::Output(const lti::Polynomial& numerator, Eigen::RowVectorXd* c, double* d) const {
  const int n = actuator_.den().degree();
  if (numerator.degree() > n)
    throw std::invalid_argument(fmt::format("delayed ZOH: output numerator of degree {} over a denominator of degree {} is improper",
                                            numerator.degree(), n));
  const Eigen::VectorXd p = ScaledAscending(numerator, n, time_scale_);
  const Eigen::VectorXd q = ScaledAscending(actuator_.den(), n, time_scale_);
  *d = p[n];
  c->resize(n);
  for (int i = 0; i < n; ++i) (*c)[i] = p[i] - *d * q[i];
}

int DelayedZeroOrderHold::DenominatorShift(const lti::Polynomial& numerator) const {
  Eigen::RowVectorXd c;
  double d = 0.0;
  Output(numerator, &c, &d);
  return split_.fraction == 0.0 && d == 0.0 ? split_.whole_steps : split_.whole_steps + 1;
}

lti::TransferFunction DelayedZeroOrderHold::Discretize(const lti::Polynomial& numerator) const {
  Eigen::RowVectorXd c;
  double d = 0.0;
  Output(numerator, &c, &d);
  const int n = static_cast<int>(phi_.rows());
  const double T = sample_time_s_;
  std::vector<std::complex<double>> zpoles;
  for (const auto& p : poles_) zpoles.push_back(std::exp(p * T));
  const lti::Polynomial pz = lti::Polynomial::FromRoots(zpoles);  // monic, degree n
  const std::vector<double> pd = pz.Descending();                  // pd[0] = 1
  const int shift = DenominatorShift(numerator);
  // R(z) = N(z) / P(z) expanded in z^-1: r_j is the coefficient of z^-j.
  std::vector<double> r(n + 1, 0.0);
  std::vector<double> num;
  if (shift == split_.whole_steps) {
    // Classical ZOH times z^-m: sum_{j>=1} C Phi^{j-1} Gamma0 z^-j, numerator of degree n - 1.
    Eigen::VectorXd v = gamma0_;
    for (int j = 0; j < n; ++j) {
      r[j] = c.dot(v);
      v = phi_ * v;
    }
    num.resize(n);
    for (int i = 0; i < n; ++i)
      for (int l = 0; l <= i; ++l) num[i] += pd[l] * r[i - l];
  } else {
    // z C (zI - Phi)^-1 Gamma0 + C (zI - Phi)^-1 Gamma1 + D: r_0 = C Gamma0 + D, r_j = C Phi^j Gamma0 + C Phi^{j-1} Gamma1.
    Eigen::VectorXd v0 = gamma0_, v1 = gamma1_;
    r[0] = c.dot(v0) + d;
    for (int j = 1; j <= n; ++j) {
      v0 = phi_ * v0;
      r[j] = c.dot(v0) + c.dot(v1);
      v1 = phi_ * v1;
    }
    num.resize(n + 1);
    for (int i = 0; i <= n; ++i)
      for (int l = 0; l <= i; ++l) num[i] += pd[l] * r[i - l];
  }
  lti::Polynomial zshift{1.0};
  for (int i = 0; i < shift; ++i) zshift = zshift * lti::Polynomial{0.0, 1.0};
  return lti::TransferFunction(lti::Polynomial::FromDescending(num), pz * zshift, T);
}

}  // namespace rths::stability
