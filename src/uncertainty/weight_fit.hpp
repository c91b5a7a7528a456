#pragma once
/// @file
/// Rational weights of order 1-4 fitted by Ipopt to the worst-case vertex envelope (Eqs. 13, 16),
/// with certified coverage.
///
/// The paper's Eq. (14) is a one-parameter guess that its own Table 1 shows to be conservative.
/// Here the weight
/// @f[ W(s) = k \prod_{i=1}^{n} \frac{s + z_i}{s + p_i}, \quad k = e^{g},\ z_i = e^{u_i},\ p_i = e^{v_i} @f]
/// is stable and minimum-phase by construction (real, negative poles and zeros), and Ipopt
/// minimises the mean log gap @f$ \log|W(j\omega)| - \log r(\omega) @f$ over a band subject to
/// @f$ |W(j\omega_i)| \ge r(\omega_i) @f$ on a dense grid, r being the vertex envelope. The result
/// is then certified on a grid ten times denser, whose local maxima of @f$ r/|W| @f$ are refined
/// off the grid by golden-section search; when the worst ratio exceeds 1 the offending
/// frequencies join the constraints and the problem is solved again (up to
/// max_tightening_rounds times, after which the gain is raised by the remaining excess).

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// How a weight fit ended.
enum class WeightFitStatus {
  kSolved,            ///< Ipopt converged and the weight is certified on the dense grid
  kGainRaised,        ///< tightening rounds did not certify the optimum; its gain was raised until certified
  kIterationLimit,    ///< Ipopt stopped at its iteration limit; the best certified weight is returned
  kSolverFailure,     ///< Ipopt failed otherwise (see ipopt_status); the best certified weight is returned
};
/// solved | gain_raised | iteration_limit | solver_failure.
std::string to_string(WeightFitStatus status);

/// Options of FitWeight.
struct WeightFitOptions {
  int order = 2;                     // number of pole/zero pairs n of W, in 1..4
  double band_low_hz = 0.1;          // lower end of the band whose mean gap is minimised [Hz]
  double band_high_hz = 100.0;       // upper end of that band [Hz], > band_low_hz
  double coverage_low_hz = 1e-3;     // |W| >= r is imposed and certified from here [Hz] (robust margin grid's lower end)
  double coverage_high_hz = 1e4;     // ... up to here [Hz] (robust margin grid's upper end)
  int band_points_per_decade = 20;   // density of the objective's grid in the band
  int constraint_points_per_decade = 20;  // density of the coverage constraints |W(jw_i)| >= r(w_i)
  int certification_factor = 10;     // the certification grid is this many times denser than the constraint grid
  int max_tightening_rounds = 4;     // re-solves with the certification's violations added as constraints
  int max_iterations = 300;          // Ipopt's max_iter
  double tolerance = 1e-8;           // Ipopt's tol (the objective is in nepers: 1e-8 is 1e-7 dB)
  bool exact_hessian = true;         // exact (diagonal) Hessian of the Lagrangian; false: limited-memory BFGS
  /// Start from a point scaled to satisfy every constraint (true), or from the raw pole/zero guess,
  /// which usually violates them (false; tests Ipopt's handling of an infeasible start).
  bool feasible_start = true;
  /// The starting zeros z_i and poles p_i [rad/s], each > 0; both empty (the default): zeros and
  /// poles interleaved log-uniformly over the band. Otherwise each must have `order` entries.
  std::vector<double> initial_zeros_rad_s, initial_poles_rad_s;
  /// Throws std::invalid_argument naming the field, its value and the accepted range.
  void Validate() const;
};

/// The figures of merit of one weight against the vertex envelope of a box.
struct WeightFigures {
  double mean_gap_db = 0.0;             ///< mean of 20 log10(|W|/r) over the band's grid [dB]
  double max_coverage_ratio = 0.0;      ///< max of r/|W| over the coverage grid (<= 1: covers)
  double worst_frequency_hz = 0.0;      ///< where that maximum is reached [Hz]
  int band_points = 0;                  ///< points of the band grid
  int coverage_points = 0;              ///< points of the coverage grid
};

/// Figures of a weight over a band (mean gap, log grid with `band_points_per_decade`) and over a
/// coverage range (log grid with `coverage_points_per_decade`). Throws std::invalid_argument
/// for an empty or inverted band, or a box of zero width.
/// An envelope r(w) to cover (e.g. the vertex envelope of a box, or the corners' envelope of a
/// loop file's parameter box), positive [rad/s -> 1].
using EnvelopeFunction = std::function<double(double)>;

/// EvaluateWeight against any envelope.
WeightFigures EvaluateWeight(const Weight& weight, const EnvelopeFunction& envelope, double band_low_hz, double band_high_hz,
                             double coverage_low_hz, double coverage_high_hz, int band_points_per_decade, int coverage_points_per_decade);
WeightFigures EvaluateWeight(const Weight& weight, const model::ParameterBox& box, double band_low_hz,
                             double band_high_hz, double coverage_low_hz, double coverage_high_hz,
                             int band_points_per_decade = 200, int coverage_points_per_decade = 200);

/// The outcome of a weight fit.
struct WeightFitSummary {
  int order = 0;
  double gain = 0.0;                      ///< k
  std::vector<double> zeros_rad_s;        ///< z_i: W has zeros at -z_i [rad/s]
  std::vector<double> poles_rad_s;        ///< p_i: W has poles at -p_i [rad/s]
  lti::TransferFunction transfer_function;  ///< W(s) (monic denominator)
  WeightFigures figures;                  ///< mean gap over the band, coverage certified on the dense grid
  double band_low_hz = 0.0, band_high_hz = 0.0;
  double coverage_low_hz = 0.0, coverage_high_hz = 0.0;
  bool certified = false;                 ///< figures.max_coverage_ratio <= 1
  WeightFitStatus status = WeightFitStatus::kSolved;
  std::string ipopt_status;               ///< Ipopt's return status of the last solve
  std::string message;
  int iterations = 0;                     ///< Ipopt iterations, all solves together
  int solves = 0;                         ///< Ipopt solves (1 + tightening rounds)
  int constraint_points = 0;              ///< constraints of the last solve
  double solve_time_s = 0.0;              ///< wall time of the whole fit, certification included [s]
  /// The fitted weight, named "fitted:N".
  Weight weight() const;
  /// Numerator and denominator coefficients in descending powers of s.
  std::vector<double> NumeratorDescending() const;
  std::vector<double> DenominatorDescending() const;
  /// One line: order, status, mean gap, coverage ratio, time.
  std::string BriefReport() const;
  /// Several lines: the brief report, W(s), the poles and zeros, the grids.
  std::string FullReport() const;
};

/// Fits a rational weight of order options.order to the vertex envelope of `box` with Ipopt and
/// certifies its coverage. Throws std::invalid_argument for bad options, a box whose width is not
/// in (0, 1), or a nominal servo model with a pole in the closed right half-plane (Eq. 1 has no
/// finite zeros). Solver failures come back as a status with the best certified weight. Safe to
/// call from several threads: the Ipopt solves themselves are serialised (sequential MUMPS).
WeightFitSummary FitWeight(const model::ParameterBox& box, const WeightFitOptions& options = {});
/// The same fit against any envelope (the coverage is certified against that envelope only).
WeightFitSummary FitWeight(const EnvelopeFunction& envelope, const WeightFitOptions& options = {});

/// Called by FitWeights after each order is fitted: how many of the orders are done, of how many.
using FitProgress = std::function<void(std::size_t orders_done, std::size_t orders_total)>;

/// FitWeight for each order in `orders` (each in 1..4, increasing), the other options shared.
/// Each order after the first is also started from the previous order's weight with a cancelling
/// pole-zero pair added (so it starts at the previous optimum); the better certified fit is kept,
/// so the mean gap does not grow with the order. `progress`, when given, is called after each order.
std::vector<WeightFitSummary> FitWeights(const EnvelopeFunction& envelope, const std::vector<int>& orders,
                                         const WeightFitOptions& options = {}, const FitProgress& progress = {});
std::vector<WeightFitSummary> FitWeights(const model::ParameterBox& box, const std::vector<int>& orders,
                                         const WeightFitOptions& options = {}, const FitProgress& progress = {});

namespace detail {

/// The log-magnitude of the parametrised weight, x = {g, u_1..u_n, v_1..v_n}:
/// @f$ \log|W(j\omega)| = g + \sum_i \tfrac12\log(\omega^2+e^{2u_i}) - \tfrac12\log(\omega^2+e^{2v_i}) @f$.
double LogMagnitude(const std::vector<double>& x, double omega_rad_s);
/// Its gradient with respect to x.
std::vector<double> LogMagnitudeGradient(const std::vector<double>& x, double omega_rad_s);
/// Its Hessian's diagonal (the Hessian is diagonal: each term depends on one variable).
std::vector<double> LogMagnitudeHessianDiagonal(const std::vector<double>& x, double omega_rad_s);

/// The nonlinear program handed to Ipopt, free of Ipopt types so that it can be tested alone:
/// minimise the mean over the band grid of @f$\log|W| - \log r@f$ subject to
/// @f$\log|W(j\omega_i)| - \log r(\omega_i) \ge 0@f$ on the constraint grid.
struct FitProblem {
  int order = 1;
  std::vector<double> band_omega, band_log_r;              ///< objective grid [rad/s] and log r there
  std::vector<double> constraint_omega, constraint_log_r;  ///< constraint grid [rad/s] and log r there
  int variables() const { return 2 * order + 1; }
  double Objective(const std::vector<double>& x) const;
  std::vector<double> ObjectiveGradient(const std::vector<double>& x) const;
  /// The constraint values c_i(x).
  std::vector<double> Constraints(const std::vector<double>& x) const;
  /// Dense row-major Jacobian, constraints x variables.
  std::vector<double> ConstraintJacobian(const std::vector<double>& x) const;
  /// Diagonal of the Hessian of sigma f + sum_i lambda_i c_i.
  std::vector<double> LagrangianHessianDiagonal(const std::vector<double>& x, double sigma,
                                                const std::vector<double>& lambda) const;
};

}  // namespace detail

}  // namespace rths::uncertainty
