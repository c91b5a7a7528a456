#pragma once
/// @file
/// Real polynomials with Eigen storage.

#include <complex>
#include <initializer_list>
#include <vector>

#include <Eigen/Core>

namespace rths::lti {

/// A real polynomial @f$ c_0 + c_1 x + \dots + c_n x^n @f$, stored in ascending powers.
///
/// The variable is whatever the caller means (s, z, or a scaled frequency); the class does
/// not know. Trailing (highest-power) exact zeros are removed, so `degree()` is meaningful.
class Polynomial {
 public:
  /// The zero polynomial.
  Polynomial() = default;
  /// From ascending coefficients @f$ c_0, c_1, \dots @f$.
  explicit Polynomial(Eigen::VectorXd ascending);
  /// From ascending coefficients @f$ c_0, c_1, \dots @f$.
  Polynomial(std::initializer_list<double> ascending);
  /// From descending coefficients (MATLAB's order: highest power first).
  static Polynomial FromDescending(const std::vector<double>& descending);
  /// From ascending coefficients in a std::vector.
  static Polynomial FromAscending(const std::vector<double>& ascending);
  /// The monic polynomial with the given roots (complex roots must come in conjugate pairs).
  static Polynomial FromRoots(const std::vector<std::complex<double>>& roots);

  /// Degree; the zero polynomial has degree -1.
  int degree() const { return static_cast<int>(c_.size()) - 1; }
  bool is_zero() const { return c_.size() == 0; }
  /// Coefficient of x^k (0 beyond the degree).
  double operator[](int k) const { return (k >= 0 && k < c_.size()) ? c_[k] : 0.0; }
  const Eigen::VectorXd& ascending() const { return c_; }
  std::vector<double> Descending() const;
  double leading() const { return is_zero() ? 0.0 : c_[c_.size() - 1]; }

  /// Horner evaluation at a complex point.
  std::complex<double> operator()(std::complex<double> x) const;
  /// Horner evaluation at a real point.
  double operator()(double x) const;

  Polynomial operator+(const Polynomial& other) const;
  Polynomial operator-(const Polynomial& other) const;
  Polynomial operator*(const Polynomial& other) const;
  Polynomial operator*(double k) const;
  Polynomial operator-() const { return *this * -1.0; }
  bool operator==(const Polynomial& other) const { return c_ == other.c_; }

  /// First derivative.
  Polynomial Derivative() const;
  /// The polynomial in the scaled variable: q(y) = p(k y), i.e. coefficients c_i k^i.
  Polynomial ScaledVariable(double k) const;
  /// Divided by its leading coefficient (requires non-zero).
  Polynomial Monic() const;
  /// Roots (complex), from the eigenvalues of the companion matrix of the polynomial in a
  /// scaled variable. The scale is the geometric mean root magnitude @f$ |c_0/c_n|^{1/n} @f$,
  /// so coefficients that span many orders of magnitude stay well conditioned.
  std::vector<std::complex<double>> Roots() const;
  /// The even and odd parts on the imaginary axis: p(jw) = Re(w) + j Im(w) with Re, Im real
  /// polynomials in w.
  Polynomial RealPartOnImaginaryAxis() const;
  Polynomial ImagPartOnImaginaryAxis() const;

 private:
  void Trim();
  Eigen::VectorXd c_;
};

inline Polynomial operator*(double k, const Polynomial& p) { return p * k; }

/// The positive real roots of p, refined by Newton's method, sorted ascending. A root counts as
/// real when its imaginary part is below `relative_imag_tolerance` times its magnitude.
std::vector<double> PositiveRealRoots(const Polynomial& p, double relative_imag_tolerance = 1e-7);

}  // namespace rths::lti
