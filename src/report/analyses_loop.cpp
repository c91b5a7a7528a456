// The study analysis `loop_margins`: the margins of a [[loop]] (any actuator, an exact delay, an
// SDOF or MDOF structure) for each compensator. SDOF: margin curves over natural frequency. MDOF:
// a table of stable / specimen_scale_margin / delay_margin_s, the Nyquist plot of L(jw) at the
// design scale, and the specimen scale margin against an extra transport delay.

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "compensation/loop_compensator.hpp"
#include "model/interface_receptance.hpp"
#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "stability/margin_analysis.hpp"
#include "lti/constants.hpp"

namespace rths::report::detail {

namespace {

using lti::kTwoPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Cell(double x, int digits) { return std::isfinite(x) ? FormatFixed(x, digits) : "--"; }

Series Curve(int x_column, int y_column, const Text& title, Series::Draw draw, int style_index) {
  Series s;
  s.x_column = x_column;
  s.y_column = y_column;
  s.title = title;
  s.draw = draw;
  s.style_index = style_index;
  return s;
}

Section SdofLoopMargins(const AnalysisSpec& a, const Context& ctx, const model::LoopDescription& loop, Section section) {
  FigureSpec spec;
  spec.id = a.id;
  spec.legend = "outside right top";
  spec.width_cm = 16.0;
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, a.fn_hz.front(), a.fn_hz.back()};
  spec.y = {{"Allowable ratio p", "Allowable ratio $p$"}, false, 0.0, 1.05};
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  LatexTable t;
  t.header = {"compensator", "$f_n$ [Hz]", "nominal", "robust", "weight", "vertex bound"};
  stability::MarginOptions o;
  o.natural_frequencies_hz = a.fn_hz;
  o.compute_parametric = a.parametric;
  o.damping_ratio = ctx.study->damping_ratio;
  const model::SpecimenTerm term = loop.term.value_or(a.term);
  // Each weight once (a box envelope is a branch and bound per frequency, kept by the weight).
  std::vector<uncertainty::Weight> weights;
  std::string coverage;
  for (const auto& wspec : a.weights) {
    weights.push_back(stability::MakeLoopWeight(wspec, loop));
    coverage += fmt::format(" The weight {} {} ({}).", EscapeLatex(WeightLabel(wspec)),
                            weights.back().covers_box() ? "covers the box" : "does not cover the box, so its robust margin is not certified over the box",
                            EscapeLatex(weights.back().coverage()));
  }
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"curves", nlohmann::json::array()}};
  const double damping_ratio = loop.damping_ratio.value_or(o.damping_ratio);
  const std::size_t bar_steps = a.compensators.size() * a.weights.size();
  auto bar = AnalysisBar(a, bar_steps, ctx);
  std::size_t bar_step = 0;
  const int compensators = static_cast<int>(a.compensators.size());
  for (int ci = 0; ci < compensators; ++ci) {
    const std::string& name = a.compensators[static_cast<std::size_t>(ci)];
    const LoopCompensatorOf b = BuildLoopCompensator(loop, name);
    for (std::size_t wi = 0; wi < a.weights.size(); ++wi) {
      bar.Update(bar_step++);
      const std::string& wspec = a.weights[wi];
      const uncertainty::Weight& weight = weights[wi];
      const auto c = stability::ComputeMarginCurve(loop, term, weight, b.continuous, name, o);
      nlohmann::json curve = MarginCurveJson(c, damping_ratio);
      curve["compensator_design"] = b.design;
      results["curves"].push_back(std::move(curve));
      std::vector<double> nominal, robust, vertex;
      for (const auto& p : c.points) {
        nominal.push_back(p.nominal.scale);
        robust.push_back(p.robust ? p.robust->ratio : kNaN);
        vertex.push_back(p.vertex_bound ? p.vertex_bound->scale : kNaN);
      }
      // With one compensator the legend need not repeat it (the caption names it).
      const std::string label =
          a.compensators.size() > 1 ? (name == "none" ? "uncompensated" : CompensatorLabel(name)) + ", " : std::string();
      // Methods as in the margin curves: 0 nominal, 1 robust with the first weight, 2 the vertex
      // bound, 2 + k robust with weight k.
      auto add = [&](const std::string& column, const std::vector<double>& y, const std::string& title, int method) {
        Series s = Curve(fc, spec.data.AddColumn(column, y), title, Series::Draw::kLines, 0);
        StyleCompensatorCurve(&s, ci, compensators, method);
        spec.series.push_back(s);
      };
      if (wi == 0) {
        add(name + "_nominal", nominal, label + "nominal", 0);
        if (a.parametric) add(name + "_vertex_bound", vertex, label + "vertex bound", 2);
      }
      add(name + "_robust_" + wspec, robust, label + "robust (" + WeightLabel(wspec) + ")", wi == 0 ? 1 : 2 + static_cast<int>(wi));
      for (std::size_t i : NearestIndices(a.fn_hz, {a.fn_hz.front(), a.fn_hz[a.fn_hz.size() / 2], a.fn_hz.back()}))
        t.rows.push_back({EscapeLatex(b.design), FormatFixed(a.fn_hz[i], 2), Cell(nominal[i], 4), Cell(robust[i], 4), EscapeLatex(WeightLabel(wspec)),
                          Cell(vertex[i], 4)});
    }
  }
  bar.Update(bar_steps);
  FitRatioAxisTop(spec, "fn_hz");
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  section.results = std::move(results);
  std::string compensator_names;
  for (const auto& name : a.compensators)
    compensator_names += (compensator_names.empty() ? "" : ", ") + (name == "none" ? std::string("uncompensated") : CompensatorLabel(name));
  section.latex += fmt::format("The {} margin of the loop {} ({}; actuator given as {}, transport delay {:g}~ms, exact in the crossing "
                               "condition). The vertex bound is the smallest margin over the corners of the uncertainty box: an "
                               "upper bound of the margin over the box, not a certified lower bound.{}\n\n",
                               model::to_string(term), EscapeLatex(a.loop), EscapeLatex(compensator_names),
                               EscapeLatex(model::to_string(loop.actuator.form)), 1e3 * loop.actuator.delay_s, coverage);
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": margins at three natural frequencies.";
  t.label = "tab:" + a.id;
  section.latex += ToLatex(t);
  section.note = fmt::format("{} compensator(s), {} natural frequencies", a.compensators.size(), a.fn_hz.size());
  return section;
}

Section MdofLoopMargins(const AnalysisSpec& a, const Context& ctx, const model::LoopDescription& loop, Section section) {
  const lti::Polynomial z = loop.ImpedanceAt();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, z);
  const lti::TransferFunction g = loop.ActuatorAt();
  LatexTable t;
  t.header = {"compensator", "stable", "scale margin", "crossing [Hz]", "delay margin [ms]", "vertex bound"};
  FigureSpec nyquist;
  nyquist.id = a.id + "_nyquist";
  nyquist.legend = "outside right top";
  nyquist.width_cm = 16.0;
  nyquist.height_cm = 10.0;
  nyquist.x = {{"Re L(jω)", "$\\mathrm{Re}\\,L(j\\omega)$"}, false, -2.5, 1.0};
  nyquist.y = {{"Im L(jω)", "$\\mathrm{Im}\\,L(j\\omega)$"}, false, -2.0, 2.0};
  FigureSpec delay;
  delay.id = a.id + "_delay";
  delay.legend = "outside right top";
  delay.width_cm = 16.0;
  delay.x = {{"Extra transport delay [ms]", "Extra transport delay [ms]"}, false, 0.0, 20.0};
  delay.y = {{"Specimen scale margin λ", "Specimen scale margin $\\lambda$"}, false, 0.0, std::nullopt};
  std::vector<double> extra_ms;
  for (int i = 0; i <= 80; ++i) extra_ms.push_back(20.0 * i / 80.0);
  const int dx = delay.data.AddColumn("extra_delay_ms", extra_ms);
  const int n_w = 3000;
  std::vector<double> w;
  for (int i = 0; i < n_w; ++i) w.push_back(kTwoPi * 0.1 * std::pow(1e4, static_cast<double>(i) / (n_w - 1)));
  int style = 0;
  std::string stable_list, unstable_list;
  stability::MarginOptions o;
  o.compute_parametric = a.parametric;
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"compensators", nlohmann::json::array()}};
  ForEachCompensator(a, ctx, [&](const std::string& name) {
    const LoopCompensatorOf b = BuildLoopCompensator(loop, name);
    const auto s = stability::ComputeMdofLoop(loop, b.continuous, name, o);
    nlohmann::json entry = {{"compensator", name}, {"compensator_design", b.design}};
    entry.update(MdofLoopJson(s, o.mdof_scale_max));
    results["compensators"].push_back(std::move(entry));
    t.rows.push_back({EscapeLatex(b.design), s.stable ? "yes" : "\\textbf{no}",
                      s.specimen_scale.limited ? FormatFixed(s.specimen_scale.scale, 3) : fmt::format("$>{:g}$", o.mdof_scale_max),
                      Cell(s.specimen_scale.crossing_frequency_hz, 2), s.delay.stable ? Cell(1e3 * s.delay.delay_margin_s, 2) : "--",
                      s.vertex_bound ? FormatFixed(s.vertex_bound->scale, 3) : "--"});
    (s.stable ? stable_list : unstable_list) += (name == "none" ? std::string("uncompensated") : CompensatorLabel(name)) + ", ";
    const stability::DelayedAffineLoop l = stability::MakeMdofLoop(g, loop.actuator.delay_s, h, z, b.continuous);
    std::vector<double> re, im;
    for (double x : w) {
      const std::complex<double> v = l.Loop(x, 1.0);
      const bool in_view = std::abs(v) < 4.0;
      re.push_back(in_view ? v.real() : kNaN);
      im.push_back(in_view ? v.imag() : kNaN);
    }
    const std::string label = name == "none" ? "uncompensated" : CompensatorLabel(name);
    const int rc = nyquist.data.AddColumn(name + "_re", re);
    const int ic = nyquist.data.AddColumn(name + "_im", im);
    nyquist.series.push_back(Curve(rc, ic, label, Series::Draw::kLines, style));
    std::vector<double> margins;
    for (double e : extra_ms) {
      auto shifted = l;
      shifted.delay_s += 1e-3 * e;
      stability::ScaleMarginOptions so;
      so.scale_max = o.mdof_scale_max;
      const auto m = stability::ComputeScaleMargin(shifted, so);
      margins.push_back(m.limited ? m.scale : kNaN);
    }
    const int mc = delay.data.AddColumn(name + "_specimen_scale_margin", margins);
    delay.series.push_back(Curve(dx, mc, label, Series::Draw::kLines, style));
    ++style;
  });
  // The critical point -1 and the design scale lambda = 1.
  {
    std::vector<double> pad(static_cast<std::size_t>(n_w), kNaN), pad_im(static_cast<std::size_t>(n_w), kNaN);
    pad[0] = -1.0;
    pad_im[0] = 0.0;
    const int px = nyquist.data.AddColumn("critical_re", pad);
    const int py = nyquist.data.AddColumn("critical_im", pad_im);
    Series critical = Curve(px, py, Text("critical point -1", "critical point $-1$"), Series::Draw::kPoints, style);
    critical.point = 3;  // a star: the curves take the first markers of the cycle
    critical.line_width = 1.5;
    critical.point_size = 1.6;
    critical.colour = "#000000";
    nyquist.series.push_back(critical);
    const int one = delay.data.AddColumn("design_scale", std::vector<double>(extra_ms.size(), 1.0));
    Series design = Curve(dx, one, Text("design scale λ = 1", "design scale $\\lambda = 1$"), Series::Draw::kLines, style);
    // A thin black short-dashed reference line without markers, unlike every curve.
    design.colour = "#000000";
    design.line_width = 1.0;
    design.dash = 7;
    design.point = -1;
    delay.series.push_back(design);
  }
  const FigureFiles fn = AddFigureAndData(nyquist, ctx, &section);
  const FigureFiles fd = AddFigureAndData(delay, ctx, &section);
  section.results = std::move(results);
  auto trim = [](std::string s) { return s.size() >= 2 ? s.substr(0, s.size() - 2) : s; };
  section.latex += fmt::format(
      "The loop {} couples a {}-DOF numerical substructure (the structure minus the nominal specimen at DOF {}) with the physical "
      "specimen $Z_e(s)$ through the actuator ({}; transport delay {:g}~ms). At the design scale $\\lambda = 1$ it is stable with: "
      "{}; unstable with: {}. The specimen scale margin is the largest $\\lambda$ with the loop stable on $[0, \\lambda]$; the "
      "delay margin is the extra transport delay that destabilises it at $\\lambda = 1$ (gain crossovers of $L$ found exactly). "
      "The vertex bound is the smallest specimen scale margin over the corners of the parameter box (numerical substructure "
      "nominal): an upper bound, not certified.\n\n",
      EscapeLatex(a.loop), loop.mdof->dofs(), loop.mdof->interface_dof + 1, EscapeLatex(model::to_string(loop.actuator.form)),
      1e3 * loop.actuator.delay_s, stable_list.empty() ? "none" : EscapeLatex(trim(stable_list)),
      unstable_list.empty() ? "none" : EscapeLatex(trim(unstable_list)));
  t.caption = EscapeLatex(a.title) + ": stability at $\\lambda = 1$, specimen scale and delay margins.";
  t.label = "tab:" + a.id;
  t.column_spec = "p{4.6cm}lrrrr";
  section.latex += ToLatex(t);
  section.latex += FigureLatex(fn, "Nyquist plot of $L(j\\omega)$ at $\\lambda = 1$ near the critical point, " + EscapeLatex(a.loop) + ".",
                               nyquist.id);
  section.latex += FigureLatex(fd, "Specimen scale margin against an extra transport delay, " + EscapeLatex(a.loop) + ".", delay.id);
  section.note = fmt::format("MDOF {} DOF; stable with: {}", loop.mdof->dofs(), stable_list.empty() ? "none" : trim(stable_list));
  return section;
}

}  // namespace

LoopCompensatorOf BuildLoopCompensator(const model::LoopDescription& loop, const std::string& name) {
  const auto c = compensation::MakeLoopCompensator(loop, name);
  LoopCompensatorOf b;
  b.name = name;
  if (c.compensated()) {
    b.continuous = c.compensator.continuous();
    b.discrete = c.compensator.discrete();
  }
  b.design = c.choice.Describe() + (c.compensated() && c.choice.source != compensation::DelaySource::kNone
                                        ? fmt::format(" at {:g} Hz", c.choice.options.sample_rate_hz)
                                        : std::string());
  return b;
}

Section LoopMargins(const AnalysisSpec& a, const Context& ctx) {
  const model::LoopDescription& loop = ctx.study->Loop(a.loop).description;
  Section section;
  section.latex = Heading(a);
  if (loop.is_mdof()) return MdofLoopMargins(a, ctx, loop, section);
  if (a.fn_hz.empty()) throw std::invalid_argument("[[analysis]] '" + a.id + "': an SDOF loop needs fn_hz");
  return SdofLoopMargins(a, ctx, loop, section);
}

}  // namespace rths::report::detail
