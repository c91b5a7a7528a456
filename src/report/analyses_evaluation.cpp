// The study analysis `evaluation`: the RTHS benchmark's procedure as `rths evaluate` runs it
// (simulation::EvaluateLoopRecord; its JSON report::RecordEvaluationJson) for every case (a
// [[loop]]), record and variant (a [[controller]]): the criteria J1-J9 in tables laid out like the
// benchmark's and as grouped bars, the nominal trial's tracking of the first case, the tracking
// loop's Nyquist plot with its margins (allmargin), and the RTHS and tracking margins of every
// variant and case.

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "compensation/loop_compensator.hpp"
#include "report/analyses_detail.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "simulation/evaluation.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/tracking_margins.hpp"

namespace rths::report::detail {

namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The whole-record figure keeps every stride-th sample (a 20 Hz response still has 20 points a
// cycle); the zoom window keeps every sample.
constexpr double kFigureRateHz = 400.0;
constexpr double kZoomWindowS = 2.0;
// The Nyquist plot keeps |L| below this (the PI's integrator sends L to infinity at 0 Hz).
constexpr double kNyquistClip = 4.0;

// The figures draw the target and the measured displacement of each nominal run, nothing else of
// its histories: the rest (every storey, the reference's, the force, the command: some 30 MB a
// run of the benchmark at 4096 Hz) is let go as soon as the run is in, not kept for every variant
// and case until the section is written.
void KeepTrackingHistories(simulation::VirtualRthsHistories* histories) {
  simulation::VirtualRthsHistories kept;
  kept.target = std::move(histories->target);
  kept.measured_displacement = std::move(histories->measured_displacement);
  *histories = std::move(kept);
}

// The criteria's rows, as the benchmark's table names them.
constexpr std::array<const char*, 9> kCriterionLatex{{"$J_1$ tracking delay [ms]", "$J_2$ tracking error, std [\\%]",
                                                      "$J_3$ tracking error, peak [\\%]", "$J_4$ storey 1, std [\\%]",
                                                      "$J_5$ storey 1, peak [\\%]", "$J_6$ storey 2, std [\\%]",
                                                      "$J_7$ storey 3, std [\\%]", "$J_8$ storey 2, peak [\\%]",
                                                      "$J_9$ storey 3, peak [\\%]"}};

// One variant on one case, and its evaluation under every record.
struct Run {
  std::size_t variant = 0, case_index = 0;
  model::LoopDescription loop;
  LoopCompensatorOf compensator;
  std::vector<simulation::PhysicalPlant> plants;
  std::vector<model::ParameterValues> values;
  stability::MdofLoopSummary margins;
  double scale_searched_to = 0.0;
  std::optional<stability::TrackingMargins> tracking;
  std::optional<lti::TransferFunction> tracking_loop;  // L(z) = C_fb(z) G_zoh(z)
  std::vector<simulation::RecordEvaluation> records;
};

std::string Cell(double x, int digits) { return std::isfinite(x) ? FormatFixed(x, digits) : "--"; }

std::string BlockLatex(const std::optional<model::ControllerBlock>& b) {
  if (!b) return "none";
  if (b->kind == "pi") return fmt::format("PI, $k_p = {:.4g}$, $k_i = {:.4g}$", b->kp, b->ki);
  if (b->kind == "pid") return fmt::format("PID, $k_p = {:.4g}$, $k_i = {:.4g}$, $k_d = {:.4g}$, $t_f = {:.4g}$~s", b->kp, b->ki, b->kd, b->tf);
  if (b->kind == "lead") return fmt::format("lead ${:.5g}\\,(s + {:.5g})/(s + {:.5g})$", b->gain, b->zero, b->pole);
  return "rational in $" + b->variable + "$";
}

std::string ControllerLatex(const model::ControllerDescription& c) {
  if (!c.present()) return "no tracking controller";
  return fmt::format("feedback {}; feedforward {}; {} at {:g}~Hz", BlockLatex(c.feedback), BlockLatex(c.feedforward),
                     EscapeLatex(c.discretisation), c.sample_rate_hz);
}

// The smallest phase margin over the gain crossovers [deg]: +inf without a crossover.
double SmallestPhaseMargin(const stability::AllMargins& m) {
  double out = std::numeric_limits<double>::infinity();
  for (const auto& c : m.crossovers) out = std::min(out, c.phase_margin_deg);
  return out;
}

std::string Margin(const stability::MdofLoopSummary& m, double searched_to) {
  return m.specimen_scale.limited ? FormatFixed(m.specimen_scale.scale, 3) : fmt::format("$>{:g}$", searched_to);
}

std::string CertifiedBound(const std::optional<stability::RobustBoundSummary>& b, double factor, int digits) {
  if (!b) return "--";
  return FormatFixed(factor * b->lower_bound, digits) + (stability::IsCertified(*b) ? "" : " (not certified)");
}

// Grouped bars: group g (1-based) at x = g, bar j of n at its offset in the group.
double BarX(int group, int bar, int bars, double width) { return group + (bar - 0.5 * (bars - 1)) * width; }
constexpr double kGroupWidth = 0.8;

Series Bars(int x_column, int y_column, const Text& title, int style, double width, int panel) {
  Series s;
  s.x_column = x_column;
  s.y_column = y_column;
  s.title = title;
  s.draw = Series::Draw::kBars;
  s.style_index = style;
  s.bar_width = width;
  s.y_axis = panel;
  return s;
}

Series Line(int x_column, int y_column, const Text& title, int style, int panel) {
  Series s;
  s.x_column = x_column;
  s.y_column = y_column;
  s.title = title;
  s.style_index = style;
  s.line_width = 1.5;
  s.y_axis = panel;
  return s;
}

// The top of a bar axis: a little above the largest value.
double BarTop(double largest) { return largest > 0.0 && std::isfinite(largest) ? 1.15 * largest : 1.0; }

// Every how many samples a figure over the record draws (about kFigureRateHz).
std::size_t FigureStride(double dt) {
  return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(1.0 / (dt * kFigureRateHz))));
}

// The zoom window: kZoomWindowS around the largest |target| of the first n samples.
struct ZoomWindow {
  std::size_t peak = 0, from = 0, to = 0;
};
ZoomWindow ZoomAround(const std::vector<double>& target, std::size_t n, double dt) {
  ZoomWindow w;
  for (std::size_t k = 0; k < n; ++k)
    if (std::abs(target[k]) > std::abs(target[w.peak])) w.peak = k;
  const auto half = static_cast<std::size_t>(0.5 * kZoomWindowS / dt);
  w.from = w.peak > half ? w.peak - half : 0;
  w.to = std::min(n, w.from + 2 * half);
  return w;
}

}  // namespace

Section Evaluation(const AnalysisSpec& a, const Context& ctx) {
  const Study& study = *ctx.study;
  const std::string where = "[[analysis]] '" + a.id + "' in " + study.file;
  // The variants: the [[controller]]s named, or the loops as they are.
  std::vector<std::string> variant_names;
  std::vector<const ControllerSpec*> variant_specs;
  for (const auto& name : a.controllers) {
    variant_names.push_back(name);
    variant_specs.push_back(&study.Controller(name));
  }
  if (variant_names.empty()) {
    variant_names.push_back("loop files");
    variant_specs.push_back(nullptr);
  }
  const std::size_t variants = variant_names.size(), cases = a.loops.size();
  std::vector<simulation::GroundMotion> records;
  for (const auto& g : a.ground_motions) {
    const std::string path = (fs::path(study.directory) / g).lexically_normal().string();
    if (!fs::exists(path)) throw std::invalid_argument(fmt::format("ground_motions '{}' of {}: no file {}", g, where, path));
    records.push_back(simulation::ReadGroundMotionFile(path, std::nullopt, "ground_motions (the study reads PEER .AT2 records, in g)"));
  }
  simulation::RecordEvaluationOptions ro;
  if (a.scale_to_pga)
    ro.ground_motion.target_pga_m_s2 = a.pga;
  else
    ro.ground_motion.scale = a.ground_motion_scale;
  ro.instrumentation_enabled = a.instrumentation;
  ro.growth_threshold_per_s = a.growth_threshold_per_s;

  std::vector<Run> runs;
  auto bar = AnalysisBar(a, variants * cases, ctx);
  for (std::size_t v = 0; v < variants; ++v)
    for (std::size_t c = 0; c < cases; ++c) {
      bar.Update(runs.size());
      Run run;
      run.variant = v;
      run.case_index = c;
      const model::LoopDescription& own = study.Loop(a.loops[c]).description;
      try {
        run.loop = variant_specs[v] ? variant_specs[v]->Apply(own) : own;
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": " + e.what());
      }
      run.compensator = BuildLoopCompensator(run.loop, run.loop.compensator.kind);
      try {
        run.plants = simulation::TrialPlants(run.loop, static_cast<std::size_t>(a.trials), a.seed, &run.values);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": trials: " + e.what());
      }
      // The margins `rths evaluate` puts beside the criteria (with `certified`, --certified's).
      stability::MarginOptions mo;
      mo.compute_parametric = a.certified;
      mo.compute_robust_parametric = a.certified;
      run.scale_searched_to = mo.mdof_scale_max;
      run.margins = stability::ComputeMdofLoop(run.loop, run.compensator.continuous, run.compensator.name, mo);
      run.tracking = stability::ComputeTrackingMargins(run.loop);
      run.tracking_loop = stability::DiscreteTrackingLoop(run.loop);
      for (std::size_t r = 0; r < records.size(); ++r) {
        simulation::RecordEvaluationOptions o = ro;
        // The nominal run of the first record draws the tracking figures: the first variant's of the
        // first case in detail, every variant's and case's tracking error beside one another.
        o.keep_nominal_histories = r == 0;
        try {
          run.records.push_back(simulation::EvaluateLoopRecord(run.loop, run.compensator.discrete, run.plants, records[r], o));
          if (run.records.back().nominal_run) KeepTrackingHistories(&run.records.back().nominal_run->histories);
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument(fmt::format("{}, loop '{}', ground motion '{}': {}", where, a.loops[c], a.ground_motions[r], e.what()));
        }
      }
      runs.push_back(std::move(run));
    }
  bar.Update(runs.size());
  auto run_of = [&](std::size_t v, std::size_t c) -> const Run& { return runs[v * cases + c]; };

  Section section;
  section.latex = Heading(a);
  // summary.json: rths evaluate's results[] entries, each with its variant and case, and the
  // tracking margins beside the loop's.
  nlohmann::json results = nlohmann::json::array();
  for (const Run& run : runs)
    for (std::size_t r = 0; r < records.size(); ++r) {
      nlohmann::json j = RecordEvaluationJson(run.loop, a.ground_motions[r], run.records[r], run.values,
                                              EvaluationMarginsJson(run.margins, run.scale_searched_to, a.certified));
      j["variant"] = variant_names[run.variant];
      j["case"] = a.loops[run.case_index];
      j["compensator_design"] = run.compensator.design;
      j["tracking_margins"] = TrackingMarginsJson(run.tracking);
      results.push_back(std::move(j));
    }
  nlohmann::json variants_json = nlohmann::json::array();
  for (std::size_t v = 0; v < variants; ++v)
    variants_json.push_back({{"name", variant_names[v]},
                             {"file", variant_specs[v] && !variant_specs[v]->file.empty() ? nlohmann::json(variant_specs[v]->file) : nlohmann::json(nullptr)},
                             {"compensator", variant_specs[v] && !variant_specs[v]->compensator.empty() ? nlohmann::json(variant_specs[v]->compensator)
                                                                                                        : nlohmann::json(nullptr)}});
  section.results = {{"request",
                      {{"loops", a.loops},
                       {"ground_motions", a.ground_motions},
                       {"ground_motion_scale", a.scale_to_pga ? nlohmann::json(nullptr) : nlohmann::json(a.ground_motion_scale)},
                       {"pga_m_s2", a.scale_to_pga ? nlohmann::json(a.pga) : nlohmann::json(nullptr)},
                       {"pad_s", ro.ground_motion.pad_s},
                       {"trials", a.trials},
                       {"seed", a.seed},
                       {"instrumentation", a.instrumentation},
                       {"certified", a.certified},
                       {"growth_threshold_per_s", a.growth_threshold_per_s}}},
                     {"variants", variants_json},
                     {"partition", "nominal: the numerical substructure is the reference structure minus the nominal specimen in every trial"},
                     {"results", results}};

  // The text: what ran.
  const simulation::RecordEvaluation& first = runs.front().records.front();
  std::string record_list;
  for (std::size_t r = 0; r < records.size(); ++r)
    record_list += fmt::format("{}\\texttt{{{}}} (PGA {:.3f}~m/s$^2$ after {})", r == 0 ? "" : r + 1 == records.size() ? " and " : ", ",
                               BreakableLatex(fs::path(a.ground_motions[r]).filename().string()), runs.front().records[r].pga_m_s2,
                               a.scale_to_pga ? fmt::format("scaling to {:g}~m/s$^2$", a.pga)
                                              : fmt::format("the factor {:g}", runs.front().records[r].ground_motion_scale));
  std::string case_list;
  for (std::size_t c = 0; c < cases; ++c)
    case_list += fmt::format("{}{} (\\texttt{{{}}})", c == 0 ? "" : ", ", EscapeLatex(a.loops[c]),
                             BreakableLatex(fs::path(study.Loop(a.loops[c]).description.source).filename().string()));
  section.latex += fmt::format(
      "The RTHS benchmark's procedure as \\texttt{{rths evaluate}} runs it, for the cases {} under {}: the virtual RTHS at the loops' "
      "rate ({:g}~Hz) of the nominal plant{}, {}, judged over the record's {} samples by the benchmark's criteria $J_1$--$J_9$ "
      "($J_1$ the lag of the largest correlation of $x_m$ with $y_n$, $J_2$, $J_3$ the tracking error's std and peak over $y_n$'s, "
      "$J_4$--$J_9$ the storeys' errors against the reference structure's response), and the stability verdict over {:g}~s of free "
      "vibration after it{}. The numerical substructure is the nominal partition in every trial.\n\n",
      case_list, record_list, first.sample_rate_hz,
      a.trials > 1 ? fmt::format(" (trial 1) and of {} plants drawn from the loop files' distributions (seed {})", a.trials - 1, a.seed)
                   : std::string(" (one trial)"),
      a.instrumentation ? "with the loops' sensor noise, converters and force capacity" : "with ideal sensors and converters",
      first.record_samples, ro.ground_motion.pad_s,
      a.growth_threshold_per_s > 0.0 ? fmt::format(" (stable when the fitted growth rate of its envelope is below {:g}~1/s: sensor noise keeps a "
                                                   "stable loop ringing at its floor, whose fitted rate scatters about 0)",
                                                   a.growth_threshold_per_s)
                                     : std::string(" (stable when the fitted growth rate of its envelope is negative)"));
  if (variant_specs.front() || variants > 1) {
    section.latex += fmt::format("The loops' own tracking controller: {}. The variants compared:\n\\begin{{itemize}}\n",
                                 ControllerLatex(study.Loop(a.loops[0]).description.controller));
    for (std::size_t v = 0; v < variants; ++v) {
      const ControllerSpec* spec = variant_specs[v];
      const Run& r0 = run_of(v, 0);
      const std::string controller = !spec || !spec->controller ? "the loops' own controller"
                                     : spec->file.empty()
                                         ? "its own controller (" + ControllerLatex(r0.loop.controller) + ")"
                                         : "the controller of \\texttt{" + BreakableLatex(spec->file) + "} (" + ControllerLatex(r0.loop.controller) + ")";
      section.latex += fmt::format("\\item {}: {}; series compensator {}{}.\n", EscapeLatex(variant_names[v]), controller,
                                   r0.compensator.name == "none" ? std::string("none") : EscapeLatex(r0.compensator.design),
                                   cases > 1 && r0.compensator.name != "none" ? " (the first case's; each case's is designed for its loop)" : "");
    }
    section.latex += "\\end{itemize}\n\n";
  }

  // (a) The benchmark's table: rows J1-J9, columns the cases; the nominal trial (and with trials
  // the statistics), for each variant and record.
  FigureData criteria_csv;
  criteria_csv.AddColumn("criterion", {1, 2, 3, 4, 5, 6, 7, 8, 9});
  for (std::size_t v = 0; v < variants; ++v)
    for (std::size_t r = 0; r < records.size(); ++r) {
      LatexTable t;
      t.header = {"criterion"};
      for (const auto& name : a.loops) t.header.push_back(EscapeLatex(name));
      t.column_spec = "l" + std::string(cases, 'r');
      const std::string of = (variants > 1 ? ", " + EscapeLatex(variant_names[v]) : std::string()) +
                             (records.size() > 1 ? ", \\texttt{" + BreakableLatex(fs::path(a.ground_motions[r]).filename().string()) + "}" : std::string());
      // The first table says what the tables hold; the others name their variant.
      t.caption = v == 0 && r == 0 ? "The criteria of the nominal trial" + of + " (the benchmark's table: $J_1$ to 0.1~ms, $J_2$--$J_9$ to 0.01~\\%)."
                                   : "The criteria of the nominal trial" + of + ".";
      t.label = fmt::format("tab:{}_j_{}_{}", a.id, v + 1, r + 1);
      LatexTable stats = t;
      stats.caption = fmt::format("The criteria over the {} trials{}: mean $\\pm$ std (max).", a.trials, of);
      stats.label = fmt::format("tab:{}_jstats_{}_{}", a.id, v + 1, r + 1);
      for (int j = 1; j <= 9; ++j) {
        std::vector<std::string> row{kCriterionLatex[static_cast<std::size_t>(j - 1)]}, srow = row;
        for (std::size_t c = 0; c < cases; ++c) {
          const auto& s = run_of(v, c).records[r].summary;
          const auto k = static_cast<std::size_t>(j - 1);
          row.push_back(simulation::FormatCriterion(j, s.nominal.Values()[k]));
          srow.push_back(fmt::format("{} $\\pm$ {} ({})", simulation::FormatCriterion(j, s.mean.Values()[k]),
                                     simulation::FormatCriterion(j, s.std.Values()[k]), simulation::FormatCriterion(j, s.max.Values()[k])));
        }
        t.rows.push_back(row);
        stats.rows.push_back(srow);
      }
      section.latex += ToLatex(t);
      if (a.trials > 1) {
        stats.font_size = "\\footnotesize";
        section.latex += ToLatex(stats);
      }
      for (std::size_t c = 0; c < cases; ++c) {
        const auto& s = run_of(v, c).records[r].summary;
        const std::string stem = ColumnSafe(variant_names[v] + "_" + a.loops[c] + (records.size() > 1 ? "_gm" + std::to_string(r + 1) : ""));
        auto column = [](const simulation::EvaluationCriteria& e) {
          const auto x = e.Values();
          return std::vector<double>(x.begin(), x.end());
        };
        criteria_csv.AddColumn(stem + "_nominal", column(s.nominal));
        if (a.trials > 1) {
          criteria_csv.AddColumn(stem + "_mean", column(s.mean));
          criteria_csv.AddColumn(stem + "_std", column(s.std));
          criteria_csv.AddColumn(stem + "_max", column(s.max));
        }
      }
    }
  AddDataCsv(a.id, criteria_csv, ctx, &section);  // the tables' numbers; the figures write their own

  // (b) J2-J9 as grouped bars (one group per criterion) and J1 on its own axis, the nominal trial
  // of the first record. One variant: a bar per case. Several: a panel per case, a bar per variant.
  {
    const bool by_case = variants == 1;
    const int bars = static_cast<int>(by_case ? cases : variants);
    const int panels = by_case ? 1 : static_cast<int>(cases);
    const double width = kGroupWidth / bars;
    FigureSpec spec;
    spec.id = a.id + "_criteria";
    spec.legend = "above";
    spec.panels = panels;
    spec.height_cm = by_case ? 8.0 : std::min(21.0, 4.2 * panels + 2.0);
    spec.png_height_px = by_case ? 600 : std::min(1600, 300 * panels + 120);
    spec.x = {{"", ""}, false, 0.4, 8.6};
    for (int g = 1; g <= 8; ++g) spec.x_ticks.emplace_back(g, Text(fmt::format("J{}", g + 1), fmt::format("$J_{{{}}}$", g + 1)));
    double top = 0.0, bottom = std::numeric_limits<double>::infinity();
    for (const Run& run : runs) {
      const auto j = run.records.front().summary.nominal.Values();
      for (std::size_t k = 1; k < 9; ++k)
        if (std::isfinite(j[k]) && j[k] > 0.0) top = std::max(top, j[k]), bottom = std::min(bottom, j[k]);
    }
    // Criteria a decade apart (a poor controller beside good ones) on a logarithmic axis, whose
    // bars rise from the decade below the smallest, so that the small ones stay readable.
    const bool log = top > 10.0 * bottom;
    const Axis y = log ? Axis{{"J [%] (log scale)", "$J$ [\\%] (log scale)"}, true, std::pow(10.0, std::floor(std::log10(bottom))),
                              1.6 * top}
                       : Axis{{"J [%]", "$J$ [\\%]"}, false, 0.0, BarTop(top)};
    for (int p = 1; p <= panels; ++p) {
      spec.panel_y.push_back(y);
      if (!by_case) spec.panel_titles.push_back(Text(a.loops[static_cast<std::size_t>(p - 1)]));
    }
    if (by_case) spec.y = y;
    for (int p = 1; p <= panels; ++p)
      for (int b = 0; b < bars; ++b) {
        const Run& run = by_case ? run_of(0, static_cast<std::size_t>(b)) : run_of(static_cast<std::size_t>(b), static_cast<std::size_t>(p - 1));
        const std::string label = by_case ? a.loops[static_cast<std::size_t>(b)] : variant_names[static_cast<std::size_t>(b)];
        std::vector<double> x, jv;
        const auto j = run.records.front().summary.nominal.Values();
        for (int g = 1; g <= 8; ++g) {
          x.push_back(BarX(g, b, bars, width));
          jv.push_back(j[static_cast<std::size_t>(g)]);
        }
        const std::string stem = ColumnSafe(variant_names[run.variant] + "_" + a.loops[run.case_index]);
        const int xc = spec.data.AddColumn(stem + "_x", x);
        const int yc = spec.data.AddColumn(stem + "_J2_J9_percent", jv);
        spec.series.push_back(Bars(xc, yc, p == 1 ? Text(label) : Text(""), b, width, p));
      }
    const FigureFiles files = AddFigureAndData(spec, ctx, &section);
    section.latex += FigureLatex(files,
                                 EscapeLatex(a.title) + ": the criteria $J_2$--$J_9$ of the nominal trial" +
                                     (by_case ? ", one bar per case" : ", one panel per case, one bar per variant") +
                                     (records.size() > 1 ? " (the first record)" : "") + ".",
                                 spec.id);

    FigureSpec delay;
    delay.id = a.id + "_delay";
    delay.legend = by_case ? "off" : "above";
    delay.height_cm = 6.5;
    delay.png_height_px = 480;
    const int groups = static_cast<int>(cases), delay_bars = static_cast<int>(variants);
    const double delay_width = kGroupWidth / delay_bars;
    delay.x = {{"", ""}, false, 0.4, groups + 0.6};
    for (int g = 1; g <= groups; ++g) delay.x_ticks.emplace_back(g, Text(a.loops[static_cast<std::size_t>(g - 1)]));
    double longest = 0.0;
    for (const Run& run : runs)
      if (std::isfinite(run.records.front().summary.nominal.J1)) longest = std::max(longest, run.records.front().summary.nominal.J1);
    delay.y = {{"J1 tracking delay [ms]", "$J_1$ tracking delay [ms]"}, false, 0.0, BarTop(longest)};
    for (int b = 0; b < delay_bars; ++b) {
      std::vector<double> x, jv;
      for (int g = 1; g <= groups; ++g) {
        x.push_back(BarX(g, b, delay_bars, delay_width));
        jv.push_back(run_of(static_cast<std::size_t>(b), static_cast<std::size_t>(g - 1)).records.front().summary.nominal.J1);
      }
      const int xc = delay.data.AddColumn(ColumnSafe(variant_names[static_cast<std::size_t>(b)]) + "_x", x);
      const int yc = delay.data.AddColumn(ColumnSafe(variant_names[static_cast<std::size_t>(b)]) + "_J1_ms", jv);
      delay.series.push_back(Bars(xc, yc, Text(variant_names[static_cast<std::size_t>(b)]), b, delay_width, 1));
      delay.series.back().bar_label_format = "%.1f";  // J1's 0.1 ms, and a bar of 0 ms reads as one
    }
    const FigureFiles df = AddFigureAndData(delay, ctx, &section);
    section.latex += FigureLatex(df, EscapeLatex(a.title) + ": the tracking delay $J_1$ of the nominal trial per case" +
                                         (by_case ? "" : ", one bar per variant") + ".",
                                 delay.id);
  }

  // (c) The tracking of the first case's nominal trial: the target y_n and the measured x_m over
  // the record with the error x_m - y_n, and a window around the target's peak at every sample.
  {
    const Run& run = run_of(0, 0);
    const simulation::VirtualRthsSummary& s = *run.records.front().nominal_run;
    const auto& yn = s.histories.target;
    const auto& xm = s.histories.measured_displacement;
    const std::size_t n = std::min({run.records.front().record_samples, yn.size(), xm.size()});
    const double dt = s.time_step_s;
    auto figure = [&](const std::string& id, std::size_t from, std::size_t to, std::size_t stride) {
      FigureSpec spec;
      spec.id = id;
      spec.panels = 2;
      spec.legend = "above";
      spec.height_cm = 10.0;
      spec.png_height_px = 700;
      spec.x = {{"Time [s]", "Time [s]"}, false, from * dt, (to - 1) * dt};
      std::vector<double> t, target, measured, error;
      double peak_x = 0.0, peak_e = 0.0;
      for (std::size_t k = from; k < to; k += stride) {
        t.push_back(k * dt);
        target.push_back(1e3 * yn[k]);
        measured.push_back(1e3 * xm[k]);
        error.push_back(1e3 * (xm[k] - yn[k]));
        peak_x = std::max({peak_x, std::abs(target.back()), std::abs(measured.back())});
        peak_e = std::max(peak_e, std::abs(error.back()));
      }
      const int tc = spec.data.AddColumn("time_s", t);
      spec.series.push_back(Line(tc, spec.data.AddColumn("target_yn_mm", target), Text("target y_n", "target $y_n$"), 0, 1));
      spec.series.push_back(Line(tc, spec.data.AddColumn("measured_xm_mm", measured), Text("measured x_m", "measured $x_m$"), 1, 1));
      // The error alone in its panel, out of the legend above the first: its axis says what it is,
      // a thin solid line (sensor noise makes it dense) without markers.
      Series e = Line(tc, spec.data.AddColumn("error_xm_minus_yn_mm", error), Text(""), 0, 2);
      e.line_width = 1.0;
      e.point = -1;
      spec.series.push_back(e);
      const double lx = 1.1 * std::max(peak_x, 1e-6), le = 1.1 * std::max(peak_e, 1e-9);
      spec.panel_y = {Axis{{"Displacement [mm]", "Displacement [mm]"}, false, -lx, lx},
                      Axis{{"Error x_m − y_n [mm]", "Error $x_m - y_n$ [mm]"}, false, -le, le}};
      return spec;
    };
    const std::size_t stride = FigureStride(dt);
    const ZoomWindow window = ZoomAround(yn, n, dt);
    const std::size_t peak = window.peak, from = window.from, to = window.to;
    const std::string case_latex = EscapeLatex(a.loops[0]) + (variants > 1 ? ", " + EscapeLatex(variant_names[0]) : std::string());
    const FigureFiles whole = AddFigureAndData(figure(a.id + "_tracking", 0, n, stride), ctx, &section);
    section.latex += FigureLatex(whole,
                                 fmt::format("{}: the nominal trial's target $y_n$ and measured $x_m$ over the record (every {}th sample), and the "
                                             "tracking error, {}.",
                                             EscapeLatex(a.title), stride, case_latex),
                                 a.id + "_tracking");
    const FigureFiles zoom = AddFigureAndData(figure(a.id + "_tracking_zoom", from, to, 1), ctx, &section);
    section.latex += FigureLatex(zoom,
                                 fmt::format("{}: {:g}~s around the target's peak at {:.2f}~s, every sample at {:g}~Hz, {}.", EscapeLatex(a.title),
                                             kZoomWindowS, peak * dt, 1.0 / dt, case_latex),
                                 a.id + "_tracking_zoom");
  }

  // (c') The tracking error x_m - y_n of every variant's nominal trial, one panel per case, each
  // variant in a style of its own: how the controllers track over the same record, and every
  // sample over a window around the first case's target peak.
  if (variants * cases > 1) {
    std::size_t n = std::numeric_limits<std::size_t>::max();
    double dt = 0.0;
    for (const Run& run : runs) {
      const simulation::VirtualRthsSummary& s = *run.records.front().nominal_run;
      n = std::min({n, run.records.front().record_samples, s.histories.target.size(), s.histories.measured_displacement.size()});
      dt = s.time_step_s;
    }
    auto figure = [&](const std::string& id, std::size_t from, std::size_t to, std::size_t stride) {
      FigureSpec spec;
      spec.id = id;
      spec.panels = static_cast<int>(cases);
      spec.legend = "above";
      spec.height_cm = std::min(20.0, 3.0 + 3.5 * static_cast<double>(cases));
      spec.png_height_px = 250 + 225 * static_cast<int>(cases);
      spec.x = {{"Time [s]", "Time [s]"}, false, static_cast<double>(from) * dt, static_cast<double>(to - 1) * dt};
      std::vector<double> t;
      for (std::size_t k = from; k < to; k += stride) t.push_back(static_cast<double>(k) * dt);
      const int tc = spec.data.AddColumn("time_s", t);
      for (std::size_t c = 0; c < cases; ++c) {
        double peak = 0.0;
        for (std::size_t v = 0; v < variants; ++v) {
          const simulation::VirtualRthsSummary& s = *run_of(v, c).records.front().nominal_run;
          std::vector<double> e;
          for (std::size_t k = from; k < to; k += stride) {
            e.push_back(1e3 * (s.histories.measured_displacement[k] - s.histories.target[k]));
            peak = std::max(peak, std::abs(e.back()));
          }
          const int column = spec.data.AddColumn(fmt::format("error_mm_variant{}_case{}", v + 1, c + 1), e);
          // The legend (above the first panel) names each variant once.
          Series line = Line(tc, column, c == 0 ? Text(variant_names[v]) : Text(""), static_cast<int>(v), static_cast<int>(c) + 1);
          line.line_width = 1.0;
          spec.series.push_back(line);
        }
        const double l = 1.1 * std::max(peak, 1e-9);
        spec.panel_y.push_back(Axis{{"x_m − y_n [mm]", "$x_m - y_n$ [mm]"}, false, -l, l});
        spec.panel_titles.push_back(Text(a.loops[c]));
      }
      return spec;
    };
    const std::string what = variants > 1 ? "variant" : "case";
    const std::size_t stride = FigureStride(dt);
    const FigureSpec whole = figure(a.id + "_tracking_error", 0, n, stride);
    section.latex += FigureLatex(AddFigureAndData(whole, ctx, &section),
                                 fmt::format("{}: the tracking error $x_m - y_n$ of the nominal trial of every {} under the first "
                                             "record (every {}th sample), one panel per case.",
                                             EscapeLatex(a.title), what, stride),
                                 whole.id);
    const ZoomWindow window = ZoomAround(run_of(0, 0).records.front().nominal_run->histories.target, n, dt);
    const FigureSpec zoom = figure(a.id + "_tracking_error_zoom", window.from, window.to, 1);
    section.latex += FigureLatex(AddFigureAndData(zoom, ctx, &section),
                                 fmt::format("{}: the same, every sample over {:g}~s around the first case's target peak at {:.2f}~s.",
                                             EscapeLatex(a.title), kZoomWindowS, static_cast<double>(window.peak) * dt),
                                 zoom.id);
  }

  // (d) The tracking loop L(z) = C_fb(z) G_zoh(z) on the unit circle, one curve per distinct loop
  // of the variants and cases, with the critical point, the unit circle and the crossovers; and
  // its margins as allmargin gives them.
  std::vector<const Run*> distinct;
  for (const Run& run : runs) {
    if (!run.tracking_loop) continue;
    bool seen = false;
    for (const Run* d : distinct)
      seen = seen || (d->tracking_loop->num().ascending() == run.tracking_loop->num().ascending() &&
                      d->tracking_loop->den().ascending() == run.tracking_loop->den().ascending());
    if (!seen) distinct.push_back(&run);
  }
  if (!distinct.empty()) {
    bool several_cases = false;
    for (const Run* d : distinct) several_cases = several_cases || d->case_index != 0;
    auto label = [&](const Run& r) { return variant_names[r.variant] + (several_cases ? ", " + a.loops[r.case_index] : std::string()); };
    FigureSpec nyquist;
    nyquist.id = a.id + "_nyquist";
    nyquist.legend = "outside right top";
    nyquist.width_cm = 14.0;
    nyquist.height_cm = 9.5;
    nyquist.png_width_px = 900;
    nyquist.png_height_px = 650;
    nyquist.equal_axes = true;
    nyquist.x = {{"Re L(e^{jωT})", "$\\mathrm{Re}\\,L(e^{j\\omega T})$"}, false, -2.5, 1.5};
    nyquist.y = {{"Im L(e^{jωT})", "$\\mathrm{Im}\\,L(e^{j\\omega T})$"}, false, -2.0, 2.0};
    const double T = 1.0 / distinct.front()->loop.controller.sample_rate_hz;
    const int points = 4000;
    std::vector<double> f_hz;
    for (int i = 0; i < points; ++i) f_hz.push_back(0.05 * std::pow(0.999 / (2.0 * T) / 0.05, static_cast<double>(i) / (points - 1)));
    nyquist.data.AddColumn("frequency_hz", f_hz);
    std::vector<double> gx, gy, px, py;
    int style = 0;
    for (const Run* d : distinct) {
      const lti::TransferFunction& l = *d->tracking_loop;
      auto at = [&](double f) { return l(std::exp(std::complex<double>(0.0, kTwoPi * f * l.sample_time_s()))); };
      std::vector<double> re, im;
      for (double f : f_hz) {
        const std::complex<double> v = at(f);
        const bool in_view = std::abs(v) < kNyquistClip;
        re.push_back(in_view ? v.real() : kNaN);
        im.push_back(in_view ? v.imag() : kNaN);
      }
      const std::string stem = ColumnSafe(label(*d));
      const int rc = nyquist.data.AddColumn(stem + "_re", re), ic = nyquist.data.AddColumn(stem + "_im", im);
      Series curve = Line(rc, ic, Text(label(*d)), style++, 1);
      curve.line_width = 2.0;
      nyquist.series.push_back(curve);
      for (const auto& c : d->tracking->discrete.crossovers) {
        const std::complex<double> v = at(c.frequency_hz);
        gx.push_back(v.real());
        gy.push_back(v.imag());
      }
      for (const auto& c : d->tracking->discrete.phase_crossovers) {
        const std::complex<double> v = at(c.frequency_hz);
        px.push_back(v.real());
        py.push_back(v.imag());
      }
    }
    // The reference marks in columns of the curves' length (NaN beyond their own rows).
    auto padded = [&](std::vector<double> v) {
      v.resize(static_cast<std::size_t>(points), kNaN);
      return v;
    };
    std::vector<double> cx, cy;
    for (int i = 0; i <= 360; ++i) {
      cx.push_back(std::cos(kTwoPi * i / 360.0));
      cy.push_back(std::sin(kTwoPi * i / 360.0));
    }
    Series circle = Line(nyquist.data.AddColumn("unit_circle_re", padded(cx)), nyquist.data.AddColumn("unit_circle_im", padded(cy)),
                         Text("unit circle |L| = 1", "unit circle $|L| = 1$"), style, 1);
    circle.colour = "#000000";
    circle.line_width = 1.0;
    circle.dash = 3;
    circle.point = -1;
    nyquist.series.push_back(circle);
    auto marks = [&](const std::vector<double>& x, const std::vector<double>& y, const std::string& stem, const Text& title, int point) {
      if (x.empty()) return;
      Series m = Line(nyquist.data.AddColumn(stem + "_re", padded(x)), nyquist.data.AddColumn(stem + "_im", padded(y)), title, style, 1);
      m.draw = Series::Draw::kPoints;
      m.point = point;
      m.colour = "#000000";
      m.point_size = 1.4;
      nyquist.series.push_back(m);
    };
    marks(gx, gy, "gain_crossovers", Text("gain crossovers"), 7);   // filled circles
    marks(px, py, "phase_crossovers", Text("phase crossovers"), 5);  // filled squares
    marks({-1.0}, {0.0}, "critical", Text("critical point −1", "critical point $-1$"), 3);  // a star
    const FigureFiles nf = AddFigureAndData(nyquist, ctx, &section);
    section.latex += FigureLatex(nf,
                                 EscapeLatex(a.title) +
                                     ": Nyquist plot of the discrete tracking loop $L(e^{j\\omega T}) = C_{fb}(z)\\,G_{zoh}(z)$ (the feedback "
                                     "controller and the zero-order hold of the nominal plant) near the critical point, from 0.05~Hz to the "
                                     "Nyquist frequency, with its gain and phase crossovers.",
                                 nyquist.id);
    LatexTable tm;
    tm.header = {"tracking loop", "crossover", "$f$ [Hz]", "phase margin [deg]", "delay margin [ms]", "gain margin"};
    tm.column_spec = ">{\\raggedright\\arraybackslash}p{3.6cm}lrrrr";
    tm.font_size = "\\footnotesize";
    for (const Run* d : distinct) {
      const stability::AllMargins& m = d->tracking->discrete;
      bool first_row = true;
      auto name = [&]() {
        const std::string out = first_row ? EscapeLatex(label(*d)) : std::string();
        first_row = false;
        return out;
      };
      for (const auto& c : m.crossovers)
        tm.rows.push_back({name(), "gain", FormatFixed(c.frequency_hz, 2), FormatFixed(c.phase_margin_deg, 2), FormatFixed(1e3 * c.delay_margin_s, 3), ""});
      for (const auto& c : m.phase_crossovers)
        tm.rows.push_back({name(), "phase", FormatFixed(c.frequency_hz, 2), "", "", "$" + FormatScientificLatex(c.gain_margin, 2) + "$"});
      const auto& box = d->tracking->box;
      const std::string verdict = std::string("closed loop ") + (m.stable ? "stable" : "\\textbf{unstable}") +
                                  (box.checked ? box.certified_stable ? "; stable for every plant of the box (certified)"
                                                                      : "; \\textbf{not proven} stable over the box"
                                               : "");
      tm.rows.push_back({name(), "\\multicolumn{5}{l}{" + verdict + "}"});
    }
    tm.caption = "The discrete tracking loop's margins as MATLAB's \\texttt{allmargin} gives them (every gain crossover with its phase and "
                 "delay margin, every phase crossover with its gain margin; the one at the Nyquist frequency, where L is real, with "
                 "the largest), and its stability over the parameter box. The continuous loop's are in summary.json.";
    tm.label = "tab:" + a.id + "_tracking_margins";
    section.latex += ToLatex(tm);
  }

  // (e) The margins of every variant and case beside the virtual RTHS verdict.
  {
    LatexTable t;
    t.header = {"variant", "case", "$\\lambda$ margin", "delay margin [ms]", "tracking PM [deg]", "tracking GM", "tracking DM [ms]", "RTHS unstable"};
    if (a.certified) t.header = {"variant", "case", "$\\lambda$ margin", "certified", "delay margin [ms]", "certified", "tracking PM [deg]",
                                 "tracking GM", "tracking DM [ms]", "RTHS unstable"};
    // Numeric columns whose headers wrap, and tighter column gaps: ten columns fit the text width.
    const std::string number = ">{\\raggedleft\\arraybackslash}p{1.15cm}";
    t.column_spec = ">{\\raggedright\\arraybackslash}p{2.7cm}l";
    for (std::size_t i = 2; i < t.header.size(); ++i) t.column_spec += number;
    t.font_size = "\\scriptsize\\setlength{\\tabcolsep}{3pt}";
    FigureSpec margin;
    margin.id = a.id + "_margins";
    margin.legend = variants == 1 ? "off" : "above";
    margin.height_cm = 7.0;
    margin.png_height_px = 520;
    const int groups = static_cast<int>(cases), bars = static_cast<int>(variants);
    const double width = kGroupWidth / bars;
    margin.x = {{"", ""}, false, 0.4, groups + 0.6};
    for (int g = 1; g <= groups; ++g) margin.x_ticks.emplace_back(g, Text(a.loops[static_cast<std::size_t>(g - 1)]));
    double top = 0.0;
    for (std::size_t v = 0; v < variants; ++v) {
      std::vector<double> x, y;
      for (std::size_t c = 0; c < cases; ++c) {
        const Run& run = run_of(v, c);
        const auto& m = run.margins;
        std::size_t unstable = 0, trials = 0;
        for (const auto& r : run.records) unstable += r.summary.unstable, trials += r.summary.trials;
        const stability::AllMargins* tr = run.tracking ? &run.tracking->discrete : nullptr;
        std::vector<std::string> row{c == 0 ? EscapeLatex(variant_names[v]) : "", EscapeLatex(a.loops[c]),
                                     m.stable ? Margin(m, run.scale_searched_to) : "\\textbf{unstable}"};
        if (a.certified) row.push_back(CertifiedBound(m.robust_scale, 1.0, 3));
        row.push_back(m.delay.stable ? Cell(1e3 * m.delay.delay_margin_s, 2) : "--");
        if (a.certified) row.push_back(CertifiedBound(m.robust_delay, 1e3, 2));
        for (std::string cell : {tr ? Cell(SmallestPhaseMargin(*tr), 2) : "--", tr ? Cell(tr->gain_margin, 3) : "--",
                                 tr ? Cell(1e3 * tr->delay_margin_s, 3) : "--", fmt::format("{} of {}", unstable, trials)})
          row.push_back(cell);
        t.rows.push_back(row);
        const double value = a.certified && m.robust_scale && stability::IsCertified(*m.robust_scale) ? m.robust_scale->lower_bound
                             : m.specimen_scale.limited                                                 ? m.specimen_scale.scale
                                                                                                        : kNaN;
        x.push_back(BarX(static_cast<int>(c) + 1, static_cast<int>(v), bars, width));
        y.push_back(value);
        if (std::isfinite(value)) top = std::max(top, value);
      }
      const std::string stem = ColumnSafe(variant_names[v]);
      const int xc = margin.data.AddColumn(stem + "_x", x);
      const int yc = margin.data.AddColumn(stem + (a.certified ? "_certified_scale_margin" : "_specimen_scale_margin"), y);
      margin.series.push_back(Bars(xc, yc, Text(variant_names[v]), static_cast<int>(v), width, 1));
      margin.series.back().bar_label_format = "%.1f";
    }
    margin.y = {{a.certified ? "Certified scale margin λ" : "Specimen scale margin λ",
                 a.certified ? "Certified scale margin $\\lambda$" : "Specimen scale margin $\\lambda$"},
                false,
                0.0,
                BarTop(top)};
    t.caption = fmt::format("The margins of every variant and case: the RTHS loop's specimen scale margin $\\lambda$ and its delay margin at "
                            "$\\lambda = 1$ (continuous, as \\texttt{{rths margin --loop}} gives them{}); the discrete tracking loop's smallest "
                            "phase margin, its gain margin and its smallest delay margin (allmargin); and the virtual RTHS runs (trials "
                            "times records) that the stability verdict calls unstable.",
                            a.certified ? "; certified: the proven lower bound over the parameter box" : "");
    t.label = "tab:" + a.id + "_margins";
    section.latex += ToLatex(t);
    const FigureFiles mf = AddFigureAndData(margin, ctx, &section);
    section.latex += FigureLatex(mf,
                                 EscapeLatex(a.title) + (a.certified ? ": the certified lower bound of the specimen scale margin over the parameter box"
                                                                     : ": the nominal specimen scale margin") +
                                     " per case" + (variants > 1 ? ", one bar per variant." : "."),
                                 margin.id);
  }
  std::size_t unstable = 0;
  for (const Run& run : runs)
    for (const auto& r : run.records) unstable += r.summary.unstable;
  section.note = fmt::format("{} variant(s) x {} case(s) x {} record(s), {} trial(s) each; {} unstable", variants, cases, records.size(), a.trials,
                             unstable);
  return section;
}

}  // namespace rths::report::detail
