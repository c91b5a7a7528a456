#include "stability/scale_margins.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "lti/frequency_grid.hpp"
#include "lti/stability_tests.hpp"
#include "stability/robust_margin_detail.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kPi;
using lti::kTwoPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// |p(jw)|^2 as a polynomial in w.
lti::Polynomial MagnitudeSquaredOnAxis(const lti::Polynomial& p) {
  const lti::Polynomial re = p.RealPartOnImaginaryAxis(), im = p.ImagPartOnImaginaryAxis();
  return re * re + im * im;
}

// Frequencies [rad/s] where the loop's polynomials have features: |r| and |Im r| of each root.
std::vector<std::complex<double>> FeatureRoots(const DelayedAffineLoop& loop) {
  std::vector<std::complex<double>> roots;
  for (const lti::Polynomial* p : {&loop.a, &loop.b_free, &loop.b_delayed})
    if (p->degree() > 0)
      for (const auto& r : p->Roots()) roots.push_back(r);
  return roots;
}

// The first non-finite coefficient of the loop (or its delay), named, or empty when all are finite.
std::string NonFiniteCoefficient(const DelayedAffineLoop& loop) {
  const std::pair<const char*, const lti::Polynomial*> parts[] = {{"A", &loop.a}, {"B_f", &loop.b_free}, {"B_d", &loop.b_delayed}};
  for (const auto& [name, p] : parts)
    for (int j = 0; j <= p->degree(); ++j)
      if (!std::isfinite((*p)[j])) return fmt::format("coefficient {} of {} = {:g}", j, name, (*p)[j]);
  if (!std::isfinite(loop.delay_s)) return fmt::format("the delay = {:g} s", loop.delay_s);
  return {};
}

// A margin that is not proven: 0, counted as limited (every caller's stability test then fails).
ScaleMargin NotProven(ScaleMargin m, std::string message) {
  m.status = MarginStatus::kNonFinite;
  m.scale = 0.0;
  m.limited = true;
  m.crossing_frequency_hz = kNaN;
  m.message = std::move(message);
  return m;
}

double FrequencyScale(const lti::Polynomial& p) {
  const int n = p.degree();
  if (n <= 0 || p[0] == 0.0) return 1.0;
  return std::pow(std::abs(p[0] / p.leading()), 1.0 / n);
}

}  // namespace

std::complex<double> DelayedAffineLoop::A(double w) const { return a(std::complex<double>(0.0, w)); }

std::complex<double> DelayedAffineLoop::B(double w) const {
  const std::complex<double> s(0.0, w);
  return b_free(s) + b_delayed(s) * std::exp(std::complex<double>(0.0, -w * delay_s));
}

std::complex<double> DelayedAffineLoop::Loop(double w, double scale) const {
  const std::complex<double> s(0.0, w);
  return scale * b_delayed(s) * std::exp(std::complex<double>(0.0, -w * delay_s)) / (a(s) + scale * b_free(s));
}

model::AffineLoop DelayedAffineLoop::DelayFree() const {
  model::AffineLoop out;
  out.a = a;
  out.b = b_free + b_delayed;
  out.loop_num = b_delayed;
  out.frequency_scale = FrequencyScale(a);
  return out;
}

DelayedAffineLoop MakeSdofLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                               model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator) {
  structure.Validate();
  const lti::Polynomial d0 = model::StructureDenominator(structure);
  const lti::Polynomial n = model::SpecimenPolynomial(structure, term);
  const lti::Polynomial cn = compensator ? compensator->num() : lti::Polynomial{1.0};
  const lti::Polynomial cd = compensator ? compensator->den() : lti::Polynomial{1.0};
  DelayedAffineLoop loop;
  loop.a = d0 * actuator.den() * cd;
  loop.b_free = -(n * actuator.den() * cd);
  loop.b_delayed = n * actuator.num() * cn;
  loop.delay_s = delay_s;
  return loop;
}

DelayedAffineLoop MakeMdofLoop(const lti::TransferFunction& actuator, double delay_s, const lti::TransferFunction& receptance,
                               const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator) {
  const lti::Polynomial cn = compensator ? compensator->num() : lti::Polynomial{1.0};
  const lti::Polynomial cd = compensator ? compensator->den() : lti::Polynomial{1.0};
  DelayedAffineLoop loop;
  loop.a = actuator.den() * cd * receptance.den();
  loop.b_free = lti::Polynomial();
  loop.b_delayed = actuator.num() * cn * receptance.num() * impedance;
  loop.delay_s = delay_s;
  return loop;
}

void ScaleMarginOptions::Validate() const {
  if (!(std::isfinite(scale_max) && scale_max > 0.0))
    throw std::invalid_argument(fmt::format("ScaleMarginOptions::scale_max = {:g} must be finite and > 0", scale_max));
  if (points_per_decade < 10)
    throw std::invalid_argument(fmt::format("ScaleMarginOptions::points_per_decade = {} must be >= 10", points_per_decade));
  if (!(max_phase_step_rad > 0.0 && max_phase_step_rad <= 1.0))
    throw std::invalid_argument(fmt::format("ScaleMarginOptions::max_phase_step_rad = {:g} must be in (0, 1]", max_phase_step_rad));
}

ScaleMargin ComputeScaleMargin(const DelayedAffineLoop& loop, const ScaleMarginOptions& options) {
  options.Validate();
  ScaleMargin m;
  const double smax = options.scale_max;
  if (const std::string bad = NonFiniteCoefficient(loop); !bad.empty())
    return NotProven(m, "the loop has a non-finite value (" + bad + "): no margin is proven");
  if (!lti::IsHurwitz(loop.a)) {
    m.status = MarginStatus::kUnstableAtZero;
    m.method = "unstable without the specimen";
    return m;
  }
  if (loop.delay_s == 0.0) {
    // The exact crossing of the Eq. 1 engine on [0, 1] after scaling B by scale_max.
    model::AffineLoop affine = loop.DelayFree();
    affine.b = affine.b * smax;
    affine.loop_num = affine.loop_num * smax;
    const NominalMargin n = ComputeNominalMargin(affine);
    m.scale = n.ratio * smax;
    m.limited = n.limited;
    m.crossing_frequency_hz = n.limited ? n.crossing_frequency_hz : kNaN;
    m.status = n.status;
    m.method = "exact crossing (polynomial)";
    return m;
  }
  if (loop.b_delayed.degree() >= loop.a.degree())
    throw std::invalid_argument(fmt::format(
        "the loop with a transport delay is of neutral type (delayed term of degree {} >= characteristic degree {}): its "
        "stability does not survive arbitrarily small delays; use a strictly proper actuator model",
        loop.b_delayed.degree(), loop.a.degree()));
  m.method = "frequency sweep + root refinement (exact delay)";
  const auto roots = FeatureRoots(loop);
  double lo_feature = std::numeric_limits<double>::infinity(), hi_feature = 0.0;
  for (const auto& r : roots) {
    const double w = std::abs(r);
    if (w > 0.0) {
      lo_feature = std::min(lo_feature, w);
      hi_feature = std::max(hi_feature, w);
    }
  }
  if (!std::isfinite(lo_feature)) lo_feature = hi_feature = 1.0;
  // Beyond the largest positive root of |A|^2 - 2 smax^2 (|B_f|^2 + |B_d|^2) (positive leading
  // coefficient) no scale <= smax can make chi vanish: |A| > smax (|B_f| + |B_d|) there.
  double w_hi = 1e3 * hi_feature;
  const lti::Polynomial q = MagnitudeSquaredOnAxis(loop.a) - (MagnitudeSquaredOnAxis(loop.b_free) + MagnitudeSquaredOnAxis(loop.b_delayed)) * (2.0 * smax * smax);
  if (q.leading() > 0.0) {
    const auto w_roots = lti::PositiveRealRoots(q);
    w_hi = w_roots.empty() ? 10.0 * hi_feature : 1.05 * w_roots.back();
    w_hi = std::max(w_hi, 2.0 * lo_feature);
  } else {
    m.method += fmt::format(", swept to {:.3g} rad/s", w_hi);
  }
  if (!std::isfinite(w_hi) || !q.ascending().allFinite())
    throw std::invalid_argument("the loop's polynomials overflow double precision on the imaginary axis (|A(jw)|^2 - |B(jw)|^2): "
                                "check the actuator's coefficients");
  const double w_lo = 1e-4 * lo_feature;
  std::vector<double> grid;
  const int decades = static_cast<int>(std::ceil(std::log10(w_hi / w_lo)));
  const int n_log = std::max(2, decades * options.points_per_decade);
  for (int i = 0; i <= n_log; ++i) grid.push_back(w_lo * std::pow(w_hi / w_lo, static_cast<double>(i) / n_log));
  const double linear_step = options.max_phase_step_rad / loop.delay_s;
  // The delay turns the phase by w*delay: the sweep needs a point every linear_step up to w_hi.
  // Features at 1e100 rad/s (a coefficient typed wrong) would ask for more points than memory holds.
  constexpr double kMaxLinearPoints = 4e6;
  if (w_hi / linear_step > kMaxLinearPoints)
    throw std::invalid_argument(fmt::format(
        "the loop's features reach {:.3g} rad/s; with a transport delay of {:.3g} s the frequency sweep would need {:.3g} points "
        "(at most {:.0g}): check the actuator's coefficients and the delay",
        w_hi, loop.delay_s, w_hi / linear_step, kMaxLinearPoints));
  for (double w = linear_step; w < w_hi; w += linear_step) grid.push_back(w);
  lti::AppendAroundRoots(roots, w_lo, w_hi, &grid);
  std::sort(grid.begin(), grid.end());
  grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
  // A or B non-finite at a sweep point (overflow) leaves the sweep unable to see a crossing there:
  // the first such frequency is kept and the margin is withdrawn at the end, never skipped.
  double non_finite_w = kNaN;
  auto ratio = [&](double w) {
    const std::complex<double> a = loop.A(w), b = loop.B(w);
    const bool finite = std::isfinite(a.real()) && std::isfinite(a.imag()) && std::isfinite(b.real()) && std::isfinite(b.imag());
    if (!finite && std::isnan(non_finite_w)) non_finite_w = w;
    return -a / b;
  };
  // Refine the sweep where arg(-A/B) moves more than the step allows.
  std::vector<double> w_pts{grid.front()};
  std::vector<std::complex<double>> r_pts{ratio(grid.front())};
  for (std::size_t i = 1; i < grid.size(); ++i) {
    std::vector<std::pair<double, std::complex<double>>> stack{{grid[i], ratio(grid[i])}};
    while (!stack.empty()) {
      const auto [w1, r1] = stack.back();
      const double w0 = w_pts.back();
      const std::complex<double> r0 = r_pts.back();
      const double step = std::abs(std::arg(r1 / r0));
      if (step > options.max_phase_step_rad && (w1 - w0) > 1e-12 * w1 && stack.size() < 60) {
        const double mid = 0.5 * (w0 + w1);
        stack.emplace_back(mid, ratio(mid));
        continue;
      }
      w_pts.push_back(w1);
      r_pts.push_back(r1);
      stack.pop_back();
    }
  }
  m.frequencies_evaluated = static_cast<int>(w_pts.size());
  double best = std::numeric_limits<double>::infinity(), best_w = kNaN;
  auto consider = [&](double lambda, double w) {
    if (lambda > 0.0 && lambda <= smax && lambda < best) {
      best = lambda;
      best_w = w;
    }
  };
  auto bisect = [&](double lo, double hi, bool lo_negative) {
    for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
      const double mid = 0.5 * (lo + hi);
      ((ratio(mid).imag() < 0.0) == lo_negative ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  // s = 0: chi(0) = A(0) + lambda B(0).
  {
    const double b0 = loop.b_free[0] + loop.b_delayed[0];
    if (b0 != 0.0) consider(-loop.a[0] / b0, 0.0);
  }
  for (std::size_t i = 0; i + 1 < w_pts.size(); ++i) {
    const double i0 = r_pts[i].imag(), i1 = r_pts[i + 1].imag();
    if (i0 == 0.0) {
      consider(r_pts[i].real(), w_pts[i]);
      continue;
    }
    if ((i0 < 0.0) == (i1 < 0.0)) continue;
    if (r_pts[i].real() <= 0.0 && r_pts[i + 1].real() <= 0.0) continue;  // through the negative axis: lambda < 0
    const double w = bisect(w_pts[i], w_pts[i + 1], i0 < 0.0);
    consider(ratio(w).real(), w);
  }
  // Two crossings between neighbouring samples (arg(-A/B) dipping through 0 and back) leave no
  // sign change: where |Im(-A/B)| / |-A/B| has a small local minimum on the positive side, search
  // the minimum between the neighbours and, if the sign flips there, bisect both crossings.
  auto relative_imag = [&](double w) {
    const std::complex<double> r = ratio(w);
    return std::abs(r.imag()) / std::abs(r);
  };
  for (std::size_t i = 1; i + 1 < w_pts.size(); ++i) {
    const double v = std::abs(r_pts[i].imag()) / std::abs(r_pts[i]);
    if (!(r_pts[i].real() > 0.0 && v < 0.3)) continue;
    if (!(v <= std::abs(r_pts[i - 1].imag()) / std::abs(r_pts[i - 1]) && v <= std::abs(r_pts[i + 1].imag()) / std::abs(r_pts[i + 1]))) continue;
    if ((r_pts[i - 1].imag() < 0.0) != (r_pts[i].imag() < 0.0) || (r_pts[i].imag() < 0.0) != (r_pts[i + 1].imag() < 0.0)) continue;
    // Golden-section search of the minimum of |Im r| / |r| on [w_{i-1}, w_{i+1}].
    double a = w_pts[i - 1], b = w_pts[i + 1];
    const double g = 0.3819660112501051;
    double x1 = a + g * (b - a), x2 = b - g * (b - a), f1 = relative_imag(x1), f2 = relative_imag(x2);
    for (int it = 0; it < 100 && b - a > 1e-14 * b; ++it) {
      if (f1 <= f2) {
        b = x2; x2 = x1; f2 = f1; x1 = a + g * (b - a); f1 = relative_imag(x1);
      } else {
        a = x1; x1 = x2; f1 = f2; x2 = b - g * (b - a); f2 = relative_imag(x2);
      }
    }
    const double w_min = f1 <= f2 ? x1 : x2;
    const bool side_negative = r_pts[i].imag() < 0.0;
    if ((ratio(w_min).imag() < 0.0) == side_negative) continue;
    const double w1 = bisect(w_pts[i - 1], w_min, side_negative);
    const double w2 = bisect(w_min, w_pts[i + 1], !side_negative);
    consider(ratio(w1).real(), w1);
    consider(ratio(w2).real(), w2);
  }
  if (!std::isnan(non_finite_w))
    return NotProven(m, fmt::format("A or B is not finite at {:.6g} rad/s of the frequency sweep: no margin is proven", non_finite_w));
  if (std::isfinite(best)) {
    m.scale = best;
    m.limited = true;
    m.crossing_frequency_hz = best_w / kTwoPi;
  } else {
    m.scale = smax;
  }
  return m;
}

DelayMargin ComputeDelayMargin(const DelayedAffineLoop& loop, double scale, const ScaleMarginOptions& options) {
  DelayMargin d;
  ScaleMarginOptions o = options;
  o.scale_max = scale;
  const ScaleMargin sm = ComputeScaleMargin(loop, o);
  d.stable = sm.status != MarginStatus::kUnstableAtZero && !(sm.limited && sm.scale <= scale);
  if (!d.stable) return d;
  const lti::Polynomial open = loop.a + loop.b_free * scale;
  const lti::Polynomial crossover = MagnitudeSquaredOnAxis(loop.b_delayed * scale) - MagnitudeSquaredOnAxis(open);
  for (double w : lti::PositiveRealRoots(crossover)) {
    const double phase = std::arg(loop.Loop(w, scale));
    const double needed = std::fmod(std::fmod(phase + kPi, kTwoPi) + kTwoPi, kTwoPi);
    const double tau = needed / w;
    if (tau < d.delay_margin_s) {
      d.delay_margin_s = tau;
      d.frequency_hz = w / kTwoPi;
      d.phase_margin_deg = needed * 180.0 / kPi;
    }
  }
  return d;
}

RobustMargin ComputeRobustScaleMargin(const DelayedAffineLoop& loop, const uncertainty::Weight& weight,
                                      const std::vector<lti::Resonance>& resonances, const RobustMarginOptions& robust,
                                      const ScaleMarginOptions& options, const ScaleMargin* nominal_given) {
  robust.Validate();
  RobustMargin m;
  m.weight = weight.name();
  if (!NonFiniteCoefficient(loop).empty()) {
    m.status = MarginStatus::kNonFinite;
    m.critical_frequency_hz = kNaN;
    return m;
  }
  if (!lti::IsHurwitz(loop.a)) {
    m.status = MarginStatus::kUnstableAtZero;
    m.critical_frequency_hz = kNaN;
    return m;
  }
  std::vector<lti::Resonance> all = resonances;
  for (const auto& pole : loop.a.Roots()) {
    const double w = std::abs(pole);
    if (w > 0.0 && pole.imag() > 0.0) all.push_back({w, std::max(-pole.real() / w, 1e-4), 0.5, 2.0});
  }
  const std::vector<double> grid = lti::MakeFrequencyGrid(all, robust.grid);
  m.grid_points = static_cast<int>(grid.size());
  const detail::RobustSearch found = detail::MinimizeRobustRatio(
      [&](double w) {
        return detail::LoopAtFrequency{loop.A(w), loop.B(w),
                                       loop.b_delayed(std::complex<double>(0.0, w))};
      },
      weight, grid, robust.refine_candidates);
  double best = found.ratio, best_w = found.omega_rad_s;
  const ScaleMargin nominal = nominal_given ? *nominal_given : ComputeScaleMargin(loop, options);
  if (nominal.status == MarginStatus::kNonFinite) {
    m.status = MarginStatus::kNonFinite;
    m.ratio = 0.0;
    m.critical_frequency_hz = kNaN;
    return m;
  }
  if (nominal.scale < best) {
    best = nominal.scale;
    if (nominal.limited) best_w = nominal.crossing_frequency_hz * kTwoPi;
  }
  m.ratio = std::min(options.scale_max, best);
  // Nothing limits the margin below scale_max: no critical frequency to report.
  m.critical_frequency_hz = best < options.scale_max ? best_w / kTwoPi : kNaN;
  return m;
}

}  // namespace rths::stability
