#include "stability/margins.hpp"
#include "stability/robust_margin_detail.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kTwoPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A and B in the scaled variable sigma = s / k, both divided by the largest coefficient of A,
// which leaves the crossing ratio p = -A/B unchanged.
struct ScaledAffine {
  lti::Polynomial a, b;
  double k = 1.0;
};

ScaledAffine Scale(const lti::Polynomial& a, const lti::Polynomial& b, double k) {
  ScaledAffine s{a.ScaledVariable(k), b.ScaledVariable(k), k};
  const double norm = s.a.ascending().cwiseAbs().maxCoeff();
  s.a = s.a * (1.0 / norm);
  s.b = s.b * (1.0 / norm);
  return s;
}

// Frequencies (in the scaled variable) where P(jw) and Q(jw) are parallel: the positive roots of
// the odd polynomial Im(P conj Q), taken as a polynomial in u = w^2.
std::vector<double> ParallelFrequencies(const lti::Polynomial& p, const lti::Polynomial& q) {
  const lti::Polynomial h = p.ImagPartOnImaginaryAxis() * q.RealPartOnImaginaryAxis() -
                            p.RealPartOnImaginaryAxis() * q.ImagPartOnImaginaryAxis();
  std::vector<double> g;
  for (int k = 1; k <= h.degree(); k += 2) g.push_back(h[k]);
  std::vector<double> w;
  for (double u : lti::PositiveRealRoots(lti::Polynomial::FromAscending(g))) w.push_back(std::sqrt(u));
  return w;
}

bool StableAt(const ScaledAffine& s, double p) { return lti::IsHurwitz(s.a + s.b * p); }

NominalMargin Bisection(const ScaledAffine& s) {
  NominalMargin m;
  m.status = MarginStatus::kFallbackBisection;
  const int n = 4000;
  double lo = 0.0, hi = -1.0;
  for (int i = 1; i <= n; ++i) {
    const double p = static_cast<double>(i) / n;
    if (!StableAt(s, p)) {
      hi = p;
      break;
    }
    lo = p;
  }
  if (hi < 0.0) {
    m.ratio = 1.0;
    m.crossing_frequency_hz = kNaN;
    return m;
  }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (StableAt(s, mid) ? lo : hi) = mid;
  }
  m.ratio = lo;
  m.limited = true;
  // Crossing frequency: the root of chi(hi) closest to the imaginary axis.
  double best = std::numeric_limits<double>::infinity();
  for (const auto& r : (s.a + s.b * hi).Roots())
    if (std::abs(r.real()) < best) {
      best = std::abs(r.real());
      m.crossing_frequency_hz = std::abs(r.imag()) * s.k / kTwoPi;
    }
  return m;
}

}  // namespace

std::string to_string(MarginStatus status) {
  switch (status) {
    case MarginStatus::kOk: return "ok";
    case MarginStatus::kUnstableAtZero: return "unstable_at_zero_ratio";
    case MarginStatus::kFallbackBisection: return "fallback_bisection";
    case MarginStatus::kNonFinite: return "non_finite";
  }
  return "?";
}

NominalMargin ComputeNominalMargin(const model::AffineLoop& loop) {
  const ScaledAffine s = Scale(loop.a, loop.b, loop.frequency_scale);
  NominalMargin m;
  if (!StableAt(s, 0.0)) {
    m.status = MarginStatus::kUnstableAtZero;
    m.crossing_frequency_hz = kNaN;
    return m;
  }
  struct Candidate {
    double p, w;
  };
  std::vector<Candidate> candidates;
  for (double w : ParallelFrequencies(s.a, s.b)) {
    const std::complex<double> jw(0.0, w);
    const std::complex<double> a = s.a(jw), b = s.b(jw);
    const double bb = std::norm(b);
    if (bb == 0.0) continue;
    candidates.push_back({-std::real(a * std::conj(b)) / bb, w});
  }
  if (std::abs(s.b[0]) > 1e-12 * std::abs(s.a[0])) candidates.push_back({-s.a[0] / s.b[0], 0.0});
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) { return x.p < y.p; });
  for (const auto& c : candidates) {
    if (!(c.p > 0.0) || c.p > 1.0) continue;
    const double after = c.p + std::max(1e-9, 1e-6 * c.p);
    if (StableAt(s, after)) continue;  // the roots touch the axis and return
    m.ratio = c.p;
    m.limited = true;
    m.crossing_frequency_hz = c.w * s.k / kTwoPi;
    // The closed loop must be stable just below the crossing; otherwise a crossing was missed.
    if (!StableAt(s, c.p * (1.0 - 1e-6))) return Bisection(s);
    return m;
  }
  if (!StableAt(s, 1.0)) return Bisection(s);
  m.ratio = 1.0;
  m.crossing_frequency_hz = kNaN;
  return m;
}

void RobustMarginOptions::Validate() const {
  grid.Validate();
  if (!(mode_band_low_factor > 0.0 && mode_band_low_factor < 1.0))
    throw std::invalid_argument(fmt::format("RobustMarginOptions::mode_band_low_factor = {:g} must be in (0, 1)", mode_band_low_factor));
  if (!(mode_band_high_factor > 1.0))
    throw std::invalid_argument(fmt::format("RobustMarginOptions::mode_band_high_factor = {:g} must be > 1", mode_band_high_factor));
  if (refine_candidates < 0)
    throw std::invalid_argument(fmt::format("RobustMarginOptions::refine_candidates = {} must be >= 0", refine_candidates));
}

double RobustRatioAtFrequency(const model::AffineLoop& loop, double weight_magnitude, double omega) {
  const std::complex<double> s(0.0, omega);
  return detail::RobustRatioAt({loop.a(s), loop.b(s), loop.loop_num(s)}, weight_magnitude);
}

namespace detail {

double RobustRatioAt(const LoopAtFrequency& v, double weight_magnitude) {
  const std::complex<double> a = v.a, b = v.b, nl = v.loop_num;
  // f(p) = qa p^2 + qb p + qc, qc = |A|^2 > 0.
  const double qc = std::norm(a);
  const double qb = 2.0 * std::real(a * std::conj(b));
  const double qa = std::norm(b) - weight_magnitude * weight_magnitude * std::norm(nl);
  const double inf = std::numeric_limits<double>::infinity();
  // Fail closed: "never fails" (infinity) must be proven. An infinite weight makes |W L| infinite
  // for every p > 0, and a NaN or an overflow in the loop's values proves nothing: the robust
  // test fails at p = 0.
  if (!(std::isfinite(weight_magnitude) && std::isfinite(qa) && std::isfinite(qb) && std::isfinite(qc))) return 0.0;
  if (qa == 0.0) return qb < 0.0 ? -qc / qb : inf;
  const double disc = qb * qb - 4.0 * qa * qc;
  if (!std::isfinite(disc)) return 0.0;
  if (disc < 0.0) return inf;
  const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
  double best = inf;
  for (double r : {q / qa, q != 0.0 ? qc / q : inf})
    if (r > 0.0 && r < best) best = r;
  return best;
}

}  // namespace detail

namespace {

// Where the parabola f(p) of RobustRatioAtFrequency has real roots: disc/(4|A|^2|B|^2) =
// w^2 |N_L|^2/|B|^2 - sin^2(angle between A and B). Smooth in w, unlike the ratio itself,
// which is infinite outside these windows; a window narrower than the grid spacing shows
// as a local maximum of this function.
double WindowIndicator(const detail::LoopAtFrequency& v, double weight_magnitude) {
  const std::complex<double> a = v.a, b = v.b, nl = v.loop_num;
  const double bb = std::norm(b);
  if (bb == 0.0) return weight_magnitude > 0.0 ? INFINITY : 0.0;
  const double cross = std::imag(a * std::conj(b));
  return weight_magnitude * weight_magnitude * std::norm(nl) / bb - cross * cross / (std::norm(a) * bb);
}

template <class F>
double GoldenMinimize(F&& f, double lo, double hi, double* argmin, int iterations = 80) {
  const double g = 0.3819660112501051;
  double a = lo, b = hi;
  double x1 = a + g * (b - a), x2 = b - g * (b - a);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < iterations && (b - a) > 1e-14 * std::abs(b); ++it) {
    if (f1 <= f2) {
      b = x2; x2 = x1; f2 = f1; x1 = a + g * (b - a); f1 = f(x1);
    } else {
      a = x1; x1 = x2; f1 = f2; x2 = b - g * (b - a); f2 = f(x2);
    }
  }
  *argmin = f1 <= f2 ? x1 : x2;
  return std::min(f1, f2);
}

}  // namespace

namespace detail {

RobustSearch MinimizeRobustRatio(const LoopEvaluator& loop_at, const uncertainty::Weight& weight, const std::vector<double>& grid,
                                 int refine_candidates) {
  auto ratio_at = [&](double w) { return RobustRatioAt(loop_at(w), weight.Magnitude(w)); };
  auto window_at = [&](double w) { return WindowIndicator(loop_at(w), weight.Magnitude(w)); };
  // Work in log frequency.
  auto ratio_log = [&](double x) { return ratio_at(std::exp(x)); };
  const std::size_t n = grid.size();
  std::vector<double> ratio(n), window(n);
  for (std::size_t i = 0; i < n; ++i) {
    ratio[i] = ratio_at(grid[i]);
    window[i] = window_at(grid[i]);
  }
  double best = std::numeric_limits<double>::infinity(), best_w = grid[0];
  auto consider = [&](double value, double w) {
    if (value < best) {
      best = value;
      best_w = w;
    }
  };
  for (std::size_t i = 0; i < n; ++i) consider(ratio[i], grid[i]);
  // 1. Local minima of the sampled ratio, refined between their neighbours.
  std::vector<std::size_t> minima;
  for (std::size_t i = 1; i + 1 < n; ++i)
    if (std::isfinite(ratio[i]) && ratio[i] <= ratio[i - 1] && ratio[i] <= ratio[i + 1]) minima.push_back(i);
  std::sort(minima.begin(), minima.end(), [&](std::size_t a, std::size_t b) { return ratio[a] < ratio[b]; });
  if (minima.size() > static_cast<std::size_t>(refine_candidates)) minima.resize(static_cast<std::size_t>(refine_candidates));
  // The ratio is finite only inside windows of frequency (WindowIndicator >= 0); where a
  // neighbour lies outside, the bracket is cut at the window's edge, found by bisection, so the
  // golden-section search sees a finite function.
  auto window_edge = [&](double inside, double outside) {
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (inside + outside);
      (std::isfinite(ratio_log(mid)) ? inside : outside) = mid;
    }
    return inside;
  };
  for (std::size_t i : minima) {
    const double xi = std::log(grid[i]);
    const double lo = std::isfinite(ratio[i - 1]) ? std::log(grid[i - 1]) : window_edge(xi, std::log(grid[i - 1]));
    const double hi = std::isfinite(ratio[i + 1]) ? std::log(grid[i + 1]) : window_edge(xi, std::log(grid[i + 1]));
    double x = 0.0;
    const double v = GoldenMinimize(ratio_log, lo, hi, &x);
    consider(v, std::exp(x));
  }
  // 2. Windows hidden between grid points: local maxima of the (smooth) window indicator with
  //    negative samples. Refine the maximum; if a window opens there, minimise the ratio in it.
  for (std::size_t i = 1; i + 1 < n && refine_candidates > 0; ++i) {
    if (!(window[i] < 0.0 && window[i] >= window[i - 1] && window[i] >= window[i + 1])) continue;
    if (std::isfinite(ratio[i - 1]) || std::isfinite(ratio[i + 1])) continue;  // handled above
    double x = 0.0;
    const double lo = std::log(grid[i - 1]), hi = std::log(grid[i + 1]);
    const double peak = -GoldenMinimize([&](double y) { return -window_at(std::exp(y)); }, lo, hi, &x);
    if (peak < 0.0) continue;
    // The window is [xa, xb] around x: bisection on the indicator's sign.
    double a_out = lo, a_in = x, b_in = x, b_out = hi;
    for (int it = 0; it < 60; ++it) {
      const double ma = 0.5 * (a_out + a_in), mb = 0.5 * (b_in + b_out);
      (window_at(std::exp(ma)) >= 0.0 ? a_in : a_out) = ma;
      (window_at(std::exp(mb)) >= 0.0 ? b_in : b_out) = mb;
    }
    consider(ratio_log(x), std::exp(x));
    if (b_in > a_in) {
      double y = 0.0;
      const double v = GoldenMinimize(ratio_log, a_in, b_in, &y);
      consider(v, std::exp(y));
    }
  }
  return {best, best_w};
}

}  // namespace detail

RobustMargin ComputeRobustMargin(const model::RthsLoop& loop, const uncertainty::Weight& weight, const RobustMarginOptions& options) {
  options.Validate();
  RobustMargin m;
  m.weight = weight.name();
  const model::AffineLoop& affine = loop.Affine();
  if (!lti::IsHurwitz(affine.a)) {
    m.status = MarginStatus::kUnstableAtZero;
    m.critical_frequency_hz = kNaN;
    return m;
  }
  std::vector<lti::Resonance> resonances{{loop.structure().omega_n(), loop.structure().damping_ratio,
                                          options.mode_band_low_factor, options.mode_band_high_factor}};
  for (const auto& pole : loop.servo().Poles()) {
    const double w = std::abs(pole);
    if (w > 0.0 && pole.imag() > 0.0) resonances.push_back({w, -pole.real() / w, 0.5, 2.0});
  }
  const std::vector<double> grid = lti::MakeFrequencyGrid(resonances, options.grid);
  m.grid_points = static_cast<int>(grid.size());
  const detail::RobustSearch found = detail::MinimizeRobustRatio(
      [&](double w) {
        const std::complex<double> s(0.0, w);
        return detail::LoopAtFrequency{affine.a(s), affine.b(s), affine.loop_num(s)};
      },
      weight, grid, options.refine_candidates);
  double best = found.ratio, best_w = found.omega_rad_s;
  // Eq. (8) presupposes nominal stability: the robust margin never exceeds the nominal one.
  const NominalMargin nominal = ComputeNominalMargin(affine);
  if (nominal.ratio < best) {
    best = nominal.ratio;
    if (nominal.limited) best_w = nominal.crossing_frequency_hz * kTwoPi;
  }
  m.ratio = std::min(1.0, best);
  m.critical_frequency_hz = best_w / kTwoPi;
  return m;
}

void ParametricMarginOptions::Validate() const {
  if (edge_samples < 1)
    throw std::invalid_argument(fmt::format("ParametricMarginOptions::edge_samples = {} must be >= 1", edge_samples));
}

namespace {

struct EdgePoint {
  double ratio;
  double crossing_hz;
  model::ServoModel servo;
};

}  // namespace

ParametricMargin ComputeParametricMargin(const model::RthsLoop& loop, const model::ParameterBox& box, const ParametricMarginOptions& options) {
  options.Validate();
  ParametricMargin out;
  const auto vertices = box.Vertices();
  auto evaluate = [&](const model::ServoModel& servo) {
    ++out.margins_evaluated;
    const NominalMargin m = ComputeNominalMargin(loop.WithServo(servo).Affine());
    if (m.status == MarginStatus::kUnstableAtZero) out.status = m.status;
    return EdgePoint{m.ratio, m.crossing_frequency_hz, servo};
  };
  std::vector<EdgePoint> at_vertex;
  for (const auto& v : vertices) at_vertex.push_back(evaluate(v));
  int best_vertex = 0;
  for (int i = 1; i < 16; ++i)
    if (at_vertex[i].ratio < at_vertex[best_vertex].ratio) best_vertex = i;
  EdgePoint best = at_vertex[best_vertex];
  out.vertex = best_vertex;
  auto lerp = [&](int i, int j, double t) {
    std::array<double, 4> a{};
    for (int k = 0; k < 4; ++k) a[k] = (1.0 - t) * vertices[i].coefficients()[k] + t * vertices[j].coefficients()[k];
    return model::ServoModel::FromArray(a, "parameter box edge");
  };
  for (const auto& [i, j] : box.Edges()) {
    ++out.edges_checked;
    const int n = options.edge_samples;
    std::vector<double> t{0.0};
    std::vector<double> r{at_vertex[i].ratio};
    for (int k = 1; k <= n; ++k) {
      t.push_back(static_cast<double>(k) / (n + 1));
      const EdgePoint e = evaluate(lerp(i, j, t.back()));
      r.push_back(e.ratio);
      if (e.ratio < best.ratio) {
        best = e;
        out.vertex = -1;
      }
    }
    t.push_back(1.0);
    r.push_back(at_vertex[j].ratio);
    const auto k_min = static_cast<std::size_t>(std::min_element(r.begin(), r.end()) - r.begin());
    if (k_min == 0 || k_min + 1 == r.size()) continue;  // the edge's minimum is at a vertex sample
    double a = t[k_min - 1], b = t[k_min + 1];
    const double g = 0.3819660112501051;
    double x1 = a + g * (b - a), x2 = b - g * (b - a);
    EdgePoint e1 = evaluate(lerp(i, j, x1)), e2 = evaluate(lerp(i, j, x2));
    for (int it = 0; it < 40 && b - a > 1e-10; ++it) {
      if (e1.ratio <= e2.ratio) {
        b = x2; x2 = x1; e2 = e1; x1 = a + g * (b - a); e1 = evaluate(lerp(i, j, x1));
      } else {
        a = x1; x1 = x2; e1 = e2; x2 = b - g * (b - a); e2 = evaluate(lerp(i, j, x2));
      }
    }
    for (const EdgePoint* e : {&e1, &e2})
      if (e->ratio < best.ratio) {
        best = *e;
        out.vertex = -1;
      }
  }
  out.ratio = best.ratio;
  out.crossing_frequency_hz = best.crossing_hz;
  out.destabilising = best.servo.coefficients();
  // The certificate's step either side of the margin: the crossing is exact to ~1e-10, so a
  // relative 1e-6 separates the two sides without touching a neighbouring crossing.
  constexpr double kCertificateStep = 1e-6;
  const bool limited = out.ratio < 1.0;
  const double below = limited ? out.ratio * (1.0 - kCertificateStep) : 1.0;
  const bool family_below = out.status != MarginStatus::kUnstableAtZero && (below <= 0.0 || IsFamilyStable(loop, box, below));
  const bool plant_above =
      !limited || !lti::IsHurwitz(loop.WithServo(best.servo).Affine().Characteristic(out.ratio * (1.0 + kCertificateStep)));
  out.certified = family_below && plant_above;
  if (out.status == MarginStatus::kUnstableAtZero)
    out.certificate = "a plant of the box is unstable without the specimen";
  else if (out.certified)
    out.certificate = limited ? fmt::format("certified: the family test (Edge Theorem) passes at {:.8g} and the destabilising plant is unstable at {:.8g}",
                                            below, out.ratio * (1.0 + kCertificateStep))
                              : "certified: the family test (Edge Theorem) passes at ratio 1";
  else if (!family_below)
    out.certificate = fmt::format("NOT certified: the family test fails at {:.8g}, below the sampled edge minimum (an edge minimum lies "
                                  "between the samples)",
                                  below);
  else
    out.certificate = fmt::format("NOT certified: the destabilising plant is still stable at {:.8g}", out.ratio * (1.0 + kCertificateStep));
  return out;
}

bool IsFamilyStable(const model::RthsLoop& loop, const model::ParameterBox& box, double ratio) {
  const auto vertices = box.Vertices();
  std::vector<lti::Polynomial> chi;
  for (const auto& v : vertices) {
    chi.push_back(loop.WithServo(v).Affine().Characteristic(ratio));
    if (!lti::IsHurwitz(chi.back())) return false;
  }
  const double k = loop.Affine().frequency_scale;
  for (const auto& [i, j] : box.Edges()) {
    const ScaledAffine seg = Scale(chi[i], chi[j] - chi[i], k);  // P + lambda Q
    if (seg.b[0] != 0.0) {
      const double lambda = -seg.a[0] / seg.b[0];
      if (lambda >= 0.0 && lambda <= 1.0) return false;
    }
    for (double w : ParallelFrequencies(seg.a, seg.b)) {
      const std::complex<double> jw(0.0, w);
      const std::complex<double> p = seg.a(jw), q = seg.b(jw);
      const double qq = std::norm(q);
      if (qq == 0.0) continue;
      const double lambda = -std::real(p * std::conj(q)) / qq;
      if (lambda >= 0.0 && lambda <= 1.0) return false;
    }
  }
  return true;
}

}  // namespace rths::stability
