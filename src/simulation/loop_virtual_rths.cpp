#include "simulation/loop_virtual_rths.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "simulation/difference_equation.hpp"
#include "stability/delayed_zero_order_hold.hpp"
#include "stability/loop_sampled_data.hpp"

namespace rths::simulation {

namespace {

// The excitation's time step must equal 1 / sample_rate_hz to this relative precision.
constexpr double kRateMatchRelative = 1e-9;
constexpr double kTwoPi = 6.283185307179586;
// Divergence scale when the response stays at rest during the excitation.
constexpr double kRestingScale = 1e-12;

}  // namespace

void LoopVirtualRthsOptions::Validate() const {
  stability::LoopSampledDataOptions s;
  s.sample_rate_hz = sample_rate_hz;
  s.conventions = conventions;
  s.Validate();
  if (!(std::isfinite(divergence_factor) && divergence_factor > 1.0))
    throw std::invalid_argument(fmt::format("LoopVirtualRthsOptions::divergence_factor = {:g}: must be finite and > 1", divergence_factor));
  verdict.Validate();
}

LoopVirtualRths::LoopVirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                 model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation,
                                 LoopVirtualRthsOptions options)
    : structure_(structure), term_(term), compensator_(compensator), excitation_(std::move(excitation)), options_(std::move(options)) {
  structure_.Validate();
  // As simulation::VirtualRths: the controller rate must resolve the structure and the actuator.
  if (!(options_.sample_rate_hz > 2.0 * structure_.natural_frequency_hz))
    throw std::invalid_argument(fmt::format("LoopVirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the natural frequency {:g} Hz",
                                            options_.sample_rate_hz, structure_.natural_frequency_hz));
  double f_max = structure_.natural_frequency_hz;
  for (const auto& p : actuator.den().Roots()) f_max = std::max(f_max, std::abs(p) / kTwoPi);
  if (!(options_.sample_rate_hz > 2.0 * f_max))
    throw std::invalid_argument(fmt::format(
        "LoopVirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the highest frequency of interest {:.4g} Hz (structure, actuator "
        "poles)",
        options_.sample_rate_hz, f_max));
  Setup(actuator, delay_s, model::SpecimenPolynomial(structure_, term_));
  reference_ = SolveReferenceResponse(structure_, excitation_);
}

LoopVirtualRths::LoopVirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                 const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                 GroundMotion excitation, LoopVirtualRthsOptions options)
    : mdof_(true), mdof_structure_(structure), impedance_(impedance), compensator_(compensator), excitation_(std::move(excitation)),
      options_(std::move(options)) {
  if (options_.scheme != model::IntegrationScheme::kCentralDifference)
    throw std::invalid_argument("virtual RTHS of an MDOF loop: the integrator must be central_difference (got " +
                                model::to_string(options_.scheme) + ")");
  Setup(actuator, delay_s, impedance_);
}

void LoopVirtualRths::Setup(const lti::TransferFunction& actuator, double delay_s, const lti::Polynomial& force_polynomial) {
  options_.Validate();
  excitation_.Validate();
  const double T = 1.0 / options_.sample_rate_hz;
  if (std::abs(excitation_.time_step_s * options_.sample_rate_hz - 1.0) > kRateMatchRelative)
    throw std::invalid_argument(fmt::format("ground motion {}: time step {:g} s does not match the controller rate {:g} Hz (resample it to dt = {:g} s)",
                                            excitation_.source, excitation_.time_step_s, options_.sample_rate_hz, T));
  if (compensator_ && (!compensator_->is_discrete() || std::abs(compensator_->sample_time_s() - T) > 1e-12 * T))
    throw std::invalid_argument(fmt::format("virtual RTHS: the compensator must be discrete with sample time {:g} s", T));
  const stability::DelayedZeroOrderHold zoh(actuator, delay_s, T);
  phi_ = zoh.phi();
  gamma0_ = zoh.gamma0();
  gamma1_ = zoh.gamma1();
  whole_steps_ = zoh.delay().whole_steps;
  zoh.Output(zoh.actuator().num(), &c_x_, &d_x_);
  if (options_.conventions.specimen_force == "measured") {
    const lti::Polynomial p = zoh.actuator().num() * force_polynomial;
    if (p.degree() > zoh.actuator().den().degree())
      throw std::invalid_argument(fmt::format(
          "[sampled_data] specimen_force = \"measured\": the actuator's relative degree {} is below the specimen impedance's degree {}, so "
          "the physical force holds impulses at the command steps and no load cell samples it; use \"reconstructed\"",
          zoh.actuator().den().degree() - zoh.actuator().num().degree(), force_polynomial.degree()));
    zoh.Output(p, &c_f_, &d_f_);
  }
  std::size_t last = 0;
  for (std::size_t k = 0; k < excitation_.size(); ++k)
    if (excitation_.acceleration_m_s2[k] != 0.0) last = k + 1;
  excitation_end_s_ = static_cast<double>(last) * T;
}

LoopVirtualRthsSummary LoopVirtualRths::Run(double scale) const {
  if (!std::isfinite(scale) || scale < 0.0) throw std::invalid_argument(fmt::format("virtual RTHS specimen scale = {:g}: must be >= 0", scale));
  const auto start = std::chrono::steady_clock::now();
  const double T = excitation_.time_step_s;
  const bool measured = options_.conventions.specimen_force == "measured";
  const int d = options_.conventions.computation_delay_steps;
  const int m = whole_steps_;
  // The numerical substructure.
  std::optional<model::SubstructureIntegrator> sdof;
  std::optional<model::SpecimenForceFilter> filter;
  Eigen::MatrixXd mn, cn, kn;
  Eigen::PartialPivLU<Eigen::MatrixXd> lead;
  Eigen::VectorXd influence, x, x_prev;
  int i_dof = 0;
  if (!mdof_) {
    if (scale > 1.0 || (term_ == model::SpecimenTerm::kMass && !(scale < 1.0)))
      throw std::invalid_argument(fmt::format("virtual RTHS ratio p = {:g}: must be in [0, 1] (mass term: < 1)", scale));
    sdof.emplace(structure_, term_, scale, options_.scheme, T);
    filter.emplace(structure_, term_, scale, T);
  } else {
    i_dof = mdof_structure_.interface_dof;
    mn = mdof_structure_.mass;
    cn = mdof_structure_.damping;
    kn = mdof_structure_.stiffness;
    mn(i_dof, i_dof) -= impedance_[2];
    cn(i_dof, i_dof) -= impedance_[1];
    kn(i_dof, i_dof) -= impedance_[0];
    lead.compute(mn / (T * T) + cn / (2.0 * T));
    influence = mdof_structure_.mass * Eigen::VectorXd::Ones(mn.rows());
    x = x_prev = Eigen::VectorXd::Zero(mn.rows());
  }
  DifferenceEquation compensator = compensator_ ? DifferenceEquation(*compensator_) : DifferenceEquation();
  const std::vector<double>& ag = excitation_.acceleration_m_s2;
  const std::size_t n = ag.size();
  LoopVirtualRthsSummary s;
  s.scale = scale;
  s.time_step_s = T;
  s.excitation_end_s = excitation_end_s_;
  s.steps_requested = n;
  s.conventions = stability::DescribeConventions(options_.conventions);
  std::vector<double> desired(n), commands(n), forces(n), achieved_history;
  const bool keep = options_.keep_histories;
  if (keep) achieved_history.resize(n);
  const std::size_t storeys = mdof_ ? static_cast<std::size_t>(mn.rows()) : 1;
  s.peak_storey_displacement.assign(storeys, 0.0);
  std::vector<std::vector<double>> storey_history(keep && mdof_ ? storeys : 0, std::vector<double>(n));
  Eigen::VectorXd state = Eigen::VectorXd::Zero(phi_.rows());
  double xd = 0.0, xm1 = 0.0, xm2 = 0.0;  // x_d,k; x_m,k-1, x_m,k-2
  double peak_excitation = 0.0, sum_err2 = 0.0, sum_xd2 = 0.0, sum_ref_err2 = 0.0, sum_ref2 = 0.0, peak_reference = 0.0;
  auto command = [&](long j) { return j >= 0 ? commands[static_cast<std::size_t>(j)] : 0.0; };
  std::size_t k = 0;
  for (; k < n; ++k) {
    const long kk = static_cast<long>(k);
    const double held = command(kk - m - 1);  // the delayed input just before k T
    const double xm = c_x_.dot(state) + d_x_ * held;
    double f = 0.0;
    if (measured) {
      f = scale * (c_f_.dot(state) + d_f_ * held);
    } else if (!mdof_) {
      f = filter->Step(xm);
    } else {
      f = scale * (impedance_[0] * xm + impedance_[1] * (xm - xm1) / T + impedance_[2] * (xm - 2.0 * xm1 + xm2) / (T * T));
    }
    xm2 = xm1;
    xm1 = xm;
    forces[k] = f;
    const double f_used = kk - d >= 0 ? forces[k - static_cast<std::size_t>(d)] : 0.0;
    double x_next = 0.0;
    if (!mdof_) {
      x_next = sdof->Step(ag[k], f_used);
    } else {
      Eigen::VectorXd rhs = -influence * ag[k] - kn * x + mn * (2.0 * x - x_prev) / (T * T) + cn * x_prev / (2.0 * T);
      rhs[i_dof] -= f_used;
      // x holds x_k here (x_d,k at the interface DOF).
      for (std::size_t i = 0; i < storeys; ++i) {
        const double xi = x[static_cast<Eigen::Index>(i)];
        s.peak_storey_displacement[i] = std::max(s.peak_storey_displacement[i], std::abs(xi));
        if (!storey_history.empty()) storey_history[i][k] = xi;
      }
      Eigen::VectorXd next = lead.solve(rhs);
      x_prev = x;
      x = next;
      x_next = x[i_dof];
    }
    const double u = compensator.Step(x_next);
    commands[k] = u;
    desired[k] = xd;
    if (keep) achieved_history[k] = xm;
    sum_err2 += (xm - xd) * (xm - xd);
    sum_xd2 += xd * xd;
    s.tracking_peak_error = std::max(s.tracking_peak_error, std::abs(xm - xd));
    if (reference_) {
      const double r = reference_->displacement[k];
      sum_ref_err2 += (xd - r) * (xd - r);
      sum_ref2 += r * r;
      peak_reference = std::max(peak_reference, std::abs(r));
    }
    s.peak_desired = std::max(s.peak_desired, std::abs(xd));
    s.peak_achieved = std::max(s.peak_achieved, std::abs(xm));
    const double t = static_cast<double>(k) * T;
    if (t <= excitation_end_s_) peak_excitation = std::max(peak_excitation, std::abs(xd));
    const bool beyond = t > excitation_end_s_ && std::abs(xd) > options_.divergence_factor * std::max(peak_excitation, kRestingScale);
    if (!std::isfinite(xd) || beyond) {
      s.diverged = true;
      ++k;
      break;
    }
    state = phi_ * state + gamma1_ * command(kk - m - 1) + gamma0_ * command(kk - m);
    xd = x_next;
  }
  s.steps = k;
  desired.resize(k);
  if (!mdof_) s.peak_storey_displacement[0] = s.peak_desired;
  s.tracking_nrmse = sum_xd2 > 0.0 ? std::sqrt(sum_err2 / sum_xd2) : 0.0;
  if (reference_) {
    s.peak_reference = peak_reference;
    s.reference_nrmse = sum_ref2 > 0.0 ? std::sqrt(sum_ref_err2 / sum_ref2) : 0.0;
  }
  if (s.diverged) s.divergence_time_s = static_cast<double>(k - 1) * T;
  s.verdict = JudgeStability(desired, T, excitation_end_s_, s.diverged, options_.verdict);
  s.stable = s.verdict.stable;
  if (keep) {
    auto& h = s.histories;
    h.ground_acceleration_m_s2.assign(ag.begin(), ag.begin() + static_cast<std::ptrdiff_t>(k));
    h.command.assign(commands.begin(), commands.begin() + static_cast<std::ptrdiff_t>(k));
    h.specimen_force.assign(forces.begin(), forces.begin() + static_cast<std::ptrdiff_t>(k));
    achieved_history.resize(k);
    h.achieved_displacement = std::move(achieved_history);
    if (mdof_) {
      for (auto& row : storey_history) row.resize(k);
      h.storey_displacement = std::move(storey_history);
    } else {
      h.storey_displacement = {desired};
    }
    h.desired_displacement = std::move(desired);
    if (reference_)
      h.reference_displacement.assign(reference_->displacement.begin(), reference_->displacement.begin() + static_cast<std::ptrdiff_t>(k));
  }
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string LoopVirtualRthsSummary::BriefReport() const {
  return fmt::format("scale {:g}: {} (growth rate {:.4g} 1/s, {}), peak desired {:.4g}, peak achieved {:.4g}, tracking NRMSE {:.3g}", scale,
                     stable ? "stable" : "UNSTABLE", verdict.growth_rate_per_s, to_string(verdict.status), peak_desired, peak_achieved,
                     tracking_nrmse);
}

std::string LoopVirtualRthsSummary::FullReport() const {
  std::ostringstream out;
  out << fmt::format("virtual RTHS of the loop, specimen scale {:g}\n", scale);
  out << fmt::format("  conventions:    {}\n", conventions);
  out << fmt::format("  run:            {} samples at dt = {:g} s{}\n", steps, time_step_s, diverged ? " (stopped: diverged)" : "");
  out << fmt::format("  verdict:        {} -- {}\n", stable ? "stable" : "UNSTABLE", verdict.message);
  out << fmt::format("  excitation end: {:.3f} s\n", excitation_end_s);
  if (diverged) out << fmt::format("  diverged at:    t = {:.4f} s\n", divergence_time_s);
  out << fmt::format("  peak desired:   {:.6g}\n  peak achieved:  {:.6g}\n", peak_desired, peak_achieved);
  if (std::isfinite(peak_reference)) out << fmt::format("  peak reference: {:.6g}\n", peak_reference);
  out << fmt::format("  tracking:       NRMSE {:.4g}, peak error {:.4g}\n", tracking_nrmse, tracking_peak_error);
  if (std::isfinite(reference_nrmse))
    out << fmt::format("  vs reference:   NRMSE {:.4g} (desired displacement against the whole structure, p = 0)\n", reference_nrmse);
  return out.str();
}

std::string LoopVirtualRthsSummary::HistoriesCsv() const {
  const auto& h = histories;
  if (h.desired_displacement.size() != steps) throw std::logic_error("LoopVirtualRthsSummary::HistoriesCsv: histories were not kept");
  const bool reference = h.reference_displacement.size() == steps;
  std::string out =
      "time_s,ground_acceleration_m_s2,desired_displacement_m,command_m,achieved_displacement_m,specimen_force,reference_displacement_m\n";
  for (std::size_t k = 0; k < steps; ++k)
    out += fmt::format("{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{}\n", static_cast<double>(k) * time_step_s, h.ground_acceleration_m_s2[k],
                       h.desired_displacement[k], h.command[k], h.achieved_displacement[k], h.specimen_force[k],
                       reference ? fmt::format("{:.9g}", h.reference_displacement[k]) : std::string());
  return out;
}

}  // namespace rths::simulation
