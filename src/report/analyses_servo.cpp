// The servo response (Fig. 6) and the perturbations and weights (Fig. 7) analyses.

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "model/rths_loop.hpp"
#include "report/analyses_detail.hpp"
#include "uncertainty/corner_envelope.hpp"
#include "report/result_json.hpp"
#include "report/latex.hpp"
#include "stability/margin_curve.hpp"
#include "uncertainty/envelope_check.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::report::detail {

Section ServoResponse(const AnalysisSpec& a, const Context& ctx) {
  // The actuator of the loop (with a tracking controller, the closed tracking loop the RTHS loop
  // sees; with its delay) at the nominal parameters and at every corner of its parameter box: a
  // [[servo]] is the Eq. 1 loop with the Eq. 13 box, whose 16 corners are Fig. 6's vertices.
  const ServoSpec* sv = a.loop.empty() ? &ctx.study->Servo(a.servo) : nullptr;
  const model::LoopDescription loop =
      sv ? model::LoopDescription::FromServo(sv->Model(), sv->uncertainty) : ctx.study->Loop(a.loop).description;
  const std::vector<model::LoopVertex> vertices = loop.Vertices();
  const lti::TransferFunction nominal_actuator = loop.ActuatorAt();
  const double nominal_delay_s = loop.DelayAt();
  auto response = [](const lti::TransferFunction& g, double delay_s, double f_hz) {
    const double w = kTwoPi * f_hz;
    return g.FrequencyResponse(w) * std::polar(1.0, -w * delay_s);
  };
  const std::string corners = sv ? fmt::format("16 vertices of the +/-{:g} % box", 100 * sv->uncertainty)
                                 : fmt::format("{} corners of the parameter box", vertices.size());
  const std::string corners_latex = sv ? fmt::format("16 vertices of the $\\pm{:g}\\,\\%$ box", 100 * sv->uncertainty) : corners;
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
  auto add_plant = [&](const lti::TransferFunction& g, double delay_s, const std::string& name, bool nominal, bool titled) {
    std::vector<std::complex<double>> h;
    for (double x : f) h.push_back(response(g, delay_s, x));
    std::vector<double> mag;
    for (const auto& v : h) mag.push_back(20.0 * std::log10(std::abs(v)));
    const int mc = spec.data.AddColumn(name + "_magnitude_db", mag);
    const int pc = spec.data.AddColumn(name + "_phase_deg", UnwrappedPhaseDeg(h));
    Series s;
    s.x_column = fc;
    s.y_column = mc;
    s.thin = !nominal;
    s.title = titled ? (nominal ? Text("nominal model") : Text(corners, corners_latex)) : Text("");
    s.y_axis = 1;
    Series p = s;
    p.y_column = pc;
    p.y_axis = 2;
    p.title = Text("");
    spec.series.push_back(s);
    spec.series.push_back(p);
  };
  for (std::size_t v = 0; v < vertices.size(); ++v)
    add_plant(vertices[v].actuator, vertices[v].delay_s, fmt::format("vertex{:02d}", v), false, v == 0);
  add_plant(nominal_actuator, nominal_delay_s, "nominal", true, true);

  Section section;
  section.latex = Heading(a);
  const FigureFiles files = AddFigure(spec, ctx, &section);
  LatexTable t;
  t.caption = sv ? "Spread of the 16 vertex responses around the nominal servo model."
                 : fmt::format("Spread of the responses at the {} corners of the parameter box around the nominal actuator.", vertices.size());
  t.header = {"Frequency [Hz]", "nominal [dB]", "vertex min [dB]", "vertex max [dB]", "phase spread [deg]"};
  t.column_spec = "rrrrr";
  nlohmann::json spread = nlohmann::json::array();
  auto db_or_null = [&](double x) { return vertices.empty() ? nlohmann::json(nullptr) : nlohmann::json(20.0 * std::log10(x)); };
  for (double fr : {1.0, 5.0, 10.0, 20.0, 50.0}) {
    if (fr < a.frequency_min_hz || fr > a.frequency_max_hz) continue;
    const std::complex<double> h0 = response(nominal_actuator, nominal_delay_s, fr);
    double lo = 1e300, hi = -1e300, plo = 1e300, phi = -1e300;
    for (const auto& v : vertices) {
      const auto h = response(v.actuator, v.delay_s, fr);
      lo = std::min(lo, std::abs(h));
      hi = std::max(hi, std::abs(h));
      // Phase relative to the nominal's (no unwrapping problem: the vertices stay within 180 deg of it).
      const double d = std::arg(h / h0) * 180.0 / kPi;
      plo = std::min(plo, d);
      phi = std::max(phi, d);
    }
    const double nominal = std::abs(h0);
    if (vertices.empty())
      t.rows.push_back({fmt::format("{:g}", fr), Db(nominal), "--", "--", "--"});
    else
      t.rows.push_back({fmt::format("{:g}", fr), Db(nominal), Db(lo), Db(hi), fmt::format("{:.1f}", phi - plo)});
    spread.push_back({{"frequency_hz", fr},
                      {"nominal_magnitude_db", 20.0 * std::log10(nominal)},
                      {"vertex_min_magnitude_db", db_or_null(lo)},
                      {"vertex_max_magnitude_db", db_or_null(hi)},
                      {"phase_spread_deg", vertices.empty() ? nlohmann::json(nullptr) : nlohmann::json(phi - plo)}});
  }
  if (sv) {
    section.latex += fmt::format("Servo model \\texttt{{{}}}: \\[ {} \\] with each coefficient within $\\pm{:g}\\,\\%$ (Eq.~13).\n\n",
                                 EscapeLatex(sv->name), ServoLatex(sv->Model()), 100 * sv->uncertainty);
    section.latex += FigureLatex(files,
                                 fmt::format("Frequency response of servo model \\texttt{{{}}} and of the 16 vertices of its "
                                             "$\\pm{:g}\\,\\%$ parameter box{}.",
                                             EscapeLatex(sv->name), 100 * sv->uncertainty, PaperFigure(*sv, 6)),
                                 a.id);
  } else {
    section.latex += fmt::format("Loop \\texttt{{{}}} ({}): the actuator{} at its nominal parameters and at the {} corners of its "
                                 "parameter box.\n\n",
                                 EscapeLatex(a.loop), EscapeLatex(loop.source),
                                 loop.controller.present() ? " (the closed tracking loop of its controller)" : "", vertices.size());
    section.latex += FigureLatex(files,
                                 fmt::format("Frequency response of the actuator of loop \\texttt{{{}}} and of the {} corners of its "
                                             "parameter box.",
                                             EscapeLatex(a.loop), vertices.size()),
                                 a.id);
  }
  section.latex += ToLatex(t);
  // The table's numbers, unrounded; the figure's curves are its CSV in data/.
  section.results = {{"loop", LoopJson(loop)},
                     {"frequency_min_hz", a.frequency_min_hz},
                     {"frequency_max_hz", a.frequency_max_hz},
                     {"points", f.size()},
                     {"vertices", vertices.size()},
                     {"spread", std::move(spread)}};
  section.note = fmt::format("{} frequencies, {} plants", f.size(), vertices.size() + 1);
  return section;
}

// Fig. 7 for any rig: a [[servo]] is its Eq. 1 loop (the 16 vertices of the Eq. 13 box), a [[loop]]
// the corners of its own box; the weights are the ones every command uses for that loop.
Section Perturbations(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs) {
  const ServoSpec* sv = a.loop.empty() ? &ctx.study->Servo(a.servo) : nullptr;
  const model::LoopDescription loop = sv ? model::LoopDescription::FromServo(sv->Model(), sv->uncertainty) : ctx.study->Loop(a.loop).description;
  const std::string rig = sv ? "servo model \\texttt{" + EscapeLatex(sv->name) + "}" : "loop \\texttt{" + EscapeLatex(a.loop) + "}";
  const uncertainty::CornerPerturbations corners = [&] {
    try {
      return uncertainty::MakeCornerPerturbations(loop);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("[[analysis]] '" + a.id + "': " + e.what());
    }
  }();
  const std::size_t n_corners = corners.corners.size();
  const auto f = LogGrid(a.frequency_min_hz, a.frequency_max_hz, a.points);
  FigureSpec spec;
  spec.id = a.id;
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, a.frequency_min_hz, a.frequency_max_hz};
  spec.y = {{"Magnitude [dB]", "Magnitude [dB]"}, false, -80.0, 10.0};
  spec.legend = "top left";
  const int fc = spec.data.AddColumn("frequency_hz", f);
  for (std::size_t v = 0; v < n_corners; ++v) {
    std::vector<double> y;
    for (double x : f) y.push_back(20.0 * std::log10(corners.At(v, kTwoPi * x)));
    Series s;
    s.x_column = fc;
    s.y_column = spec.data.AddColumn(fmt::format("vertex{:02d}_db", v), y);
    s.thin = true;
    s.title = v == 0 ? Text(fmt::format("normalised perturbations |Gv/G - 1|, {} vertices", n_corners),
                            fmt::format("$|G_v/G - 1|$, {} vertices", n_corners))
                     : Text("");
    spec.series.push_back(s);
  }
  std::vector<double> env;
  for (double x : f) env.push_back(corners.Envelope(kTwoPi * x));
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
  // Five columns in the text width: the formula wraps in its own column, the numbers stay narrow.
  t.header = {"weight", "$W(s)$", "max $r/|W|$ to 100~Hz", "max $r/|W|$", "mean gap [dB]"};
  t.column_spec = ">{\\raggedright\\arraybackslash}p{2.6cm}>{\\raggedright\\arraybackslash}p{5.6cm}rrr";
  t.font_size = "\\footnotesize";
  int style = 1;
  // summary.json: each weight's coverage of the vertex envelope on the figure's grid.
  nlohmann::json weights = nlohmann::json::array();
  for (const auto& wspec : a.weights) {
    const uncertainty::Weight w = StudyWeight(wspec, loop);
    std::vector<double> y;
    double worst_band = 0.0, worst_all = 0.0, gap = 0.0;
    double worst_band_hz = 0.0;
    int gap_n = 0, band_n = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double m = w.Magnitude(kTwoPi * f[i]);
      y.push_back(20.0 * std::log10(m));
      const double ratio = env[i] / m;
      worst_all = std::max(worst_all, ratio);
      if (f[i] <= 100.0) {
        ++band_n;
        if (ratio > worst_band) {
          worst_band = ratio;
          worst_band_hz = f[i];
        }
      }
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
      s.title = Text(WeightLabel(wspec, sv));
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
    if (inputs && sv && band_n > 0)
      inputs->coverages.push_back({a.id, sv->Model().coefficients(), sv->uncertainty, wspec, f.front(), f[band_n - 1], band_n, worst_band, worst_band_hz});
    t.rows.push_back({EscapeLatex(WeightLabel(wspec, sv)), formula, fmt::format("{:.3f}", worst_band), fmt::format("{:.3f}", worst_all),
                      gap_n ? fmt::format("{:.2f}", gap / gap_n) : "--"});
    weights.push_back({{"weight", wspec},
                       {"max_ratio_to_100hz", band_n ? JsonNumber(worst_band) : nlohmann::json(nullptr)},
                       {"max_ratio_to_100hz_at_hz", band_n ? JsonNumber(worst_band_hz) : nlohmann::json(nullptr)},
                       {"max_ratio", worst_all},
                       {"mean_gap_db", gap_n ? JsonNumber(gap / gap_n) : nlohmann::json(nullptr)},
                       {"covers_box", w.covers_box()},
                       {"coverage", w.coverage()}});
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  section.latex += FigureLatex(files,
                               fmt::format("Normalised perturbations $|G_v(j\\omega)/G(j\\omega) - 1|$ of the {} vertices of {}, their "
                                           "envelope and the weights{}.",
                                           n_corners, rig, sv ? PaperFigure(*sv, 7) : std::string()),
                               a.id);
  section.latex += ToLatex(t);
  // The vertices need not bound the perturbation (it is not convex in the coefficients): how far
  // random interior plants exceed the envelope on the figure's band.
  uncertainty::InteriorCheckOptions io;
  io.frequency_low_hz = a.frequency_min_hz;
  io.frequency_high_hz = a.frequency_max_hz;
  const auto interior = uncertainty::CheckCornerEnvelopeInterior(loop, io);
  section.latex += fmt::format(
      "Interior check: {} plants drawn uniformly in the box (seed {}), {} frequencies: {}.\n\n", interior.samples, interior.seed,
      interior.frequencies,
      interior.vertices_suffice()
          ? std::string("no interior plant exceeds the vertex envelope")
          : fmt::format("interior plants exceed the vertex envelope at {} frequencies, by at most {:.2g}~\\% (at {:.3g}~Hz)",
                        interior.exceedances.size(), 100.0 * interior.max_relative_excess, interior.max_relative_excess_frequency_hz));
  section.results = {{"loop", LoopJson(loop)},
                     {"vertices", n_corners},
                     {"frequency_hz", {a.frequency_min_hz, a.frequency_max_hz}},
                     {"points", a.points},
                     {"weights", std::move(weights)},
                     {"interior_check",
                      {{"samples", interior.samples},
                       {"seed", interior.seed},
                       {"frequencies", interior.frequencies},
                       {"vertices_suffice", interior.vertices_suffice()},
                       {"max_relative_excess", interior.max_relative_excess},
                       {"max_relative_excess_frequency_hz", JsonNumber(interior.max_relative_excess_frequency_hz)}}}};
  section.note = fmt::format("{} weights", a.weights.size());
  return section;
}

}  // namespace rths::report::detail
