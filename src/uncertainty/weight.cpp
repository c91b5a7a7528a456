#include "uncertainty/weight.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace rths::uncertainty {

std::string to_string(PaperWeightPoleRule rule) {
  return rule == PaperWeightPoleRule::kLeastDampedPair ? "least-damped-pair" : "smallest-real-part";
}

PaperWeightPoleRule ParsePaperWeightPoleRule(const std::string& text) {
  if (text == "least-damped-pair") return PaperWeightPoleRule::kLeastDampedPair;
  if (text == "smallest-real-part") return PaperWeightPoleRule::kSmallestRealPart;
  throw std::invalid_argument("weight pole rule '" + text + "': must be least-damped-pair or smallest-real-part");
}

Weight::Weight(std::string name, lti::TransferFunction rational)
    : name_(std::move(name)), rational_(std::move(rational)) {
  const lti::TransferFunction tf = *rational_;
  magnitude_ = [tf](double w) { return std::abs(tf.FrequencyResponse(w)); };
}

Weight::Weight(std::string name, std::function<double(double)> magnitude)
    : name_(std::move(name)), magnitude_(std::move(magnitude)) {}

double Weight::Magnitude(double omega) const { return magnitude_(omega); }

Weight Weight::WithCoverage(bool covers_box, std::string coverage) const {
  Weight w = *this;
  w.covers_box_ = covers_box;
  w.coverage_ = std::move(coverage);
  return w;
}

double PaperWeightPole(const model::ServoModel& servo, PaperWeightPoleRule rule) { return PaperWeightPole(servo.Poles(), rule); }

double PaperWeightPole(const std::vector<std::complex<double>>& poles, PaperWeightPoleRule rule) {
  double best = std::numeric_limits<double>::infinity();
  double pole = 0.0;
  for (const auto& p : poles) {
    if (rule == PaperWeightPoleRule::kLeastDampedPair) {
      if (std::abs(p.imag()) <= 1e-9 * std::abs(p)) continue;  // real poles are not a pair
      const double zeta = -p.real() / std::abs(p);
      if (zeta < best) {
        best = zeta;
        pole = -p.real();
      }
    } else if (-p.real() < best) {
      best = -p.real();
      pole = -p.real();
    }
  }
  if (!(pole > 0.0)) {
    // No complex pair: fall back on the pole closest to the imaginary axis.
    if (rule == PaperWeightPoleRule::kLeastDampedPair) return PaperWeightPole(poles, PaperWeightPoleRule::kSmallestRealPart);
    throw std::invalid_argument("servo model has no stable pole to set the weight of Eq. (14)");
  }
  return pole;
}

Weight PaperWeight(const model::ServoModel& servo, const PaperWeightOptions& options) { return PaperWeight(servo.Poles(), options); }

Weight PaperWeight(const std::vector<std::complex<double>>& actuator_poles, const PaperWeightOptions& options) {
  const double p = PaperWeightPole(actuator_poles, options.pole_rule);
  return Weight("paper", lti::TransferFunction(lti::Polynomial{options.gain / p, options.gain}, lti::Polynomial{p, 1.0}))
      .WithCoverage(false, "Eq. 14's rule: not checked against the box");
}

double NormalizedPerturbation(const model::ServoModel& nominal, const model::ServoModel& perturbed, double omega) {
  return std::abs(perturbed.FrequencyResponse(omega) / nominal.FrequencyResponse(omega) - 1.0);
}

double NormalizedPerturbation(const lti::TransferFunction& g, double tau_s, const lti::TransferFunction& g0, double tau0_s, double w) {
  const std::complex<double> shift = tau_s == tau0_s ? std::complex<double>(1.0) : std::exp(std::complex<double>(0.0, -w * (tau_s - tau0_s)));
  return std::abs(g.FrequencyResponse(w) * shift / g0.FrequencyResponse(w) - 1.0);
}

EnvelopePoint VertexEnvelope(const model::ParameterBox& box, double omega) {
  // G_v/G - 1 = (a0v D - a0 Dv) / (a0 Dv), with D the nominal denominator.
  const std::complex<double> s(0.0, omega);
  const auto& n = box.nominal();
  const std::complex<double> d = (((s + n.a3()) * s + n.a2()) * s + n.a1()) * s + n.a0();
  // |G_v/G - 1|^2 = |a0v D - a0 Dv|^2 / |a0 Dv|^2: squared norms, one square root at the end.
  EnvelopePoint best;
  double best_sq = -1.0;
  for (int i = 0; i < 16; ++i) {
    const double a3 = (i & 1) ? box.Upper(0) : box.Lower(0);
    const double a2 = (i & 2) ? box.Upper(1) : box.Lower(1);
    const double a1 = (i & 4) ? box.Upper(2) : box.Lower(2);
    const double a0 = (i & 8) ? box.Upper(3) : box.Lower(3);
    const std::complex<double> dv = (((s + a3) * s + a2) * s + a1) * s + a0;
    const double r_sq = std::norm(a0 * d - n.a0() * dv) / std::norm(n.a0() * dv);
    if (r_sq > best_sq) {
      best_sq = r_sq;
      best.vertex = i;
    }
  }
  best.value = std::sqrt(best_sq);
  return best;
}

Weight VertexEnvelopeWeight(const model::ParameterBox& box) {
  auto shared = std::make_shared<model::ParameterBox>(box);
  return Weight("envelope", [shared](double w) { return VertexEnvelope(*shared, w).value; })
      .WithCoverage(false, "the 16 vertices only: interior plants may exceed it (box-envelope covers the box)");
}

Weight PlantEnvelopeWeight(const std::vector<lti::TransferFunction>& plants, const lti::TransferFunction& nominal, std::string name,
                           const std::vector<double>& extra_delays_s) {
  if (!extra_delays_s.empty() && extra_delays_s.size() != plants.size())
    throw std::invalid_argument("PlantEnvelopeWeight: one extra delay per plant, or none");
  return Weight(std::move(name), [plants, nominal, extra_delays_s](double w) {
    double r = 0.0;
    for (std::size_t i = 0; i < plants.size(); ++i)
      r = std::max(r, NormalizedPerturbation(plants[i], extra_delays_s.empty() ? 0.0 : extra_delays_s[i], nominal, 0.0, w));
    return r;
  }).WithCoverage(false, "the box's corners only: interior plants may exceed it");
}

}  // namespace rths::uncertainty
