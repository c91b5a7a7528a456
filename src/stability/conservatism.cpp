#include "stability/conservatism.hpp"

#include <chrono>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::stability {

ConservatismWeights ChooseConservatismWeights(const model::LoopDescription& loop, const std::vector<int>& orders) {
  ConservatismWeights w;
  w.specs = {"paper", "box-envelope"};
  for (int order : orders) w.specs.push_back(fmt::format("fitted:{}", order));
  for (const auto& spec : w.specs) w.choices.push_back(ChooseLoopWeight(spec, loop));
  return w;
}

std::vector<ConservatismSummary> ComputeConservatism(const model::LoopDescription& loop, const std::vector<model::SpecimenTerm>& terms,
                                                     const ConservatismWeights& weights,
                                                     const std::optional<lti::TransferFunction>& compensator,
                                                     const std::string& compensator_name, const MarginOptions& options) {
  if (loop.is_mdof())
    throw std::invalid_argument(loop.source + ": the conservatism of weights is compared on the ratio margin of an SDOF loop; an MDOF loop's "
                                "certified bounds are in `rths margin --loop`");
  if (weights.choices.size() < 2 || weights.choices.size() != weights.specs.size())
    throw std::invalid_argument("ComputeConservatism: the weights must start with paper and box-envelope");
  std::vector<ConservatismSummary> out;
  for (auto term : terms) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<MarginCurve> curves;
    for (std::size_t w = 0; w < weights.choices.size(); ++w) {
      MarginOptions o = options;
      o.compute_parametric = w == 0;  // the reference and the corners, once per term
      o.compute_robust_parametric = w == 0;
      curves.push_back(ComputeMarginCurve(loop, term, weights.choices[w].weight, compensator, compensator_name, o));
    }
    ConservatismSummary s;
    s.term = term;
    for (std::size_t i = 0; i < options.natural_frequencies_hz.size(); ++i) {
      ConservatismPoint p;
      p.fn_hz = options.natural_frequencies_hz[i];
      p.reference = *curves[0].points[i].robust_parametric;
      p.vertex_bound = curves[0].points[i].vertex_bound;
      const bool certified = IsCertified(p.reference);
      const double lo = p.reference.lower_bound, up = p.reference.upper_bound;
      for (std::size_t w = 0; w < weights.choices.size(); ++w) {
        const uncertainty::WeightChoice& c = weights.choices[w];
        WeightMargin m;
        m.weight = weights.specs[w];
        m.order = c.fit ? c.fit->order : 0;
        m.robust = *curves[w].points[i].robust;
        m.covers_box = c.weight.covers_box() && (!c.fit || c.fit->certified);
        m.coverage = c.weight.coverage();
        if (c.fit) m.mean_gap_db = c.fit->figures.mean_gap_db;
        if (certified && up > 0.0) m.conservatism = 1.0 - m.robust.ratio / up;
        if (certified && lo > 0.0) m.conservatism_at_most = 1.0 - m.robust.ratio / lo;
        if (w == 0) p.paper = m;
        else if (w == 1) p.envelope = m;
        else p.fitted.push_back(m);
        // The envelope is the floor of the disk model, not a weight a lab would fit.
        if (w != 1 && m.covers_box && m.robust.ratio > p.best_ratio) {
          p.best_ratio = m.robust.ratio;
          p.best_weight = w == 0 ? "paper" : "fitted";
          p.best_order = m.order;
          p.best_conservatism = m.conservatism;
          p.best_conservatism_at_most = m.conservatism_at_most;
        }
      }
      s.points.push_back(p);
    }
    s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.push_back(s);
  }
  return out;
}

}  // namespace rths::stability
