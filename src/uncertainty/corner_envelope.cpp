#include "uncertainty/corner_envelope.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

#include "lti/constants.hpp"

namespace rths::uncertainty {

double CornerPerturbations::At(std::size_t v, double w) const {
  return NormalizedPerturbation(corners.at(v).actuator, corners[v].delay_s, nominal, nominal_delay_s, w);
}

double CornerPerturbations::Envelope(double w) const {
  double r = 0.0;
  for (std::size_t v = 0; v < corners.size(); ++v) r = std::max(r, At(v, w));
  return r;
}

CornerPerturbations MakeCornerPerturbations(const model::LoopDescription& loop) {
  CornerPerturbations c;
  c.nominal = loop.ActuatorAt();
  c.nominal_delay_s = loop.DelayAt();
  c.corners = loop.Vertices();
  if (c.corners.empty())
    throw std::invalid_argument(loop.source + ": nothing is uncertain (no uncertain parameters and uncertainty.relative = 0), so there are "
                                              "no perturbations to draw");
  return c;
}

InteriorCheckSummary CheckCornerEnvelopeInterior(const model::LoopDescription& loop, const InteriorCheckOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  const CornerPerturbations corners = MakeCornerPerturbations(loop);
  const model::UncertaintyBox box = loop.Box();
  std::mt19937_64 generator(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // The plants first (one evaluation of the loop per sample), then the grid.
  std::vector<model::ParameterValues> points;
  std::vector<std::pair<lti::TransferFunction, double>> plants;
  for (int k = 0; k < options.samples; ++k) {
    model::ParameterValues v;
    for (std::size_t i = 0; i < box.size(); ++i) v[box.names[i]] = box.lower[i] + (box.upper[i] - box.lower[i]) * unit(generator);
    plants.emplace_back(loop.ActuatorPolynomialsAt(v), box.coefficient_box ? corners.nominal_delay_s : loop.DelayAt(v));
    points.push_back(std::move(v));
  }
  InteriorCheckSummary s;
  s.samples = options.samples;
  s.seed = options.seed;
  const std::vector<double> grid = options.FrequenciesHz();
  s.frequencies = static_cast<int>(grid.size());
  for (double f : grid) {
    const double w = lti::kTwoPi * f;
    const double r = corners.Envelope(w);
    double worst = 0.0;
    std::size_t at = 0;
    for (std::size_t k = 0; k < plants.size(); ++k) {
      const double p = NormalizedPerturbation(plants[k].first, plants[k].second, corners.nominal, corners.nominal_delay_s, w);
      if (p > worst) {
        worst = p;
        at = k;
      }
    }
    if (worst > r * (1.0 + options.relative_tolerance)) {
      EnvelopeExcess e;
      e.frequency_hz = f;
      e.envelope = r;
      e.interior = worst;
      e.excess = worst - r;
      e.relative_excess = r > 0.0 ? worst / r - 1.0 : std::numeric_limits<double>::infinity();
      e.parameters = points[at];
      if (e.relative_excess > s.max_relative_excess) {
        s.max_relative_excess = e.relative_excess;
        s.max_relative_excess_frequency_hz = f;
      }
      s.exceedances.push_back(e);
    }
  }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace rths::uncertainty
