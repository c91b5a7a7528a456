#pragma once
/// @file
/// Transfer functions as symbolic expressions with named parameters (GiNaC behind the .cpp).

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model_blocks_fwd.hpp"

namespace rths::symbolic {

/// Values for named parameters.
using ParameterValues = std::map<std::string, double>;

/// A rational function of one variable (`s` or `z`) whose coefficients are expressions in named
/// parameters. Built from formula strings ("a0/(s^4+a3*s^3+a2*s^2+a1*s+a0)"), combined with
/// products, substituted (Tustin) and evaluated to a numeric lti::TransferFunction.
///
/// Thread safety: every member (constructors and destructor included) and SymbolicLoop hold one
/// process-wide lock while they use GiNaC, whose expressions and the process-wide table of named
/// symbols are not safe to touch from two threads at once. Objects may therefore be built, used
/// and destroyed on several threads; the symbolic work itself runs one thread at a time.
class SymbolicTransferFunction {
 public:
  /// Parses `numerator`/`denominator` formulas in `variable` and `parameters`. Throws
  /// std::invalid_argument when a formula does not parse, names an unknown symbol, or is not a
  /// rational function of the variable (exp(s), sqrt(s), s^0.5 are refused). Parameter names may be
  /// names GiNaC uses for functions (beta, zeta, gamma): only a name followed by '(' is a call.
  SymbolicTransferFunction(const std::string& numerator, const std::string& denominator, const std::string& variable,
                           const std::vector<std::string>& parameters);
  /// One formula (a ratio allowed in it).
  SymbolicTransferFunction(const std::string& formula, const std::string& variable, const std::vector<std::string>& parameters);
  ~SymbolicTransferFunction();
  SymbolicTransferFunction(const SymbolicTransferFunction&);
  SymbolicTransferFunction& operator=(const SymbolicTransferFunction&);

  const std::string& variable() const { return variable_; }
  const std::vector<std::string>& parameters() const { return parameters_; }

  /// Product (series connection); the parameter lists are merged.
  SymbolicTransferFunction operator*(const SymbolicTransferFunction& other) const;
  /// The closed loop T = L/(1+L) (Eq. 7).
  SymbolicTransferFunction ComplementarySensitivity() const;
  /// Replaces `name` (the variable or a parameter) by a formula in `new_variable` and the
  /// parameters; `extra_parameters` are added to the list.
  SymbolicTransferFunction Substitute(const std::string& name, const std::string& formula, const std::string& new_variable,
                                      const std::vector<std::string>& extra_parameters = {}) const;
  /// Tustin's substitution z = (1 + s T/2)/(1 - s T/2) (Eq. 21), with T the named parameter.
  SymbolicTransferFunction TustinToContinuous(const std::string& sample_time_parameter) const;
  /// Cancels common factors and writes the result as a ratio of polynomials in the variable.
  SymbolicTransferFunction Normalized() const;

  /// Coefficient formulas of the numerator and denominator, descending powers of the variable,
  /// from the degree of each down to 0 (after normal()).
  std::vector<std::string> NumeratorCoefficients() const;
  std::vector<std::string> DenominatorCoefficients() const;
  /// LaTeX of the coefficient formulas, descending powers.
  std::vector<std::string> NumeratorCoefficientsLatex() const;
  std::vector<std::string> DenominatorCoefficientsLatex() const;
  /// LaTeX of the whole transfer function as \frac{num}{den}.
  std::string Latex() const;
  /// Plain text of num/den.
  std::string Text() const;

  /// Numeric transfer function for given parameter values; every parameter must have a finite
  /// value (std::invalid_argument names the missing one). sample_time_s marks it discrete.
  lti::TransferFunction Evaluate(const ParameterValues& values, double sample_time_s = 0.0) const;
  /// The highest power in which each parameter appears in the (expanded) numerator or
  /// denominator: Evaluate's coefficients are polynomials of at most these degrees in the
  /// parameters (1 for each parameter of a multilinear model).
  std::map<std::string, int> ParameterDegrees() const;

 private:
  struct Impl;
  void RequireRational(const std::string& formula) const;
  SymbolicTransferFunction(std::unique_ptr<Impl> impl, std::string variable, std::vector<std::string> parameters);
  /// A new Impl (a copy of `copy_of` when given), made under the lock.
  static std::unique_ptr<Impl> NewImpl(const Impl* copy_of = nullptr);
  std::unique_ptr<Impl> impl_;
  std::string variable_;
  std::vector<std::string> parameters_;
};

/// The loop transfer function of Fig. 4, L = G_af G_es G_s G_ns, built symbolically from its
/// blocks: G_ns of Eq. 11 / 24 / 26, G_es and G_af for the specimen term (mass-normalised:
/// G_af G_es = -p omega_n^2, -p s^2, -p 2 xi omega_n s), G_s of Eq. 1. Parameters:
/// p, omega_n, xi, a0, a1, a2, a3; variable s.
SymbolicTransferFunction SymbolicLoop(SymbolicTerm term);

}  // namespace rths::symbolic
