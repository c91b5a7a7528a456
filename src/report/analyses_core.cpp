// What the analyses share (labels, axes, grids, LaTeX helpers), and the equations and
// reproduction sections. The servo and weight figures are in analyses_servo.cpp, the margin
// curves in analyses_margin.cpp.

#include <filesystem>
#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <memory>
#include <stdexcept>

#include <iostream>

#include <fmt/format.h>

#include "model/rths_loop.hpp"
#include "report/analyses_detail.hpp"
#include "uncertainty/envelope_check.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"
#include "symbolic/symbolic_transfer_function.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::report::detail {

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

/// The frequencies of `grid` nearest to the wanted ones (without duplicates).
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

const std::string& FirstWeight(const AnalysisSpec& a) {
  if (a.weights.empty()) throw std::invalid_argument("[[analysis]] '" + a.id + "': weights is empty; name at least one weight");
  return a.weights.front();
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

std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h) {
  std::vector<double> out;
  double offset = 0.0, prev = 0.0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    double p = std::arg(h[i]) * 180.0 / kPi;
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

void StyleCompensatorCurve(Series* series, int compensator, int compensators, int method) {
  if (compensators <= 1) {
    series->style_index = method;
    return;
  }
  series->style_index = compensator;
  series->colour = kCompensatorGreys[compensator % 4];
  series->dash = method + 1;
}

bool IsPaperServo(const ServoSpec& servo) {
  const auto c = servo.Model().coefficients();
  return c == model::ServoModel::Preset("tang2018").coefficients() || c == model::ServoModel::Preset("experimental").coefficients();
}

std::string PaperFigure(const ServoSpec& servo, int figure) {
  return IsPaperServo(servo) ? fmt::format(" (cf.\\ Fig.~{} of the paper)", figure) : "";
}

std::string WeightLabel(const std::string& spec, const ServoSpec* servo) {
  // Eq. 15 is Eq. 14's rule applied to Eq. 12's actuator: for any other actuator it is Eq. 14's W.
  const bool eq12 = servo && servo->Model().coefficients() == model::ServoModel::Preset("tang2018").coefficients();
  if (spec == "paper") return eq12 ? "Eq. 15 W" : "Eq. 14 W";
  if (spec == "paper-smallest-real-part") return "Eq. 14 W, smallest real part";
  if (spec == "envelope") return "vertex envelope";
  if (spec == "box-envelope") return "true box envelope";
  if (spec.rfind("fitted:", 0) == 0) return "fitted W, order " + spec.substr(7);
  return spec;
}

uncertainty::Weight StudyWeight(const std::string& spec, const model::LoopDescription& loop) {
  if (spec == "paper-smallest-real-part")
    return stability::MakeLoopWeight("paper", loop, {uncertainty::PaperWeightPoleRule::kSmallestRealPart, 0.85});
  return stability::ChooseLoopWeight(spec, loop).weight;
}

void FitRatioAxisTop(FigureSpec& spec, const std::string& x_column) {
  double top = 0.0;
  for (std::size_t c = 0; c < spec.data.columns.size(); ++c)
    if (spec.data.column_names[c] != x_column)
      for (double v : spec.data.columns[c])
        if (std::isfinite(v)) top = std::max(top, v);
  if (top > 0.0) spec.y.max = std::min(1.05, 1.15 * top);
}

std::pair<double, double> FrequencyAxisRange(const std::vector<double>& fn_hz) {
  const auto [lo_it, hi_it] = std::minmax_element(fn_hz.begin(), fn_hz.end());
  const double lo = *lo_it, hi = *hi_it, span = hi - lo;
  // A dense grid from near 0 keeps 0 as the axis origin; a few scattered points get 5 % of the
  // span (or 1 Hz for a single point) either side instead of a squashed axis from 0.
  const double pad = span > 0.0 ? 0.05 * span : 1.0;
  if (fn_hz.size() > 10 && lo <= 0.1 * hi) return {0.0, hi + pad};
  return {std::max(0.0, lo - pad), hi + pad};
}

std::string Heading(const AnalysisSpec& a) {
  std::string out = "\\section{" + EscapeLatex(a.title) + "}\\label{sec:" + a.id + "}\n";
  if (!a.caption.empty()) out += EscapeLatex(a.caption) + "\n\n";
  return out;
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

void AddDataCsv(const std::string& stem, const FigureData& data, const Context& ctx, Section* section) {
  const std::string file = "data/" + stem + ".csv";
  WriteCsv((std::filesystem::path(ctx.out_dir) / file).string(), data);
  section->files.push_back(file);
}

FigureFiles AddFigureAndData(const FigureSpec& spec, const Context& ctx, Section* section) {
  const FigureFiles f = AddFigure(spec, ctx, section);
  AddDataCsv(spec.id, spec.data, ctx, section);
  return f;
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
  nlohmann::json box_json;
  for (int k = 0; k < 4; ++k) box_json[std::string("a") + static_cast<char>('3' - k)] = {{"lower", box.Lower(k)}, {"upper", box.Upper(k)}};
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
  nlohmann::json loops;
  const std::pair<symbolic::SymbolicTerm, const char*> terms[] = {
      {symbolic::SymbolicTerm::kStiffness, "stiffness"}, {symbolic::SymbolicTerm::kMass, "mass"}, {symbolic::SymbolicTerm::kDamping, "damping"}};
  // A sixth-order denominator with symbolic coefficients is wider than the page as one fraction:
  // each loop is a table of its coefficients, as Table 2 is for the LAE.
  for (const auto& [term, name] : terms) {
    const auto loop = symbolic::SymbolicLoop(term).Normalized();
    const auto num = loop.NumeratorCoefficientsLatex(), den = loop.DenominatorCoefficientsLatex();
    LatexTable t;
    t.caption = fmt::format("The loop transfer function $L(s)$ of the {} specimen (Fig.~4): coefficients of its numerator and "
                            "denominator, from the toolkit's symbolic loop.",
                            name);
    t.header = {"coefficient", "numerator", "denominator"};
    t.column_spec = "l>{\\raggedright\\arraybackslash}p{3.2cm}>{\\raggedright\\arraybackslash}p{9.5cm}";
    t.font_size = "\\scriptsize";
    const std::size_t degree = den.size() - 1;
    for (std::size_t k = 0; k <= degree; ++k) {
      const std::size_t power = degree - k;  // num has num.size() - 1 as its degree
      const std::string n = power < num.size() ? num[num.size() - 1 - power] : "0";
      t.rows.push_back({fmt::format("$s^{}$", power), "$" + n + "$", "$" + den[k] + "$"});
    }
    L += ToLatex(t);
    // The coefficient formulas in descending powers of s, as every transfer function in the JSON.
    loops[name] = {{"numerator", loop.NumeratorCoefficients()}, {"denominator", loop.DenominatorCoefficients()}};
  }
  section.latex += CompensatorEquations(a, ctx);
  section.results = {{"loop", LoopJson(model::LoopDescription::FromServo(servo, sv.uncertainty))},
                     {"box", std::move(box_json)},
                     {"paper_weight", {{"gain", 0.85}, {"pole_rad_s", p}, {"num", w.num().Descending()}, {"den", w.den().Descending()}}},
                     {"loop_transfer_functions", std::move(loops)}};
  section.note = "typeset from the symbolic expressions";
  return section;
}

stability::detail::ProgressBar AnalysisBar(const AnalysisSpec& a, std::size_t steps, const Context& ctx) {
  const bool shown = ctx.progress_bars && ctx.progress != nullptr;
  return stability::detail::ProgressBar("  " + a.id, steps, shown, shown ? *ctx.progress : std::cerr);
}


Section Reproduction(const AnalysisSpec& a, const Context&, const ReproductionSummary& r) {
  Section section;
  section.latex = Heading(a);
  std::string& L = section.latex;
  L += fmt::format(
      "Each numeric statement of the paper beside the number this study's analyses computed for it; the reading names the "
      "analysis (and its grid) the number comes from, and a statement no analysis of the study computes says so. "
      "Thresholds in natural frequency are the last $f_n$ of that analysis' grid before the statement first fails. "
      "\\emph{{Agrees}} applies the statement's own "
      "rule: a printed value agrees when ours rounds to it at the printed precision (half a unit of its last digit); "
      "``less than''/``more than'' statements agree when ours satisfies the inequality; yes/no statements when our check "
      "holds. {} of {} statements are computed by this study's analyses and {} of them agree.\n\n",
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
                      BreakableLatex(row.ours_text), agree,
                      EscapeLatex(row.claim.statement) + (row.reading.empty() ? "" : " \\emph{(" + BreakableLatex(row.reading) + ")}")});
  }
  L += ToLatex(t);
  L += "\\subsection{Where the paper contradicts itself}\\label{sec:contradictions}\n";
  L += "Each point is shown with the toolkit's numbers (from the analyses it names); the reading that reproduces the paper's "
       "printed numbers is the one used.\n";
  for (const auto& c : r.contradictions) L += "\\paragraph{" + EscapeLatex(c.title) + ".}\n" + c.latex + "\n\n";
  L += "\\subsection{Conclusions from the computed rows}\n" + r.conclusions + "\n\n";
  section.note = r.BriefReport();
  return section;
}

}  // namespace rths::report::detail
