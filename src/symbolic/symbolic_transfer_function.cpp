#include "symbolic/symbolic_transfer_function.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <ginac/ginac.h>

#include "symbolic/formula_limits.hpp"

namespace rths::symbolic {

struct SymbolicTransferFunction::Impl {
  GiNaC::symtab table;  // name -> symbol, shared by all expressions of this object
  GiNaC::ex num;
  GiNaC::ex den;
};

namespace {

// LaTeX name of a parameter: Greek names get a backslash, a trailing number or "_x" becomes a
// subscript (a0 -> a_{0}, omega_n -> \omega_{n}, Delta_t -> \Delta t).
std::string TexName(const std::string& name) {
  static const std::set<std::string> greek{"alpha", "beta", "gamma", "tau", "xi", "omega", "Delta", "zeta"};
  if (name == "Delta_t") return "\\Delta t";
  std::string base = name, sub;
  const auto underscore = name.find('_');
  if (underscore != std::string::npos) {
    base = name.substr(0, underscore);
    sub = name.substr(underscore + 1);
  } else {
    const auto digits = name.find_first_of("0123456789");
    if (digits != std::string::npos && digits > 0) {
      base = name.substr(0, digits);
      sub = name.substr(digits);
    }
  }
  if (greek.count(base)) base = "\\" + base;
  return sub.empty() ? base : base + "_{" + sub + "}";
}

// GiNaC is not thread-safe (its expressions share reference-counted nodes, and the symbols
// below are one table for the process): every use of it in this file holds this lock.
std::recursive_mutex& GinacMutex() {
  static std::recursive_mutex m;
  return m;
}
using Lock = std::lock_guard<std::recursive_mutex>;

// One symbol per name for the whole process, so that expressions from different objects combine.
GiNaC::symbol Symbol(const std::string& name) {
  const Lock lock(GinacMutex());
  static std::map<std::string, GiNaC::symbol> symbols;
  auto it = symbols.find(name);
  if (it == symbols.end()) it = symbols.emplace(name, GiNaC::symbol(name, TexName(name))).first;
  return it->second;
}

GiNaC::symtab Table(const std::string& variable, const std::vector<std::string>& parameters) {
  GiNaC::symtab t;
  t[variable] = Symbol(variable);
  for (const auto& p : parameters) t[p] = Symbol(p);
  return t;
}

// GiNaC and CLN throw their own runtime errors on some inputs (a power of s beyond 2^31: "Not a
// 32-bit integer"). For a formula from a file those are bad input, and say so.
std::string Shown(const std::string& formula) { return formula.size() > 80 ? formula.substr(0, 80) + "..." : formula; }
template <class F>
auto Guarded(const std::string& what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    throw std::invalid_argument(what + ": GiNaC cannot evaluate it (" + e.what() + ")");
  }
}

GiNaC::ex Parse(const std::string& formula, const GiNaC::symtab& table) {
  CheckFormulaCost(formula);  // before GiNaC evaluates its numbers exactly
  GiNaC::parser reader(table, /*strict=*/true);
  try {
    return reader(formula);
  } catch (const std::exception& e) {
    throw std::invalid_argument("formula '" + formula + "' does not parse: " + e.what());
  }
}

std::vector<GiNaC::ex> Coefficients(const GiNaC::ex& poly, const GiNaC::symbol& x) {
  const GiNaC::ex e = poly.expand();
  const int degree = e.degree(x);
  std::vector<GiNaC::ex> c;
  for (int k = degree; k >= 0; --k) c.push_back(e.coeff(x, k).normal());
  return c;
}

std::string ToText(const GiNaC::ex& e) {
  std::ostringstream out;
  out << e;
  return out.str();
}

std::string RawLatex(const GiNaC::ex& e) {
  std::ostringstream out;
  out << GiNaC::latex << e;
  return out.str();
}

// GiNaC orders the terms of sums and the factors of products by hash values that can differ from
// run to run. The LaTeX is printed here in a canonical order instead (numbers first, then the
// other pieces sorted by their text), so the same expression always prints the same way.
std::string CanonicalLatex(const GiNaC::ex& e) {
  if (GiNaC::is_a<GiNaC::add>(e)) {
    std::vector<std::string> terms;
    for (std::size_t i = 0; i < e.nops(); ++i) terms.push_back(CanonicalLatex(e.op(i)));
    std::sort(terms.begin(), terms.end(), [](const std::string& a, const std::string& b) {
      const std::string x = a[0] == '-' ? a.substr(1) : a, y = b[0] == '-' ? b.substr(1) : b;
      return x != y ? x < y : a < b;
    });
    std::string out;
    for (const auto& t : terms) out += out.empty() ? t : (t[0] == '-' ? t : "+" + t);
    return out;
  }
  if (GiNaC::is_a<GiNaC::mul>(e)) {
    GiNaC::ex number = 1;
    std::vector<std::string> factors;
    for (std::size_t i = 0; i < e.nops(); ++i) {
      const GiNaC::ex f = e.op(i);
      if (GiNaC::is_a<GiNaC::numeric>(f)) {
        number *= f;
      } else {
        std::string t = CanonicalLatex(f);
        if (GiNaC::is_a<GiNaC::add>(f)) t = "\\left(" + t + "\\right)";
        factors.push_back(t);
      }
    }
    std::sort(factors.begin(), factors.end());
    std::string body;
    for (const auto& f : factors) body += (body.empty() ? "" : " ") + f;
    if (number == 1) return body;
    if (number == -1) return "-" + body;
    return RawLatex(number) + " " + body;
  }
  if (GiNaC::is_a<GiNaC::power>(e)) {
    const GiNaC::ex base = e.op(0);
    std::string b = CanonicalLatex(base);
    if (!GiNaC::is_a<GiNaC::symbol>(base) && !GiNaC::is_a<GiNaC::numeric>(base)) b = "\\left(" + b + "\\right)";
    return b + "^{" + CanonicalLatex(e.op(1)) + "}";
  }
  return RawLatex(e);
}

// A polynomial in x printed in descending powers, each coefficient in canonical order.
std::string PolynomialLatex(const GiNaC::ex& poly, const GiNaC::symbol& x) {
  const GiNaC::ex e = poly.expand();
  const std::string xs = RawLatex(x);
  std::string out;
  for (int k = e.degree(x); k >= 0; --k) {
    const GiNaC::ex c = e.coeff(x, k).expand();
    if (c.is_zero()) continue;
    std::string cs = CanonicalLatex(c);
    const bool sum = GiNaC::is_a<GiNaC::add>(c);
    std::string term;
    if (k == 0) {
      term = cs;
    } else {
      const std::string xp = k == 1 ? xs : xs + "^{" + std::to_string(k) + "}";
      if (c == 1) term = xp;
      else if (c == -1) term = "-" + xp;
      else term = (sum ? "\\left(" + cs + "\\right)" : cs) + " " + xp;
    }
    out += out.empty() ? term : (term[0] == '-' ? term : "+" + term);
  }
  return out.empty() ? "0" : out;
}

std::string ToLatex(const GiNaC::ex& e) { return CanonicalLatex(e.expand()); }

std::vector<std::string> Merge(std::vector<std::string> a, const std::vector<std::string>& b) {
  for (const auto& x : b)
    if (std::find(a.begin(), a.end(), x) == a.end()) a.push_back(x);
  return a;
}

}  // namespace

std::unique_ptr<SymbolicTransferFunction::Impl> SymbolicTransferFunction::NewImpl(const Impl* copy_of) {
  const Lock lock(GinacMutex());
  return copy_of ? std::make_unique<Impl>(*copy_of) : std::make_unique<Impl>();
}

SymbolicTransferFunction::SymbolicTransferFunction(std::unique_ptr<Impl> impl, std::string variable, std::vector<std::string> parameters)
    : impl_(std::move(impl)), variable_(std::move(variable)), parameters_(std::move(parameters)) {}

SymbolicTransferFunction::SymbolicTransferFunction(const std::string& numerator, const std::string& denominator,
                                                   const std::string& variable, const std::vector<std::string>& parameters)
    : impl_(NewImpl()), variable_(variable), parameters_(parameters) {
  const Lock lock(GinacMutex());
  Guarded("formula '" + Shown(numerator) + "' / '" + Shown(denominator) + "'", [&] {
    impl_->table = Table(variable, parameters);
    impl_->num = Parse(numerator, impl_->table);
    impl_->den = Parse(denominator, impl_->table);
    if (impl_->den.is_zero()) throw std::invalid_argument("denominator '" + denominator + "' is zero");
    RequireRational(numerator + " / (" + denominator + ")");
  });
}

SymbolicTransferFunction::SymbolicTransferFunction(const std::string& formula, const std::string& variable,
                                                   const std::vector<std::string>& parameters)
    : impl_(NewImpl()), variable_(variable), parameters_(parameters) {
  const Lock lock(GinacMutex());
  Guarded("formula '" + Shown(formula) + "'", [&] {
    impl_->table = Table(variable, parameters);
    const GiNaC::ex nd = Parse(formula, impl_->table).normal().numer_denom();
    impl_->num = nd.op(0);
    impl_->den = nd.op(1);
    RequireRational(formula);
  });
}

void SymbolicTransferFunction::RequireRational(const std::string& formula) const {
  const GiNaC::ex x = impl_->table.at(variable_);
  if (!impl_->num.expand().is_polynomial(x) || !impl_->den.expand().is_polynomial(x))
    throw std::invalid_argument("formula '" + formula + "' is not a rational function of " + variable_ +
                                " (only +, -, *, / and integer powers of " + variable_ + " are allowed)");
}

SymbolicTransferFunction::~SymbolicTransferFunction() {
  const Lock lock(GinacMutex());
  impl_.reset();
}
SymbolicTransferFunction::SymbolicTransferFunction(const SymbolicTransferFunction& o)
    : impl_(NewImpl(o.impl_.get())), variable_(o.variable_), parameters_(o.parameters_) {}
SymbolicTransferFunction& SymbolicTransferFunction::operator=(const SymbolicTransferFunction& o) {
  const Lock lock(GinacMutex());
  if (this != &o) {
    impl_ = std::make_unique<Impl>(*o.impl_);
    variable_ = o.variable_;
    parameters_ = o.parameters_;
  }
  return *this;
}

SymbolicTransferFunction SymbolicTransferFunction::operator*(const SymbolicTransferFunction& other) const {
  const Lock lock(GinacMutex());
  if (other.variable_ != variable_) throw std::invalid_argument("cannot multiply a transfer function in " + variable_ + " by one in " + other.variable_);
  auto impl = std::make_unique<Impl>();
  auto params = Merge(parameters_, other.parameters_);
  impl->table = Table(variable_, params);
  impl->num = impl_->num * other.impl_->num;
  impl->den = impl_->den * other.impl_->den;
  return SymbolicTransferFunction(std::move(impl), variable_, params);
}

SymbolicTransferFunction SymbolicTransferFunction::ComplementarySensitivity() const {
  const Lock lock(GinacMutex());
  auto impl = std::make_unique<Impl>(*impl_);
  impl->den = impl_->den + impl_->num;
  return SymbolicTransferFunction(std::move(impl), variable_, parameters_).Normalized();
}

SymbolicTransferFunction SymbolicTransferFunction::Substitute(const std::string& name, const std::string& formula,
                                                              const std::string& new_variable,
                                                              const std::vector<std::string>& extra_parameters) const {
  const Lock lock(GinacMutex());
  auto params = Merge(parameters_, extra_parameters);
  params.erase(std::remove(params.begin(), params.end(), new_variable), params.end());
  if (name != variable_) params.erase(std::remove(params.begin(), params.end(), name), params.end());
  auto impl = std::make_unique<Impl>();
  impl->table = Table(new_variable, params);
  if (name != variable_ && new_variable != variable_) impl->table[variable_] = Symbol(variable_);
  const GiNaC::ex value = Parse(formula, impl->table);
  const GiNaC::exmap m{{Symbol(name), value}};
  impl->num = impl_->num.subs(m);
  impl->den = impl_->den.subs(m);
  return SymbolicTransferFunction(std::move(impl), new_variable, params).Normalized();
}

SymbolicTransferFunction SymbolicTransferFunction::TustinToContinuous(const std::string& t) const {
  const Lock lock(GinacMutex());
  return Substitute(variable_, "(1 + s*" + t + "/2)/(1 - s*" + t + "/2)", "s", {t});
}

SymbolicTransferFunction SymbolicTransferFunction::Normalized() const {
  const Lock lock(GinacMutex());
  auto impl = std::make_unique<Impl>(*impl_);
  const GiNaC::ex nd = (impl_->num / impl_->den).normal().numer_denom();
  const GiNaC::symbol x = Symbol(variable_);
  impl->num = nd.op(0).expand().collect(x);
  impl->den = nd.op(1).expand().collect(x);
  // numer_denom's overall sign follows GiNaC's term order, which is hash order and can change from
  // run to run: the denominator's leading coefficient is made to print without a leading minus.
  if (CanonicalLatex(impl->den.lcoeff(x).expand()).rfind('-', 0) == 0) {
    impl->num = (-impl->num).expand().collect(x);
    impl->den = (-impl->den).expand().collect(x);
  }
  return SymbolicTransferFunction(std::move(impl), variable_, parameters_);
}

namespace {
std::vector<std::string> Format(const std::vector<GiNaC::ex>& c, bool latex) {
  std::vector<std::string> out;
  for (const auto& e : c) out.push_back(latex ? ToLatex(e) : ToText(e));
  return out;
}
}  // namespace

std::vector<std::string> SymbolicTransferFunction::NumeratorCoefficients() const {
  const Lock lock(GinacMutex());
  return Format(Coefficients(impl_->num, Symbol(variable_)), false);
}
std::vector<std::string> SymbolicTransferFunction::DenominatorCoefficients() const {
  const Lock lock(GinacMutex());
  return Format(Coefficients(impl_->den, Symbol(variable_)), false);
}
std::vector<std::string> SymbolicTransferFunction::NumeratorCoefficientsLatex() const {
  const Lock lock(GinacMutex());
  return Format(Coefficients(impl_->num, Symbol(variable_)), true);
}
std::vector<std::string> SymbolicTransferFunction::DenominatorCoefficientsLatex() const {
  const Lock lock(GinacMutex());
  return Format(Coefficients(impl_->den, Symbol(variable_)), true);
}

std::string SymbolicTransferFunction::Latex() const {
  const Lock lock(GinacMutex());
  const GiNaC::symbol x = Symbol(variable_);
  return Guarded("the LaTeX of a transfer function",
                 [&] { return "\\frac{" + PolynomialLatex(impl_->num, x) + "}{" + PolynomialLatex(impl_->den, x) + "}"; });
}

std::string SymbolicTransferFunction::Text() const {
  const Lock lock(GinacMutex());
  return "(" + ToText(impl_->num) + ")/(" + ToText(impl_->den) + ")";
}

lti::TransferFunction SymbolicTransferFunction::Evaluate(const ParameterValues& values, double sample_time_s) const {
  const Lock lock(GinacMutex());
  GiNaC::exmap m;
  for (const auto& p : parameters_) {
    auto it = values.find(p);
    if (it == values.end()) throw std::invalid_argument("parameter '" + p + "' has no value");
    if (!std::isfinite(it->second)) throw std::invalid_argument("parameter '" + p + "' = " + std::to_string(it->second) + ": must be finite");
    m[Symbol(p)] = GiNaC::numeric(it->second);
  }
  const GiNaC::symbol x = Symbol(variable_);
  auto to_poly = [&](const GiNaC::ex& e) {
    const GiNaC::ex v = e.subs(m).expand();
    const int degree = v.degree(x);
    std::vector<double> asc(static_cast<std::size_t>(degree + 1), 0.0);
    for (int k = 0; k <= degree; ++k) {
      const GiNaC::ex c = GiNaC::evalf(v.coeff(x, k));
      if (!GiNaC::is_a<GiNaC::numeric>(c)) throw std::invalid_argument("coefficient '" + ToText(c) + "' is not numeric after substitution");
      asc[static_cast<std::size_t>(k)] = GiNaC::ex_to<GiNaC::numeric>(c).to_double();
    }
    return lti::Polynomial::FromAscending(asc);
  };
  return Guarded("evaluating a transfer function", [&] {
    lti::Polynomial den = to_poly(impl_->den);
    if (den.is_zero()) throw std::invalid_argument("denominator of " + Text() + " vanishes for the given parameters");
    return lti::TransferFunction(to_poly(impl_->num), den, sample_time_s);
  });
}

std::map<std::string, int> SymbolicTransferFunction::ParameterDegrees() const {
  const Lock lock(GinacMutex());
  return Guarded("the parameter degrees of a transfer function", [&] {
    const GiNaC::ex num = impl_->num.expand(), den = impl_->den.expand();
    std::map<std::string, int> out;
    for (const auto& p : parameters_) {
      const GiNaC::symbol x = Symbol(p);
      out[p] = std::max(num.degree(x), den.degree(x));
    }
    return out;
  });
}

SymbolicTransferFunction SymbolicLoop(SymbolicTerm term) {
  const Lock lock(GinacMutex());
  const std::vector<std::string> params{"p", "omega_n", "xi", "a0", "a1", "a2", "a3"};
  const SymbolicTransferFunction gs("a0", "s^4 + a3*s^3 + a2*s^2 + a1*s + a0", "s", params);
  std::string gns_den, gaf_ges;
  switch (term) {
    case SymbolicTerm::kStiffness:  // Eq. 11; G_es = p k, G_af = -1/m
      gns_den = "s^2 + 2*xi*omega_n*s + (1 - p)*omega_n^2";
      gaf_ges = "-p*omega_n^2";
      break;
    case SymbolicTerm::kMass:  // Eq. 24; G_es = p m s^2
      gns_den = "(1 - p)*s^2 + 2*xi*omega_n*s + omega_n^2";
      gaf_ges = "-p*s^2";
      break;
    case SymbolicTerm::kDamping:  // Eq. 26; G_es = p c s
      gns_den = "s^2 + 2*xi*omega_n*(1 - p)*s + omega_n^2";
      gaf_ges = "-p*2*xi*omega_n*s";
      break;
  }
  const SymbolicTransferFunction gns("-1", gns_den, "s", params);
  const SymbolicTransferFunction specimen(gaf_ges, "1", "s", params);
  return (specimen * gs * gns).Normalized();
}

}  // namespace rths::symbolic
