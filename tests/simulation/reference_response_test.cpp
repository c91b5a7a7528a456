#include "simulation/reference_response.hpp"

#include <algorithm>
#include <cmath>

#include <catch2/catch.hpp>

using namespace rths::simulation;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Closed-form response of x'' + 2 xi w x' + w^2 x = -A sin(W t) from rest: steady state
// C sin(Wt) + D cos(Wt) plus the free vibration that cancels it at t = 0.
double HarmonicClosedForm(double w, double xi, double amplitude, double big_w, double t) {
  const double det = (w * w - big_w * big_w) * (w * w - big_w * big_w) + (2 * xi * w * big_w) * (2 * xi * w * big_w);
  const double c = -amplitude * (w * w - big_w * big_w) / det;
  const double d = amplitude * 2 * xi * w * big_w / det;
  const double wd = w * std::sqrt(1 - xi * xi);
  const double e = -d;
  const double f = (xi * w * e - c * big_w) / wd;
  return c * std::sin(big_w * t) + d * std::cos(big_w * t) + std::exp(-xi * w * t) * (e * std::cos(wd * t) + f * std::sin(wd * t));
}

double MaxError(double fn_hz, double forcing_hz, double rate_hz, double* peak) {
  rths::model::Structure s{fn_hz, 0.02};
  const GroundMotion g = HarmonicGroundMotion(1.0, forcing_hz, 10.0, rate_hz);
  const ReferenceResponse r = SolveReferenceResponse(s, g);
  double err = 0.0;
  *peak = 0.0;
  for (std::size_t k = 0; k < g.size(); ++k) {
    const double exact = HarmonicClosedForm(s.omega_n(), 0.02, 1.0, 2 * kPi * forcing_hz, k * g.time_step_s);
    err = std::max(err, std::abs(r.displacement[k] - exact));
    *peak = std::max(*peak, std::abs(exact));
  }
  return err;
}

}  // namespace

TEST_CASE("Reference response matches the closed-form harmonic solution") {
  // The record is linear between samples, so the sine is under-represented by up to
  // (W dt)^2 / 8 of its amplitude; the response inherits that relative error (ode5's own error,
  // O((w dt)^5), is negligible). Allow four times the bound for the transient's share.
  for (double forcing_hz : {1.0, 3.0, 2.1}) {
    const double rate = 2000.0;
    const double wdt = 2 * kPi * forcing_hz / rate;
    const double tolerance_rel = 4.0 * wdt * wdt / 8.0;
    double peak = 0.0;
    const double err = MaxError(2.0, forcing_hz, rate, &peak);
    INFO("forcing " << forcing_hz << " Hz: max error " << err << " of peak " << peak);
    REQUIRE(err <= tolerance_rel * peak);
  }
}

TEST_CASE("Reference response error is second order in the record's step (interpolation-limited)") {
  double peak = 0.0;
  const double coarse = MaxError(2.0, 3.0, 200.0, &peak);
  const double fine = MaxError(2.0, 3.0, 400.0, &peak);
  // Halving dt divides an O(dt^2) error by 4; accept 3 to 5 for the higher-order terms.
  REQUIRE(coarse / fine > 3.0);
  REQUIRE(coarse / fine < 5.0);
}
