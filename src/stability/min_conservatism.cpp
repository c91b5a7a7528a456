#include "stability/min_conservatism.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::stability {

namespace {

double Conservatism(double robust, double parametric) {
  return parametric > 0.0 ? 1.0 - robust / parametric : 0.0;
}

}  // namespace

void MinConservatismOptions::Validate() const {
  if (natural_frequencies_hz.empty())
    throw std::invalid_argument("MinConservatismOptions::natural_frequencies_hz is empty: give at least one fn");
  for (double fn : natural_frequencies_hz)
    if (!std::isfinite(fn) || !(fn > 0.0))
      throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", fn));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("MinConservatismOptions::damping_ratio = {:g} must be in (0, 1)", damping_ratio));
  robust.Validate();
  parametric.Validate();
}

MinConservatismSummary ComputeMinConservatismMargin(const model::ServoModel& servo, model::SpecimenTerm term,
                                                    const model::ParameterBox& box,
                                                    const std::vector<uncertainty::WeightFitSummary>& fits,
                                                    const std::optional<lti::TransferFunction>& compensator,
                                                    const MinConservatismOptions& options) {
  options.Validate();
  if (fits.empty()) throw std::invalid_argument("ComputeMinConservatismMargin: no fitted weights given (fits is empty)");
  const auto start = std::chrono::steady_clock::now();
  MinConservatismSummary s;
  s.term = term;
  s.servo = servo.coefficients();
  s.relative_half_width = box.relative_half_width();
  s.damping_ratio = options.damping_ratio;
  s.fits = fits;
  const uncertainty::Weight paper = uncertainty::PaperWeight(box.nominal(), options.paper);
  const auto& f0 = fits.front();
  s.paper_figures = uncertainty::EvaluateWeight(paper, box, f0.band_low_hz, f0.band_high_hz, f0.coverage_low_hz,
                                                f0.coverage_high_hz);
  const uncertainty::Weight envelope = uncertainty::VertexEnvelopeWeight(box);
  std::vector<uncertainty::Weight> weights;
  for (const auto& f : fits) weights.push_back(f.weight());
  for (double fn : options.natural_frequencies_hz) {
    const model::RthsLoop loop({fn, options.damping_ratio}, term, servo, compensator);
    MinConservatismPoint p;
    p.fn_hz = fn;
    p.parametric = ComputeParametricMargin(loop, box, options.parametric);
    p.paper = ComputeRobustMargin(loop, paper, options.robust);
    p.paper_conservatism = Conservatism(p.paper.ratio, p.parametric.ratio);
    p.envelope = ComputeRobustMargin(loop, envelope, options.robust);
    p.envelope_conservatism = Conservatism(p.envelope.ratio, p.parametric.ratio);
    p.best_ratio = p.paper.ratio;
    p.best_conservatism = p.paper_conservatism;
    double best = -1.0;
    for (std::size_t k = 0; k < fits.size(); ++k) {
      FittedWeightMargin m;
      m.order = fits[k].order;
      m.certified = fits[k].certified;
      m.robust = ComputeRobustMargin(loop, weights[k], options.robust);
      m.conservatism = Conservatism(m.robust.ratio, p.parametric.ratio);
      if (m.certified && m.robust.ratio > best) {
        best = m.robust.ratio;
        p.best_order = m.order;
        p.best_ratio = m.robust.ratio;
        p.best_conservatism = m.conservatism;
      }
      p.fitted.push_back(m);
    }
    s.points.push_back(p);
  }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string MinConservatismSummary::BriefReport() const {
  double paper_lo = 1.0, paper_hi = 0.0, best_lo = 1.0, best_hi = 0.0;
  for (const auto& p : points) {
    paper_lo = std::min(paper_lo, p.paper_conservatism);
    paper_hi = std::max(paper_hi, p.paper_conservatism);
    best_lo = std::min(best_lo, p.best_conservatism);
    best_hi = std::max(best_hi, p.best_conservatism);
  }
  return fmt::format("{} minimum-conservatism margin: {} natural frequencies, {} fitted weights; conservatism "
                     "paper {:.4f} to {:.4f}, best fitted {:.4f} to {:.4f}; {:.3f} s",
                     model::to_string(term), points.size(), fits.size(), paper_lo, paper_hi, best_lo, best_hi, solve_time_s);
}

std::string MinConservatismSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  out += fmt::format("{:>9}  {:>10}  {:>8}", "fn [Hz]", "parametric", "paper");
  for (const auto& f : fits) out += fmt::format("  {:>9}", fmt::format("fitted:{}", f.order));
  out += fmt::format("  {:>8}  {:>5}  {:>12}  {:>11}  {:>15}\n", "envelope", "best", "cons(paper)", "cons(best)", "cons(envelope)");
  for (const auto& p : points) {
    out += fmt::format("{:>9.3f}  {:>10.4f}  {:>8.4f}", p.fn_hz, p.parametric.ratio, p.paper.ratio);
    for (const auto& m : p.fitted) out += fmt::format("  {:>9.4f}", m.robust.ratio);
    out += fmt::format("  {:>8.4f}  {:>5}  {:>12.4f}  {:>11.4f}  {:>15.4f}\n", p.envelope.ratio, p.best_order, p.paper_conservatism,
                       p.best_conservatism, p.envelope_conservatism);
  }
  return out;
}

}  // namespace rths::stability
