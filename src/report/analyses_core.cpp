// The analyses that need only the margin engine: servo response (Fig. 6), perturbations and
// weights (Fig. 7), margin curves (Figs. 8, 10, 13, 17-19), equations, reproduction, software.

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "model/rths_loop.hpp"
#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "stability/margin_curve.hpp"
#include "symbolic/symbolic_transfer_function.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::report::detail {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr const char* kCompensatorGreys[] = {"#000000", "#505050", "#8c8c8c", "#b0b0b0"};

std::string Db(double magnitude) {
  const double db = 20.0 * std::log10(magnitude);
  return fmt::format("{:.2f}", std::fabs(db) < 0.005 ? 0.0 : db);  // no "-0.00"
}


std::string ColumnSafe(const std::string& s) {
  std::string out;
  for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

std::string TermAxis(model::SpecimenTerm term) {
  switch (term) {
    case model::SpecimenTerm::kStiffness: return "stiffness ratio p_k";
    case model::SpecimenTerm::kMass: return "mass ratio p_m";
    case model::SpecimenTerm::kDamping: return "damping coefficient ratio p_c";
  }
  return "ratio";
}
std::string TermAxisLatex(model::SpecimenTerm term) {
  switch (term) {
    case model::SpecimenTerm::kStiffness: return "Stiffness ratio $p_k$";
    case model::SpecimenTerm::kMass: return "Mass ratio $p_m$";
    case model::SpecimenTerm::kDamping: return "Damping coefficient ratio $p_c$";
  }
  return "Ratio";
}

std::string ServoLatex(const model::ServoModel& m) {
  return fmt::format("G_s(s) = \\frac{{{}}}{{s^4 + {} s^3 + {} s^2 + {} s + {}}}", FormatScientificLatex(m.a0()),
                     FormatScientificLatex(m.a3(), 1), FormatScientificLatex(m.a2()), FormatScientificLatex(m.a1()),
                     FormatScientificLatex(m.a0()));
}

/// An identifier in \texttt whose underscores are the typewriter font's own glyph (OT1's \_ is
/// a drawn rule, which pdftotext reads as a space).
std::string TypewriterId(const std::string& id) {
  std::string out;
  for (char c : id) out += c == '_' ? std::string("\\char95{}") : EscapeLatex(std::string(1, c));
  return out;
}

}  // namespace

std::vector<std::size_t> NearestIndices(const std::vector<double>& grid, const std::vector<double>& wanted) {
  std::vector<std::size_t> out;
  for (double w : wanted) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < grid.size(); ++i)
      if (std::fabs(grid[i] - w) < std::fabs(grid[best] - w)) best = i;
    if (std::find(out.begin(), out.end(), best) == out.end()) out.push_back(best);
  }
  return out;
}


std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h) {
  std::vector<double> out;
  double offset = 0.0, prev = 0.0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    double p = std::arg(h[i]) * 180.0 / M_PI;
    if (i > 0) {
      while (p + offset - prev > 180.0) offset -= 360.0;
      while (p + offset - prev < -180.0) offset += 360.0;
    }
    prev = p + offset;
    out.push_back(prev);
  }
  return out;
}

std::vector<double> LogGrid(double lo_hz, double hi_hz, int points) {
  std::vector<double> f;
  for (int i = 0; i < points; ++i) f.push_back(lo_hz * std::pow(hi_hz / lo_hz, static_cast<double>(i) / (points - 1)));
  return f;
}

std::string CompensatorLabel(const std::string& name) {
  if (name == "none") return "no compensation";
  std::string up = name;
  for (auto& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return up;
}

std::string WeightLabel(const std::string& spec) {
  if (spec == "paper") return "Eq. 15 W";
  if (spec == "paper-smallest-real-part") return "Eq. 14 W, smallest real part";
  if (spec == "envelope") return "vertex envelope";
  if (spec.rfind("fitted:", 0) == 0) return "fitted W, order " + spec.substr(7);
  return spec;
}

std::string Heading(const AnalysisSpec& a) {
  std::string out = "\\section{" + EscapeLatex(a.title) + "}\\label{sec:" + a.id + "}\n";
  if (!a.caption.empty()) out += EscapeLatex(a.caption) + "\n\n";
  return out;
}

Section Unavailable(const AnalysisSpec& a, const std::string& what) {
  Section s;
  s.included = false;
  s.note = what;
  s.latex = Heading(a) + "\\emph{Not computed in this build: " + EscapeLatex(what) + ".}\n\n";
  return s;
}

std::string FigureLatex(const FigureFiles& files, const std::string& caption_latex, const std::string& label) {
  std::string tex = files.tex;
  if (tex.size() > 4) tex = tex.substr(0, tex.size() - 4);
  return "\\begin{figure}[htbp]\n\\centering\n\\input{" + tex + "}\n\\caption{" + caption_latex + "}\\label{fig:" + label +
         "}\n\\end{figure}\n";
}

FigureFiles AddFigure(const FigureSpec& spec, const Context& ctx, Section* section) {
  const FigureFiles f = WriteFigure(spec, ctx.out_dir, "figures", ctx.figure_options);
  for (const auto& p : {f.csv, f.script, f.tex, f.pdf, f.png})
    if (!p.empty()) section->files.push_back(p);
  return f;
}

Section ServoResponse(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  const auto vertices = box.Vertices();
  const auto f = LogGrid(a.frequency_min_hz, a.frequency_max_hz, a.points);
  FigureSpec spec;
  spec.id = a.id;
  spec.panels = 2;
  spec.height_cm = 10.0;
  spec.png_height_px = 800;
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, a.frequency_min_hz, a.frequency_max_hz};
  spec.panel_y = {Axis{{"Magnitude [dB]", "Magnitude [dB]"}, false, {}, {}}, Axis{{"Phase [deg]", "Phase [deg]"}, false, {}, {}}};
  spec.legend = "bottom left";
  const int fc = spec.data.AddColumn("frequency_hz", f);
  auto add_plant = [&](const model::ServoModel& m, const std::string& name, bool nominal, bool titled) {
    std::vector<std::complex<double>> h;
    for (double x : f) h.push_back(m.FrequencyResponse(kTwoPi * x));
    std::vector<double> mag;
    for (const auto& v : h) mag.push_back(20.0 * std::log10(std::abs(v)));
    const int mc = spec.data.AddColumn(name + "_magnitude_db", mag);
    const int pc = spec.data.AddColumn(name + "_phase_deg", UnwrappedPhaseDeg(h));
    Series s;
    s.x_column = fc;
    s.y_column = mc;
    s.thin = !nominal;
    s.title = titled ? (nominal ? Text("nominal model") : Text(fmt::format("16 vertices of the +/-{:g} % box", 100 * sv.uncertainty),
                                                                 fmt::format("16 vertices of the $\\pm{:g}\\,\\%$ box", 100 * sv.uncertainty)))
                     : Text("");
    s.y_axis = 1;
    Series p = s;
    p.y_column = pc;
    p.y_axis = 2;
    p.title = Text("");
    spec.series.push_back(s);
    spec.series.push_back(p);
  };
  for (std::size_t v = 0; v < vertices.size(); ++v) add_plant(vertices[v], fmt::format("vertex{:02d}", v), false, v == 0);
  add_plant(servo, "nominal", true, true);

  Section section;
  section.latex = Heading(a);
  const FigureFiles files = AddFigure(spec, ctx, &section);
  LatexTable t;
  t.caption = "Spread of the 16 vertex responses around the nominal servo model.";
  t.header = {"Frequency [Hz]", "nominal [dB]", "vertex min [dB]", "vertex max [dB]", "phase spread [deg]"};
  t.column_spec = "rrrrr";
  for (double fr : {1.0, 5.0, 10.0, 20.0, 50.0}) {
    if (fr < a.frequency_min_hz || fr > a.frequency_max_hz) continue;
    double lo = 1e300, hi = -1e300, plo = 1e300, phi = -1e300;
    for (const auto& v : vertices) {
      const auto h = v.FrequencyResponse(kTwoPi * fr);
      lo = std::min(lo, std::abs(h));
      hi = std::max(hi, std::abs(h));
      // Phase relative to the nominal's (no unwrapping problem: the vertices stay within 180 deg of it).
      const double d = std::arg(h / servo.FrequencyResponse(kTwoPi * fr)) * 180.0 / M_PI;
      plo = std::min(plo, d);
      phi = std::max(phi, d);
    }
    t.rows.push_back({fmt::format("{:g}", fr), Db(std::abs(servo.FrequencyResponse(kTwoPi * fr))), Db(lo), Db(hi),
                      fmt::format("{:.1f}", phi - plo)});
  }
  section.latex += fmt::format("Servo model \\texttt{{{}}}: \\[ {} \\] with each coefficient within $\\pm{:g}\\,\\%$ (Eq.~13).\n\n",
                               EscapeLatex(sv.name), ServoLatex(servo), 100 * sv.uncertainty);
  section.latex += FigureLatex(files,
                               fmt::format("Frequency response of servo model \\texttt{{{}}} and of the 16 vertices of its "
                                           "$\\pm{:g}\\,\\%$ parameter box (cf.\\ Fig.~6 of the paper).",
                                           EscapeLatex(sv.name), 100 * sv.uncertainty),
                               a.id);
  section.latex += ToLatex(t);
  section.note = fmt::format("{} frequencies, 17 plants", f.size());
  return section;
}

Section Perturbations(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  const auto vertices = box.Vertices();
  const auto f = LogGrid(a.frequency_min_hz, a.frequency_max_hz, a.points);
  FigureSpec spec;
  spec.id = a.id;
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, a.frequency_min_hz, a.frequency_max_hz};
  spec.y = {{"Magnitude [dB]", "Magnitude [dB]"}, false, -80.0, 10.0};
  spec.legend = "top left";
  const int fc = spec.data.AddColumn("frequency_hz", f);
  for (std::size_t v = 0; v < vertices.size(); ++v) {
    std::vector<double> y;
    for (double x : f) y.push_back(20.0 * std::log10(uncertainty::NormalizedPerturbation(servo, vertices[v], kTwoPi * x)));
    Series s;
    s.x_column = fc;
    s.y_column = spec.data.AddColumn(fmt::format("vertex{:02d}_db", v), y);
    s.thin = true;
    s.title = v == 0 ? Text("normalised perturbations |Gv/G - 1|, 16 vertices", "$|G_v/G - 1|$, 16 vertices") : Text("");
    spec.series.push_back(s);
  }
  std::vector<double> env;
  for (double x : f) env.push_back(uncertainty::VertexEnvelope(box, kTwoPi * x).value);
  {
    std::vector<double> y;
    for (double e : env) y.push_back(20.0 * std::log10(e));
    Series s;
    s.x_column = fc;
    s.y_column = spec.data.AddColumn("envelope_db", y);
    s.title = Text("worst-case vertex envelope r");
    s.style_index = 0;
    s.line_width = 1.5;
    spec.series.push_back(s);
  }
  Section section;
  section.latex = Heading(a);
  LatexTable t;
  t.caption = "Coverage of the vertex envelope $r(\\omega)$ by each weight: the largest $r/|W|$ (at most 1 means the weight "
              "covers the perturbations) and the mean gap $20\\log_{10}(|W|/r)$ between 0.1 and 100~Hz.";
  t.header = {"weight", "$W(s)$", "max $r/|W|$, 0.001--100 Hz", "max $r/|W|$, all", "mean gap [dB]"};
  t.column_spec = "llrrr";
  int style = 1;
  for (const auto& wspec : a.weights) {
    uncertainty::PaperWeightOptions po;
    std::string spec_name = wspec;
    if (wspec == "paper-smallest-real-part") {
      po.pole_rule = uncertainty::PaperWeightPoleRule::kSmallestRealPart;
      spec_name = "paper";
    }
    const uncertainty::Weight w = uncertainty::MakeWeight(spec_name, box, po);
    std::vector<double> y;
    double worst_band = 0.0, worst_all = 0.0, gap = 0.0;
    int gap_n = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double m = w.Magnitude(kTwoPi * f[i]);
      y.push_back(20.0 * std::log10(m));
      const double ratio = env[i] / m;
      worst_all = std::max(worst_all, ratio);
      if (f[i] <= 100.0) worst_band = std::max(worst_band, ratio);
      if (f[i] >= 0.1 && f[i] <= 100.0) {
        gap += 20.0 * std::log10(m / env[i]);
        ++gap_n;
      }
    }
    const int column = spec.data.AddColumn("weight_" + ColumnSafe(wspec) + "_db", y);
    if (wspec != "envelope") {  // the envelope is drawn already
      Series s;
      s.x_column = fc;
      s.y_column = column;
      s.title = Text(WeightLabel(wspec));
      s.style_index = style++;
      spec.series.push_back(s);
    }
    std::string formula = "--";
    if (w.rational()) {
      const auto& tf = *w.rational();
      auto poly = [](const lti::Polynomial& p) {
        std::string out;
        for (int k = p.degree(); k >= 0; --k) {
          const double c = p[k];
          if (c == 0.0) continue;
          const bool unit = std::fabs(std::fabs(c) - 1.0) < 1e-12 && k >= 1;
          const std::string cs = unit ? "" : FormatScientificLatex(std::fabs(c));
          out += (out.empty() ? (c < 0 ? "-" : "") : (c < 0 ? " - " : " + ")) + cs + (k >= 1 ? " s" : "") + (k >= 2 ? "^{" + std::to_string(k) + "}" : "");
        }
        return out;
      };
      const auto n = tf.Normalized();
      formula = "$\\frac{" + poly(n.num()) + "}{" + poly(n.den()) + "}$";
    }
    t.rows.push_back({EscapeLatex(WeightLabel(wspec)), formula, fmt::format("{:.3f}", worst_band), fmt::format("{:.3f}", worst_all),
                      gap_n ? fmt::format("{:.2f}", gap / gap_n) : "--"});
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  section.latex += FigureLatex(files,
                               fmt::format("Normalised perturbations $|G_v(j\\omega)/G(j\\omega) - 1|$ of the 16 vertices of servo "
                                           "model \\texttt{{{}}}, their envelope and the weights (cf.\\ Fig.~7 of the paper).",
                                           EscapeLatex(sv.name)),
                               a.id);
  section.latex += ToLatex(t);
  section.note = fmt::format("{} weights", a.weights.size());
  return section;
}

Section MarginCurve(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, 0.0, a.fn_hz.back()};
  // Stiffness margins fall from 1 to a few per cent: a logarithmic ratio axis keeps the methods apart.
  if (a.term == model::SpecimenTerm::kStiffness)
    spec.y = {{TermAxis(a.term), TermAxisLatex(a.term)}, true, 0.01, 1.2};
  else
    spec.y = {{TermAxis(a.term), TermAxisLatex(a.term)}, false, 0.0, 1.05};
  // Stiffness curves fall to the bottom right; mass and damping curves stay in the upper half.
  spec.legend = a.term == model::SpecimenTerm::kStiffness ? "top right" : "bottom left";
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  stability::MarginCurveOptions opt;
  opt.natural_frequencies_hz = a.fn_hz;
  opt.damping_ratio = ctx.study->damping_ratio;
  LatexTable t;
  const auto table_fn = NearestIndices(a.fn_hz, {1.0, 2.0, 5.0, 10.0, 15.0, 20.0});
  t.header = {"compensator", "margin"};
  for (auto i : table_fn) t.header.push_back(fmt::format("{:g} Hz", a.fn_hz[i]));
  t.column_spec = "ll" + std::string(table_fn.size(), 'r');
  std::vector<std::string> skipped;
  double time_s = 0.0;
  const bool many = a.compensators.size() > 1;
  // The compensators (GiNaC) and weights (a fit runs Ipopt) are built one after the other; the
  // margin curves, plain numerics, then run in parallel.
  struct Job {
    std::size_t ci = 0, wi = 0;
    std::optional<lti::TransferFunction> comp;
    std::shared_ptr<uncertainty::Weight> weight;
    stability::MarginCurveSummary curve;
  };
  std::vector<Job> jobs;
  std::vector<std::shared_ptr<uncertainty::Weight>> weights;
  for (const auto& wspec : a.weights) {
    uncertainty::PaperWeightOptions po;
    std::string spec_name = wspec;
    if (wspec == "paper-smallest-real-part") {
      po.pole_rule = uncertainty::PaperWeightPoleRule::kSmallestRealPart;
      spec_name = "paper";
    }
    weights.push_back(std::make_shared<uncertainty::Weight>(uncertainty::MakeWeight(spec_name, box, po)));
  }
  for (std::size_t ci = 0; ci < a.compensators.size(); ++ci) {
    const std::string& cname = a.compensators[ci];
    std::optional<lti::TransferFunction> comp;
    if (cname != "none") {
      if (!HaveCompensation()) {
        skipped.push_back(cname);
        continue;
      }
      comp = ContinuousCompensator(cname, sv, *ctx.study);
    }
    for (std::size_t wi = 0; wi < a.weights.size(); ++wi) jobs.push_back({ci, wi, comp, weights[wi], {}});
  }
#pragma omp parallel for schedule(dynamic)
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    stability::MarginCurveOptions o = opt;
    o.compute_parametric = a.parametric && jobs[j].wi == 0;
    jobs[j].curve = stability::ComputeMarginCurve(servo, a.term, box, *jobs[j].weight, jobs[j].comp, a.compensators[jobs[j].ci], o);
  }
  for (const Job& job : jobs) {
    const std::size_t ci = job.ci, wi = job.wi;
    const std::string& cname = a.compensators[ci];
    const std::string& wspec = a.weights[wi];
    const auto& curve = job.curve;
    const std::string suffix = many ? ", " + (cname == "none" ? std::string("none") : CompensatorLabel(cname)) : "";
    const char* grey = kCompensatorGreys[ci % 4];
    {
      time_s += curve.solve_time_s;
      const bool parametric = a.parametric && wi == 0;
      auto add = [&](const std::string& column, const std::vector<double>& y, const std::string& title, int dash) {
        Series s;
        s.x_column = fc;
        s.y_column = spec.data.AddColumn(column, y);
        s.title = Text(title);
        s.colour = grey;
        s.dash = dash;
        s.style_index = static_cast<int>(ci);
        s.draw = many ? Series::Draw::kLinesPoints : Series::Draw::kLines;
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
        for (const auto& p : curve.points) y.push_back(p.nominal.ratio);
        add("nominal_" + cs, y, "nominal" + suffix, 1);
        row("nominal", y);
      }
      {
        std::vector<double> y;
        for (const auto& p : curve.points) y.push_back(p.robust ? p.robust->ratio : NAN);
        add("robust_" + ColumnSafe(wspec) + "_" + cs, y, "robust (" + WeightLabel(wspec) + ")" + suffix, wi == 0 ? 2 : 4 + static_cast<int>(wi));
        row("robust (" + WeightLabel(wspec) + ")", y);
      }
      if (parametric) {
        std::vector<double> y;
        for (const auto& p : curve.points) y.push_back(p.parametric ? p.parametric->ratio : NAN);
        add("parametric_" + cs, y, "exact parametric (box)" + suffix, 3);
        row("exact parametric", y);
      }
    }
  }
  if (many) {  // eight or more curves: the legend goes beside the plot, not over the curves
    spec.legend = "outside right top";
    spec.width_cm = 16.5;
    spec.height_cm = 8.5;
    spec.png_width_px = 1300;
  }
  if (spec.series.empty()) return Unavailable(a, "the compensators " + fmt::format("{}", fmt::join(skipped, ", ")) + " (issue 3)");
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
      coverage += fmt::format("{}{}: {} ({})", wi ? "; " : "", WeightLabel(a.weights[wi]), weights[wi]->covers_box() ? "covers the box" : "does not cover the box",
                              weights[wi]->coverage());
    section.latex += " Weights: " + EscapeLatex(coverage) + ".";
  }
  section.latex += "\n\n";
  if (!skipped.empty())
    section.latex += "\\emph{Compensators not in this build (left out): " + EscapeLatex(fmt::format("{}", fmt::join(skipped, ", "))) + ".}\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": allowable ratios at selected natural frequencies (all of them in \\texttt{" +
              EscapeLatex(files.csv) + "}).";
  section.latex += ToLatex(t);
  section.note = fmt::format("{} curves, margins {:.2f} s", spec.series.size(), time_s);
  return section;
}

Section Equations(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  Section section;
  section.latex = Heading(a);
  std::string& L = section.latex;
  L += fmt::format("\\subsection*{{Servo model and parameter box (Eqs.~1, 12, 13)}}\nServo model \\texttt{{{}}}:\n\\[ {} \\]\n",
                   EscapeLatex(sv.name), ServoLatex(servo));
  L += "\\[ \\begin{aligned}\n";
  const char* names[] = {"a_3", "a_2", "a_1", "a_0"};
  for (int k = 0; k < 4; ++k)
    L += fmt::format("{} &\\le {} \\le {}{}\n", FormatScientificLatex(box.Lower(k)), names[k], FormatScientificLatex(box.Upper(k)),
                     k < 3 ? " \\\\" : "");
  L += "\\end{aligned} \\]\n";
  // Eq. 14 symbolically, then with this servo's pole (Eq. 15 for Eq. 12).
  const symbolic::SymbolicTransferFunction w14("g*(s + 1/p)", "s + p", "s", {"g", "p"});
  const double p = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kLeastDampedPair);
  const auto w = w14.Evaluate({{"g", 0.85}, {"p", p}}).Normalized();
  L += "\\subsection*{Weight function (Eqs.~14, 15)}\n";
  L += "\\[ W(s) = " + w14.Latex() + " \\]\n";
  L += fmt::format(
      "with $g = 0.85$ and $p = {:.2f}$ (the real part of the least-damped pole pair of the servo model; see "
      "Section~\\ref{{sec:contradictions}} when present):\n\\[ W(s) = \\frac{{0.85 s + {}}}{{s + {:.2f}}} \\]\n",
      p, FormatScientificLatex(w.num()[0]), w.den()[0]);
  // The loop transfer functions of Fig. 4, per specimen term.
  L += "\\subsection*{Loop transfer functions (Eqs.~7, 11, 24, 26)}\n";
  const std::pair<symbolic::SymbolicTerm, const char*> terms[] = {
      {symbolic::SymbolicTerm::kStiffness, "stiffness"}, {symbolic::SymbolicTerm::kMass, "mass"}, {symbolic::SymbolicTerm::kDamping, "damping"}};
  for (const auto& [term, name] : terms) {
    const auto loop = symbolic::SymbolicLoop(term).Normalized();
    L += fmt::format("{}: \\[ L(s) = {} \\]\n", name, loop.Latex());
  }
  section.latex += CompensatorEquations(a, ctx);
  section.note = "typeset from the symbolic expressions";
  return section;
}

Section Reproduction(const AnalysisSpec& a, const Context&, const ReproductionSummary& r) {
  Section section;
  section.latex = Heading(a);
  std::string& L = section.latex;
  L += fmt::format(
      "Each numeric statement of the paper beside the number computed here. \\emph{{Agrees}} applies the statement's own "
      "rule: a printed value agrees when ours rounds to it at the printed precision (half a unit of its last digit); "
      "``less than''/``more than'' statements agree when ours satisfies the inequality; yes/no statements when our check "
      "holds. {} of {} statements are computed in this build and {} of them agree.\n\n",
      r.computed(), r.rows.size(), r.agreeing());
  LatexTable t;
  t.long_table = true;
  t.font_size = "\\footnotesize";
  t.caption = "Reproduction of the paper's numeric statements.";
  t.label = "tab:reproduction";
  t.header = {"claim", "where", "paper", "ours", "agrees", "statement and reading"};
  t.column_spec = ">{\\raggedright\\arraybackslash}p{4.4cm}lr>{\\raggedright\\arraybackslash}p{2.3cm}c>{\\raggedright\\arraybackslash}p{4.0cm}";
  for (const auto& row : r.rows) {
    const std::string agree = !row.computed ? "n/a" : row.agrees ? "yes" : "\\textbf{no}";
    t.rows.push_back({"{\\scriptsize\\texttt{" + TypewriterId(row.claim.id) + "}}", EscapeLatex(row.claim.section), EscapeLatex(row.claim.printed),
                      EscapeLatex(row.ours_text), agree,
                      EscapeLatex(row.claim.statement) + (row.reading.empty() ? "" : " \\emph{(" + EscapeLatex(row.reading) + ")}")});
  }
  L += ToLatex(t);
  if (!r.unavailable.empty()) {
    L += "\\paragraph{Not available in this build.}\n\\begin{itemize}\n";
    for (const auto& u : r.unavailable) L += "\\item " + EscapeLatex(u) + "\n";
    L += "\\end{itemize}\n";
  }
  L += "\\subsection{Where the paper contradicts itself}\\label{sec:contradictions}\n";
  L += "Each point is recomputed by the toolkit; the reading that reproduces the paper's printed numbers is the one used.\n";
  for (const auto& c : r.contradictions) L += "\\paragraph{" + EscapeLatex(c.title) + ".}\n" + c.latex + "\n\n";
  section.note = r.BriefReport();
  return section;
}

}  // namespace rths::report::detail
