#pragma once
/// @file
/// Margin curves over natural frequency (Figs. 8, 10, 13, 17-19).

#include <optional>
#include <string>
#include <vector>

#include "model/rths_loop.hpp"
#include "stability/margins.hpp"
#include "stability/robust_bounds.hpp"
#include "uncertainty/weight.hpp"

namespace rths::stability {

/// Options of ComputeEq1MarginCurve.
struct Eq1MarginCurveOptions {
  std::vector<double> natural_frequencies_hz{1.0};  // the structure's natural frequencies [Hz], each > 0
  double damping_ratio = 0.02;  // the structure's damping ratio xi, in (0, 1); the paper uses 0.02
  bool compute_robust = true;       // the robust margin of Eq. (8) with the given weight
  bool compute_parametric = true;   // the exact parametric margin over the box
  /// Certified lower and upper bounds over the Eq. 13 box by branch and bound (robust_bounds.hpp),
  /// beside the Edge Theorem's margin.
  bool compute_robust_parametric = false;
  RobustBoundOptions robust_bounds;
  RobustMarginOptions robust;
  ParametricMarginOptions parametric;
  /// A progress bar on stderr (when it is a terminal) for curves of at least
  /// kMarginCurveProgressPoints natural frequencies.
  bool progress = false;
  /// Throws std::invalid_argument naming the field and value.
  void Validate() const;
};

/// Curves with this many natural frequencies or more show progress (Eq1MarginCurveOptions::progress).
inline constexpr std::size_t kMarginCurveProgressPoints = 50;

/// True for a margin of 1: no ratio in [0, 1] fails, so there is no destabilising plant, vertex
/// or critical frequency to report (tables print "—", JSON null).
inline bool NothingFails(double ratio) { return ratio >= 1.0; }

/// The three margins at one natural frequency.
struct Eq1MarginPoint {
  double fn_hz = 0.0;
  NominalMargin nominal;
  std::optional<RobustMargin> robust;
  std::optional<ParametricMargin> parametric;
  std::optional<RobustBoundSummary> robust_parametric;  ///< certified bounds over the box
};

/// A margin curve and how it was obtained.
struct Eq1MarginCurve {
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::array<double, 4> servo{};   ///< nominal {a3, a2, a1, a0}
  double relative_half_width = 0.10;
  double damping_ratio = 0.02;
  std::string weight;              ///< weight name
  bool weight_covers_box = false;  ///< the weight is proven to cover the box (uncertainty::Weight::covers_box)
  std::string weight_coverage;     ///< what was checked of the weight's coverage; robust margins are certified over the box only when it covers it
  std::string compensator = "none";
  std::vector<Eq1MarginPoint> points;
  double solve_time_s = 0.0;
  /// One line: term, weight, compensator, range of margins.
  std::string BriefReport() const;
  /// A table with one row per natural frequency.
  std::string FullReport() const;
};

/// The SDOF loop family over the Eq. 13 box (a3..a0 within the box, a0 also in the numerator),
/// for ComputeRobustScaleBound.
ParametricLoopFamily MakeCoefficientBoxFamily(const model::RthsLoop& loop, const model::ParameterBox& box);

/// Nominal, robust and exact parametric margins at each natural frequency for one specimen term.
/// `compensator`, when given, is the continuous (Tustin) equivalent placed before the actuator;
/// it is not perturbed with the servo.
Eq1MarginCurve ComputeEq1MarginCurve(const model::ServoModel& servo, model::SpecimenTerm term,
                                     const model::ParameterBox& box, const uncertainty::Weight& weight,
                                     const std::optional<lti::TransferFunction>& compensator,
                                     const std::string& compensator_name, const Eq1MarginCurveOptions& options = {});

}  // namespace rths::stability
