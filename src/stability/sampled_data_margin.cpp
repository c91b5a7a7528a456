#include "stability/sampled_data_margin.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/check.hpp"
#include "lti/stability_tests.hpp"
#include "stability/sampled_data_detail.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

namespace detail {

// (1 - w)^n p((1 + w)/(1 - w)): the unit circle of z onto the imaginary axis of w.
lti::Polynomial BilinearToW(const lti::Polynomial& p, int n) {
  const lti::Polynomial plus{1.0, 1.0}, minus{1.0, -1.0};
  lti::Polynomial out;
  for (int k = 0; k <= p.degree(); ++k) {
    lti::Polynomial term{p[k]};
    for (int i = 0; i < k; ++i) term = term * plus;
    for (int i = k; i < n; ++i) term = term * minus;
    out = out + term;
  }
  return out;
}

WImage Image(const lti::Polynomial& p) { return {BilinearToW(p, std::max(0, p.degree())), std::max(0, p.degree())}; }

// prod (z - exp(p_i T)) in w, each factor (1 - r) + (1 + r) w with 1 - r = -expm1(p_i T)
// computed without cancellation; conjugate pairs combined into real quadratics.
WImage DiscretePolesImage(const std::vector<std::complex<double>>& poles, double T) {
  WImage out{lti::Polynomial{1.0}, 0};
  for (const auto& s : poles) {
    if (s.imag() < 0.0) continue;
    const double x = s.real() * T, y = s.imag() * T;
    // e^{x + iy} - 1 = expm1(x) cos y - 2 sin^2(y/2) + i e^x sin y
    const std::complex<double> em1(std::expm1(x) * std::cos(y) - 2.0 * std::sin(0.5 * y) * std::sin(0.5 * y), std::exp(x) * std::sin(y));
    const std::complex<double> one_minus_r = -em1, one_plus_r = 2.0 + em1;
    if (s.imag() == 0.0) {
      out = out * WImage{lti::Polynomial{one_minus_r.real(), one_plus_r.real()}, 1};
    } else {
      out = out * WImage{lti::Polynomial{std::norm(one_minus_r), 2.0 * std::real(one_minus_r * std::conj(one_plus_r)), std::norm(one_plus_r)}, 2};
    }
  }
  return out;
}

// The substructure's Z and Q in w, from (M, C, K) directly (see SubstructureIntegrator::TransferFunction).
void SubstructureImages(const model::SubstructureCoefficients& c, model::IntegrationScheme scheme, double dt, WImage* z, WImage* q) {
  switch (scheme) {
    case model::IntegrationScheme::kCentralDifference:
      // z -> (1 + w); M (z-1)^2/dt^2 + C (z^2-1)/(2 dt) + K z -> 4M w^2/dt^2 + 2C w/dt + K (1 - w^2)
      *z = {lti::Polynomial{1.0, 1.0}, 1};
      *q = {lti::Polynomial{c.stiffness, 2.0 * c.damping / dt, 4.0 * c.mass / (dt * dt) - c.stiffness}, 2};
      return;
    case model::IntegrationScheme::kNewmarkAverageAcceleration:
      // (z+1)^2 -> 4; z [4M (z-1)^2/dt^2 + 2C (z^2-1)/dt + K (z+1)^2] -> 4 (1 + w) [4M w^2/dt^2 + 2C w/dt + K]
      *z = {lti::Polynomial{4.0}, 2};
      *q = {lti::Polynomial{1.0, 1.0} * lti::Polynomial{4.0 * c.stiffness, 8.0 * c.damping / dt, 16.0 * c.mass / (dt * dt)}, 3};
      return;
  }
}

}  // namespace detail

SampledDataMargin ComputeSampledDataMargin(const SampledDataLoop& loop) {
  SampledDataMargin out;
  out.sample_rate_hz = 1.0 / loop.sample_time_s;
  out.scheme = loop.scheme;
  model::AffineLoop w;
  w.a = loop.a_w;
  w.b = loop.b_w;
  w.loop_num = w.b;  // not used by the nominal margin
  const double scale = std::pow(std::abs(w.a[0] / w.a.leading()), 1.0 / std::max(1, w.a.degree()));
  w.frequency_scale = std::isfinite(scale) && scale > 0.0 ? scale : 1.0;
  const NominalMargin m = ComputeNominalMargin(w);
  out.status = m.status;
  out.ratio = m.ratio;
  out.limited = m.limited;
  out.crossing_frequency_hz = m.limited ? 2.0 * std::atan(2.0 * kPi * m.crossing_frequency_hz) / (2.0 * kPi * loop.sample_time_s) : kNaN;
  if (m.status == MarginStatus::kUnstableAtZero) return out;
  // A root through z = -1 is a degree change of the w polynomial, which the w-plane crossing
  // does not list: check it separately.
  const int n = std::max(w.a.degree(), w.b.degree());
  const double a_inf = w.a[n], b_inf = w.b[n];
  auto stable = [&](double p) { return lti::IsHurwitz((w.a + w.b * p).ScaledVariable(w.frequency_scale)); };
  if (b_inf != 0.0) {
    const double p = -a_inf / b_inf;
    const double after = p + std::max(1e-9, 1e-6 * p);
    if (p > 0.0 && p < out.ratio && !stable(after) && stable(p * (1.0 - 1e-6))) {
      out.ratio = p;
      out.limited = true;
      out.crossing_frequency_hz = 0.5 / loop.sample_time_s;
      out.status = MarginStatus::kOk;
    }
  }
  return out;
}

}  // namespace rths::stability
