// The simulation analyses: the Monte Carlo of Table 1 and the virtual RTHS.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/paper_reference.hpp"
#include "uncertainty/weight_spec.hpp"
#include "simulation/ground_motion.hpp"
#include "compensation/compensator.hpp"
#include "report/result_json.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/table1.hpp"

namespace rths::report::detail {

std::vector<model::ActuatorEffect> AnalysisEffects(const AnalysisSpec& a, const Context& ctx) {
  std::vector<model::ActuatorEffect> effects;
  for (const auto& e : a.effects) {
    try {
      effects.push_back(model::ActuatorEffect::Parse(e));
    } catch (const std::invalid_argument& ex) {
      throw std::invalid_argument("effects of [[analysis]] '" + a.id + "' in " + ctx.study->file + ": " + ex.what());
    }
  }
  return effects;
}

ServoVirtualRths::ServoVirtualRths(const model::ServoModel& servo, const simulation::GroundMotion& excitation, const model::Structure& structure,
                                   model::SpecimenTerm term, const compensation::CompensatorOptions& compensator,
                                   const std::vector<model::ActuatorEffect>& effects, double sample_rate_hz) {
  model::LoopDescription loop = model::LoopDescription::FromServo(servo);
  const double noise = simulation::EffectNoiseRms(effects);
  loop.instrumentation = simulation::WithEffectNoise(loop.instrumentation, false, noise, 0, sample_rate_hz);
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = sample_rate_hz;
  o.keep_histories = true;
  const std::optional<lti::TransferFunction> discrete =
      compensator.kind == compensation::CompensatorKind::kNone ? std::nullopt
                                                                : std::optional<lti::TransferFunction>(compensation::MakeCompensator(compensator).discrete());
  rths_ = std::make_unique<simulation::VirtualRths>(
      simulation::MakeVirtualRths(loop, discrete, excitation, o, simulation::SdofSite{structure, term}));
  truth_ = simulation::TruePlantOf(loop, std::nullopt, effects);
}

simulation::VirtualRthsSummary ServoVirtualRths::Run(double ratio) const { return truth_ ? rths_->Run(ratio, *truth_) : rths_->Run(ratio); }

Section MonteCarlo(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const model::ParameterBox box(servo, sv.uncertainty);
  const std::string& wspec = FirstWeight(a);
  const uncertainty::Weight weight = StudyWeight(wspec, model::LoopDescription::FromServo(servo, sv.uncertainty));
  stability::Table1Options o;
  if (!a.fn_hz.empty()) o.natural_frequencies_hz = a.fn_hz;
  o.damping_ratio = ctx.study->damping_ratio;
  o.monte_carlo.samples = static_cast<std::size_t>(a.samples);
  o.monte_carlo.seed = a.seed;
  // Table 1's own bar over its cells (on stderr, as `rths montecarlo --table1` draws it).
  o.monte_carlo.progress = ctx.progress_bars && ctx.progress != nullptr;
  o.monte_carlo.find_worst_sample = false;
  // Only the paper's Table 1 set-up has the printed values beside ours.
  const bool paper_setup = IsPaperTable1Setup(servo.coefficients(), sv.uncertainty, o.term, o.damping_ratio, false);
  if (paper_setup) o.reference = PaperTable1();
  const auto t = stability::ComputeTable1(box, weight, std::nullopt, "none", o);
  // summary.json: the table as `rths montecarlo --table1` writes it.
  nlohmann::json results = {{"loop", LoopJson(model::LoopDescription::FromServo(servo, sv.uncertainty))},
                            {"compared_with_paper", paper_setup},
                            {"table1", Table1Json(t)}};

  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, 0.0, t.rows.back().fn_hz + 1.0};
  {
    std::vector<double> rows_fn;
    for (const auto& r : t.rows) rows_fn.push_back(r.fn_hz);
    std::tie(spec.x.min, spec.x.max) = FrequencyAxisRange(rows_fn);
  }
  spec.y = {{"Unstable probability [%]", "Unstable probability [\\%]"}, false, -2.0, 60.0};
  spec.legend = "above";  // the five curves cross the plot from corner to corner
  spec.height_cm = 8.8;
  spec.png_height_px = 680;
  std::vector<double> fn;
  for (const auto& r : t.rows) fn.push_back(r.fn_hz);
  const int fc = spec.data.AddColumn("fn_hz", fn);
  const char* names[] = {"p_ku", "q1", "q2", "q3", "p_kn"};
  const char* latex_names[] = {"$p_{ku}$", "$p_{ku}+\\frac14\\Delta$", "$p_{ku}+\\frac12\\Delta$", "$p_{ku}+\\frac34\\Delta$", "$p_{kn}$"};
  for (int c = 0; c < 5; ++c) {
    std::vector<double> ours, paper, ratio;
    for (const auto& r : t.rows) {
      ours.push_back(r.unstable_percent[c]);
      ratio.push_back(r.ratios[c]);
      paper.push_back(r.paper_percent && paper_setup ? (*r.paper_percent)[c] : NAN);
    }
    spec.data.AddColumn(std::string("ratio_") + names[c], ratio);
    Series s;
    s.x_column = fc;
    s.y_column = spec.data.AddColumn(std::string("ours_percent_") + names[c], ours);
    s.title = Text(std::string("Monte Carlo, ") + names[c], std::string("Monte Carlo, ") + latex_names[c]);
    s.style_index = c;
    s.draw = Series::Draw::kLinesPoints;
    spec.series.push_back(s);
    const int pc = spec.data.AddColumn(std::string("paper_percent_") + names[c], paper);
    if (paper_setup) {
      Series p;
      p.x_column = fc;
      p.y_column = pc;
      p.title = Text(c == 0 ? "paper (Table 1)" : "");
      p.style_index = 6;
      p.colour = "#000000";
      p.draw = Series::Draw::kPoints;
      spec.series.push_back(p);
    }
  }
  const FigureFiles files = AddFigure(spec, ctx, &section);
  section.files.push_back("data/" + a.id + ".csv");
  {
    std::ofstream f(std::filesystem::path(ctx.out_dir) / "data" / (a.id + ".csv"));
    f << t.Csv();
  }
  section.latex += fmt::format(
      "{} servo models per cell, each coefficient uniform in $\\pm{:g}\\,\\%$ of servo model \\texttt{{{}}} (seed {}); "
      "$p_{{kn}}$ is the nominal margin, $p_{{ku}}$ the robust margin with the weight ``{}'', $\\Delta = p_{{kn}} - p_{{ku}}$. "
      "{} closed-loop checks in {:.2f}~s ({} threads). ",
      t.samples_per_cell, 100 * t.relative_half_width, EscapeLatex(sv.name), t.seed, EscapeLatex(WeightLabel(wspec, &sv)), t.checks,
      t.monte_carlo_time_s, t.threads);
  if (paper_setup && t.compared_cells > 0)
    section.latex += fmt::format("Against the paper's Table~1: mean absolute difference {:.2f} percentage points, largest {:.2f} "
                                 "over {} cells. ",
                                 t.mean_absolute_difference_pp, t.max_absolute_difference_pp, t.compared_cells);
  section.latex += fmt::format("No unstable sample at $p_{{ku}}$ in any row: {}.", t.robust_column_all_stable ? "yes" : "no");
  if (t.parametric_all_stable)
    section.latex += fmt::format(" At 0.999 times the exact parametric margin every sample and every Edge-Theorem family is stable: {}.",
                                 *t.parametric_all_stable ? "yes" : "no");
  section.latex += "\n\n" + FigureLatex(files, "Unstable probability of the Monte Carlo (lines) beside the paper's Table~1 (points).", a.id);
  LatexTable tab;
  tab.long_table = true;
  tab.font_size = "\\footnotesize";
  tab.caption = "Table~1: unstable probability [\\%], ours / the paper's (``--'' where the paper has no value).";
  tab.header = {"$f_n$ [Hz]", "$p_{kn}$", "$p_{ku}$", "at $p_{ku}$", "$+\\frac14\\Delta$", "$+\\frac12\\Delta$", "$+\\frac34\\Delta$", "at $p_{kn}$"};
  tab.column_spec = "rrrrrrrr";
  for (const auto& r : t.rows) {
    std::vector<std::string> cells = {fmt::format("{:g}", r.fn_hz), fmt::format("{:.4f}", r.nominal.ratio), fmt::format("{:.4f}", r.robust.ratio)};
    for (int c = 0; c < 5; ++c)
      cells.push_back(fmt::format("{:.2f} / {}", r.unstable_percent[c],
                                  r.paper_percent && paper_setup ? fmt::format("{:.2f}", (*r.paper_percent)[c]) : "--"));
    tab.rows.push_back(cells);
  }
  section.latex += ToLatex(tab);
  if (paper_setup && inputs) {
    inputs->table1.clear();
    for (const auto& r : t.rows) {
      Table1Computed c;
      c.fn_hz = r.fn_hz;
      c.ratios = r.ratios;
      for (int k = 0; k < 5; ++k) c.unstable_fraction[k] = r.unstable_percent[k] / 100.0;
      c.samples = t.samples_per_cell;
      inputs->table1.push_back(c);
    }
    inputs->table1_reading = fmt::format("{}: {} samples per cell, p_ku with {}", a.id, t.samples_per_cell, WeightLabel(wspec, &sv));
  }
  section.results = std::move(results);
  section.note = t.BriefReport();
  return section;
}

simulation::GroundMotion StudyExcitation(const AnalysisSpec& a, const Context& ctx, std::optional<double> sample_rate_hz) {
  if (a.ground_motion.empty()) throw std::invalid_argument("[[analysis]] '" + a.id + "' in " + ctx.study->file + ": needs ground_motion = \"FILE.AT2\"");
  const std::string path = (std::filesystem::path(ctx.study->directory) / a.ground_motion).lexically_normal().string();
  if (!std::filesystem::exists(path))
    throw std::invalid_argument("ground_motion '" + a.ground_motion + "' of [[analysis]] '" + a.id + "' in " + ctx.study->file + ": no file " + path);
  simulation::GroundMotion raw = simulation::ReadAt2File(path);
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = a.pga;
  go.sample_rate_hz = sample_rate_hz.value_or(ctx.study->sample_rate_hz);
  if (a.duration_s > 0.0 && a.duration_s < raw.duration_s()) {
    raw.acceleration_m_s2.resize(static_cast<std::size_t>(a.duration_s / raw.time_step_s));
    go.pad_s = 10.0;
  }
  return simulation::PrepareGroundMotion(raw, go);
}

Section VirtualRths(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const simulation::GroundMotion excitation = StudyExcitation(a, ctx);
  const std::vector<double> ratios = a.ratios.empty() ? std::vector<double>{0.1} : a.ratios;
  Section section;
  section.latex = Heading(a);
  FigureSpec spec;
  spec.id = a.id;
  const int panels = static_cast<int>(a.fn_hz.size() * a.compensators.size() * ratios.size());
  spec.panels = panels;
  spec.height_cm = std::min(20.0, 3.6 * panels + 1.5);
  spec.png_height_px = std::min(1600, 230 * panels + 100);
  spec.x = {{"Time [s]", "Time [s]"}, false, 0.0, excitation.duration_s()};
  spec.legend = "above";  // a time history leaves no corner free
  LatexTable tab;
  tab.caption = "Virtual RTHS runs: stability verdict, growth rate of the free-vibration tail and tracking error.";
  tab.header = {"$f_n$ [Hz]", "compensator", "ratio", "verdict", "growth rate [1/s]", "peak $|x_m|$ [mm]", "tracking NRMSE"};
  tab.column_spec = "rlrlrrr";
  int panel = 0;
  bool compensated_all_stable = true, any_compensated = false;
  // The figure keeps every `stride`-th sample: 400 Hz still draws a 20 Hz response with 20 points a cycle.
  const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(ctx.study->sample_rate_hz / 400.0)));
  std::vector<double> time;
  for (std::size_t k = 0; k < excitation.size(); k += stride) time.push_back(k * excitation.time_step_s);
  const int tc = spec.data.AddColumn("time_s", time);
  auto bar = AnalysisBar(a, static_cast<std::size_t>(panels), ctx);
  bar.Update(0);
  const std::vector<model::ActuatorEffect> effects = AnalysisEffects(a, ctx);
  // summary.json: every run in `rths simulate`'s JSON.
  nlohmann::json runs = nlohmann::json::array();
  // Every natural frequency of the analysis, each with every compensator and ratio.
  for (const double fn : a.fn_hz)
  for (const auto& cname : a.compensators) {
    const compensation::CompensatorChoice choice = CompensatorChoiceFor(cname, sv, *ctx.study);
    const ServoVirtualRths rths(servo, excitation, {fn, ctx.study->damping_ratio}, a.term, choice.options, effects, ctx.study->sample_rate_hz);
    for (double p : ratios) {
      const auto r = rths.Run(p);
      bar.Update(static_cast<std::size_t>(++panel));
      nlohmann::json run = {{"compensator", cname},
                            {"compensator_design", choice.Describe()},
                            {"fn_hz", fn},
                            {"term", model::to_string(a.term)},
                            {"damping_ratio", ctx.study->damping_ratio},
                            {"ratio", p}};
      run.update(VirtualRthsJson(r));
      runs.push_back(std::move(run));
      auto padded = [&](const std::vector<double>& v) {
        std::vector<double> out(time.size(), NAN);
        for (std::size_t i = 0; i < out.size() && i * stride < v.size(); ++i) out[i] = 1e3 * v[i * stride];
        return out;
      };
      const std::string tag = a.fn_hz.size() > 1 ? fmt::format("{}_fn{:g}_p{:03.0f}", cname, fn, 100 * p)
                                                 : fmt::format("{}_p{:03.0f}", cname, 100 * p);
      Series ref;
      ref.x_column = tc;
      ref.y_column = spec.data.AddColumn("reference_mm_" + tag, padded(r.histories.reference_displacement));
      ref.title = Text(panel == 1 ? "whole structure (reference)" : "");
      ref.colour = "#a0a0a0";
      ref.line_width = 2.5;
      ref.y_axis = panel;
      spec.series.push_back(ref);
      Series xm = ref;
      xm.y_column = spec.data.AddColumn("achieved_mm_" + tag, padded(r.histories.measured_displacement));
      xm.title = Text(panel == 1 ? "achieved x_m (virtual RTHS)" : "", panel == 1 ? "achieved $x_m$ (virtual RTHS)" : "");
      xm.colour = "#000000";
      xm.line_width = 1.0;
      xm.style_index = 1;  // its own dash and markers: the two curves coincide where the test tracks well
      spec.series.push_back(xm);
      std::string true_actuator;
      for (const auto& e : effects) true_actuator += (true_actuator.empty() ? ", true actuator with " : " and ") + e.ToString();
      const std::string at_fn = a.fn_hz.size() > 1 ? fmt::format("fn = {:g} Hz, ", fn) : "";
      const std::string label =
          fmt::format("{}{}, p = {:.2f}{}: {}", at_fn, CompensatorLabel(cname), p, true_actuator, r.stable ? "stable" : "unstable");
      double peak = 0.0;
      for (double v : r.histories.reference_displacement) peak = std::max(peak, std::fabs(1e3 * v));
      const double lim = std::max(1e-6, 2.0 * peak);
      spec.panel_y.push_back(Axis{{"x [mm]", "$x$ [mm]"}, false, -lim, lim});
      spec.panel_titles.push_back(Text(label));
      tab.rows.push_back({fmt::format("{:g}", fn), EscapeLatex(CompensatorLabel(cname)), fmt::format("{:.2f}", p), r.stable ? "stable" : "\\textbf{unstable}",
                          fmt::format("{:+.3f}", r.verdict.growth_rate_per_s), fmt::format("{:.2f}", 1e3 * r.peak_achieved),
                          fmt::format("{:.3f}", r.tracking_nrmse)});
      // Section 5.2's verdicts, when this is the experimental plant of Eq. 22.
      // (Only with the nominal plant as the true actuator: effects make it another experiment.)
      const bool eq22 = servo.coefficients() == model::ServoModel::Preset("experimental").coefficients() &&
                        a.term == model::SpecimenTerm::kStiffness && a.effects.empty();
      if (inputs && eq22) {
        const std::string what =
            fmt::format("{}: virtual RTHS, Eq. 22, fn = {:g} Hz, El Centro PGA {:g} m/s^2, nominal plant", a.id, fn, a.pga);
        // Each verdict with the growth rate it rests on: the run's own, the largest of "all
        // stable" runs, the smallest of "all unstable" runs.
        auto record = [&](const char* id, bool verdict, double growth_rate_per_s) {
          inputs->simulation_verdicts[id] = verdict;
          inputs->simulation_texts[id] = what;
          inputs->simulation_growth_rates[id] = growth_rate_per_s;
        };
        auto recorded = [&](const char* id, double fallback) {
          const auto it = inputs->simulation_growth_rates.find(id);
          return it == inputs->simulation_growth_rates.end() ? fallback : it->second;
        };
        const double g = r.verdict.growth_rate_per_s;
        if (std::fabs(fn - 5.0) < 1e-9 && cname == "none" && std::fabs(p - 0.08) < 1e-9) record("s52_sim_008_stable", r.stable, g);
        if (std::fabs(fn - 5.0) < 1e-9 && cname == "none" && std::fabs(p - 0.14) < 1e-9) record("s52_sim_014_unstable", !r.stable, g);
        if (std::fabs(fn - 5.0) < 1e-9 && cname == "none" && std::fabs(p - 0.20) < 1e-9) record("s52_sim_020_unstable", !r.stable, g);
        if (std::fabs(fn - 5.0) < 1e-9 && cname != "none" && std::fabs(p - 0.20) < 1e-9) {
          any_compensated = true;
          compensated_all_stable = compensated_all_stable && r.stable;
          record("s52_sim_020_comp_stable", compensated_all_stable, std::max(g, recorded("s52_sim_020_comp_stable", g)));
        }
        if (std::fabs(fn - 15.0) < 1e-9 && cname != "none" && std::fabs(p - 0.20) < 1e-9) {
          const auto it = inputs->simulation_verdicts.find("s52_sim_15hz_comp_unstable");
          const bool prev = it == inputs->simulation_verdicts.end() ? true : it->second;
          record("s52_sim_15hz_comp_unstable", prev && !r.stable, std::min(g, recorded("s52_sim_15hz_comp_unstable", g)));
        }
      }
    }
  }
  (void)any_compensated;
  const FigureFiles files = AddFigure(spec, ctx, &section);
  section.latex += fmt::format(
      "Virtual RTHS of servo model \\texttt{{{}}} in discrete time at {:g}~Hz (central-difference substructure, exact ZOH "
      "actuator), specimen in the {} term, $f_n = {}$~Hz, $\\xi = {:g}$, ground motion {} scaled to a PGA of "
      "{:g}~m/s$^2$. The true actuator is the nominal model: the runs test the nominal margin, not the uncertainty.\n\n",
      EscapeLatex(sv.name), ctx.study->sample_rate_hz, model::to_string(a.term), fmt::format("{:g}", fmt::join(a.fn_hz, ", ")),
      ctx.study->damping_ratio,
      [&] {
        // \nolinkurl breaks a long file name across lines; it takes its argument verbatim.
        const std::string name = std::filesystem::path(a.ground_motion).filename().string();
        return std::regex_match(name, std::regex("[A-Za-z0-9._-]+")) ? "\\nolinkurl{" + name + "}" : "\\texttt{" + EscapeLatex(name) + "}";
      }(),
      a.pga);
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ": achieved displacement and the whole structure's response.", a.id);
  section.latex += ToLatex(tab);
  nlohmann::json effect_specs = nlohmann::json::array();
  for (const auto& e : effects) effect_specs.push_back(e.ToString());
  section.results = {{"loop", LoopJson(model::LoopDescription::FromServo(servo, sv.uncertainty))},
                     {"effects", effect_specs},
                     {"ground_motion", a.ground_motion},
                     {"pga_m_s2", a.pga},
                     {"sample_rate_hz", ctx.study->sample_rate_hz},
                     {"length_unit", "m"},
                     {"runs", std::move(runs)}};
  section.note = fmt::format("{} runs", panel);
  return section;
}

}  // namespace rths::report::detail
