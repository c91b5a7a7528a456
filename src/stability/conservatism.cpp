#include "stability/conservatism.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>


namespace rths::stability {

std::string to_string(FitBand band) { return band == FitBand::kAuto ? "auto" : "uniform"; }

FitBand ParseFitBand(const std::string& text) {
  if (text == "uniform") return FitBand::kUniform;
  if (text == "auto") return FitBand::kAuto;
  throw std::invalid_argument("fit band '" + text + "': must be uniform or auto");
}

void ConservatismOptions::Validate() const {
  if (terms.empty()) throw std::invalid_argument("ConservatismOptions::terms is empty: give at least one specimen term");
  for (std::size_t i = 0; i < terms.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (terms[i] == terms[j]) throw std::invalid_argument("ConservatismOptions::terms lists " + model::to_string(terms[i]) + " twice");
  if (orders.empty()) throw std::invalid_argument("ConservatismOptions::orders is empty: give at least one order in 1..4");
  for (std::size_t k = 0; k < orders.size(); ++k) {
    if (orders[k] < 1 || orders[k] > 4) throw std::invalid_argument(fmt::format("ConservatismOptions::orders: order {} must be in 1..4", orders[k]));
    if (k > 0 && orders[k] <= orders[k - 1])
      throw std::invalid_argument(fmt::format("ConservatismOptions::orders must increase: {} after {}", orders[k], orders[k - 1]));
  }
  margins.Validate();
  uncertainty::WeightFitOptions f = fit;
  f.order = orders.front();
  f.Validate();
  if (!std::isfinite(auto_band_factor) || !(auto_band_factor > 1.0))
    throw std::invalid_argument(fmt::format("ConservatismOptions::auto_band_factor = {:g} must be > 1", auto_band_factor));
  if (!std::isfinite(auto_band_step_decades) || !(auto_band_step_decades > 0.0))
    throw std::invalid_argument(fmt::format("ConservatismOptions::auto_band_step_decades = {:g} must be > 0", auto_band_step_decades));
}

namespace {

// The margins are found to about 1e-6 in the ratio (the tolerances of scale_margins.cpp): an
// auto-band fit "beats" the uniform one only by more than that.
constexpr double kRatioResolution = 1e-6;

/// The fitted weights of `orders` out of the chain 1..max(orders) (so that fitted:N is the same
/// weight whichever other orders are asked for, and the same as `rths margin --weight fitted:N`).
std::vector<uncertainty::WeightChoice> FittedChoices(const uncertainty::Weight& target, const std::vector<int>& orders,
                                                     const uncertainty::WeightFitOptions& fit) {
  const auto chain = uncertainty::FitEnvelopeWeights(target, orders.back(), fit);
  std::vector<uncertainty::WeightChoice> out;
  for (int order : orders) out.push_back(chain[static_cast<std::size_t>(order - 1)]);
  return out;
}

}  // namespace

ConservatismWeights ChooseConservatismWeights(const model::LoopDescription& loop, const std::vector<int>& orders,
                                              const uncertainty::WeightFitOptions& fit) {
  if (orders.empty()) throw std::invalid_argument("ChooseConservatismWeights: no orders");
  ConservatismWeights w;
  const auto start = std::chrono::steady_clock::now();
  const uncertainty::WeightChoice envelope = ChooseLoopWeight("box-envelope", loop);
  const uncertainty::Weight target = envelope.weight;
  // The fits first: they refuse an envelope that is unbounded somewhere (a box that holds plants
  // with a pole on the imaginary axis) at the first grid point where it is, before the paper
  // weight's dense check evaluates the envelope everywhere. The envelope keeps each frequency's
  // bound, so the order changes no number.
  const auto fitted = FittedChoices(target, orders, fit);
  // The paper's weight covers the box where it covers the true envelope on the fits' dense grid,
  // the same check as a fit's certification.
  uncertainty::Weight paper = MakeLoopWeight("paper", loop);
  const int ppd = fit.constraint_points_per_decade * fit.certification_factor;
  w.paper_figures = uncertainty::EvaluateWeight(paper, [target](double x) { return target.Magnitude(x); }, fit.band_low_hz, fit.band_high_hz,
                                                fit.coverage_low_hz, fit.coverage_high_hz, ppd, ppd);
  const bool paper_covers = w.paper_figures.max_coverage_ratio <= 1.0;
  paper = paper.WithCoverage(paper_covers, fmt::format("{} the true envelope of the box on the dense grid (max r/|W| = {:.4f})",
                                                       paper_covers ? "covers" : "does NOT cover", w.paper_figures.max_coverage_ratio));
  w.specs = {"paper", "box-envelope"};
  w.choices = {{paper, std::nullopt, 0.0}, envelope};
  for (std::size_t k = 0; k < orders.size(); ++k) {
    w.specs.push_back(fmt::format("fitted:{}", orders[k]));
    w.choices.push_back(fitted[k]);
  }
  w.fit_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return w;
}

namespace {

/// One weight's margin at a point, its conservatism against the point's reference.
WeightMargin Margin(const std::string& spec, const uncertainty::WeightChoice& c, const RobustMargin& robust, const ConservatismPoint& p) {
  WeightMargin m;
  m.weight = spec;
  m.order = c.fit ? c.fit->order : 0;
  m.robust = robust;
  m.covers_box = c.weight.covers_box() && (!c.fit || c.fit->certified);
  m.coverage = c.weight.coverage();
  if (c.fit) m.mean_gap_db = c.fit->figures.mean_gap_db;
  if (p.exact) {
    if (p.exact->ratio > 0.0) m.conservatism = m.conservatism_at_most = 1.0 - robust.ratio / p.exact->ratio;
  } else if (IsCertified(p.reference)) {
    // 1 - r/p grows with p: over p in [lower, upper] it is least at the lower bound.
    if (p.reference.lower_bound > 0.0) m.conservatism = 1.0 - robust.ratio / p.reference.lower_bound;
    if (p.reference.upper_bound > 0.0) m.conservatism_at_most = 1.0 - robust.ratio / p.reference.upper_bound;
  }
  return m;
}

void Consider(ConservatismPoint* p, const WeightMargin& m, const std::string& source) {
  if (!m.covers_box || !(m.robust.ratio > p->best_ratio)) return;
  p->best_ratio = m.robust.ratio;
  p->best_weight = source;
  p->best_order = m.order;
  p->best_conservatism = m.conservatism;
  p->best_conservatism_at_most = m.conservatism_at_most;
}

/// The robust margins of `weights` at the points of `o` (robust margins only).
std::vector<MarginCurve> RobustCurves(const model::LoopDescription& loop, model::SpecimenTerm term, const std::vector<uncertainty::WeightChoice>& weights,
                                      const std::optional<lti::TransferFunction>& compensator, const std::string& name, MarginOptions o) {
  o.compute_parametric = false;
  o.compute_robust_parametric = false;
  std::vector<MarginCurve> out;
  for (const auto& w : weights) out.push_back(ComputeMarginCurve(loop, term, w.weight, compensator, name, o));
  return out;
}

void CheckConservatismLoop(const model::LoopDescription& loop, const ConservatismOptions& options) {
  options.Validate();
  if (loop.is_mdof())
    throw std::invalid_argument(loop.source + ": the conservatism of weights is compared on the ratio margin of an SDOF loop; an MDOF loop's "
                                "certified bounds are in `rths margin --loop`");
  if (loop.Box().size() == 0) throw std::invalid_argument(loop.source + ": nothing is uncertain, so there is no weight to compare");
}

/// ComputeConservatism on a checked loop and its weights.
ConservatismResult Compute(const model::LoopDescription& loop, ConservatismWeights given, const std::optional<lti::TransferFunction>& compensator,
                           const std::string& compensator_name, const ConservatismOptions& options) {
  ConservatismResult r;
  r.compensator = compensator_name;
  r.fit_band = options.fit_band;
  r.weights = std::move(given);
  r.fit_runs = 1;
  r.weights_fitted = options.orders.back();
  r.fit_time_s = r.weights.fit_time_s;
  const uncertainty::Weight target = r.weights.choices[1].weight;
  // Auto bands by their rounded log10 centre; std::map keeps references stable as bands are added.
  std::map<long, AutoBandFits> bands;
  auto auto_fits_for = [&](double fc_hz) -> const AutoBandFits& {
    const double step = options.auto_band_step_decades;
    const bool usable = std::isfinite(fc_hz) && fc_hz > 0.0;
    const long key = usable ? std::lround(std::log10(fc_hz) / step)
                            : std::lround(0.5 * std::log10(options.fit.band_low_hz * options.fit.band_high_hz) / step);
    const auto it = bands.find(key);
    if (it != bands.end()) return it->second;
    const double centre = std::pow(10.0, static_cast<double>(key) * step);
    uncertainty::WeightFitOptions o = options.fit;
    o.band_low_hz = std::max(centre / options.auto_band_factor, o.coverage_low_hz);
    o.band_high_hz = std::min(centre * options.auto_band_factor, o.coverage_high_hz);
    const auto t0 = std::chrono::steady_clock::now();
    AutoBandFits b{o.band_low_hz, o.band_high_hz, FittedChoices(target, options.orders, o)};
    ++r.fit_runs;
    r.weights_fitted += options.orders.back();
    r.fit_time_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return bands.emplace(key, std::move(b)).first->second;
  };
  const auto start = std::chrono::steady_clock::now();
  const double fit_time_before = r.fit_time_s;
  const auto& weights = r.weights;
  for (auto term : options.terms) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<MarginCurve> curves;
    for (std::size_t w = 0; w < weights.choices.size(); ++w) {
      MarginOptions o = options.margins;
      o.compute_parametric = w == 0;  // the reference and the corners, once per term
      o.compute_robust_parametric = w == 0;
      curves.push_back(ComputeMarginCurve(loop, term, weights.choices[w].weight, compensator, compensator_name, o));
    }
    ConservatismSummary s;
    s.term = term;
    for (std::size_t i = 0; i < options.margins.natural_frequencies_hz.size(); ++i) {
      ConservatismPoint p;
      p.fn_hz = options.margins.natural_frequencies_hz[i];
      p.reference = *curves[0].points[i].robust_parametric;
      p.vertex_bound = curves[0].points[i].vertex_bound;
      // The margin engine computes the exact box margin exactly where it exists (the Eq. 1 family).
      p.exact = curves[0].points[i].parametric_exact;
      for (std::size_t w = 0; w < weights.choices.size(); ++w) {
        const WeightMargin m = Margin(weights.specs[w], weights.choices[w], *curves[w].points[i].robust, p);
        if (w == 0) p.paper = m;
        else if (w == 1) p.envelope = m;
        else p.fitted.push_back(m);
        // The envelope is the floor of the disk model, not a weight a lab would fit.
        if (w != 1) Consider(&p, m, w == 0 ? "paper" : "fitted");
      }
      s.points.push_back(p);
    }
    if (options.fit_band == FitBand::kAuto) {
      for (auto& p : s.points) {
        const AutoBandFits& b = auto_fits_for(p.envelope.robust.critical_frequency_hz);
        p.auto_band_low_hz = b.band_low_hz;
        p.auto_band_high_hz = b.band_high_hz;
        MarginOptions o = options.margins;
        o.natural_frequencies_hz = {p.fn_hz};
        const auto auto_curves = RobustCurves(loop, term, b.choices, compensator, compensator_name, o);
        double best_uniform = -1.0, best_auto = -1.0;
        for (const auto& m : p.fitted)
          if (m.covers_box) best_uniform = std::max(best_uniform, m.robust.ratio);
        for (std::size_t k = 0; k < b.choices.size(); ++k) {
          const WeightMargin m = Margin(fmt::format("fitted:{}", options.orders[k]), b.choices[k], *auto_curves[k].points[0].robust, p);
          p.fitted_auto.push_back(m);
          if (m.covers_box) best_auto = std::max(best_auto, m.robust.ratio);
          Consider(&p, m, "fitted_auto_band");
        }
        p.auto_beats_uniform = best_auto > best_uniform + kRatioResolution;
        r.points_auto_better += p.auto_beats_uniform ? 1 : 0;
      }
    }
    s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.terms.push_back(s);
  }
  r.exact = std::all_of(r.terms.begin(), r.terms.end(), [](const ConservatismSummary& s) {
    return std::all_of(s.points.begin(), s.points.end(), [](const ConservatismPoint& p) { return p.exact.has_value(); });
  });
  for (auto& [key, b] : bands) r.auto_fits.push_back(std::move(b));
  // The auto-band fits ran inside the loop over the terms.
  r.margin_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - (r.fit_time_s - fit_time_before);
  return r;
}

}  // namespace

ConservatismResult ComputeConservatism(const model::LoopDescription& loop, const std::optional<lti::TransferFunction>& compensator,
                                       const std::string& compensator_name, const ConservatismOptions& options) {
  CheckConservatismLoop(loop, options);
  return Compute(loop, ChooseConservatismWeights(loop, options.orders, options.fit), compensator, compensator_name, options);
}

ConservatismResult ComputeConservatism(const model::LoopDescription& loop, ConservatismWeights given,
                                       const std::optional<lti::TransferFunction>& compensator, const std::string& compensator_name,
                                       const ConservatismOptions& options) {
  CheckConservatismLoop(loop, options);
  if (given.choices.size() != options.orders.size() + 2 || given.specs.size() != given.choices.size())
    throw std::invalid_argument("ComputeConservatism: the weights must be paper, box-envelope and one fit per order");
  return Compute(loop, std::move(given), compensator, compensator_name, options);
}

std::string ConservatismResult::Certification() const {
  std::string reference =
      exact ? "reference: the exact margin over the box (Edge Theorem: the loop is the Eq. 1 family over its Eq. 13 box), conservatism = "
              "conservatism_at_most = 1 - ratio/parametric; the certified bounds (robust_parametric) are given beside it"
            : "reference: the certified lower and upper bounds of the margin over the whole box (branch and bound; the loop is not the "
              "Eq. 1 family, so there is no exact box margin: parametric is null); conservatism = 1 - ratio/lower_bound (at least this), "
              "conservatism_at_most = 1 - ratio/upper_bound";
  return reference +
         "; covers_box (certified, of a fit): box-envelope covers the box by construction (a certified upper bound at every frequency); "
         "a fit and the paper's weight cover it where r/|W| <= 1 on the fit's dense certification grid against that envelope; "
         "box-envelope itself is the floor of the disk model, never a candidate for the minimum";
}

std::string ConservatismResult::FullReport() const {
  std::string text = fmt::format("conservatism, compensator {}: the robust margin of each weight against {}; {} fit run(s), {} weights, "
                                 "fit band {}{}; fits {:.3f} s, margins {:.3f} s\n",
                                 compensator, exact ? "the exact margin over the box" : "the certified bounds of the margin over the box",
                                 fit_runs, weights_fitted, to_string(fit_band),
                                 fit_band == FitBand::kAuto ? fmt::format(" ({} auto band(s), better at {} point(s))", auto_fits.size(), points_auto_better)
                                                            : "",
                                 fit_time_s, margin_time_s);
  for (std::size_t k = 2; k < weights.choices.size(); ++k)
    if (weights.choices[k].fit) text += "  " + weights.choices[k].fit->BriefReport() + "\n";
  for (const auto& s : terms) {
    text += fmt::format("{} minimum-conservatism margin\n{:>9}  {:>22}  {:>15}  {:>15}", model::to_string(s.term), "fn [Hz]",
                        exact ? "exact" : "certified [lo, up]", "paper", "box-envelope");
    for (std::size_t k = 2; k < weights.specs.size(); ++k) text += fmt::format("  {:>15}", weights.specs[k]);
    if (fit_band == FitBand::kAuto)
      for (std::size_t k = 2; k < weights.specs.size(); ++k) text += fmt::format("  {:>15}", "auto:" + weights.specs[k].substr(7));
    text += fmt::format("  {:>12}\n", "min-cons.");
    for (const auto& p : s.points) {
      const std::string reference = p.exact ? fmt::format("{:.4f}", p.exact->ratio)
                                            : fmt::format("[{:.4f}, {:.4f}]{}", p.reference.lower_bound, p.reference.upper_bound,
                                                          IsCertified(p.reference) ? "" : "?");
      text += fmt::format("{:>9.3f}  {:>22}  {:>15.4f}  {:>15.4f}", p.fn_hz, reference, p.paper.robust.ratio, p.envelope.robust.ratio);
      for (const auto& m : p.fitted) text += fmt::format("  {:>15}", fmt::format("{:.4f}{}", m.robust.ratio, m.covers_box ? "" : "*"));
      for (const auto& m : p.fitted_auto) text += fmt::format("  {:>15}", fmt::format("{:.4f}{}", m.robust.ratio, m.covers_box ? "" : "*"));
      text += p.best_ratio < 0.0 ? fmt::format("  {:>12}\n", "-") : fmt::format("  {:>12.4f}\n", p.best_ratio);
    }
  }
  text += exact ? "exact: the margin over the whole box (Edge Theorem)"
                : "certified [lo, up]: the margin over the whole box lies between the proven lower bound and a plant's margin (? = not proven)";
  text += "; * : the weight does not cover the box; box-envelope: the floor of the disk model; min-cons.: the largest robust margin of a "
          "weight covering the box\n";
  return text;
}

}  // namespace rths::stability
