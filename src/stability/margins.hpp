#pragma once
/// @file
/// Allowable specimen ratios: the nominal margin (exact crossing), the robust margin of Eq. (8)
/// for a weight, and the exact parametric margin over the box (Edge Theorem).

#include <array>
#include <string>
#include <vector>

#include "lti/frequency_grid.hpp"
#include "model/rths_loop.hpp"
#include "uncertainty/weight.hpp"

namespace rths::stability {

/// How a margin computation ended.
enum class MarginStatus {
  kOk,                 ///< the margin is the first loss of stability (or 1.0 when none in [0, 1])
  kUnstableAtZero,     ///< the loop is unstable with no specimen at all (p = 0): margin 0
  kFallbackBisection,  ///< the exact crossing was inconsistent with Routh's test; bisection used
  /// A NaN or an infinity was met (a coefficient of the loop, or its value at a frequency of the
  /// sweep): nothing is proven, the margin is 0 and counts as limited, so that no stability test
  /// built on (status, limited, margin) reads it as stable.
  kNonFinite,
};
std::string to_string(MarginStatus status);

/// The nominal margin: the largest p in [0, 1] with the closed loop stable for all ratios in [0, p].
struct NominalMargin {
  double ratio = 0.0;                   ///< allowable ratio p in [0, 1]
  double crossing_frequency_hz = 0.0;   ///< where the closed-loop roots cross the jw axis [Hz]; NaN when 1.0 is not limited
  bool limited = false;                 ///< true when a crossing in (0, 1] limits the ratio
  MarginStatus status = MarginStatus::kOk;
};

/// The characteristic polynomial is affine in p (model::AffineLoop), so chi(jw; p) = 0 for real
/// p only where Im(A(jw) conj B(jw)) = 0: the real roots of that polynomial in w^2 give every
/// candidate crossing exactly; Routh's test just past each candidate confirms which one is the
/// first loss of stability.
NominalMargin ComputeNominalMargin(const model::AffineLoop& loop);

/// Options of the robust margin.
struct RobustMarginOptions {
  lti::FrequencyGridOptions grid;  // base grid and density around the structural mode
  /// The dense band around the structural mode spans [omega_n * low, omega_n * high]: the mode of
  /// D_0 - p N sits at omega_n sqrt(1-p) (stiffness), omega_n/sqrt(1-p) (mass), omega_n (damping).
  double mode_band_low_factor = 0.02;
  double mode_band_high_factor = 5.0;
  /// Grid minima refined by golden-section search; 0 turns every refinement off (the grid's
  /// own samples only: for tests that show what refinement is for).
  int refine_candidates = 6;
  void Validate() const;
};

/// The robust margin of Eq. (8): the largest p in [0, 1] such that, for every ratio in [0, p],
/// |W(jw) L(jw)| < |1 + L(jw)| at every frequency.
struct RobustMargin {
  double ratio = 0.0;                  ///< allowable ratio p in [0, 1]
  double critical_frequency_hz = 0.0;  ///< frequency where the bound is tightest [Hz]
  std::string weight;                  ///< the weight's name
  int grid_points = 0;                 ///< size of the frequency grid
  MarginStatus status = MarginStatus::kOk;
};

/// For each w, |A + pB|^2 - p^2 |W|^2 |N_L|^2 is a quadratic in p that is positive at p = 0; its
/// smallest positive root is the first ratio at which the uncertainty disk reaches -1 at w. The
/// margin is the infimum over w, found on a grid with a dense band around the structural mode
/// and golden-section refinement of its smallest minima.
RobustMargin ComputeRobustMargin(const model::RthsLoop& loop, const uncertainty::Weight& weight,
                                 const RobustMarginOptions& options = {});

/// The first ratio at which the robust condition fails at one frequency (infinity if never; 0 when
/// the weight magnitude or a value of the loop is not finite, or overflows: nothing is proven).
double RobustRatioAtFrequency(const model::AffineLoop& loop, double weight_magnitude, double omega_rad_s);

/// Options of the exact parametric margin.
struct ParametricMarginOptions {
  int edge_samples = 5;  // interior points per edge at which the nominal margin is evaluated
  void Validate() const;
};

/// The exact parametric margin: the smallest nominal margin over the whole box.
struct ParametricMargin {
  double ratio = 0.0;                   ///< allowable ratio over the box
  double crossing_frequency_hz = 0.0;   ///< crossing frequency of the destabilising plant [Hz]
  std::array<double, 4> destabilising{};  ///< {a3, a2, a1, a0} of the destabilising plant
  int vertex = -1;                      ///< vertex index (ParameterBox::Vertices) when the worst plant is a vertex, else -1
  int edges_checked = 0;
  int margins_evaluated = 0;
  MarginStatus status = MarginStatus::kOk;
  /// The Edge Theorem's answer checked both ways: the family test (IsFamilyStable) passes just
  /// below `ratio` and the destabilising plant is unstable just above it (or, when nothing limits
  /// the ratio, the family passes at 1).
  bool certified = false;
  std::string certificate;  ///< what was checked, or what failed
};

/// For fixed p the closed-loop family over the box is a polytope of polynomials (affine in
/// a0..a3), so by the Edge Theorem it is stable iff its 32 edges are; hence the margin is the
/// minimum over the edges of the minimum over the edge of the (exact) nominal margin. Each edge
/// is sampled at its vertices and `edge_samples` interior points; an interior minimum is
/// refined by golden-section search.
ParametricMargin ComputeParametricMargin(const model::RthsLoop& loop, const model::ParameterBox& box,
                                         const ParametricMarginOptions& options = {});

/// Exact stability test of the whole family at a fixed ratio (Edge Theorem with the segment
/// test on each of the 32 edges: no w, lambda in [0, 1] with P(jw) + lambda Q(jw) = 0, and the
/// vertices stable).
bool IsFamilyStable(const model::RthsLoop& loop, const model::ParameterBox& box, double ratio);

}  // namespace rths::stability
