// The margin-curve analysis (Figs. 8, 10, 13, 17-19): nominal, robust and exact parametric margins.

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "lti/parallel_errors.hpp"
#include "model/rths_loop.hpp"
#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "model/loop_description.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "uncertainty/envelope_check.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::report::detail {

Section MarginCurve(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, 0.0, a.fn_hz.back()};
  std::tie(spec.x.min, spec.x.max) = FrequencyAxisRange(a.fn_hz);
  // Stiffness margins fall from 1 to a few per cent: a logarithmic ratio axis keeps the methods apart.
  if (a.term == model::SpecimenTerm::kStiffness)
    spec.y = {{TermAxis(a.term), TermAxisLatex(a.term)}, true, 0.01, 1.2};
  else
    spec.y = {{TermAxis(a.term), TermAxisLatex(a.term)}, false, 0.0, 1.05};
  // Stiffness curves fall to the bottom right; mass and damping curves stay in the upper half.
  spec.legend = a.term == model::SpecimenTerm::kStiffness ? "top right" : "bottom left";
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  // The servo is a way to write a loop: its margins are the loop's, through the margin engine of
  // `rths margin` (stability::ComputeMarginCurve, which runs the Edge Theorem on the Eq. 1
  // family's box). The certified bounds (robust_parametric) are the robust_bounds analysis's.
  model::LoopDescription loop = model::LoopDescription::FromServo(servo, sv.uncertainty);
  loop.damping_ratio = ctx.study->damping_ratio;
  stability::MarginOptions opt;
  opt.natural_frequencies_hz = a.fn_hz;
  opt.damping_ratio = ctx.study->damping_ratio;
  opt.compute_robust_parametric = false;
  LatexTable t;
  const auto table_fn = NearestIndices(a.fn_hz, {1.0, 2.0, 5.0, 10.0, 15.0, 20.0});
  t.header = {"compensator", "margin"};
  for (auto i : table_fn) t.header.push_back(fmt::format("{:.3g} Hz", a.fn_hz[i]));
  t.column_spec = "ll" + std::string(table_fn.size(), 'r');
  t.font_size = "\\small";
  double time_s = 0.0;
  const bool many = a.compensators.size() > 1;
  // The compensators (GiNaC) and weights (a fit runs Ipopt) are built one after the other; the
  // margin curves, plain numerics, then run in parallel.
  struct Job {
    std::size_t ci = 0, wi = 0;
    std::optional<lti::TransferFunction> comp;
    std::string design;  // how the compensator was built ("none")
    std::shared_ptr<uncertainty::Weight> weight;
    stability::MarginCurve curve;
  };
  std::vector<Job> jobs;
  std::vector<std::shared_ptr<uncertainty::Weight>> weights;
  for (const auto& wspec : a.weights) weights.push_back(std::make_shared<uncertainty::Weight>(StudyWeight(wspec, loop)));
  for (std::size_t ci = 0; ci < a.compensators.size(); ++ci) {
    const std::string& cname = a.compensators[ci];
    std::optional<lti::TransferFunction> comp;
    if (cname != "none") comp = ContinuousCompensator(cname, sv, *ctx.study);
    const std::string design = CompensatorChoiceFor(cname, sv, *ctx.study).Describe();
    for (std::size_t wi = 0; wi < a.weights.size(); ++wi) jobs.push_back({ci, wi, comp, design, weights[wi], {}});
  }
  // Bad options throw here, never inside the parallel region.
  opt.Validate();
  auto bar = AnalysisBar(a, jobs.size(), ctx);
  bar.Update(0);
  std::size_t curves_done = 0;
  lti::ParallelErrors errors;
#pragma omp parallel for schedule(dynamic)
  for (std::size_t j = 0; j < jobs.size(); ++j)
    errors.Run([&] {
      stability::MarginOptions o = opt;
      o.compute_parametric = a.parametric && jobs[j].wi == 0;
      jobs[j].curve = stability::ComputeMarginCurve(loop, a.term, *jobs[j].weight, jobs[j].comp, a.compensators[jobs[j].ci], o);
#pragma omp critical(rths_margin_curve_bar)
      bar.Update(++curves_done);
    });
  errors.Rethrow();
  // summary.json: the loop and every curve in `rths margin`'s JSON.
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"engine", EngineJson(stability::ChooseEngine(loop))}, {"curves", nlohmann::json::array()}};
  for (const Job& job : jobs) {
    const std::size_t ci = job.ci, wi = job.wi;
    nlohmann::json curve_json = MarginCurveJson(job.curve, ctx.study->damping_ratio);
    curve_json["weight"] = a.weights[wi];
    curve_json["compensator_design"] = job.design;
    results["curves"].push_back(std::move(curve_json));
    const std::string& cname = a.compensators[ci];
    const std::string& wspec = a.weights[wi];
    const auto& curve = job.curve;
    if (inputs) inputs->margin_curves.push_back({a.id, sv.name, wspec, cname, job.design, servo.coefficients(), sv.uncertainty, ctx.study->damping_ratio, curve});
    const std::string suffix = many ? ", " + (cname == "none" ? std::string("none") : CompensatorLabel(cname)) : "";
    {
      time_s += curve.solve_time_s;
      const bool parametric = a.parametric && wi == 0;
      // Methods: 0 nominal, 1 robust with the first weight, 2 exact parametric, 2 + k robust with weight k.
      auto add = [&](const std::string& column, const std::vector<double>& y, const std::string& title, int method) {
        Series s;
        s.x_column = fc;
        s.y_column = spec.data.AddColumn(column, y);
        s.title = Text(title);
        StyleCompensatorCurve(&s, static_cast<int>(ci), static_cast<int>(a.compensators.size()), method);
        spec.series.push_back(s);
      };
      auto row = [&](const std::string& method, const std::vector<double>& y) {
        std::vector<std::string> r = {EscapeLatex(CompensatorLabel(cname)), EscapeLatex(method)};
        for (auto i : table_fn) r.push_back(FormatFixed(y[i], 3));
        t.rows.push_back(r);
      };
      const std::string cs = ColumnSafe(cname);
      if (wi == 0 && a.nominal) {
        std::vector<double> y;
        for (const auto& p : curve.points) y.push_back(p.nominal.scale);
        add("nominal_" + cs, y, "nominal" + suffix, 0);
        row("nominal", y);
      }
      {
        std::vector<double> y;
        for (const auto& p : curve.points) y.push_back(p.robust ? p.robust->ratio : NAN);
        add("robust_" + ColumnSafe(wspec) + "_" + cs, y, "robust (" + WeightLabel(wspec, &sv) + ")" + suffix,
            wi == 0 ? 1 : 2 + static_cast<int>(wi));
        row("robust (" + WeightLabel(wspec, &sv) + ")", y);
      }
      if (parametric) {
        std::vector<double> y;
        for (const auto& p : curve.points) y.push_back(p.parametric_exact ? p.parametric_exact->ratio : NAN);
        add("parametric_" + cs, y, "exact parametric (box)" + suffix, 2);
        row("exact parametric", y);
      }
    }
  }
  if (spec.series.size() >= 3) {  // the legend goes beside the plot, never over the curves
    spec.legend = "outside right top";
    spec.width_cm = 16.5;
    spec.height_cm = 8.5;
    spec.png_width_px = 1300;
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  section.latex += fmt::format(
      "Servo model \\texttt{{{}}} ($\\pm{:g}\\,\\%$ box), specimen in the {} term, $\\xi = {:g}$, {} natural frequencies from "
      "{:g} to {:g}~Hz. The nominal margin is the exact root-locus crossing; the robust margin is the largest ratio with "
      "$|W L| < |1 + L|$ at every frequency (Eq.~8); the exact parametric margin is the smallest nominal margin over the "
      "whole box (Edge Theorem).",
      EscapeLatex(sv.name), 100 * sv.uncertainty, model::to_string(a.term), ctx.study->damping_ratio, a.fn_hz.size(), a.fn_hz.front(),
      a.fn_hz.back());
  if (many || a.compensators.front() != "none") section.latex += " " + EscapeLatex(CompensatorDesign(sv, *ctx.study));
  // Whether each weight covers the box: a robust margin holds for the whole box only when it does.
  if (a.weights.size() == weights.size() && !weights.empty()) {
    std::string coverage;
    for (std::size_t wi = 0; wi < weights.size(); ++wi)
      coverage += fmt::format("{}{}: {} ({})", wi ? "; " : "", WeightLabel(a.weights[wi], &sv),
                              weights[wi]->covers_box() ? "covers the box" : "does not cover the box", weights[wi]->coverage());
    section.latex += " Weights: " + EscapeLatex(coverage) + ".";
  }
  section.latex += "\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": allowable ratios at selected natural frequencies (all of them in \\texttt{" +
              EscapeLatex(files.csv) + "}).";
  section.latex += ToLatex(t);
  section.results = std::move(results);
  section.note = fmt::format("{} curves, margins {:.2f} s", spec.series.size(), time_s);
  return section;
}

}  // namespace rths::report::detail
