#include "lti/polynomial.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "lti/check.hpp"

namespace rths::lti {

Polynomial::Polynomial(Eigen::VectorXd ascending) : c_(std::move(ascending)) { Trim(); }

Polynomial::Polynomial(std::initializer_list<double> ascending)
    : c_(Eigen::Map<const Eigen::VectorXd>(ascending.begin(), static_cast<Eigen::Index>(ascending.size()))) {
  Trim();
}

Polynomial Polynomial::FromDescending(const std::vector<double>& descending) {
  Eigen::VectorXd c(static_cast<Eigen::Index>(descending.size()));
  for (std::size_t i = 0; i < descending.size(); ++i) c[static_cast<Eigen::Index>(descending.size() - 1 - i)] = descending[i];
  return Polynomial(c);
}

Polynomial Polynomial::FromAscending(const std::vector<double>& ascending) {
  return Polynomial(Eigen::Map<const Eigen::VectorXd>(ascending.data(), static_cast<Eigen::Index>(ascending.size())));
}

Polynomial Polynomial::FromRoots(const std::vector<std::complex<double>>& roots) {
  std::vector<std::complex<double>> c{1.0};
  for (const auto& r : roots) {
    std::vector<std::complex<double>> next(c.size() + 1, 0.0);
    for (std::size_t i = 0; i < c.size(); ++i) {
      next[i + 1] += c[i];
      next[i] -= r * c[i];
    }
    c = std::move(next);
  }
  Eigen::VectorXd real(static_cast<Eigen::Index>(c.size()));
  for (std::size_t i = 0; i < c.size(); ++i) real[static_cast<Eigen::Index>(i)] = c[i].real();
  return Polynomial(real);
}

std::vector<double> Polynomial::Descending() const {
  std::vector<double> d(static_cast<std::size_t>(c_.size()));
  for (Eigen::Index i = 0; i < c_.size(); ++i) d[static_cast<std::size_t>(c_.size() - 1 - i)] = c_[i];
  return d;
}

std::complex<double> Polynomial::operator()(std::complex<double> x) const {
  std::complex<double> v = 0.0;
  for (Eigen::Index i = c_.size() - 1; i >= 0; --i) v = v * x + c_[i];
  return v;
}

double Polynomial::operator()(double x) const {
  double v = 0.0;
  for (Eigen::Index i = c_.size() - 1; i >= 0; --i) v = v * x + c_[i];
  return v;
}

Polynomial Polynomial::operator+(const Polynomial& other) const {
  Eigen::VectorXd r = Eigen::VectorXd::Zero(std::max(c_.size(), other.c_.size()));
  r.head(c_.size()) += c_;
  r.head(other.c_.size()) += other.c_;
  return Polynomial(r);
}

Polynomial Polynomial::operator-(const Polynomial& other) const { return *this + other * -1.0; }

Polynomial Polynomial::operator*(const Polynomial& other) const {
  if (is_zero() || other.is_zero()) return Polynomial();
  Eigen::VectorXd r = Eigen::VectorXd::Zero(c_.size() + other.c_.size() - 1);
  for (Eigen::Index i = 0; i < c_.size(); ++i) r.segment(i, other.c_.size()) += c_[i] * other.c_;
  return Polynomial(r);
}

Polynomial Polynomial::operator*(double k) const { return Polynomial(Eigen::VectorXd(c_ * k)); }

Polynomial Polynomial::Derivative() const {
  if (c_.size() <= 1) return Polynomial();
  Eigen::VectorXd r(c_.size() - 1);
  for (Eigen::Index i = 1; i < c_.size(); ++i) r[i - 1] = static_cast<double>(i) * c_[i];
  return Polynomial(r);
}

Polynomial Polynomial::ScaledVariable(double k) const {
  Eigen::VectorXd r = c_;
  double f = 1.0;
  for (Eigen::Index i = 0; i < r.size(); ++i) {
    r[i] *= f;
    f *= k;
  }
  return Polynomial(r);
}

Polynomial Polynomial::Monic() const {
  RTHS_CHECK(!is_zero());
  return *this * (1.0 / leading());
}

std::vector<std::complex<double>> Polynomial::Roots() const {
  std::vector<std::complex<double>> roots;
  if (degree() < 1) return roots;
  // Roots at zero are split off exactly; they would spoil the scale.
  Eigen::Index low = 0;
  while (c_[low] == 0.0) {
    roots.emplace_back(0.0, 0.0);
    ++low;
  }
  const Eigen::Index n = c_.size() - 1 - low;
  if (n == 0) return roots;
  const double scale = std::pow(std::abs(c_[low] / c_[c_.size() - 1]), 1.0 / static_cast<double>(n));
  Polynomial q = Polynomial(Eigen::VectorXd(c_.tail(n + 1))).ScaledVariable(scale).Monic();
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) companion(0, i) = -q[static_cast<int>(n - 1 - i)];
  for (Eigen::Index i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
  Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, /*computeEigenvectors=*/false);
  for (Eigen::Index i = 0; i < n; ++i) roots.push_back(solver.eigenvalues()[i] * scale);
  return roots;
}

Polynomial Polynomial::RealPartOnImaginaryAxis() const {
  // (j w)^k = j^k w^k: real for even k with sign (-1)^(k/2).
  Eigen::VectorXd r = Eigen::VectorXd::Zero(c_.size());
  for (Eigen::Index k = 0; k < c_.size(); k += 2) r[k] = ((k / 2) % 2 == 0 ? 1.0 : -1.0) * c_[k];
  return Polynomial(r);
}

Polynomial Polynomial::ImagPartOnImaginaryAxis() const {
  Eigen::VectorXd r = Eigen::VectorXd::Zero(c_.size());
  for (Eigen::Index k = 1; k < c_.size(); k += 2) r[k] = (((k - 1) / 2) % 2 == 0 ? 1.0 : -1.0) * c_[k];
  return Polynomial(r);
}

void Polynomial::Trim() {
  Eigen::Index n = c_.size();
  while (n > 0 && c_[n - 1] == 0.0) --n;
  c_.conservativeResize(n);
}

std::vector<double> PositiveRealRoots(const Polynomial& p, double relative_imag_tolerance) {
  std::vector<double> out;
  const Polynomial dp = p.Derivative();
  for (auto r : p.Roots()) {
    if (r.real() <= 0.0) continue;
    // Complex Newton polishing first: a small root of a polynomial whose other roots are large
    // comes out of the companion matrix with an absolute (not relative) error.
    for (int it = 0; it < 8; ++it) {
      const std::complex<double> d = dp(r);
      if (d == 0.0) break;
      const std::complex<double> step = p(r) / d;
      if (!std::isfinite(step.real()) || !std::isfinite(step.imag()) || std::abs(step) > 0.5 * std::abs(r)) break;
      r -= step;
      if (std::abs(step) <= 1e-15 * std::abs(r)) break;
    }
    if (r.real() <= 0.0) continue;
    if (std::abs(r.imag()) > relative_imag_tolerance * std::abs(r) + 1e-300) continue;
    out.push_back(r.real());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace rths::lti
