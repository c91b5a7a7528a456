#include "identification/model_structure.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <cmath>
#include <cstdio>
#include <stdexcept>


#include "identification/diagnosis.hpp"
#include "identification/least_squares_detail.hpp"
#include "identification/residual_analysis.hpp"
#include "identification/time_domain_detail.hpp"
#include "lti/constants.hpp"
#include "lti/polynomial.hpp"

namespace rths::identification {
namespace {

using lti::kPi;
// Above this multiple of the band's upper edge a pole is not placed by the data.
constexpr double kPoleEdgeFactor = 1.5;
constexpr double kZ95 = 1.959963984540054;
// Raw parameters beyond this magnitude are outside any physical range (e^40 ~ 2e17).
constexpr double kThetaLimit = 40.0;
// The time-domain selection compares the candidates on at most this many estimation samples.
constexpr std::size_t kTimeEstimationSamples = 16384;

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

int Sections(const ModelStructure& s) { return s.poles / 2; }
bool OddPole(const ModelStructure& s) { return s.poles % 2 == 1; }
int GainIndex(const ModelStructure& s) { return s.four_pole ? -1 : 0; }
int SectionIndex(const ModelStructure& s, int j) { return (s.four_pole ? 0 : 1) + 2 * j; }
int PoleIndex(const ModelStructure& s) { return (s.four_pole ? 0 : 1) + 2 * Sections(s); }
int ZeroIndex(const ModelStructure& s, int k) { return PoleIndex(s) + (OddPole(s) ? 1 : 0) + (k - 1); }
int DelayIndex(const ModelStructure& s) { return ZeroIndex(s, 1) + s.zeros; }

// The coefficients of theta, computed once per parameter vector (the response is evaluated at
// thousands of frequencies for each).
struct Coefficients {
  double gain = 1.0, delay = 0.0;
  std::vector<double> b1, b2;  // sections: 1 + b1 nu + b2 nu^2
  double pole = 0.0;           // 1 + nu / pole (odd NP)
  std::vector<double> zeros;   // 1 + c_1 nu + ...
  bool odd = false, has_delay = false;
};

Coefficients CoefficientsOf(const ModelStructure& s, const Eigen::VectorXd& t) {
  Coefficients c;
  c.gain = s.four_pole ? 1.0 : std::exp(t(GainIndex(s)));
  for (int j = 0; j < Sections(s); ++j) {
    const double n = std::exp(t(SectionIndex(s, j))), z = std::exp(t(SectionIndex(s, j) + 1));
    c.b1.push_back(2.0 * z / n);
    c.b2.push_back(1.0 / (n * n));
  }
  c.odd = OddPole(s);
  if (c.odd) c.pole = std::exp(t(PoleIndex(s)));
  for (int k = 1; k <= s.zeros; ++k) c.zeros.push_back(t(ZeroIndex(s, k)));
  c.has_delay = s.delay;
  if (s.delay) c.delay = std::exp(t(DelayIndex(s)));
  return c;
}

// G(nu) at nu = j x, x = w / Omega, without the hold. In real arithmetic: each factor of the
// denominator is a + j b with real a, b at an imaginary nu (the time-domain fit evaluates this at
// every bin and alias of a record's transform, once per simulation).
inline __attribute__((always_inline)) std::complex<double> ScaledResponse(const Coefficients& c, double x) {
  double dr = 1.0, di = 0.0;  // the denominator
  const auto times = [&dr, &di](double a, double b) {
    const double r = dr * a - di * b;
    di = dr * b + di * a;
    dr = r;
  };
  const double x2 = x * x;
  for (std::size_t j = 0; j < c.b1.size(); ++j) times(1.0 - c.b2[j] * x2, c.b1[j] * x);
  if (c.odd) times(1.0, x / c.pole);
  double nr = 1.0, ni = 0.0;  // the numerator 1 + sum_k c_k (j x)^k, j^k = 1, j, -1, -j, ...
  double power = 1.0;
  for (std::size_t k = 0; k < c.zeros.size(); ++k) {
    power *= x;
    const double term = c.zeros[k] * power;
    switch ((k + 1) % 4) {
      case 0: nr += term; break;
      case 1: ni += term; break;
      case 2: nr -= term; break;
      default: ni -= term; break;
    }
  }
  // gain * num * conj(den) / |den|^2
  const double scale = c.gain / (dr * dr + di * di);
  std::complex<double> g((nr * dr + ni * di) * scale, (ni * dr - nr * di) * scale);
  if (c.has_delay) g *= std::polar(1.0, -x * c.delay);
  return g;
}

std::complex<double> ScaledResponse(const ModelStructure& s, const Eigen::VectorXd& t, double x) {
  return ScaledResponse(CoefficientsOf(s, t), x);
}

constexpr int kAliases = kHoldAliases;

// The structure's exact response to a zero-order-held command (detail::StepInvariant), from its
// partial fractions in the scaled variable nu = s / Omega: G(nu) = d + sum_i r_i / (nu - q_i) gives
// the poles p_i = Omega q_i and R_i / p_i = r_i / q_i. nullopt when they do not exist or are not
// finite (an improper structure, a repeated pole): the caller then folds the first aliases.
std::optional<detail::StepInvariant> ExactZohOf(const Coefficients& c, double omega_scale, double sample_time_s) {
  using C = std::complex<double>;
  std::vector<C> q;
  double lead = 1.0;  // the denominator's leading coefficient in nu
  for (std::size_t j = 0; j < c.b1.size(); ++j) {
    const C root = std::sqrt(C(c.b1[j] * c.b1[j] - 4.0 * c.b2[j], 0.0));
    q.push_back((-c.b1[j] + root) / (2.0 * c.b2[j]));
    q.push_back((-c.b1[j] - root) / (2.0 * c.b2[j]));
    lead *= c.b2[j];
  }
  if (c.odd) {
    q.push_back(-c.pole);
    lead /= c.pole;
  }
  if (q.empty() || c.zeros.size() > q.size()) return std::nullopt;
  std::vector<C> poles, residues;  // in s: p_i = Omega q_i, R_i = Omega r_i
  for (std::size_t i = 0; i < q.size(); ++i) {
    C num = 1.0, power = 1.0;
    for (double ck : c.zeros) power *= q[i], num += ck * power;
    C den = lead;
    for (std::size_t j = 0; j < q.size(); ++j)
      if (j != i) den *= q[i] - q[j];
    poles.push_back(omega_scale * q[i]);
    residues.push_back(omega_scale * c.gain * num / den);
  }
  return detail::StepInvariantOf(c.gain, poles, residues, c.has_delay ? c.delay / omega_scale : 0.0, sample_time_s);
}

// The band's bins tabulated once per fit: the scaled frequencies of each bin's aliases, the hold
// there, and the weight 1 / (eps |H|).
struct BandTable {
  int per = 1;                        // aliases per bin (1 for a band-limited command, else 3)
  std::vector<double> nu;             // w_k / Omega, per bin and alias
  std::vector<std::complex<double>> hold;
  std::vector<double> weight;
  std::vector<double> alias_nu;       // the aliases' offsets k ws / Omega
  double omega = 1.0;                 // Omega [rad/s]
  BandTable(const FitBand& band, double omega_scale) : omega(omega_scale) {
    const bool aliases = band.intersample != InterSample::kBandLimited && band.sample_time_s > 0.0;
    const int kmax = aliases ? kAliases : 0;
    per = 2 * kmax + 1;
    const double ws = aliases ? 2.0 * kPi / band.sample_time_s : 0.0;
    for (int k = -kmax; k <= kmax; ++k) alias_nu.push_back(k * ws / omega);
    for (std::size_t i = 0; i < band.size(); ++i) {
      for (int k = -kmax; k <= kmax; ++k) {
        const double a = band.omega_rad_s[i] + k * ws;
        nu.push_back(a / omega);
        hold.push_back(band.Hold(a));
      }
      weight.push_back(1.0 / (band.relative_std_error[i] * std::abs(band.response[i])));
    }
  }
};

Eigen::VectorXd Residuals(const FitBand& band, const BandTable& table, const ModelStructure& s, const Eigen::VectorXd& t) {
  Eigen::VectorXd r(2 * band.size());
  if (!t.allFinite() || t.cwiseAbs().maxCoeff() > kThetaLimit) {
    r.setConstant(std::numeric_limits<double>::infinity());
    return r;
  }
  Coefficients c = CoefficientsOf(s, t);
  if (band.intersample == InterSample::kZeroOrderHold && band.sample_time_s > 0.0) {
    // Under a zero-order hold the sampled response is exact (every alias), when the partial
    // fractions exist; else the first aliases below.
    if (const auto e = ExactZohOf(c, table.omega, band.sample_time_s)) {
      for (std::size_t i = 0; i < band.size(); ++i) {
        const std::complex<double> d = (band.response[i] - e->At(band.omega_rad_s[i], band.sample_time_s)) * table.weight[i];
        r(2 * i) = d.real();
        r(2 * i + 1) = d.imag();
      }
      return r;
    }
  }
  const bool delay = c.has_delay;
  c.has_delay = false;  // the delay's phasor: one per bin, times one per alias
  std::vector<std::complex<double>> alias_rotation;
  for (double a : table.alias_nu) alias_rotation.push_back(delay ? std::polar(1.0, -a * c.delay) : 1.0);
  for (std::size_t i = 0; i < band.size(); ++i) {
    std::complex<double> m = 0.0;
    const std::size_t base = i * table.per;
    const double nu0 = table.nu[base + table.per / 2];
    for (int k = 0; k < table.per; ++k)
      m += ScaledResponse(c, table.nu[base + k]) * table.hold[base + k] * alias_rotation[k];
    if (delay) m *= std::polar(1.0, -nu0 * c.delay);
    const std::complex<double> e = (band.response[i] - m) * table.weight[i];
    r(2 * i) = e.real();
    r(2 * i + 1) = e.imag();
  }
  return r;
}

// Stable by construction, but a section whose damping has run to ~0 (or a parameter to its limit)
// sits on the imaginary axis to working precision: not a stable model.
constexpr double kMinDamping = 1e-6;
bool MarginallyStable(const ModelStructure& s, const Eigen::VectorXd& t) {
  if (!t.allFinite() || t.cwiseAbs().maxCoeff() > kThetaLimit) return true;
  for (int j = 0; j < Sections(s); ++j)
    if (std::exp(t(SectionIndex(s, j) + 1)) < kMinDamping) return true;
  return false;
}

// Sections and real poles of the roots (in nu) of a stable-reflected denominator; false when the
// roots cannot be grouped (then the caller uses the default start).
bool ThetaOfRoots(const ModelStructure& s, std::vector<std::complex<double>> roots, Eigen::VectorXd& t) {
  if (static_cast<int>(roots.size()) != s.poles) return false;
  std::vector<std::complex<double>> pairs;
  std::vector<double> reals;
  for (auto r : roots) {
    if (!std::isfinite(r.real()) || !std::isfinite(r.imag())) return false;
    if (r.real() > 0.0) r = -std::conj(r);  // reflected into the left half-plane
    const double m = std::max(std::abs(r), 1e-4);
    if (std::abs(r.imag()) <= 1e-7 * m) reals.push_back(std::max(-r.real(), 1e-4));
    else if (r.imag() > 0.0) pairs.push_back(r);
  }
  if (static_cast<int>(2 * pairs.size() + reals.size()) != s.poles) return false;
  std::sort(reals.begin(), reals.end());
  int j = 0;
  for (const auto& p : pairs) {
    t(SectionIndex(s, j)) = std::log(std::abs(p));
    t(SectionIndex(s, j) + 1) = std::log(std::max(-p.real() / std::abs(p), 1e-3));
    ++j;
  }
  std::size_t k = 0;
  if (OddPole(s)) {
    t(PoleIndex(s)) = std::log(reals.front());  // the slowest real pole alone
    k = 1;
  }
  for (; k + 1 < reals.size() && j < Sections(s); k += 2, ++j) {
    const double a = reals[k], b = reals[k + 1];
    const double n = std::sqrt(a * b);
    t(SectionIndex(s, j)) = std::log(n);
    t(SectionIndex(s, j) + 1) = std::log((a + b) / (2.0 * n));
  }
  return j == Sections(s);
}

// A start by Sanathanan-Koerner least squares of the response with the trial delay divided out.
bool LinearStart(const FitBand& band, const ModelStructure& s, double omega, double delay_scaled, Eigen::VectorXd& t) {
  const int np = s.poles, nz = s.four_pole ? -1 : s.zeros;  // nz = -1: numerator fixed at 1
  const int unknowns = np + nz + 1;
  const std::size_t n = band.size();
  std::vector<std::complex<double>> nu(n), hc(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = band.omega_rad_s[i];
    nu[i] = {0.0, w / omega};
    hc[i] = band.response[i] / (band.Hold(w) * std::exp(-nu[i] * delay_scaled));
  }
  std::vector<double> previous(n, 1.0);
  Eigen::VectorXd x;
  for (int it = 0; it < 7; ++it) {
    Eigen::MatrixXd a(2 * n, unknowns);
    Eigen::VectorXd b(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
      const double w = 1.0 / (band.relative_std_error[i] * std::abs(hc[i]) * previous[i]);
      std::complex<double> power = 1.0;
      for (int k = 1; k <= np; ++k) {
        power *= nu[i];
        const std::complex<double> c = hc[i] * power * w;
        a(2 * i, k - 1) = c.real();
        a(2 * i + 1, k - 1) = c.imag();
      }
      power = 1.0;
      for (int k = 0; k <= nz; ++k) {
        const std::complex<double> c = -power * w;
        a(2 * i, np + k) = c.real();
        a(2 * i + 1, np + k) = c.imag();
        power *= nu[i];
      }
      const std::complex<double> rhs = (nz < 0 ? 1.0 - hc[i] : -hc[i]) * w;
      b(2 * i) = rhs.real();
      b(2 * i + 1) = rhs.imag();
    }
    x = a.colPivHouseholderQr().solve(b);
    if (!x.allFinite()) return false;
    for (std::size_t i = 0; i < n; ++i) {
      std::complex<double> d = 1.0, power = 1.0;
      for (int k = 1; k <= np; ++k) {
        power *= nu[i];
        d += x(k - 1) * power;
      }
      previous[i] = std::max(std::abs(d), 1e-12);
    }
  }
  Eigen::VectorXd den(np + 1);
  den(0) = 1.0;
  for (int k = 1; k <= np; ++k) den(k) = x(k - 1);
  if (!(std::abs(den(np)) > 0.0)) return false;
  if (!ThetaOfRoots(s, lti::Polynomial(den).Roots(), t)) return false;
  if (!s.four_pole) {
    const double n0 = x(np);
    t(GainIndex(s)) = std::log(std::max(std::abs(n0), 1e-12));
    for (int k = 1; k <= s.zeros; ++k) t(ZeroIndex(s, k)) = std::abs(n0) > 0.0 ? x(np + k) / n0 : 0.0;
  }
  if (s.delay) t(DelayIndex(s)) = std::log(delay_scaled);
  return t.allFinite();
}

// Poles spread over the band, damping 0.7, the gain of the lowest bin.
Eigen::VectorXd DefaultStart(const FitBand& band, const ModelStructure& s, double omega, double delay_scaled, double spread) {
  Eigen::VectorXd t = Eigen::VectorXd::Zero(s.ParameterCount());
  if (!s.four_pole) t(GainIndex(s)) = std::log(std::max(std::abs(band.response.front()), 1e-12));
  const double lo = std::max(band.omega_rad_s.front() / omega, 1e-3);
  const int count = Sections(s) + (OddPole(s) ? 1 : 0);
  for (int j = 0; j < count; ++j) {
    const double f = count == 1 ? 0.5 : static_cast<double>(j) / (count - 1);
    const double n = spread * std::exp(std::log(lo) + f * (std::log(2.0) - std::log(lo)));
    if (j < Sections(s)) {
      t(SectionIndex(s, j)) = std::log(n);
      t(SectionIndex(s, j) + 1) = std::log(0.7);
    } else {
      t(PoleIndex(s)) = std::log(n);
    }
  }
  if (s.delay) t(DelayIndex(s)) = std::log(delay_scaled);
  return t;
}

void Describe(const FitBand& band, StructureFit& f) {
  const ModelStructure& s = f.structure;
  const int p = s.ParameterCount();
  const double edge = band.max_hz, low = band.min_hz;
  f.parameters.clear();
  auto sd = [&](int i) { return f.covariance.size() ? std::sqrt(std::max(0.0, f.covariance(i, i))) : std::nan(""); };
  auto log_param = [&](const std::string& name, int i, double unit) {
    StructureParameter q;
    q.name = name;
    q.value = std::exp(f.theta(i)) * unit;
    const double st = sd(i);
    q.std = q.value * st;
    q.lower_95 = std::exp(f.theta(i) - kZ95 * st) * unit;
    q.upper_95 = std::exp(f.theta(i) + kZ95 * st) * unit;
    if (!std::isfinite(q.upper_95)) q.upper_95 = std::numeric_limits<double>::infinity();
    return q;
  };
  auto pole = [&](StructureParameter q) {
    if (q.value > kPoleEdgeFactor * edge || !(q.upper_95 <= kPoleEdgeFactor * edge) || q.value < low ||
        !(q.lower_95 >= 0.5 * low)) {
      q.identified = false;
      q.note = "not identified: " + Num(q.value) + " Hz with the 95 % interval [" + Num(q.lower_95) + ", " +
               Num(q.upper_95) + "] Hz reaches beyond the identified band [" + Num(low) + ", " + Num(edge) + "] Hz";
    }
    return q;
  };
  if (!s.four_pole) f.parameters.push_back(log_param("gain", GainIndex(s), 1.0));
  const double hz = f.omega_scale / (2.0 * kPi);
  for (int j = 0; j < Sections(s); ++j) {
    const std::string k = std::to_string(j + 1);
    StructureParameter w = pole(log_param("freq" + k + "_hz", SectionIndex(s, j), hz));
    StructureParameter z = log_param("damping" + k, SectionIndex(s, j) + 1, 1.0);
    if (!w.identified) {
      z.identified = false;
      z.note = "not identified: the section's frequency is not";
    }
    f.parameters.push_back(w);
    f.parameters.push_back(z);
  }
  if (OddPole(s)) f.parameters.push_back(pole(log_param("pole_hz", PoleIndex(s), hz)));
  for (int k = 1; k <= s.zeros; ++k) {
    StructureParameter q;
    q.name = "zero_c" + std::to_string(k);
    const double unit = std::pow(f.omega_scale, -k);
    q.value = f.theta(ZeroIndex(s, k)) * unit;
    q.std = sd(ZeroIndex(s, k)) * unit;
    q.lower_95 = q.value - kZ95 * q.std;
    q.upper_95 = q.value + kZ95 * q.std;
    f.parameters.push_back(q);
  }
  if (s.delay) f.parameters.push_back(log_param("delay_s", DelayIndex(s), 1.0 / f.omega_scale));
  (void)p;
}

StructureFit FitFrom(const FitBand& band, const ModelStructure& s, const std::vector<Eigen::VectorXd>& starts,
                     const FrequencyFitOptions& options) {
  StructureFit out;
  out.structure = s;
  out.omega_scale = 2.0 * kPi * band.max_hz;
  out.residual_count = static_cast<int>(2 * band.size());
  const int p = s.ParameterCount();
  if (out.residual_count <= p) {
    out.message = "the band holds " + std::to_string(band.size()) + " bins: too few for " + std::to_string(p) +
                  " parameters";
    return out;
  }
  const BandTable table(band, out.omega_scale);
  const auto f = [&](const Eigen::VectorXd& t) { return Residuals(band, table, s, t); };
  std::vector<Eigen::VectorXd> usable;
  for (const auto& start : starts)
    if (start.size() == p && start.allFinite()) usable.push_back(start);
  const detail::LmResult best = detail::BestOfStarts(f, usable, options.max_iterations, options.relative_tolerance);
  if (!std::isfinite(best.chi2)) {
    out.message = "no start reached a finite optimum";
    return out;
  }
  out.fitted = true;
  out.theta = best.theta;
  out.chi_square = best.chi2;
  out.scale = best.chi2 / (out.residual_count - p);
  const Eigen::MatrixXd jtj = best.jtj;
  out.covariance = jtj.completeOrthogonalDecomposition().pseudoInverse() * (band.bin_correlation_factor * out.scale);
  out.stable = MarginallyStable(s, out.theta) == false;
  out.aic = out.residual_count * std::log(std::max(out.chi_square, 1e-300) / out.residual_count) + 2.0 * p;
  StructureErrors(band, out, out.fit_rms_db, out.fit_rms_deg);
  Describe(band, out);
  out.message = "fitted to " + std::to_string(band.size()) + " bins in " + std::to_string(best.iterations) +
                " iterations, chi^2/dof " + Num(out.scale);
  return out;
}

std::vector<Eigen::VectorXd> Starts(const FitBand& band, const ModelStructure& s, double omega) {
  std::vector<double> delays = {0.0};
  if (s.delay) delays = {0.03, 0.1, 0.2, 0.4, 0.8, 1.5};
  std::vector<Eigen::VectorXd> starts;
  for (double d : delays) {
    Eigen::VectorXd t = Eigen::VectorXd::Zero(s.ParameterCount());
    if (LinearStart(band, s, omega, d, t)) starts.push_back(t);
  }
  for (double d : {delays.front(), delays.back()})
    for (double spread : {0.5, 2.0}) starts.push_back(DefaultStart(band, s, omega, d > 0.0 ? d : 0.1, spread));
  return starts;
}

std::vector<double> Concatenate(const std::vector<double>& x, std::size_t block, int first, int blocks) {
  std::vector<double> out;
  for (int b = first; b < blocks; b += 2)
    out.insert(out.end(), x.begin() + b * block, x.begin() + (b + 1) * block);
  return out;
}

}  // namespace

std::string ModelStructure::Name() const {
  if (four_pole) return "four-pole";
  if (poles == 1 && zeros == 0 && delay) return "lag-delay";
  return "tf:" + std::to_string(poles) + "," + std::to_string(zeros) + (delay ? "+delay" : "");
}

int ModelStructure::ParameterCount() const { return (four_pole ? 0 : 1) + poles + zeros + (delay ? 1 : 0); }

ModelStructure ParseModelStructure(const std::string& text) {
  const std::string accepted = "accepted: auto, four-pole, lag-delay, tf:NP,NZ or tf:NP,NZ+delay (1 <= NP <= 8, 0 <= NZ <= NP)";
  ModelStructure s;
  if (text == "four-pole") {
    s.four_pole = true;
    return s;
  }
  if (text == "lag-delay") return ModelStructure{1, 0, true, false};
  std::string body = text;
  if (body.rfind("tf:", 0) != 0) throw std::invalid_argument("--model '" + text + "': " + accepted);
  body = body.substr(3);
  const std::string suffix = "+delay";
  if (body.size() > suffix.size() && body.compare(body.size() - suffix.size(), suffix.size(), suffix) == 0) {
    s.delay = true;
    body.resize(body.size() - suffix.size());
  }
  const auto comma = body.find(',');
  if (comma == std::string::npos) throw std::invalid_argument("--model '" + text + "': " + accepted);
  try {
    std::size_t used = 0;
    s.poles = std::stoi(body.substr(0, comma), &used);
    if (used != comma) throw std::invalid_argument("");
    const std::string z = body.substr(comma + 1);
    s.zeros = std::stoi(z, &used);
    if (used != z.size()) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--model '" + text + "': " + accepted);
  }
  if (s.poles < 1 || s.poles > 8 || s.zeros < 0 || s.zeros > s.poles)
    throw std::invalid_argument("--model '" + text + "': " + accepted);
  return s;
}

std::vector<ModelStructure> AutoLadder() {
  ModelStructure four;
  four.four_pole = true;
  return {ModelStructure{1, 0, true, false}, ModelStructure{2, 0, false, false}, ModelStructure{2, 0, true, false},
          ModelStructure{3, 1, false, false}, ModelStructure{3, 1, true, false},  four,
          ModelStructure{4, 0, true, false},  ModelStructure{4, 2, true, false}};
}

std::complex<double> StructureFit::Response(double omega) const {
  return ScaledResponse(structure, theta, omega / omega_scale);
}

std::complex<double> StructureFit::SampledResponse(const FitBand& band, double omega) const {
  if (band.intersample == InterSample::kZeroOrderHold && band.sample_time_s > 0.0)
    if (const auto e = ExactZohOf(CoefficientsOf(structure, theta), omega_scale, band.sample_time_s))
      return e->At(omega, band.sample_time_s);
  return SampledOnBand(band, [&](double om) { return Response(om); }, omega);
}

double StructureFit::Gain() const { return structure.four_pole ? 1.0 : std::exp(theta(GainIndex(structure))); }

double StructureFit::DelaySeconds() const {
  return structure.delay ? std::exp(theta(DelayIndex(structure))) / omega_scale : 0.0;
}

lti::TransferFunction StructureFit::Rational() const {
  const ModelStructure& s = structure;
  const double o = omega_scale;
  lti::Polynomial den{1.0};
  for (int j = 0; j < Sections(s); ++j) {
    const double w = std::exp(theta(SectionIndex(s, j))) * o, z = std::exp(theta(SectionIndex(s, j) + 1));
    den = den * lti::Polynomial{1.0, 2.0 * z / w, 1.0 / (w * w)};
  }
  if (OddPole(s)) den = den * lti::Polynomial{1.0, 1.0 / (std::exp(theta(PoleIndex(s))) * o)};
  Eigen::VectorXd num = Eigen::VectorXd::Zero(s.zeros + 1);
  num(0) = 1.0;
  for (int k = 1; k <= s.zeros; ++k) num(k) = theta(ZeroIndex(s, k)) * std::pow(o, -k);
  return lti::TransferFunction(lti::Polynomial(Eigen::VectorXd(num * Gain())), den);
}

std::vector<std::complex<double>> StructureFit::Poles() const {
  const ModelStructure& s = structure;
  std::vector<std::complex<double>> out;
  for (int j = 0; j < Sections(s); ++j) {
    const double w = std::exp(theta(SectionIndex(s, j))) * omega_scale, z = std::exp(theta(SectionIndex(s, j) + 1));
    const std::complex<double> root = std::sqrt(std::complex<double>(z * z - 1.0));
    out.push_back(w * (-z + root));
    out.push_back(w * (-z - root));
  }
  if (OddPole(s)) out.push_back(-std::exp(theta(PoleIndex(s))) * omega_scale);
  return out;
}

const StructureParameter& StructureFit::Parameter(const std::string& name) const {
  for (const auto& p : parameters)
    if (p.name == name) return p;
  throw std::out_of_range("structure " + structure.Name() + " has no parameter '" + name + "'");
}

void StructureErrors(const FitBand& band, const StructureFit& fit, double& rms_db, double& rms_deg) {
  std::vector<std::complex<double>> model;
  for (double w : band.omega_rad_s) model.push_back(fit.SampledResponse(band, w));
  const FrfResiduals r = ComputeFrfResiduals(band, model);
  rms_db = r.rms_db;
  rms_deg = r.rms_deg;
}

double StructureChiSquarePerResidual(const FitBand& band, const StructureFit& fit) {
  if (!fit.fitted || band.size() == 0) return std::numeric_limits<double>::infinity();
  double chi2 = 0.0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const double w = band.omega_rad_s[i];
    chi2 += std::norm((band.response[i] - fit.SampledResponse(band, w)) /
                      (band.relative_std_error[i] * std::abs(band.response[i])));
  }
  return chi2 / (2.0 * band.size());
}

StructureFit FitStructure(const FitBand& band, const ModelStructure& structure, const FrequencyFitOptions& options) {
  const double omega = 2.0 * kPi * band.max_hz;
  return FitFrom(band, structure, Starts(band, structure, omega), options);
}

StructureFit RefitStructure(const FitBand& band, const StructureFit& start, const FrequencyFitOptions& options) {
  const double omega = 2.0 * kPi * band.max_hz;
  std::vector<Eigen::VectorXd> starts = Starts(band, start.structure, omega);
  if (start.fitted) {
    // The raw parameters are relative to the start's scale: rescale the frequencies to this band's.
    Eigen::VectorXd t = start.theta;
    const double shift = std::log(start.omega_scale / omega);
    const ModelStructure& s = start.structure;
    for (int j = 0; j < Sections(s); ++j) t(SectionIndex(s, j)) += shift;
    if (OddPole(s)) t(PoleIndex(s)) += shift;
    for (int k = 1; k <= s.zeros; ++k) t(ZeroIndex(s, k)) *= std::pow(omega / start.omega_scale, k);
    if (s.delay) t(DelayIndex(s)) -= shift;
    starts.insert(starts.begin(), t);
  }
  return FitFrom(band, start.structure, starts, options);
}

namespace {

// The choice among trials with finite validation errors (see the file comment): `residuals` the
// number of independent validation residuals (the tie threshold's scale).
void Choose(StructureSelection& out, double residuals, double kappa, double tie_false_alarm) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : out.trials)
    if (t.fit.fitted && t.fit.stable && std::isfinite(t.validation_chi2)) best = std::min(best, t.validation_chi2);
  if (!std::isfinite(best)) {
    out.message = "no structure gave a stable fit with a finite validation error";
    return;
  }
  const double threshold = ChiSquareQuantile(1, tie_false_alarm);
  for (auto& t : out.trials) {
    if (!t.fit.fitted || !t.fit.stable || !std::isfinite(t.validation_chi2)) continue;
    const double gap = best > 0.0 ? (t.validation_chi2 - best) * residuals / (kappa * best) : 0.0;
    t.equally_good = gap < threshold;
    t.note = "validation error " + Num(gap) + " above the best on its variance scale (tie below " + Num(threshold) + ")";
    if (!t.equally_good) continue;
    const int index = static_cast<int>(&t - out.trials.data());
    if (out.chosen < 0) {
      out.chosen = index;
      continue;
    }
    const auto& c = out.trials[out.chosen];
    const int pc = c.fit.structure.ParameterCount(), pt = t.fit.structure.ParameterCount();
    if (pt < pc || (pt == pc && t.fit.aic < c.fit.aic)) out.chosen = index;
  }
  StructureTrial& chosen = out.trials[out.chosen];
  chosen.chosen = true;
  out.message = chosen.fit.structure.Name() + ": the fewest parameters (" +
                std::to_string(chosen.fit.structure.ParameterCount()) +
                ") among the structures that validate as well as the best (validation error " +
                Num(chosen.validation_chi2) + ", best " + Num(best) + ")";
}

}  // namespace

StructureSelection SelectStructure(const MeasuredData& data, const FitBand& band, const StructureSelectionOptions& options) {
  StructureSelection out;
  if (options.ladder.empty()) throw std::invalid_argument("SelectStructure: the ladder is empty");
  const int k = data.size() >= static_cast<std::size_t>(16) * band.fft_length * 2 ? 4 : 1;
  const int blocks = 2 * k;
  const std::size_t block = data.size() / blocks;
  WelchOptions welch = options.welch;
  if (welch.fft_length > 0) welch.fft_length = std::min<int>(welch.fft_length, static_cast<int>(block * k / 2));
  FrequencyFitOptions fo = options.fit;
  fo.band_min_hz = band.min_hz;
  fo.band_max_hz = band.max_hz;
  FitBand estimation, validation;
  try {
    const auto e = EstimateFrequencyResponse(Concatenate(data.command, block, 0, blocks),
                                             Concatenate(data.measured, block, 0, blocks), data.sample_rate_hz, welch);
    estimation = SelectFitBand(e, fo);
    const auto v = EstimateFrequencyResponse(Concatenate(data.command, block, 1, blocks),
                                             Concatenate(data.measured, block, 1, blocks), data.sample_rate_hz, welch);
    validation = SelectFitBand(v, fo);
  } catch (const std::invalid_argument& e) {
    // No held-out record: every structure fitted to the whole band, chosen by BIC.
    out.validation = std::string("no held-out validation (") + std::to_string(blocks) + " interleaved blocks of " +
                     std::to_string(block) + " samples: " + e.what() + "): chosen by BIC on the whole band";
    for (const auto& s : options.ladder) {
      StructureTrial t;
      t.fit = FitStructure(band, s, options.fit);
      if (t.fit.fitted)
        t.validation_chi2 = t.fit.chi_square / t.fit.residual_count *
                            std::exp(s.ParameterCount() * std::log(static_cast<double>(t.fit.residual_count)) / t.fit.residual_count);
      out.trials.push_back(t);
    }
    Choose(out, 2.0 * band.size(), band.bin_correlation_factor, options.tie_false_alarm);
    if (out.chosen >= 0) out.model = out.trials[out.chosen].fit;
    return out;
  }
  out.validation = std::to_string(blocks) + " interleaved blocks of " + Num(block / data.sample_rate_hz) +
                   " s: estimation on the even blocks (" + std::to_string(estimation.size()) +
                   " bins), validation on the odd ones (" + std::to_string(validation.size()) + " bins)";
  for (const auto& s : options.ladder) {
    StructureTrial t;
    t.fit = FitStructure(estimation, s, options.fit);
    if (t.fit.fitted) {
      t.validation_chi2 = StructureChiSquarePerResidual(validation, t.fit);
      StructureErrors(validation, t.fit, t.validation_rms_db, t.validation_rms_deg);
    } else {
      t.note = t.fit.message;
    }
    out.trials.push_back(t);
  }
  Choose(out, 2.0 * validation.size(), validation.bin_correlation_factor, options.tie_false_alarm);
  if (out.chosen < 0) return out;
  const StructureTrial& chosen = out.trials[out.chosen];
  out.model = RefitStructure(band, chosen.fit, options.fit);
  return out;
}

namespace {

// The sampled response of a structure's coefficients at every bin of a command's transform (see
// Sampled), with the hold's values and the aliases' frequencies tabulated once and the delay's
// phasor advanced bin by bin: the time-domain fit's simulation, y = the command filtered by it.
class StructureSimulator {
 public:
  StructureSimulator(const detail::CommandTransform& command, const FitBand& hold, double omega_scale)
      : omega_scale_(omega_scale), sample_time_s_(hold.sample_time_s) {
    exact_zoh_ = hold.intersample == InterSample::kZeroOrderHold && hold.sample_time_s > 0.0;
    aliases_ = hold.intersample != InterSample::kBandLimited && hold.sample_time_s > 0.0;
    const int kmax = aliases_ ? kAliases : 0;
    per_ = 2 * kmax + 1;
    const double ws = aliases_ ? 2.0 * kPi / hold.sample_time_s : 0.0;
    ws_scaled_ = ws / omega_scale;
    d_om_ = 2.0 * kPi * command.SampleRate() / static_cast<double>(command.Length()) / omega_scale;
    nu_.resize(command.Bins() * per_);
    hold_.resize(command.Bins() * per_);
    for (std::size_t b = 0; b < command.Bins(); ++b) {
      const double om = command.BinOmega(b);
      for (int k = -kmax; k <= kmax; ++k) {
        const double a = om + k * ws;
        nu_[b * per_ + (k + kmax)] = a / omega_scale;
        hold_[b * per_ + (k + kmax)] = hold.Hold(a);
      }
    }
  }
  /// y = `command` (the transform this simulator was built on) filtered by the structure; with
  /// `derivative`, the output's time derivative at the samples (each alias times j w).
  void Simulate(detail::CommandTransform& command, const Coefficients& c, std::vector<double>& y,
                bool derivative = false) const {
    // The displacement under a zero-order hold: exactly (every alias), when the partial fractions exist.
    if (exact_zoh_ && !derivative) {
      if (const std::optional<detail::StepInvariant> e = ExactZohOf(c, omega_scale_, sample_time_s_)) {
        const double wt = d_om_ * omega_scale_ * sample_time_s_;  // omega T per bin
        const std::complex<double> step = std::polar(1.0, -wt), step_m = std::polar(1.0, -wt * static_cast<double>(e->m));
        std::complex<double> zi = 1.0, zm = 1.0;  // z^-1 and z^-m at the bin
        command.Filter(
            [&](std::size_t b) {
              if (b % 1024 == 0) {  // no drift
                zi = std::polar(1.0, -static_cast<double>(b) * wt);
                zm = std::polar(1.0, -static_cast<double>(b) * wt * static_cast<double>(e->m));
              }
              const std::complex<double> h = (*e)(zi, zm);
              zi *= step;
              zm *= step_m;
              return h;
            },
            y);
        return;
      }
    }
    const int kmax = (per_ - 1) / 2;
    // Products in real arithmetic (std::complex's carry a NaN check that costs a third of this loop).
    const auto mul = [](std::complex<double> a, std::complex<double> b) {
      return std::complex<double>(a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real());
    };
    const std::complex<double> step = std::polar(1.0, -d_om_ * c.delay);
    std::complex<double> rotation = 1.0;
    std::vector<std::complex<double>> alias_rotation(per_);
    for (int k = -kmax; k <= kmax; ++k)
      alias_rotation[k + kmax] = c.has_delay && aliases_ ? std::polar(1.0, -k * ws_scaled_ * c.delay) : 1.0;
    Coefficients rational = c;
    rational.has_delay = false;
    command.Filter(
        [&](std::size_t b) {
          if (b % 1024 == 0) rotation = std::polar(1.0, -static_cast<double>(b) * d_om_ * c.delay);  // no drift
          std::complex<double> h = 0.0;
          for (int k = 0; k < per_; ++k) {
            std::complex<double> g = mul(ScaledResponse(rational, nu_[b * per_ + k]), hold_[b * per_ + k]);
            if (derivative) g = mul(g, {0.0, nu_[b * per_ + k] * omega_scale_});
            h += c.has_delay ? mul(g, alias_rotation[k]) : g;
          }
          if (c.has_delay) h = mul(h, rotation);
          rotation = mul(rotation, step);
          return h;
        },
        y);
  }

 private:
  double omega_scale_ = 1.0, sample_time_s_ = 0.0;
  bool exact_zoh_ = false, aliases_ = false;
  int per_ = 1;
  double ws_scaled_ = 0.0, d_om_ = 0.0;
  std::vector<double> nu_;
  std::vector<std::complex<double>> hold_;
};

}  // namespace

StructureFit FitStructureTime(const MeasuredData& data, const ModelStructure& s, const TimeStructureOptions& options,
                              double& band_min_hz, double& band_max_hz) {
  StructureFit out;
  out.structure = s;
  out.domain = "time";
  const std::size_t n = data.size();
  const std::size_t from = std::min<std::size_t>(static_cast<std::size_t>(std::max(0, options.transient_samples)), n / 4);
  const int p = s.ParameterCount();
  FitBand band;  // the hold and the identified band (no bins)
  band.sample_time_s = 1.0 / data.sample_rate_hz;
  band.intersample = options.intersample;
  detail::CommandTransform command(data.command, data.sample_rate_hz);
  detail::CommandBand(command, options.band_fraction, band_min_hz, band_max_hz);
  band.min_hz = band_min_hz;
  band.max_hz = band_max_hz;
  if (!(band_max_hz > 0.0) || n < from + 4 * static_cast<std::size_t>(p) + 16) {
    out.message = !(band_max_hz > 0.0) ? "the command has no energy" : "the record is too short for a time-domain fit";
    return out;
  }
  out.omega_scale = 2.0 * kPi * band_max_hz;
  // The model on a command transform: the structure's simulator for that transform.
  const detail::OutputErrorModelFactory model = [&](detail::CommandTransform& transform) -> detail::OutputErrorModel {
    const auto simulator = std::make_shared<StructureSimulator>(transform, band, out.omega_scale);
    return [simulator, &transform, &s](const Eigen::VectorXd& t, std::vector<double>& y) {
      if (t.cwiseAbs().maxCoeff() > kThetaLimit) return false;
      simulator->Simulate(transform, CoefficientsOf(s, t), y);
      return true;
    };
  };
  std::vector<Eigen::VectorXd> starts;
  const std::vector<double> delays = s.delay ? std::vector<double>{0.001, 0.004} : std::vector<double>{0.0};
  double g = 0.0, u2 = 0.0;  // least-squares static gain of measured on command, both about their means
  {
    double mu = 0.0, my = 0.0;
    for (std::size_t k = from; k < n; ++k) mu += data.command[k], my += data.measured[k];
    mu /= static_cast<double>(n - from);
    my /= static_cast<double>(n - from);
    for (std::size_t k = from; k < n; ++k)
      g += (data.measured[k] - my) * (data.command[k] - mu), u2 += (data.command[k] - mu) * (data.command[k] - mu);
  }
  for (double hz : {1.0, 3.0, 10.0, 30.0, 100.0}) {
    if (hz > 0.45 * data.sample_rate_hz) continue;
    for (double delay : delays) {
      Eigen::VectorXd t = Eigen::VectorXd::Zero(p);
      if (!s.four_pole) t(GainIndex(s)) = std::log(std::max(u2 > 0.0 ? std::abs(g / u2) : 1.0, 1e-9));
      const double nu = std::log(2.0 * kPi * hz / out.omega_scale);
      for (int j = 0; j < Sections(s); ++j) {
        t(SectionIndex(s, j)) = nu;
        t(SectionIndex(s, j) + 1) = std::log(0.7);
      }
      if (OddPole(s)) t(PoleIndex(s)) = nu;
      if (s.delay) t(DelayIndex(s)) = std::log(delay * out.omega_scale);
      starts.push_back(t);
    }
  }
  // Ten starts (five poles by two delays): screened on the first max(4096, 8 transient) samples
  // (a shorter FFT each), the best refined on all.
  const detail::OutputErrorFit fit = detail::FitOutputError(data.command, data.measured, command, from,
                                                            std::max<std::size_t>(4096, 8 * from), model, starts,
                                                            options.max_iterations, options.correlation_lags);
  if (!fit.fitted) {
    out.message = fit.failure;
    return out;
  }
  const detail::LmResult& best = fit.best;
  const double inflation = fit.inflation;
  out.fitted = true;
  out.theta = best.theta;
  out.chi_square = best.chi2;
  out.residual_count = static_cast<int>(n - from);
  out.scale = best.chi2 / (out.residual_count - p - 2);  // two more: the offset and the drift
  out.covariance = best.jtj.completeOrthogonalDecomposition().pseudoInverse() * (out.scale * inflation);
  out.stable = MarginallyStable(s, out.theta) == false;
  out.aic = out.residual_count * std::log(std::max(out.chi_square, 1e-300) / out.residual_count) + 2.0 * p;
  Describe(band, out);
  out.message = "time-domain output-error fit of " + std::to_string(n - from) + " samples, NRMSE " +
                Num(std::sqrt(best.chi2 / (n - from))) + " (correlation inflation " + Num(inflation) + ")";
  return out;
}

std::vector<double> SimulateStructureTime(const StructureFit& fit, const FitBand& hold, const std::vector<double>& command,
                                          double sample_rate_hz) {
  detail::CommandTransform transform(command, sample_rate_hz);
  FitBand h = hold;
  h.sample_time_s = 1.0 / sample_rate_hz;
  const StructureSimulator simulator(transform, h, fit.omega_scale);
  std::vector<double> y;
  simulator.Simulate(transform, CoefficientsOf(fit.structure, fit.theta), y);
  return y;
}

StructureSelection SelectStructureTime(const MeasuredData& data, const std::vector<ModelStructure>& ladder,
                                       const TimeStructureOptions& options, double& band_min_hz, double& band_max_hz) {
  StructureSelection out;
  if (ladder.empty()) throw std::invalid_argument("SelectStructureTime: the ladder is empty");
  const std::size_t n = data.size(), cut = 2 * n / 3;
  {
    double lo_u = data.command.front(), hi_u = lo_u;
    for (double v : data.command) lo_u = std::min(lo_u, v), hi_u = std::max(hi_u, v);
    if (!(hi_u > lo_u)) throw std::invalid_argument("the command has no energy: it is constant over the record");
  }
  if (n < 3 * static_cast<std::size_t>(options.transient_samples) + 64)
    throw std::invalid_argument("the record holds " + std::to_string(n) + " samples: the time-domain fit needs at least " +
                                std::to_string(3 * options.transient_samples + 64) +
                                " (a third of it for validation, after " + std::to_string(options.transient_samples) +
                                " transient samples)");
  // The candidates are compared on at most the first kTimeEstimationSamples of the estimation part
  // (the chosen one is refitted to the whole record below).
  const std::size_t used = std::min(cut, std::max<std::size_t>(kTimeEstimationSamples, 16 * static_cast<std::size_t>(options.transient_samples)));
  std::vector<double> t0(data.time_s.begin(), data.time_s.begin() + used), u0(data.command.begin(), data.command.begin() + used),
      y0(data.measured.begin(), data.measured.begin() + used);
  const MeasuredData estimation = MakeMeasuredData(t0, u0, y0, data.source + " (estimation part)");
  out.validation = "time domain: estimation on the first " + std::to_string(used) + " samples (of the first two thirds, " +
                   std::to_string(cut) + "), validation on the last third (" + std::to_string(n - cut) + " samples)";
  double lo = 0.0, hi = 0.0;
  double inflation = 1.0;
  detail::CommandTransform command(data.command, data.sample_rate_hz);  // the whole record, for the validation
  FitBand hold;
  hold.sample_time_s = 1.0 / data.sample_rate_hz;
  hold.intersample = options.intersample;
  for (const auto& s : ladder) {
    StructureTrial t;
    t.fit = FitStructureTime(estimation, s, options, lo, hi);
    if (t.fit.fitted) {
      std::vector<double> y;
      const StructureSimulator simulator(command, hold, t.fit.omega_scale);  // as the fit simulated it
      simulator.Simulate(command, CoefficientsOf(s, t.fit.theta), y);
      // The validation error and the measurement, each about its own line (the offset and drift).
      std::vector<double> e, m(data.measured.begin() + static_cast<std::ptrdiff_t>(cut), data.measured.end());
      for (std::size_t k = cut; k < n; ++k) e.push_back(data.measured[k] - y[k]);
      detail::RemoveLine(e.data(), e.size());
      detail::RemoveLine(m.data(), m.size());
      double e2 = 0.0, y2 = 0.0;
      for (std::size_t k = 0; k < e.size(); ++k) e2 += e[k] * e[k], y2 += m[k] * m[k];
      t.validation_chi2 = y2 > 0.0 ? e2 / y2 : e2;
      inflation = std::max(inflation, detail::CorrelationInflation(e.data(), e.size(), options.correlation_lags));
    } else {
      t.note = t.fit.message;
    }
    out.trials.push_back(t);
  }
  Choose(out, static_cast<double>(n - cut) / inflation, 1.0, 0.01);
  if (out.chosen < 0) return out;
  out.model = FitStructureTime(data, out.trials[out.chosen].fit.structure, options, band_min_hz, band_max_hz);
  return out;
}

namespace {

// The time-domain stretch of the structure diagnosis: the first n samples, the cost from `from`.
struct StructureStretch {
  const MeasuredData* data = nullptr;
  std::size_t from = 0, n = 0;
  double u_rms = 1.0;
  ModelStructure structure;
  std::unique_ptr<detail::CommandTransform> command;
  std::unique_ptr<StructureSimulator> sim;
};

// The model's output on the stretch: the structure's theta (its first p entries), then the
// effect's parameters (backlash: the width over u_rms; friction: the Coulomb amplitude over u_rms
// and the viscous time times Omega); x and v receive the linear part's motion.
void NonlinearModel(StructureStretch& s, Candidate kind, bool nonlinear, const Eigen::VectorXd& t, double omega_scale,
                    std::vector<double>& y, std::vector<double>* x_out = nullptr, std::vector<double>* v_out = nullptr) {
  const int p = s.structure.ParameterCount();
  const Coefficients c = CoefficientsOf(s.structure, t.head(p));
  s.sim->Simulate(*s.command, c, y);
  std::vector<double> v;
  if ((nonlinear && kind == Candidate::kFriction) || v_out) s.sim->Simulate(*s.command, c, v, true);
  if (x_out) *x_out = y;
  if (nonlinear && kind == Candidate::kBacklash) detail::ApplyBacklash(y, std::abs(t(p)) * s.u_rms);
  if (nonlinear && kind == Candidate::kFriction) {
    const double coulomb = t(p) * s.u_rms, viscous = t(p + 1) / omega_scale, eps = detail::SignWidth(v);
    for (std::size_t k = 0; k < y.size(); ++k) y[k] -= coulomb * std::tanh(v[k] / eps) + viscous * v[k];
  }
  if (v_out) *v_out = std::move(v);
}

struct TimeCandidateFit {
  bool usable = false;
  Eigen::VectorXd theta;
  double sse = std::numeric_limits<double>::infinity();
  double inflation = 1.0;
  Eigen::MatrixXd covariance;
  std::string note;
};

TimeCandidateFit FitNonlinear(StructureStretch& s, Candidate kind, bool nonlinear, const Eigen::VectorXd& start,
                              double omega_scale, int max_iterations, int lags) {
  TimeCandidateFit out;
  std::vector<double> y;
  const auto residual = [&](const Eigen::VectorXd& t) {
    Eigen::VectorXd r(static_cast<int>(s.n - s.from));
    if (!t.allFinite() || t.head(s.structure.ParameterCount()).cwiseAbs().maxCoeff() > kThetaLimit) {
      r.setConstant(std::numeric_limits<double>::infinity());
      return r;
    }
    NonlinearModel(s, kind, nonlinear, t, omega_scale, y);
    for (std::size_t k = s.from; k < s.n; ++k) r(static_cast<int>(k - s.from)) = s.data->measured[k] - y[k];
    if (!r.allFinite()) {
      r.setConstant(std::numeric_limits<double>::infinity());
      return r;
    }
    detail::RemoveLine(r.data(), static_cast<std::size_t>(r.size()));  // the measurement's offset and drift
    return r;
  };
  const detail::LmResult best = detail::LevenbergMarquardt(residual, start, max_iterations, 1e-9, true);
  if (!std::isfinite(best.chi2)) {
    out.note = "the time-domain fit reached no finite optimum";
    return out;
  }
  const Eigen::VectorXd r = residual(best.theta);
  out.inflation = detail::CorrelationInflation(r.data(), static_cast<std::size_t>(r.size()), lags);
  if (!std::isfinite(out.inflation)) {
    out.note = "the residual's correlation inflation is not finite";
    return out;
  }
  const double dof = std::max(1.0, static_cast<double>(r.size() - best.theta.size()));
  out.covariance = best.jtj.completeOrthogonalDecomposition().pseudoInverse() * (best.chi2 / dof * out.inflation);
  if (!out.covariance.allFinite()) {
    out.note = "the fit's J^T J does not determine its parameters";
    return out;
  }
  out.usable = true;
  out.theta = best.theta;
  out.sse = best.chi2;
  return out;
}

}  // namespace

Diagnosis DiagnoseStructure(const MeasuredData& data, const FitBand& band, const StructureFit& chosen,
                            const DiagnosisOptions& options, StructureFit* refitted, std::vector<double>* simulated) {
  const auto start_time = std::chrono::steady_clock::now();
  options.Validate();
  Diagnosis out;
  if (refitted) *refitted = chosen;
  const double alpha = options.false_alarm;
  const ModelStructure& st = chosen.structure;
  const int p = st.ParameterCount();
  std::string reasoning = "diagnosis on the chosen structure " + st.Name() +
                          ": its linear effects (a delay, a lag, a resonance, a gain) are the ladder's structures, "
                          "compared by validation; the nonlinear candidates are fitted in the time domain";
  // The stretch and its simulator.
  StructureStretch s;
  s.data = &data;
  s.structure = st;
  s.n = std::min<std::size_t>(data.size(), static_cast<std::size_t>(options.time_samples));
  s.from = std::min<std::size_t>(static_cast<std::size_t>(options.transient_samples), s.n / 2);
  {
    double u2 = 0.0;
    for (std::size_t k = 0; k < s.n; ++k) u2 += data.command[k] * data.command[k];
    s.u_rms = u2 > 0.0 ? std::sqrt(u2 / static_cast<double>(s.n)) : 1.0;
  }
  FitBand hold = band;  // the hold and the identified band (the bins are not used)
  hold.sample_time_s = 1.0 / data.sample_rate_hz;
  s.command = std::make_unique<detail::CommandTransform>(
      std::vector<double>(data.command.begin(), data.command.begin() + static_cast<std::ptrdiff_t>(s.n)), data.sample_rate_hz);
  s.sim = std::make_unique<StructureSimulator>(*s.command, hold, chosen.omega_scale);
  const std::size_t need = std::max<std::size_t>(128, 4 * static_cast<std::size_t>(options.correlation_lags));
  const bool stretch_ok = s.n - s.from >= need;
  const double energy = [&] {
    double e = 0.0;
    for (std::size_t k = s.from; k < s.n; ++k) e += data.measured[k] * data.measured[k];
    return e;
  }();
  const double floor = 1e-30 * energy + std::numeric_limits<double>::min();
  // The reference: the structure alone refitted on the stretch.
  TimeCandidateFit reference;
  if (stretch_ok)
    reference = FitNonlinear(s, Candidate::kBacklash, false, chosen.theta, chosen.omega_scale, options.time_max_iterations,
                             options.correlation_lags);
  std::optional<TimeCandidateFit> best_fit;
  Candidate best_kind = Candidate::kBacklash;
  if (!stretch_ok) {
    reasoning += "; nonlinear candidates not tested: the record leaves " + std::to_string(s.n - s.from) +
                 " samples after the transient, fewer than " + std::to_string(need);
  } else if (!reference.usable) {
    reasoning += "; nonlinear candidates not tested: the structure's own time-domain refit failed (" + reference.note + ")";
  } else {
    const double sse0 = std::max(reference.sse, floor);
    std::vector<std::pair<CandidateResult, TimeCandidateFit>> tried;
    for (Candidate kind : {Candidate::kBacklash, Candidate::kFriction}) {
      if (kind == Candidate::kBacklash && !options.include_backlash) continue;
      if (kind == Candidate::kFriction && !options.include_friction) continue;
      CandidateResult c;
      c.kind = kind;
      c.domain = "time";
      c.effect.kind = kind;
      // The start: the reference structure, the effect's parameters profiled (backlash: the width
      // on a grid) or solved linearly (friction) with it held.
      std::vector<double> x, v;
      NonlinearModel(s, kind, false, reference.theta, chosen.omega_scale, x, nullptr, &v);
      Eigen::VectorXd t0(p + (kind == Candidate::kBacklash ? 1 : 2));
      t0.head(p) = reference.theta;
      if (kind == Candidate::kBacklash) {
        double best_sse = std::numeric_limits<double>::infinity(), best_w = 1e-3;
        std::vector<double> d(s.n - s.from);
        for (double e10 = -3.0; e10 <= -0.25; e10 += 0.25) {
          std::vector<double> y = x;
          detail::ApplyBacklash(y, std::pow(10.0, e10) * s.u_rms);
          for (std::size_t k = s.from; k < s.n; ++k) d[k - s.from] = data.measured[k] - y[k];
          detail::RemoveLine(d.data(), d.size());
          double sse = 0.0;
          for (double v : d) sse += v * v;
          if (sse < best_sse) best_sse = sse, best_w = std::pow(10.0, e10);
        }
        t0(p) = best_w;
      } else {
        // The two amplitudes by least squares, the regressors and the target each about their
        // own line (the offset and drift fitted with them).
        const double eps = detail::SignWidth(v);
        const std::size_t m = s.n - s.from;
        std::vector<double> g1(m), g2(m), target(m);
        for (std::size_t k = s.from; k < s.n; ++k) {
          g1[k - s.from] = -std::tanh(v[k] / eps) * s.u_rms;
          g2[k - s.from] = -v[k] / chosen.omega_scale;
          target[k - s.from] = data.measured[k] - x[k];
        }
        for (auto* w : {&g1, &g2, &target}) detail::RemoveLine(w->data(), w->size());
        Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
        Eigen::Vector2d b = Eigen::Vector2d::Zero();
        for (std::size_t k = 0; k < m; ++k) {
          const Eigen::Vector2d g(g1[k], g2[k]);
          a += g * g.transpose();
          b += g * target[k];
        }
        const Eigen::Vector2d cd = a.completeOrthogonalDecomposition().solve(b);
        t0(p) = cd(0);
        t0(p + 1) = cd(1);
      }
      TimeCandidateFit f = FitNonlinear(s, kind, true, t0, chosen.omega_scale, options.time_max_iterations,
                                        options.correlation_lags);
      c.threshold = ChiSquareQuantile(kind == Candidate::kBacklash ? 1 : 2, alpha);
      if (!f.usable) {
        c.note = f.note;
      } else {
        const double sse1 = std::max(f.sse, floor);
        c.time_sse = sse1;
        const double n_eff = static_cast<double>(s.n - s.from) / f.inflation;
        double sse_ref = sse0;
        c.statistic = sse_ref > sse1 ? n_eff * std::log(sse_ref / sse1) : 0.0;
        if (c.statistic > c.threshold) {
          // Two optima compared: the structure alone refitted once more from the candidate's
          // structure parameters (the reference's LM may have stopped short of them).
          const TimeCandidateFit again = FitNonlinear(s, kind, false, f.theta.head(p), chosen.omega_scale,
                                                      options.time_max_iterations, options.correlation_lags);
          if (again.usable && again.sse < sse_ref) sse_ref = std::max(again.sse, floor);
          c.statistic = sse_ref > sse1 ? n_eff * std::log(sse_ref / sse1) : 0.0;
        }
        const auto sd = [&](int i) { return std::sqrt(std::max(0.0, f.covariance(i, i))); };
        if (kind == Candidate::kBacklash) {
          c.effect.params["width"] = std::abs(f.theta(p)) * s.u_rms;
          c.effect.std["width"] = sd(p) * s.u_rms;
          c.physical = c.effect.params["width"] > 0.0;
          if (!c.physical) c.note = "width 0";
        } else {
          c.effect.params["coulomb"] = f.theta(p) * s.u_rms;
          c.effect.std["coulomb"] = sd(p) * s.u_rms;
          c.effect.params["viscous_s"] = f.theta(p + 1) / chosen.omega_scale;
          c.effect.std["viscous_s"] = sd(p + 1) / chosen.omega_scale;
          c.physical = c.effect.params["coulomb"] > 0.0 && c.effect.params["viscous_s"] > -3.0 * c.effect.std["viscous_s"];
          if (!c.physical) c.note = "Coulomb amplitude not > 0 or a significantly negative viscous term";
        }
        const bool coulomb_ok = kind != Candidate::kFriction || CoulombSignificant(c.effect, alpha);
        c.significant = c.physical && c.statistic > c.threshold && coulomb_ok;
        if (!coulomb_ok && c.physical && c.statistic > c.threshold)
          c.note = "not significant: the Coulomb amplitude is within its test of zero, and the viscous term alone is linear";
        c.cost = -(c.statistic - c.threshold);
        c.note = (c.note.empty() ? "" : c.note + "; ") + "time-domain fit with " + st.Name() + " refitted, SSE " + Num(sse1) +
                 " against " + Num(sse_ref) + ", N_eff " + Num(n_eff);
      }
      out.candidates.push_back(c);
      tried.emplace_back(c, f);
    }
    // The significant candidate that gains the most over its threshold; another significant one
    // within the chi^2_1 threshold of it explains the data as well.
    const CandidateResult* chosen_candidate = nullptr;
    for (const auto& [c, f] : tried)
      if (c.significant && (!chosen_candidate || c.cost < chosen_candidate->cost)) chosen_candidate = &c, best_fit = f, best_kind = c.kind;
    if (chosen_candidate) {
      DiagnosedEffect e;
      e.effect = chosen_candidate->effect;
      e.statistic = chosen_candidate->statistic;
      e.threshold = chosen_candidate->threshold;
      e.evidence = to_string(chosen_candidate->kind) + " significant in the time domain: likelihood ratio " +
                   Num(e.statistic) + " > " + Num(e.threshold);
      for (const auto& [c, f] : tried)
        if (&c != chosen_candidate && c.significant &&
            std::abs(c.statistic - chosen_candidate->statistic) < ChiSquareQuantile(1, alpha))
          e.ambiguous_with.push_back(to_string(c.kind));
      out.effects.push_back(e);
    }
    reasoning += "; " + std::to_string(tried.size()) + " nonlinear candidates tried, " +
                 (chosen_candidate ? to_string(chosen_candidate->kind) + " significant" : std::string("none significant"));
  }
  // The final model: the structure (refitted jointly with the effect when one was found).
  StructureFit final_fit = chosen;
  if (best_fit) {
    final_fit.theta = best_fit->theta.head(p);
    final_fit.covariance = best_fit->covariance.topLeftCorner(p, p);
    final_fit.stable = !MarginallyStable(st, final_fit.theta);
    Describe(hold, final_fit);
    final_fit.message = chosen.message + "; refitted in the time domain with the " + to_string(best_kind);
    if (refitted) *refitted = final_fit;
  }
  std::vector<double> model_output, x, v;
  if (stretch_ok) {
    const Eigen::VectorXd t = best_fit ? best_fit->theta : chosen.theta;
    NonlinearModel(s, best_kind, best_fit.has_value(), t, chosen.omega_scale, model_output, &x, &v);
  }
  // The whole record's prediction (the stretch may be shorter): asked for, or needed by test (a)
  // of a nonlinear model.
  std::vector<double> whole;
  if (simulated || (band.size() > 0 && best_fit)) {
    StructureStretch w;
    w.data = &data;
    w.structure = st;
    w.n = data.size();
    w.u_rms = s.u_rms;
    w.command = std::make_unique<detail::CommandTransform>(data.command, data.sample_rate_hz);
    w.sim = std::make_unique<StructureSimulator>(*w.command, hold, chosen.omega_scale);
    NonlinearModel(w, best_kind, best_fit.has_value(), best_fit ? best_fit->theta : chosen.theta, chosen.omega_scale,
                   whole);
  }
  if (simulated) *simulated = whole;
  // (a) chi^2 of the final model against the estimate's own variance (frequency domain only).
  const double z_limit = NormalUpperQuantile(alpha);
  bool chi2_ok = true;
  std::string chi2_text = "chi^2 test not made (no frequency-domain estimate)";
  if (band.size() > 0) {
    double chi2 = chosen.chi_square;
    double nu = std::max(1, chosen.residual_count - p);
    if (best_fit) {
      chi2 = detail::PredictionChiSquare(band, data.command, whole, data.sample_rate_hz);
      nu = std::max(1.0, 2.0 * static_cast<double>(band.size()) - static_cast<double>(best_fit->theta.size()));
    }
    out.chi_square_z = detail::ChiSquareZ(band, chi2, nu);
    chi2_ok = out.chi_square_z < z_limit;
    chi2_text = detail::ChiSquareText(out.chi_square_z, z_limit);
  }
  // (b) no motion-dependence left in the time residual.
  out.nonlinearity_threshold = ChiSquareQuantile(3, alpha);
  std::string not_tested;
  if (!stretch_ok) {
    not_tested = "the record is too short for the time-domain test";
  } else {
    std::vector<double> e(s.n);
    for (std::size_t k = 0; k < s.n; ++k) e[k] = data.measured[k] - model_output[k];
    detail::RemoveLine(e.data() + s.from, s.n - s.from);  // the offset and drift, fitted with the model
    const std::optional<double> statistic = detail::NonlinearityStatistic(e, x, v, s.from, options.correlation_lags);
    if (statistic) out.nonlinearity_statistic = *statistic;
    else not_tested = "the model's time-domain simulation is not finite";
  }
  std::string effects;
  for (const auto& e : out.effects) effects += " + " + e.effect.ToString();
  detail::ConcludeExplained(out, chi2_ok, z_limit, chi2_text, not_tested, st.Name() + effects, reasoning, "");
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return out;
}

}  // namespace rths::identification
