#include "stability/margin_curve.hpp"
#include "stability/progress_bar.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "stability/scale_margins.hpp"

namespace rths::stability {

ParametricLoopFamily MakeCoefficientBoxFamily(const model::RthsLoop& loop, const model::ParameterBox& box) {
  ParametricLoopFamily f;
  f.names = {"a3", "a2", "a1", "a0"};
  const auto& nominal = box.nominal().coefficients();
  for (int k = 0; k < 4; ++k) {
    f.nominal.push_back(nominal[k]);
    f.lower.push_back(box.Lower(k));
    f.upper.push_back(box.Upper(k));
    f.degrees.push_back(1);
  }
  const model::Structure structure = loop.structure();
  const model::SpecimenTerm term = loop.term();
  const std::optional<lti::TransferFunction> compensator = loop.compensator();
  f.loop_at = [structure, term, compensator](const std::vector<double>& a) {
    const lti::TransferFunction g(lti::Polynomial{a[3]}, lti::Polynomial{a[3], a[2], a[1], a[0], 1.0});
    return MakeSdofLoop(g, 0.0, structure, term, compensator);
  };
  return f;
}

void Eq1MarginCurveOptions::Validate() const {
  if (natural_frequencies_hz.empty()) throw std::invalid_argument("Eq1MarginCurveOptions::natural_frequencies_hz is empty: give at least one fn");
  for (double fn : natural_frequencies_hz)
    if (!std::isfinite(fn) || !(fn > 0.0))
      throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", fn));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("damping ratio = {:g}: must be in (0, 1)", damping_ratio));
  robust.Validate();
  parametric.Validate();
}

Eq1MarginCurve ComputeEq1MarginCurve(const model::ServoModel& servo, model::SpecimenTerm term, const model::ParameterBox& box,
                                     const uncertainty::Weight& weight, const std::optional<lti::TransferFunction>& compensator,
                                     const std::string& compensator_name, const Eq1MarginCurveOptions& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  Eq1MarginCurve s;
  s.term = term;
  s.servo = servo.coefficients();
  s.relative_half_width = box.relative_half_width();
  s.damping_ratio = options.damping_ratio;
  s.weight = weight.name();
  s.weight_covers_box = weight.covers_box();
  s.weight_coverage = weight.coverage();
  s.compensator = compensator_name;
  const std::size_t n = options.natural_frequencies_hz.size();
  detail::ProgressBar bar(model::to_string(term) + " margins", n, options.progress && n >= kMarginCurveProgressPoints);
  for (double fn : options.natural_frequencies_hz) {
    bar.Update(s.points.size());
    const model::RthsLoop loop({fn, options.damping_ratio}, term, servo, compensator);
    Eq1MarginPoint p;
    p.fn_hz = fn;
    p.nominal = ComputeNominalMargin(loop.Affine());
    if (options.compute_robust) p.robust = ComputeRobustMargin(loop, weight, options.robust);
    if (options.compute_parametric) p.parametric = ComputeParametricMargin(loop, box, options.parametric);
    if (options.compute_robust_parametric) p.robust_parametric = ComputeRobustScaleBound(MakeCoefficientBoxFamily(loop, box), {}, options.robust_bounds);
    s.points.push_back(p);
  }
  bar.Update(n);
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string Eq1MarginCurve::BriefReport() const {
  double lo = 1.0, hi = 0.0;
  for (const auto& p : points) {
    lo = std::min(lo, p.nominal.ratio);
    hi = std::max(hi, p.nominal.ratio);
  }
  return fmt::format("{} margin, weight {}, compensator {}: {} natural frequencies, nominal ratio {:.4f} to {:.4f}, {:.3f} s",
                     model::to_string(term), weight, compensator, points.size(), lo, hi, solve_time_s);
}

std::string Eq1MarginCurve::FullReport() const {
  std::string out = BriefReport() + "\n";
  out += fmt::format("weight {} covers the box: {} ({})\n", weight, weight_covers_box ? "yes" : "NO", weight_coverage);
  out += fmt::format("{:>9}  {:>8}  {:>14}  {:>16}  {:>13}\n", "fn [Hz]", "nominal", "robust(" + weight + ")", "parametric_exact",
                     "critical [Hz]");
  for (const auto& p : points) {
    const std::string r = p.robust ? fmt::format("{:.4f}", p.robust->ratio) : "-";
    const std::string x = p.parametric ? fmt::format("{:.4f}", p.parametric->ratio) : "-";
    // "—" is one column wide but three bytes: pad it by hand.
    const std::string c = !p.robust ? "-" : NothingFails(p.robust->ratio) ? "            —" : fmt::format("{:>13.3f}", p.robust->critical_frequency_hz);
    out += fmt::format("{:>9.3f}  {:>8.4f}  {:>14}  {:>16}  {:>13}\n", p.fn_hz, p.nominal.ratio, r, x, c);
  }
  return out;
}

}  // namespace rths::stability
