#include "lti/stability_tests.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace rths::lti {

bool IsHurwitz(const Polynomial& p, double relative_zero) {
  const int n = p.degree();
  if (n < 0) return false;
  if (n == 0) return true;
  if (p[0] == 0.0) return false;  // root at s = 0
  if (!std::isfinite(p.leading())) return false;
  const double k = std::pow(std::abs(p[0] / p.leading()), 1.0 / n);
  Polynomial q = p.ScaledVariable(k);
  const double sign = q.leading() > 0 ? 1.0 : -1.0;
  // Necessary condition: all coefficients of one sign.
  for (int i = 0; i <= n; ++i) {
    if (!(sign * q[i] > 0.0)) return false;
  }
  // Routh array, two rows at a time, in descending powers.
  std::vector<double> r0, r1;
  for (int i = n; i >= 0; i -= 2) r0.push_back(sign * q[i]);
  for (int i = n - 1; i >= 0; i -= 2) r1.push_back(sign * q[i]);
  for (int row = 0; row < n; ++row) {
    double magnitude = 0.0;
    for (double v : r0) magnitude = std::max(magnitude, std::abs(v));
    if (r1.empty() || !(r1[0] > relative_zero * magnitude)) return false;
    std::vector<double> r2;
    for (std::size_t i = 0; i + 1 < r0.size(); ++i) {
      const double next = i + 1 < r1.size() ? r1[i + 1] : 0.0;
      r2.push_back(r0[i + 1] - r0[0] * next / r1[0]);
    }
    r0 = std::move(r1);
    r1 = std::move(r2);
  }
  return true;
}

bool IsSchur(const Polynomial& p, double relative_zero) {
  const int n = p.degree();
  if (n < 0) return false;
  if (n == 0) return true;
  // sum c_k (1+w)^k (1-w)^(n-k)
  const Polynomial one_plus{1.0, 1.0};
  const Polynomial one_minus{1.0, -1.0};
  std::vector<Polynomial> plus_pow{Polynomial{1.0}}, minus_pow{Polynomial{1.0}};
  for (int i = 1; i <= n; ++i) {
    plus_pow.push_back(plus_pow.back() * one_plus);
    minus_pow.push_back(minus_pow.back() * one_minus);
  }
  Polynomial mapped;
  for (int k = 0; k <= n; ++k) mapped = mapped + plus_pow[k] * minus_pow[n - k] * p[k];
  if (mapped.degree() < n) return false;  // a root at z = -1
  return IsHurwitz(mapped, relative_zero);
}

double SpectralAbscissa(const Polynomial& p) {
  double a = -INFINITY;
  for (const auto& r : p.Roots()) a = std::max(a, r.real());
  return a;
}

double SpectralRadius(const Polynomial& p) {
  double a = 0.0;
  for (const auto& r : p.Roots()) a = std::max(a, std::abs(r));
  return a;
}

}  // namespace rths::lti
