#include "simulation/reference_response.hpp"

#include <algorithm>
#include <cmath>

namespace rths::simulation {

double ReferenceResponse::PeakDisplacement() const {
  double peak = 0.0;
  for (double x : displacement) peak = std::max(peak, std::abs(x));
  return peak;
}

ReferenceResponse SolveReferenceResponse(const model::Structure& structure, const GroundMotion& motion) {
  structure.Validate();
  motion.Validate();
  // Dormand-Prince (1980) tableau; ode5 advances with the fifth-order weights b (the seventh,
  // first-same-as-last stage only serves error estimation, which a fixed step does not use).
  constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
  constexpr double a21 = 1.0 / 5;
  constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
  constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
  constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
  constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                   a65 = -5103.0 / 18656;
  constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;

  const double wn = structure.omega_n();
  const double c = 2.0 * structure.damping_ratio * wn, k = wn * wn;
  const double h = motion.time_step_s;
  const std::vector<double>& ag = motion.acceleration_m_s2;
  const std::size_t n = ag.size();
  ReferenceResponse out;
  out.time_step_s = h;
  out.displacement.resize(n);
  out.velocity.resize(n);
  double x = 0.0, v = 0.0;
  // State derivative at fraction theta of step i: excitation linear between ag[i] and ag[i+1]
  // (zero after the last sample: the record ends at rest).
  for (std::size_t i = 0; i < n; ++i) {
    out.displacement[i] = x;
    out.velocity[i] = v;
    const double g0 = ag[i], g1 = i + 1 < n ? ag[i + 1] : 0.0;
    auto accel = [&](double theta, double xs, double vs) { return -(g0 + theta * (g1 - g0)) - c * vs - k * xs; };
    const double kx1 = v, kv1 = accel(0.0, x, v);
    double xs = x + h * a21 * kx1, vs = v + h * a21 * kv1;
    const double kx2 = vs, kv2 = accel(c2, xs, vs);
    xs = x + h * (a31 * kx1 + a32 * kx2);
    vs = v + h * (a31 * kv1 + a32 * kv2);
    const double kx3 = vs, kv3 = accel(c3, xs, vs);
    xs = x + h * (a41 * kx1 + a42 * kx2 + a43 * kx3);
    vs = v + h * (a41 * kv1 + a42 * kv2 + a43 * kv3);
    const double kx4 = vs, kv4 = accel(c4, xs, vs);
    xs = x + h * (a51 * kx1 + a52 * kx2 + a53 * kx3 + a54 * kx4);
    vs = v + h * (a51 * kv1 + a52 * kv2 + a53 * kv3 + a54 * kv4);
    const double kx5 = vs, kv5 = accel(c5, xs, vs);
    xs = x + h * (a61 * kx1 + a62 * kx2 + a63 * kx3 + a64 * kx4 + a65 * kx5);
    vs = v + h * (a61 * kv1 + a62 * kv2 + a63 * kv3 + a64 * kv4 + a65 * kv5);
    const double kx6 = vs, kv6 = accel(1.0, xs, vs);
    x += h * (b1 * kx1 + b3 * kx3 + b4 * kx4 + b5 * kx5 + b6 * kx6);
    v += h * (b1 * kv1 + b3 * kv3 + b4 * kv4 + b5 * kv5 + b6 * kv6);
  }
  return out;
}

}  // namespace rths::simulation
