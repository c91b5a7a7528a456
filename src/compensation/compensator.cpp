#include "compensation/compensator.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <optional>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>

#include "lti/check.hpp"
#include "symbolic/symbolic_transfer_function.hpp"
#include "lti/constants.hpp"

namespace rths::compensation {

namespace {

using lti::kPi;
using lti::kTwoPi;

// Table 2, numerator and denominator, descending powers z^4 .. z^0, in beta, gamma, Delta_t, tau.
const std::vector<std::string> kLaeParameters{"beta", "gamma", "Delta_t", "tau"};
const std::vector<std::string>& LaeNumeratorFormulas() {
  static const std::vector<std::string> f{
      "0",
      "(4*beta + 2*gamma + 1)*Delta_t^3 + (6*beta + 2*gamma + 2)*tau*Delta_t^2 + (6*beta + 1)*tau^2*Delta_t + 2*beta*tau^3",
      "(-10*beta - 2*gamma + 1)*Delta_t^3 - (18*beta + 4*gamma + 2)*tau*Delta_t^2 - (18*beta + 2)*tau^2*Delta_t - 6*beta*tau^3",
      "8*beta*Delta_t^3 + (18*beta + 2*gamma)*tau*Delta_t^2 + (18*beta + 1)*tau^2*Delta_t + 6*beta*tau^3",
      "-2*beta*Delta_t^3 - 6*beta*tau*Delta_t^2 - 6*beta*tau^2*Delta_t - 2*beta*tau^3"};
  return f;
}
const std::vector<std::string>& LaeDenominatorFormulas() {
  static const std::vector<std::string> f{"2*beta*Delta_t^3", "(-4*beta + 2*gamma + 1)*Delta_t^3",
                                          "(2*beta - 2*gamma + 1)*Delta_t^3", "0", "0"};
  return f;
}

std::string PolynomialFormula(const std::vector<std::string>& descending, const std::string& x) {
  std::string out;
  const int n = static_cast<int>(descending.size()) - 1;
  for (int i = 0; i <= n; ++i) {
    if (!out.empty()) out += " + ";
    out += "(" + descending[static_cast<std::size_t>(i)] + ")*" + x + "^" + std::to_string(n - i);
  }
  return out;
}

// An exact GiNaC literal for a double: a fraction p/q with q <= 1000 when the value is one
// exactly (0, 1/2, 1/4, 1/6 are common Newmark parameters) or a fraction of a power of ten
// (0.0005 s), else the round-trip decimal.
std::string ExactLiteral(double x) {
  double decade = 1.0;
  for (int k = 0; k <= 9; ++k, decade *= 10.0)
    for (int r = 1; r <= 1000; ++r) {
      const double q = r * decade;
      const double p = std::round(x * q);
      if (std::abs(p) < 1e15 && std::abs(p / q - x) <= 4e-16 * std::abs(x)) return fmt::format("({:.0f}/{:.0f})", p, q);
    }
  return fmt::format("({:.17g})", x);
}

// Cancels common factors z^k of a discrete transfer function (coefficients of the lowest
// powers that vanish in both) and normalises the denominator to be monic: the minimal
// realisation when Table 2's coefficients vanish (the z^0 coefficients for beta = 0).
lti::TransferFunction CancelCommonPowersOfZ(const lti::TransferFunction& tf) {
  const auto& num = tf.num().ascending();
  const auto& den = tf.den().ascending();
  int k = 0;
  while (k < num.size() - 1 && k < den.size() - 1 && num[k] == 0.0 && den[k] == 0.0) ++k;
  const lti::Polynomial n(Eigen::VectorXd(num.tail(num.size() - k)));
  const lti::Polynomial d(Eigen::VectorXd(den.tail(den.size() - k)));
  return lti::TransferFunction(n, d, tf.sample_time_s()).Normalized();
}

double MaxRelativeDifference(const lti::TransferFunction& x, const lti::TransferFunction& y, double f_max_hz) {
  double worst = 0.0;
  const int n = 400;
  for (int i = 0; i <= n; ++i) {
    const double w = kTwoPi * f_max_hz * (0.001 + 0.999 * i / n);
    const std::complex<double> a = x.FrequencyResponse(w), b = y.FrequencyResponse(w);
    worst = std::max(worst, std::abs(a - b) / std::abs(b));
  }
  return worst;
}

bool Disagree(const lti::TransferFunction& discrete, const lti::TransferFunction& continuous, double f_hz, double max_gain_db,
              double max_phase_deg) {
  const double w = kTwoPi * f_hz;
  const std::complex<double> d = discrete.FrequencyResponse(w), c = continuous.FrequencyResponse(w);
  const double gain_db = 20.0 * std::log10(std::abs(c) / std::abs(d));
  const double phase_deg = std::arg(c / d) * 180.0 / kPi;
  return !(std::abs(gain_db) <= max_gain_db && std::abs(phase_deg) <= max_phase_deg);
}

}  // namespace

std::string to_string(CompensatorKind kind) {
  switch (kind) {
    case CompensatorKind::kNone: return "none";
    case CompensatorKind::kLae: return "lae";
    case CompensatorKind::kIc: return "ic";
    case CompensatorKind::kPlc: return "plc";
    case CompensatorKind::kCustom: return "custom";
  }
  return "?";
}

CompensatorKind ParseCompensatorKind(const std::string& text) {
  for (auto k : AllCompensatorKinds())
    if (text == to_string(k)) return k;
  if (text == to_string(CompensatorKind::kCustom)) return CompensatorKind::kCustom;
  throw std::invalid_argument("compensator '" + text + "': must be one of none, lae, ic, plc, custom");
}

std::vector<CompensatorKind> AllCompensatorKinds() {
  return {CompensatorKind::kNone, CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc};
}

void CompensatorOptions::Validate() const {
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("CompensatorOptions::sample_rate_hz = {:g} must be finite and > 0", sample_rate_hz));
  if (std::isnan(delay_s)) {
    if (delay_steps < 1)
      throw std::invalid_argument(fmt::format("CompensatorOptions::delay_steps = {} must be >= 1", delay_steps));
  } else if (!std::isfinite(delay_s) || !(delay_s > 0.0)) {
    throw std::invalid_argument(fmt::format("CompensatorOptions::delay_s = {:g} s must be finite and > 0", delay_s));
  }
  if (!std::isfinite(beta) || beta < 0.0 || beta > 0.5)
    throw std::invalid_argument(fmt::format("CompensatorOptions::beta = {:g} must be in [0, 0.5] (Newmark beta of Table 2)", beta));
  if (!std::isfinite(gamma) || gamma < 0.5 || gamma > 1.0)
    throw std::invalid_argument(fmt::format("CompensatorOptions::gamma = {:g} must be in [0.5, 1] (Newmark gamma of Table 2)", gamma));
  if (!std::isfinite(w1)) throw std::invalid_argument(fmt::format("CompensatorOptions::w1 = {:g} must be finite", w1));
  if (!std::isfinite(w2)) throw std::invalid_argument(fmt::format("CompensatorOptions::w2 = {:g} must be finite", w2));
  if (kind == CompensatorKind::kPlc && w1 == 0.0)
    throw std::invalid_argument("CompensatorOptions::w1 = 0: the PLC denominator W1 z^2 + W2 z + 1 needs W1 != 0");
  if (kind == CompensatorKind::kCustom) {
    auto degree = [](const std::vector<double>& c, const char* name) {
      if (c.empty()) throw std::invalid_argument(fmt::format("CompensatorOptions::{} is empty: a custom C(z) needs coefficients", name));
      for (double x : c)
        if (!std::isfinite(x)) throw std::invalid_argument(fmt::format("CompensatorOptions::{} has {:g}: coefficients must be finite", name, x));
      std::size_t lead = 0;
      while (lead < c.size() && c[lead] == 0.0) ++lead;
      return lead == c.size() ? -1 : static_cast<int>(c.size() - 1 - lead);
    };
    const int dn = degree(numerator_z, "numerator_z");
    const int dd = degree(denominator_z, "denominator_z");
    if (dd < 0) throw std::invalid_argument("CompensatorOptions::denominator_z is zero: a custom C(z) needs a non-zero denominator");
    if (dn > dd)
      throw std::invalid_argument(fmt::format("CompensatorOptions::numerator_z has degree {} > the denominator's {}: a custom C(z) must be proper (causal)", dn, dd));
  }
}

double CompensatorOptions::DelayS() const { return std::isnan(delay_s) ? delay_steps / sample_rate_hz : delay_s; }

int CompensatorOptions::DelaySteps() const {
  if (std::isnan(delay_s)) return delay_steps;
  return std::max(1, static_cast<int>(std::lround(delay_s * sample_rate_hz)));
}

LaeCoefficientFormulas LaeTable2Formulas() {
  LaeCoefficientFormulas out;
  for (const auto& f : LaeNumeratorFormulas()) {
    const symbolic::SymbolicTransferFunction c(f, "1", "z", kLaeParameters);
    out.numerator.push_back(c.NumeratorCoefficients().back());
    out.numerator_latex.push_back(c.NumeratorCoefficientsLatex().back());
  }
  for (const auto& f : LaeDenominatorFormulas()) {
    const symbolic::SymbolicTransferFunction c(f, "1", "z", kLaeParameters);
    out.denominator.push_back(c.NumeratorCoefficients().back());
    out.denominator_latex.push_back(c.NumeratorCoefficientsLatex().back());
  }
  return out;
}

void LaeTable2Coefficients(double beta, double gamma, double dt_s, double tau_s, std::vector<double>* numerator,
                           std::vector<double>* denominator) {
  const symbolic::ParameterValues v{{"beta", beta}, {"gamma", gamma}, {"Delta_t", dt_s}, {"tau", tau_s}};
  numerator->clear();
  denominator->clear();
  for (const auto& f : LaeNumeratorFormulas())
    numerator->push_back(symbolic::SymbolicTransferFunction(f, "1", "z", kLaeParameters).Evaluate(v).num()[0]);
  for (const auto& f : LaeDenominatorFormulas())
    denominator->push_back(symbolic::SymbolicTransferFunction(f, "1", "z", kLaeParameters).Evaluate(v).num()[0]);
}

double AgreementLimitHz(const lti::TransferFunction& discrete, const lti::TransferFunction& continuous, double max_gain_db,
                        double max_phase_deg) {
  RTHS_CHECK(discrete.is_discrete() && !continuous.is_discrete());
  const double nyquist_hz = 0.5 / discrete.sample_time_s();
  // Logarithmic grid from 1e-4 of Nyquist; the first disagreeing point is bracketed and bisected.
  const int n = 4000;
  double previous = 1e-4 * nyquist_hz;
  if (Disagree(discrete, continuous, previous, max_gain_db, max_phase_deg)) return 0.0;
  for (int i = 1; i <= n; ++i) {
    const double f = nyquist_hz * std::pow(1e-4, 1.0 - static_cast<double>(i) / n) * (1.0 - 1e-9);
    if (Disagree(discrete, continuous, f, max_gain_db, max_phase_deg)) {
      double lo = previous, hi = f;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (Disagree(discrete, continuous, mid, max_gain_db, max_phase_deg) ? hi : lo) = mid;
      }
      return lo;
    }
    previous = f;
  }
  return nyquist_hz;
}

void Compensator::ThrowUndescribed() {
  throw std::logic_error("this compensator was built with CompensatorDetail::kTransferFunctions: C(z) and C(s) only, no LaTeX, "
                         "agreement limit or cross-check");
}

namespace {

// The symbolic forms of a compensator that do not depend on its delay or weights: the formula in
// its parameters, the reduced form (LAE: beta and gamma substituted exactly), and the reduced
// form's Tustin equivalent in s. They cost GiNaC's normalisation, the bulk of building a
// compensator, and are the same for every candidate of a design but its beta and gamma.
struct SymbolicForms {
  symbolic::SymbolicTransferFunction general, reduced, tustin;
};

SymbolicForms BuildForms(const CompensatorOptions& options) {
  auto forms = [](symbolic::SymbolicTransferFunction general, symbolic::SymbolicTransferFunction reduced) {
    symbolic::SymbolicTransferFunction tustin = reduced.TustinToContinuous("Delta_t");
    return SymbolicForms{std::move(general), std::move(reduced), std::move(tustin)};
  };
  switch (options.kind) {
    case CompensatorKind::kNone: {
      symbolic::SymbolicTransferFunction one("1", "1", "z", std::vector<std::string>{});
      return forms(one, one);
    }
    case CompensatorKind::kLae: {
      symbolic::SymbolicTransferFunction general(PolynomialFormula(LaeNumeratorFormulas(), "z"),
                                                 PolynomialFormula(LaeDenominatorFormulas(), "z"), "z", kLaeParameters);
      // Substituting the Newmark parameters exactly lets GiNaC cancel the vanishing
      // coefficients' powers of z symbolically: the minimal realisation in Delta_t and tau.
      symbolic::SymbolicTransferFunction reduced =
          general.Substitute("beta", ExactLiteral(options.beta), "z").Substitute("gamma", ExactLiteral(options.gamma), "z");
      return forms(std::move(general), std::move(reduced));
    }
    case CompensatorKind::kIc: {
      symbolic::SymbolicTransferFunction ic("(n + 1)*z - n", "z", "z", std::vector<std::string>{"n"});
      return forms(ic, ic);
    }
    case CompensatorKind::kCustom: {
      std::vector<std::string> num, den;
      for (double x : options.numerator_z) num.push_back(ExactLiteral(x));
      for (double x : options.denominator_z) den.push_back(ExactLiteral(x));
      symbolic::SymbolicTransferFunction custom(PolynomialFormula(num, "z"), PolynomialFormula(den, "z"), "z",
                                                std::vector<std::string>{});
      return forms(custom, custom);
    }
    case CompensatorKind::kPlc: {
      symbolic::SymbolicTransferFunction plc("(W1 + (W1 + W2 + 1)*alpha)*z^2 + (W2 - (W1 + W2 + 1)*alpha)*z + 1", "W1*z^2 + W2*z + 1",
                                             "z", std::vector<std::string>{"W1", "W2", "alpha"});
      return forms(plc, plc);
    }
  }
  throw std::logic_error("MakeCompensator: unknown compensator kind");
}

// The forms of the built-in kinds, kept per thread (GiNaC's objects are not shared between
// threads): keyed by the kind and, for LAE, the exact beta and gamma. A custom C(z) is built each time.
const SymbolicForms& FormsOf(const CompensatorOptions& options, std::optional<SymbolicForms>* own) {
  if (options.kind == CompensatorKind::kCustom) return own->emplace(BuildForms(options));
  using Key = std::tuple<CompensatorKind, double, double>;
  thread_local std::map<Key, SymbolicForms> cache;
  const bool lae = options.kind == CompensatorKind::kLae;
  const Key key{options.kind, lae ? options.beta : 0.0, lae ? options.gamma : 0.0};
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  constexpr std::size_t kMaxForms = 64;  // a design's beta-gamma scan stays far below; anything more starts afresh
  if (cache.size() >= kMaxForms) cache.clear();
  return cache.emplace(key, BuildForms(options)).first->second;
}

}  // namespace

Compensator MakeCompensator(const CompensatorOptions& options, CompensatorDetail detail) {
  options.Validate();
  const bool full = detail == CompensatorDetail::kFull;
  Compensator c;
  c.described_ = full;
  c.kind_ = options.kind;
  c.options_ = options;
  const double dt = options.sample_time_s();
  const int n = options.DelaySteps();
  symbolic::ParameterValues values{{"Delta_t", dt}};
  switch (options.kind) {
    case CompensatorKind::kNone:
    case CompensatorKind::kCustom: break;
    case CompensatorKind::kLae: values["tau"] = options.DelayS(); break;
    case CompensatorKind::kIc: values["n"] = n; break;
    case CompensatorKind::kPlc:
      values["W1"] = options.w1;
      values["W2"] = options.w2;
      values["alpha"] = n;
      break;
  }
  std::optional<SymbolicForms> own;
  const SymbolicForms& forms = FormsOf(options, &own);
  if (full && options.kind == CompensatorKind::kLae) {
    // Table 2's layout: each coefficient's formula beside its power of z.
    const auto f = LaeTable2Formulas();
    auto poly = [](const std::vector<std::string>& coefficients) {
      std::string out;
      for (std::size_t i = 0; i < coefficients.size(); ++i) {
        if (coefficients[i] == "0") continue;
        const int power = static_cast<int>(coefficients.size() - 1 - i);
        if (!out.empty()) out += " + ";
        out += "\\left(" + coefficients[i] + "\\right)" + (power > 1 ? " z^{" + std::to_string(power) + "}" : power == 1 ? " z" : "");
      }
      return out;
    };
    c.latex_ = "\\frac{" + poly(f.numerator_latex) + "}{" + poly(f.denominator_latex) + "}";
  } else if (full) {
    c.latex_ = forms.general.Latex();
  }
  c.discrete_ = CancelCommonPowersOfZ(forms.reduced.Evaluate(values, dt));
  if (full) {
    symbolic::ParameterValues all = values;
    symbolic::SymbolicTransferFunction numeric = forms.reduced;
    for (const auto& p : forms.reduced.parameters()) numeric = numeric.Substitute(p, ExactLiteral(all.at(p)), "z");
    c.latex_numeric_ = numeric.Latex();
  }
  // Tustin symbolically: z = (1 + s Delta_t/2)/(1 - s Delta_t/2), collected in s (Eq. 21).
  c.continuous_ = forms.tustin.Evaluate(values).Normalized();
  c.stable_ = c.discrete_.IsStable();
  if (!c.stable_ && !options.allow_unstable) {
    std::string poles;
    for (const auto& p : c.discrete_.Poles()) poles += fmt::format(" {:.4g}{:+.4g}j (|z| = {:.4g})", p.real(), p.imag(), std::abs(p));
    throw std::invalid_argument(fmt::format("{} compensator with these settings is unstable: poles{}; pass allow_unstable "
                                            "(--allow-unstable) to analyse it anyway",
                                            to_string(options.kind), poles));
  }
  if (!full) return c;
  if (options.kind == CompensatorKind::kNone) {
    // C = 1 is its own Tustin equivalent: they agree up to Nyquist, what the sweep below finds
    // after 4000 evaluations (every uncompensated margin builds one: a sweep of single margins
    // spent a quarter of its time here).
    c.agreement_limit_hz_ = 0.5 / c.discrete_.sample_time_s();
    c.tustin_cross_check_ = 0.0;
    return c;
  }
  c.agreement_limit_hz_ = AgreementLimitHz(c.discrete_, c.continuous_);
  c.tustin_cross_check_ =
      MaxRelativeDifference(c.continuous_, c.discrete_.TustinToContinuous(), std::max(c.agreement_limit_hz_, 1.0));
  return c;
}

std::string to_string(DelayRule rule) {
  switch (rule) {
    case DelayRule::kBandMax: return "band_max";
    case DelayRule::kPhaseDelayAtFrequency: return "phase_delay_at_frequency";
    case DelayRule::kBandMean: return "band_mean";
  }
  return "?";
}

DelayRule ParseDelayRule(const std::string& text) {
  if (text == "band_max") return DelayRule::kBandMax;
  if (text == "phase_delay_at_frequency") return DelayRule::kPhaseDelayAtFrequency;
  if (text == "band_mean") return DelayRule::kBandMean;
  throw std::invalid_argument("delay rule '" + text + "': must be band_max, phase_delay_at_frequency or band_mean");
}

void DelayEstimateOptions::Validate() const {
  if (!std::isfinite(frequency_hz) || !(frequency_hz > 0.0))
    throw std::invalid_argument(fmt::format("DelayEstimateOptions::frequency_hz = {:g} must be finite and > 0", frequency_hz));
  if (!std::isfinite(band_min_hz) || !(band_min_hz > 0.0))
    throw std::invalid_argument(fmt::format("DelayEstimateOptions::band_min_hz = {:g} must be finite and > 0", band_min_hz));
  if (!std::isfinite(band_max_hz) || !(band_max_hz > band_min_hz))
    throw std::invalid_argument(
        fmt::format("DelayEstimateOptions::band_max_hz = {:g} must be finite and > band_min_hz = {:g}", band_max_hz, band_min_hz));
  if (band_points < 2) throw std::invalid_argument(fmt::format("DelayEstimateOptions::band_points = {} must be >= 2", band_points));
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("DelayEstimateOptions::sample_rate_hz = {:g} must be finite and > 0", sample_rate_hz));
}

double PhaseDelayS(const model::ServoModel& servo, double omega) {
  RTHS_CHECK(omega > 0.0);
  // -angle G(jw) = sum over the poles of angle(jw - p_i): each term is continuous in w for a
  // stable pole, so the sum is the phase unwrapped from DC without tracking branches.
  double phase = 0.0;
  for (const auto& p : servo.Poles()) phase += std::arg(std::complex<double>(0.0, omega) - p);
  // At w -> 0 each conjugate pair contributes 0, so the sum starts at 0 for a stable model.
  double offset = 0.0;
  for (const auto& p : servo.Poles()) offset += std::arg(std::complex<double>(0.0, 0.0) - p);
  return (phase - offset) / omega;
}

double PhaseDelayS(const lti::TransferFunction& actuator, double transport_delay_s, double omega) {
  RTHS_CHECK(omega > 0.0);
  // As for the servo model: each pole's and zero's angle is continuous in w, so the sums are the
  // phase unwrapped from DC.
  const std::complex<double> jw(0.0, omega), zero(0.0, 0.0);
  double phase = 0.0;
  for (const auto& p : actuator.Poles()) phase += std::arg(jw - p) - std::arg(zero - p);
  for (const auto& z : actuator.Zeros()) phase -= std::arg(jw - z) - std::arg(zero - z);
  return phase / omega + transport_delay_s;
}

DelayEstimate EstimateDelay(const model::ServoModel& servo, const DelayEstimateOptions& options) {
  servo.RequireStable();
  DelayEstimate e = EstimateDelay(servo.TransferFunction(), 0.0, options);
  e.low_frequency_delay_s = servo.a1() / servo.a0();
  return e;
}

DelayEstimate EstimateDelay(const lti::TransferFunction& actuator, double transport_delay_s, const DelayEstimateOptions& options) {
  options.Validate();
  if (!actuator.IsStable()) throw std::invalid_argument("EstimateDelay: the actuator has a pole in the closed right half-plane");
  const auto PhaseDelayAt = [&](double omega) { return PhaseDelayS(actuator, transport_delay_s, omega); };
  DelayEstimate e;
  double smallest = std::numeric_limits<double>::infinity();
  for (const auto& p : actuator.Poles()) smallest = std::min(smallest, std::abs(p));
  e.low_frequency_delay_s = PhaseDelayAt(1e-6 * (std::isfinite(smallest) && smallest > 0.0 ? smallest : 1.0));
  e.min_phase_delay_s = std::numeric_limits<double>::infinity();
  e.max_phase_delay_s = -std::numeric_limits<double>::infinity();
  double sum = 0.0;
  const double step_hz = (options.band_max_hz - options.band_min_hz) / (options.band_points - 1);
  int i_max = 0;
  for (int i = 0; i < options.band_points; ++i) {
    const double f = options.band_min_hz + step_hz * i;
    const double d = PhaseDelayAt(kTwoPi * f);
    sum += d;
    e.min_phase_delay_s = std::min(e.min_phase_delay_s, d);
    if (d > e.max_phase_delay_s) {
      e.max_phase_delay_s = d;
      i_max = i;
    }
  }
  {
    // Golden-section refinement of the maximum between the grid neighbours.
    auto delay_at = [&](double f) { return PhaseDelayAt(kTwoPi * f); };
    double a = options.band_min_hz + step_hz * std::max(0, i_max - 1);
    double b = options.band_min_hz + step_hz * std::min(options.band_points - 1, i_max + 1);
    const double g = 0.3819660112501051;
    double x1 = a + g * (b - a), x2 = b - g * (b - a), f1 = delay_at(x1), f2 = delay_at(x2);
    for (int it = 0; it < 60; ++it) {
      if (f1 >= f2) {
        b = x2; x2 = x1; f2 = f1; x1 = a + g * (b - a); f1 = delay_at(x1);
      } else {
        a = x1; x1 = x2; f1 = f2; x2 = b - g * (b - a); f2 = delay_at(x2);
      }
    }
    e.max_phase_delay_frequency_hz = options.band_min_hz + step_hz * i_max;
    if (std::max(f1, f2) > e.max_phase_delay_s) {
      e.max_phase_delay_s = std::max(f1, f2);
      e.max_phase_delay_frequency_hz = f1 >= f2 ? x1 : x2;
    }
  }
  switch (options.rule) {
    case DelayRule::kBandMax:
      e.delay_s = e.max_phase_delay_s;
      e.rule = fmt::format("largest phase delay -angle G(jw)/w over [{:g}, {:g}] Hz (at {:.3g} Hz)", options.band_min_hz,
                           options.band_max_hz, e.max_phase_delay_frequency_hz);
      break;
    case DelayRule::kPhaseDelayAtFrequency:
      e.delay_s = PhaseDelayAt(kTwoPi * options.frequency_hz);
      e.rule = fmt::format("phase delay -angle G(jw)/w at {:g} Hz", options.frequency_hz);
      break;
    case DelayRule::kBandMean:
      e.delay_s = sum / options.band_points;
      e.rule = fmt::format("mean phase delay -angle G(jw)/w over {} points in [{:g}, {:g}] Hz", options.band_points,
                           options.band_min_hz, options.band_max_hz);
      break;
  }
  e.steps_exact = e.delay_s * options.sample_rate_hz;
  e.delay_steps = std::max(1, static_cast<int>(std::lround(e.steps_exact)));
  e.rule += fmt::format("; steps = round(tau x {:g} Hz)", options.sample_rate_hz);
  return e;
}

}  // namespace rths::compensation
