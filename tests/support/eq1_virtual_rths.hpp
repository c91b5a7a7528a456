#pragma once
/// @file
/// A second implementation of the virtual RTHS, for the tests only: the loop of Fig. 4 for an Eq. 1
/// servo, written directly on the servo's coefficients (numerical substructure of Eq. 10 / 23 / 25,
/// the delay compensator as a difference equation, the true actuator as the servo ZOH-discretised
/// exactly, optionally perturbed and with extra physical effects, and the specimen force formed
/// from the achieved displacement) with its own stability verdict and reference response. The
/// library's one engine is simulation::VirtualRths (simulation/virtual_rths.hpp), which runs any
/// loop; the tests hold it against this one on the Eq. 1 family.
///
/// Timing (model/substructure_integrator.hpp): at sample k the controller measures x_m,k, forms
/// the specimen force f_k, integrates to the desired displacement x_{k+1}, passes it through the
/// compensator and holds the resulting command u_k over [k dt, (k+1) dt); the actuator's
/// displacement at the end of that interval is x_m,k+1. This is the same discrete loop as the
/// exact sampled-data margin analyses.
///
/// The true actuator. With effects it is model::ActuatorSimulator (exact ZOH state space with the
/// effects), a different construction from the library engine's series realisation. Without
/// effects the same exact ZOH plant runs as the difference equation of z G_zoh(z) from
/// stability::ZeroOrderHoldDiscretization -- identical up to round-off (tested).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "compensation/compensator.hpp"
#include "model/actuator_effects.hpp"
#include "model/servo_model.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/virtual_rths.hpp"
#include "simulation/reference_response.hpp"
#include "simulation/stability_verdict.hpp"

namespace rths::simulation {

/// Settings of a virtual RTHS.
struct Eq1VirtualRthsOptions {
  model::Structure structure;  // the whole SDOF structure (fn [Hz], xi)
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;  // what the specimen carries
  double ratio = 0.0;  // specimen ratio p in [0, 1] (the mass term needs p < 1)
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;  // numerical substructure scheme
  double sample_rate_hz = 2000.0;  // controller rate [Hz]; must equal the excitation's rate and exceed 2 x max(fn, servo bandwidth)
  /// The compensator; its sample_rate_hz must equal sample_rate_hz. kNone by default.
  compensation::CompensatorOptions compensator;
  /// The true actuator's own Eq. (1) coefficients (a parametric perturbation of the model the
  /// analysis used); unset means the true actuator is the model.
  std::optional<model::ServoModel> true_servo;
  /// Effects of the true actuator that the model does not have (transport delay, lag, ...).
  std::vector<model::ActuatorEffect> effects;
  std::uint64_t noise_seed = 0;  // seed of the noise effect's generator
  /// The run stops as diverged once |x_d| exceeds this multiple of the reference peak
  /// displacement (or of 1e-12 when the reference is at rest), > 1.
  double divergence_factor = 1e3;
  bool keep_histories = true;  // keep the time histories in the Summary (sweeps switch it off)
  StabilityVerdictOptions verdict;  // the stability criterion
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
};

/// How a run ended.
enum class Eq1VirtualRthsStatus {
  kCompleted,  ///< the whole excitation (with its padding) was simulated
  kDiverged,   ///< stopped at the divergence limit
};
/// completed | diverged.
std::string to_string(Eq1VirtualRthsStatus status);

/// Time histories, sample k at time k dt (Step timing above).
struct Eq1VirtualRthsHistories {
  std::vector<double> ground_acceleration_m_s2;  ///< ag_k
  std::vector<double> desired_displacement;      ///< x_k, computed by the numerical substructure
  std::vector<double> command;                   ///< u_k, the compensated command held over [k dt, (k+1) dt)
  std::vector<double> achieved_displacement;     ///< x_m,k, measured
  std::vector<double> restoring_force_per_mass;  ///< f_k, the specimen force per unit total mass
  std::vector<double> reference_displacement;    ///< the whole structure's response (p = 0), ode5
};

/// The outcome of a virtual RTHS.
struct Eq1VirtualRthsSummary {
  Eq1VirtualRthsStatus status = Eq1VirtualRthsStatus::kCompleted;
  StabilityVerdict verdict;        ///< the stability verdict and its figure
  bool stable = true;              ///< verdict.stable
  double growth_rate_per_s = 0.0;  ///< verdict.growth_rate_per_s [1/s]
  double ratio = 0.0;              ///< p
  double peak_desired = 0.0;       ///< max |x_d| [length unit of the record's integral, m for m/s^2]
  double peak_achieved = 0.0;      ///< max |x_m|
  double peak_reference = 0.0;     ///< max |x_ref| over the simulated span
  /// Tracking error RMS(x_m - x_d) / RMS(x_d) over the simulated span.
  double tracking_nrmse = 0.0;
  double tracking_peak_error = 0.0;  ///< max |x_m - x_d|
  /// Accuracy of the hybrid result against the whole structure: RMS(x_d - x_ref) / RMS(x_ref).
  double reference_nrmse = 0.0;
  std::size_t steps = 0;            ///< samples simulated
  std::size_t steps_requested = 0;  ///< samples of the excitation
  double time_step_s = 0.0;
  double excitation_end_s = 0.0;    ///< end of the non-zero ground motion [s]
  double divergence_time_s = 0.0;   ///< when the limit was hit (kDiverged) [s]
  double elapsed_s = 0.0;           ///< wall-clock time of the run [s]
  std::string message;              ///< one sentence
  Eq1VirtualRthsHistories histories;   ///< empty unless keep_histories

  /// One line: verdict, growth rate, peaks, tracking error.
  std::string BriefReport() const;
  /// Several lines with every figure.
  std::string FullReport() const;
  /// The histories as CSV: time_s, ground_acceleration_m_s2, desired_displacement_m, command_m,
  /// achieved_displacement_m, restoring_force_per_mass_m_s2, reference_displacement_m.
  /// Throws std::logic_error when the histories were not kept.
  std::string HistoriesCsv() const;
};

/// A virtual RTHS set-up: the compensator is built and the reference response solved once, so runs
/// at several ratios share them.
class Eq1VirtualRths {
 public:
  /// `servo` is the model the analysis used (the true actuator too, unless options.true_servo);
  /// `excitation` is the ground motion at the controller rate (PrepareGroundMotion). Validates the
  /// options and checks that the excitation's time step is 1 / sample_rate_hz; throws
  /// std::invalid_argument otherwise.
  Eq1VirtualRths(model::ServoModel servo, GroundMotion excitation, Eq1VirtualRthsOptions options);

  /// Runs at options().ratio.
  Eq1VirtualRthsSummary Run() const { return Run(options_.ratio); }
  /// Runs at another ratio (checked to be in [0, 1], and < 1 for the mass term).
  Eq1VirtualRthsSummary Run(double ratio) const;
  /// Runs every ratio (histories not kept), in parallel with OpenMP; results in input order.
  /// Every ratio is checked as by Run before any runs, so that bad input throws
  /// std::invalid_argument here and never inside the parallel region.
  std::vector<Eq1VirtualRthsSummary> Sweep(const std::vector<double>& ratios) const;

  const Eq1VirtualRthsOptions& options() const { return options_; }
  const compensation::Compensator& compensator() const { return compensator_; }
  const ReferenceResponse& reference() const { return reference_; }
  const GroundMotion& excitation() const { return excitation_; }
  const model::ServoModel& servo() const { return servo_; }
  /// The servo of the true actuator (true_servo or the model).
  const model::ServoModel& true_servo() const { return options_.true_servo ? *options_.true_servo : servo_; }

 private:
  /// Throws std::invalid_argument for a ratio this loop cannot run (see Run).
  void CheckRatio(double ratio) const;
  Eq1VirtualRthsSummary RunImpl(double ratio, bool keep_histories) const;
  template <class Actuator>
  Eq1VirtualRthsSummary Loop(double ratio, bool keep_histories, Actuator& actuator) const;

  model::ServoModel servo_;
  GroundMotion excitation_;
  Eq1VirtualRthsOptions options_;
  compensation::Compensator compensator_;
  ReferenceResponse reference_;
  double excitation_end_s_ = 0.0;
  /// Without actuator effects the true actuator is linear and time-invariant in discrete time:
  /// z G_zoh(z) (stability::ZeroOrderHoldDiscretization, the sampled-data margin's own plant), run
  /// as a difference equation. Empty when effects need model::ActuatorSimulator.
  std::optional<lti::TransferFunction> linear_actuator_;
};

/// The run as the one result type of a virtual RTHS (VirtualRthsSummary), so that a run of
/// this engine (the true actuator's effects, --true-servo) is reported with the same fields as
/// any loop's: this engine's loop has the default `[sampled_data]` conventions (no computation
/// delay, the reconstructed specimen force).
VirtualRthsSummary AsVirtualRthsSummary(const Eq1VirtualRthsSummary& summary);

}  // namespace rths::simulation
