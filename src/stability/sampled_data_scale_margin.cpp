#include "stability/sampled_data_scale_margin.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"
#include "model/interface_receptance.hpp"
#include "stability/delayed_zero_order_hold.hpp"
#include "stability/sampled_data_detail.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using detail::Image;
using detail::WImage;

using lti::kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
const lti::Polynomial kZ{0.0, 1.0};

double FrequencyScaleOf(const lti::Polynomial& p) {
  const int n = p.degree();
  if (n <= 0 || p[0] == 0.0) return 1.0;
  const double k = std::pow(std::abs(p[0] / p.leading()), 1.0 / n);
  return std::isfinite(k) && k > 0.0 ? k : 1.0;
}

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
// The force path's denominator is z^shift den_core.
struct ForcePath {
  lti::TransferFunction actuator_zoh;  // x_m per unit command
  lti::TransferFunction force;         // f per unit command and unit scale
  lti::TransferFunction specimen;      // f per unit x_m (reconstructed), or 1 (measured)
  int shift = 0;
  lti::Polynomial den_core;
  WImage num_w, den_core_w;
};

// p / z^k for a p whose k lowest coefficients are exact zeros.
lti::Polynomial DropLowPowers(const lti::Polynomial& p, int k) {
  std::vector<double> a;
  for (int i = k; i <= p.degree(); ++i) a.push_back(p[i]);
  return lti::Polynomial::FromAscending(a);
}

// The ZOH of P(s)/den(s) e^{-s tau} with its w images: the denominator z^shift prod (z - e^{p T}).
void ZohImages(const DelayedZeroOrderHold& zoh, const lti::Polynomial& numerator, lti::TransferFunction* tf, int* shift,
               lti::Polynomial* den_core, WImage* num_w, WImage* den_core_w) {
  *tf = zoh.Discretize(numerator);
  *shift = zoh.DenominatorShift(numerator);
  *den_core = DropLowPowers(tf->den(), *shift);
  *num_w = Image(tf->num());
  *den_core_w = detail::DiscretePolesImage(zoh.poles(), zoh.sample_time_s());
}

// `force_polynomial` is the specimen's Z(s) per unit scale; `reconstructed` its discrete filter
// (with w images) for the reconstructed convention.
// The discrete closed tracking loop around the plant's ZOH G_z = N / (z^shift core) (w images gn,
// gd of N and of core): T = N_ff N_fb N / (D_ff (D_fb z^shift core + N_fb N)), its denominator
// whole (shift 0). The w image of the denominator is formed in w, as a sum of the two products'
// images, so it keeps the precision of the poles' images.
void CloseTrackingLoop(const model::ControllerDescription& controller, double T, lti::TransferFunction* g, int* shift, lti::Polynomial* den_core,
                       WImage* gn, WImage* gd) {
  const lti::TransferFunction fb = controller.Discrete(controller.feedback), ff = controller.Discrete(controller.feedforward);
  if (std::abs(fb.sample_time_s() - T) > 1e-12 * T)
    throw std::invalid_argument(fmt::format("[controller] sample_rate_hz = {:g} Hz differs from the sampled-data loop's rate {:g} Hz",
                                            1.0 / fb.sample_time_s(), 1.0 / T));
  const WImage zs_w = PowerImage(WImage{lti::Polynomial{1.0, 1.0}, 1}, *shift);
  lti::Polynomial num = ff.num() * g->num(), den;
  WImage num_w = Image(ff.num()) * *gn, den_w;
  if (controller.feedback) {
    num = num * fb.num();
    num_w = num_w * Image(fb.num());
    den = ff.den() * (fb.den() * g->den() + fb.num() * g->num());
    const WImage loop_den = Image(fb.den()) * zs_w * *gd, loop_num = Image(fb.num()) * *gn;
    const int n = std::max(loop_den.n, loop_num.n);
    den_w = Image(ff.den()) * WImage{loop_den.Padded(n) + loop_num.Padded(n), n};
  } else {
    den = ff.den() * g->den();
    den_w = Image(ff.den()) * zs_w * *gd;
  }
  *g = lti::TransferFunction(num, den, T);
  *shift = 0;
  *den_core = den;
  *gn = num_w;
  *gd = den_w;
}

ForcePath MakeForcePath(const DelayedZeroOrderHold& zoh, const lti::Polynomial& force_polynomial, const std::string& convention,
                        const lti::TransferFunction& reconstructed, const WImage& reconstructed_num_w, const WImage& reconstructed_den_w,
                        const std::optional<model::ControllerDescription>& controller) {
  ForcePath out;
  WImage gn, gd;
  ZohImages(zoh, zoh.actuator().num(), &out.actuator_zoh, &out.shift, &out.den_core, &gn, &gd);
  const double T = zoh.sample_time_s();
  const int plant_shift = out.shift;  // G_zoh = N_g / (z^plant_shift core)
  if (controller) CloseTrackingLoop(*controller, T, &out.actuator_zoh, &out.shift, &out.den_core, &gn, &gd);
  if (convention == "reconstructed") {
    out.specimen = reconstructed;
    out.force = out.actuator_zoh * reconstructed;
    out.den_core = out.den_core * reconstructed.den();
    out.num_w = gn * reconstructed_num_w;
    out.den_core_w = gd * reconstructed_den_w;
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
  if (!controller) {
    ZohImages(zoh, p, &out.force, &out.shift, &out.den_core, &out.num_w, &out.den_core_w);
    return out;
  }
  // The load cell's force F_zoh = N_f / (z^sf core) per unit plant input u, and u per unit command
  // U/Y = C_ff C_fb / (1 + C_fb G_zoh) = N_ff N_fb z^sg core / D (D the closed tracking loop's
  // denominator, out.den_core and its image gd after CloseTrackingLoop; the core is the same
  // det(zI - Phi) in both): f per unit command N_f N_ff N_fb z^sg / (z^sf D). Without feedback,
  // U/Y = C_ff: N_f N_ff / (z^sf core D_ff).
  lti::TransferFunction f;
  int force_shift = 0;
  lti::Polynomial force_core;
  WImage f_num_w, f_core_w;
  ZohImages(zoh, p, &f, &force_shift, &force_core, &f_num_w, &f_core_w);
  const lti::TransferFunction ff = controller->Discrete(controller->feedforward), fb = controller->Discrete(controller->feedback);
  lti::Polynomial num = f.num() * ff.num();
  WImage num_w = f_num_w * Image(ff.num());
  if (controller->feedback) {
    num = num * fb.num();
    num_w = num_w * Image(fb.num());
    const int lead = std::max(0, plant_shift - force_shift);
    num = num * Power(kZ, lead);
    num_w = num_w * PowerImage(WImage{lti::Polynomial{1.0, 1.0}, 1}, lead);
    out.shift = std::max(0, force_shift - plant_shift);
    out.den_core_w = gd;  // D's image (it holds D_ff)
  } else {
    out.shift = force_shift;
    out.den_core = force_core * ff.den();
    out.den_core_w = f_core_w * Image(ff.den());
  }
  out.num_w = num_w;
  out.force = lti::TransferFunction(num, Power(kZ, out.shift) * out.den_core, T);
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

// chi = z^K [q dens_core + scale (z zn nums) z^-K], q = q0 - scale qp (SDOF) or fixed (MDOF, qp = 0).
void Assemble(int shift, const lti::Polynomial& zn, const lti::Polynomial& q0, const lti::Polynomial& qp, const lti::Polynomial& dens_core,
              const lti::Polynomial& nums, const WImage& zn_w, const WImage& q0_w, const WImage& qp_w, const WImage& dens_core_w,
              const WImage& nums_w, DelayedSampledDataLoop* out) {
  SampledDataLoop& loop = out->full;
  out->shift = shift;
  out->a1 = q0 * dens_core;
  out->b_free = -(qp * dens_core);
  out->b_delayed = kZ * zn * nums;
  const lti::Polynomial zk = Power(kZ, shift);
  loop.a = zk * out->a1;
  loop.b = out->b_delayed + zk * out->b_free;
  const WImage a1 = q0_w * dens_core_w, bf{-(qp_w * dens_core_w).p, q0_w.n + dens_core_w.n}, bd = Image(kZ) * zn_w * nums_w;
  out->a1_w = a1.p;
  out->b_free_w = bf.p;
  out->b_delayed_w = bd.p;
  out->a1_degree = a1.n;
  out->b_delayed_degree = bd.n;
  const WImage zk_w = PowerImage(Image(kZ), shift);
  const WImage a_term = zk_w * a1, b_loss = zk_w * bf;
  const int n = std::max({a_term.n, b_loss.n, bd.n});
  loop.a_w = a_term.Padded(n);
  loop.b_w = bd.Padded(n) + b_loss.Padded(n);
}

}  // namespace

LoopSampledDataOptions SampledDataOptionsOf(const model::LoopDescription& loop, model::IntegrationScheme scheme) {
  LoopSampledDataOptions o;
  o.sample_rate_hz = loop.compensator.sample_rate_hz;
  o.scheme = scheme;
  o.conventions = loop.sampled_data;
  if (loop.controller.present()) o.controller = loop.controller;
  return o;
}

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

DelayedSampledDataLoop BuildSdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                                model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator,
                                                const LoopSampledDataOptions& options) {
  options.Validate();
  structure.Validate();
  const double T = 1.0 / options.sample_rate_hz;
  DelayedSampledDataLoop out;
  SampledDataLoop& loop = out.full;
  loop.sample_time_s = T;
  loop.scheme = model::to_string(options.scheme);
  loop.compensator = CompensatorOrUnit(compensator, T);
  const DelayedZeroOrderHold zoh(actuator, delay_s, T);
  const lti::TransferFunction filter = model::SpecimenForceFilter::UnitRatioTransferFunction(structure, term, T);
  const ForcePath path = MakeForcePath(zoh, model::SpecimenPolynomial(structure, term), options.conventions.specimen_force, filter,
                                       Image(filter.num()), Image(filter.den()), options.controller);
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
  Assemble(options.conventions.computation_delay_steps + path.shift, zn, q0, qp, c.den() * path.den_core, c.num() * path.force.num(), zw, q0w,
           qpw, Image(c.den()) * path.den_core_w, Image(c.num()) * path.num_w, &out);
  return out;
}

DelayedSampledDataLoop BuildMdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                                const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                                const LoopSampledDataOptions& options, const std::optional<lti::Polynomial>& substructure_impedance) {
  options.Validate();
  if (options.scheme != model::IntegrationScheme::kCentralDifference)
    throw std::invalid_argument("sampled-data margin of an MDOF loop: the integrator must be central_difference (got " +
                                model::to_string(options.scheme) + ")");
  const double T = 1.0 / options.sample_rate_hz;
  DelayedSampledDataLoop out;
  SampledDataLoop& loop = out.full;
  loop.sample_time_s = T;
  loop.scheme = model::to_string(options.scheme);
  loop.compensator = CompensatorOrUnit(compensator, T);
  const int i = structure.interface_dof;
  const model::MdofStructure numerical = structure.WithoutSpecimen(substructure_impedance ? *substructure_impedance : impedance);
  const Eigen::MatrixXd &m = numerical.mass, &c = numerical.damping, &k = numerical.stiffness;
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
  const ForcePath path = MakeForcePath(zoh, impedance, options.conventions.specimen_force, filter, filter_num_w, filter_den_w, options.controller);
  loop.servo_zoh = path.actuator_zoh;
  loop.specimen_force = path.specimen;
  const lti::TransferFunction& cz = loop.compensator;
  Assemble(options.conventions.computation_delay_steps + path.shift, zn, q, lti::Polynomial{}, cz.den() * path.den_core,
           cz.num() * path.force.num(), zn_w, q_w, WImage{lti::Polynomial{}, q_w.n}, Image(cz.den()) * path.den_core_w, Image(cz.num()) * path.num_w,
           &out);
  return out;
}

void SampledDataScaleOptions::Validate() const {
  if (!std::isfinite(scale_max) || !(scale_max > 0.0))
    throw std::invalid_argument(fmt::format("SampledDataScaleOptions::scale_max = {:g} must be finite and > 0", scale_max));
  if (exact_shift_max < 0)
    throw std::invalid_argument(fmt::format("SampledDataScaleOptions::exact_shift_max = {} must be >= 0", exact_shift_max));
  if (!(max_phase_step_rad > 0.0 && max_phase_step_rad <= 1.0))
    throw std::invalid_argument(fmt::format("SampledDataScaleOptions::max_phase_step_rad = {:g} must be in (0, 1]", max_phase_step_rad));
}

SampledDataMargin ComputeSampledDataScaleMargin(const DelayedSampledDataLoop& loop, const SampledDataScaleOptions& options) {
  options.Validate();
  const double smax = options.scale_max;
  const double T = loop.full.sample_time_s;
  if (loop.shift <= options.exact_shift_max) {
    SampledDataLoop scaled = loop.full;
    scaled.b = loop.full.b * smax;
    scaled.b_w = loop.full.b_w * smax;
    SampledDataMargin m = ComputeSampledDataMargin(scaled);
    m.ratio *= smax;
    return m;
  }
  SampledDataMargin m;
  m.sample_rate_hz = 1.0 / T;
  m.scheme = loop.full.scheme;
  const double fs = FrequencyScaleOf(loop.a1_w);
  if (!lti::IsHurwitz(loop.a1_w.ScaledVariable(fs))) {
    m.status = MarginStatus::kUnstableAtZero;
    m.crossing_frequency_hz = kNaN;
    return m;
  }
  const int K = loop.shift, q = loop.a1_degree - loop.b_delayed_degree;
  // -A_1 / (B_f + B_d z^-K) on z = e^{j theta}, from the w images at w = j tan(theta/2), all
  // multiplied by (1 - w)^{n_a}: (1 - j v)^q = (1 + v^2)^{q/2} e^{-j q theta/2}.
  auto ratio = [&](double theta) {
    const double v = std::tan(0.5 * theta);
    const std::complex<double> w(0.0, v);
    const std::complex<double> rot = std::polar(std::pow(1.0 + v * v, 0.5 * q), -0.5 * q * theta - K * theta);
    return -loop.a1_w(w) / (loop.b_free_w(w) + loop.b_delayed_w(w) * rot);
  };
  // Features: the w roots of the three images, as angles.
  std::vector<double> features;
  for (const lti::Polynomial* p : {&loop.a1_w, &loop.b_free_w, &loop.b_delayed_w})
    if (p->degree() > 0)
      for (const auto& r : p->Roots()) {
        const double v = std::abs(r.imag()) > 0.0 ? std::abs(r.imag()) : std::abs(r);
        if (v > 0.0 && std::isfinite(v)) features.push_back(2.0 * std::atan(v));
      }
  double lo = kPi;
  for (double f : features) lo = std::min(lo, f);
  const double theta_lo = std::max(1e-4 * lo, 1e-14), theta_hi = kPi * (1.0 - 1e-9);
  std::vector<double> grid;
  const int n_log = 200 * static_cast<int>(std::ceil(std::log10(theta_hi / theta_lo)));
  for (int i = 0; i <= n_log; ++i) grid.push_back(theta_lo * std::pow(theta_hi / theta_lo, static_cast<double>(i) / n_log));
  const double step = options.max_phase_step_rad / std::max(1, K);
  for (double t = step; t < theta_hi; t += step) grid.push_back(t);
  for (double f : features)
    for (int k = -12; k <= 12; ++k) {
      const double t = f * (1.0 + 0.02 * k);
      if (t > theta_lo && t < theta_hi) grid.push_back(t);
    }
  std::sort(grid.begin(), grid.end());
  grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
  std::vector<double> t_pts{grid.front()};
  std::vector<std::complex<double>> r_pts{ratio(grid.front())};
  for (std::size_t i = 1; i < grid.size(); ++i) {
    std::vector<std::pair<double, std::complex<double>>> stack{{grid[i], ratio(grid[i])}};
    while (!stack.empty()) {
      const auto [t1, r1] = stack.back();
      const double t0 = t_pts.back();
      if (std::abs(std::arg(r1 / r_pts.back())) > options.max_phase_step_rad && (t1 - t0) > 1e-12 * t1 && stack.size() < 60) {
        const double mid = 0.5 * (t0 + t1);
        stack.emplace_back(mid, ratio(mid));
        continue;
      }
      t_pts.push_back(t1);
      r_pts.push_back(r1);
      stack.pop_back();
    }
  }
  double best = kInf, best_theta = kNaN;
  auto consider = [&](double lambda, double theta) {
    if (lambda > 0.0 && lambda <= smax && lambda < best) {
      best = lambda;
      best_theta = theta;
    }
  };
  {  // z = 1 (w = 0) and z = -1
    const double b1 = loop.b_free_w[0] + loop.b_delayed_w[0];
    if (b1 != 0.0) consider(-loop.a1_w[0] / b1, 0.0);
    const double bm = loop.b_free(-1.0) + loop.b_delayed(-1.0) * (K % 2 == 0 ? 1.0 : -1.0);
    if (bm != 0.0) consider(-loop.a1(-1.0) / bm, kPi);
  }
  for (std::size_t i = 0; i + 1 < t_pts.size(); ++i) {
    const double i0 = r_pts[i].imag(), i1 = r_pts[i + 1].imag();
    if ((i0 < 0.0) == (i1 < 0.0)) continue;
    if (r_pts[i].real() <= 0.0 && r_pts[i + 1].real() <= 0.0) continue;
    double a = t_pts[i], b = t_pts[i + 1];
    const bool neg0 = i0 < 0.0;
    for (int it = 0; it < 80; ++it) {
      const double mid = 0.5 * (a + b);
      ((ratio(mid).imag() < 0.0) == neg0 ? a : b) = mid;
    }
    const std::complex<double> r = ratio(0.5 * (a + b));
    if (std::abs(r.imag()) <= 1e-6 * std::abs(r)) consider(r.real(), 0.5 * (a + b));
  }
  if (std::isfinite(best)) {
    m.ratio = best;
    m.limited = true;
    m.crossing_frequency_hz = best_theta / (2.0 * kPi * T);
  } else {
    m.ratio = smax;
    m.crossing_frequency_hz = kNaN;
  }
  return m;
}

SampledDataStability TestSampledDataLoop(const DelayedSampledDataLoop& loop, double scale, const SampledDataScaleOptions& options) {
  options.Validate();
  if (!(std::isfinite(scale) && scale >= 0.0)) throw std::invalid_argument(fmt::format("sampled-data test: scale = {:g} must be >= 0", scale));
  SampledDataStability out;
  if (loop.shift > options.exact_shift_max) {
    SampledDataScaleOptions o = options;
    o.scale_max = std::max(scale, 1e-12);
    const SampledDataMargin m = ComputeSampledDataScaleMargin(loop, o);
    out.stable = m.status != MarginStatus::kUnstableAtZero && !(m.limited && m.ratio <= scale);
    out.margin = m.status == MarginStatus::kUnstableAtZero ? 0.0 : m.ratio;
    return out;
  }
  const lti::Polynomial chi_w = loop.full.a_w + loop.full.b_w * scale;
  const int n = std::max(loop.full.a_w.degree(), loop.full.b_w.degree());
  double largest = 0.0;
  for (int i = 0; i <= n; ++i) largest = std::max(largest, std::abs(chi_w[i]));
  // The w^n coefficient is chi(-1) up to a factor: zero means a root on the unit circle at z = -1.
  constexpr double kRelativeZero = 1e-12;
  const bool full_degree = std::abs(chi_w[n]) > kRelativeZero * largest;
  out.stable = full_degree && lti::IsHurwitz(chi_w.ScaledVariable(FrequencyScaleOf(chi_w)));
  double radius = full_degree ? 0.0 : 1.0;
  for (const auto& w : chi_w.Roots()) {
    const std::complex<double> z = (1.0 + w) / (1.0 - w);
    radius = std::max(radius, std::isfinite(std::abs(z)) ? std::abs(z) : kInf);
  }
  out.spectral_radius = radius;
  return out;
}

}  // namespace rths::stability
