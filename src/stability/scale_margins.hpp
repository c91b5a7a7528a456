#pragma once
/// @file
/// Margins of any RTHS loop: an actuator of any order with an exact transport delay, an SDOF
/// structure with a specimen term or an MDOF numerical substructure with a specimen impedance,
/// and any compensator. The characteristic function is affine in the specimen scale.

#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/rths_loop.hpp"
#include "model/structure.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"

namespace rths::stability {

/// The characteristic function of a loop with a transport delay tau, affine in the specimen scale
/// lambda (the SDOF ratio p, or the MDOF scale on the specimen impedance):
/// @f[ \chi(s; \lambda) = A(s) + \lambda \left(B_f(s) + B_d(s) e^{-s\tau}\right) @f]
/// and the loop @f$ L(s; \lambda) = \lambda B_d e^{-s\tau} / (A + \lambda B_f) @f$, so that
/// @f$ 1 + L = \chi / (A + \lambda B_f) @f$.
/// SDOF (Eq. 7 with G = N_a/D_a, C = C_n/C_d): A = D_0 D_a C_d, B_f = -N D_a C_d, B_d = N N_a C_n.
/// MDOF (x_m = G C e^{-s tau} x_d, x_d = -H f_e, f_e = lambda Z_e x_m, H = H_n/H_d):
/// A = D_a C_d H_d, B_f = 0, B_d = N_a C_n H_n Z_e.
struct DelayedAffineLoop {
  lti::Polynomial a;
  lti::Polynomial b_free;
  lti::Polynomial b_delayed;
  double delay_s = 0.0;  ///< tau [s], >= 0
  /// A, B (with the delay) and B_d at s = j w.
  std::complex<double> A(double omega_rad_s) const;
  std::complex<double> B(double omega_rad_s) const;
  /// L(j w; lambda).
  std::complex<double> Loop(double omega_rad_s, double scale) const;
  /// The same loop with tau = 0, as the Eq. 1 engine's AffineLoop (exact crossing).
  model::AffineLoop DelayFree() const;
};

/// The SDOF loop of Fig. 4 for any actuator G = num/den with transport delay, and the optional
/// continuous (Tustin) compensator placed before the actuator.
DelayedAffineLoop MakeSdofLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                               model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator);
/// The MDOF loop: `receptance` is model::InterfaceReceptance of the numerical substructure,
/// `impedance` the specimen's Z_e(s).
DelayedAffineLoop MakeMdofLoop(const lti::TransferFunction& actuator, double delay_s, const lti::TransferFunction& receptance,
                               const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator);

/// Options of ComputeScaleMargin.
struct ScaleMarginOptions {
  double scale_max = 1.0;  // the largest scale of interest (1 for an SDOF ratio), > 0
  int points_per_decade = 200;  // base logarithmic density of the delay sweep
  /// Largest change of arg(-A/B) between neighbouring sweep points [rad]; larger steps are halved.
  double max_phase_step_rad = 0.2;
  void Validate() const;
};

/// The largest scale in [0, scale_max] with the loop stable for every scale below it.
struct ScaleMargin {
  double scale = 0.0;  ///< the margin (scale_max when nothing destabilises below it)
  double crossing_frequency_hz = std::numeric_limits<double>::quiet_NaN();  ///< where the roots cross; NaN when not limited
  bool limited = false;  ///< a crossing in (0, scale_max] limits it
  MarginStatus status = MarginStatus::kOk;
  /// "exact crossing (polynomial)" without delay; "frequency sweep + root refinement" with one.
  std::string method;
  std::string message;  ///< why the margin is not proven (status kNonFinite), else empty
  int frequencies_evaluated = 0;
};

/// Without delay: the exact crossing of the Eq. 1 engine (Im(A conj B) = 0 as a polynomial,
/// Routh confirmation). With a delay: chi(jw; lambda) = 0 has a real lambda = -A/B only where
/// arg(-A/B) = 0; the sweep follows arg(-A/B) on a grid dense around every root of A, B_f and
/// B_d, halving steps where the argument moves more than max_phase_step_rad, up to the frequency
/// beyond which |A| > scale_max (|B_f| + |B_d|) (found exactly as a polynomial root), and each
/// sign change of Im(-A/B) is refined by bisection. A retarded loop (deg B_d < deg A) can lose
/// stability only there; a neutral one (deg B_d >= deg A with a delay) is refused. A NaN or an
/// infinity in the loop's coefficients or delay, or in A or B at any frequency of the sweep, gives
/// MarginStatus::kNonFinite (margin 0, limited): no sweep point is skipped.
ScaleMargin ComputeScaleMargin(const DelayedAffineLoop& loop, const ScaleMarginOptions& options = {});

/// The extra transport delay that destabilises the loop at a scale.
struct DelayMargin {
  bool stable = false;  ///< the loop is stable at this scale (a delay margin exists only then)
  /// The smallest extra delay [s] with a root on the jw axis; infinity when |L| < 1 everywhere.
  double delay_margin_s = std::numeric_limits<double>::infinity();
  double frequency_hz = std::numeric_limits<double>::quiet_NaN();  ///< the gain crossover that sets it [Hz]
  double phase_margin_deg = std::numeric_limits<double>::quiet_NaN();  ///< the phase margin there [deg]
};
/// The gain crossovers |L(jw)| = 1 are the positive real roots of the polynomial
/// |lambda B_d(jw)|^2 - |A(jw) + lambda B_f(jw)|^2 (exact, delay-independent); at each, the extra
/// delay mod(arg L + pi, 2 pi) / w turns L to -1. The smallest is the delay margin.
DelayMargin ComputeDelayMargin(const DelayedAffineLoop& loop, double scale, const ScaleMarginOptions& options = {});

/// The robust margin of Eq. (8) for the loop: the largest scale such that |W L| < |1 + L| for all
/// smaller scales and all frequencies (never above the nominal scale margin). `nominal`, when
/// given, is ComputeScaleMargin(loop, options) already computed by the caller (with a delay it is
/// the costly frequency sweep).
RobustMargin ComputeRobustScaleMargin(const DelayedAffineLoop& loop, const uncertainty::Weight& weight,
                                      const std::vector<lti::Resonance>& resonances, const RobustMarginOptions& robust = {},
                                      const ScaleMarginOptions& options = {}, const ScaleMargin* nominal = nullptr);

}  // namespace rths::stability
