// The study analysis `min_conservatism`: for each specimen term, the conservatism 1 - robust /
// parametric of the paper's weight (Eq. 14), the box's true envelope and each fitted order, and the
// minimum-conservatism margin, from one set of weights fitted for the rig.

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

namespace rths::report::detail {

namespace {

std::string Capitalised(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

std::string MinimumLabel(const stability::ConservatismPoint& p) {
  if (p.best_weight == "paper") return "Eq.~15 $W$";
  if (p.best_weight == "fitted_auto_band") return fmt::format("order {} (auto band)", p.best_order);
  return fmt::format("order {}", p.best_order);
}

}  // namespace

// Any SDOF rig, a [[servo]] (its Eq. 1 loop, LoopDescription::FromServo) or a [[loop]]: the
// weights against the margin over the rig's box (stability::ComputeConservatism), which is exact on
// the Eq. 1 family and known by its certified bounds elsewhere, as `rths conservatism` computes it.
Section MinConservatism(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec* sv = a.loop.empty() ? &ctx.study->Servo(a.servo) : nullptr;
  model::LoopDescription loop = sv ? model::LoopDescription::FromServo(sv->Model(), sv->uncertainty) : ctx.study->Loop(a.loop).description;
  const std::string rig = sv ? "servo '" + sv->name + "'" : "loop '" + a.loop + "' (" + loop.source + ")";
  const std::string where = "[[analysis]] '" + a.id + "', " + rig;
  if (loop.is_mdof()) throw std::invalid_argument(where + ": min_conservatism compares weights on an SDOF loop's ratio margin");
  if (loop.Box().size() == 0) throw std::invalid_argument(where + ": nothing is uncertain, so there is no weight to compare");
  if (!loop.damping_ratio) loop.damping_ratio = ctx.study->damping_ratio;
  stability::ConservatismOptions o;
  o.terms = loop.term ? std::vector<model::SpecimenTerm>{*loop.term} : model::AllSpecimenTerms();
  o.margins.natural_frequencies_hz = a.fn_hz;
  o.margins.damping_ratio = *loop.damping_ratio;
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const std::optional<lti::TransferFunction> compensator =
      built.compensated() ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(built.compensator.kind());
  const stability::ConservatismResult r = stability::ComputeConservatism(loop, compensator, cname, o);
  const auto& summaries = r.terms;
  const std::vector<int>& orders = o.orders;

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
  t.header = {"term", "$f_n$ [Hz]", r.exact ? "$p_\\mathrm{exact}$" : "$[p_\\mathrm{lo}, p_\\mathrm{up}]$", "Eq.~15 $W$", "envelope"};
  for (int order : orders) t.header.push_back(fmt::format("order {}", order));
  t.header.push_back("minimum (weight)");
  t.column_spec = "lrr" + std::string(t.header.size() - 4, 'r') + "l";
  t.font_size = "\\scriptsize";
  const auto table_fn = NearestIndices(a.fn_hz, {1.0, 2.0, 5.0, 10.0, 15.0, 20.0});
  int uncertified = 0, uncovered = 0;
  for (std::size_t ti = 0; ti < summaries.size(); ++ti) {
    const auto& s = summaries[ti];
    const std::string name = model::to_string(s.term);
    spec.panel_titles.push_back(Text(Capitalised(name)));
    int style = 0;
    // Each curve its own style of the cycle; the legend (panel 1) names each curve once.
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
    std::vector<double> exact, lo, up, paper, envelope, best, best_ratio;
    double top = 0.0;
    for (const auto& p : s.points) {
      exact.push_back(p.exact ? p.exact->ratio : NAN);
      lo.push_back(p.reference.lower_bound);
      up.push_back(p.reference.upper_bound);
      paper.push_back(p.paper.conservatism);
      envelope.push_back(p.envelope.conservatism);
      best.push_back(p.best_ratio < 0.0 ? NAN : p.best_conservatism);
      best_ratio.push_back(p.best_ratio < 0.0 ? NAN : p.best_ratio);
      uncertified += p.exact || stability::IsCertified(p.reference) ? 0 : 1;
      uncovered += p.best_ratio < 0.0 ? 1 : 0;
      for (double c : {p.paper.conservatism, p.envelope.conservatism})
        if (std::isfinite(c)) top = std::max(top, c);
    }
    if (r.exact) spec.data.AddColumn(name + "_parametric_ratio", exact);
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
    spec.data.AddColumn(name + "_minimum_ratio", best_ratio);
    // Conservatism is >= 0 up to the margins' resolution; a panel where every margin is 1 (all
    // zero) gets a small fixed range instead of gnuplot's empty one.
    spec.panel_y.push_back(Axis{r.exact ? Text{"conservatism 1 - p/p(exact)", "Conservatism $1 - p/p_\\mathrm{exact}$"}
                                        : Text{"conservatism 1 - p/p(lower)", "Conservatism $1 - p/p_\\mathrm{lo}$"},
                                false, 0.0, top < 1e-3 ? std::optional<double>(0.05) : std::nullopt});
    for (auto i : table_fn) {
      const auto& p = s.points[i];
      std::vector<std::string> row = {name, fmt::format("{:g}", p.fn_hz),
                                      p.exact ? FormatFixed(p.exact->ratio, 4)
                                              : fmt::format("[{}, {}]", FormatFixed(p.reference.lower_bound, 4), FormatFixed(p.reference.upper_bound, 4)),
                                      FormatFixed(p.paper.conservatism, 3), FormatFixed(p.envelope.conservatism, 3)};
      for (const auto& m : p.fitted) row.push_back(m.covers_box ? FormatFixed(m.conservatism, 3) : "n.c.");
      row.push_back(p.best_ratio < 0.0 ? "none covers" : FormatFixed(p.best_conservatism, 3) + " (" + MinimumLabel(p) + ")");
      t.rows.push_back(row);
    }
  }
  if (spec.panels == 1) {
    spec.y = spec.panel_y.front();
    spec.panel_y.clear();
  }
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  // summary.json: `rths conservatism`'s results for the rig's loop.
  section.results = {{"loop", LoopJson(loop)}, {"engine", EngineJson(stability::ChooseEngine(loop))}, {"compensator", LoopCompensatorJson(built)}};
  section.results.update(ConservatismJson(r));
  std::string fits;
  for (std::size_t k = 2; k < r.weights.choices.size(); ++k) {
    const auto& f = *r.weights.choices[k].fit;
    fits += fmt::format("{}order {} ({:.2f}~dB, {})", fits.empty() ? "" : ", ", f.order, f.figures.mean_gap_db, f.certified ? "covers" : "does not cover");
  }
  section.latex += fmt::format("{} \\texttt{{{}}} ({}), $\\xi = {:g}$, compensator {}, {} natural frequencies from {:g} to {:g}~Hz. ",
                               sv ? "Servo model" : "Loop", EscapeLatex(sv ? sv->name : a.loop),
                               r.exact ? fmt::format("the Eq.~1 family, $\\pm{:g}\\,\\%$ box", 100 * loop.relative_uncertainty)
                                       : EscapeLatex(stability::ChooseEngine(loop).why_not_eq1),
                               o.margins.damping_ratio, EscapeLatex(cname), a.fn_hz.size(), a.fn_hz.front(), a.fn_hz.back());
  if (r.exact)
    section.latex += "The conservatism of a weight is $1 - p/p_\\mathrm{exact}$, $p_\\mathrm{exact}$ being the exact margin over the box "
                     "(Edge Theorem). ";
  else
    section.latex += "Each weight's robust margin $p$ is set against the certified bounds $[p_\\mathrm{lo}, p_\\mathrm{up}]$ of the margin over "
                     "the box (branch and bound), and its conservatism $1 - p/p_\\mathrm{exact}$ lies in $[1 - p/p_\\mathrm{lo}, 1 - "
                     "p/p_\\mathrm{up}]$; the figure and the table give the lower end, what the weight gives away at least. ";
  section.latex += fmt::format(
      "The weights are Eq.~15's (from the actuator's poles), the true envelope of the box (proven at every frequency: the floor of the disk "
      "model) and Ipopt's fits of orders 1--4 to it, fitted once for the rig and reused for every term and natural frequency (mean gap over "
      "{:g}--{:g}~Hz: {}; Eq.~15's $W$: {:.2f}~dB, {} the envelope). A weight covers the box where $r/|W| \\le 1$ on the fit's dense "
      "certification grid against the true envelope. The minimum is the largest robust margin of a weight that covers the box.",
      o.fit.band_low_hz, o.fit.band_high_hz, fits, r.weights.paper_figures.mean_gap_db,
      r.weights.paper_figures.max_coverage_ratio <= 1.0 ? "covers" : "does not cover");
  for (const auto& s : summaries) {
    bool all_one = true;
    for (const auto& p : s.points) all_one = all_one && p.reference.lower_bound >= 1.0 && p.best_ratio >= 1.0;
    if (all_one)
      section.latex += fmt::format(" In the {} term every margin is 1 over this range: no weight gives anything away there.", model::to_string(s.term));
  }
  if (uncertified > 0) section.latex += fmt::format(" At {} point(s) the bounds are not proven: no conservatism is given there.", uncertified);
  if (uncovered > 0) section.latex += fmt::format(" At {} point(s) no weight covers the box: there is no minimum-conservatism margin there.", uncovered);
  section.latex += "\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": conservatism at selected natural frequencies" + (r.exact ? "" : " against the lower bound (the least it can be)") +
              " (n.c.: the weight does not cover the box, never chosen; all points in \\texttt{" + EscapeLatex(files.csv) + "}).";
  section.latex += ToLatex(t);
  double won_lo = 1.0, won_hi = 0.0;
  for (const auto& s : summaries)
    for (const auto& p : s.points)
      if (p.best_ratio >= 0.0 && std::isfinite(p.paper.conservatism) && std::isfinite(p.best_conservatism)) {
        won_lo = std::min(won_lo, p.paper.conservatism - p.best_conservatism);
        won_hi = std::max(won_hi, p.paper.conservatism - p.best_conservatism);
      }
  section.note = fmt::format("{} terms x {} points; {} fit run(s), {} weights; conservatism won back from Eq. 15 W {:.3f} to {:.3f}; fits {:.2f} s, "
                             "margins {:.2f} s",
                             summaries.size(), a.fn_hz.size(), r.fit_runs, r.weights_fitted, won_lo, won_hi, r.fit_time_s, r.margin_time_s);
  return section;
}

}  // namespace rths::report::detail
