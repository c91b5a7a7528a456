#pragma once
/// @file
/// Compensator design: the free parameters of a delay compensator (LAE, IC, PLC or a custom
/// second-order family) tuned for the largest certified margin at one natural frequency, subject
/// to the lab's constraints on the compensator's poles, its noise gain and the tracking of the
/// compensated actuator.

#include <complex>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "compensation/compensator.hpp"
#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/rths_loop.hpp"
#include "model/servo_model.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"

namespace rths::design {

/// The compensator whose parameters are designed.
enum class DesignFamily {
  kLae,  ///< LAE (Table 2): lead time tau free; beta, gamma on request
  kIc,   ///< IC (Eq. 18): its whole number of delay steps n free
  kPlc,  ///< PLC (Eq. 19): W1, W2 free at a fixed alpha; alpha on request
  /// The second-order FIR predictor with unit DC gain
  /// @f[ C(z) = c_0 + c_1 z^{-1} + c_2 z^{-2}, \quad c_0 + c_1 + c_2 = 1, @f]
  /// parametrised by its lead L = -(c_1 + 2 c_2) [steps] (the slope of its phase at DC) and its
  /// curvature kappa = (c_1 + 4 c_2)/L^2; kappa = 1 extrapolates quadratics exactly (it is LAE's
  /// beta = 0 form with tau = L dt), kappa = 0 is linear extrapolation. Built as a custom C(z).
  kCustomFamily,
};
/// lae | ic | plc | custom-family.
std::string to_string(DesignFamily family);
/// Parses lae|ic|plc|custom-family; throws std::invalid_argument naming the accepted values.
DesignFamily ParseDesignFamily(const std::string& text);

/// One free parameter of a design.
enum class FreeParameter {
  kLeadTime,    ///< LAE's tau [s]
  kBeta,        ///< LAE's Newmark beta, [0, 0.5]
  kGamma,       ///< LAE's Newmark gamma, [0.5, 1]
  kDelaySteps,  ///< IC's n (integer)
  kW1,          ///< PLC's W1
  kW2,          ///< PLC's W2
  kAlpha,       ///< PLC's alpha (integer)
  kLeadSteps,   ///< custom family's lead L [steps]
  kCurvature,   ///< custom family's curvature kappa
};
/// The JSON name: tau_s, beta, gamma, delay_steps, w1, w2, alpha, lead_steps, curvature.
std::string to_string(FreeParameter parameter);
/// The free parameters a family always has (LAE: tau; IC: n; PLC: W1, W2; custom: L, kappa).
std::vector<FreeParameter> BaseParameters(DesignFamily family);
/// The parameters that `--free` may add (LAE: beta, gamma; PLC: alpha; none for the others).
std::vector<FreeParameter> OptionalParameters(DesignFamily family);
/// Parses the names of `--free` ("beta,gamma", "alpha") for a family; throws std::invalid_argument
/// naming the unknown name and the accepted ones.
std::vector<FreeParameter> ParseFreeParameters(const std::string& list, DesignFamily family);

/// Which margin is maximised.
enum class DesignObjective {
  kRobust,      ///< the robust margin of Eq. (8) for the given weight
  kParametric,  ///< the exact parametric margin over the box (Edge Theorem)
  kNominal,     ///< the nominal margin
};
/// robust | parametric | nominal.
std::string to_string(DesignObjective objective);
/// The margin's JSON name, as `rths margin` writes it: robust | parametric_exact | nominal.
std::string MarginName(DesignObjective objective);
DesignObjective ParseDesignObjective(const std::string& text);

/// The range searched for one free parameter.
struct ParameterRange {
  FreeParameter parameter = FreeParameter::kLeadTime;
  double lower = 0.0;  // smallest value searched, in the parameter's unit
  double upper = 1.0;  // largest value searched, > lower
  bool integer = false;  // only whole numbers (IC's n, PLC's alpha)
};

/// The lab's constraints on a design. A bound that is infinite is not imposed.
struct DesignConstraints {
  /// Every pole of C(z) inside |z| <= max_pole_radius, in (0, 1). Whatever this is, a design
  /// must be a stable compensator (every pole strictly inside the unit circle).
  double max_pole_radius = std::numeric_limits<double>::infinity();
  /// |C(-1)|, the gain at the Nyquist frequency (noise amplification), >= 1 (C(1) = 1).
  double max_hf_gain = std::numeric_limits<double>::infinity();
  /// max over 0 < f <= tracking_band_hz of |C(e^{jwT}) G(jw) - 1| on the nominal actuator, > 0.
  double max_tracking_error = std::numeric_limits<double>::infinity();
  double tracking_band_hz = 20.0;  // upper end of the tracking band [Hz], > 0 and below Nyquist
};

/// Settings of DesignCompensator.
struct DesignOptions {
  DesignFamily family = DesignFamily::kLae;            // which compensator
  std::vector<FreeParameter> extra_free;               // parameters added to the family's base ones (OptionalParameters)
  DesignObjective objective = DesignObjective::kRobust;  // which margin is maximised
  /// The compensator's delay in steps: PLC's alpha when it is not free; the paper setting of
  /// every family (LAE tau = delay_steps dt, IC n = delay_steps, custom L = delay_steps); the
  /// default ranges scale with it. >= 1.
  int delay_steps = 24;
  double sample_rate_hz = 2000.0;  // controller rate 1/dt [Hz], > 0
  double beta = 0.0;   // LAE's beta when it is not free
  double gamma = 0.5;  // LAE's gamma when it is not free
  double w1 = 3.0;     // PLC's W1 of the paper setting (Eq. 20)
  double w2 = 2.0;     // PLC's W2 of the paper setting (Eq. 20)
  double damping_ratio = 0.02;  // structural damping ratio xi, in (0, 1)
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;  // the specimen term
  DesignConstraints constraints;
  /// Ranges replacing the defaults of DefaultRange for the parameters they name.
  std::vector<ParameterRange> ranges;
  /// Scan points per free parameter with 1, 2 and 3 free parameters (integer parameters with
  /// fewer values than this are scanned at every value). Each >= 3.
  int scan_points_1d = 41;
  int scan_points_2d = 25;
  int scan_points_3d = 9;
  int refine_starts = 3;  // best scan points from which the pattern search starts (and the paper setting when feasible), >= 1
  /// The pattern search stops when every real parameter's step is below this fraction of its
  /// range; a constraint met at the last point but broken one step further is then bisected to
  /// within boundary_tolerance of the range (constraints are cheap, margins are not).
  double refine_tolerance = 1e-4;
  double boundary_tolerance = 1e-7;
  /// Also compute the margin of scanned designs that are stable but break a constraint (for
  /// figures of the feasible region); they never become the design.
  bool evaluate_infeasible = false;
  stability::RobustMarginOptions robust;
  stability::ParametricMarginOptions parametric;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
};

/// The default range of a parameter: LAE tau in [dt, 3 delay_steps dt]; beta [0, 0.5]; gamma
/// [0.5, 1]; IC n in 1..3 delay_steps; PLC W1 in [1, 12] (W1 > 1 is needed for stability),
/// W2 in [-12, 12], alpha in 1..3 delay_steps; custom L in [0.5, 3 delay_steps], kappa in [-0.5, 1.5].
ParameterRange DefaultRange(FreeParameter parameter, const DesignOptions& options);

/// The compensator settings of a family at the given values of its free parameters (in the
/// order of `parameters`); fixed ones from `options`. Custom family: kind kCustom with
/// numerator {c0, c1, c2} over z^2.
compensation::CompensatorOptions CompensatorOptionsAt(const DesignOptions& options, const std::vector<FreeParameter>& parameters,
                                                      const std::vector<double>& values);
/// The paper setting of a family (LAE tau = delay_steps dt with beta, gamma of the options; IC
/// n = delay_steps; PLC W1, W2 of the options with alpha = delay_steps; custom L = delay_steps,
/// kappa = 1), as values of `parameters`.
std::vector<double> PaperSetting(const DesignOptions& options, const std::vector<FreeParameter>& parameters);

/// The largest |pole| of C(z) (0 for an FIR C(z)).
double PoleRadius(const lti::TransferFunction& discrete);
/// |C(-1)|, the gain at the Nyquist frequency.
double NyquistGain(const lti::TransferFunction& discrete);
/// max over 0 < f <= band_hz of |C(e^{jwT}) G(jw) - 1| (uniform grid of 200 points, the largest
/// refined by golden-section search between its neighbours).
double TrackingError(const lti::TransferFunction& discrete, const model::ServoModel& servo, double band_hz);
/// The same for any actuator's frequency response G(jw) e^{-jw tau} (w in rad/s).
double TrackingError(const lti::TransferFunction& discrete, const std::function<std::complex<double>(double)>& actuator, double band_hz);

/// How a design ended.
enum class DesignStatus {
  kOk,          ///< a design that meets every constraint
  kInfeasible,  ///< no scanned design meets the constraints; `message` names the one(s) that cannot be met
};
std::string to_string(DesignStatus status);

/// One candidate design: its parameters, constraint values and margin.
struct DesignSample {
  std::vector<double> values;   ///< free parameter values, in the order of DesignSummary::parameters
  double pole_radius = 0.0;
  double hf_gain = 0.0;
  double tracking_error = 0.0;  ///< NaN when the tracking constraint is not imposed
  bool stable = true;           ///< every pole of C(z) strictly inside the unit circle
  bool feasible = false;        ///< stable and every constraint met
  double margin = std::numeric_limits<double>::quiet_NaN();  ///< NaN when not evaluated
};

/// The best design at one natural frequency and how it was found.
struct DesignSummary {
  DesignFamily family = DesignFamily::kLae;
  DesignObjective objective = DesignObjective::kRobust;
  double fn_hz = 0.0;
  std::string weight;                       ///< the robust objective's weight
  /// What the margin is: the Edge Theorem's exact margin over the Eq. 13 box, or, outside the
  /// Eq. 1 family, the certified lower bound over the loop's box (parametric objective).
  std::string margin_method;
  std::vector<FreeParameter> parameters;    ///< the free parameters
  std::vector<ParameterRange> ranges;       ///< their ranges
  DesignStatus status = DesignStatus::kOk;
  std::string message;                      ///< why infeasible, or empty
  /// When infeasible: the constraints no scanned stable design meets (max_pole_radius,
  /// max_hf_gain, max_tracking_error), or all imposed ones when each can be met alone; empty when
  /// no scanned design is even stable.
  std::vector<std::string> unmet;
  /// The design: its free parameter values, constraint values and margin (recomputed through
  /// compensation::MakeCompensator and stability::ComputeEq1MarginCurve, the path of `rths margin`).
  DesignSample best;
  compensation::CompensatorOptions compensator;  ///< the design's compensator settings
  lti::TransferFunction discrete;                ///< its C(z)
  std::vector<std::string> active_constraints;   ///< constraints and range bounds the design sits on
  /// The paper setting of the same family, through the same path, for comparison.
  DesignSample paper;
  compensation::CompensatorOptions paper_compensator;
  std::vector<DesignSample> scan;  ///< the coarse scan
  int candidates = 0;              ///< designs whose constraints were computed
  int evaluations = 0;             ///< margins computed
  double solve_time_s = 0.0;
  /// One line: family, fn, margin, parameters.
  std::string BriefReport() const;
  /// The design, its constraints and the paper setting.
  std::string FullReport() const;
};

/// Maximises the objective's margin over the free parameters at one natural frequency subject to
/// the constraints: a scan of every free parameter over its range (1-3 parameters), then a
/// pattern search (compass search with step halving, integer parameters by steps of 1) from the
/// best feasible scan points; infeasible candidates are refused, so a bound that limits the
/// design is approached to within `refine_tolerance` of its range. Equal margins (within 1e-9;
/// margins saturate at 1) are ranked by the smaller noise gain |C(-1)|. `box` gives the
/// parametric objective's box, `weight` the robust one's. The servo's loop is that of
/// model::RthsLoop with the compensator's Tustin equivalent before the actuator.
DesignSummary DesignCompensator(const model::ServoModel& servo, const model::ParameterBox& box, const uncertainty::Weight& weight,
                                double fn_hz, const DesignOptions& options = {});

/// The same design for any SDOF loop description. stability::ChooseEngine decides: on the Eq. 1
/// family over its Eq. 13 box this is the Eq. 1 design above (the fast path, the same numbers);
/// otherwise the margins are those of stability::ComputeMarginCurve (the path of
/// `rths margin --loop`), the parametric objective being the certified lower bound over the
/// loop's own box (0 where it is not proven), and the tracking constraint uses the actuator with
/// its transport delay.
DesignSummary DesignCompensator(const model::LoopDescription& loop, const uncertainty::Weight& weight, double fn_hz,
                                const DesignOptions& options = {});

/// The objective's margin of one compensator, through stability::ComputeEq1MarginCurve (the path
/// of `rths margin`) with the compensator's Tustin equivalent.
double MarginOf(const compensation::Compensator& compensator, const model::ServoModel& servo, const model::ParameterBox& box,
                const uncertainty::Weight& weight, double fn_hz, const DesignOptions& options);
/// The same for a loop description, through stability::ComputeMarginCurve.
double MarginOf(const compensation::Compensator& compensator, const model::LoopDescription& loop, const uncertainty::Weight& weight,
                double fn_hz, const DesignOptions& options);

}  // namespace rths::design
