// The compensator_design analysis: the best design of each compensator at each natural
// frequency beside the paper setting, the margin against the free parameter (LAE, IC), the PLC's
// (W1, W2) map with its feasible region, the Pareto front of margin against noise gain, and a
// virtual RTHS of the best design beside the paper setting.

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "design/compensator_design.hpp"
#include "uncertainty/weight_spec.hpp"
#include "simulation/virtual_rths.hpp"
#include "compensation/loop_compensator.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/sampled_data_scale_margin.hpp"

namespace rths::report::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string FamilyLabel(design::DesignFamily f) {
  switch (f) {
    case design::DesignFamily::kLae: return "LAE";
    case design::DesignFamily::kIc: return "IC";
    case design::DesignFamily::kPlc: return "PLC";
    case design::DesignFamily::kCustomFamily: return "custom family";
  }
  return "?";
}

// The parameter's symbol for tables and figure labels (no underscores: gnuplot reads them as subscripts).
std::string Symbol(design::FreeParameter p) {
  switch (p) {
    case design::FreeParameter::kLeadTime: return "tau [ms]";
    case design::FreeParameter::kDelaySteps: return "n";
    case design::FreeParameter::kW1: return "W1";
    case design::FreeParameter::kW2: return "W2";
    case design::FreeParameter::kLeadSteps: return "L";
    case design::FreeParameter::kCurvature: return "kappa";
    default: return design::to_string(p);
  }
}

std::string Values(const design::DesignSummary& s, const std::vector<double>& v) {
  std::string out;
  for (std::size_t i = 0; i < s.parameters.size(); ++i) {
    const auto p = s.parameters[i];
    const double x = p == design::FreeParameter::kLeadTime ? 1e3 * v[i] : v[i];
    const std::string name = Symbol(p);
    out += (out.empty() ? "" : ", ") + fmt::format("{} = {:.4g}", name, x);
  }
  return out;
}

// The design's free parameter in steps (LAE tau / dt, IC n) for the one-parameter figure.
double Steps(const design::DesignSummary& s, double value, double sample_rate_hz) {
  return s.parameters.front() == design::FreeParameter::kLeadTime ? value * sample_rate_hz : value;
}

// What the design analysis's figures share: the study's inputs and the designs made.
struct DesignFigures {
  const AnalysisSpec& a;
  const Context& ctx;
  const model::LoopDescription& loop;  // a [[servo]] written as its loop, or a [[loop]]
  const uncertainty::Weight& weight;
  const design::DesignOptions& base;
  double fn_mid;
  const std::vector<std::string>& families;
  const std::vector<design::DesignSummary>& middle;  // the designs at fn_mid, per family
  const std::vector<design::DesignSummary>& all;     // every feasible design
  Section& section;
};

// The margin against the one free parameter of LAE and IC, at the middle natural frequency.
void ParameterFigure(DesignFigures& d) {
  const AnalysisSpec& a = d.a;
  const Context& ctx = d.ctx;
  const design::DesignOptions& base = d.base;
  const double fn_mid = d.fn_mid;
  const std::vector<design::DesignSummary>& middle = d.middle;
  Section& section = d.section;
  {
    FigureSpec spec;
    spec.id = a.id + "_parameter";
    spec.x = {{"Lead [steps]: LAE τ/Δt, IC n", "Lead [steps]: LAE $\\tau/\\Delta t$, IC $n$"}, false, std::nullopt, std::nullopt};
    spec.y = {{"Margin (" + design::MarginName(base.objective) + ")", "Margin (" + design::MarginName(base.objective) + ")"}, false, 0.0, 1.05};
    // Above the plot: the scan points fill its corners.
    spec.legend = "above";
    spec.height_cm = 10.0;
    spec.png_height_px = 700;
    int style = 0;
    for (const auto& s : middle) {
      if (s.parameters.size() != 1) continue;
      std::vector<double> x, feasible, infeasible;
      for (const auto& p : s.scan) {
        x.push_back(Steps(s, p.values[0], base.sample_rate_hz));
        feasible.push_back(p.feasible ? p.margin : kNaN);
        infeasible.push_back(!p.feasible ? p.margin : kNaN);
      }
      const std::string tag = design::to_string(s.family);
      const int xc = spec.data.AddColumn(tag + "_steps", x);
      Series f;
      f.x_column = xc;
      f.y_column = spec.data.AddColumn(tag + "_margin_feasible", feasible);
      f.title = Text(FamilyLabel(s.family) + ", meets the constraints");
      f.draw = Series::Draw::kLinesPoints;
      f.style_index = style;
      spec.series.push_back(f);
      Series g = f;
      g.y_column = spec.data.AddColumn(tag + "_margin_infeasible", infeasible);
      g.title = Text(FamilyLabel(s.family) + ", breaks a constraint");
      g.draw = Series::Draw::kPoints;
      g.thin = true;
      spec.series.push_back(g);
      Series best;
      best.x_column = spec.data.AddColumn(tag + "_best_steps", std::vector<double>(x.size(), kNaN));
      spec.data.columns[static_cast<std::size_t>(best.x_column)][0] = Steps(s, s.best.values[0], base.sample_rate_hz);
      best.y_column = spec.data.AddColumn(tag + "_best_margin", std::vector<double>(x.size(), kNaN));
      spec.data.columns[static_cast<std::size_t>(best.y_column)][0] = s.best.margin;
      best.title = Text(FamilyLabel(s.family) + " optimum");
      best.draw = Series::Draw::kPoints;
      best.style_index = style + 2;
      best.line_width = 4.0;
      spec.series.push_back(best);
      ++style;
    }
    if (!spec.series.empty()) {
      const FigureFiles files = AddFigure(spec, ctx, &section);
      section.latex += FigureLatex(files, fmt::format("Margin against the free parameter at $f_n = {:g}$~Hz (scan points), with the "
                                                      "optimum after refinement.", fn_mid),
                                   "fig:" + spec.id);
    }
  }
}

// The PLC's (W1, W2) map: feasible, infeasible and unstable scan points, optimum and Eq. 20.
void PlcMapFigures(DesignFigures& d) {
  const AnalysisSpec& a = d.a;
  const Context& ctx = d.ctx;
  const double fn_mid = d.fn_mid;
  const std::vector<design::DesignSummary>& middle = d.middle;
  Section& section = d.section;
  for (const auto& s : middle) {
    if (s.family != design::DesignFamily::kPlc) continue;
    FigureSpec spec;
    spec.id = a.id + "_plc_map";
    spec.x = {{"W1", "$W_1$"}, false, s.ranges[0].lower, s.ranges[0].upper};
    spec.y = {{"W2", "$W_2$"}, false, s.ranges[1].lower, s.ranges[1].upper};
    // Above the map: the scan points fill it.
    spec.legend = "above";
    spec.height_cm = 11.0;
    spec.png_height_px = 760;
    std::vector<double> w1, w2, good, bad, unstable, high;
    double best_margin = 0.0;
    for (const auto& p : s.scan)
      if (p.feasible) best_margin = std::max(best_margin, p.margin);
    for (const auto& p : s.scan) {
      w1.push_back(p.values[0]);
      w2.push_back(p.values[1]);
      good.push_back(p.feasible ? p.values[1] : kNaN);
      high.push_back(p.feasible && p.margin >= 0.95 * best_margin ? p.values[1] : kNaN);
      bad.push_back(!p.feasible && p.stable ? p.values[1] : kNaN);
      unstable.push_back(!p.stable ? p.values[1] : kNaN);
    }
    const int xc = spec.data.AddColumn("w1", w1);
    spec.data.AddColumn("w2", w2);
    auto add = [&](const std::string& col, std::vector<double> y, const std::string& title, int style, bool thin) {
      Series r;
      r.x_column = xc;
      r.y_column = spec.data.AddColumn(col, std::move(y));
      r.title = Text(title);
      r.draw = Series::Draw::kPoints;
      r.style_index = style;
      r.thin = thin;
      spec.series.push_back(r);
    };
    add("w2_unstable", unstable, "unstable compensator", 3, true);
    add("w2_infeasible", bad, "breaks a constraint", 2, false);
    add("w2_feasible", good, "meets the constraints", 1, false);
    add("w2_within_5pct", high, "within 5 % of the best scanned margin", 0, false);
    auto single = [&](const std::string& name, double x, double y, const std::string& title, int style) {
      Series r;
      std::vector<double> cx(w1.size(), kNaN), cy(w1.size(), kNaN);
      cx[0] = x, cy[0] = y;
      r.x_column = spec.data.AddColumn(name + "_w1", cx);
      r.y_column = spec.data.AddColumn(name + "_w2", cy);
      r.title = Text(title);
      r.draw = Series::Draw::kPoints;
      r.style_index = style;
      r.line_width = 5.0;
      r.colour = "#000000";
      spec.series.push_back(r);
    };
    single("optimum", s.best.values[0], s.best.values[1], fmt::format("optimum (margin {:.4f})", s.best.margin), 4);
    single("paper", s.paper.values[0], s.paper.values[1], fmt::format("Eq. 20, W1 = 3, W2 = 2 (margin {:.4f})", s.paper.margin), 5);
    const FigureFiles files = AddFigure(spec, ctx, &section);
    section.latex += FigureLatex(files, fmt::format("PLC designs at $f_n = {:g}$~Hz over $(W_1, W_2)$: the scan's feasible region, "
                                                    "its best points and the optimum.", fn_mid),
                                 "fig:" + spec.id);
  }
}

// The Pareto front of margin against noise gain: LAE (else the first compensator) designed with |C(-1)| <= H, H swept.
void ParetoFigure(DesignFigures& d) {
  const AnalysisSpec& a = d.a;
  const Context& ctx = d.ctx;
  const model::LoopDescription& loop = d.loop;
  const uncertainty::Weight& weight = d.weight;
  const design::DesignOptions& base = d.base;
  const double fn_mid = d.fn_mid;
  const std::vector<std::string>& families = d.families;
  Section& section = d.section;
  {
    design::DesignOptions o = base;
    o.family = std::find(families.begin(), families.end(), "lae") != families.end() ? design::DesignFamily::kLae
                                                                                   : design::ParseDesignFamily(families.front());
    o.evaluate_infeasible = false;
    o.constraints.max_hf_gain = std::numeric_limits<double>::infinity();
    const auto free = design::DesignCompensator(loop, weight, fn_mid, o);
    if (free.status == design::DesignStatus::kOk) {
      std::vector<double> h, margin, lead;
      // From the smallest noise gain of a scanned design that meets the other constraints to the
      // unconstrained design's.
      double lowest = free.best.hf_gain;
      for (const auto& p : free.scan)
        if (p.feasible) lowest = std::min(lowest, p.hf_gain);
      lowest = std::max(lowest, 1.0);
      const int n = 12;
      for (int i = 0; i < n; ++i) {
        o.constraints.max_hf_gain = std::exp(std::log(lowest) + (std::log(free.best.hf_gain) - std::log(lowest)) * i / (n - 1));
        const auto s = design::DesignCompensator(loop, weight, fn_mid, o);
        if (s.status != design::DesignStatus::kOk) continue;
        h.push_back(s.best.hf_gain);
        margin.push_back(s.best.margin);
        lead.push_back(s.best.values[0]);
      }
      FigureSpec spec;
      spec.id = a.id + "_pareto";
      spec.x = {{"Noise gain |C(-1)|", "Noise gain $|C(-1)|$"}, true, std::nullopt, std::nullopt};
      spec.y = {{"Margin (" + design::MarginName(base.objective) + ")", "Margin (" + design::MarginName(base.objective) + ")"}, false, 0.0, 1.05};
      spec.legend = "top left";  // the margin grows with the noise gain
      const int xc = spec.data.AddColumn("hf_gain", h);
      Series r;
      r.x_column = xc;
      r.y_column = spec.data.AddColumn("margin", margin);
      r.title = Text("best " + FamilyLabel(o.family) + " with |C(-1)| <= H", "best " + FamilyLabel(o.family) + " with $|C(-1)| \\le H$");
      r.draw = Series::Draw::kLinesPoints;
      spec.series.push_back(r);
      spec.data.AddColumn(design::to_string(free.parameters.front()), lead);
      const FigureFiles files = AddFigure(spec, ctx, &section);
      section.latex += FigureLatex(files, fmt::format("Pareto front of margin against noise gain at $f_n = {:g}$~Hz: the {} "
                                                      "designed under $|C(-1)| \\le H$ for {} values of $H$ (other constraints as above).",
                                                      fn_mid, EscapeLatex(FamilyLabel(o.family)), h.size()),
                                   "fig:" + spec.id);
    }
  }
}

// A virtual RTHS of a best design beside its paper setting, at a ratio between their margins.
void DesignVirtualRths(DesignFigures& d) {
  const AnalysisSpec& a = d.a;
  const Context& ctx = d.ctx;
  const model::LoopDescription& loop = d.loop;
  const design::DesignOptions& base = d.base;
  const std::vector<design::DesignSummary>& all = d.all;
  Section& section = d.section;
  if (!a.ground_motion.empty()) {
    // The design that gains most over its paper setting in the exact sampled-data nominal margin
    // (the virtual RTHS is that discrete-time loop with the nominal actuator), run at a ratio
    // between the two: the paper setting beyond its margin, the design within it.
    const design::DesignSummary* shown = nullptr;
    double paper_nominal = 0.0, design_nominal = 0.0;
    const stability::LoopSampledDataOptions sd = stability::SampledDataOptionsOf(loop, model::IntegrationScheme::kCentralDifference);
    const lti::TransferFunction plant = loop.PlantAt();
    auto sampled_margin = [&](double fn, const lti::TransferFunction& c) {
      return stability::ComputeSampledDataScaleMargin(
                 stability::BuildSdofSampledDataLoop(plant, loop.actuator.delay_s, {fn, base.damping_ratio}, base.term, c, sd))
          .ratio;
    };
    for (const auto& s : all) {
      const double pn = sampled_margin(s.fn_hz, compensation::MakeCompensator(s.paper_compensator).discrete());
      const double dn = sampled_margin(s.fn_hz, s.discrete);
      if (!shown || dn - pn > design_nominal - paper_nominal) shown = &s, paper_nominal = pn, design_nominal = dn;
    }
    if (shown) {
      const double fn_run = shown->fn_hz;
      const auto excitation = StudyExcitation(a, ctx, base.sample_rate_hz);
      const double p = !a.ratios.empty() ? a.ratios.front() : 0.5 * (paper_nominal + design_nominal);
      FigureSpec spec;
      spec.id = a.id + "_virtual_rths";
      spec.panels = 2;
      spec.height_cm = 9.0;
      spec.png_height_px = 560;
      spec.x = {{"Time [s]", "Time [s]"}, false, 0.0, excitation.duration_s()};
      spec.legend = "above";  // a time history leaves no corner free
      const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(base.sample_rate_hz / 400.0)));
      std::vector<double> time;
      for (std::size_t k = 0; k < excitation.size(); k += stride) time.push_back(k * excitation.time_step_s);
      const int tc = spec.data.AddColumn("time_s", time);
      LatexTable vt;
      vt.caption = fmt::format("Virtual RTHS at $f_n = {:g}$~Hz, ratio $p = {:.3f}$, El Centro scaled to {:g}~m/s$^2$, nominal "
                               "actuator; sampled-data margin: the exact nominal margin of this discrete-time loop.", fn_run, p, a.pga);
      vt.header = {EscapeLatex(FamilyLabel(shown->family)), "margin", "sampled-data margin", "verdict", "growth rate [1/s]", "tracking NRMSE"};
      vt.column_spec = "lrrlrr";
      int panel = 0;
      for (const auto* which : {"paper", "design"}) {
        ++panel;
        const bool is_design = std::string(which) == "design";
        compensation::CompensatorOptions c = is_design ? shown->compensator : shown->paper_compensator;
        c.allow_unstable = false;
        simulation::VirtualRthsOptions vo;
        vo.sample_rate_hz = base.sample_rate_hz;
        vo.conventions = loop.sampled_data;
        const auto r = simulation::MakeVirtualRths(loop, compensation::MakeCompensator(c).discrete(), excitation, vo,
                                                   simulation::SdofSite{{fn_run, base.damping_ratio}, base.term})
                           .Run(p);
        std::vector<double> ref(time.size(), kNaN), xm(time.size(), kNaN);
        double peak = 0.0;
        for (std::size_t i = 0; i < time.size(); ++i) {
          if (i * stride < r.histories.reference_displacement.size()) ref[i] = 1e3 * r.histories.reference_displacement[i * stride];
          if (i * stride < r.histories.achieved_displacement.size()) xm[i] = 1e3 * r.histories.achieved_displacement[i * stride];
          if (std::isfinite(ref[i])) peak = std::max(peak, std::fabs(ref[i]));
        }
        Series sr;
        sr.x_column = tc;
        sr.y_column = spec.data.AddColumn(std::string("reference_mm_") + which, ref);
        sr.title = Text(panel == 1 ? "whole structure (reference)" : "");
        sr.colour = "#a0a0a0";
        sr.line_width = 2.5;
        sr.y_axis = panel;
        spec.series.push_back(sr);
        Series sx = sr;
        sx.y_column = spec.data.AddColumn(std::string("achieved_mm_") + which, xm);
        sx.title = Text(panel == 1 ? "achieved x_m (virtual RTHS)" : "", panel == 1 ? "achieved $x_m$ (virtual RTHS)" : "");
        sx.colour = "#000000";
        sx.line_width = 1.0;
        sx.style_index = 1;  // its own dash and markers: the two curves coincide where the test tracks well
        spec.series.push_back(sx);
        const double m = is_design ? shown->best.margin : shown->paper.margin;
        spec.panel_y.push_back(Axis{{"x [mm]", "$x$ [mm]"}, false, -2.0 * std::max(peak, 1e-6), 2.0 * std::max(peak, 1e-6)});
        const double mn = is_design ? design_nominal : paper_nominal;
        spec.panel_titles.push_back(Text(fmt::format("{} {} ({}): sampled-data margin {:.3f}, p = {:.3f}: {}", FamilyLabel(shown->family),
                                                     which, Values(*shown, is_design ? shown->best.values : shown->paper.values), mn, p,
                                                     r.stable ? "stable" : "unstable")));
        vt.rows.push_back({which, FormatFixed(m, 4), FormatFixed(mn, 4), r.stable ? "stable" : "\\textbf{unstable}",
                           fmt::format("{:+.3f}", r.verdict.growth_rate_per_s), fmt::format("{:.3f}", r.tracking_nrmse)});
      }
      section.latex += ToLatex(vt);
      const FigureFiles files = AddFigure(spec, ctx, &section);
      section.latex += FigureLatex(files, fmt::format("Virtual RTHS of the paper-setting {0} (top) and the designed {0} (bottom) at "
                                                      "$f_n = {1:g}$~Hz under El Centro, nominal actuator.", EscapeLatex(FamilyLabel(shown->family)), fn_run),
                                   "fig:" + spec.id);
    }
  }
}

}  // namespace

Section CompensatorDesignAnalysis(const AnalysisSpec& a, const Context& ctx) {
  // One rig, one path: a [[servo]] is written as its loop (LoopDescription::FromServo, at the
  // study's rate and damping ratio, its weights those of the paper's box) and a [[loop]] is read
  // as it is (its rate, damping ratio, term and weights: `rths design --loop`). The designs are
  // design::DesignCompensator of the loop, which takes the Eq. 1 family's fast path itself.
  const std::string where = "[[analysis]] '" + a.id + "' in " + ctx.study->file;
  const std::string& wspec = FirstWeight(a);
  model::LoopDescription loop;
  std::unique_ptr<uncertainty::Weight> weight;
  int delay_steps = 0;
  model::SpecimenTerm term = a.term;
  if (!a.loop.empty()) {
    loop = ctx.study->Loop(a.loop).description;
    if (loop.is_mdof())
      throw std::invalid_argument(where + ": loop '" + a.loop + "' is MDOF; a compensator_design tunes a compensator for an SDOF loop (a "
                                          "specimen term at fn_hz; an MDOF loop's controller: `rths design --loop` or an evaluation)");
    if (!loop.damping_ratio) loop.damping_ratio = ctx.study->damping_ratio;
    term = loop.term.value_or(a.term);
    try {
      weight = std::make_unique<uncertainty::Weight>(stability::MakeLoopWeight(wspec, loop));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + ": weights: " + e.what());
    }
    // The one resolution of every command: the loop file's delay keys, else the estimated delay
    // of its actuator (transport delay included), in whole samples.
    compensation::CompensatorSettings ic = compensation::LoopCompensatorSettings(loop);
    ic.kind = compensation::CompensatorKind::kIc;
    delay_steps = compensation::CompensatorOptionsFor(loop.ActuatorAt(), loop.actuator.delay_s, ic).options.DelaySteps();
  } else {
    const ServoSpec& sv = ctx.study->Servo(a.servo);
    const model::ServoModel servo = sv.Model();
    loop = model::LoopDescription::FromServo(servo, sv.uncertainty);
    loop.damping_ratio = ctx.study->damping_ratio;
    loop.compensator.sample_rate_hz = ctx.study->sample_rate_hz;
    weight = std::make_unique<uncertainty::Weight>(StudyWeight(wspec, loop));
    // The one resolution of every command and analysis: the servo's keys, the study's
    // [defaults] delay_steps, else the servo's estimated delay (in whole samples).
    delay_steps = CompensatorChoiceFor("ic", sv, *ctx.study).options.DelaySteps();
  }
  Section section;
  section.latex = Heading(a);
  design::DesignOptions base;
  base.term = term;
  base.damping_ratio = *loop.damping_ratio;
  base.sample_rate_hz = loop.compensator.sample_rate_hz;
  base.delay_steps = delay_steps;
  base.constraints.max_pole_radius = a.max_pole_radius;
  base.constraints.max_hf_gain = a.max_hf_gain;
  base.constraints.max_tracking_error = a.max_tracking_error;
  base.constraints.tracking_band_hz = a.tracking_band_hz;
  base.evaluate_infeasible = true;
  std::vector<std::string> families = a.compensators;
  if (families.size() == 1 && families.front() == "none") families = {"lae", "ic", "plc"};
  const double fn_mid = a.fn_hz[a.fn_hz.size() / 2];

  std::string constraints;
  auto add_constraint = [&](const std::string& text) { constraints += (constraints.empty() ? "" : ", ") + text; };
  if (std::isfinite(a.max_pole_radius)) add_constraint(fmt::format("poles inside $|z| \\le {:g}$", a.max_pole_radius));
  if (std::isfinite(a.max_hf_gain)) add_constraint(fmt::format("$|C(-1)| \\le {:g}$", a.max_hf_gain));
  if (std::isfinite(a.max_tracking_error))
    add_constraint(fmt::format("$\\max_{{0<f\\le {:g}\\,\\mathrm{{Hz}}}} |C G - 1| \\le {:g}$", a.tracking_band_hz, a.max_tracking_error));
  section.latex += fmt::format(
      "Each compensator's free parameters (LAE: lead time $\\tau$; IC: delay steps $n$; PLC: $W_1, W_2$ at $\\alpha = {}$) are "
      "chosen to maximise the {} margin ({}) at each natural frequency: a scan of the parameters, then a pattern search from the "
      "best feasible points. Constraints: {}. Every margin is recomputed by the path of \\texttt{{rths margin}}.\n\n",
      base.delay_steps, design::MarginName(base.objective), EscapeLatex(WeightLabel(wspec)),
      constraints.empty() ? "a stable compensator only" : constraints);

  LatexTable t;
  t.caption = "Best design of each compensator and natural frequency beside the paper setting.";
  t.header = {"compensator", "$f_n$ [Hz]", "margin", "paper", "parameters", "$|z|_{\\max}$", "$|C(-1)|$", "track.\\ err.", "active"};
  t.column_spec = "lrrr>{\\raggedright\\arraybackslash}p{3.2cm}rrr>{\\raggedright\\arraybackslash}p{1.9cm}";
  t.font_size = "\\scriptsize";
  // summary.json: the loop, its engine and every design as `rths design` writes it.
  nlohmann::json design_json = nlohmann::json::array();
  std::vector<design::DesignSummary> middle;  // the designs at fn_mid, per family
  std::vector<design::DesignSummary> all;     // every feasible design
  auto bar = AnalysisBar(a, families.size() * a.fn_hz.size(), ctx);
  std::size_t designs = 0;
  for (const auto& name : families) {
    design::DesignOptions o = base;
    o.family = design::ParseDesignFamily(name);
    for (double fn : a.fn_hz) {
      bar.Update(designs++);
      const auto s = [&] {
        try {
          return design::DesignCompensator(loop, *weight, fn, o);
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument(where + ": " + e.what());
        }
      }();
      if (bar.active())
        bar.Print("  " + s.BriefReport());
      else if (ctx.progress)
        *ctx.progress << "  " << s.BriefReport() << "\n";
      if (s.status != design::DesignStatus::kOk) {
        design_json.push_back({{"compensator", design::to_string(o.family)}, {"fn_hz", fn}, {"status", design::to_string(s.status)}, {"message", s.message}});
        t.rows.push_back({EscapeLatex(FamilyLabel(o.family)), fmt::format("{:g}", fn), "--", FormatFixed(s.paper.margin, 4),
                          "\\emph{infeasible}", "", "", "", ""});
        continue;
      }
      std::string active;
      for (const auto& c : s.active_constraints) active += (active.empty() ? "" : ", ") + c;
      t.rows.push_back({EscapeLatex(FamilyLabel(o.family)), fmt::format("{:g}", fn), FormatFixed(s.best.margin, 4),
                        FormatFixed(s.paper.margin, 4), EscapeLatex(Values(s, s.best.values)), FormatFixed(s.best.pole_radius, 3),
                        fmt::format("{:.4g}", s.best.hf_gain), FormatFixed(s.best.tracking_error, 3), BreakableLatex(active)});
      design_json.push_back(CompensatorDesignJson(s, o));
      if (fn == fn_mid) middle.push_back(s);
      all.push_back(s);
    }
  }
  bar.Update(families.size() * a.fn_hz.size());
  section.latex += ToLatex(t);

  DesignFigures d{a, ctx, loop, *weight, base, fn_mid, families, middle, all, section};
  ParameterFigure(d);
  PlcMapFigures(d);
  ParetoFigure(d);
  DesignVirtualRths(d);
  section.results = {{"loop", LoopJson(loop)},
                     {"engine", EngineJson(stability::ChooseEngine(loop))},
                     {"weight", wspec},
                     {"delay_steps", base.delay_steps},
                     {"designs", design_json}};
  section.note = fmt::format("{} compensators at {} natural frequencies", families.size(), a.fn_hz.size());
  return section;
}

}  // namespace rths::report::detail
