// The study analysis `min_conservatism`: for all three specimen terms, the conservatism
// 1 - robust / parametric of the paper's weight (Eq. 14), the vertex envelope and each fitted
// order, and the minimum-conservatism margin, from one set of weights fitted for the servo.

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "compensation/loop_compensator.hpp"
#include "stability/engine_choice.hpp"
#include "stability/conservatism.hpp"
#include "stability/min_conservatism.hpp"

namespace rths::report::detail {

namespace {

std::string Capitalised(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

std::string MinimumLabel(const stability::MinConservatismPoint& p) {
  switch (p.best_source) {
    case stability::BestWeightSource::kNone: return "none";
    case stability::BestWeightSource::kPaper: return "Eq. 15 W";
    case stability::BestWeightSource::kFitted: return fmt::format("order {}", p.best_order);
    case stability::BestWeightSource::kFittedAutoBand: return fmt::format("order {} (auto band)", p.best_order);
  }
  return "";
}

}  // namespace

// On a [[loop]] outside the Eq. 1 family: the weights against the certified bounds of the margin
// over the loop's own box (stability::ComputeConservatism), conservatism 1 - p/p_upper (the least
// it can be; 1 - p/p_lower the most).
Section LoopMinConservatism(const AnalysisSpec& a, const Context& ctx) {
  const model::LoopDescription& loop = ctx.study->Loop(a.loop).description;
  const std::string where = "[[analysis]] '" + a.id + "', loop '" + a.loop + "' (" + loop.source + ")";
  if (loop.is_mdof()) throw std::invalid_argument(where + ": min_conservatism compares weights on an SDOF loop's ratio margin");
  if (loop.UncertainParameters().empty() && !loop.Box().coefficient_box)
    throw std::invalid_argument(where + ": nothing is uncertain, so there is no weight to compare");
  const std::vector<model::SpecimenTerm> terms = loop.term ? std::vector<model::SpecimenTerm>{*loop.term} : model::AllSpecimenTerms();
  const std::vector<int> orders = {1, 2, 3, 4};
  stability::MarginOptions o;
  o.natural_frequencies_hz = a.fn_hz;
  o.damping_ratio = loop.damping_ratio.value_or(ctx.study->damping_ratio);
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const std::optional<lti::TransferFunction> compensator =
      built.compensated() ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(built.compensator.kind());
  const auto weights = stability::ChooseConservatismWeights(loop, orders);
  const auto summaries = stability::ComputeConservatism(loop, terms, weights, compensator, cname, o);

  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  spec.panels = static_cast<int>(summaries.size());
  spec.height_cm = summaries.size() > 1 ? 15.0 : 8.0;
  spec.width_cm = 16.5;
  spec.png_width_px = 1300;
  spec.png_height_px = summaries.size() > 1 ? 1100 : 600;
  spec.legend = "outside right top";
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, 0.0, a.fn_hz.back()};
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  LatexTable t;
  t.header = {"term", "$f_n$ [Hz]", "$[p_\\mathrm{lo}, p_\\mathrm{up}]$", "Eq.~15 $W$", "envelope"};
  for (int order : orders) t.header.push_back(fmt::format("order {}", order));
  t.header.push_back("minimum (weight)");
  t.column_spec = "lrr" + std::string(t.header.size() - 4, 'r') + "l";
  t.font_size = "\\scriptsize";
  const auto table_fn = NearestIndices(a.fn_hz, {1.0, 2.0, 5.0, 10.0, 15.0, 20.0});
  int uncertified = 0;
  for (std::size_t ti = 0; ti < summaries.size(); ++ti) {
    const auto& s = summaries[ti];
    const std::string name = model::to_string(s.term);
    spec.panel_titles.push_back(Text(Capitalised(name)));
    int style = 0;
    auto add = [&](const std::string& column, std::vector<double> y, const std::string& title, double width) {
      Series series;
      series.x_column = fc;
      series.y_column = spec.data.AddColumn(name + "_" + column, std::move(y));
      series.title = ti == 0 ? Text(title) : Text("");
      series.style_index = style++;
      series.draw = Series::Draw::kLinesPoints;
      series.line_width = width;
      series.y_axis = static_cast<int>(ti) + 1;
      spec.series.push_back(series);
    };
    std::vector<double> lo, up, paper, envelope, best;
    for (const auto& p : s.points) {
      lo.push_back(p.reference.lower_bound);
      up.push_back(p.reference.upper_bound);
      paper.push_back(p.paper.conservatism);
      envelope.push_back(p.envelope.conservatism);
      best.push_back(p.best_ratio < 0.0 ? NAN : p.best_conservatism);
      uncertified += stability::IsCertified(p.reference) ? 0 : 1;
    }
    spec.data.AddColumn(name + "_certified_lower", lo);
    spec.data.AddColumn(name + "_certified_upper", up);
    add("conservatism_minimum", best, "minimum (covering weight)", 5.0);
    add("conservatism_paper", paper, "Eq. 15 W", 2.0);
    add("conservatism_envelope", envelope, "box envelope (floor)", 2.0);
    for (std::size_t k = 0; k < orders.size(); ++k) {
      std::vector<double> y;
      for (const auto& p : s.points) y.push_back(p.fitted[k].covers_box ? p.fitted[k].conservatism : NAN);
      add(fmt::format("conservatism_fitted_{}", orders[k]), y, fmt::format("fitted, order {}", orders[k]), 1.25);
    }
    spec.panel_y.push_back(Axis{{"conservatism 1 - p/p(upper)", "Conservatism $1 - p/p_\\mathrm{up}$"}, false, 0.0, std::nullopt});
    for (auto i : table_fn) {
      const auto& p = s.points[i];
      std::vector<std::string> r = {name, fmt::format("{:g}", p.fn_hz),
                                    fmt::format("[{}, {}]", FormatFixed(p.reference.lower_bound, 4), FormatFixed(p.reference.upper_bound, 4)),
                                    FormatFixed(p.paper.conservatism, 3), FormatFixed(p.envelope.conservatism, 3)};
      for (const auto& m : p.fitted) r.push_back(m.covers_box ? FormatFixed(m.conservatism, 3) : "n.c.");
      r.push_back(p.best_ratio < 0.0 ? "none covers"
                                     : FormatFixed(p.best_conservatism, 3) + " (" +
                                           (p.best_weight == "paper" ? std::string("Eq.~15 $W$") : fmt::format("order {}", p.best_order)) + ")");
      t.rows.push_back(r);
    }
  }
  if (spec.panels == 1) {
    spec.y = spec.panel_y.front();
    spec.panel_y.clear();
  }
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  section.results = {{"loop", LoopJson(loop)}, {"terms", ConservatismJson(summaries)}};
  section.latex += fmt::format(
      "Loop \\texttt{{{}}} ({}), $\\xi = {:g}$, compensator {}, {} natural frequencies from {:g} to {:g}~Hz. Each weight's robust margin $p$ is set against "
      "the certified bounds $[p_\\mathrm{{lo}}, p_\\mathrm{{up}}]$ of the margin over the box (branch and bound), and its "
      "conservatism $1 - p/p_\\mathrm{{exact}}$ lies in $[1 - p/p_\\mathrm{{up}}, 1 - p/p_\\mathrm{{lo}}]$; the figure draws the "
      "lower end. The weights are Eq.~15's (from the actuator's poles), the true envelope of the box (proven at every frequency: "
      "the floor of the disk model) and Ipopt's fits of orders 1--4 to it; the minimum is the largest robust margin of a weight "
      "that covers the box.",
      EscapeLatex(a.loop), EscapeLatex(stability::ChooseEngine(loop).eq1() ? "the Eq. 1 family" : stability::ChooseEngine(loop).why_not_eq1), o.damping_ratio, EscapeLatex(cname), a.fn_hz.size(),
      a.fn_hz.front(), a.fn_hz.back());
  if (uncertified > 0) section.latex += fmt::format(" At {} point(s) the bounds are not proven: no conservatism is given there.", uncertified);
  section.latex += "\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": conservatism at selected natural frequencies against the upper bound (n.c.: the weight does not "
              "cover the box; all points in \\texttt{" + EscapeLatex(files.csv) + "}).";
  section.latex += ToLatex(t);
  section.note = fmt::format("{} terms x {} points; weights fitted once", summaries.size(), a.fn_hz.size());
  return section;
}

Section MinConservatism(const AnalysisSpec& a, const Context& ctx) {
  if (!a.loop.empty()) return LoopMinConservatism(a, ctx);  // any loop: against its certified box bounds
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  stability::Eq1ConservatismOptions o;
  o.margins.natural_frequencies_hz = a.fn_hz;
  o.margins.damping_ratio = ctx.study->damping_ratio;
  const auto s = stability::ComputeEq1Conservatism(servo, box, std::nullopt, o);

  Section section;
  // summary.json: `rths conservatism`'s results for the servo's loop.
  section.results = {{"loop", LoopJson(model::LoopDescription::FromServo(servo, sv.uncertainty))}};
  section.results.update(Eq1ConservatismJson(s, o.fit_band == stability::FitBand::kAuto));
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  spec.panels = static_cast<int>(s.terms.size());
  spec.height_cm = 15.0;
  spec.width_cm = 16.5;
  spec.png_width_px = 1300;
  spec.png_height_px = 1100;
  spec.legend = "outside right top";
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, 0.0, a.fn_hz.back()};
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  LatexTable t;
  t.header = {"term", "$f_n$ [Hz]", "$p_\\mathrm{exact}$", "Eq.~15 $W$", "envelope"};
  for (int order : o.orders) t.header.push_back(fmt::format("order {}", order));
  t.header.push_back("minimum (weight)");
  t.column_spec = "lr" + std::string(t.header.size() - 3, 'r') + "l";
  t.font_size = "\\scriptsize";
  const auto table_fn = NearestIndices(a.fn_hz, {1.0, 2.0, 5.0, 10.0, 15.0, 20.0});
  int uncertified_points = 0;
  for (std::size_t ti = 0; ti < s.terms.size(); ++ti) {
    const auto& term = s.terms[ti];
    const std::string name = model::to_string(term.term);
    spec.panel_titles.push_back(Text(Capitalised(name)));
    // Each curve its own style of the cycle (grey, dash and marker).
    auto add = [&](const std::string& column, std::vector<double> y, const std::string& title, int style, double width) {
      Series series;
      series.x_column = fc;
      series.y_column = spec.data.AddColumn(name + "_" + column, std::move(y));
      series.title = ti == 0 ? Text(title) : Text("");  // the legend (panel 1) names each curve once
      series.style_index = style;
      series.line_width = width;
      series.y_axis = static_cast<int>(ti) + 1;
      spec.series.push_back(series);
    };
    std::vector<double> parametric, paper, envelope, best, best_ratio;
    for (const auto& p : term.points) {
      parametric.push_back(p.parametric.ratio);
      paper.push_back(p.paper_conservatism);
      envelope.push_back(p.envelope_conservatism);
      const bool none = p.best_source == stability::BestWeightSource::kNone;
      uncertified_points += none ? 1 : 0;
      best.push_back(none ? NAN : p.best_conservatism);
      best_ratio.push_back(none ? NAN : p.best_ratio);
    }
    spec.data.AddColumn(name + "_parametric_ratio", parametric);
    // The minimum first, as a wide light band: the curve of the weight that gives it runs on top.
    add("conservatism_minimum", best, "minimum (certified)", 0, 7.0);
    {
      Series& minimum = spec.series.back();  // a wide light band without markers
      minimum.colour = "#c8c8c8";
      minimum.dash = 1;
      minimum.point = -1;
    }
    add("conservatism_paper", paper, "Eq. 15 W", 0, 2.0);
    add("conservatism_envelope", envelope, "envelope (floor)", 1, 2.0);
    for (std::size_t k = 0; k < term.fits.size(); ++k) {
      std::vector<double> y;
      for (const auto& p : term.points) y.push_back(p.fitted[k].certified ? p.fitted[k].conservatism : NAN);
      add(fmt::format("conservatism_fitted_{}", term.fits[k].order), y, fmt::format("fitted, order {}", term.fits[k].order),
          2 + static_cast<int>(k), 1.25);
    }
    spec.data.AddColumn(name + "_minimum_ratio", best_ratio);
    // Conservatism is >= 0 up to the margins' resolution; a panel where every margin is 1 (all
    // zero) gets a small fixed range instead of gnuplot's empty one.
    double top = 0.0;
    for (const auto& p : term.points) top = std::max({top, p.paper_conservatism, p.envelope_conservatism});
    spec.panel_y.push_back(Axis{{"conservatism 1 - p/p(exact)", "Conservatism $1 - p/p_\\mathrm{exact}$"}, false, 0.0,
                                top < 1e-3 ? std::optional<double>(0.05) : std::nullopt});
    for (auto i : table_fn) {
      const auto& p = term.points[i];
      std::vector<std::string> r = {name, fmt::format("{:g}", p.fn_hz), FormatFixed(p.parametric.ratio, 3),
                                    FormatFixed(p.paper_conservatism, 3), FormatFixed(p.envelope_conservatism, 3)};
      for (const auto& m : p.fitted) r.push_back(m.certified ? FormatFixed(m.conservatism, 3) : "n.c.");
      r.push_back(p.best_source == stability::BestWeightSource::kNone
                      ? "none certified"
                      : FormatFixed(p.best_conservatism, 3) + " (" + EscapeLatex(MinimumLabel(p)) + ")");
      t.rows.push_back(r);
    }
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  std::string fits;
  for (const auto& f : s.uniform_fits)
    fits += fmt::format("{}order {} ({:.2f}~dB, {})", fits.empty() ? "" : ", ", f.order, f.figures.mean_gap_db,
                        f.certified ? "certified" : "not certified");
  const auto& paper_figures = s.terms.front().paper_figures;
  section.latex += fmt::format(
      "Servo model \\texttt{{{}}} ($\\pm{:g}\\,\\%$ box), $\\xi = {:g}$, {} natural frequencies from {:g} to {:g}~Hz. "
      "The conservatism of a weight is $1 - p_\\mathrm{{robust}}/p_\\mathrm{{exact}}$, $p_\\mathrm{{exact}}$ being the exact "
      "parametric margin over the box (Edge Theorem). The weights were fitted once for this servo and reused for every term "
      "and natural frequency ({} fit run, {} weights; mean gap over {:g}--{:g}~Hz: {}; Eq.~15's $W$: {:.2f}~dB, {}). "
      "``Certified'' means that the weight covers the 16-vertex envelope on a dense grid with every local maximum refined, "
      "not an interval proof over the whole box. The minimum-conservatism margin is the largest robust margin among the "
      "certified weights; the vertex envelope used as the weight itself is the floor of the disk model, which no covering "
      "weight can beat, and is not a candidate.",
      EscapeLatex(sv.name), 100 * sv.uncertainty, ctx.study->damping_ratio, a.fn_hz.size(), a.fn_hz.front(), a.fn_hz.back(),
      s.fit_runs, s.weights_fitted, o.fit.band_low_hz, o.fit.band_high_hz, fits, paper_figures.mean_gap_db,
      s.terms.front().paper_certified ? "covers the envelope" : "does not cover the envelope");
  for (const auto& term : s.terms) {
    bool all_one = true;
    for (const auto& p : term.points) all_one = all_one && p.parametric.ratio >= 1.0 && p.best_ratio >= 1.0;
    if (all_one)
      section.latex += fmt::format(" In the {} term every margin is 1 over this range: no weight gives anything away there.",
                                   model::to_string(term.term));
  }
  if (uncertified_points > 0)
    section.latex += fmt::format(" At {} point(s) no weight is certified: there is no minimum-conservatism margin there.",
                                 uncertified_points);
  section.latex += "\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": conservatism at selected natural frequencies (n.c.: not certified, never chosen; "
              "all points in \\texttt{" + EscapeLatex(files.csv) + "}).";
  section.latex += ToLatex(t);
  double lo = 1.0, hi = 0.0;
  for (const auto& term : s.terms)
    for (const auto& p : term.points)
      if (p.best_source != stability::BestWeightSource::kNone) {
        lo = std::min(lo, p.paper_conservatism - p.best_conservatism);
        hi = std::max(hi, p.paper_conservatism - p.best_conservatism);
      }
  section.note = fmt::format("{} fit run(s), {} weights; conservatism won back from Eq. 15 W {:.3f} to {:.3f}; fits {:.2f} s, "
                             "margins {:.2f} s",
                             s.fit_runs, s.weights_fitted, lo, hi, s.fit_time_s, s.margin_time_s);
  return section;
}

}  // namespace rths::report::detail
