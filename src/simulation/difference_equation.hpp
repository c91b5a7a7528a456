#pragma once
/// @file
/// A discrete transfer function in z run as a difference equation (direct form II transposed).

#include <vector>

#include "lti/transfer_function.hpp"

namespace rths::simulation {

/// Runs @f$ y = \frac{b_0 + b_1 z^{-1} + \dots + b_n z^{-n}}{1 + a_1 z^{-1} + \dots + a_n z^{-n}} u @f$,
/// the causal form of a proper C(z) = num(z)/den(z) (both multiplied by z^-n, n = deg den), from rest.
class DifferenceEquation {
 public:
  /// Identity filter y_k = u_k.
  DifferenceEquation() : b_{1.0}, a_{1.0}, state_{} {}
  /// Throws std::invalid_argument unless `tf` is discrete and proper (deg num <= deg den).
  explicit DifferenceEquation(const lti::TransferFunction& tf);
  /// y_k from u_k.
  double Step(double input) {
    const double y = b_[0] * input + (state_.empty() ? 0.0 : state_[0]);
    const std::size_t n = state_.size();
    for (std::size_t i = 0; i + 1 < n; ++i) state_[i] = state_[i + 1] + b_[i + 1] * input - a_[i + 1] * y;
    if (n > 0) state_[n - 1] = b_[n] * input - a_[n] * y;
    return y;
  }
  void Reset();
  /// b_0..b_n (coefficients of z^0..z^-n), a_0 = 1.
  const std::vector<double>& numerator() const { return b_; }
  const std::vector<double>& denominator() const { return a_; }

 private:
  std::vector<double> b_, a_, state_;
};

}  // namespace rths::simulation
