#pragma once
/// @file
/// The margins of a loop description (model::LoopDescription): SDOF curves over natural
/// frequency and the MDOF stability summary, for any actuator and compensator.

#include <limits>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "stability/scale_margins.hpp"
#include "stability/robust_bounds.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::stability {

/// The smallest margin over the corners of the uncertainty box (model::LoopDescription::Vertices).
/// A vertex answer is an upper bound of the margin over the box, never a certified lower bound:
/// `certified` stays false.
struct VertexMargin {
  double scale = 0.0;  ///< the smallest margin over the corners
  double crossing_frequency_hz = std::numeric_limits<double>::quiet_NaN();  ///< of the worst corner; NaN when not limited
  bool limited = false;
  model::ParameterValues worst_parameters;  ///< the worst corner; empty when no corner limits the margin
  int vertices = 0;
  bool certified = false;
  std::string method = "vertices of the uncertainty box (an upper bound, not certified)";
};

/// Options of the loop analyses.
struct MarginOptions {
  std::vector<double> natural_frequencies_hz{1.0};  // SDOF: natural frequencies [Hz], each > 0
  double damping_ratio = 0.02;  // SDOF damping ratio when the loop file gives none, in (0, 1)
  bool compute_robust = true;      // the robust margin (Eq. 8) with the weight given to the analysis
  /// The smallest margin over the box's corners (vertex_bound) and, on the Eq. 1 family
  /// (ChooseEngine), the exact margin over the box by the Edge Theorem (parametric_exact).
  bool compute_parametric = true;
  ParametricMarginOptions parametric_exact;
  /// Certified lower and upper bounds over the whole box (robust_bounds.hpp) for every margin.
  bool compute_robust_parametric = true;
  /// MDOF: with compute_robust_parametric, also the delay margin's certified bounds (robust_delay);
  /// false leaves them out (a design that maximises the specimen scale margin needs only robust_scale).
  bool compute_robust_delay = true;
  RobustBoundOptions robust_bounds;
  double mdof_scale_max = 1000.0;  // MDOF: the specimen scales searched, [0, mdof_scale_max]
  RobustMarginOptions robust;
  ScaleMarginOptions scale;
  /// A progress bar on stderr for SDOF curves of at least kMarginCurveProgressPoints frequencies.
  bool progress = false;
  void Validate() const;
};

/// One SDOF natural frequency.
struct MarginPoint {
  double fn_hz = 0.0;
  ScaleMargin nominal;
  std::optional<RobustMargin> robust;
  std::optional<VertexMargin> vertex_bound;  ///< the smallest margin over the box's corners (not certified)
  /// The exact margin over the box (Edge Theorem), computed only where it is exact: the Eq. 1
  /// family over its Eq. 13 box (ChooseEngine).
  std::optional<ParametricMargin> parametric_exact;
  std::optional<RobustBoundSummary> robust_parametric;  ///< the ratio's certified bounds over the box
};

/// An SDOF margin curve of a loop description.
struct MarginCurve {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::string weight;
  bool weight_covers_box = false;  ///< uncertainty::Weight::covers_box of the weight used
  std::string weight_coverage;     ///< uncertainty::Weight::coverage of the weight used
  std::string compensator = "none";
  double delay_s = 0.0;
  std::vector<MarginPoint> points;
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// The margins of an SDOF loop at each natural frequency. `compensator` is the continuous
/// (Tustin) equivalent placed before the actuator, not perturbed with it.
MarginCurve ComputeMarginCurve(const model::LoopDescription& loop, model::SpecimenTerm term,
                               const uncertainty::Weight& weight, const std::optional<lti::TransferFunction>& compensator,
                               const std::string& compensator_name, const MarginOptions& options = {});

/// The stability of an MDOF loop at the design scale lambda = 1.
struct MdofLoopSummary {
  bool stable = false;  ///< stable at lambda = 1
  ScaleMargin specimen_scale;  ///< specimen_scale_margin: the largest lambda with the loop stable on [0, lambda]
  DelayMargin delay;           ///< delay_margin_s at lambda = 1
  std::optional<VertexMargin> vertex_bound;  ///< the smallest specimen_scale_margin over the box's corners
  std::optional<RobustBoundSummary> robust_scale;  ///< specimen_scale_margin's certified bounds over the box
  std::optional<RobustBoundSummary> robust_delay;  ///< delay_margin_s's certified bounds over the box (lambda = 1)
  std::string compensator = "none";
  double delay_s = 0.0;
  int dofs = 0;
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// The loop of x_m = G C e^{-s tau} x_d, x_d = -H f_e, f_e = lambda Z_e x_m (see MakeMdofLoop),
/// with the numerical substructure nominal at every corner of the box.
MdofLoopSummary ComputeMdofLoop(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                const std::string& compensator_name, const MarginOptions& options = {});

/// A family over the loop's uncertainty box (model::LoopDescription::Box: names, ends, nominal,
/// degrees) whose loop at parameter values (in the box's order) is `at` of those values by name.
ParametricLoopFamily LoopBoxFamily(const model::LoopDescription& loop, std::function<DelayedAffineLoop(const model::ParameterValues&)> at);

/// The SDOF loop family over the loop's uncertainty box (model::LoopDescription::Box), the
/// compensator nominal. Empty names when nothing is uncertain.
ParametricLoopFamily MakeSdofFamily(const model::LoopDescription& loop, const model::Structure& structure, model::SpecimenTerm term,
                                    const std::optional<lti::TransferFunction>& compensator);
/// The MDOF loop family over the box; the numerical substructure (`receptance`) stays nominal.
ParametricLoopFamily MakeMdofFamily(const model::LoopDescription& loop, const lti::TransferFunction& receptance,
                                    const std::optional<lti::TransferFunction>& compensator);

/// The weight named `spec` for a loop description: `paper` (Eq. 14 from the actuator's poles),
/// `envelope` (the corners' envelope, model::LoopDescription::Vertices; it does not cover the
/// box's interior and says so), `box-envelope` (the true envelope over the whole box, certified:
/// uncertainty::BoxEnvelopeWeight for the Eq. 13 box of an Eq. 1 actuator, else
/// LoopBoxEnvelopeWeight over the named parameters). Throws
/// std::invalid_argument for another name, or `envelope` with nothing uncertain.
/// The loop's actuator as a ParametricLoopFamily for ActuatorBoxEnvelope: D_q in `a`, N_q in
/// `b_delayed`, the delay (a formula in the parameters or the number) in `delay_s`.
ParametricLoopFamily ActuatorFamily(const model::LoopDescription& loop);

/// The true envelope of the loop's actuator over its box as a weight ("box-envelope"): |W(jw)| is
/// ActuatorBoxEnvelope's certified upper bound at every frequency it is evaluated at. Throws
/// std::invalid_argument when nothing is uncertain or the actuator is not polynomial in the
/// parameters (no certificate).
uncertainty::Weight LoopBoxEnvelopeWeight(const model::LoopDescription& loop, const uncertainty::BoxEnvelopeOptions& options = {});

uncertainty::Weight MakeLoopWeight(const std::string& spec, const model::LoopDescription& loop,
                                   const uncertainty::PaperWeightOptions& paper = {});
/// MakeLoopWeight with, for `fitted:N`, the summary of the fit (order, coefficients, status) and
/// its time: the one weight choice of every command.
uncertainty::WeightChoice ChooseLoopWeight(const std::string& spec, const model::LoopDescription& loop,
                                           const uncertainty::PaperWeightOptions& paper = {});

}  // namespace rths::stability
