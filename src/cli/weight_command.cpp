// `rths weight`: a rational weight of order N fitted by Ipopt to the true envelope of the box,
// certified, beside the paper's weight (Eq. 14).

#include <complex>
#include <iostream>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/progress_bar.hpp"
#include "uncertainty/weight_fit.hpp"

namespace rths::cli {

namespace {

struct WeightFlags {
  std::string servo, servo_preset, band = "0.1:100", pole_rule = "least-damped-pair", json;
  int order = 2;
  double uncertainty = 0.10;
  int max_iterations = 300;
  std::string loop;                 // --loop FILE (an Eq. 1 actuator)
  bool uncertainty_given = false;   // --uncertainty overrides the loop file's
  bool quiet = false;               // --quiet: no progress bar
};

nlohmann::json FiguresJson(const std::vector<double>& num, const std::vector<double>& den,
                           const uncertainty::WeightFigures& fig, double band_lo, double band_hi) {
  return {{"num", num},
          {"den", den},
          {"mean_gap_db", fig.mean_gap_db},
          {"max_coverage_ratio", fig.max_coverage_ratio},
          {"worst_frequency_hz", fig.worst_frequency_hz},
          {"band_hz", {band_lo, band_hi}}};
}

void RunWeight(WeightFlags f) {
  // One path for every spelling: the weight is fitted to the true envelope of the loop's box
  // (vertices, edges and interior), as `rths margin --weight fitted:N` fits it; where that envelope
  // has no certificate (an actuator not polynomial in its parameters) to the corners' envelope,
  // which says so.
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (f.uncertainty_given) ApplyUncertaintyFlag(f.uncertainty, &loop);
  if (f.order < 1 || f.order > 4) throw UsageError(fmt::format("--order = {}: must be 1, 2, 3 or 4", f.order));
  if (f.max_iterations < 1) throw UsageError(fmt::format("--max-iterations = {}: must be >= 1", f.max_iterations));
  if (loop.Box().size() == 0)
    throw UsageError(loop.source + ": nothing is uncertain (no uncertain parameters and uncertainty.relative = 0), so there is no envelope to fit");
  const auto [band_lo, band_hi] = ParseBand(f.band);
  uncertainty::PaperWeightOptions paper_options;
  try {
    paper_options.pole_rule = uncertainty::ParsePaperWeightPoleRule(f.pole_rule);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--weight-pole-rule: ") + e.what());
  }
  uncertainty::WeightFitOptions options;
  options.order = f.order;
  options.band_low_hz = band_lo;
  options.band_high_hz = band_hi;
  options.max_iterations = f.max_iterations;
  // Orders 1..N chained (FitWeights), so that order N is never worse than a lower order.
  std::vector<int> orders;
  for (int k = 1; k <= f.order; ++k) orders.push_back(k);
  std::optional<uncertainty::Weight> target;
  std::string why;
  try {
    target = stability::MakeLoopWeight("box-envelope", loop);
  } catch (const std::invalid_argument& e) {
    why = e.what();
    target = stability::MakeLoopWeight("envelope", loop);
  }
  const uncertainty::EnvelopeFunction envelope = [t = *target](double w) { return t.Magnitude(w); };
  const std::vector<std::complex<double>> poles = loop.ActuatorAt().Poles();
  const std::string envelope_basis =
      why.empty() ? "the whole parameter box (vertices, edges and interior): a certified upper bound of the true envelope by branch and bound"
                  : "the corners of the parameter box, not its interior (" + why + "; see margin --loop's robust_parametric)";
  // The bar's steps: each order's Ipopt fit, then the paper weight's coverage evaluation.
  stability::detail::ProgressBar bar("weight", orders.size() + 1, !f.quiet);
  bar.Update(0);
  const uncertainty::FitProgress fitted = [&bar](std::size_t done, std::size_t) { bar.Update(done); };
  const auto fit = uncertainty::FitWeights(envelope, orders, options, fitted).back();
  const auto paper = uncertainty::PaperWeight(poles, paper_options);
  const int ppd = options.constraint_points_per_decade * options.certification_factor;
  const auto paper_fig = uncertainty::EvaluateWeight(paper, envelope, band_lo, band_hi, options.coverage_low_hz,
                                                     options.coverage_high_hz, ppd, ppd);
  bar.Update(orders.size() + 1);

  nlohmann::json out = {{"command", "weight"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(stability::ChooseEngine(loop))}};
  out["inputs"] = {{"servo", f.servo.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.servo)},
                   {"servo_preset", f.servo_preset},
                   {"loop", f.loop},
                   {"uncertainty", loop.UncertainParameters().empty() ? nlohmann::json(loop.relative_uncertainty) : nlohmann::json(nullptr)},
                   {"order", f.order},
                   {"band_hz", {band_lo, band_hi}},
                   {"weight_pole_rule", f.pole_rule}};
  out.update(FiguresJson(fit.NumeratorDescending(), fit.DenominatorDescending(), fit.figures, band_lo, band_hi));
  out["order"] = fit.order;
  out["status"] = fit.ipopt_status;
  out["fit_status"] = uncertainty::to_string(fit.status);
  out["certified"] = fit.certified;
  out["message"] = fit.message;
  out["iterations"] = fit.iterations;
  out["solves"] = fit.solves;
  out["solve_time_s"] = fit.solve_time_s;
  out["gain"] = fit.gain;
  out["zeros_rad_s"] = fit.zeros_rad_s;
  out["poles_rad_s"] = fit.poles_rad_s;
  out["coverage_hz"] = {fit.coverage_low_hz, fit.coverage_high_hz};
  out["coverage_points"] = fit.figures.coverage_points;
  out["paper"] = FiguresJson(paper.rational()->num().Descending(), paper.rational()->den().Descending(), paper_fig,
                             band_lo, band_hi);
  out["paper"]["pole_rad_s"] = uncertainty::PaperWeightPole(poles, paper_options.pole_rule);
  // What the coverage is certified against.
  out["envelope"] = envelope_basis;
  out["paper"]["certified"] = paper_fig.max_coverage_ratio <= 1.0;
  out["gap_improvement_db"] = paper_fig.mean_gap_db - fit.figures.mean_gap_db;
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") {
    std::cout << "envelope: " << out["envelope"].get<std::string>() << " of " << loop.source << "\n";
    std::cout << fit.FullReport();
    std::cout << fmt::format("paper (Eq. 14, p = {:.6g} rad/s): mean gap {:.3f} dB over {:g}-{:g} Hz, max r/|W| {:.6f} at {:.6g} Hz\n",
                             out["paper"]["pole_rad_s"].get<double>(), paper_fig.mean_gap_db, band_lo, band_hi,
                             paper_fig.max_coverage_ratio, paper_fig.worst_frequency_hz);
    std::cout << fmt::format("fitted:{} is {:.3f} dB tighter than the paper weight on average over the band\n", fit.order,
                             paper_fig.mean_gap_db - fit.figures.mean_gap_db);
  }
}

}  // namespace

Command WeightCommand() {
  return {"weight", [](CLI::App& app) -> std::function<void()> {
            app.description("Rational weight of order N fitted by Ipopt to the true envelope of the box, certified, vs Eq. 14");
            auto f = std::make_shared<WeightFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loop, "loop file (TOML): any loop with something uncertain (its parameters or uncertainty.relative set the box)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--order", f->order, "order of the fitted weight, 1..4");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the Eq. 13 box of a preset or coefficient actuator");
            app.add_option("--band", f->band, "band of the mean gap, LOW:HIGH [Hz]");
            app.add_option("--weight-pole-rule", f->pole_rule, "paper weight: least-damped-pair (Eq. 15) | smallest-real-part");
            app.add_option("--max-iterations", f->max_iterations, "Ipopt iteration limit per solve");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            app.add_flag("--quiet", f->quiet, "no progress bar on stderr");
            return [f, &app] {
              f->uncertainty_given = app.count("--uncertainty") > 0;
              RunWeight(*f);
            };
          }};
}

}  // namespace rths::cli
