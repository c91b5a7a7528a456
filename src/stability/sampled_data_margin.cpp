#include "stability/sampled_data_margin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <fmt/format.h>

#include "lti/check.hpp"
#include "lti/stability_tests.hpp"
#include "stability/sampled_data_detail.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

namespace detail {

// (1 - w)^n p((1 + w)/(1 - w)): the unit circle of z onto the imaginary axis of w.
lti::Polynomial BilinearToW(const lti::Polynomial& p, int n) {
  const lti::Polynomial plus{1.0, 1.0}, minus{1.0, -1.0};
  lti::Polynomial out;
  for (int k = 0; k <= p.degree(); ++k) {
    lti::Polynomial term{p[k]};
    for (int i = 0; i < k; ++i) term = term * plus;
    for (int i = k; i < n; ++i) term = term * minus;
    out = out + term;
  }
  return out;
}

WImage Image(const lti::Polynomial& p) { return {BilinearToW(p, std::max(0, p.degree())), std::max(0, p.degree())}; }

// prod (z - exp(p_i T)) in w, each factor (1 - r) + (1 + r) w with 1 - r = -expm1(p_i T)
// computed without cancellation; conjugate pairs combined into real quadratics.
WImage DiscretePolesImage(const std::vector<std::complex<double>>& poles, double T) {
  WImage out{lti::Polynomial{1.0}, 0};
  for (const auto& s : poles) {
    if (s.imag() < 0.0) continue;
    const double x = s.real() * T, y = s.imag() * T;
    // e^{x + iy} - 1 = expm1(x) cos y - 2 sin^2(y/2) + i e^x sin y
    const std::complex<double> em1(std::expm1(x) * std::cos(y) - 2.0 * std::sin(0.5 * y) * std::sin(0.5 * y), std::exp(x) * std::sin(y));
    const std::complex<double> one_minus_r = -em1, one_plus_r = 2.0 + em1;
    if (s.imag() == 0.0) {
      out = out * WImage{lti::Polynomial{one_minus_r.real(), one_plus_r.real()}, 1};
    } else {
      out = out * WImage{lti::Polynomial{std::norm(one_minus_r), 2.0 * std::real(one_minus_r * std::conj(one_plus_r)), std::norm(one_plus_r)}, 2};
    }
  }
  return out;
}

// The substructure's Z and Q in w, from (M, C, K) directly (see SubstructureIntegrator::TransferFunction).
void SubstructureImages(const model::SubstructureCoefficients& c, model::IntegrationScheme scheme, double dt, WImage* z, WImage* q) {
  switch (scheme) {
    case model::IntegrationScheme::kCentralDifference:
      // z -> (1 + w); M (z-1)^2/dt^2 + C (z^2-1)/(2 dt) + K z -> 4M w^2/dt^2 + 2C w/dt + K (1 - w^2)
      *z = {lti::Polynomial{1.0, 1.0}, 1};
      *q = {lti::Polynomial{c.stiffness, 2.0 * c.damping / dt, 4.0 * c.mass / (dt * dt) - c.stiffness}, 2};
      return;
    case model::IntegrationScheme::kNewmarkAverageAcceleration:
      // (z+1)^2 -> 4; z [4M (z-1)^2/dt^2 + 2C (z^2-1)/dt + K (z+1)^2] -> 4 (1 + w) [4M w^2/dt^2 + 2C w/dt + K]
      *z = {lti::Polynomial{4.0}, 2};
      *q = {lti::Polynomial{1.0, 1.0} * lti::Polynomial{4.0 * c.stiffness, 8.0 * c.damping / dt, 16.0 * c.mass / (dt * dt)}, 3};
      return;
  }
}

}  // namespace detail

using detail::WImage;
using detail::Image;
using detail::DiscretePolesImage;
using detail::SubstructureImages;

lti::TransferFunction ZeroOrderHoldDiscretization(const model::ServoModel& servo, double T) {
  if (!std::isfinite(T) || !(T > 0.0))
    throw std::invalid_argument(fmt::format("ZOH discretisation: sample time = {:g} s must be finite and > 0", T));
  // Time scaled by k = a0^(1/4): the scaled coefficients are of order one.
  const double k = servo.FrequencyScale();
  const auto& a = servo.coefficients();  // a3, a2, a1, a0
  const double a3 = a[0] / k, a2 = a[1] / (k * k), a1 = a[2] / (k * k * k), a0 = a[3] / (k * k * k * k);
  Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
  m(0, 1) = m(1, 2) = m(2, 3) = 1.0;
  m(3, 0) = -a0;
  m(3, 1) = -a1;
  m(3, 2) = -a2;
  m(3, 3) = -a3;
  m(3, 4) = 1.0;  // B
  const Eigen::Matrix<double, 5, 5> e = (m * (k * T)).exp();
  const Eigen::Matrix4d ad = e.topLeftCorner<4, 4>();
  const Eigen::Vector4d bd = e.topRightCorner<4, 1>();
  Eigen::RowVector4d c = Eigen::RowVector4d::Zero();
  c(0) = a0;
  std::vector<std::complex<double>> poles;
  for (const auto& p : servo.Poles()) poles.push_back(std::exp(p * T));
  const lti::Polynomial den = lti::Polynomial::FromRoots(poles);  // monic, degree 4
  // Markov parameters h_j = C Ad^(j-1) Bd; num = polynomial part of den(z) * sum h_j z^-j.
  std::array<double, 4> h{};
  Eigen::Vector4d v = bd;
  for (int j = 0; j < 4; ++j) {
    h[j] = c * v;
    v = ad * v;
  }
  const double d1 = den[3], d2 = den[2], d3 = den[1];
  const std::vector<double> num{h[0], h[1] + d1 * h[0], h[2] + d1 * h[1] + d2 * h[0], h[3] + d1 * h[2] + d2 * h[1] + d3 * h[0]};
  return lti::TransferFunction(lti::Polynomial::FromDescending(num), den, T);
}

void SampledDataOptions::Validate() const {
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("SampledDataOptions::sample_rate_hz = {:g} must be finite and > 0", sample_rate_hz));
}

SampledDataLoop BuildSampledDataLoop(const model::Structure& structure, model::SpecimenTerm term, const model::ServoModel& servo,
                                     const std::optional<lti::TransferFunction>& compensator, const SampledDataOptions& options) {
  options.Validate();
  structure.Validate();
  servo.RequireStable();
  SampledDataLoop loop;
  const double T = 1.0 / options.sample_rate_hz;
  loop.sample_time_s = T;
  loop.scheme = model::to_string(options.scheme);
  if (compensator) {
    if (!compensator->is_discrete() || std::abs(compensator->sample_time_s() - T) > 1e-12 * T)
      throw std::invalid_argument(fmt::format("sampled-data margin: the compensator must be discrete with sample time {:g} s (got {:g} s)",
                                              T, compensator->sample_time_s()));
    loop.compensator = *compensator;
  } else {
    loop.compensator = lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  }
  loop.servo_zoh = ZeroOrderHoldDiscretization(servo, T);
  lti::Polynomial z_num, q0, qp;
  model::SubstructureIntegrator::AffineParts(structure, term, options.scheme, T, &z_num, &q0, &qp);
  loop.substructure = lti::TransferFunction(z_num, q0, T);
  loop.specimen_force = model::SpecimenForceFilter::UnitRatioTransferFunction(structure, term, T);
  const lti::Polynomial shift{0.0, 1.0};
  const lti::Polynomial dens = loop.compensator.den() * loop.servo_zoh.den() * loop.specimen_force.den();
  const lti::Polynomial nums = loop.compensator.num() * loop.servo_zoh.num() * loop.specimen_force.num();
  loop.a = q0 * dens;
  loop.b = shift * z_num * nums - qp * dens;
  // The same in w, factor by factor.
  WImage zw, q0w, q1w;
  SubstructureImages(model::NumericalSubstructureCoefficients(structure, term, 0.0), options.scheme, T, &zw, &q0w);
  SubstructureImages(model::NumericalSubstructureCoefficients(structure, term, 1.0), options.scheme, T, &zw, &q1w);
  const WImage qpw{q0w.p - q1w.p, q0w.n};  // Q(p) = Q0 - p (Q0 - Q(1))
  const WImage dens_w = Image(loop.compensator.den()) * DiscretePolesImage(servo.Poles(), T) * Image(loop.specimen_force.den());
  const WImage nums_w = Image(loop.compensator.num()) * Image(loop.servo_zoh.num()) * Image(loop.specimen_force.num());
  const WImage a_term = q0w * dens_w, b_loss = qpw * dens_w, b_loop = Image(shift) * zw * nums_w;
  const int n = std::max({a_term.n, b_loss.n, b_loop.n});
  loop.a_w = a_term.Padded(n);
  loop.b_w = b_loop.Padded(n) - b_loss.Padded(n);
  return loop;
}

SampledDataMargin ComputeSampledDataMargin(const SampledDataLoop& loop) {
  SampledDataMargin out;
  out.sample_rate_hz = 1.0 / loop.sample_time_s;
  out.scheme = loop.scheme;
  model::AffineLoop w;
  w.a = loop.a_w;
  w.b = loop.b_w;
  w.loop_num = w.b;  // not used by the nominal margin
  const double scale = std::pow(std::abs(w.a[0] / w.a.leading()), 1.0 / std::max(1, w.a.degree()));
  w.frequency_scale = std::isfinite(scale) && scale > 0.0 ? scale : 1.0;
  const NominalMargin m = ComputeNominalMargin(w);
  out.status = m.status;
  out.ratio = m.ratio;
  out.limited = m.limited;
  out.crossing_frequency_hz = m.limited ? 2.0 * std::atan(2.0 * kPi * m.crossing_frequency_hz) / (2.0 * kPi * loop.sample_time_s) : kNaN;
  if (m.status == MarginStatus::kUnstableAtZero) return out;
  // A root through z = -1 is a degree change of the w polynomial, which the w-plane crossing
  // does not list: check it separately.
  const int n = std::max(w.a.degree(), w.b.degree());
  const double a_inf = w.a[n], b_inf = w.b[n];
  auto stable = [&](double p) { return lti::IsHurwitz((w.a + w.b * p).ScaledVariable(w.frequency_scale)); };
  if (b_inf != 0.0) {
    const double p = -a_inf / b_inf;
    const double after = p + std::max(1e-9, 1e-6 * p);
    if (p > 0.0 && p < out.ratio && !stable(after) && stable(p * (1.0 - 1e-6))) {
      out.ratio = p;
      out.limited = true;
      out.crossing_frequency_hz = 0.5 / loop.sample_time_s;
      out.status = MarginStatus::kOk;
    }
  }
  return out;
}

SampledDataMargin ComputeSampledDataMargin(const model::Structure& structure, model::SpecimenTerm term, const model::ServoModel& servo,
                                           const std::optional<lti::TransferFunction>& compensator, const SampledDataOptions& options) {
  return ComputeSampledDataMargin(BuildSampledDataLoop(structure, term, servo, compensator, options));
}

SampledDataComparison CompareWithSampledData(const Eq1MarginCurve& curve, const model::ServoModel& servo,
                                             const std::optional<lti::TransferFunction>& discrete_compensator,
                                             const SampledDataOptions& options) {
  SampledDataComparison out;
  out.sample_rate_hz = options.sample_rate_hz;
  out.scheme = model::to_string(options.scheme);
  for (const auto& point : curve.points) {
    SampledDataComparisonRow row;
    row.fn_hz = point.fn_hz;
    row.tustin = point.nominal.ratio;
    row.sampled = ComputeSampledDataMargin(model::Structure{point.fn_hz, curve.damping_ratio}, curve.term, servo,
                                           discrete_compensator, options);
    row.relative_difference = RelativeDisagreement(row.sampled.ratio, row.tustin);
    row.disagrees = row.relative_difference > kSampledDataDisagreementFlag;
    out.rows.push_back(row);
  }
  return out;
}

std::string SampledDataComparison::FullReport() const {
  std::string s = fmt::format("sampled-data nominal margin (z-domain: ZOH servo at {:g} Hz, exact C(z), {} substructure)\n",
                              sample_rate_hz, scheme == "central_difference" ? "central-difference" : "Newmark average-acceleration");
  s += fmt::format("{:>9}  {:>8}  {:>12}  {:>10}  {:>14}\n", "fn [Hz]", "tustin", "sampled_data", "diff [%]", "crossing [Hz]");
  for (const auto& r : rows)
    s += fmt::format("{:>9.3f}  {:>8.4f}  {:>12.4f}  {:>10.2f}  {:>14}{}\n", r.fn_hz, r.tustin, r.sampled.ratio, 100.0 * r.relative_difference,
                     std::isfinite(r.sampled.crossing_frequency_hz) ? fmt::format("{:.3f}", r.sampled.crossing_frequency_hz) : "-",
                     r.disagrees ? "  > 5 %" : "");
  return s;
}

}  // namespace rths::stability
