#include "stability/min_conservatism.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/parallel_errors.hpp"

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

namespace {

/// The auto-band fits of a point, from its envelope's critical frequency [Hz]; null: uniform only.
using AutoFitsFor = std::function<const AutoBandFits&(double critical_frequency_hz)>;

FittedWeightMargin FittedMargin(const model::RthsLoop& loop, const uncertainty::WeightFitSummary& fit,
                                const uncertainty::Weight& weight, double parametric, const RobustMarginOptions& options) {
  FittedWeightMargin m;
  m.order = fit.order;
  m.certified = fit.certified;
  m.mean_gap_db = fit.figures.mean_gap_db;
  m.robust = ComputeRobustMargin(loop, weight, options);
  m.conservatism = Conservatism(m.robust.ratio, parametric);
  return m;
}

// The margins are found to about 1e-6 in the ratio (golden-section and edge-refinement
// tolerances of margins.cpp): an auto-band fit "beats" the uniform one only by more than that.
constexpr double kRatioResolution = 1e-6;

void ChooseBest(MinConservatismPoint* p, bool paper_certified) {
  auto consider = [&](BestWeightSource source, int order, double ratio, double conservatism) {
    if (p->best_source != BestWeightSource::kNone && !(ratio > p->best_ratio)) return;
    p->best_source = source;
    p->best_order = order;
    p->best_ratio = ratio;
    p->best_conservatism = conservatism;
  };
  if (paper_certified) consider(BestWeightSource::kPaper, 0, p->paper.ratio, p->paper_conservatism);
  double best_uniform = -1.0, best_auto = -1.0;
  for (const auto& m : p->fitted)
    if (m.certified) {
      consider(BestWeightSource::kFitted, m.order, m.robust.ratio, m.conservatism);
      best_uniform = std::max(best_uniform, m.robust.ratio);
    }
  for (const auto& m : p->fitted_auto)
    if (m.certified) {
      consider(BestWeightSource::kFittedAutoBand, m.order, m.robust.ratio, m.conservatism);
      best_auto = std::max(best_auto, m.robust.ratio);
    }
  p->auto_beats_uniform = best_auto > best_uniform + kRatioResolution;
}

MinConservatismSummary ComputeMinConservatism(const model::ServoModel& servo, model::SpecimenTerm term,
                                              const model::ParameterBox& box,
                                              const std::vector<uncertainty::WeightFitSummary>& fits,
                                              const std::optional<lti::TransferFunction>& compensator,
                                              const MinConservatismOptions& options, const AutoFitsFor& auto_fits_for) {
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
  s.paper_certified = s.paper_figures.max_coverage_ratio <= 1.0;
  const uncertainty::Weight envelope = uncertainty::VertexEnvelopeWeight(box);
  std::vector<uncertainty::Weight> weights;
  for (const auto& f : fits) weights.push_back(f.weight());
  const auto& fns = options.natural_frequencies_hz;
  s.points.resize(fns.size());
  // Plain numerics on shared read-only data: the points run in parallel.
  lti::ParallelErrors point_errors;
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < fns.size(); ++i)
    point_errors.Run([&] {
      const model::RthsLoop loop({fns[i], options.damping_ratio}, term, servo, compensator);
      MinConservatismPoint& p = s.points[i];
      p.fn_hz = fns[i];
      p.parametric = ComputeParametricMargin(loop, box, options.parametric);
      p.paper = ComputeRobustMargin(loop, paper, options.robust);
      p.paper_conservatism = Conservatism(p.paper.ratio, p.parametric.ratio);
      p.envelope = ComputeRobustMargin(loop, envelope, options.robust);
      p.envelope_conservatism = Conservatism(p.envelope.ratio, p.parametric.ratio);
      for (std::size_t k = 0; k < fits.size(); ++k)
        p.fitted.push_back(FittedMargin(loop, fits[k], weights[k], p.parametric.ratio, options.robust));
    });
  point_errors.Rethrow();
  if (auto_fits_for) {
    // The fits (Ipopt, serialised) one after the other, then their margins in parallel.
    std::vector<const AutoBandFits*> bands(fns.size());
    for (std::size_t i = 0; i < fns.size(); ++i) bands[i] = &auto_fits_for(s.points[i].envelope.critical_frequency_hz);
    lti::ParallelErrors auto_errors;
#pragma omp parallel for schedule(dynamic)
    for (std::size_t i = 0; i < fns.size(); ++i)
      auto_errors.Run([&] {
        const model::RthsLoop loop({fns[i], options.damping_ratio}, term, servo, compensator);
        MinConservatismPoint& p = s.points[i];
        p.auto_band_low_hz = bands[i]->band_low_hz;
        p.auto_band_high_hz = bands[i]->band_high_hz;
        for (const auto& f : bands[i]->fits)
          p.fitted_auto.push_back(FittedMargin(loop, f, f.weight(), p.parametric.ratio, options.robust));
      });
    auto_errors.Rethrow();
  }
  for (auto& p : s.points) ChooseBest(&p, s.paper_certified);
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace

std::string to_string(BestWeightSource source) {
  switch (source) {
    case BestWeightSource::kNone: return "none";
    case BestWeightSource::kPaper: return "paper";
    case BestWeightSource::kFitted: return "fitted";
    case BestWeightSource::kFittedAutoBand: return "fitted_auto_band";
  }
  return "unknown";
}

MinConservatismSummary ComputeMinConservatismMargin(const model::ServoModel& servo, model::SpecimenTerm term,
                                                    const model::ParameterBox& box,
                                                    const std::vector<uncertainty::WeightFitSummary>& fits,
                                                    const std::optional<lti::TransferFunction>& compensator,
                                                    const MinConservatismOptions& options) {
  return ComputeMinConservatism(servo, term, box, fits, compensator, options, nullptr);
}

namespace {

std::string BestLabel(const MinConservatismPoint& p) {
  switch (p.best_source) {
    case BestWeightSource::kNone: return "none";
    case BestWeightSource::kPaper: return "paper";
    case BestWeightSource::kFitted: return fmt::format("fit:{}", p.best_order);
    case BestWeightSource::kFittedAutoBand: return fmt::format("auto:{}", p.best_order);
  }
  return "?";
}

}  // namespace

std::string MinConservatismSummary::BriefReport() const {
  double paper_lo = 1.0, paper_hi = 0.0, best_lo = 1.0, best_hi = 0.0, env_lo = 1.0, env_hi = 0.0;
  int uncertified = 0;
  for (const auto& p : points) {
    paper_lo = std::min(paper_lo, p.paper_conservatism);
    paper_hi = std::max(paper_hi, p.paper_conservatism);
    env_lo = std::min(env_lo, p.envelope_conservatism);
    env_hi = std::max(env_hi, p.envelope_conservatism);
    if (p.best_source == BestWeightSource::kNone) {
      ++uncertified;
      continue;
    }
    best_lo = std::min(best_lo, p.best_conservatism);
    best_hi = std::max(best_hi, p.best_conservatism);
  }
  const std::string best = uncertified == static_cast<int>(points.size())
                               ? std::string("no certified weight")
                               : fmt::format("minimum {:.4f} to {:.4f}", best_lo, best_hi);
  return fmt::format("{} minimum-conservatism margin: {} natural frequencies, {} fitted weights; conservatism "
                     "paper {:.4f} to {:.4f}, {}, envelope (floor of the disk model) {:.4f} to {:.4f}{}; {:.3f} s",
                     model::to_string(term), points.size(), fits.size(), paper_lo, paper_hi, best, env_lo, env_hi,
                     uncertified > 0 && uncertified < static_cast<int>(points.size())
                         ? fmt::format("; {} point(s) with no certified weight", uncertified)
                         : std::string(),
                     solve_time_s);
}

std::string MinConservatismSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  const bool with_auto = !points.empty() && !points.front().fitted_auto.empty();
  out += fmt::format("{:>9}  {:>10}  {:>8}", "fn [Hz]", "parametric", "paper");
  for (const auto& f : fits) out += fmt::format("  {:>9}", fmt::format("fitted:{}", f.order));
  if (with_auto)
    for (const auto& m : points.front().fitted_auto) out += fmt::format("  {:>9}", fmt::format("auto:{}", m.order));
  out += fmt::format("  {:>8}  {:>6}  {:>8}  {:>11}  {:>10}  {:>14}\n", "envelope", "best", "min-cons", "cons(paper)",
                     "cons(min)", "cons(envelope)");
  for (const auto& p : points) {
    out += fmt::format("{:>9.3f}  {:>10.4f}  {:>8.4f}", p.fn_hz, p.parametric.ratio, p.paper.ratio);
    auto cell = [](const FittedWeightMargin& m) {
      return fmt::format("  {:>9}", fmt::format("{:.4f}{}", m.robust.ratio, m.certified ? "" : "*"));
    };
    for (const auto& m : p.fitted) out += cell(m);
    for (const auto& m : p.fitted_auto) out += cell(m);
    const bool none = p.best_source == BestWeightSource::kNone;
    out += fmt::format("  {:>8.4f}  {:>6}  {:>8}  {:>11.4f}  {:>10}  {:>14.4f}\n", p.envelope.ratio, BestLabel(p),
                       none ? "-" : fmt::format("{:.4f}", p.best_ratio), p.paper_conservatism,
                       none ? "-" : fmt::format("{:.4f}", p.best_conservatism), p.envelope_conservatism);
  }
  out += "(* = coverage NOT certified: never chosen as the minimum-conservatism margin; the envelope is the floor of the disk "
         "model, not a certified weight)\n";
  return out;
}

std::string to_string(FitBand band) { return band == FitBand::kAuto ? "auto" : "uniform"; }

FitBand ParseFitBand(const std::string& text) {
  if (text == "uniform") return FitBand::kUniform;
  if (text == "auto") return FitBand::kAuto;
  throw std::invalid_argument("fit band '" + text + "': must be uniform or auto");
}

void Eq1ConservatismOptions::Validate() const {
  if (terms.empty()) throw std::invalid_argument("Eq1ConservatismOptions::terms is empty: give at least one specimen term");
  for (std::size_t i = 0; i < terms.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (terms[i] == terms[j])
        throw std::invalid_argument("Eq1ConservatismOptions::terms lists " + model::to_string(terms[i]) + " twice");
  if (orders.empty()) throw std::invalid_argument("Eq1ConservatismOptions::orders is empty: give at least one order in 1..4");
  for (std::size_t k = 0; k < orders.size(); ++k) {
    if (orders[k] < 1 || orders[k] > 4)
      throw std::invalid_argument(fmt::format("Eq1ConservatismOptions::orders: order {} must be in 1..4", orders[k]));
    if (k > 0 && orders[k] <= orders[k - 1])
      throw std::invalid_argument(fmt::format("Eq1ConservatismOptions::orders must increase: {} after {}", orders[k], orders[k - 1]));
  }
  margins.Validate();
  uncertainty::WeightFitOptions f = fit;
  f.order = orders.front();
  f.Validate();
  if (!std::isfinite(auto_band_factor) || !(auto_band_factor > 1.0))
    throw std::invalid_argument(fmt::format("Eq1ConservatismOptions::auto_band_factor = {:g} must be > 1", auto_band_factor));
  if (!std::isfinite(auto_band_step_decades) || !(auto_band_step_decades > 0.0))
    throw std::invalid_argument(
        fmt::format("Eq1ConservatismOptions::auto_band_step_decades = {:g} must be > 0", auto_band_step_decades));
}

Eq1ConservatismSummary ComputeEq1Conservatism(const model::ServoModel& servo, const model::ParameterBox& box,
                                              const std::optional<lti::TransferFunction>& compensator,
                                              const Eq1ConservatismOptions& options) {
  options.Validate();
  Eq1ConservatismSummary s;
  s.fit_band = options.fit_band;
  auto fit = [&](const uncertainty::WeightFitOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    auto fits = uncertainty::FitWeights(box, options.orders, o);
    ++s.fit_runs;
    s.weights_fitted += static_cast<int>(fits.size());
    s.fit_time_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return fits;
  };
  s.uniform_fits = fit(options.fit);
  // Auto bands by their rounded log10 centre; std::map keeps references stable as bands are added.
  std::map<long, AutoBandFits> bands;
  const AutoFitsFor auto_fits_for = [&](double fc_hz) -> const AutoBandFits& {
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
    AutoBandFits b;
    b.band_low_hz = o.band_low_hz;
    b.band_high_hz = o.band_high_hz;
    b.fits = fit(o);
    return bands.emplace(key, std::move(b)).first->second;
  };
  const double uniform_fit_time_s = s.fit_time_s;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto term : options.terms) {
    s.terms.push_back(ComputeMinConservatism(servo, term, box, s.uniform_fits, compensator, options.margins,
                                             options.fit_band == FitBand::kAuto ? auto_fits_for : AutoFitsFor()));
    for (const auto& p : s.terms.back().points) s.points_auto_better += p.auto_beats_uniform ? 1 : 0;
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (auto& [key, b] : bands) s.auto_fits.push_back(std::move(b));
  s.margin_time_s = total - (s.fit_time_s - uniform_fit_time_s);  // the auto-band fits ran inside the loop
  return s;
}

std::string Eq1ConservatismSummary::BriefReport() const {
  int points = 0;
  for (const auto& t : terms) points += static_cast<int>(t.points.size());
  std::string out = fmt::format("conservatism: {} term(s), {} points; {} weight fit run(s), {} weights, fit band {}", terms.size(),
                                points, fit_runs, weights_fitted, to_string(fit_band));
  if (fit_band == FitBand::kAuto)
    out += fmt::format(" ({} auto band(s); an auto-band fit beats the uniform fits at {} of {} points)", auto_fits.size(),
                       points_auto_better, points);
  return out + fmt::format("; fits {:.3f} s, margins {:.3f} s", fit_time_s, margin_time_s);
}

std::string Eq1ConservatismSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  for (const auto& f : uniform_fits) out += "  " + f.BriefReport() + "\n";
  for (const auto& b : auto_fits)
    for (const auto& f : b.fits) out += "  auto band: " + f.BriefReport() + "\n";
  for (const auto& t : terms) out += t.FullReport();
  return out;
}

}  // namespace rths::stability
