#include "stability/loop_sampled_data.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "model/interface_receptance.hpp"
#include "stability/delayed_zero_order_hold.hpp"
#include "stability/sampled_data_detail.hpp"

namespace rths::stability {

namespace {

using detail::Image;
using detail::WImage;

const lti::Polynomial kZ{0.0, 1.0};

lti::Polynomial Power(const lti::Polynomial& p, int n) {
  lti::Polynomial out{1.0};
  for (int i = 0; i < n; ++i) out = out * p;
  return out;
}

WImage PowerImage(const WImage& p, int n) {
  WImage out{lti::Polynomial{1.0}, 0};
  for (int i = 0; i < n; ++i) out = out * p;
  return out;
}

// The force per unit command (z domain and w images of its numerator and denominator).
struct ForcePath {
  lti::TransferFunction actuator_zoh;  // x_m per unit command
  lti::TransferFunction force;         // f per unit command and unit scale
  lti::TransferFunction specimen;      // f per unit x_m (reconstructed), or 1 (measured)
  WImage num_w, den_w;
};

// The ZOH of P(s)/den(s) e^{-s tau} with its w images: the denominator z^shift prod (z - e^{p T}).
void ZohImages(const DelayedZeroOrderHold& zoh, const lti::Polynomial& numerator, lti::TransferFunction* tf, WImage* num_w, WImage* den_w) {
  *tf = zoh.Discretize(numerator);
  *num_w = Image(tf->num());
  *den_w = PowerImage(Image(kZ), zoh.DenominatorShift(numerator)) * detail::DiscretePolesImage(zoh.poles(), zoh.sample_time_s());
}

// `force_polynomial` is the specimen's Z(s) per unit scale; `reconstructed` its discrete filter
// (with w images) for the reconstructed convention.
ForcePath MakeForcePath(const DelayedZeroOrderHold& zoh, const lti::Polynomial& force_polynomial, const std::string& convention,
                        const lti::TransferFunction& reconstructed, const WImage& reconstructed_num_w, const WImage& reconstructed_den_w) {
  ForcePath out;
  WImage gn, gd;
  ZohImages(zoh, zoh.actuator().num(), &out.actuator_zoh, &gn, &gd);
  const double T = zoh.sample_time_s();
  if (convention == "reconstructed") {
    out.specimen = reconstructed;
    out.force = out.actuator_zoh * reconstructed;
    out.num_w = gn * reconstructed_num_w;
    out.den_w = gd * reconstructed_den_w;
    return out;
  }
  if (convention != "measured")
    throw std::invalid_argument("[sampled_data] specimen_force = \"" + convention + "\": must be \"reconstructed\" or \"measured\"");
  const lti::Polynomial p = zoh.actuator().num() * force_polynomial;
  const int relative_degree = zoh.actuator().den().degree() - zoh.actuator().num().degree();
  if (p.degree() > zoh.actuator().den().degree())
    throw std::invalid_argument(fmt::format(
        "[sampled_data] specimen_force = \"measured\": the actuator's relative degree {} is below the specimen impedance's degree {}, so "
        "the physical force holds impulses at the command steps and no load cell samples it; use \"reconstructed\"",
        relative_degree, force_polynomial.degree()));
  out.specimen = lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  ZohImages(zoh, p, &out.force, &out.num_w, &out.den_w);
  return out;
}

lti::TransferFunction CompensatorOrUnit(const std::optional<lti::TransferFunction>& compensator, double T) {
  if (!compensator) return lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  if (!compensator->is_discrete() || std::abs(compensator->sample_time_s() - T) > 1e-12 * T)
    throw std::invalid_argument(fmt::format("sampled-data margin: the compensator must be discrete with sample time {:g} s (got {:g} s)", T,
                                            compensator->sample_time_s()));
  return *compensator;
}

Eigen::MatrixXd Without(const Eigen::MatrixXd& m, int i) {
  const Eigen::Index n = m.rows();
  Eigen::MatrixXd out(n - 1, n - 1);
  for (Eigen::Index r = 0, rr = 0; r < n; ++r) {
    if (r == i) continue;
    for (Eigen::Index c = 0, cc = 0; c < n; ++c)
      if (c != i) out(rr, cc++) = m(r, c);
    ++rr;
  }
  return out;
}

// chi = z^d q dens + scale (z zn) nums, with q = q0 - scale qp (SDOF) or fixed (MDOF, qp = 0).
void Assemble(int d, const lti::Polynomial& zn, const lti::Polynomial& q0, const lti::Polynomial& qp, const lti::Polynomial& dens,
              const lti::Polynomial& nums, const WImage& zn_w, const WImage& q0_w, const WImage& qp_w, const WImage& dens_w,
              const WImage& nums_w, SampledDataLoop* loop) {
  const lti::Polynomial zd = Power(kZ, d);
  loop->a = zd * q0 * dens;
  loop->b = kZ * zn * nums - zd * qp * dens;
  const WImage zd_w = PowerImage(Image(kZ), d);
  const WImage a_term = zd_w * q0_w * dens_w, b_loss = zd_w * qp_w * dens_w, b_loop = Image(kZ) * zn_w * nums_w;
  const int n = std::max({a_term.n, b_loss.n, b_loop.n});
  loop->a_w = a_term.Padded(n);
  loop->b_w = b_loop.Padded(n) - b_loss.Padded(n);
}

}  // namespace

void LoopSampledDataOptions::Validate() const {
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("LoopSampledDataOptions::sample_rate_hz = {:g} must be finite and > 0", sample_rate_hz));
  if (conventions.computation_delay_steps < 0)
    throw std::invalid_argument(fmt::format("[sampled_data] computation_delay_steps = {}: must be >= 0", conventions.computation_delay_steps));
  if (conventions.specimen_force != "reconstructed" && conventions.specimen_force != "measured")
    throw std::invalid_argument("[sampled_data] specimen_force = \"" + conventions.specimen_force + "\": must be \"reconstructed\" or \"measured\"");
}

std::string DescribeConventions(const model::SampledDataConventions& c) {
  const std::string delay = c.computation_delay_steps == 0
                                ? "the command for sample k+1 is computed from the force measured at sample k"
                                : fmt::format("the command for sample k+1 is computed from the force measured at sample k-{}",
                                              c.computation_delay_steps);
  const std::string force = c.specimen_force == "measured"
                                ? "the specimen force is the physical force Z_e(s) x_m(t) sampled as a load cell would"
                                : "the specimen force is reconstructed from backward differences of the achieved displacement";
  return delay + "; " + force;
}

SampledDataLoop BuildSdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                         model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options) {
  options.Validate();
  structure.Validate();
  const double T = 1.0 / options.sample_rate_hz;
  SampledDataLoop loop;
  loop.sample_time_s = T;
  loop.scheme = model::to_string(options.scheme);
  loop.compensator = CompensatorOrUnit(compensator, T);
  const DelayedZeroOrderHold zoh(actuator, delay_s, T);
  const lti::TransferFunction filter = model::SpecimenForceFilter::UnitRatioTransferFunction(structure, term, T);
  const ForcePath path = MakeForcePath(zoh, model::SpecimenPolynomial(structure, term), options.conventions.specimen_force, filter,
                                       Image(filter.num()), Image(filter.den()));
  loop.servo_zoh = path.actuator_zoh;
  loop.specimen_force = path.specimen;
  lti::Polynomial zn, q0, qp;
  model::SubstructureIntegrator::AffineParts(structure, term, options.scheme, T, &zn, &q0, &qp);
  loop.substructure = lti::TransferFunction(zn, q0, T);
  WImage zw, q0w, q1w;
  detail::SubstructureImages(model::NumericalSubstructureCoefficients(structure, term, 0.0), options.scheme, T, &zw, &q0w);
  detail::SubstructureImages(model::NumericalSubstructureCoefficients(structure, term, 1.0), options.scheme, T, &zw, &q1w);
  const WImage qpw{q0w.p - q1w.p, q0w.n};
  const lti::TransferFunction& c = loop.compensator;
  Assemble(options.conventions.computation_delay_steps, zn, q0, qp, c.den() * path.force.den(), c.num() * path.force.num(), zw, q0w, qpw,
           Image(c.den()) * path.den_w, Image(c.num()) * path.num_w, &loop);
  return loop;
}

SampledDataLoop BuildMdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                         const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options) {
  options.Validate();
  if (options.scheme != model::IntegrationScheme::kCentralDifference)
    throw std::invalid_argument("sampled-data margin of an MDOF loop: the integrator must be central_difference (got " +
                                model::to_string(options.scheme) + ")");
  const double T = 1.0 / options.sample_rate_hz;
  SampledDataLoop loop;
  loop.sample_time_s = T;
  loop.scheme = model::to_string(options.scheme);
  loop.compensator = CompensatorOrUnit(compensator, T);
  const int i = structure.interface_dof;
  Eigen::MatrixXd m = structure.mass, c = structure.damping, k = structure.stiffness;
  m(i, i) -= impedance[2];
  c(i, i) -= impedance[1];
  k(i, i) -= impedance[0];
  // Q(z) = (M/T^2 + C/2T) z^2 + (K - 2M/T^2) z + (M/T^2 - C/2T); (1-w)^2 Q = (4M/T^2 - K) w^2 + (2C/T) w + K.
  const auto det_z = [&](const Eigen::MatrixXd& mm, const Eigen::MatrixXd& cc, const Eigen::MatrixXd& kk) {
    return model::QuadraticMatrixDeterminant(mm / (T * T) + cc / (2.0 * T), kk - 2.0 * mm / (T * T), mm / (T * T) - cc / (2.0 * T));
  };
  const auto det_w = [&](const Eigen::MatrixXd& mm, const Eigen::MatrixXd& cc, const Eigen::MatrixXd& kk) {
    return model::QuadraticMatrixDeterminant(4.0 * mm / (T * T) - kk, 2.0 * cc / T, kk);
  };
  const int n = static_cast<int>(m.rows());
  const lti::Polynomial q = det_z(m, c, k);
  const lti::Polynomial minor = det_z(Without(m, i), Without(c, i), Without(k, i));
  const WImage q_w{det_w(m, c, k), 2 * n};
  const WImage minor_w{det_w(Without(m, i), Without(c, i), Without(k, i)), 2 * (n - 1)};
  const lti::Polynomial zn = kZ * minor;
  const WImage zn_w = Image(kZ) * minor_w;
  loop.substructure = lti::TransferFunction(zn, q, T);
  // Reconstructed: k + c (z-1)/(T z) + m (z-1)^2/(T^2 z^2) = [k T^2 z^2 + c T z (z-1) + m (z-1)^2] / (T^2 z^2).
  const double ke = impedance[0], ce = impedance[1], me = impedance[2];
  const lti::Polynomial zm1{-1.0, 1.0}, wp1{1.0, 1.0}, w{0.0, 1.0};
  const lti::TransferFunction filter(kZ * kZ * (ke * T * T) + kZ * zm1 * (ce * T) + zm1 * zm1 * me, kZ * kZ * (T * T), T);
  const WImage filter_num_w{wp1 * wp1 * (ke * T * T) + w * wp1 * (2.0 * ce * T) + w * w * (4.0 * me), 2};
  const WImage filter_den_w{wp1 * wp1 * (T * T), 2};
  const DelayedZeroOrderHold zoh(actuator, delay_s, T);
  const ForcePath path = MakeForcePath(zoh, impedance, options.conventions.specimen_force, filter, filter_num_w, filter_den_w);
  loop.servo_zoh = path.actuator_zoh;
  loop.specimen_force = path.specimen;
  const lti::TransferFunction& cz = loop.compensator;
  Assemble(options.conventions.computation_delay_steps, zn, q, lti::Polynomial{}, cz.den() * path.force.den(), cz.num() * path.force.num(),
           zn_w, q_w, WImage{lti::Polynomial{}, q_w.n}, Image(cz.den()) * path.den_w, Image(cz.num()) * path.num_w, &loop);
  return loop;
}

SampledDataMargin ComputeSampledDataScaleMargin(const SampledDataLoop& loop, double scale_max) {
  if (!std::isfinite(scale_max) || !(scale_max > 0.0))
    throw std::invalid_argument(fmt::format("sampled-data scale margin: scale_max = {:g} must be finite and > 0", scale_max));
  SampledDataLoop scaled = loop;
  scaled.b = loop.b * scale_max;
  scaled.b_w = loop.b_w * scale_max;
  SampledDataMargin m = ComputeSampledDataMargin(scaled);
  m.ratio *= scale_max;
  return m;
}

}  // namespace rths::stability
