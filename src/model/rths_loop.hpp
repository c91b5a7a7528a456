#pragma once
/// @file
/// The RTHS loop of Fig. 4 for one structure, specimen term, servo model and compensator.

#include <complex>
#include <optional>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"
#include "model/structure.hpp"

namespace rths::model {

/// The closed-loop characteristic polynomial @f$ \chi(s; p) = A(s) + p B(s) @f$ (affine in the
/// ratio p) and the loop numerator per unit ratio, so that (Eq. 7)
/// @f[ L(s; p) = \frac{p\, N_L(s)}{A(s) - p\,(N_L(s) - B(s))}, \qquad 1 + L = \frac{A + pB}{A - p(N_L - B)} @f]
/// With the compensator C = C_n/C_d before the actuator:
/// @f$ A = D_0 D_s C_d @f$, @f$ N_L = N a_0 C_n @f$, @f$ B = N_L - N D_s C_d @f$.
struct AffineLoop {
  lti::Polynomial a;       ///< A(s): the characteristic polynomial at p = 0
  lti::Polynomial b;       ///< B(s): its derivative with respect to p
  lti::Polynomial loop_num;  ///< N_L(s): the loop numerator per unit ratio
  /// A frequency [rad/s] of order one for the polynomial coefficients: s is scaled by it
  /// before roots or Routh arrays are formed.
  double frequency_scale = 1.0;
  lti::Polynomial Characteristic(double ratio) const { return a + b * ratio; }
};

/// The RTHS loop of Fig. 4: numerical substructure G_ns (Eq. 11/24/26), compensator C (optional,
/// continuous), servo G_s (Eq. 1), specimen G_es and force-to-acceleration G_af.
class RthsLoop {
 public:
  /// Validates the structure (throws std::invalid_argument).
  RthsLoop(Structure structure, SpecimenTerm term, ServoModel servo,
           std::optional<lti::TransferFunction> compensator = std::nullopt);

  const Structure& structure() const { return structure_; }
  SpecimenTerm term() const { return term_; }
  const ServoModel& servo() const { return servo_; }
  const std::optional<lti::TransferFunction>& compensator() const { return compensator_; }

  /// The same loop with another servo model (a vertex or sample of the box).
  RthsLoop WithServo(const ServoModel& servo) const;

  /// Affine decomposition in the ratio p; see AffineLoop.
  const AffineLoop& Affine() const { return affine_; }
  /// The loop transfer function L(s; p) of Eq. (7).
  lti::TransferFunction LoopTransferFunction(double ratio) const;
  /// L(jw; p).
  std::complex<double> LoopFrequencyResponse(double ratio, double omega_rad_s) const;
  /// True when the closed loop is stable at this ratio (Routh on the scaled chi).
  bool IsClosedLoopStable(double ratio) const;

 private:
  Structure structure_;
  SpecimenTerm term_;
  ServoModel servo_;
  std::optional<lti::TransferFunction> compensator_;
  AffineLoop affine_;
};

}  // namespace rths::model
