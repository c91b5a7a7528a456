// The study analysis `virtual_rths` on a [[loop]]: the time-domain loop of any rig
// (simulation::VirtualRths, as `rths simulate --loop` runs it) under the analysis' ground
// motion at the loop's own rate, for each compensator; MDOF at the design scale lambda = 1, SDOF at
// each natural frequency and ratio. The figure draws every storey's displacement (one panel per
// run); the table and summary.json carry the verdict, the tracking error and the peaks.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/sampled_data_scale_margin.hpp"

namespace rths::report::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The figure keeps every stride-th sample: 400 Hz still draws a 20 Hz response with 20 points a cycle.
constexpr double kFigureRateHz = 400.0;

std::string Label(const std::string& name) { return name == "none" ? "uncompensated" : CompensatorLabel(name); }

// One run of the analysis: its compensator and where it runs (SDOF fn and ratio, or MDOF lambda).
struct Run {
  std::string compensator;
  double fn_hz = kNaN;  // SDOF only
  double scale = 1.0;   // SDOF ratio p or MDOF lambda
};

}  // namespace

Section LoopVirtualRthsAnalysis(const AnalysisSpec& a, const Context& ctx) {
  const model::LoopDescription& loop = ctx.study->Loop(a.loop).description;
  const std::string where = "[[analysis]] '" + a.id + "' in " + ctx.study->file;
  if (!loop.is_mdof() && a.fn_hz.empty()) throw std::invalid_argument(where + ": a virtual_rths on an SDOF loop needs fn_hz");
  if (loop.is_mdof() && !(a.fn_hz.empty() && a.ratios.empty()))
    throw std::invalid_argument(where + ": fn_hz and ratios are for an SDOF loop; the MDOF loop '" + a.loop +
                                "' runs at its design scale lambda = 1");
  const double rate = loop.compensator.sample_rate_hz;
  // A true actuator beyond the loop's plant (`effects`): rational factors, delays and backlash in
  // its physical plant (simulation::TruePlantOf), noise as sensor noise joining the loop's.
  const std::vector<model::ActuatorEffect> effects = AnalysisEffects(a, ctx);
  model::LoopDescription run_loop = loop;
  run_loop.instrumentation =
      simulation::WithEffectNoise(loop.instrumentation, loop.instrumentation.present, simulation::EffectNoiseRms(effects), 0, rate);
  const std::optional<simulation::PhysicalPlant> truth = simulation::TruePlantOf(loop, std::nullopt, effects);
  const simulation::GroundMotion excitation = StudyExcitation(a, ctx, rate);
  const model::SpecimenTerm term = loop.term.value_or(a.term);
  const double damping_ratio = loop.damping_ratio.value_or(ctx.study->damping_ratio);
  const std::vector<double> ratios = a.ratios.empty() ? std::vector<double>{0.1} : a.ratios;
  std::vector<Run> runs;
  for (const auto& name : a.compensators) {
    if (loop.is_mdof()) {
      runs.push_back({name, kNaN, 1.0});
      continue;
    }
    for (double fn : a.fn_hz)
      for (double p : ratios) runs.push_back({name, fn, p});
  }
  const std::size_t storeys = loop.is_mdof() ? static_cast<std::size_t>(loop.mdof->dofs()) : 1;

  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  const int panels = static_cast<int>(runs.size());
  spec.panels = panels;
  spec.height_cm = std::min(20.0, 3.6 * panels + 1.5);
  spec.png_height_px = std::min(1600, 230 * panels + 100);
  spec.x = {{"Time [s]", "Time [s]"}, false, 0.0, excitation.duration_s()};
  spec.legend = "above";  // a time history leaves no corner free
  const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(rate / kFigureRateHz)));
  std::vector<double> time;
  for (std::size_t k = 0; k < excitation.size(); k += stride) time.push_back(static_cast<double>(k) * excitation.time_step_s);
  const int tc = spec.data.AddColumn("time_s", time);
  LatexTable tab;
  tab.caption = EscapeLatex(a.title) + ": stability verdict, growth rate of the free-vibration tail, peak storey displacements and tracking error.";
  tab.label = "tab:" + a.id;
  tab.header = {"compensator", loop.is_mdof() ? "$\\lambda$" : "$f_n$ [Hz] / $p$", "verdict", "growth rate [1/s]", "peak $|x_i|$ [mm]",
                "tracking NRMSE"};
  // The compensator's description (kind, delay, rate) and the peaks wrap: the table fits the text width.
  tab.column_spec = ">{\\raggedright\\arraybackslash}p{4.2cm}llr>{\\raggedright\\arraybackslash}p{3.2cm}r";
  tab.font_size = "\\scriptsize";

  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = rate;
  o.conventions = loop.sampled_data;
  nlohmann::json effect_specs = nlohmann::json::array();
  for (const auto& e : effects) effect_specs.push_back(e.ToString());
  nlohmann::json results = {{"loop", LoopJson(loop)},
                            {"effects", effect_specs},
                            {"ground_motion", a.ground_motion},
                            {"pga_m_s2", a.pga},
                            {"duration_s", a.duration_s > 0.0 ? nlohmann::json(a.duration_s) : nlohmann::json(nullptr)},
                            {"simulated_s", excitation.duration_s()},
                            {"sample_rate_hz", rate},
                            {"storeys", storeys},
                            {"length_unit", "m"},
                            {"runs", nlohmann::json::array()}};
  int unstable = 0;
  auto bar = AnalysisBar(a, runs.size(), ctx);
  std::optional<std::string> built_for;
  LoopCompensatorOf compensator;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    bar.Update(r);
    const Run& run = runs[r];
    if (built_for != run.compensator) {
      compensator = BuildLoopCompensator(loop, run.compensator);
      built_for = run.compensator;
    }
    std::optional<simulation::VirtualRths> rths;
    try {
      rths.emplace(simulation::MakeVirtualRths(
          run_loop, compensator.discrete, excitation, o,
          loop.is_mdof() ? std::nullopt : std::optional<simulation::SdofSite>(simulation::SdofSite{model::Structure{run.fn_hz, damping_ratio}, term})));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + ", loop '" + a.loop + "': " + e.what());
    }
    simulation::VirtualRthsSummary s;
    try {
      s = truth ? rths->Run(run.scale, *truth) : rths->Run(run.scale);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + (truth ? ": ratios or effects: " : ": ratios: ") + e.what());
    }
    if (!s.stable) ++unstable;
    const std::string tag = loop.is_mdof() ? run.compensator
                            : a.fn_hz.size() > 1 ? fmt::format("{}_fn{:g}_p{:03.0f}", run.compensator, run.fn_hz, 100 * run.scale)
                                                 : fmt::format("{}_p{:03.0f}", run.compensator, 100 * run.scale);
    const int panel = static_cast<int>(r) + 1;
    // The panel's range: twice the largest storey displacement during the excitation, so that a
    // growing free vibration leaves the panel.
    double peak_during = 0.0;
    const auto last = static_cast<std::size_t>(std::ceil(s.excitation_end_s / s.time_step_s));
    for (std::size_t i = 0; i < storeys; ++i) {
      const auto& h = s.histories.storey_displacement[i];
      std::vector<double> column(time.size(), kNaN);
      for (std::size_t j = 0; j < column.size() && j * stride < h.size(); ++j) column[j] = 1e3 * h[j * stride];
      for (std::size_t k = 0; k < std::min(last + 1, h.size()); ++k)
        if (std::isfinite(h[k])) peak_during = std::max(peak_during, std::abs(1e3 * h[k]));
      Series line;
      line.x_column = tc;
      line.y_column = spec.data.AddColumn(fmt::format("{}_storey{}_mm", tag, i + 1), column);
      line.title = panel == 1 ? Text(loop.is_mdof() ? fmt::format("storey {} (DOF {})", i + 1, i + 1) : std::string("x_d (numerical substructure)"),
                                     loop.is_mdof() ? fmt::format("storey {} (DOF {})", i + 1, i + 1) : std::string("$x_d$ (numerical substructure)"))
                              : Text("");
      line.style_index = static_cast<int>(i);
      line.line_width = 1.5;
      line.y_axis = panel;
      spec.series.push_back(line);
    }
    const double lim = std::max(1e-6, 2.0 * peak_during);
    spec.panel_y.push_back(Axis{{"x [mm]", "$x$ [mm]"}, false, -lim, lim});
    const std::string at = loop.is_mdof() ? "λ = 1" : fmt::format("fn = {:g} Hz, p = {:.2f}", run.fn_hz, run.scale);
    const std::string at_latex = loop.is_mdof() ? "$\\lambda = 1$" : fmt::format("$f_n = {:g}$~Hz, $p = {:.2f}$", run.fn_hz, run.scale);
    const std::string verdict = s.stable ? "stable" : "unstable";
    spec.panel_titles.push_back(Text(fmt::format("{}, {}: {}", Label(run.compensator), at, verdict),
                                     fmt::format("{}, {}: {}", EscapeLatex(Label(run.compensator)), at_latex, verdict)));
    std::string peaks;
    for (double x : s.peak_storey_displacement) peaks += (peaks.empty() ? "" : ", ") + FormatFixed(1e3 * x, 2);
    tab.rows.push_back({EscapeLatex(compensator.design), loop.is_mdof() ? "1" : FormatFixed(run.fn_hz, 2) + " / " + FormatFixed(run.scale, 3),
                        s.stable ? "stable" : "\\textbf{unstable}", fmt::format("{:+.3f}", s.verdict.growth_rate_per_s), peaks,
                        fmt::format("{:.3f}", s.tracking_nrmse)});
    nlohmann::json j = {{"compensator", run.compensator}, {"compensator_design", compensator.design}};
    if (loop.is_mdof()) {
      j["specimen_scale"] = run.scale;
    } else {
      j["fn_hz"] = run.fn_hz;
      j["term"] = model::to_string(term);
      j["damping_ratio"] = damping_ratio;
      j["ratio"] = run.scale;
    }
    j.update(VirtualRthsJson(s));
    results["runs"].push_back(std::move(j));
  }
  bar.Update(runs.size());
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  section.latex += fmt::format(
      "Virtual RTHS of the loop {} ({}) in discrete time at {:g}~Hz: the loop file's actuator ({}, transport delay {:g}~ms) as the true "
      "actuator in a state recursion with its exact delay, the compensator's $C(z)$, {}; {}. Ground motion {} scaled to a PGA of "
      "{:g}~m/s$^2${}, then free vibration, from which the verdict fits the growth rate of the tail. {}\n\n",
      EscapeLatex(a.loop), EscapeLatex(loop.source), rate, EscapeLatex(model::to_string(loop.actuator.form)), 1e3 * loop.actuator.delay_s,
      loop.is_mdof() ? fmt::format("a {}-DOF numerical substructure by the central difference, the specimen $Z_e(s)$ at DOF {} at its design "
                                   "scale $\\lambda = 1$",
                                   loop.mdof->dofs(), loop.mdof->interface_dof + 1)
                     : fmt::format("an SDOF numerical substructure ({} term, $\\xi = {:g}$)", model::to_string(term), damping_ratio),
      EscapeLatex(stability::DescribeConventions(loop.sampled_data)),
      "\\texttt{" + EscapeLatex(std::filesystem::path(a.ground_motion).filename().string()) + "}", a.pga,
      a.duration_s > 0.0 ? fmt::format(", its first {:g}~s", a.duration_s) : std::string(),
      loop.is_mdof() ? "The figure draws every storey's displacement relative to the ground." : "The figure draws the numerical substructure's displacement.");
  if (!effects.empty()) {
    std::string list;
    for (const auto& e : effects) list += (list.empty() ? "" : ", ") + e.ToString();
    section.latex += "The true actuator has effects beyond the loop file's plant, which the compensator is not designed for: \\texttt{" +
                     EscapeLatex(list) + "}.\n\n";
  }
  if (loop.controller.present())
    section.latex += fmt::format("The plant runs under the loop's discrete tracking controller at {:g}~Hz ({}: $u = C_{{fb}}(z)(C_{{ff}}(z)\\,y_n - x_m)$, "
                                 "computed from the measured $x_m$ and applied at once){}.\n\n",
                                 loop.controller.sample_rate_hz, EscapeLatex(loop.controller.discretisation),
                                 loop.instrumentation.present ? ", with the loop's sensor noise, converters and force capacity" : "");
  else if (loop.instrumentation.present)
    section.latex += "The loop's sensor noise, converters and force capacity are simulated.\n\n";
  section.latex += FigureLatex(files, EscapeLatex(a.title) + (loop.is_mdof() ? ": every storey's displacement." : ": the substructure's displacement."), a.id);
  section.latex += ToLatex(tab);
  section.results = std::move(results);
  section.note = fmt::format("{} runs, {} unstable", runs.size(), unstable);
  return section;
}

}  // namespace rths::report::detail
