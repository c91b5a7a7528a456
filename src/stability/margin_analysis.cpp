#include "stability/margin_analysis.hpp"

#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>

#include <fmt/format.h>

#include "model/interface_receptance.hpp"
#include "model/rths_loop.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_curve.hpp"
#include "stability/progress_bar.hpp"
#include "uncertainty/box_envelope.hpp"
#include "uncertainty/weight_fit.hpp"
#include "uncertainty/weight_spec.hpp"
#include "lti/constants.hpp"

namespace rths::stability {

namespace {

using lti::kTwoPi;

std::string Fixed(double x, const char* format = "{:.4f}") { return std::isfinite(x) ? fmt::format(format, x) : std::string("-"); }

template <class MarginOf>
VertexMargin SmallestOverVertices(const std::vector<model::LoopVertex>& vertices, double scale_max, MarginOf&& margin_of) {
  VertexMargin v;
  v.scale = scale_max;
  v.vertices = static_cast<int>(vertices.size());
  for (const auto& vertex : vertices) {
    const ScaleMargin m = margin_of(vertex);
    if (m.scale < v.scale || (m.status == MarginStatus::kUnstableAtZero && v.scale > 0.0)) {
      v.scale = m.scale;
      v.limited = true;
      v.crossing_frequency_hz = m.crossing_frequency_hz;
      v.worst_parameters = vertex.parameters;
    }
  }
  return v;
}

}  // namespace

ParametricLoopFamily LoopBoxFamily(const model::LoopDescription& loop, std::function<DelayedAffineLoop(const model::ParameterValues&)> at) {
  const model::UncertaintyBox box = loop.Box();
  ParametricLoopFamily f;
  f.names = box.names;
  f.lower = box.lower;
  f.upper = box.upper;
  f.nominal = box.nominal;
  f.degrees = box.degrees;
  const std::vector<std::string> names = box.names;
  f.loop_at = [names, at](const std::vector<double>& q) {
    model::ParameterValues v;
    for (std::size_t i = 0; i < names.size(); ++i) v[names[i]] = q[i];
    return at(v);
  };
  return f;
}

ParametricLoopFamily MakeSdofFamily(const model::LoopDescription& loop, const model::Structure& structure, model::SpecimenTerm term,
                                    const std::optional<lti::TransferFunction>& compensator) {
  const bool coefficient_box = loop.Box().coefficient_box;
  return LoopBoxFamily(loop, [&loop, structure, term, compensator, coefficient_box](const model::ParameterValues& v) {
    return MakeSdofLoop(loop.ActuatorPolynomialsAt(v), coefficient_box ? loop.actuator.delay_s : loop.DelayAt(v), structure, term, compensator);
  });
}

ParametricLoopFamily MakeMdofFamily(const model::LoopDescription& loop, const lti::TransferFunction& receptance,
                                    const std::optional<lti::TransferFunction>& compensator) {
  const bool coefficient_box = loop.Box().coefficient_box;
  const lti::Polynomial z_nominal = loop.ImpedanceAt();
  return LoopBoxFamily(loop, [&loop, receptance, compensator, coefficient_box, z_nominal](const model::ParameterValues& v) {
    return MakeMdofLoop(loop.ActuatorPolynomialsAt(v), coefficient_box ? loop.actuator.delay_s : loop.DelayAt(v), receptance,
                        coefficient_box ? z_nominal : loop.ImpedanceAt(v), compensator);
  });
}

void MarginOptions::Validate() const {
  if (natural_frequencies_hz.empty()) throw std::invalid_argument("MarginOptions::natural_frequencies_hz is empty: give at least one fn");
  for (double fn : natural_frequencies_hz)
    if (!std::isfinite(fn) || !(fn > 0.0)) throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", fn));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("damping ratio = {:g}: must be in (0, 1)", damping_ratio));
  if (!(std::isfinite(mdof_scale_max) && mdof_scale_max > 0.0))
    throw std::invalid_argument(fmt::format("MarginOptions::mdof_scale_max = {:g} must be finite and > 0", mdof_scale_max));
  robust.Validate();
  scale.Validate();
  parametric_exact.Validate();
}

ParametricLoopFamily ActuatorFamily(const model::LoopDescription& loop) {
  const bool coefficient_box = loop.Box().coefficient_box;
  return LoopBoxFamily(loop, [&loop, coefficient_box](const model::ParameterValues& v) {
    const lti::TransferFunction g = loop.ActuatorPolynomialsAt(v);
    DelayedAffineLoop l;
    l.a = g.den();
    l.b_delayed = g.num();
    l.delay_s = coefficient_box ? loop.actuator.delay_s : loop.DelayAt(v);
    return l;
  });
}

uncertainty::Weight LoopBoxEnvelopeWeight(const model::LoopDescription& loop, const uncertainty::BoxEnvelopeOptions& options) {
  options.Validate();
  if (loop.Box().size() == 0)
    throw std::invalid_argument(loop.source + ": the box envelope needs uncertain parameters (a range, relative or sigma) or a coefficient box");
  std::string why;
  const auto envelope = ActuatorBoxEnvelope::Build(ActuatorFamily(loop), &why);
  if (!envelope)
    throw std::invalid_argument(loop.source + ": --weight box-envelope: " + why +
                                " (use --weight envelope, the corners' envelope, which does not cover the box and says so)");
  // Each frequency's bound is a branch and bound: kept once computed (fits and margins ask for the
  // same frequencies again), behind a lock, since margins evaluate weights in threads.
  struct Memo {
    explicit Memo(ActuatorBoxEnvelope e) : envelope(std::move(e)) {}
    ActuatorBoxEnvelope envelope;
    std::mutex lock;
    std::map<double, double> upper;
  };
  auto memo = std::make_shared<Memo>(*envelope);
  return uncertainty::Weight("box-envelope",
                             [memo, options](double w) {
                               {
                                 const std::lock_guard<std::mutex> guard(memo->lock);
                                 const auto it = memo->upper.find(w);
                                 if (it != memo->upper.end()) return it->second;
                               }
                               const double u = memo->envelope.At(w, options).upper;
                               const std::lock_guard<std::mutex> guard(memo->lock);
                               memo->upper.emplace(w, u);
                               return u;
                             })
      .WithCoverage(true, fmt::format("the whole box of its parameters (vertices, edges and interior): certified upper bound of "
                                      "max |G e^(-s tau)/(G0 e^(-s tau0)) - 1| by branch and bound (relative tolerance {:g})",
                                      options.relative_tolerance));
}

uncertainty::Weight MakeLoopWeight(const std::string& spec, const model::LoopDescription& loop, const uncertainty::PaperWeightOptions& paper) {
  const lti::TransferFunction g = loop.ActuatorAt();
  if (spec == "paper") return uncertainty::PaperWeight(g.Poles(), paper);
  if (spec == "envelope") {
    const auto vertices = loop.Vertices();
    if (vertices.empty())
      throw std::invalid_argument(loop.source + ": --weight envelope needs uncertain parameters (a range, relative or sigma) or a "
                                                "coefficient box; this loop has none");
    std::vector<lti::TransferFunction> plants;
    std::vector<double> delays;
    for (const auto& v : vertices) {
      plants.push_back(v.actuator);
      delays.push_back(v.delay_s - loop.actuator.delay_s);
    }
    return uncertainty::PlantEnvelopeWeight(plants, g, "envelope", delays);
  }
  if (spec == "box-envelope") {
    const model::UncertaintyBox box = loop.Box();
    if (box.size() == 0)
      throw std::invalid_argument(loop.source + ": --weight box-envelope needs uncertain parameters (a range, relative or sigma) or a "
                                                "coefficient box; this loop has none");
    // One branch and bound for every box, the Eq. 13 box of a3..a0 included, so that one rig
    // written any way gets one envelope.
    return LoopBoxEnvelopeWeight(loop);
  }
  if (uncertainty::FittedWeightOrder(spec)) return ChooseLoopWeight(spec, loop, paper).weight;
  throw std::invalid_argument("weight '" + spec + "' for a loop file: must be paper, envelope, box-envelope or fitted:N (N = 1..4)");
}

uncertainty::WeightChoice ChooseLoopWeight(const std::string& spec, const model::LoopDescription& loop, const uncertainty::PaperWeightOptions& paper) {
  const auto order = uncertainty::FittedWeightOrder(spec);
  if (!order) return {MakeLoopWeight(spec, loop, paper), std::nullopt, 0.0};
  // Ipopt's fit (orders 1..N chained, as `rths weight --loop` runs it) to the true envelope of
  // the box; its coverage is certified against that envelope on the dense grid.
  if (loop.Box().size() == 0)
    throw std::invalid_argument(loop.source + ": --weight " + spec + " is fitted to the true envelope of the uncertainty box, and this loop has "
                                              "no uncertain parameters (a range, relative or sigma) or coefficient box");
  const auto start = std::chrono::steady_clock::now();
  const uncertainty::Weight target = MakeLoopWeight("box-envelope", loop, paper);
  uncertainty::WeightChoice c = uncertainty::FitEnvelopeWeights(target, *order).back();
  c.fit_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return c;
}

MarginCurve ComputeMarginCurve(const model::LoopDescription& loop, model::SpecimenTerm term, const uncertainty::Weight& weight,
                               const std::optional<lti::TransferFunction>& compensator, const std::string& compensator_name,
                               const MarginOptions& options) {
  options.Validate();
  if (loop.is_mdof()) throw std::invalid_argument(loop.source + ": an MDOF loop has no SDOF margin curve (use its specimen scale margin)");
  const auto start = std::chrono::steady_clock::now();
  MarginCurve c;
  c.term = term;
  c.weight = weight.name();
  c.weight_covers_box = weight.covers_box();
  c.weight_coverage = weight.coverage();
  c.compensator = compensator_name;
  c.delay_s = loop.actuator.delay_s;
  const double xi = loop.damping_ratio.value_or(options.damping_ratio);
  const lti::TransferFunction g = loop.ActuatorAt();
  const std::vector<model::LoopVertex> vertices = options.compute_parametric ? loop.Vertices() : std::vector<model::LoopVertex>{};
  const EngineChoice engine = ChooseEngine(loop);
  const bool uncertain = options.compute_robust_parametric && loop.Box().size() > 0;
  const std::size_t n = options.natural_frequencies_hz.size();
  detail::ProgressBar bar(model::to_string(term) + " margins", n, options.progress && n >= kMarginCurveProgressPoints);
  for (double fn : options.natural_frequencies_hz) {
    bar.Update(c.points.size());
    const model::Structure structure{fn, xi};
    MarginPoint p;
    p.fn_hz = fn;
    const DelayedAffineLoop l = MakeSdofLoop(g, c.delay_s, structure, term, compensator);
    p.nominal = ComputeScaleMargin(l, options.scale);
    if (options.compute_robust) {
      RobustMarginOptions r = options.robust;
      p.robust = ComputeRobustScaleMargin(
          l, weight, {{structure.omega_n(), xi, r.mode_band_low_factor, r.mode_band_high_factor}}, r, options.scale, &p.nominal);
    }
    if (options.compute_parametric && !vertices.empty())
      p.vertex_bound = SmallestOverVertices(vertices, options.scale.scale_max, [&](const model::LoopVertex& v) {
        return ComputeScaleMargin(MakeSdofLoop(v.actuator, v.delay_s, structure, term, compensator), options.scale);
      });
    // The Edge Theorem is exact on the Eq. 1 family over its coefficient box, and only there.
    if (options.compute_parametric && engine.exact_box_margin() && options.scale.scale_max == 1.0)
      p.parametric_exact = ComputeParametricMargin(model::RthsLoop(structure, term, engine.eq1_box->nominal(), compensator), *engine.eq1_box,
                                                   options.parametric_exact);
    if (options.compute_robust_parametric && uncertain)
      p.robust_parametric = ComputeRobustScaleBound(MakeSdofFamily(loop, structure, term, compensator), options.scale, options.robust_bounds);
    c.points.push_back(p);
  }
  bar.Update(n);
  c.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return c;
}

std::string MarginCurve::BriefReport() const {
  double lo = 1.0, hi = 0.0;
  for (const auto& p : points) {
    lo = std::min(lo, p.nominal.scale);
    hi = std::max(hi, p.nominal.scale);
  }
  return fmt::format("{} margin, weight {}, compensator {}, transport delay {:g} s: {} natural frequencies, nominal ratio {:.4f} to {:.4f}, {:.3f} s",
                     model::to_string(term), weight, compensator, delay_s, points.size(), lo, hi, solve_time_s);
}

std::string MarginCurve::FullReport() const {
  std::string out = BriefReport() + "\n";
  out += fmt::format("weight {} covers the box: {} ({})\n", weight, weight_covers_box ? "yes" : "NO", weight_coverage);
  out += fmt::format("{:>9}  {:>8}  {:>14}  {:>16}  {:>12}  {:>13}  {:>12}  {:>12}\n", "fn [Hz]", "nominal", "robust(" + weight + ")",
                     "parametric_exact", "vertex_bound", "critical [Hz]", "certified_lo", "box_upper");
  for (const auto& p : points) {
    const std::string r = p.robust ? Fixed(p.robust->ratio) : "-";
    const std::string e = p.parametric_exact ? Fixed(p.parametric_exact->ratio) : "-";
    const std::string x = p.vertex_bound ? Fixed(p.vertex_bound->scale) : "-";
    // A margin of 1 has no critical frequency: "—" (one column wide but three bytes, padded by hand).
    const std::string c = !p.robust                     ? "-"
                          : NothingFails(p.robust->ratio) ? "            —"
                                                          : Fixed(p.robust->critical_frequency_hz, "{:.3f}");
    const std::string lo = p.robust_parametric ? Fixed(p.robust_parametric->lower_bound) + (IsCertified(*p.robust_parametric) ? "" : "?") : "-";
    const std::string hi = p.robust_parametric ? Fixed(p.robust_parametric->upper_bound) : "-";
    out += fmt::format("{:>9.3f}  {:>8.4f}  {:>14}  {:>16}  {:>12}  {:>13}  {:>12}  {:>12}\n", p.fn_hz, p.nominal.scale, r, e, x, c, lo, hi);
  }
  return out;
}

MdofLoopSummary ComputeMdofLoop(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                const std::string& compensator_name, const MarginOptions& options) {
  options.Validate();
  if (!loop.is_mdof()) throw std::invalid_argument(loop.source + ": not an MDOF loop (structure.mass, damping, stiffness)");
  const auto start = std::chrono::steady_clock::now();
  MdofLoopSummary s;
  s.compensator = compensator_name;
  s.delay_s = loop.actuator.delay_s;
  s.dofs = static_cast<int>(loop.mdof->dofs());
  // The numerical substructure is the structure minus the nominal specimen, at every corner.
  const lti::Polynomial z_nominal = loop.ImpedanceAt();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, z_nominal);
  ScaleMarginOptions so = options.scale;
  so.scale_max = options.mdof_scale_max;
  const DelayedAffineLoop l = MakeMdofLoop(loop.ActuatorAt(), s.delay_s, h, z_nominal, compensator);
  s.specimen_scale = ComputeScaleMargin(l, so);
  s.stable = s.specimen_scale.status != MarginStatus::kUnstableAtZero && !(s.specimen_scale.limited && s.specimen_scale.scale <= 1.0);
  s.delay = ComputeDelayMargin(l, 1.0, options.scale);
  if (options.compute_parametric) {
    const auto vertices = loop.Vertices();
    if (!vertices.empty())
      s.vertex_bound = SmallestOverVertices(vertices, so.scale_max, [&](const model::LoopVertex& v) {
        return ComputeScaleMargin(MakeMdofLoop(v.actuator, v.delay_s, h, v.impedance, compensator), so);
      });
  }
  if (options.compute_parametric && options.compute_robust_parametric && !loop.Box().names.empty()) {
    const ParametricLoopFamily family = MakeMdofFamily(loop, h, compensator);
    s.robust_scale = ComputeRobustScaleBound(family, so, options.robust_bounds);
    if (options.compute_robust_delay) s.robust_delay = ComputeRobustDelayBound(family, 1.0, options.scale, options.robust_bounds);
  }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

std::string MdofLoopSummary::BriefReport() const {
  return fmt::format("MDOF loop ({} DOF), compensator {}, transport delay {:g} s: {} at lambda = 1, {:.3f} s", dofs, compensator, delay_s,
                     stable ? "stable" : "UNSTABLE", solve_time_s);
}

std::string MdofLoopSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  out += fmt::format("  specimen_scale_margin  {}{}\n", Fixed(specimen_scale.scale),
                     specimen_scale.limited ? fmt::format("  (roots cross at {:.3f} Hz)", specimen_scale.crossing_frequency_hz)
                                            : "  (nothing destabilises below this scale)");
  if (delay.stable)
    out += fmt::format("  delay_margin_s         {}{}\n", std::isfinite(delay.delay_margin_s) ? fmt::format("{:.6f}", delay.delay_margin_s) : "inf",
                       std::isfinite(delay.delay_margin_s) ? fmt::format("  (gain crossover {:.3f} Hz, phase margin {:.2f} deg)", delay.frequency_hz,
                                                                         delay.phase_margin_deg)
                                                           : "  (|L| < 1 at every frequency)");
  else
    out += "  delay_margin_s         -  (unstable at lambda = 1)\n";
  if (vertex_bound)
    out += fmt::format("  vertex bound           {}  over {} corners: {}\n", Fixed(vertex_bound->scale), vertex_bound->vertices, vertex_bound->method);
  if (robust_scale) out += "  specimen_scale_margin " + robust_scale->FullReport();
  if (robust_delay) out += "  delay_margin_s " + robust_delay->FullReport();
  return out;
}

}  // namespace rths::stability
