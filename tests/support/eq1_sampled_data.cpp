#include "support/eq1_sampled_data.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <fmt/format.h>

#include "stability/sampled_data_detail.hpp"

namespace rths::stability {

using detail::DiscretePolesImage;
using detail::Image;
using detail::SubstructureImages;
using detail::WImage;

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
