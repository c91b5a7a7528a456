#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <vector>

#include "model/servo_model.hpp"
#include "stability/delayed_zero_order_hold.hpp"
#include "support/eq1_sampled_data.hpp"

using namespace rths;

namespace {

// The response of a discrete H(z) to the input sequence u (from rest), by long division of the
// difference equation written out here: a_0 y_k = sum b_i u_{k-r-i} - sum a_i y_{k-i}.
std::vector<double> Respond(const lti::TransferFunction& h, const std::vector<double>& u) {
  const int n = h.den().degree();
  std::vector<double> y(u.size(), 0.0);
  for (std::size_t k = 0; k < u.size(); ++k) {
    double acc = 0.0;
    for (int i = 0; i <= n; ++i) {
      // den: sum_i den[n-i] z^-i; num: sum_i num[n-i] z^-i
      const long j = static_cast<long>(k) - i;
      if (j < 0) break;
      acc += h.num()[n - i] * u[static_cast<std::size_t>(j)];
      if (i > 0) acc -= h.den()[n - i] * y[static_cast<std::size_t>(j)];
    }
    y[k] = acc / h.den()[n];
  }
  return y;
}

// G(s) = num/den with a delayed piecewise-constant input, integrated by classical RK4 on its
// controllable companion form in unscaled time (step T / substeps), the output read at k T just
// before the new command: an independent fine-step reference.
std::vector<double> FineStep(const lti::TransferFunction& g, double delay_s, double T, int substeps, const std::vector<double>& u) {
  const lti::TransferFunction gn = g.Normalized();
  const int n = gn.den().degree();
  const double d = gn.num()[n];
  std::vector<double> c(n);
  for (int i = 0; i < n; ++i) c[i] = gn.num()[i] - d * gn.den()[i];
  std::vector<double> x(n, 0.0);
  const double h = T / substeps;
  auto input = [&](double t) {  // u(t - tau), piecewise constant, right-continuous
    const double s = t - delay_s;
    if (s < -1e-12 * T) return 0.0;
    const long k = static_cast<long>(std::floor(s / T + 1e-9));
    return k < static_cast<long>(u.size()) ? u[static_cast<std::size_t>(k)] : 0.0;
  };
  auto deriv = [&](const std::vector<double>& s, double v) {
    std::vector<double> out(n);
    for (int i = 0; i + 1 < n; ++i) out[i] = s[i + 1];
    double acc = v;
    for (int i = 0; i < n; ++i) acc -= gn.den()[i] * s[i];
    out[n - 1] = acc;
    return out;
  };
  std::vector<double> y(u.size());
  double t = 0.0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    // Left limit at k T: the input of the last substep.
    double out = 0.0;
    for (int i = 0; i < n; ++i) out += c[i] * x[i];
    y[k] = out + d * (k == 0 ? 0.0 : input(t - 0.5 * h));
    for (int sstep = 0; sstep < substeps; ++sstep) {
      const double v = input(t + 0.5 * h);  // constant over the substep (substeps align with the switches)
      auto add = [&](const std::vector<double>& a, const std::vector<double>& b, double s) {
        std::vector<double> r(n);
        for (int i = 0; i < n; ++i) r[i] = a[i] + s * b[i];
        return r;
      };
      const auto k1 = deriv(x, v), k2 = deriv(add(x, k1, 0.5 * h), v), k3 = deriv(add(x, k2, 0.5 * h), v), k4 = deriv(add(x, k3, h), v);
      for (int i = 0; i < n; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      t += h;
    }
  }
  return y;
}

std::vector<double> TestInput(std::size_t n) {
  std::vector<double> u(n);
  for (std::size_t k = 0; k < n; ++k) u[k] = std::sin(0.37 * static_cast<double>(k)) + (k < 5 ? 1.0 : 0.0);
  return u;
}

}  // namespace

TEST_CASE("The general ZOH without delay equals the Eq. 1 ZOH for Eq. 1") {
  // Both are exact: they differ by rounding only (different realisations and scalings).
  constexpr double kRoundOff = 1e-10;
  for (const char* preset : {"tang2018", "experimental"}) {
    const auto servo = model::ServoModel::Preset(preset);
    for (double T : {1.0 / 500.0, 1.0 / 2000.0, 1.0 / 20000.0}) {
      const auto reference = stability::ZeroOrderHoldDiscretization(servo, T);
      const stability::DelayedZeroOrderHold zoh(servo.TransferFunction(), 0.0, T);
      const auto general = zoh.Discretize();
      REQUIRE(general.den().degree() == 4);
      for (double f_hz : {0.5, 5.0, 50.0, 200.0}) {
        const double w = 2.0 * M_PI * f_hz;
        const auto a = general.FrequencyResponse(w), b = reference.FrequencyResponse(w);
        CHECK(std::abs(a - b) <= kRoundOff * std::abs(b));
      }
    }
  }
}

TEST_CASE("A whole-sample delay multiplies the ZOH by z^-m") {
  constexpr double kRoundOff = 1e-10;
  const auto servo = model::ServoModel::Preset("tang2018");
  const double T = 1.0 / 2000.0;
  const auto plain = stability::DelayedZeroOrderHold(servo.TransferFunction(), 0.0, T).Discretize();
  const auto delayed = stability::DelayedZeroOrderHold(servo.TransferFunction(), 7 * T, T).Discretize();
  for (double f_hz : {1.0, 30.0, 300.0}) {
    const double w = 2.0 * M_PI * f_hz;
    const auto expect = plain.FrequencyResponse(w) * std::exp(std::complex<double>(0.0, -7.0 * w * T));
    CHECK(std::abs(delayed.FrequencyResponse(w) - expect) <= kRoundOff * std::abs(expect));
  }
}

TEST_CASE("A first-order lag with a fractional delay has the closed-form step response") {
  // y(t) = 1 - exp(-a (t - tau)) for t > tau under a unit step held from t = 0.
  constexpr double kRoundOff = 1e-12;
  const double a = 80.0, T = 1e-3, tau = 3.4e-3;
  const lti::TransferFunction g(lti::Polynomial{a}, lti::Polynomial{a, 1.0});
  const stability::DelayedZeroOrderHold zoh(g, tau, T);
  CHECK(zoh.delay().whole_steps == 3);
  CHECK_THAT(zoh.delay().fraction, Catch::Matchers::WithinAbs(0.4, 1e-12));
  const auto y = Respond(zoh.Discretize(), std::vector<double>(40, 1.0));
  for (std::size_t k = 0; k < y.size(); ++k) {
    const double t = static_cast<double>(k) * T;
    const double expect = t > tau ? 1.0 - std::exp(-a * (t - tau)) : 0.0;
    CHECK_THAT(y[k], Catch::Matchers::WithinAbs(expect, kRoundOff));
  }
}

TEST_CASE("The general ZOH with a fractional delay equals a fine-step simulation (third order with a zero, and a biproper output)") {
  // RK4 with T/400 steps: local error ~ (w h)^5, far below 1e-9 of the response's scale.
  constexpr double kFineStep = 1e-8;
  const double T = 1.0 / 1000.0;
  // G = 12000 (s + 150) / ((s + 60)(s^2 + 90 s + 40000)), relative degree 2.
  const lti::TransferFunction g(lti::Polynomial{150.0 * 12000.0, 12000.0},
                                lti::Polynomial{60.0, 1.0} * lti::Polynomial{40000.0, 90.0, 1.0});
  const auto u = TestInput(120);
  for (double tau : {0.0, 0.35e-3, 2.35e-3, 5.0e-3}) {
    INFO("tau = " << tau);
    const stability::DelayedZeroOrderHold zoh(g, tau, T);
    const auto y = Respond(zoh.Discretize(), u);
    const auto ref = FineStep(g, tau, T, 400, u);
    double scale = 0.0;
    for (double v : ref) scale = std::max(scale, std::abs(v));
    for (std::size_t k = 0; k < y.size(); ++k) CHECK_THAT(y[k], Catch::Matchers::WithinAbs(ref[k], kFineStep * scale));
    // A biproper output over the same denominator (G times s^2 / 1e4: a load cell's mass force),
    // sampled just before each command step.
    const lti::Polynomial p = g.num() * lti::Polynomial{0.0, 0.0, 1e-4};
    const auto yf = Respond(zoh.Discretize(p), u);
    const auto reff = FineStep(lti::TransferFunction(p, g.den()), tau, T, 400, u);
    double scale_f = 0.0;
    for (double v : reff) scale_f = std::max(scale_f, std::abs(v));
    for (std::size_t k = 0; k < yf.size(); ++k) CHECK_THAT(yf[k], Catch::Matchers::WithinAbs(reff[k], kFineStep * scale_f));
  }
}

TEST_CASE("An unstable lag with a fractional delay has the closed-form step response (a box may hold unstable plants)") {
  // G = a / (s - a): y(t) = exp(a (t - tau)) - 1 for t > tau under a unit step held from t = 0.
  constexpr double kRoundOff = 1e-11;
  const double a = 50.0, T = 1e-3, tau = 1.7e-3;
  const lti::TransferFunction g(lti::Polynomial{a}, lti::Polynomial{-a, 1.0});
  const stability::DelayedZeroOrderHold zoh(g, tau, T);
  const auto h = zoh.Discretize();
  const auto y = Respond(h, std::vector<double>(40, 1.0));
  for (std::size_t k = 0; k < y.size(); ++k) {
    const double t = static_cast<double>(k) * T;
    const double expect = t > tau ? std::expm1(a * (t - tau)) : 0.0;
    CHECK_THAT(y[k], Catch::Matchers::WithinAbs(expect, kRoundOff * std::max(1.0, std::abs(expect))));
  }
  // Its discrete pole is e^{aT}, outside the unit circle.
  bool outside = false;
  for (const auto& z : h.Poles()) outside = outside || std::abs(std::abs(z) - std::exp(a * T)) < 1e-12;
  CHECK(outside);
}

TEST_CASE("The delayed ZOH refuses an improper actuator and a negative delay") {
  const lti::TransferFunction improper(lti::Polynomial{1.0, 1.0, 1.0}, lti::Polynomial{1.0, 1.0});
  CHECK_THROWS_AS(stability::DelayedZeroOrderHold(improper, 0.0, 1e-3), std::invalid_argument);
  const lti::TransferFunction g(lti::Polynomial{1.0}, lti::Polynomial{1.0, 1.0});
  CHECK_THROWS_AS(stability::DelayedZeroOrderHold(g, -1e-3, 1e-3), std::invalid_argument);
}
