#include "support/eq1_virtual_rths.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/parallel_errors.hpp"
#include "simulation/difference_equation.hpp"
#include "stability/sampled_data_scale_margin.hpp"
#include "support/eq1_sampled_data.hpp"
#include "lti/constants.hpp"

namespace rths::simulation {

namespace {

using lti::kPi;
// The excitation's time step must equal 1 / sample_rate_hz to this relative precision (the record
// was resampled to the controller grid; anything coarser is a different rate).
constexpr double kRateMatchRelative = 1e-9;
// Divergence limit when the reference response is at rest (zero excitation) [length unit].
constexpr double kRestingReferenceScale = 1e-12;

// The highest frequency [Hz] the loop must resolve: the structure, the servo's fastest pole and any
// effect with a frequency of its own.
double HighestFrequencyOfInterestHz(const Eq1VirtualRthsOptions& o, const model::ServoModel& servo) {
  double f = o.structure.natural_frequency_hz;
  for (const auto& p : servo.Poles()) f = std::max(f, std::abs(p) / (2.0 * kPi));
  for (const auto& e : o.effects) {
    if (e.kind == model::EffectKind::kResonance) f = std::max(f, e.Param("freq_hz"));
    if (e.kind == model::EffectKind::kExtraLag) f = std::max(f, e.Param("pole_hz"));
  }
  return f;
}

}  // namespace

std::string to_string(Eq1VirtualRthsStatus status) {
  switch (status) {
    case Eq1VirtualRthsStatus::kCompleted: return "completed";
    case Eq1VirtualRthsStatus::kDiverged: return "diverged";
  }
  return "unknown";
}

void Eq1VirtualRthsOptions::Validate() const {
  structure.Validate();
  if (!(ratio >= 0.0 && ratio <= 1.0))
    throw std::invalid_argument(fmt::format("Eq1VirtualRthsOptions::ratio = {:g}: must be in [0, 1]", ratio));
  if (term == model::SpecimenTerm::kMass && !(ratio < 1.0))
    throw std::invalid_argument(
        fmt::format("Eq1VirtualRthsOptions::ratio = {:g}: the mass term needs p < 1 (the numerical mass (1-p)m must be > 0)", ratio));
  if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("Eq1VirtualRthsOptions::sample_rate_hz = {:g}: must be finite and > 0", sample_rate_hz));
  if (!(sample_rate_hz > 2.0 * structure.natural_frequency_hz))
    throw std::invalid_argument(fmt::format(
        "Eq1VirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the natural frequency {:g} Hz", sample_rate_hz,
        structure.natural_frequency_hz));
  compensator.Validate();
  if (std::abs(compensator.sample_rate_hz - sample_rate_hz) > kRateMatchRelative * sample_rate_hz)
    throw std::invalid_argument(fmt::format(
        "Eq1VirtualRthsOptions::compensator.sample_rate_hz = {:g} Hz: must equal the controller rate sample_rate_hz = {:g} Hz",
        compensator.sample_rate_hz, sample_rate_hz));
  for (const auto& e : effects) e.Validate();
  if (!(std::isfinite(divergence_factor) && divergence_factor > 1.0))
    throw std::invalid_argument(
        fmt::format("Eq1VirtualRthsOptions::divergence_factor = {:g}: must be finite and > 1", divergence_factor));
  verdict.Validate();
}

Eq1VirtualRths::Eq1VirtualRths(model::ServoModel servo, GroundMotion excitation, Eq1VirtualRthsOptions options)
    : servo_(std::move(servo)), excitation_(std::move(excitation)), options_(std::move(options)) {
  options_.Validate();
  excitation_.Validate();
  if (std::abs(excitation_.time_step_s * options_.sample_rate_hz - 1.0) > kRateMatchRelative)
    throw std::invalid_argument(fmt::format(
        "ground motion {}: time step {:g} s does not match the controller rate {:g} Hz (resample it to dt = {:g} s)",
        excitation_.source, excitation_.time_step_s, options_.sample_rate_hz, 1.0 / options_.sample_rate_hz));
  const double f_max = HighestFrequencyOfInterestHz(options_, true_servo());
  if (!(options_.sample_rate_hz > 2.0 * f_max))
    throw std::invalid_argument(fmt::format(
        "Eq1VirtualRthsOptions::sample_rate_hz = {:g} Hz: must be > twice the highest frequency of interest {:.4g} Hz "
        "(structure, servo poles, actuator effects)",
        options_.sample_rate_hz, f_max));
  true_servo().RequireStable("true actuator servo model");
  compensator_ = compensation::MakeCompensator(options_.compensator);
  reference_ = SolveReferenceResponse(options_.structure, excitation_);
  std::size_t last = 0;
  for (std::size_t k = 0; k < excitation_.size(); ++k)
    if (excitation_.acceleration_m_s2[k] != 0.0) last = k + 1;
  excitation_end_s_ = static_cast<double>(last) * excitation_.time_step_s;
  const bool has_effects = std::any_of(options_.effects.begin(), options_.effects.end(),
                                       [](const model::ActuatorEffect& e) { return e.kind != model::EffectKind::kNone; });
  if (!has_effects) {
    // Step(u_k) returns y_{k+1}: one sample ahead of the strictly proper G_zoh.
    const lti::TransferFunction g = stability::ZeroOrderHoldDiscretization(true_servo(), excitation_.time_step_s);
    linear_actuator_ = lti::TransferFunction(g.num() * lti::Polynomial{0.0, 1.0}, g.den(), g.sample_time_s());
  }
}

void Eq1VirtualRths::CheckRatio(double ratio) const {
  if (!(ratio >= 0.0 && ratio <= 1.0))
    throw std::invalid_argument(fmt::format("virtual RTHS ratio p = {:g}: must be in [0, 1]", ratio));
  if (options_.term == model::SpecimenTerm::kMass && !(ratio < 1.0))
    throw std::invalid_argument(fmt::format("virtual RTHS ratio p = {:g}: the mass term needs p < 1", ratio));
  // The integrator and the specimen's force filter check their own inputs: build them once here,
  // so that nothing the run constructs can throw later (inside an OpenMP region of Sweep).
  model::SubstructureIntegrator(options_.structure, options_.term, ratio, options_.scheme, excitation_.time_step_s);
  model::SpecimenForceFilter(options_.structure, options_.term, ratio, excitation_.time_step_s);
}

Eq1VirtualRthsSummary Eq1VirtualRths::Run(double ratio) const {
  CheckRatio(ratio);
  return RunImpl(ratio, options_.keep_histories);
}

std::vector<Eq1VirtualRthsSummary> Eq1VirtualRths::Sweep(const std::vector<double>& ratios) const {
  // Every input is checked before the parallel region; whatever a run still throws (an allocation
  // failure) is carried out of the region and rethrown after it.
  for (double p : ratios) CheckRatio(p);
  std::vector<Eq1VirtualRthsSummary> out(ratios.size());
  const auto n = static_cast<long>(ratios.size());
  lti::ParallelErrors errors;
#pragma omp parallel for schedule(dynamic, 1)
  for (long i = 0; i < n; ++i) errors.Run([&] { out[static_cast<std::size_t>(i)] = RunImpl(ratios[static_cast<std::size_t>(i)], false); });
  errors.Rethrow();
  return out;
}

Eq1VirtualRthsSummary Eq1VirtualRths::RunImpl(double ratio, bool keep) const {
  if (linear_actuator_) {
    DifferenceEquation actuator(*linear_actuator_);
    return Loop(ratio, keep, actuator);
  }
  model::ActuatorSimulator actuator(true_servo(), options_.effects, options_.sample_rate_hz, options_.noise_seed);
  return Loop(ratio, keep, actuator);
}

template <class Actuator>
Eq1VirtualRthsSummary Eq1VirtualRths::Loop(double ratio, bool keep, Actuator& actuator) const {
  const auto start = std::chrono::steady_clock::now();
  const Eq1VirtualRthsOptions& o = options_;
  const double dt = excitation_.time_step_s;
  model::SubstructureIntegrator integrator(o.structure, o.term, ratio, o.scheme, dt);
  model::SpecimenForceFilter force_filter(o.structure, o.term, ratio, dt);
  DifferenceEquation compensator(compensator_.discrete());

  const std::vector<double>& ag = excitation_.acceleration_m_s2;
  const std::size_t n = ag.size();
  Eq1VirtualRthsSummary s;
  s.ratio = ratio;
  s.time_step_s = dt;
  s.steps_requested = n;
  s.excitation_end_s = excitation_end_s_;
  const double limit = o.divergence_factor * std::max(reference_.PeakDisplacement(), kRestingReferenceScale);

  // The verdict needs x_d; the tracking error needs x_m - x_d. Both are accumulated on the fly.
  std::vector<double> desired(n);
  Eq1VirtualRthsHistories& h = s.histories;
  if (keep) {
    h.ground_acceleration_m_s2.resize(n);
    h.command.resize(n);
    h.achieved_displacement.resize(n);
    h.restoring_force_per_mass.resize(n);
  }
  double xd = 0.0, xm = 0.0;
  double sum_err2 = 0.0, sum_xd2 = 0.0, sum_ref_err2 = 0.0, sum_ref2 = 0.0;
  std::size_t k = 0;
  bool diverged = false;
  for (; k < n; ++k) {
    const double f = force_filter.Step(xm);
    const double x_next = integrator.Step(ag[k], f);
    const double u = compensator.Step(x_next);
    desired[k] = xd;
    const double e = xm - xd;
    sum_err2 += e * e;
    sum_xd2 += xd * xd;
    const double r = reference_.displacement[k];
    sum_ref_err2 += (xd - r) * (xd - r);
    sum_ref2 += r * r;
    s.peak_desired = std::max(s.peak_desired, std::abs(xd));
    s.peak_achieved = std::max(s.peak_achieved, std::abs(xm));
    s.peak_reference = std::max(s.peak_reference, std::abs(r));
    s.tracking_peak_error = std::max(s.tracking_peak_error, std::abs(e));
    if (keep) {
      h.ground_acceleration_m_s2[k] = ag[k];
      h.command[k] = u;
      h.achieved_displacement[k] = xm;
      h.restoring_force_per_mass[k] = f;
    }
    if (!(std::abs(xd) <= limit)) {  // also catches NaN
      diverged = true;
      ++k;
      break;
    }
    xm = actuator.Step(u);
    xd = x_next;
  }
  s.steps = k;
  desired.resize(k);
  s.tracking_nrmse = sum_xd2 > 0.0 ? std::sqrt(sum_err2 / sum_xd2) : 0.0;
  s.reference_nrmse = sum_ref2 > 0.0 ? std::sqrt(sum_ref_err2 / sum_ref2) : 0.0;
  s.status = diverged ? Eq1VirtualRthsStatus::kDiverged : Eq1VirtualRthsStatus::kCompleted;
  s.divergence_time_s = diverged ? static_cast<double>(k - 1) * dt : 0.0;
  s.verdict = JudgeStability(desired, dt, excitation_end_s_, diverged, o.verdict);
  s.stable = s.verdict.stable;
  s.growth_rate_per_s = s.verdict.growth_rate_per_s;
  if (keep) {
    h.ground_acceleration_m_s2.resize(k);
    h.command.resize(k);
    h.achieved_displacement.resize(k);
    h.restoring_force_per_mass.resize(k);
    h.desired_displacement = std::move(desired);
    h.reference_displacement.assign(reference_.displacement.begin(),
                                    reference_.displacement.begin() + static_cast<std::ptrdiff_t>(k));
  }
  s.message = fmt::format("{} {} p = {:g}, {} compensation, {}: {}", model::to_string(o.term), "ratio", ratio,
                          compensation::to_string(compensator_.kind()), to_string(s.status), s.verdict.message);
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string Eq1VirtualRthsSummary::BriefReport() const {
  return fmt::format("p = {:g}: {} (growth rate {:.4g} 1/s, {}), peak desired {:.4g}, peak achieved {:.4g}, tracking NRMSE {:.3g}",
                     ratio, stable ? "stable" : "UNSTABLE", growth_rate_per_s, to_string(verdict.status), peak_desired,
                     peak_achieved, tracking_nrmse);
}

std::string Eq1VirtualRthsSummary::FullReport() const {
  std::ostringstream out;
  out << "virtual RTHS, ratio p = " << fmt::format("{:g}", ratio) << "\n";
  out << fmt::format("  run:            {} ({} of {} samples at dt = {:g} s, {:.3g} ms wall clock)\n", to_string(status), steps,
                     steps_requested, time_step_s, 1e3 * elapsed_s);
  if (status == Eq1VirtualRthsStatus::kDiverged) out << fmt::format("  diverged at:    t = {:.4f} s\n", divergence_time_s);
  out << fmt::format("  verdict:        {} -- {}\n", stable ? "stable" : "UNSTABLE", verdict.message);
  out << fmt::format("  excitation end: {:.3f} s\n", excitation_end_s);
  out << fmt::format("  peak desired:   {:.6g}\n  peak achieved:  {:.6g}\n  peak reference: {:.6g}\n", peak_desired, peak_achieved,
                     peak_reference);
  out << fmt::format("  tracking:       NRMSE {:.4g}, peak error {:.4g}\n", tracking_nrmse, tracking_peak_error);
  out << fmt::format("  vs reference:   NRMSE {:.4g} (desired displacement against the whole structure, p = 0)\n",
                     reference_nrmse);
  return out.str();
}

std::string Eq1VirtualRthsSummary::HistoriesCsv() const {
  const auto& h = histories;
  if (h.desired_displacement.size() != steps) throw std::logic_error("Eq1VirtualRthsSummary::HistoriesCsv: histories were not kept");
  std::string out =
      "time_s,ground_acceleration_m_s2,desired_displacement_m,command_m,achieved_displacement_m,"
      "restoring_force_per_mass_m_s2,reference_displacement_m\n";
  out.reserve(out.size() + steps * 120);
  for (std::size_t k = 0; k < steps; ++k)
    out += fmt::format("{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", static_cast<double>(k) * time_step_s,
                       h.ground_acceleration_m_s2[k], h.desired_displacement[k], h.command[k], h.achieved_displacement[k],
                       h.restoring_force_per_mass[k], h.reference_displacement[k]);
  return out;
}

VirtualRthsSummary AsVirtualRthsSummary(const Eq1VirtualRthsSummary& v) {
  VirtualRthsSummary s;
  s.stable = v.stable;
  s.diverged = v.status == Eq1VirtualRthsStatus::kDiverged;
  s.verdict = v.verdict;
  s.scale = v.ratio;
  s.peak_desired = v.peak_desired;
  s.peak_achieved = v.peak_achieved;
  s.tracking_nrmse = v.tracking_nrmse;
  s.tracking_peak_error = v.tracking_peak_error;
  s.peak_reference = v.peak_reference;
  s.reference_nrmse = v.reference_nrmse;
  s.steps = v.steps;
  s.steps_requested = v.steps_requested;
  s.time_step_s = v.time_step_s;
  s.excitation_end_s = v.excitation_end_s;
  if (s.diverged) s.divergence_time_s = v.divergence_time_s;
  s.elapsed_s = v.elapsed_s;
  s.conventions = stability::DescribeConventions(model::SampledDataConventions{});
  const auto& h = v.histories;
  s.histories.ground_acceleration_m_s2 = h.ground_acceleration_m_s2;
  s.histories.desired_displacement = h.desired_displacement;
  s.histories.command = h.command;
  s.histories.achieved_displacement = h.achieved_displacement;
  s.histories.specimen_force = h.restoring_force_per_mass;
  s.histories.reference_displacement = h.reference_displacement;
  // The Eq. 1 engine's command is its target (no tracking controller, no instrumentation: its
  // effects act on the achieved displacement, which is what it measures).
  s.histories.target = h.command;
  s.histories.measured_displacement = h.achieved_displacement;
  if (h.desired_displacement.size() == v.steps) s.histories.storey_displacement = {h.desired_displacement};
  if (h.reference_displacement.size() == v.steps) s.histories.reference_storey_displacement = {h.reference_displacement};
  s.peak_storey_displacement = {v.peak_desired};
  if (std::isfinite(v.peak_reference)) s.peak_reference_storey_displacement = {v.peak_reference};
  s.evaluation_message = "the Eq. 1 true-actuator engine does not compute the evaluation criteria";
  return s;
}

}  // namespace rths::simulation
