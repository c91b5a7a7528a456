#pragma once
/// @file
/// Certified robust margins over a box of physical parameters: a lower bound proven for every
/// plant of the box (branch and bound with zero exclusion along the imaginary axis) and an upper
/// bound that is the margin of a concrete plant of the box, the way MATLAB's `robstab` reports
/// lower and upper bounds with a critical frequency.

#include <functional>
#include <memory>
#include <optional>
#include <limits>
#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "stability/scale_margins.hpp"
#include "uncertainty/box_envelope.hpp"

namespace rths::stability {

/// A loop family over a parameter box whose characteristic polynomials A, B_f, B_d
/// (DelayedAffineLoop) are polynomials in the parameters of at most the given degrees (every
/// parameter enters the benchmark's loop multilinearly: degree 1). The degrees are checked at
/// points of the box that the representation was not built from; a mismatch withdraws the
/// certificate.
struct ParametricLoopFamily {
  std::vector<std::string> names;  ///< the uncertain parameters
  std::vector<double> lower;       ///< the box's lower ends, in the order of names
  std::vector<double> upper;       ///< the box's upper ends
  std::vector<double> nominal;     ///< the nominal plant, inside the box
  std::vector<int> degrees;        ///< the highest power of each parameter in A, B_f and B_d, >= 0
  /// The loop at parameter values (in the order of names). It must not be normalised by a
  /// parameter-dependent factor (a monic denominator would make it rational in the parameters).
  std::function<DelayedAffineLoop(const std::vector<double>&)> loop_at;
  /// Throws std::invalid_argument naming the field.
  void Validate() const;
};

/// The loop of a ParametricLoopFamily evaluated from its polynomial representation (the one the
/// bounds use): thread-safe and free of the symbolic layer, for sampling many plants.
class PolynomialLoopFamily {
 public:
  /// Interpolates the family's loop on its degrees and checks it at points off the grid; nullopt
  /// when the loop is not a polynomial of those degrees (then use family.loop_at).
  static std::optional<PolynomialLoopFamily> Build(const ParametricLoopFamily& family);
  /// The loop at parameter values in the family's order (any values, inside the box or not).
  DelayedAffineLoop At(const std::vector<double>& parameters) const;
  /// A bound of |family.loop_at(q) - At(q)| over the box, per coefficient (in `a`, `b_free`,
  /// `b_delayed`; a missing coefficient bounds by 0) and for the delay (`delay_s`): the residual
  /// measured off the grid or the representation's rounding, whichever is larger, times a safety
  /// factor. The robust bounds add it to their enclosures.
  DelayedAffineLoop ErrorBound() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

/// The true envelope of an actuator over a parameter box:
/// @f$ r(\omega) = \max_{q \in \text{box}} |G_q(j\omega) e^{-j\omega\tau_q} / (G_0(j\omega) e^{-j\omega\tau_0}) - 1| @f$,
/// over vertices, edges and interior, with a certified upper bound at every frequency. The
/// actuator is given as a ParametricLoopFamily whose loop_at(q) holds the denominator D_q in `a`,
/// the numerator N_q in `b_delayed` (`b_free` zero) and the delay tau_q, each a polynomial in the
/// parameters of the family's degrees (checked off the interpolation grid).
class ActuatorBoxEnvelope {
 public:
  /// nullopt (and `message` says why) when the actuator is not a polynomial of those degrees.
  static std::optional<ActuatorBoxEnvelope> Build(const ParametricLoopFamily& actuator, std::string* message = nullptr);

  /// The envelope at one frequency: `lower` is attained by the plant `worst` (in the family's
  /// order), `upper` is proven (no plant of the box exceeds it). Branch and bound over the box:
  /// on a sub-box, E = N e^{-jw(tau - tau_0)} D_0/N_0 - D is its centre plus first-order terms
  /// plus a disc (higher-order parameter terms, the delay's spread, rounding), so
  /// |E| <= |E_c| + sum |e_i| + r_E and |D| >= |D_c| - sum |d_i| - r_D; the sub-box with the
  /// largest bound is split until upper - lower <= relative_tolerance * upper or the budget is spent.
  struct Point {
    double lower = 0.0, upper = 0.0;
    std::vector<double> worst;
    bool at_vertex = false;
    int boxes = 0;
    uncertainty::BoxEnvelopeStatus status = uncertainty::BoxEnvelopeStatus::kCertified;
  };
  Point At(double omega_rad_s, const uncertainty::BoxEnvelopeOptions& options = {}) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

/// Options of the robust bounds.
struct RobustBoundOptions {
  double relative_tolerance = 0.01;  // stop when upper - lower <= relative_tolerance * upper, > 0
  int max_boxes = 20000;             // budget: parameter sub-boxes examined, >= 1
  /// Budget: wall-clock time [s], > 0. Generous, so that the box budget (deterministic) is what
  /// normally ends a run and the same inputs give the same bounds on any machine.
  double max_time_s = 300.0;
  int cells_per_decade = 30;         // initial frequency cells per decade of the sweep, >= 4
  int max_cell_depth = 48;           // halvings of one initial frequency cell, >= 1
  double delay_max_s = 1.0;          // delay bounds are searched on [0, delay_max_s] [s], > 0
  void Validate() const;
};

/// How a robust bound computation ended.
enum class RobustBoundStatus {
  kConverged,        ///< upper - lower <= relative_tolerance * upper
  kBudgetExhausted,  ///< the lower bound is proven but the gap is above the tolerance
  kNotPolynomial,    ///< the loop is not a polynomial of the declared degrees: no certificate
  kUnstableNominal,  ///< the nominal loop is unstable without the specimen (or at the scale of a delay bound)
  /// A NaN or an infinity was met (the loop at a point of the box, the interpolated coefficients,
  /// a frequency cell's enclosure or a plant's margin): no certificate.
  kNonFinite,
};
std::string to_string(RobustBoundStatus status);

/// Lower and upper bounds of a margin over a parameter box.
struct RobustBoundSummary {
  std::string margin = "scale";  ///< "scale" (SDOF ratio p, MDOF specimen scale) or "delay_s"
  /// Certified: every plant of the box is stable for every scale in [0, lower_bound] (or every
  /// extra delay in [0, lower_bound] at the given scale).
  double lower_bound = 0.0;
  /// The margin of the plant `worst_parameters`, which is unstable just above it.
  double upper_bound = 0.0;
  double gap = 0.0;           ///< upper_bound - lower_bound
  double relative_gap = 0.0;  ///< gap / upper_bound (0 when upper_bound = 0)
  bool limited = false;       ///< the upper bound is a crossing (not the end of the searched range)
  double crossing_frequency_hz = std::numeric_limits<double>::quiet_NaN();  ///< the worst plant's crossing [Hz]
  model::ParameterValues worst_parameters;  ///< the plant that sets the upper bound
  bool certified = false;     ///< the lower bound is proven (false for kNotPolynomial and kNonFinite)
  std::string method;
  RobustBoundStatus status = RobustBoundStatus::kConverged;
  std::string message;
  int boxes = 0;              ///< parameter sub-boxes examined
  long frequency_cells = 0;   ///< frequency cells evaluated, over all boxes
  int plants_evaluated = 0;   ///< concrete plants whose exact margin was computed
  double solve_time_s = 0.0;
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// The one predicate for "certified": the lower bound is proven (`certified`), finite and >= 0.
/// Every output (tables, JSON, studies) asks this, never the field alone.
inline bool IsCertified(const RobustBoundSummary& s) { return s.certified && s.lower_bound >= 0.0 && s.lower_bound <= 1e300; }

/// The largest scale L in [0, scale.scale_max] such that every plant of the box is stable for
/// every scale in [0, L]. Zero exclusion: the nominal A is Hurwitz, and on every frequency cell
/// [w0, w1] (and on the cells in x = 1/w beyond the sweep, with the polynomials reversed) and
/// every parameter sub-box, chi(jw; lambda, q) = A + lambda B lies in discs whose centre is the
/// sub-box's centre plant at the cell's centre frequency and whose radius bounds, rigorously, the
/// parameter terms of the centred polynomial and the Taylor remainder in frequency (plus the
/// delay's rotation |e^{-j d tau} - 1| <= tau |d|); the discs exclude 0 for lambda below the
/// smallest positive root of |a + lambda b|^2 = (r_A + lambda r_B)^2. Branch and bound splits the
/// sub-box with the smallest bound; the upper bound is the exact margin (ComputeScaleMargin) of
/// the worst plant met (the nominal, the vertices and every sub-box centre).
RobustBoundSummary ComputeRobustScaleBound(const ParametricLoopFamily& family, const ScaleMarginOptions& scale = {},
                                           const RobustBoundOptions& options = {});

/// The largest extra transport delay D such that every plant of the box is stable at `scale` for
/// every extra delay in [0, D]: the same discs, with the delayed term rotated by e^{-j phi},
/// phi in [0, w1 D], must keep 0 out. The upper bound is ComputeDelayMargin of the worst plant.
RobustBoundSummary ComputeRobustDelayBound(const ParametricLoopFamily& family, double scale = 1.0,
                                           const ScaleMarginOptions& sweep = {}, const RobustBoundOptions& options = {});

}  // namespace rths::stability
