#include "uncertainty/box_envelope.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <queue>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::uncertainty {

namespace {

using Complex = std::complex<double>;
// Rounding of the few products and sums per bound, relative to the magnitudes involved.
constexpr double kRounding = 1e-14;

struct Node {
  std::array<double, 4> centre{}, half{};  // in coefficient units
  double upper = 0.0;
  bool operator<(const Node& o) const { return upper < o.upper; }  // max-heap on the upper bound
};

}  // namespace

void BoxEnvelopeOptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    throw std::invalid_argument(fmt::format("BoxEnvelopeOptions::relative_tolerance = {:g} must be in (0, 1)", relative_tolerance));
  if (max_boxes < 1) throw std::invalid_argument(fmt::format("BoxEnvelopeOptions::max_boxes = {} must be >= 1", max_boxes));
}

std::string to_string(BoxEnvelopeStatus status) {
  switch (status) {
    case BoxEnvelopeStatus::kCertified: return "certified";
    case BoxEnvelopeStatus::kBudgetExhausted: return "budget_exhausted";
    case BoxEnvelopeStatus::kUnbounded: return "unbounded";
  }
  return "?";
}

BoxEnvelopePoint BoxEnvelope(const model::ParameterBox& box, double w, const BoxEnvelopeOptions& options) {
  options.Validate();
  const Complex x(0.0, w);
  const std::array<Complex, 4> powers{x * x * x, x * x, x, Complex(1.0)};  // multiplying a3, a2, a1, a0
  const auto& n = box.nominal().coefficients();
  const Complex x4 = x * x * x * x;
  auto den = [&](const std::array<double, 4>& a) { return x4 + a[0] * powers[0] + a[1] * powers[1] + a[2] * powers[2] + a[3] * powers[3]; };
  const Complex d0 = den(n);
  const double a00 = n[3];
  auto value = [&](const std::array<double, 4>& a) { return std::abs((a[3] * d0 - a00 * den(a)) / (a00 * den(a))); };
  BoxEnvelopePoint out;
  auto consider = [&](const std::array<double, 4>& a, bool vertex) {
    const double v = value(a);
    if (v > out.lower) {
      out.lower = v;
      out.worst = a;
      out.at_vertex = vertex;
    }
  };
  for (const auto& v : box.Vertices()) consider(v.coefficients(), true);
  auto bound = [&](const Node& node) {
    // E = a0 D_0 - a00 D(a) and D(a) are affine: on the sub-box each is a zonotope c + sum u_i v_i.
    // max |E| is attained at one of its 16 sign vertices; |D| >= Re(conj(D_c)/|D_c| D), whose minimum
    // over the zonotope is |D_c| - sum |Re(conj(D_c)/|D_c| d_i)| (a separating line through D_c's direction).
    const Complex ec = node.centre[3] * d0 - a00 * den(node.centre), dc = den(node.centre);
    double re = kRounding * (std::abs(node.centre[3] * d0) + a00 * (std::abs(x4) + std::abs(dc))), rd = kRounding * (std::abs(x4) + std::abs(dc));
    std::array<Complex, 4> e{}, d{};
    for (int i = 0; i < 4; ++i) {
      e[i] = node.half[i] * (-a00 * powers[i] + (i == 3 ? d0 : Complex(0.0)));
      d[i] = node.half[i] * powers[i];
      rd += kRounding * std::abs(node.centre[i] * powers[i]);
    }
    double emax = 0.0;
    for (int mask = 0; mask < 16; ++mask) {
      Complex v = ec;
      for (int i = 0; i < 4; ++i) v += ((mask >> i) & 1 ? 1.0 : -1.0) * e[i];
      emax = std::max(emax, std::abs(v));
    }
    const double adc = std::abs(dc);
    if (adc == 0.0) return std::numeric_limits<double>::infinity();
    const Complex dir = std::conj(dc) / adc;
    double dmin = adc - rd;
    for (int i = 0; i < 4; ++i) dmin -= std::abs((dir * d[i]).real());
    return dmin > 0.0 ? (emax + re) / (a00 * dmin) : std::numeric_limits<double>::infinity();
  };
  std::priority_queue<Node> heap;
  Node root;
  for (int i = 0; i < 4; ++i) {
    root.centre[i] = 0.5 * (box.Lower(i) + box.Upper(i));
    root.half[i] = 0.5 * (box.Upper(i) - box.Lower(i));
  }
  root.upper = bound(root);
  consider(root.centre, false);
  heap.push(root);
  out.boxes = 1;
  out.status = BoxEnvelopeStatus::kBudgetExhausted;
  while (true) {
    out.upper = heap.top().upper;
    if (std::isfinite(out.upper) && out.upper - out.lower <= options.relative_tolerance * out.upper) {
      out.status = BoxEnvelopeStatus::kCertified;
      break;
    }
    if (out.boxes >= options.max_boxes) break;
    const Node node = heap.top();
    heap.pop();
    // Split the coefficient whose term is largest at this frequency.
    int axis = 0;
    double best = -1.0;
    for (int i = 0; i < 4; ++i) {
      const double t = node.half[i] * std::abs(powers[i]);
      if (t > best) {
        best = t;
        axis = i;
      }
    }
    for (int side : {-1, 1}) {
      Node child = node;
      child.half[axis] *= 0.5;
      child.centre[axis] += side * child.half[axis];
      child.upper = bound(child);
      consider(child.centre, false);
      heap.push(child);
      ++out.boxes;
    }
  }
  if (!std::isfinite(out.upper) && out.boxes >= options.max_boxes) out.status = BoxEnvelopeStatus::kUnbounded;
  return out;
}

Weight BoxEnvelopeWeight(const model::ParameterBox& box, const BoxEnvelopeOptions& options) {
  options.Validate();
  auto shared = std::make_shared<model::ParameterBox>(box);
  return Weight("box-envelope", [shared, options](double w) { return BoxEnvelope(*shared, w, options).upper; })
      .WithCoverage(true, fmt::format("the whole box: certified upper bound of max |G/G0 - 1| by branch and bound (relative tolerance {:g})",
                                      options.relative_tolerance));
}

}  // namespace rths::uncertainty
