#pragma once
/// @file
/// The exact zero-order-hold discretisation of any proper G(s) (stable or not) with a transport delay
/// tau = (m + f) T, 0 <= f < 1 (the modified z-transform, built on the augmented state: exact,
/// no Pade approximant).

#include <complex>
#include <vector>

#include <Eigen/Dense>

#include "lti/transfer_function.hpp"

namespace rths::stability {

/// A transport delay in controller samples: tau = (whole_steps + fraction) T.
struct DelaySplit {
  int whole_steps = 0;   ///< m >= 0
  double fraction = 0.0; ///< f in [0, 1)
};
/// Splits delay_s by sample_time_s; a ratio within 1e-9 of an integer counts as that integer (the
/// delay was given as whole samples). Throws std::invalid_argument for delay_s < 0 or T <= 0.
DelaySplit SplitDelay(double delay_s, double sample_time_s);

/// The sampled model of y = G(s) e^{-s tau} u with u held over [k T, (k+1) T) (u_k) and y
/// sampled at k T just before u_k takes effect (the left limit: a load cell cannot see a command
/// issued at the same instant). Over [k T, (k+1) T) the delayed input is u_{k-m-1} on
/// [k T, k T + f T) and u_{k-m} after, so with the state x of a realisation (A, B) of G
///   x_{k+1} = Phi x_k + Gamma1 u_{k-m-1} + Gamma0 u_{k-m},
///   Phi = e^{A T}, Gamma0 = int_0^{(1-f) T} e^{A s} ds B, Gamma1 = e^{A (1-f) T} int_0^{f T} e^{A s} ds B,
/// and an output P(s)/den(s) (deg P <= deg den) reads y_k = C_P x_k + D_P u_{k-m-1}.
/// The realisation is the controllable companion form in time scaled by |den(0)|^(1/n), so its
/// coefficients are of order one; Phi and the Gammas come from matrix exponentials of [A B; 0 0].
class DelayedZeroOrderHold {
 public:
  /// `actuator` continuous, proper, denominator of degree >= 1 with finite poles (unstable poles
  /// are allowed: a parameter box may hold unstable plants). Throws std::invalid_argument
  /// otherwise, or for delay_s < 0, sample_time_s <= 0.
  DelayedZeroOrderHold(const lti::TransferFunction& actuator, double delay_s, double sample_time_s);

  /// The exact z transfer function of P(s)/den(s) e^{-s tau} (den the actuator's monic
  /// denominator): [C_P adj(zI - Phi)(Gamma0 z + Gamma1) + D_P det(zI - Phi)] / (z^{m+1} det(zI - Phi)),
  /// with det(zI - Phi) = prod (z - e^{p_i T}) from the actuator's poles and the numerator from
  /// the Markov parameters. Without a fractional delay and with D_P = 0 the common factor z is
  /// removed: z^{-m} times the classical ZOH. Throws std::invalid_argument when deg P > deg den.
  lti::TransferFunction Discretize(const lti::Polynomial& numerator) const;
  /// Discretize(the actuator's own numerator).
  lti::TransferFunction Discretize() const { return Discretize(actuator_.num()); }
  /// The power of z in the denominator besides det(zI - Phi): m, or m + 1 (see Discretize).
  int DenominatorShift(const lti::Polynomial& numerator) const;

  /// Output row and feedthrough of P(s)/den(s) in this realisation.
  void Output(const lti::Polynomial& numerator, Eigen::RowVectorXd* c, double* d) const;
  const Eigen::MatrixXd& phi() const { return phi_; }
  const Eigen::VectorXd& gamma0() const { return gamma0_; }
  const Eigen::VectorXd& gamma1() const { return gamma1_; }
  const DelaySplit& delay() const { return split_; }
  double sample_time_s() const { return sample_time_s_; }
  /// The actuator's continuous poles (the discrete poles are e^{p T}).
  const std::vector<std::complex<double>>& poles() const { return poles_; }
  /// The actuator with a monic denominator.
  const lti::TransferFunction& actuator() const { return actuator_; }

 private:
  lti::TransferFunction actuator_;
  double sample_time_s_ = 0.0;
  double time_scale_ = 1.0;  // k: t' = k t
  DelaySplit split_;
  Eigen::MatrixXd phi_;
  Eigen::VectorXd gamma0_, gamma1_;
  std::vector<std::complex<double>> poles_;
};

}  // namespace rths::stability
