#pragma once
/// @file
/// The virtual RTHS of any loop (model::LoopDescription): the time-domain loop at the controller
/// rate for an actuator of any order with a transport delay of whole and fractional samples, any
/// C(z), a discrete tracking controller around the actuator, sensors and converters, an SDOF
/// structure (model::SubstructureIntegrator) or an MDOF numerical substructure (central difference
/// on its matrices), with the `[sampled_data]` conventions of stability/sampled_data_scale_margin.hpp.
///
/// Step k: the plant's displacement x_m,k and force at k T (the left limit, before the new
/// command) are sampled; with instrumentation each gets its sensor noise and passes its A/D
/// (quantised, then saturated). The force f_k is formed (reconstructed from the measured
/// x_m,k, x_m,k-1, x_m,k-2, or the load cell's measured force); the integrator takes f_{k-d}
/// (d = computation_delay_steps) and ag_k and returns the desired interface displacement x_{k+1};
/// the series compensator C(z) turns it into the target y_n,k. Without a tracking controller the
/// command is u_k = y_n,k; with one, y_p,k = C_ff(z) y_n,k, e_k = y_p,k - x_m,k (measured) and
/// u_k = C_fb(z) e_k (u_k = y_p,k without feedback): u_k is computed from x_m,k and applied at
/// once, as the benchmark's loop does (no computation latency inside the controller). u_k passes
/// the D/A and is held over [k T, (k+1) T); the plant's state advances through e^{A T} with the
/// delayed commands u_{k-m-1} (over the first f T of the interval) and u_{k-m} (the rest),
/// tau = (m + f) T. The plant runs as a state recursion (stability::DelayedZeroOrderHold's Phi,
/// Gamma0, Gamma1), not as the transfer function the margin uses.
///
/// MDOF ground motion: the effective force is -M 1 ag (M the whole structure's mass, so the
/// specimen's own inertia is in the numerical side's excitation); SDOF: per unit mass
/// (Eq. 10). The reference (whole) structure's response to the same excitation is
/// solved once per object (SolveReferenceResponse, SolveMdofReferenceResponse).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "lti/transfer_function.hpp"
#include "model/actuator_effects.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "simulation/evaluation_criteria.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/reference_response.hpp"
#include "simulation/stability_verdict.hpp"

namespace rths::simulation {

/// Settings of a virtual RTHS of any loop.
struct VirtualRthsOptions {
  double sample_rate_hz = 2000.0;  // controller rate [Hz]; the excitation's rate must equal it
  /// SDOF integrator; MDOF loops use the central difference only.
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;
  model::SampledDataConventions conventions;  // computation delay and specimen force
  /// A tracking controller around the plant (`[controller]`, discretised by
  /// model::ControllerDescription::Discrete at its rate, which must be sample_rate_hz). With one,
  /// the constructors' actuator is the plant G alone (model::LoopDescription::PlantAt).
  model::ControllerDescription controller;
  /// Sensors and converters (`[instrumentation]`); the default is ideal.
  model::InstrumentationDescription instrumentation;
  bool instrumentation_enabled = true;  // false runs ideal sensors and converters whatever `instrumentation` holds
  /// The samples of the record itself at the start of the excitation (the rest is the
  /// free-vibration pad): the criteria J1-J9 cover them. 0: up to the excitation's last non-zero
  /// sample.
  std::size_t record_samples = 0;
  /// After the excitation, the run stops as diverged once |x_d| exceeds this multiple of its peak
  /// during the excitation (or of 1e-12 when that is zero), > 1.
  double divergence_factor = 1e6;
  bool keep_histories = true;       // keep the time histories in the Summary
  StabilityVerdictOptions verdict;  // the stability criterion
  void Validate() const;
};

/// The physical side of a run: what the lab holds. A trial of the uncertain plant changes it; the
/// numerical substructure stays the nominal partition.
struct PhysicalPlant {
  /// G(s): the actuator alone (LoopDescription::PlantAt), which a tracking controller drives, or
  /// the transfer system without one (they are the same then).
  lti::TransferFunction plant;
  double delay_s = 0.0;        ///< its transport delay [s]
  lti::Polynomial impedance;   ///< MDOF: the physical specimen Z_e(s) (its force); empty for SDOF
  /// The play operator's total width on the plant's displacement (0: none), as
  /// model::ActuatorSimulator applies it: the specimen and the sensor see its output, whose force
  /// is then rebuilt from displacements (`specimen_force = "measured"` is refused).
  double backlash_width = 0.0;
};

/// The plant of a true actuator that has `effects` beyond `plant` (`rths simulate --effect`): the
/// rational factors in series with it (model::ActuatorEffect::RationalFactor), the transport
/// delays added to its delay, the backlash widths added. Noise is not in the plant: it is the
/// instrumentation's (EffectNoiseRms). Throws std::invalid_argument for an invalid effect.
PhysicalPlant WithEffects(PhysicalPlant plant, const std::vector<model::ActuatorEffect>& effects);
/// The physical plant a run with a true actuator drives (`rths simulate --true-servo/--effect`, a
/// study's `effects`): the loop's (PhysicalPlantAt) with its rational part replaced by `true_servo`
/// when given, its transport delay kept, then WithEffects. nullopt when neither changes the plant
/// (no true servo and only none or noise effects: noise is the instrumentation's, WithEffectNoise).
std::optional<PhysicalPlant> TruePlantOf(const model::LoopDescription& loop, const std::optional<model::ServoModel>& true_servo,
                                         const std::vector<model::ActuatorEffect>& effects);
/// The RMS of the `noise` effects (their variances add); 0 without one.
double EffectNoiseRms(const std::vector<model::ActuatorEffect>& effects);
/// The sensors of a run whose true actuator has a noise effect of `rms` (> 0; EffectNoiseRms): it
/// joins the displacement noise of `ins` when `ins` runs (`ins_runs`; the variances add), or is
/// the only instrumentation otherwise, seeded `seed_alone`. `ins` as it is for rms = 0.
model::InstrumentationDescription WithEffectNoise(model::InstrumentationDescription ins, bool ins_runs, double rms, std::uint64_t seed_alone,
                                                  double sample_rate_hz);

/// The physical plant of a loop file at parameter values (missing names nominal):
/// LoopDescription::PlantAt, DelayAt and ImpedanceAt (one value of a parameter shared by the
/// actuator and the specimen). For the Eq. 13 coefficient box, `values` may name a3..a0; the delay
/// and the specimen then stay nominal. Evaluates the loop file's expressions: call it serially.
PhysicalPlant PhysicalPlantAt(const model::LoopDescription& loop, const model::ParameterValues& values = {});

/// Time histories, sample k at time k T.
struct VirtualRthsHistories {
  std::vector<double> ground_acceleration_m_s2;  ///< ag_k
  std::vector<double> desired_displacement;      ///< x_d,k at the interface DOF
  std::vector<double> target;                    ///< y_n,k: the series compensator's output, the tracking target
  std::vector<double> command;                   ///< u_k: the plant's input (after the D/A)
  std::vector<double> achieved_displacement;     ///< x_m,k: the plant's displacement
  std::vector<double> measured_displacement;     ///< x_m,k as measured (noise, A/D); = achieved without instrumentation
  std::vector<double> specimen_force;            ///< f_k as the numerical substructure receives it (SDOF: per unit total mass; MDOF: [N])
  /// MDOF: the physical specimen's force Z_e x_m at k T, unscaled and noise-free [N]
  /// (VirtualRthsSummary::peak_specimen_force_n); empty for SDOF.
  std::vector<double> physical_force;
  std::vector<double> reference_displacement;    ///< the reference structure at the interface DOF (SDOF: p = 0, ode5)
  /// The numerical substructure's displacement of every DOF (storey) relative to the ground:
  /// storey_displacement[i][k] = x_i at k T; one row, x_d, for an SDOF structure.
  std::vector<std::vector<double>> storey_displacement;
  /// The reference (whole) structure's storeys, in the layout of storey_displacement.
  std::vector<std::vector<double>> reference_storey_displacement;
};

/// What a run's instrumentation was (for reports): zero where ideal.
struct InstrumentationSummary {
  bool enabled = false;                   ///< sensors and converters were simulated
  double displacement_noise_std_m = 0.0;  ///< per sample
  double force_noise_std_n = 0.0;         ///< per sample
  double converter_range = 0.0;           ///< displacement A/D and command D/A [m]; 0: none
  double converter_resolution = 0.0;      ///< [m]; 0: none
  double force_converter_range = 0.0;     ///< [N]; 0: none
  double force_converter_resolution = 0.0;  ///< [N]; 0: none
  std::uint64_t noise_seed = 0;
};

/// The outcome of a run.
struct VirtualRthsSummary {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool stable = true;            ///< verdict.stable
  bool diverged = false;         ///< stopped at the divergence limit (or a non-finite value)
  StabilityVerdict verdict;
  double scale = 0.0;            ///< SDOF ratio p or MDOF specimen scale lambda
  double peak_desired = 0.0;     ///< max |x_d|
  double peak_achieved = 0.0;    ///< max |x_m|
  double tracking_nrmse = 0.0;   ///< RMS(x_m - x_d) / RMS(x_d)
  double tracking_peak_error = 0.0;  ///< max |x_m - x_d|
  /// max |r| over the simulated span, r the reference structure's response at the interface DOF
  /// (SDOF: the whole structure, p = 0, simulation::SolveReferenceResponse; MDOF:
  /// SolveMdofReferenceResponse). NaN when no reference was solved.
  double peak_reference = kNaN;
  /// RMS(x_d - r) / RMS(r) over the simulated span, at the interface DOF; NaN without a reference.
  double reference_nrmse = kNaN;
  std::size_t steps = 0;            ///< samples simulated
  std::size_t steps_requested = 0;  ///< samples of the excitation
  /// max_k |x_i| of every DOF (storey) of the numerical substructure; {peak_desired} for SDOF.
  std::vector<double> peak_storey_displacement;
  /// max_k |r_i| of every DOF of the reference structure over the simulated span; empty without one.
  std::vector<double> peak_reference_storey_displacement;
  /// The benchmark's criteria over the record (VirtualRthsOptions::record_samples): x_m as
  /// measured, the target y_n = x_d (the numerical interface storey at the same instant), every
  /// storey and the reference's. NaN where they cannot be computed (evaluation_message says why).
  EvaluationCriteria evaluation;
  std::size_t evaluation_samples = 0;  ///< samples the criteria cover
  std::string evaluation_message;      ///< empty when the criteria were computed
  /// MDOF: max_k |Z_e x_m| (the physical specimen's force, unscaled: the plant's exact output, or
  /// backward differences of x_m when the plant's relative degree cannot give it) [N]; NaN for SDOF.
  double peak_specimen_force_n = kNaN;
  double force_capacity_n = kNaN;      ///< the instrumentation's force capacity [N]; NaN when none
  bool capacity_exceeded = false;      ///< |specimen force| > force_capacity_n at some sample (the run went on)
  double capacity_exceeded_at_s = kNaN;  ///< the first sample where it was [s]; NaN otherwise
  bool controller = false;             ///< a tracking controller drove the plant
  InstrumentationSummary instrumentation;
  double time_step_s = 0.0;
  double excitation_end_s = 0.0;
  double divergence_time_s = kNaN;  ///< when the run stopped as diverged [s]; NaN otherwise
  double elapsed_s = 0.0;           ///< wall-clock time of the run [s]
  std::string conventions;       ///< stability::DescribeConventions
  VirtualRthsHistories histories;  ///< empty unless keep_histories
  std::string BriefReport() const;
  std::string FullReport() const;
  /// time_s, ground_acceleration_m_s2, desired_displacement_m, command_m, achieved_displacement_m,
  /// specimen_force, reference_displacement_m, target_m, measured_displacement_m,
  /// physical_specimen_force_n, storey_1_m .. storey_n_m, reference_storey_1_m ..
  /// reference_storey_n_m (empty cells where a history is absent). Throws std::logic_error when the
  /// histories were not kept.
  std::string HistoriesCsv() const;
};

/// A virtual RTHS of any loop.
class VirtualRths {
 public:
  /// SDOF: the whole structure (fn, xi) and the specimen term; `compensator` discrete at the
  /// controller rate or empty. Throws std::invalid_argument for bad settings, an excitation at
  /// another rate, or a measured force the actuator's relative degree cannot give.
  VirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure, model::SpecimenTerm term,
                  const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation, VirtualRthsOptions options);
  /// MDOF: the whole structure and the specimen impedance Z_e(s) at the interface DOF. The
  /// numerical substructure is the structure minus `substructure_impedance` (default: `impedance`).
  VirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                  const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation,
                  VirtualRthsOptions options, const std::optional<lti::Polynomial>& substructure_impedance = std::nullopt);

  /// Runs at the specimen scale (SDOF ratio p in [0, 1], < 1 for the mass term; MDOF lambda >= 0).
  VirtualRthsSummary Run(double scale) const;
  /// Runs with another physical plant (a trial): the plant, its delay and (MDOF) the physical
  /// specimen change; the numerical substructure, the controller, the instrumentation's noise
  /// and the reference stay. Thread-safe (const, no shared state). Throws as the constructors.
  VirtualRthsSummary Run(double scale, const PhysicalPlant& plant) const;

  const GroundMotion& excitation() const { return excitation_; }
  const VirtualRthsOptions& options() const { return options_; }
  bool is_mdof() const { return mdof_; }
  /// The reference structure's storeys under the excitation (one row for SDOF).
  const std::vector<std::vector<double>>& reference_storeys() const { return reference_storeys_; }
  /// The sensor noise added at each sample (the same realisation in every run), [m] and [N];
  /// empty where there is none.
  const std::vector<double>& displacement_noise() const { return displacement_noise_; }
  const std::vector<double>& force_noise() const { return force_noise_; }

 private:
  // The plant's state recursion at the controller rate (stability::DelayedZeroOrderHold).
  struct Recursion {
    int order = 0;
    std::vector<double> phi;  // row-major order x order
    std::vector<double> gamma0, gamma1, c_x, c_f;
    double d_x = 0.0, d_f = 0.0;
    bool has_force = false;  // c_f, d_f give the specimen's exact force
    int whole_steps = 0;
  };
  void Setup();
  /// The reference structure's storeys (`reference`) and the sensor noise, side by side.
  void SolveReferenceAndNoise(const std::function<std::vector<std::vector<double>>()>& reference);
  Recursion MakeRecursion(const PhysicalPlant& plant) const;
  VirtualRthsSummary RunWith(double scale, const PhysicalPlant& plant, const Recursion& recursion) const;

  bool mdof_ = false;
  model::Structure structure_;
  model::SpecimenTerm term_ = model::SpecimenTerm::kStiffness;
  model::MdofStructure mdof_structure_;
  lti::Polynomial substructure_impedance_;  // MDOF: the specimen taken out of the structure
  std::optional<lti::TransferFunction> compensator_;
  GroundMotion excitation_;
  VirtualRthsOptions options_;
  double excitation_end_s_ = 0.0;
  std::size_t record_samples_ = 0;
  PhysicalPlant nominal_;
  Recursion recursion_;
  // MDOF central difference as x_{k+1} = A x_k + B x_{k-1} + g ag_k + h f_k (row-major A, B).
  std::vector<double> cd_a_, cd_b_, cd_g_, cd_h_;
  std::optional<lti::TransferFunction> feedback_, feedforward_;  // discrete controllers
  bool instrumented_ = false;
  InstrumentationSummary instrumentation_;
  std::vector<double> displacement_noise_, force_noise_;  // one realisation, the same in every run
  std::vector<std::vector<double>> reference_storeys_;  // the reference structure under the excitation
  // Buffers of the excitation's length kept from run to run (runs may be concurrent, each takes
  // its own): touching fresh pages costs more than the loop itself.
  struct Workspace;
  class WorkspacePool;
  std::shared_ptr<WorkspacePool> workspaces_;
};

/// Where an SDOF loop runs (MDOF loops take their structure from the loop file).
struct SdofSite {
  model::Structure structure;
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
};

/// The virtual RTHS of a loop file, set up in this one place: the physical plant at its nominal
/// values (PhysicalPlantAt; with a `[controller]` the plant alone, driven by the discrete
/// controllers, never the continuous closed tracking loop the analyses take), the loop's
/// `[controller]`, `[instrumentation]` (unless options.instrumentation_enabled is false),
/// `[sampled_data]` conventions and controller rate (over what `options` holds for them), the
/// MDOF structure of the file or the SDOF `site`. `compensator` is the series C(z) or empty.
/// Messages of bad input name the loop file.
VirtualRths MakeVirtualRths(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                    GroundMotion excitation, VirtualRthsOptions options,
                                    const std::optional<SdofSite>& site = std::nullopt);

}  // namespace rths::simulation
