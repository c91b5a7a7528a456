// Margins of any loop: an exact transport delay against Pade and time-domain references, the
// actuator forms against the Eq. 1 engine, MDOF loops against root bisection and Nyquist.

#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <deque>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"
#include "uncertainty/weight_spec.hpp"

using namespace rths;

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Diagonal Pade approximant of e^{-s tau} of order n: P(-s)/P(s), P(s) = sum c_k (s tau)^k with
// c_k = (2n - k)! n! / ((2n)! k! (n - k)!). Written here independently of the library.
std::pair<lti::Polynomial, lti::Polynomial> Pade(double tau, int n) {
  std::vector<double> num(n + 1), den(n + 1);
  double c = 1.0;
  for (int k = 0; k <= n; ++k) {
    if (k > 0) c *= static_cast<double>(n - k + 1) / (static_cast<double>(k) * (2 * n - k + 1));
    den[k] = c * std::pow(tau, k);
    num[k] = (k % 2 ? -1.0 : 1.0) * den[k];
  }
  return {lti::Polynomial::FromAscending(num), lti::Polynomial::FromAscending(den)};
}

// The largest scale with a Hurwitz characteristic polynomial (delay replaced by Pade), by
// bisection on Routh's test: an algorithm that shares nothing with the frequency sweep.
double PadeBisection(const stability::DelayedAffineLoop& l, int order, double scale_max) {
  const auto pade = Pade(l.delay_s, order);
  const lti::Polynomial& pn = pade.first;  // not a structured binding: a lambda cannot capture one in C++17
  const lti::Polynomial& pd = pade.second;
  auto stable = [&](double lambda) { return lti::IsHurwitz(l.a * pd + (l.b_free * pd + l.b_delayed * pn) * lambda); };
  if (stable(scale_max)) {
    // stable at the top: check that no window of instability hides below
    for (int i = 1; i < 400; ++i)
      if (!stable(scale_max * i / 400.0)) return scale_max * i / 400.0;
    return scale_max;
  }
  double lo = 0.0, hi = scale_max;
  for (int i = 1; i <= 400; ++i)
    if (!stable(scale_max * i / 400.0)) {
      hi = scale_max * i / 400.0;
      lo = scale_max * (i - 1) / 400.0;
      break;
    }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (stable(mid) ? lo : hi) = mid;
  }
  return lo;
}

// Simulates the scalar delay-differential equation chi(D; lambda) x = 0, i.e.
// (A + lambda B_f)(D) x(t) + lambda B_d(D) x(t - tau) = 0, by RK4 with tau an integer number of
// steps (delayed values at half steps by linear interpolation), and returns the growth rate
// [1/s] of the state norm over the second half of the run.
double SimulatedGrowthRate(const stability::DelayedAffineLoop& l, double lambda, double duration_s, double h) {
  const lti::Polynomial c = l.a + l.b_free * lambda;
  const lti::Polynomial d = l.b_delayed * lambda;
  const int n = c.degree();
  const int delay_steps = static_cast<int>(std::lround(l.delay_s / h));
  REQUIRE(std::abs(delay_steps * h - l.delay_s) < 1e-12);
  using State = std::vector<double>;
  std::deque<State> history(static_cast<std::size_t>(delay_steps + 1), State(static_cast<std::size_t>(n), 0.0));
  State x(static_cast<std::size_t>(n), 0.0);
  x[0] = 1e-6;
  history.back() = x;
  auto rhs = [&](const State& now, const State& past) {
    State dx(static_cast<std::size_t>(n));
    for (int k = 0; k + 1 < n; ++k) dx[k] = now[k + 1];
    double acc = 0.0;
    for (int k = 0; k < n; ++k) acc += c[k] * now[k];
    for (int k = 0; k <= d.degree(); ++k) acc += d[k] * past[k];
    dx[n - 1] = -acc / c.leading();
    return dx;
  };
  auto axpy = [](const State& a, double s, const State& b) {
    State o(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) o[i] = a[i] + s * b[i];
    return o;
  };
  auto norm = [](const State& a) {
    double s = 0.0;
    for (double v : a) s += v * v;
    return std::sqrt(s);
  };
  const int steps = static_cast<int>(duration_s / h);
  std::vector<double> log_norm;
  for (int i = 0; i < steps; ++i) {
    const State& p0 = history.front();
    const State& p1 = history[1];
    const State pm = axpy(p0, 0.5, axpy(p1, -1.0, p0));
    const State k1 = rhs(x, p0);
    const State k2 = rhs(axpy(x, 0.5 * h, k1), pm);
    const State k3 = rhs(axpy(x, 0.5 * h, k2), pm);
    const State k4 = rhs(axpy(x, h, k3), p1);
    for (int k = 0; k < n; ++k) x[k] += h / 6.0 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]);
    history.pop_front();
    history.push_back(x);
    log_norm.push_back(std::log(norm(x) + 1e-300));
  }
  // Least-squares slope of the log of the largest norm per window over the second half.
  const int window = steps / 40;
  std::vector<double> t, y;
  for (int w = 20; w < 40; ++w) {
    double m = -1e300;
    for (int i = w * window; i < (w + 1) * window; ++i) m = std::max(m, log_norm[i]);
    t.push_back((w + 0.5) * window * h);
    y.push_back(m);
  }
  double tm = 0, ym = 0;
  for (std::size_t i = 0; i < t.size(); ++i) tm += t[i] / t.size(), ym += y[i] / y.size();
  double num = 0, den = 0;
  for (std::size_t i = 0; i < t.size(); ++i) num += (t[i] - tm) * (y[i] - ym), den += (t[i] - tm) * (t[i] - tm);
  return num / den;
}

// A third-order actuator with a zero and unit DC gain: G = K (s + z) / ((s + p)(s^2 + 2 zeta wa s + wa^2)).
lti::TransferFunction ThirdOrderWithZero() {
  const double wa = kTwoPi * 30.0, zeta = 0.6, p = kTwoPi * 40.0, z = kTwoPi * 60.0;
  const lti::Polynomial den = lti::Polynomial{p, 1.0} * lti::Polynomial{wa * wa, 2.0 * zeta * wa, 1.0};
  return lti::TransferFunction(lti::Polynomial{z, 1.0} * (p * wa * wa / z), den);
}

}  // namespace

TEST_CASE("Third-order actuator with a zero and a delay: the exact-delay margin equals a 10th-order Pade reference") {
  constexpr double kPadeAgreement = 1e-4;  // a 10th-order Pade of a 2 ms delay is exact to ~1e-12 in phase below 1 kHz
  const auto g = ThirdOrderWithZero();
  for (auto term : model::AllSpecimenTerms())
    for (double fn : {1.0, 5.0, 12.0}) {
      const model::Structure s{fn, 0.02};
      const auto loop = stability::MakeSdofLoop(g, 0.002, s, term, std::nullopt);
      const auto m = stability::ComputeScaleMargin(loop);
      const double reference = PadeBisection(loop, 10, 1.0);
      INFO(model::to_string(term) << " fn = " << fn << " Hz: sweep " << m.scale << ", Pade " << reference);
      CHECK_THAT(m.scale, Catch::Matchers::WithinAbs(reference, kPadeAgreement));
    }
}

TEST_CASE("Third-order actuator with a zero and a delay: the time-domain loop is stable at 0.95 and unstable at 1.05 times the margin") {
  const auto g = ThirdOrderWithZero();
  const model::Structure s{5.0, 0.02};
  const double tau = 0.002;
  const auto loop = stability::MakeSdofLoop(g, tau, s, model::SpecimenTerm::kStiffness, std::nullopt);
  const auto m = stability::ComputeScaleMargin(loop);
  REQUIRE(m.limited);
  const double h = tau / 20.0;  // RK4 well inside its stability region for poles up to ~2 kHz
  const double duration = 40.0 / m.crossing_frequency_hz;
  const double below = SimulatedGrowthRate(loop, 0.95 * m.scale, duration, h);
  const double above = SimulatedGrowthRate(loop, 1.05 * m.scale, duration, h);
  INFO("margin " << m.scale << " at " << m.crossing_frequency_hz << " Hz; growth rates " << below << " and " << above << " 1/s");
  CHECK(below < 0.0);
  CHECK(above > 0.0);
}

TEST_CASE("Without delay the general loop engine equals the Eq. 1 engine for every actuator form") {
  constexpr double kSame = 1e-9;
  const auto servo = model::ServoModel::Preset("experimental");
  const auto& c = servo.coefficients();
  const auto rational = model::ParseLoopText(
      fmt::format("[actuator]\nnumerator = [{:.17g}]\ndenominator = [1, {:.17g}, {:.17g}, {:.17g}, {:.17g}]\n", c[3], c[0], c[1], c[2], c[3]),
      "r.toml");
  const model::ParameterBox box(servo, 0.10);
  const auto paper_old = uncertainty::MakeWeight("paper", box);
  const auto paper_new = stability::MakeLoopWeight("paper", rational);
  stability::Eq1MarginCurveOptions old_options;
  old_options.natural_frequencies_hz = {1.0, 5.0, 15.0};
  stability::MarginOptions new_options;
  new_options.natural_frequencies_hz = old_options.natural_frequencies_hz;
  for (auto term : model::AllSpecimenTerms()) {
    const auto a = stability::ComputeEq1MarginCurve(servo, term, box, paper_old, std::nullopt, "none", old_options);
    const auto b = stability::ComputeMarginCurve(rational, term, paper_new, std::nullopt, "none", new_options);
    // The coefficient form's Eq. 13 box, through the corner analysis of the loop engine.
    const auto coeff = model::LoopDescription::FromServo(servo, 0.10);
    const auto v = stability::ComputeMarginCurve(coeff, term, paper_new, std::nullopt, "none", new_options);
    for (std::size_t i = 0; i < a.points.size(); ++i) {
      INFO(model::to_string(term) << " fn = " << a.points[i].fn_hz);
      CHECK_THAT(b.points[i].nominal.scale, Catch::Matchers::WithinAbs(a.points[i].nominal.ratio, kSame));
      CHECK_THAT(b.points[i].robust->ratio, Catch::Matchers::WithinAbs(a.points[i].robust->ratio, kSame));
      // The Edge Theorem's minimum is at or below every vertex; here the worst plant is a vertex.
      REQUIRE(v.points[i].vertex_bound);
      CHECK(v.points[i].vertex_bound->scale >= a.points[i].parametric->ratio - kSame);
      if (a.points[i].parametric->vertex >= 0)
        CHECK_THAT(v.points[i].vertex_bound->scale, Catch::Matchers::WithinAbs(a.points[i].parametric->ratio, 1e-6));
      // The loop engine runs the Edge Theorem on the Eq. 1 family itself (ChooseEngine): the same number.
      REQUIRE(v.points[i].parametric_exact);
      CHECK(v.points[i].parametric_exact->ratio == a.points[i].parametric->ratio);
      CHECK_FALSE(b.points[i].parametric_exact);
    }
  }
}

TEST_CASE("An MDOF loop with one DOF is the SDOF stiffness loop: lambda = 1 crosses exactly at the SDOF margin") {
  constexpr double kTie = 1e-6;
  const auto servo = model::ServoModel::Preset("tang2018");
  const double fn = 4.0, xi = 0.02, m = 1000.0;
  const double wn = kTwoPi * fn;
  const auto sdof = stability::MakeSdofLoop(servo.TransferFunction(), 0.001, {fn, xi}, model::SpecimenTerm::kStiffness, std::nullopt);
  const auto p = stability::ComputeScaleMargin(sdof);
  REQUIRE(p.limited);
  // M = m, C = 2 xi wn m, K = wn^2 m; the specimen carries the stiffness p* wn^2 m.
  const std::string file = fmt::format(
      "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.001\n[structure]\nmass = [[{0:.17g}]]\ndamping = [[{1:.17g}]]\nstiffness = [[{2:.17g}]]\n"
      "interface_dof = 1\n[specimen]\nimpedance = \"{3:.17g}\"\n",
      m, 2.0 * xi * wn * m, wn * wn * m, p.scale * wn * wn * m);
  const auto loop = model::ParseLoopText(file, "sdof-as-mdof.toml");
  const auto s = stability::ComputeMdofLoop(loop, std::nullopt, "none");
  CHECK_THAT(s.specimen_scale.scale, Catch::Matchers::WithinAbs(1.0, kTie));
  CHECK_THAT(s.specimen_scale.crossing_frequency_hz, Catch::Matchers::WithinRel(p.crossing_frequency_hz, kTie));
}

TEST_CASE("A 3-DOF loop: specimen_scale_margin equals bisection on the closed-loop roots, delay_margin_s a Nyquist phase margin") {
  // The benchmark's building (case 1) with the benchmark plant.
  const std::string file = R"toml(
[parameters]
gain = 1.0261
a1b0 = 2.1283e13
a2 = 4.2297e6
a3 = 3.3
beta1 = 425
beta2 = 9.9976e4
me = 29.13
ce = 114.6
ke = 1.19e6
[actuator]
expression = "gain*a1b0/((s^2+beta1*s+beta2)*((s+a3)*(me*s^2+ce*s+ke)+a2*s)+a1b0)"
[structure]
mass = [[1000.0, 0.0, 0.0], [0.0, 1000.0, 0.0], [0.0, 0.0, 1000.0]]
damping = [[14084.275745299876, -7873.031460913151, 440.4514988426247], [-7873.031460913151, 14943.622937895665, -6348.672096305331], [440.45149884262497, -6348.672096305332, 7223.101316804461]]
stiffness = [[26054883.879603837, -23133938.877108198, 5937035.463339146], [-23133938.877108198, 32560774.186380334, -14419970.777236981], [5937035.463339146, -14419970.777236985, 9267275.506224312]]
interface_dof = 1
[specimen]
impedance = "me*s^2 + ce*s + ke"
)toml";
  for (double delay : {0.0, 0.004}) {
    std::string text = file;
    text.replace(text.find("[structure]"), 0, fmt::format("delay_s = {}\n", delay));
    const auto loop = model::ParseLoopText(text, "benchmark.toml");
    const auto s = stability::ComputeMdofLoop(loop, std::nullopt, "none");
    INFO("delay " << delay << ": " << s.FullReport());
    const auto h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
    const auto l = stability::MakeMdofLoop(loop.ActuatorAt(), delay, h, loop.ImpedanceAt(), std::nullopt);
    if (delay == 0.0) {
      // Bisection on the roots of A + lambda B (eigenvalues of the companion matrix).
      auto stable = [&](double lambda) { return lti::SpectralAbscissa(l.a + (l.b_free + l.b_delayed) * lambda) < 0.0; };
      double lo = 0.0, hi = 1000.0;
      if (!stable(hi)) {
        for (int i = 1; i <= 20000; ++i)
          if (!stable(i * 0.05)) {
            hi = i * 0.05;
            lo = hi - 0.05;
            break;
          }
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (stable(mid) ? lo : hi) = mid;
        }
        CHECK_THAT(s.specimen_scale.scale, Catch::Matchers::WithinRel(lo, 1e-6));
      } else {
        CHECK_FALSE(s.specimen_scale.limited);
      }
    } else {
      CHECK_THAT(s.specimen_scale.scale, Catch::Matchers::WithinRel(PadeBisection(l, 10, std::max(2.0, 1.5 * s.specimen_scale.scale)), 1e-4));
    }
    CHECK(s.stable == !(s.specimen_scale.limited && s.specimen_scale.scale <= 1.0));
    // The uncompensated benchmark loop is unstable at lambda = 1; the delay margin is checked at
    // half the specimen scale margin, where the loop is stable.
    const double scale = s.specimen_scale.limited ? 0.5 * s.specimen_scale.scale : 1.0;
    const auto dm = stability::ComputeDelayMargin(l, scale);
    REQUIRE(dm.stable);
    // Nyquist: the gain crossover by a dense scan and bisection on |L| - 1, then the phase margin.
    double best = INFINITY;
    double w_prev = 0.1, g_prev = std::abs(l.Loop(w_prev, scale)) - 1.0;
    for (double w = 0.1 * 1.001; w < 2e4; w *= 1.001) {
      const double g = std::abs(l.Loop(w, scale)) - 1.0;
      if ((g < 0.0) != (g_prev < 0.0)) {
        double lo = w_prev, hi = w;
        for (int it = 0; it < 80; ++it) {
          const double mid = 0.5 * (lo + hi);
          ((std::abs(l.Loop(mid, scale)) - 1.0 < 0.0) == (g_prev < 0.0) ? lo : hi) = mid;
        }
        double pm = std::arg(l.Loop(lo, scale)) + M_PI;
        while (pm < 0.0) pm += 2.0 * M_PI;
        while (pm >= 2.0 * M_PI) pm -= 2.0 * M_PI;
        best = std::min(best, pm / lo);
      }
      w_prev = w;
      g_prev = g;
    }
    if (std::isfinite(best)) {
      CHECK_THAT(dm.delay_margin_s, Catch::Matchers::WithinRel(best, 1e-6));
      // And the extra delay is the boundary: just below stable, just above not.
      for (auto [factor, expect] : {std::pair<double, bool>{0.99, true}, {1.01, false}}) {
        auto shifted = l;
        shifted.delay_s = delay + factor * dm.delay_margin_s;
        stability::ScaleMarginOptions o;
        o.scale_max = scale;
        const auto m = stability::ComputeScaleMargin(shifted, o);
        CHECK((!m.limited) == expect);
      }
    } else {
      CHECK_FALSE(std::isfinite(dm.delay_margin_s));
    }
  }
}

TEST_CASE("A NaN or an infinity in the loop makes the scale margin not proven, never 'no crossing'", "[loop_margins][fail_closed]") {
  // A = (s + 1)(s + 2)(s + 3), B_d = 6 e^{-0.01 s}: stable up to a crossing well above scale 1.
  stability::DelayedAffineLoop good;
  good.a = lti::Polynomial({6.0, 11.0, 6.0, 1.0});
  good.b_delayed = lti::Polynomial({6.0});
  good.delay_s = 0.01;
  stability::ScaleMarginOptions options;
  options.scale_max = 1.0;
  const stability::ScaleMargin control = stability::ComputeScaleMargin(good, options);
  REQUIRE(control.status == stability::MarginStatus::kOk);
  REQUIRE(control.scale == 1.0);  // nothing limits it below scale_max: the "never fails" answer
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf})
    for (int where = 0; where < 4; ++where)
      for (double delay_s : {0.0, 0.01}) {
        stability::DelayedAffineLoop l = good;
        l.delay_s = delay_s;
        if (where == 0) l.a = lti::Polynomial({6.0, bad, 6.0, 1.0});
        if (where == 1) l.b_delayed = lti::Polynomial({bad});
        if (where == 2) l.b_free = lti::Polynomial({0.0, bad});
        if (where == 3) l.delay_s = bad;
        INFO("bad value " << bad << " in part " << where << ", delay " << delay_s);
        const stability::ScaleMargin m = stability::ComputeScaleMargin(l, options);
        CHECK(m.status == stability::MarginStatus::kNonFinite);
        CHECK(m.scale == 0.0);
        CHECK(m.limited);  // so that every (status, limited, scale) stability test fails
        CHECK_THAT(m.message, Catch::Contains("non-finite"));
        CHECK_FALSE(stability::ComputeDelayMargin(l, 0.5, options).stable);
        const stability::RobustMargin r = stability::ComputeRobustScaleMargin(l, uncertainty::Weight("flat", [](double) { return 0.01; }), {});
        CHECK(r.status == stability::MarginStatus::kNonFinite);
        CHECK(r.ratio == 0.0);
      }
  CHECK(stability::to_string(stability::MarginStatus::kNonFinite) == "non_finite");
}

TEST_CASE("compute_robust_delay = false leaves out the delay margin's certified bounds and nothing else") {
  const auto loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml");
  stability::MarginOptions with, without;
  without.compute_robust_delay = false;
  const auto a = stability::ComputeMdofLoop(loop, std::nullopt, "none", with);
  const auto b = stability::ComputeMdofLoop(loop, std::nullopt, "none", without);
  REQUIRE(a.robust_scale);
  REQUIRE(b.robust_scale);
  CHECK(a.robust_delay);
  CHECK_FALSE(b.robust_delay);
  // The same computation of the same inputs: equal to the last bit.
  CHECK(b.robust_scale->lower_bound == a.robust_scale->lower_bound);
  CHECK(b.robust_scale->upper_bound == a.robust_scale->upper_bound);
  CHECK(b.specimen_scale.scale == a.specimen_scale.scale);
  CHECK(b.delay.delay_margin_s == a.delay.delay_margin_s);
}
