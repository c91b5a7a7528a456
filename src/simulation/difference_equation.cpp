#include "simulation/difference_equation.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::simulation {

DifferenceEquation::DifferenceEquation(const lti::TransferFunction& tf) {
  if (!tf.is_discrete()) throw std::invalid_argument("difference equation: the transfer function must be in z (discrete)");
  const int n = tf.den().degree();
  const int m = tf.num().degree();
  if (m > n)
    throw std::invalid_argument(fmt::format(
        "difference equation: numerator degree {} > denominator degree {}: the filter would need future inputs", m, n));
  const double lead = tf.den().leading();
  if (lead == 0.0) throw std::invalid_argument("difference equation: zero denominator");
  // Coefficient of z^-i is the z^(n-i) coefficient.
  b_.assign(static_cast<std::size_t>(n) + 1, 0.0);
  a_.assign(static_cast<std::size_t>(n) + 1, 0.0);
  for (int i = 0; i <= n; ++i) {
    b_[static_cast<std::size_t>(i)] = tf.num()[n - i] / lead;
    a_[static_cast<std::size_t>(i)] = tf.den()[n - i] / lead;
  }
  state_.assign(static_cast<std::size_t>(n), 0.0);
}

void DifferenceEquation::Reset() { std::fill(state_.begin(), state_.end(), 0.0); }

}  // namespace rths::simulation
