#pragma once
/// @file
/// The virtual RTHS of any loop (model::LoopDescription): the time-domain loop at the controller
/// rate for an actuator of any order with a transport delay of whole and fractional samples, any
/// C(z), an SDOF structure (model::SubstructureIntegrator) or an MDOF numerical substructure
/// (central difference on its matrices), with the `[sampled_data]` conventions of
/// stability/loop_sampled_data.hpp.
///
/// Step k: the force f_k is formed (reconstructed from x_m,k, x_m,k-1, x_m,k-2, or measured:
/// the physical specimen's force on the continuous achieved displacement at k T, before the new
/// command); the integrator takes f_{k-d} (d = computation_delay_steps) and ag_k and returns the
/// desired interface displacement x_{k+1}; C(z) turns it into the command u_k, held over
/// [k T, (k+1) T); the actuator state advances through e^{A T} with the delayed commands u_{k-m-1}
/// (over the first f T of the interval) and u_{k-m} (the rest), tau = (m + f) T.
/// The actuator runs as a state recursion (stability::DelayedZeroOrderHold's Phi, Gamma0, Gamma1),
/// not as the transfer function the margin uses.
///
/// MDOF ground motion: the effective force is -M 1 ag (M the whole structure's mass, so the
/// specimen's own inertia is in the numerical side's excitation); SDOF: per unit mass, as
/// simulation::VirtualRths.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/reference_response.hpp"
#include "simulation/stability_verdict.hpp"

namespace rths::simulation {

/// Settings of a virtual RTHS of any loop.
struct LoopVirtualRthsOptions {
  double sample_rate_hz = 2000.0;  // controller rate [Hz]; the excitation's rate must equal it
  /// SDOF integrator; MDOF loops use the central difference only.
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;
  model::SampledDataConventions conventions;  // computation delay and specimen force
  /// After the excitation, the run stops as diverged once |x_d| exceeds this multiple of its peak
  /// during the excitation (or of 1e-12 when that is zero), > 1.
  double divergence_factor = 1e6;
  bool keep_histories = true;       // keep the time histories in the Summary
  StabilityVerdictOptions verdict;  // the stability criterion
  void Validate() const;
};

/// Time histories, sample k at time k T.
struct LoopVirtualRthsHistories {
  std::vector<double> ground_acceleration_m_s2;  ///< ag_k
  std::vector<double> desired_displacement;      ///< x_d,k at the interface DOF
  std::vector<double> command;                   ///< u_k
  std::vector<double> achieved_displacement;     ///< x_m,k
  std::vector<double> specimen_force;            ///< f_k (SDOF: per unit total mass; MDOF: [N])
  std::vector<double> reference_displacement;    ///< SDOF: the whole structure's response (p = 0), ode5; empty for MDOF
  /// The numerical substructure's displacement of every DOF (storey) relative to the ground:
  /// storey_displacement[i][k] = x_i at k T; one row, x_d, for an SDOF structure.
  std::vector<std::vector<double>> storey_displacement;
};

/// The outcome of a run.
struct LoopVirtualRthsSummary {
  bool stable = true;            ///< verdict.stable
  bool diverged = false;         ///< stopped at the divergence limit (or a non-finite value)
  StabilityVerdict verdict;
  double scale = 0.0;            ///< SDOF ratio p or MDOF specimen scale lambda
  double peak_desired = 0.0;     ///< max |x_d|
  double peak_achieved = 0.0;    ///< max |x_m|
  double tracking_nrmse = 0.0;   ///< RMS(x_m - x_d) / RMS(x_d)
  double tracking_peak_error = 0.0;  ///< max |x_m - x_d|
  /// SDOF: max |x_ref| over the simulated span, x_ref the whole structure's response (p = 0,
  /// simulation::SolveReferenceResponse). NaN for MDOF loops (no reference is solved).
  double peak_reference = std::numeric_limits<double>::quiet_NaN();
  /// SDOF: RMS(x_d - x_ref) / RMS(x_ref) over the simulated span; NaN for MDOF loops.
  double reference_nrmse = std::numeric_limits<double>::quiet_NaN();
  std::size_t steps = 0;            ///< samples simulated
  std::size_t steps_requested = 0;  ///< samples of the excitation
  /// max_k |x_i| of every DOF (storey) of the numerical substructure; {peak_desired} for SDOF.
  std::vector<double> peak_storey_displacement;
  double time_step_s = 0.0;
  double excitation_end_s = 0.0;
  double divergence_time_s = std::numeric_limits<double>::quiet_NaN();  ///< when the run stopped as diverged [s]; NaN otherwise
  double elapsed_s = 0.0;           ///< wall-clock time of the run [s]
  std::string conventions;       ///< stability::DescribeConventions
  LoopVirtualRthsHistories histories;  ///< empty unless keep_histories
  std::string BriefReport() const;
  std::string FullReport() const;
  /// time_s, ground_acceleration_m_s2, desired_displacement_m, command_m, achieved_displacement_m,
  /// specimen_force, reference_displacement_m (empty cells for MDOF). Throws std::logic_error when
  /// the histories were not kept.
  std::string HistoriesCsv() const;
};

/// A virtual RTHS of any loop.
class LoopVirtualRths {
 public:
  /// SDOF: the whole structure (fn, xi) and the specimen term; `compensator` discrete at the
  /// controller rate or empty. Throws std::invalid_argument for bad settings, an excitation at
  /// another rate, or a measured force the actuator's relative degree cannot give.
  LoopVirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure, model::SpecimenTerm term,
                  const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation, LoopVirtualRthsOptions options);
  /// MDOF: the whole structure and the specimen impedance Z_e(s) at the interface DOF.
  LoopVirtualRths(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                  const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator, GroundMotion excitation,
                  LoopVirtualRthsOptions options);

  /// Runs at the specimen scale (SDOF ratio p in [0, 1], < 1 for the mass term; MDOF lambda >= 0).
  LoopVirtualRthsSummary Run(double scale) const;

 private:
  void Setup(const lti::TransferFunction& actuator, double delay_s, const lti::Polynomial& force_polynomial);

  bool mdof_ = false;
  model::Structure structure_;
  model::SpecimenTerm term_ = model::SpecimenTerm::kStiffness;
  model::MdofStructure mdof_structure_;
  lti::Polynomial impedance_;
  std::optional<lti::TransferFunction> compensator_;
  GroundMotion excitation_;
  LoopVirtualRthsOptions options_;
  double excitation_end_s_ = 0.0;
  std::optional<ReferenceResponse> reference_;  // SDOF: the whole structure under the excitation
  // Actuator recursion (stability::DelayedZeroOrderHold): state matrices and outputs.
  Eigen::MatrixXd phi_;
  Eigen::VectorXd gamma0_, gamma1_;
  Eigen::RowVectorXd c_x_, c_f_;
  double d_x_ = 0.0, d_f_ = 0.0;
  int whole_steps_ = 0;
};

}  // namespace rths::simulation
