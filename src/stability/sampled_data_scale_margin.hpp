#pragma once
/// @file
/// The exact sampled-data loop and margin of any RTHS loop (model::LoopDescription): an actuator
/// of any order with a transport delay of whole and fractional samples, any C(z), an SDOF
/// structure (central difference or Newmark) or an MDOF numerical substructure (central
/// difference on its matrices), and the two timing conventions of `[sampled_data]`.
///
/// Conventions (model::SampledDataConventions):
/// - computation_delay_steps d: the command for sample k+1 is computed from the force measured at
///   sample k - d (d = 0: x_{k+1} from f_k, the loop of stability/sampled_data_margin.hpp).
/// - specimen_force "reconstructed": the force rebuilt from backward differences of the achieved
///   displacement samples (SDOF: model::SpecimenForceFilter; MDOF: Z_e's k, c, m on the
///   displacement, its first and its second backward difference). "measured": the physical
///   specimen's exact force Z_e(s) x_m(t) on the continuous achieved displacement, sampled at each
///   k T just before the new command takes effect, i.e. the ZOH of G(s) Z_e(s) e^{-s tau}. That
///   force exists as a function only when deg Z_e <= the actuator's relative degree (otherwise it
///   holds impulses at the command steps); other loops are refused.

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "stability/sampled_data_margin.hpp"

namespace rths::stability {

/// Runs `f`, prefixing the message of a std::invalid_argument with the loop file's name: a loop
/// that its `[sampled_data]` conventions refuse (a measured force the actuator cannot give) is a
/// bad loop file.
template <class F>
auto NamingTheLoopFile(const model::LoopDescription& loop, F&& f) {
  try {
    return f();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(loop.source + ": " + e.what());
  }
}

/// Options of the sampled-data analysis of any loop.
struct LoopSampledDataOptions {
  double sample_rate_hz = 2000.0;  // controller rate 1/T [Hz], > 0
  /// SDOF integrator of the numerical substructure; MDOF loops use the central difference only.
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;
  model::SampledDataConventions conventions;  // computation delay (>= 0 samples) and specimen force
  /// A tracking controller around the actuator (model::ControllerDescription, discrete at
  /// sample_rate_hz): the actuator given to the builders is then the plant G, and the command u_k
  /// reaches x_m through the discrete closed tracking loop C_ff(z) C_fb(z) G_zoh(z) / (1 + C_fb(z)
  /// G_zoh(z)): y_p,k = C_ff u_k, the plant's input C_fb (y_p,k - x_m,k) held over [k T, (k+1) T),
  /// x_m,k sampled before it (the benchmark's timing). A measured specimen force is the load cell's
  /// ZOH of G Z_e e^{-s tau} driven by that plant input.
  std::optional<model::ControllerDescription> controller;
  void Validate() const;
};

/// The options of a loop's own sampled-data analysis: its controller rate, `scheme`, its
/// `[sampled_data]` conventions and its `[controller]`.
LoopSampledDataOptions SampledDataOptionsOf(const model::LoopDescription& loop, model::IntegrationScheme scheme);

/// The sampled-data loop of any loop, with the whole-sample power of z of its loop term factored
/// out: @f$ \chi(z; \lambda) = z^K [A_1(z) + \lambda (B_f(z) + B_d(z) z^{-K})] @f$, K = d + the
/// actuator's whole-sample delay (and its hold step). `full` holds the expanded polynomials (the
/// Eq. 1 engine's form); the factored images in w serve long delays, whose (1 + w)^K factor
/// defeats a Routh array.
struct DelayedSampledDataLoop {
  SampledDataLoop full;
  int shift = 0;  ///< K
  /// The w images (1 - w)^n P((1 + w)/(1 - w)) of A_1, B_f (nominal degree n_a) and B_d (n_d).
  lti::Polynomial a1_w, b_free_w, b_delayed_w;
  int a1_degree = 0, b_delayed_degree = 0;
  /// A_1, B_f, B_d in z (for z = -1).
  lti::Polynomial a1, b_free, b_delayed;
};

/// How the sampled-data scale margin is found.
struct SampledDataScaleOptions {
  double scale_max = 1.0;  // the largest scale of interest (1 for an SDOF ratio), > 0
  /// Loops with K up to this use the exact crossing on the expanded w polynomial (as the Eq. 1
  /// engine); longer ones the unit-circle sweep with root refinement on the factored form.
  int exact_shift_max = 12;
  double max_phase_step_rad = 0.1;  // largest change of arg(-A/B) between sweep points [rad]
  void Validate() const;
};

/// One sentence naming both conventions, for reports and JSON.
std::string DescribeConventions(const model::SampledDataConventions& conventions);

/// The SDOF loop @f$ \chi(z; p) = z^d Q(z; p) C_d M_d + p\, z Z(z) C_n M_n @f$ with
/// M = G_{zoh,\tau} N_d (reconstructed) or the ZOH of G N e^{-s tau} (measured), N the specimen
/// polynomial of model::SpecimenPolynomial. With d = 0, reconstructed and Eq. 1 without delay it
/// is the tests' Eq. 1 reference loop (tests/support/eq1_sampled_data.hpp). `compensator`
/// discrete at the same rate, or empty (none).
DelayedSampledDataLoop BuildSdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                         model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options = {});

/// The MDOF loop: the central difference on the numerical substructure (M_n, C_n, K_n) (the
/// structure minus the nominal specimen at the interface DOF i) gives x_{k+1} = z [Q(z)^{-1}]_{ii} u,
/// Q(z) = M_n (z-1)^2/T^2 + C_n (z^2-1)/(2T) + K_n z, so
/// @f$ \chi(z; \lambda) = z^d \det Q\, C_d M_d + \lambda\, z^2 \mathrm{adj}_{ii} Q\, C_n M_n @f$ with
/// M the force per unit command (reconstructed: G_{zoh,\tau} (k + c \nabla/T + m \nabla^2/T^2),
/// \nabla = 1 - z^{-1}; measured: the ZOH of G Z_e e^{-s tau}). The w images come from
/// det((1-w)^2 Q) = det((4M_n/T^2 - K_n) w^2 + (2C_n/T) w + K_n) directly.
/// `substructure_impedance` is the specimen the lab took out of the structure to build its
/// numerical substructure (default: `impedance`): a Monte Carlo keeps it nominal while the
/// physical specimen `impedance` varies.
DelayedSampledDataLoop BuildMdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                         const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options = {},
                                         const std::optional<lti::Polynomial>& substructure_impedance = std::nullopt);

/// The largest scale in [0, scale_max] with chi(z; lambda) Schur-stable for every scale below it;
/// `ratio` holds the scale. K <= exact_shift_max: ComputeSampledDataMargin on the expanded loop
/// with B scaled by scale_max. Longer: A_1 Schur (Routh on its w image), then on z = e^{j theta},
/// w = j tan(theta/2), a real lambda = -A_1/(B_f + B_d e^{-j K theta}) only where its argument
/// vanishes; the sweep over theta in (0, pi) is uniform in theta (steps of max_phase_step_rad/K),
/// logarithmic in tan(theta/2) down to the slowest discrete pole, halved where the argument moves
/// more than max_phase_step_rad, and each sign change of the imaginary part is refined by
/// bisection; z = 1 and z = -1 are checked directly. The smallest positive candidate is the margin.
SampledDataMargin ComputeSampledDataScaleMargin(const DelayedSampledDataLoop& loop, const SampledDataScaleOptions& options = {});

/// Schur stability of the sampled-data loop at one scale.
struct SampledDataStability {
  bool stable = false;
  /// The largest |z| of the closed-loop roots (from the roots of the w image, z = (1+w)/(1-w));
  /// NaN where the loop is decided by its margin (K > exact_shift_max).
  double spectral_radius = std::numeric_limits<double>::quiet_NaN();
  /// The sampled-data scale margin up to `scale` (K > exact_shift_max), else NaN.
  double margin = std::numeric_limits<double>::quiet_NaN();
};

/// Schur's test of @f$ \chi(z; \lambda) @f$ at `scale`. K <= options.exact_shift_max: Routh's test
/// on its w image a_w + scale b_w (in a scaled variable; a vanishing leading coefficient is a
/// root at z = -1, hence not Schur), which keeps the precision that the expanded coefficients in
/// z lose to poles clustered near z = 1. Longer K: ComputeSampledDataScaleMargin up to `scale`
/// on the factored form (stable when no root reaches the unit circle for a scale <= `scale`).
/// Numerical only: safe to call from several threads.
SampledDataStability TestSampledDataLoop(const DelayedSampledDataLoop& loop, double scale, const SampledDataScaleOptions& options = {});

}  // namespace rths::stability
