#pragma once
/// @file
/// One description of an RTHS rig (the loop file): named physical parameters, an actuator of any
/// order with an exact transport delay, an SDOF or MDOF structure, the specimen and the
/// compensator. `--servo` / `--servo-preset` build the same object (LoopDescription::FromServo).

#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"
#include "model/structure.hpp"

namespace rths::model {

/// Values of named parameters.
using ParameterValues = std::map<std::string, double>;

/// A named physical parameter of the loop file's `[parameters]` table.
struct LoopParameter {
  std::string name;
  double nominal = 0.0;  ///< nominal value (the plain number of a fixed parameter)
  /// Standard deviation of a normal distribution (> 0), NaN when not given.
  double sigma = std::numeric_limits<double>::quiet_NaN();
  /// The box [lower, upper]
  /// lower < upper, lower <= nominal <= upper); NaN when the parameter has none (fixed, or only a sigma).
  double lower = std::numeric_limits<double>::quiet_NaN();
  double upper = std::numeric_limits<double>::quiet_NaN();
  /// True when the parameter varies (a range, a relative box or a sigma).
  bool IsUncertain() const;
  /// The interval of the box: [lower, upper] when given, else nominal -/+ box_sigmas * sigma,
  /// else the point nominal.
  std::pair<double, double> Box(double box_sigmas) const;
};

/// How the actuator of a loop file is written.
enum class ActuatorForm {
  kPreset,        ///< `preset = "tang2018" | "experimental"` (Eq. 12 / Eq. 22)
  kCoefficients,  ///< `coefficients = [a3, a2, a1, a0]` (Eq. 1)
  kRational,      ///< `numerator = [...]`, `denominator = [...]`, descending powers of s
  kExpression,    ///< `expression = "..."`, a rational function of s and the parameters
};
std::string to_string(ActuatorForm form);

/// The actuator: a rational function of s in the named parameters, times e^{-s delay_s}.
struct ActuatorDescription {
  ActuatorForm form = ActuatorForm::kPreset;
  std::string preset;  ///< kPreset
  /// kCoefficients, kRational: numerator / denominator coefficient formulas (numbers or
  /// expressions in the parameters), descending powers of s. kCoefficients stores Eq. 1's
  /// a0 / (s^4 + a3 s^3 + a2 s^2 + a1 s + a0) this way too.
  std::vector<std::string> numerator;
  std::vector<std::string> denominator;
  std::string expression;  ///< kExpression
  double delay_s = 0.0;    ///< exact transport delay [s], >= 0 (at nominal values when delay_formula is set)
  std::string delay_formula;  ///< `delay_s = "tau"`: the delay as a formula in the parameters (empty: the number)
};

/// The whole reference structure of an MDOF loop (SI units); the numerical substructure is this
/// minus the nominal specimen at the interface DOF.
struct MdofStructure {
  Eigen::MatrixXd mass;       ///< M [kg], symmetric positive definite
  Eigen::MatrixXd damping;    ///< C [N s/m], symmetric
  Eigen::MatrixXd stiffness;  ///< K [N/m], symmetric
  int interface_dof = 0;      ///< 0-based DOF the actuator drives (the file's 1-based key minus one)
  std::size_t dofs() const { return static_cast<std::size_t>(mass.rows()); }
  /// The numerical substructure: this structure minus the specimen impedance m s^2 + c s + k
  /// (`impedance` ascending: k, c, m) at the interface DOF.
  MdofStructure WithoutSpecimen(const lti::Polynomial& impedance) const;
};

/// Compensator settings of the loop file's `[compensator]` table (names as the file's keys).
struct CompensatorDescription {
  std::string kind = "none";  ///< none | lae | ic | plc | custom
  std::vector<double> numerator_z;    ///< custom: descending powers of z
  std::vector<double> denominator_z;
  std::optional<int> delay_steps;     ///< `delay_steps`
  std::optional<double> delay_s;      ///< `delay_s`
  bool delay_auto = false;            ///< `delay = "auto"`: the actuator's estimated delay
  double sample_rate_hz = 2000.0;     ///< controller rate [Hz]
  std::optional<double> beta, gamma, w1, w2;  ///< LAE's Newmark parameters, PLC's weightings
  bool allow_unstable = false;  ///< build an unstable PLC anyway (`--allow-unstable`)
};

/// One block of the `[controller]` table (`feedback` or `feedforward`).
struct ControllerBlock {
  std::string kind;  ///< "pi", "pid", "lead", or "rational" (numerator/denominator)
  double kp = 0.0, ki = 0.0, kd = 0.0;  ///< pi / pid: kp + ki/s + kd s/(tf s + 1)
  double tf = 0.0;                      ///< pid: the derivative filter's time constant [s] (> 0 with kd != 0)
  double gain = 1.0, zero = 0.0, pole = 0.0;  ///< lead: gain (s + zero)/(s + pole), zero and pole in rad/s
  std::vector<double> numerator, denominator;  ///< rational: descending powers of `variable`
  std::string variable = "s";  ///< rational: "s", or "z" at the controller's rate
};

/// A tracking controller around the actuator (the `[controller]` table): the command u =
/// C_fb (y_p - x_m) on the measured displacement x_m, with y_p = C_ff y_n the feedforward on the
/// target y_n, both discrete at `sample_rate_hz`. The RTHS loop then sees the transfer system
/// C_ff C_fb G / (1 + C_fb G) in place of the actuator G (ClosedTrackingLoop); the series
/// compensator stays before it.
struct ControllerDescription {
  std::optional<ControllerBlock> feedback, feedforward;
  double sample_rate_hz = 0.0;           ///< the controller's rate [Hz] (the loop's sample rate)
  std::string discretisation = "tustin";  ///< "tustin" or "zoh": how the s blocks become discrete
  bool present() const { return feedback.has_value() || feedforward.has_value(); }
  /// C(s) of a block; a block given in z is taken back to s by Tustin's substitution (the
  /// continuous analyses' equivalent of it). Unity for an absent block.
  lti::TransferFunction Continuous(const std::optional<ControllerBlock>& block) const;
  /// C(z) of a block at the controller's rate: an s block discretised (`discretisation`), a z
  /// block as given. Unity for an absent block.
  lti::TransferFunction Discrete(const std::optional<ControllerBlock>& block) const;
  /// The closed tracking loop C_ff C_fb G / (1 + C_fb G) of a plant G, continuous (C(s)) or
  /// discrete (C(z), `plant` discrete at the controller's rate), not normalised: numerator
  /// N_ff N_fb N_g and denominator D_ff (D_fb D_g + N_fb N_g), so the coefficients stay
  /// polynomials in the plant's parameters of the plant's degrees.
  lti::TransferFunction ClosedTrackingLoop(const lti::TransferFunction& plant) const;
};

/// Sensors and converters of the virtual RTHS (the `[instrumentation]` table). Every field is
/// optional; an absent one is ideal (no noise, no quantisation, no limit).
struct InstrumentationDescription {
  /// Band-limited white sensor noise as a power [unit^2 s] held over the controller period (each
  /// sample has variance power / T), or as an RMS [unit] per sample; at most one of the two each.
  std::optional<double> displacement_noise_power, displacement_noise_rms;  ///< m^2 s, m
  std::optional<double> force_noise_power, force_noise_rms;                ///< N^2 s, N
  /// The displacement A/D and the command D/A saturate at +- this [m] (the benchmark's 3.8 with unit
  /// sensor gains).
  std::optional<double> converter_range;
  std::optional<double> converter_resolution;  ///< their quantisation interval [m]
  std::optional<int> converter_bits;           ///< or the resolution as 2 range / 2^bits
  /// The force A/D [N]: its own range and resolution, since a load cell's volts span its capacity,
  /// not the displacement channels' metres (the common +-3.8 read as newtons would clip every
  /// specimen force of the benchmark). Absent: the force channel is not saturated or quantised.
  std::optional<double> force_converter_range, force_converter_resolution;
  std::optional<double> force_capacity_n;      ///< the actuator's force capacity [N] (exceedance reported)
  std::uint64_t noise_seed = 1;                ///< seed of the sensor noise
  bool present = false;                        ///< the table was given
  /// Per-sample standard deviations at sample time T (0 when absent).
  double DisplacementNoiseStd(double sample_time_s) const;
  double ForceNoiseStd(double sample_time_s) const;
  /// The quantisation interval of the displacement A/D and command D/A (converter_resolution, or
  /// 2 range / 2^bits; 0 when neither).
  double Resolution() const;
};

/// How the sampled-data (z-domain) loop and the virtual RTHS are timed: `[sampled_data]`.
struct SampledDataConventions {
  /// Whole controller samples between the force measurement and the command computed from it
  /// (0: x_{k+1} is computed from f_k and held over [k, k+1)).
  int computation_delay_steps = 0;
  /// "reconstructed": the specimen force is rebuilt from backward differences of the achieved
  /// displacement (the paper's loop); "measured": the physical specimen's exact force sampled as
  /// a load cell would.
  std::string specimen_force = "reconstructed";
};

/// One corner of the loop's uncertainty box.
struct LoopVertex {
  /// The parameter values of this corner (named parameters), or {a3, a2, a1, a0} of the Eq. 13
  /// coefficient box when the actuator is of a coefficient form without uncertain parameters.
  ParameterValues parameters;
  lti::TransferFunction actuator;  ///< the transfer system's rational part there (LoopDescription::ActuatorAt)
  lti::TransferFunction plant;     ///< the actuator alone there (LoopDescription::PlantAt; = actuator without a controller)
  double delay_s = 0.0;            ///< the transport delay there [s]
  lti::Polynomial impedance;       ///< MDOF: the specimen impedance there (empty for SDOF)
};

/// The uncertainty box as intervals of named parameters: the loop file's uncertain parameters
/// (LoopParameter::Box), or, with none and a preset/coefficient actuator, a3..a0 of the Eq. 13
/// coefficient box. `degrees` is the highest power in which each enters the actuator's numerator
/// and denominator (not normalised), the specimen impedance and a delay formula, so the loop's
/// polynomials (and its delay) are polynomials of at most these degrees in the box's parameters.
/// The parameters are in name order (a0, a1, a2, a3 for the Eq. 13 box), however the loop was written.
struct UncertaintyBox {
  std::vector<std::string> names;
  std::vector<double> lower, upper, nominal;
  std::vector<int> degrees;
  bool coefficient_box = false;  ///< the Eq. 13 box of a3..a0
  std::size_t size() const { return names.size(); }
};

/// A loop file, parsed and validated. Numbers come from LoopDescription's evaluation functions
/// at parameter values (nominal by default), so a parameter shared between blocks (k_e in the
/// actuator and the specimen) is one value everywhere.
class LoopDescription {
 public:
  std::string source = "loop";  ///< file path or "--servo", for messages
  std::vector<LoopParameter> parameters;
  ActuatorDescription actuator;
  double relative_uncertainty = 0.10;  ///< `[uncertainty] relative`: the Eq. 13 box of the coefficient forms
  double box_sigmas = 1.0;             ///< `[uncertainty] box_sigmas`: box half-width of sigma-only parameters
  std::optional<double> damping_ratio;  ///< SDOF `[structure] damping_ratio`
  std::optional<MdofStructure> mdof;    ///< MDOF `[structure]` matrices
  std::optional<SpecimenTerm> term;     ///< SDOF `[specimen] term`
  std::string impedance;                ///< MDOF `[specimen] impedance`, degree <= 2 in s
  CompensatorDescription compensator;
  ControllerDescription controller;        ///< `[controller]`: a tracking controller around the actuator
  InstrumentationDescription instrumentation;  ///< `[instrumentation]`: sensors and converters
  SampledDataConventions sampled_data;

  bool is_mdof() const { return mdof.has_value(); }
  /// The nominal value of every parameter.
  ParameterValues NominalValues() const;
  /// Names of the uncertain parameters, in the order of `parameters` (Box() sorts them by name).
  std::vector<std::string> UncertainParameters() const;
  /// The transfer system the RTHS loop sees at the parameter values (missing names take their
  /// nominal), normalised to a monic denominator: the actuator's rational part, or, with a
  /// `[controller]`, its closed tracking loop C_ff C_fb G / (1 + C_fb G) with the continuous
  /// controllers (ControllerDescription::ClosedTrackingLoop). Every analysis takes this. Throws
  /// std::invalid_argument for a non-proper result, a vanishing denominator or a non-finite
  /// coefficient, naming the actuator.
  lti::TransferFunction ActuatorAt(const ParameterValues& values = {}) const;
  /// The physical actuator (plant) G alone at the parameter values, monic: ActuatorAt without the
  /// controller (the same with none). The virtual RTHS runs the discrete controllers around it.
  lti::TransferFunction PlantAt(const ParameterValues& values = {}) const;
  /// The transport delay [s] at the parameter values (actuator.delay_s unless it is a formula).
  /// Throws std::invalid_argument for a formula that is not a number >= 0 there.
  double DelayAt(const ParameterValues& values = {}) const;
  /// The actuator's numerator and denominator at the parameter values, not normalised, so that
  /// their coefficients are polynomials in the parameters (UncertaintyBox::degrees). For the
  /// Eq. 13 coefficient box, `values` may name a3..a0 (each missing one takes its nominal).
  lti::TransferFunction ActuatorPolynomialsAt(const ParameterValues& values = {}) const;
  /// The plant's numerator and denominator (ActuatorPolynomialsAt without the controller).
  lti::TransferFunction PlantPolynomialsAt(const ParameterValues& values = {}) const;
  /// The box over which robust margins are computed (see UncertaintyBox); empty when nothing is
  /// uncertain.
  UncertaintyBox Box() const;
  /// The specimen impedance Z_e(s) (MDOF) at the parameter values.
  lti::Polynomial ImpedanceAt(const ParameterValues& values = {}) const;

  /// The corners of the uncertainty box: the 2^k combinations of the k uncertain parameters'
  /// box ends (k <= 12), or, with none and a preset/coefficient actuator, the 16 vertices of the
  /// Eq. 13 box of half-width relative_uncertainty. Empty when nothing is uncertain.
  std::vector<LoopVertex> Vertices() const;

  /// The description `--servo` / `--servo-preset` stand for: the coefficient (or preset) form,
  /// SDOF, the Eq. 13 box of half-width `relative_uncertainty`.
  static LoopDescription FromServo(const ServoModel& servo, double relative_uncertainty = 0.10,
                                   const std::string& preset = "");
  /// Checks the blocks against each other (called by the parsers): expressions name known
  /// parameters, the actuator is proper and stable at nominal values, MDOF matrices are
  /// symmetric with M positive definite, the numerical substructure (structure minus the nominal
  /// specimen) stays positive definite, the impedance is of degree <= 2, every uncertain parameter
  /// is used by some block (an unused one would make the box a false comfort). Throws
  /// std::invalid_argument naming the key.
  void Validate() const;
};

}  // namespace rths::model
