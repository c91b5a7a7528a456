#pragma once
/// @file
/// Tracking-controller design: the free numbers of a loop file's `[controller]` (the feedback PI
/// or PID gains, the feedforward lead's gain, zero and pole) tuned for the largest certified RTHS
/// margin over several loop files at once (the benchmark's four partitioning cases share one
/// controller), subject to the tracking loop's stability over the parameter box, a bound on its
/// tracking error over a band, its phase margin and the series compensator's constraints.

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::design {

/// One tunable number of a `[controller]` block (or of the loop's series compensator), named as
/// `--tune` writes it.
struct ControllerParameter {
  enum class Name {
    kFeedbackKp,       ///< feedback.kp (pi, pid)
    kFeedbackKi,       ///< feedback.ki [1/s] (pi, pid)
    kFeedbackKd,       ///< feedback.kd [s] (pid)
    kFeedbackTf,       ///< feedback.tf, the derivative filter's time constant [s] (pid)
    kFeedforwardGain,  ///< feedforward.gain (lead)
    kFeedforwardZero,  ///< feedforward.zero [rad/s] (lead)
    kFeedforwardPole,  ///< feedforward.pole [rad/s] (lead)
    /// compensator.delay_scale: each loop's series compensator (lae, ic or plc) designed at this
    /// multiple of its own design delay (CompensatorDesignDelayS: the loop file's delay keys, else
    /// its estimated delay), so that the four benchmark cases keep a compensator each, tuned with
    /// the controller; 1 is the loop as written. IC and PLC round the scaled delay to whole samples.
    kCompensatorDelayScale,
    /// A coefficient of a rational block (kind = "rational", in s or in z): feedback.numerator[i],
    /// feedback.denominator[i], feedforward.numerator[i], feedforward.denominator[i], i from 0 at
    /// the highest power, as the loop file writes them.
    kFeedbackNumerator,
    kFeedbackDenominator,
    kFeedforwardNumerator,
    kFeedforwardDenominator,
  };
  Name name = Name::kFeedbackKp;
  int index = -1;  ///< the coefficient's index in a rational block's array; -1 for the named numbers
  static const ControllerParameter kFeedbackKp, kFeedbackKi, kFeedbackKd, kFeedbackTf, kFeedforwardGain, kFeedforwardZero, kFeedforwardPole,
      kCompensatorDelayScale;
  /// True for the coefficients of a rational block.
  bool coefficient() const { return index >= 0; }
  friend bool operator==(const ControllerParameter& a, const ControllerParameter& b) { return a.name == b.name && a.index == b.index; }
  friend bool operator!=(const ControllerParameter& a, const ControllerParameter& b) { return !(a == b); }
};
inline constexpr ControllerParameter ControllerParameter::kFeedbackKp{ControllerParameter::Name::kFeedbackKp, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedbackKi{ControllerParameter::Name::kFeedbackKi, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedbackKd{ControllerParameter::Name::kFeedbackKd, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedbackTf{ControllerParameter::Name::kFeedbackTf, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedforwardGain{ControllerParameter::Name::kFeedforwardGain, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedforwardZero{ControllerParameter::Name::kFeedforwardZero, -1};
inline constexpr ControllerParameter ControllerParameter::kFeedforwardPole{ControllerParameter::Name::kFeedforwardPole, -1};
inline constexpr ControllerParameter ControllerParameter::kCompensatorDelayScale{ControllerParameter::Name::kCompensatorDelayScale, -1};
/// "feedback.kp", "feedback.ki", "feedback.kd", "feedback.tf", "feedforward.gain",
/// "feedforward.zero", "feedforward.pole", "compensator.delay_scale", "feedback.numerator[2]", ...
std::string to_string(ControllerParameter parameter);
/// Parses a comma-separated list of those names (repeats dropped; a coefficient as
/// `feedback.numerator[i]`); throws std::invalid_argument naming an unknown name and the accepted
/// ones.
std::vector<ControllerParameter> ParseControllerParameters(const std::string& list);
/// The parameter's value in a controller. Throws std::invalid_argument naming the loop (`source`)
/// when its block is absent or of a kind without that number (a pi has no kd, a rational block
/// has no named numbers but its coefficients, whose index must be within its array).
double ControllerValue(const model::ControllerDescription& controller, ControllerParameter parameter, const std::string& source);
/// Sets it (the block must have it: ControllerValue; not compensator.delay_scale, which is the
/// loop's: WithDesignValues).
void SetControllerValue(model::ControllerDescription* controller, ControllerParameter parameter, double value);
/// The design delay [s] of the loop's series compensator as compensation::MakeLoopCompensator
/// resolves it (its delay keys, else the estimated delay). Throws std::invalid_argument naming the
/// loop when its compensator is not lae, ic or plc (nothing to scale).
double CompensatorDesignDelayS(const model::LoopDescription& loop);
/// The loop with the free parameters set to `values`: the controller's numbers, and for
/// compensator.delay_scale the compensator's delay_s = value x CompensatorDesignDelayS(loop) (its
/// delay_steps and delay = "auto" dropped).
model::LoopDescription WithDesignValues(const model::LoopDescription& loop, const std::vector<ControllerParameter>& free,
                                        const std::vector<double>& values);
/// The free set when none is named: feedback kp, ki (and kd for a pid) and the feedforward lead's
/// gain and zero, for the blocks the controller has with those kinds. Empty for rational blocks.
std::vector<ControllerParameter> DefaultControllerParameters(const model::ControllerDescription& controller);

/// The range searched for one parameter.
struct ControllerParameterRange {
  ControllerParameter parameter = ControllerParameter::kFeedbackKp;
  double lower = 0.0;  // smallest value searched, in the parameter's unit
  double upper = 1.0;  // largest value searched, > lower
  /// Scanned and refined in log(value) (a range of one sign; lower > 0, or upper < 0 in
  /// log(-value)), else linearly.
  bool log_scale = true;
};
/// The default range around a value v: [v/10, 10 v] for v > 0, [10 v, v/10] for v < 0, both in
/// log scale; compensator.delay_scale [v/2, 2 v]. Throws std::invalid_argument for v = 0 (no
/// scale to take a range from: give one).
ControllerParameterRange DefaultControllerRange(ControllerParameter parameter, double value);

/// The constraints of a controller design. A bound that is infinite is not imposed; the tracking
/// loop's stability (nominal, and certified over the box when the loop has one) always is.
struct ControllerDesignConstraints {
  /// max over 0 < f <= tracking_band_hz of |C(e^{jwT}) T(jw) - 1|, T the closed tracking loop
  /// C_ff C_fb G / (1 + C_fb G) of the nominal plant (model::LoopDescription::ActuatorAt, with the
  /// plant's transport delay) and C the series compensator's C(z) (1 without one), > 0 (infinity:
  /// not imposed). nullopt: the baseline's, the largest over the loops of the loop files' own
  /// controller, so that the design tracks no worse than it (without a bound, the margin grows
  /// without limit as the feedforward's gain falls and the rig stops following its command).
  std::optional<double> max_tracking_error;
  double tracking_band_hz = 20.0;  // upper end of the tracking band [Hz], > 0 and below the controller's Nyquist frequency
  /// Without max_tracking_error: the design tracks no worse than the loop file's own controller at
  /// every frequency of the band, |C T_d - 1|(f) <= max(|C T_b - 1|(f), tracking_floor) on a grid
  /// of kTrackingCurvePoints frequencies in (0, tracking_band_hz] (a bound on the largest error
  /// alone lets a design trade the low-frequency gain for margin: a rig that follows a third of
  /// its command). > 0.
  double tracking_floor = 0.01;
  /// The baseline's |C T_b - 1| on that grid, per loop file (source); filled by DesignController.
  std::map<std::string, std::vector<double>> baseline_tracking_curve;
  /// The smallest phase margin over every gain crossover of the discrete tracking loop
  /// C_fb(z) G_zoh(z) (stability::TrackingMargins::discrete) must be >= this [deg]; -inf: not imposed.
  double min_phase_margin_deg = -std::numeric_limits<double>::infinity();
  /// The series compensator's poles inside |z| <= max_pole_radius, in (0, 1), and its
  /// |C(-1)| <= max_hf_gain, >= 1, for loops that have a `[compensator]` (DesignConstraints).
  double max_pole_radius = std::numeric_limits<double>::infinity();
  double max_hf_gain = std::numeric_limits<double>::infinity();
};

/// Settings of DesignController.
struct ControllerDesignOptions {
  /// The free parameters; empty: DefaultControllerParameters of the first loop's controller.
  std::vector<ControllerParameter> free;
  /// Ranges replacing DefaultControllerRange for the parameters they name.
  std::vector<ControllerParameterRange> ranges;
  ControllerDesignConstraints constraints;
  /// SDOF loops: the ratio margin is the smallest over these natural frequencies [Hz], each > 0.
  std::vector<double> natural_frequencies_hz;
  /// SDOF loops: the specimen term where the loop file gives none.
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  double damping_ratio = 0.02;  // SDOF damping ratio where the loop file gives none, in (0, 1)
  /// Budget: candidate controllers whose RTHS margins are computed (the expensive part; a candidate
  /// that breaks a constraint costs only the constraint checks), >= 1. The search is deterministic,
  /// so the same budget gives the same design on any machine.
  int max_evaluations = 200;
  int scan_points = 9;    // scan values per free parameter along its axis through the start, odd, >= 3
  int refine_starts = 2;  // best distinct points (scan, baseline, combined axis optima) the pattern search starts from, >= 1
  /// The pattern search stops when every step is below this fraction of its parameter's range
  /// (in the scan coordinate: log(value) for a log-scale range), in (0, 1).
  double refine_tolerance = 1e-4;
  /// The certified bounds of the RTHS margins and of the tracking loop over the box, as
  /// `rths margin --loop` computes them (the same defaults, so its answer is the design's).
  stability::RobustBoundOptions robust_bounds;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
};

/// Checks that loops can share one designed controller: at least one, each with a `[controller]`
/// of one sample rate, all MDOF or all SDOF (the objective is the smallest of one kind of
/// margin). Throws std::invalid_argument naming the loop and what differs.
void CheckSharedController(const std::vector<model::LoopDescription>& loops);
/// The start of the search: each free parameter's value in the loops' controllers (they must
/// agree: one controller is designed for all; compensator.delay_scale starts at 1, each loop's own
/// delay). Throws std::invalid_argument naming the parameter and the loop that lacks it or differs.
std::vector<double> ControllerStart(const std::vector<model::LoopDescription>& loops, const std::vector<ControllerParameter>& free);

/// One loop under one candidate controller: its constraints and margins.
struct LoopDesignResult {
  std::string loop;   ///< the loop file (model::LoopDescription::source)
  bool mdof = false;  ///< the margin is MDOF's specimen scale margin (else the SDOF ratio margin)
  /// The certified lower bound of the margin over the loop's parameter box (SDOF: the smallest over
  /// the natural frequencies); 0 where it is not proven. Without a box: the nominal margin.
  double certified_margin = std::numeric_limits<double>::quiet_NaN();
  /// The margin of a concrete plant of the box that is unstable just above it (the bound's upper
  /// end; the nominal margin without a box).
  double upper_bound = std::numeric_limits<double>::quiet_NaN();
  bool certified = false;  ///< every bound of certified_margin is proven (stability::IsCertified); false without a box
  std::string margin_method;  ///< what certified_margin is
  double critical_fn_hz = std::numeric_limits<double>::quiet_NaN();  ///< SDOF: the natural frequency of the smallest bound
  double nominal_margin = std::numeric_limits<double>::quiet_NaN();  ///< at the nominal plant (SDOF: the smallest over fn)
  double tracking_error = std::numeric_limits<double>::quiet_NaN();  ///< ControllerDesignConstraints::max_tracking_error's value
  /// The largest |C T - 1|(f) / max(|C T_b - 1|(f), tracking_floor) over the band's grid (the
  /// pointwise bound against the baseline); NaN when that bound is not imposed.
  double tracking_excess = std::numeric_limits<double>::quiet_NaN();
  /// The smallest phase margin over the discrete tracking loop's gain crossovers [deg]; +inf with
  /// no crossover or no feedback.
  double phase_margin_deg = std::numeric_limits<double>::quiet_NaN();
  bool tracking_stable = false;  ///< the closed tracking loop is stable at nominal (continuous and discrete)
  /// Stable for every plant of the box (certified); nullopt when the loop has no box or no feedback.
  std::optional<bool> tracking_box_stable;
  /// The series compensator's largest pole radius and |C(-1)| (NaN without a compensator).
  double pole_radius = std::numeric_limits<double>::quiet_NaN();
  double hf_gain = std::numeric_limits<double>::quiet_NaN();
  bool margins_computed = false;  ///< the margins above were computed (only for candidates that meet every constraint)
  bool feasible = false;          ///< every constraint met
  /// Every constraint broken: "valid_loop" (the loop file's rules refuse the controller, among
  /// them a continuous closed tracking loop unstable at nominal; nothing else is computed then),
  /// "tracking_stable", "tracking_box_stable", "max_tracking_error", "tracking_no_worse" (the
  /// pointwise bound against the baseline), "min_phase_margin", "max_pole_radius", "max_hf_gain".
  std::vector<std::string> violated;
  std::string message;  ///< why the candidate is not a valid loop (violated "valid_loop"), else empty
};

/// One candidate controller over every loop.
struct ControllerDesignPoint {
  std::vector<double> values;  ///< the free parameters' values, in the order of ControllerDesignSummary::parameters
  /// The smallest certified_margin over the loops (NaN when a constraint is broken).
  double objective = std::numeric_limits<double>::quiet_NaN();
  double upper_bound = std::numeric_limits<double>::quiet_NaN();  ///< the smallest upper_bound over the loops
  bool feasible = false;
  std::vector<LoopDesignResult> per_loop;  ///< in the order of the loops given
};

/// How a controller design ended.
enum class ControllerDesignStatus {
  kConverged,        ///< a feasible design; the pattern search's steps fell below refine_tolerance
  kBudgetExhausted,  ///< a feasible design; max_evaluations ended the search first
  kInfeasible,       ///< no candidate met every constraint; `message` names the ones never met
};
/// converged | budget_exhausted | infeasible.
std::string to_string(ControllerDesignStatus status);

/// The designed controller, the loop files' own (the baseline) beside it, and how it was found.
struct ControllerDesignSummary {
  std::vector<ControllerParameter> parameters;     ///< the free parameters
  std::vector<ControllerParameterRange> ranges;    ///< their ranges
  ControllerDesignPoint design;    ///< the design, every loop recomputed in full
  ControllerDesignPoint baseline;  ///< the loop files' own controller
  /// The design's controller in each loop (the loop's own with the free parameters set).
  std::vector<model::ControllerDescription> controllers;
  /// The design's objective exceeds the baseline's (both certified lower bounds).
  bool better = false;
  /// Proven better: the design's smallest certified lower bound exceeds the baseline's smallest
  /// upper bound (a concrete plant of some loop at which the baseline's margin is that), so the
  /// design's worst case over the loops and their boxes beats the baseline's.
  bool certified_better = false;
  /// Constraints the design sits on (within 0.1 %), with the loop file's name, and range ends
  /// ("feedback.kp_upper").
  std::vector<std::string> active_constraints;
  /// The tracking-error bound imposed (ControllerDesignConstraints::max_tracking_error, or the
  /// baseline's when that is nullopt).
  double max_tracking_error = std::numeric_limits<double>::infinity();
  ControllerDesignStatus status = ControllerDesignStatus::kConverged;
  std::string message;
  /// When infeasible: the constraints no candidate met (named as LoopDesignResult::violated), the
  /// ones most often broken first; when each was met by some candidate, every one broken (they
  /// cannot be met together).
  std::vector<std::string> unmet;
  int candidates = 0;   ///< candidate controllers whose constraints were checked
  int evaluations = 0;  ///< candidates whose RTHS margins were computed (the budget's unit)
  double solve_time_s = 0.0;
  /// The one predicate for "the design can be used": a feasible design was found.
  bool IsUsable() const { return status != ControllerDesignStatus::kInfeasible; }
  /// One line: the objective beside the baseline's, the values, the evaluations.
  std::string BriefReport() const;
  /// The values and, per loop, the margins and constraints of the design and the baseline.
  std::string FullReport() const;
};

/// Maximises the smallest certified margin over the loops (MDOF: the specimen scale margin's
/// certified lower bound, stability::ComputeMdofLoop; SDOF: the ratio margin's, smallest over the
/// natural frequencies, stability::ComputeMarginCurve; each with the loop file's series
/// compensator, as `rths margin --loop` computes them) over the free parameters of the loops'
/// shared controller, subject to the constraints. A scan of each parameter along its axis through
/// the start (the loop files' values, clamped to the ranges) in its scan coordinate, then a
/// pattern search (compass steps with halving and a move along the last successful direction)
/// from the best points. Feasible points rank above infeasible ones, so a candidate that breaks a
/// constraint never becomes the design; from an infeasible start (a bound the baseline breaks)
/// the search first moves to smaller violations (the relative excess of each bound) until it
/// reaches the feasible set. A candidate's margins stop at the first loop whose bound cannot beat
/// the point it is compared with. Throws std::invalid_argument for loops that cannot share a
/// controller (CheckSharedController, ControllerStart) or bad options.
ControllerDesignSummary DesignController(const std::vector<model::LoopDescription>& loops, const ControllerDesignOptions& options = {});

/// The constraints and margins of every loop under a controller given by the values of `free`
/// (the rest of each loop's controller as its file has it), computed in full: what
/// DesignController reports for its design and its baseline.
ControllerDesignPoint EvaluateController(const std::vector<model::LoopDescription>& loops, const std::vector<ControllerParameter>& free,
                                         const std::vector<double>& values, const ControllerDesignOptions& options = {});

}  // namespace rths::design
