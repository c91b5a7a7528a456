#pragma once
/// @file
/// The numerical substructure (Eqs. 10, 23, 25) integrated in discrete time at the controller
/// rate, the specimen force formed from the achieved displacement in discrete time, and their
/// exact z-domain transfer functions: the exact sampled-data margin and the virtual RTHS use the
/// same discrete loop.
///
/// Timing (sample k is time k dt):
/// - At sample k the controller has the ground acceleration ag_k and the specimen force f_k (per
///   unit mass), formed from the achieved displacement measured at sample k.
/// - SubstructureIntegrator::Step(ag_k, f_k) returns the desired displacement x_{k+1}, which the
///   compensator turns into the command held over [k dt, (k+1) dt) (zero-order hold).
/// - The actuator's achieved displacement at the end of that interval is the measurement of
///   sample k+1.
/// So each sample of the loop carries one step of pure computational delay, as a real RTHS does.

#include <string>

#include "lti/transfer_function.hpp"
#include "model/structure.hpp"

namespace rths::model {

/// The time-stepping scheme of the numerical substructure.
enum class IntegrationScheme {
  /// Explicit central difference: equilibrium at sample k gives x_{k+1} from x_k, x_{k-1},
  /// ag_k, f_k. Conditionally stable (omega dt < 2).
  kCentralDifference,
  /// Newmark average acceleration (beta = 1/4, gamma = 1/2), implicit in the structure's own
  /// terms, unconditionally stable. Equilibrium at sample k+1 with the latest available inputs
  /// ag_k, f_k (the specimen force at k+1 is not measured yet), i.e. the trapezoidal rule on
  /// inputs delayed by one sample.
  kNewmarkAverageAcceleration,
};

/// central_difference | newmark_average.
std::string to_string(IntegrationScheme scheme);
/// Parses central_difference|newmark_average; throws std::invalid_argument naming the accepted values.
IntegrationScheme ParseIntegrationScheme(const std::string& text);

/// The numerical substructure's mass, damping and stiffness per unit total mass, for ratio p:
/// stiffness (Eq. 10): 1, 2 xi wn, (1-p) wn^2; mass (Eq. 23): (1-p), 2 xi wn, wn^2;
/// damping (Eq. 25): 1, 2 xi wn (1-p), wn^2.
struct SubstructureCoefficients {
  double mass = 1.0;       ///< [-]
  double damping = 0.0;    ///< [1/s]
  double stiffness = 0.0;  ///< [1/s^2]
};
SubstructureCoefficients NumericalSubstructureCoefficients(const Structure& structure, SpecimenTerm term, double ratio);

/// Time-stepping numerical substructure: M x'' + C x' + K x = -ag - f, with (M, C, K) of
/// NumericalSubstructureCoefficients and f the specimen force per unit total mass.
class SubstructureIntegrator {
 public:
  /// Throws std::invalid_argument for an invalid structure, a ratio outside [0, 1) (mass term:
  /// the numerical mass must stay positive) or sample_time_s <= 0.
  SubstructureIntegrator(const Structure& structure, SpecimenTerm term, double ratio, IntegrationScheme scheme,
                         double sample_time_s);

  /// One controller step: from ag_k [m/s^2 or any consistent unit] and the specimen force per
  /// unit total mass f_k (same unit) returns the desired displacement x_{k+1}. Zero initial
  /// conditions (x_0 = x_{-1} = 0 for the central difference; x = v = a = 0 for Newmark).
  double Step(double ground_acceleration, double specimen_force_per_mass);
  /// Back to rest.
  void Reset();

  /// The exact transfer function in z from u_k = -(ag_k + f_k) to x_k (so x_{k+1} = z x_k):
  /// central difference: z / (M (z-1)^2/dt^2 + C (z^2-1)/(2 dt) + K z);
  /// Newmark average acceleration: (z+1)^2 / (z [4M (z-1)^2/dt^2 + 2C (z^2-1)/dt + K (z+1)^2]).
  lti::TransferFunction TransferFunction() const;
  /// Numerator Z(z) and the two parts of the denominator Q(z; p) = Q0(z) - p Qp(z) of
  /// TransferFunction() (the denominator is affine in the ratio).
  static void AffineParts(const Structure& structure, SpecimenTerm term, IntegrationScheme scheme, double sample_time_s,
                          lti::Polynomial* numerator, lti::Polynomial* q0, lti::Polynomial* qp);

  IntegrationScheme scheme() const { return scheme_; }
  double sample_time_s() const { return dt_; }
  double displacement() const { return x_; }  ///< the last x_{k+1} returned

 private:
  SubstructureCoefficients coefficients_;
  IntegrationScheme scheme_;
  double dt_;
  double x_ = 0.0, x_previous_ = 0.0;  // central difference: x_k, x_{k-1} after a step
  double v_ = 0.0, a_ = 0.0;           // Newmark state
};

/// The specimen force per unit total mass formed from the achieved displacement at each sample:
/// stiffness p wn^2 x_m,k; damping p 2 xi wn (x_m,k - x_m,k-1)/dt (backward difference);
/// mass p (x_m,k - 2 x_m,k-1 + x_m,k-2)/dt^2 (second backward difference). Causal: a real RTHS
/// can only difference past measurements.
class SpecimenForceFilter {
 public:
  /// Throws std::invalid_argument for an invalid structure, ratio < 0 or sample_time_s <= 0.
  SpecimenForceFilter(const Structure& structure, SpecimenTerm term, double ratio, double sample_time_s);
  /// The force per unit total mass at sample k from the achieved displacement x_m,k.
  double Step(double achieved_displacement);
  void Reset();
  /// The z-domain transfer function from x_m to f per unit ratio (multiply by p), N_d(z):
  /// wn^2, 2 xi wn (z - 1)/(dt z), (z - 1)^2/(dt^2 z^2).
  static lti::TransferFunction UnitRatioTransferFunction(const Structure& structure, SpecimenTerm term,
                                                         double sample_time_s);
  /// p N_d(z).
  lti::TransferFunction TransferFunction() const;

 private:
  Structure structure_;
  SpecimenTerm term_;
  double ratio_;
  double dt_;
  double previous_ = 0.0, previous2_ = 0.0;
};

}  // namespace rths::model
