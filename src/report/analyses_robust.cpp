// The study analysis `robust_bounds`: certified lower and upper bounds of a [[loop]]'s margins over
// its parameter box, beside the nominal margin. SDOF: the band between the bounds over natural
// frequency. MDOF: the bounds of specimen_scale_margin against the box's size (box_sigmas), a
// table at the loop's own box with the worst plant, and a Monte Carlo at lambda = 1 from the loop
// file's distributions.

#include <array>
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
#include "stability/family_monte_carlo.hpp"
#include "stability/sampled_data_scale_margin.hpp"

namespace rths::report::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Label(const std::string& name) { return name == "none" ? "uncompensated" : CompensatorLabel(name); }

std::string Interval(const std::array<double, 2>& ci) { return FormatFixed(100.0 * ci[0], 2) + "--" + FormatFixed(100.0 * ci[1], 2); }

// A Monte Carlo table (the sample count goes in the caption): the continuous and the
// sampled-data test, and the sampled-data test's worst sample.
LatexTable MonteCarloTable(const std::string& scale_header) {
  LatexTable mc;
  mc.header = {"compensator", scale_header, "unstable [\\%]", "95\\,\\% CI [\\%]", "sampled data [\\%]", "95\\,\\% CI [\\%]",
               "worst sample (sampled data)"};
  mc.column_spec = "lrrrrr>{\\raggedright\\arraybackslash}p{2.2cm}";
  mc.font_size = "\\footnotesize";
  return mc;
}

std::vector<std::string> MonteCarloRow(const std::string& label, const std::string& scale, const stability::MonteCarloSummary& s) {
  std::vector<std::string> row{EscapeLatex(label), scale, FormatFixed(100.0 * s.continuous.unstable_fraction, 2), Interval(s.continuous.ci95)};
  if (!s.sampled_data) return {row[0], row[1], row[2], row[3], "--", "--", "--"};
  std::string worst;
  if (s.sampled_data->worst)
    for (const auto& [k, v] : s.sampled_data->worst->parameters) worst += fmt::format("{}{} = {:.4g}", worst.empty() ? "" : ", ", k, v);
  row.push_back(FormatFixed(100.0 * s.sampled_data->unstable_fraction, 2));
  row.push_back(Interval(s.sampled_data->ci95));
  row.push_back(EscapeLatex(worst));
  return row;
}

std::string Worst(const stability::RobustBoundSummary& r) {
  std::string out;
  for (const auto& [k, v] : r.worst_parameters) out += fmt::format("{}{} = {:.4g}", out.empty() ? "" : ", ", k, v);
  return out;
}

// One compensator's band between the certified lower bound and the upper bound (filled,
// semi-transparent, in the compensator's band colour, its lower edge solid and its upper edge
// dashed, thin, in a darker shade) and its nominal margin as a thick line of that shade with the
// compensator's markers and a dash pattern of its own. A point without a certified lower bound is
// a gap in the band.
void AddBand(FigureSpec* spec, int x_column, const std::string& name, const std::vector<double>& nominal, const std::vector<double>& lower,
             const std::vector<double>& upper, int* style) {
  const std::string label = Label(name);
  const int band = (*style)++;
  const std::string colour = BandLineColour(band);
  const int nc = spec->data.AddColumn(name + "_nominal", nominal);
  const int lc = spec->data.AddColumn(name + "_lower_bound", lower), uc = spec->data.AddColumn(name + "_upper_bound", upper);
  Series fill;
  fill.x_column = x_column;
  fill.y_column = lc;
  fill.band_upper_column = uc;
  fill.draw = Series::Draw::kBand;
  fill.style_index = band;
  fill.title = label + ", bounds";
  spec->series.push_back(fill);
  auto line = [&](int column, int dash, double width, const std::string& title, bool markers) {
    Series out;
    out.x_column = x_column;
    out.y_column = column;
    out.colour = colour;
    out.dash = dash;
    out.line_width = width;
    out.title = title;
    out.style_index = band;
    out.point = markers ? 0 : -1;
    spec->series.push_back(out);
  };
  line(lc, 1, 1.0, "", false);
  line(uc, 2, 1.0, "", false);
  // The nominal lines' dash patterns skip the edges' (1 and 2), so that neighbouring colours of
  // one grey (blue and purple) still differ in dash as well as in marker.
  constexpr int kNominalDashes[] = {1, 4, 5, 3, 6, 7, 8};
  line(nc, kNominalDashes[band % 7], 2.0, label + ", nominal", true);
}

Section SdofBounds(const AnalysisSpec& a, const Context& ctx, const model::LoopDescription& loop, Section section) {
  FigureSpec spec;
  spec.id = a.id;
  spec.legend = "outside right top";
  spec.width_cm = 16.0;
  spec.x = {{"Natural frequency fn [Hz]", "Natural frequency $f_n$ [Hz]"}, false, a.fn_hz.front(), a.fn_hz.back()};
  spec.y = {{"Allowable ratio p", "Allowable ratio $p$"}, false, 0.0, 1.05};
  const int fc = spec.data.AddColumn("fn_hz", a.fn_hz);
  LatexTable t;
  t.header = {"compensator", "$f_n$ [Hz]", "nominal", "lower", "upper", "gap [\\%]", "worst plant"};
  t.column_spec = "lrrrrrp{4.4cm}";
  t.font_size = "\\footnotesize";
  stability::MarginOptions o;
  o.natural_frequencies_hz = a.fn_hz;
  o.compute_robust = false;
  o.damping_ratio = ctx.study->damping_ratio;
  const model::SpecimenTerm term = loop.term.value_or(a.term);
  const uncertainty::Weight none("none", [](double) { return 0.0; });
  LatexTable mc = MonteCarloTable("$f_n$ [Hz] / $p$");
  int style = 0, uncertified = 0;
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"curves", nlohmann::json::array()}, {"monte_carlo", nlohmann::json::array()}};
  const double damping_ratio = loop.damping_ratio.value_or(o.damping_ratio);
  ForEachCompensator(a, ctx, [&](const std::string& name) {
    const LoopCompensatorOf compensator = BuildLoopCompensator(loop, name);
    const auto c = stability::ComputeMarginCurve(loop, term, none, compensator.continuous, name, o);
    nlohmann::json curve = MarginCurveJson(c, damping_ratio);
    curve["compensator_design"] = compensator.design;
    results["curves"].push_back(std::move(curve));
    std::vector<double> nominal, lower, upper;
    for (const auto& p : c.points) {
      nominal.push_back(p.nominal.scale);
      lower.push_back(p.robust_parametric && p.robust_parametric->certified ? p.robust_parametric->lower_bound : kNaN);
      upper.push_back(p.robust_parametric ? p.robust_parametric->upper_bound : kNaN);
      if (p.robust_parametric && !p.robust_parametric->certified) ++uncertified;
    }
    const std::string label = Label(name);
    AddBand(&spec, fc, name, nominal, lower, upper, &style);
    for (std::size_t i : NearestIndices(a.fn_hz, {a.fn_hz.front(), a.fn_hz[a.fn_hz.size() / 2], a.fn_hz.back()})) {
      const auto& r = c.points[i].robust_parametric;
      t.rows.push_back({EscapeLatex(label), FormatFixed(a.fn_hz[i], 2), FormatFixed(nominal[i], 4),
                        r ? FormatFixed(r->lower_bound, 4) + (r->certified ? "" : " (not certified)") : "--", r ? FormatFixed(r->upper_bound, 4) : "--",
                        r ? FormatFixed(100.0 * r->relative_gap, 2) : "--", r ? EscapeLatex(Worst(*r)) : "--"});
      // The Monte Carlo at the certified lower bound: plants inside the box are stable there (in
      // the continuous loop), so what fails comes from the distributions' tails beyond the box.
      if (a.samples > 0 && r && r->certified && r->lower_bound > 0.0) {
        const model::Structure structure{a.fn_hz[i], damping_ratio};
        stability::MonteCarloOptions mo;
        mo.samples = static_cast<std::size_t>(a.samples);
        mo.seed = a.seed;
        const auto s = stability::RunMonteCarlo(stability::MakeSdofFamily(loop, structure, term, compensator.continuous),
                                                stability::LoopDistributions(loop), r->lower_bound, mo,
                                                stability::MakeSdofSampledDataTest(loop, structure, term, compensator.discrete));
        mc.rows.push_back(MonteCarloRow(label, FormatFixed(a.fn_hz[i], 2) + " / " + FormatFixed(r->lower_bound, 4), s));
        nlohmann::json row = {{"compensator", name}, {"fn_hz", a.fn_hz[i]}, {"term", model::to_string(term)}, {"ratio", r->lower_bound}};
        row.update(MonteCarloJson(s, loop));
        results["monte_carlo"].push_back(std::move(row));
      }
    }
  });
  FitRatioAxisTop(spec, "fn_hz");
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  section.results = std::move(results);
  section.latex += fmt::format(
      "Certified bounds of the {} margin of the loop {} over its parameter box. The lower bound is proven for every plant of the "
      "box and every ratio below it (branch and bound with zero exclusion along the imaginary axis); the upper bound is the margin "
      "of a concrete plant of the box, which is unstable just above it. The true margin over the box lies in the band between them; "
      "the thick line of the same colour is the nominal margin.{}\n\n",
      model::to_string(term), EscapeLatex(a.loop), uncertified ? fmt::format(" {} points could not be certified.", uncertified) : "");
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ".", a.id);
  t.caption = EscapeLatex(a.title) + ": bounds at three natural frequencies.";
  t.label = "tab:" + a.id;
  section.latex += ToLatex(t);
  if (!mc.rows.empty()) {
    mc.caption = EscapeLatex(a.title) +
                 fmt::format(": Monte Carlo, {} samples from the loop file's distributions (seed {}) at the certified lower bound $p$, the continuous loop "
                             "(Tustin compensator) and the sampled-data loop at {:g} Hz (Schur test of its characteristic polynomial; {}). "
                             "Every plant of the box is stable there in the continuous loop, so its unstable samples lie beyond the box; the "
                             "sampled-data loop has margins of its own, which the certificate does not cover.",
                             a.samples, a.seed, loop.compensator.sample_rate_hz, EscapeLatex(stability::DescribeConventions(loop.sampled_data)));
    mc.label = "tab:" + a.id + "_mc";
    section.latex += ToLatex(mc);
  }
  section.note = fmt::format("{} compensator(s), {} natural frequencies", a.compensators.size(), a.fn_hz.size());
  return section;
}

Section MdofBounds(const AnalysisSpec& a, const Context& ctx, const model::LoopDescription& loop, Section section) {
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  std::vector<double> sigmas = a.box_sigmas;
  if (sigmas.empty())
    for (int i = 1; i <= 12; ++i) sigmas.push_back(0.25 * i);
  FigureSpec spec;
  spec.id = a.id;
  spec.legend = "outside right top";
  spec.width_cm = 16.0;
  spec.x = {{"Box half-width [σ]", "Box half-width [$\\sigma$]"}, false, 0.0, sigmas.back()};
  spec.y = {{"Specimen scale margin λ", "Specimen scale margin $\\lambda$"}, false, 0.0, std::nullopt};
  const int xc = spec.data.AddColumn("box_sigmas", sigmas);
  LatexTable t;
  t.header = {"compensator", "nominal", "lower", "upper", "crossing [Hz]", "worst plant", "delay margin [ms]"};
  t.column_spec = "lrrrrp{3.6cm}r";
  t.font_size = "\\footnotesize";
  LatexTable mc = MonteCarloTable("$\\lambda$");
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"box_sigmas", loop.box_sigmas}, {"compensators", nlohmann::json::array()}};
  stability::ScaleMarginOptions so;
  so.scale_max = stability::MarginOptions{}.mdof_scale_max;
  int style = 0;
  ForEachCompensator(a, ctx, [&](const std::string& name) {
    const LoopCompensatorOf compensator = BuildLoopCompensator(loop, name);
    const auto& continuous = compensator.continuous;
    const stability::DelayedAffineLoop nominal_loop = stability::MakeMdofLoop(loop.ActuatorAt(), loop.actuator.delay_s, h, loop.ImpedanceAt(), continuous);
    const auto nominal = stability::ComputeScaleMargin(nominal_loop, so);
    std::vector<double> lower, upper, flat;
    nlohmann::json widened = nlohmann::json::array();
    for (double s : sigmas) {
      model::LoopDescription l = loop;
      l.box_sigmas = s;
      const auto r = stability::ComputeRobustScaleBound(stability::MakeMdofFamily(l, h, continuous), so);
      widened.push_back({{"box_sigmas", s}, {"specimen_scale_margin", RobustBoundJson(r)}});
      lower.push_back(r.certified ? r.lower_bound : kNaN);
      upper.push_back(r.upper_bound);
      flat.push_back(nominal.scale);
    }
    const std::string label = Label(name);
    AddBand(&spec, xc, name, flat, lower, upper, &style);
    const auto family = stability::MakeMdofFamily(loop, h, continuous);
    const auto r = stability::ComputeRobustScaleBound(family, so);
    const auto d = stability::ComputeRobustDelayBound(family, 1.0);
    const bool delay_known = d.certified && d.status != stability::RobustBoundStatus::kUnstableNominal;
    nlohmann::json entry = {{"compensator", name},
                            {"compensator_design", compensator.design},
                            {"nominal", ScaleMarginJson(nominal)},
                            {"specimen_scale_margin", RobustBoundJson(r)},
                            {"delay_margin_s", RobustBoundJson(d)},
                            {"widened_boxes", std::move(widened)},
                            {"monte_carlo", nullptr}};
    t.rows.push_back({EscapeLatex(label), FormatFixed(nominal.scale, 4),
                      FormatFixed(r.lower_bound, 4) + (r.certified ? "" : " (not certified)"), FormatFixed(r.upper_bound, 4),
                      std::isfinite(r.crossing_frequency_hz) ? FormatFixed(r.crossing_frequency_hz, 2) : "--", EscapeLatex(Worst(r)),
                      delay_known ? FormatFixed(1e3 * d.lower_bound, 2) + "--" + FormatFixed(1e3 * d.upper_bound, 2) : "--"});
    if (a.samples > 0) {
      stability::MonteCarloOptions o;
      o.samples = static_cast<std::size_t>(a.samples);
      o.seed = a.seed;
      const auto s = stability::RunMonteCarlo(family, stability::LoopDistributions(loop), 1.0, o,
                                              stability::MakeMdofSampledDataTest(loop, compensator.discrete));
      mc.rows.push_back(MonteCarloRow(label, "1", s));
      entry["monte_carlo"] = MonteCarloJson(s, loop);
      entry["monte_carlo"]["specimen_scale"] = 1.0;
    }
    results["compensators"].push_back(std::move(entry));
  });
  const FigureFiles files = AddFigureAndData(spec, ctx, &section);
  section.results = std::move(results);
  section.latex += fmt::format(
      "Certified bounds of the specimen scale margin of the loop {} over its parameter box (the numerical substructure nominal). "
      "The lower bound is proven for every plant of the box and every scale below it (branch and bound with zero exclusion along "
      "the imaginary axis); the upper bound is the margin of a concrete plant of the box, unstable just above it. The table takes "
      "the loop file's own box (box\\_sigmas = {:g}); the figure widens the box of the parameters given by a sigma. The delay margin "
      "column gives the certified lower and the upper bound of the extra transport delay at $\\lambda = 1$ (-- where the loop is not "
      "stable there). In the figure each compensator's band runs from the certified lower bound (solid edge) to the upper bound (dashed "
      "edge); the thick line of its colour is the nominal margin.\n\n",
      EscapeLatex(a.loop), loop.box_sigmas);
  t.caption = EscapeLatex(a.title) + ": certified lower and upper bounds at the loop's own box.";
  t.label = "tab:" + a.id;
  section.latex += ToLatex(t);
  section.latex += FigureLatex(files, EscapeLatex(a.title) + ": bounds against the box's half-width.", a.id);
  if (!mc.rows.empty()) {
    mc.caption = EscapeLatex(a.title) +
                 fmt::format(": Monte Carlo at $\\lambda = 1$, {} samples from the loop file's distributions (seed {}), the continuous loop (Tustin "
                             "compensator) and the sampled-data loop at {:g} Hz (Schur test of its characteristic polynomial; {}).",
                             a.samples, a.seed, loop.compensator.sample_rate_hz, EscapeLatex(stability::DescribeConventions(loop.sampled_data)));
    mc.label = "tab:" + a.id + "_mc";
    section.latex += ToLatex(mc);
  }
  section.note = fmt::format("MDOF {} DOF, {} box sizes", loop.mdof->dofs(), sigmas.size());
  return section;
}

}  // namespace

Section LoopMonteCarlo(const AnalysisSpec& a, const Context& ctx) {
  const model::LoopDescription& loop = ctx.study->Loop(a.loop).description;
  if (loop.Box().names.empty())
    throw std::invalid_argument("[[analysis]] '" + a.id + "': the loop '" + a.loop + "' has no uncertain parameters (no distributions)");
  if (!loop.is_mdof() && (a.fn_hz.empty() || a.ratios.empty()))
    throw std::invalid_argument("[[analysis]] '" + a.id + "': a monte_carlo on an SDOF loop needs fn_hz and ratios");
  if (loop.is_mdof() && !(a.fn_hz.empty() && a.ratios.empty()))
    throw std::invalid_argument("[[analysis]] '" + a.id + "': fn_hz and ratios are for an SDOF loop; the MDOF loop '" + a.loop +
                                "' is tested at its design scale lambda = 1");
  Section section;
  section.latex = Heading(a);
  LatexTable mc = MonteCarloTable(loop.is_mdof() ? "$\\lambda$" : "$f_n$ [Hz] / $p$");
  stability::MonteCarloOptions o;
  o.samples = static_cast<std::size_t>(a.samples);
  o.seed = a.seed;
  const auto laws = stability::LoopDistributions(loop);
  int unstable_rows = 0;
  const model::SpecimenTerm term = loop.term.value_or(a.term);
  nlohmann::json results = {{"loop", LoopJson(loop)}, {"rows", nlohmann::json::array()}};
  // data/<id>.csv: one row per natural frequency and ratio (MDOF: lambda = 1), each compensator's
  // unstable fractions and 95 % intervals in its own columns (NaN where the sampled-data test did not run).
  FigureData data;
  std::vector<double> fn_column, scale_column;
  std::vector<std::vector<double>> compensator_columns;
  auto add = [&](const std::string& name, double fn_hz, double scale, const stability::MonteCarloSummary& s) {
    mc.rows.push_back(MonteCarloRow(Label(name), loop.is_mdof() ? "1" : FormatFixed(fn_hz, 2) + " / " + FormatFixed(scale, 3), s));
    if (s.continuous.unstable > 0 || (s.sampled_data && s.sampled_data->unstable > 0)) ++unstable_rows;
    nlohmann::json row = {{"compensator", name}};
    if (loop.is_mdof()) {
      row["specimen_scale"] = scale;
    } else {
      row["fn_hz"] = fn_hz;
      row["term"] = model::to_string(term);
      row["ratio"] = scale;
    }
    row.update(MonteCarloJson(s, loop));
    results["rows"].push_back(std::move(row));
    if (name == a.compensators.front()) {
      fn_column.push_back(fn_hz);
      scale_column.push_back(scale);
    }
    const double sd = s.sampled_data ? s.sampled_data->unstable_fraction : kNaN;
    const double sd_lo = s.sampled_data ? s.sampled_data->ci95[0] : kNaN, sd_hi = s.sampled_data ? s.sampled_data->ci95[1] : kNaN;
    const double values[] = {s.continuous.unstable_fraction, s.continuous.ci95[0], s.continuous.ci95[1], sd, sd_lo, sd_hi};
    for (std::size_t c = 0; c < 6; ++c) compensator_columns[c].push_back(values[c]);
  };
  const char* kColumns[] = {"unstable_fraction", "ci95_low", "ci95_high", "sampled_data_unstable_fraction", "sampled_data_ci95_low",
                            "sampled_data_ci95_high"};
  std::vector<std::pair<std::string, std::vector<std::vector<double>>>> per_compensator;
  ForEachCompensator(a, ctx, [&](const std::string& name) {
    const LoopCompensatorOf compensator = BuildLoopCompensator(loop, name);
    compensator_columns.assign(6, {});
    if (loop.is_mdof()) {
      const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
      add(name, kNaN, 1.0,
          stability::RunMonteCarlo(stability::MakeMdofFamily(loop, h, compensator.continuous), laws, 1.0, o,
                                   stability::MakeMdofSampledDataTest(loop, compensator.discrete)));
    } else {
      for (double fn : a.fn_hz)
        for (double p : a.ratios) {
          const model::Structure structure{fn, loop.damping_ratio.value_or(ctx.study->damping_ratio)};
          add(name, fn, p,
              stability::RunMonteCarlo(stability::MakeSdofFamily(loop, structure, term, compensator.continuous), laws, p, o,
                                       stability::MakeSdofSampledDataTest(loop, structure, term, compensator.discrete)));
        }
    }
    per_compensator.emplace_back(name, std::move(compensator_columns));
  });
  if (!loop.is_mdof()) data.AddColumn("fn_hz", fn_column);
  data.AddColumn(loop.is_mdof() ? "specimen_scale" : "ratio", scale_column);
  for (const auto& [name, columns] : per_compensator)
    for (std::size_t c = 0; c < 6; ++c) data.AddColumn(name + "_" + kColumns[c], columns[c]);
  AddDataCsv(a.id, data, ctx, &section);
  section.results = std::move(results);
  std::string distributions;
  for (const auto& d : laws)
    distributions += (distributions.empty() ? "" : ", ") + (d.law == "uniform" ? fmt::format("{} uniform on [{:.4g}, {:.4g}]", d.name, d.lower, d.upper)
                                                                               : fmt::format("{} {} (mean {:.4g}, sigma {:.4g})", d.name, d.law, d.nominal, d.sigma));
  section.latex += fmt::format(
      "Monte Carlo of the loop {} from its file's distributions ({}), the numerical substructure nominal. Each sample is tested twice: "
      "the continuous loop with the Tustin equivalent of the compensator, and the sampled-data loop at {:g} Hz (the exact ZOH of the "
      "actuator with its delay, the compensator's C(z), the central difference; Schur test of its characteristic polynomial).\n\n",
      EscapeLatex(a.loop), EscapeLatex(distributions), loop.compensator.sample_rate_hz);
  mc.caption = EscapeLatex(a.title) + fmt::format(": {} samples (seed {}), {}.", a.samples, a.seed,
                                                  EscapeLatex(stability::DescribeConventions(loop.sampled_data)));
  mc.label = "tab:" + a.id;
  section.latex += ToLatex(mc);
  section.note = fmt::format("{} rows, {} with unstable samples", mc.rows.size(), unstable_rows);
  return section;
}

Section RobustBounds(const AnalysisSpec& a, const Context& ctx) {
  const model::LoopDescription& loop = ctx.study->Loop(a.loop).description;
  Section section;
  section.latex = Heading(a);
  if (loop.Box().names.empty())
    throw std::invalid_argument("[[analysis]] '" + a.id + "': the loop '" + a.loop + "' has no uncertain parameters (no box)");
  if (loop.is_mdof()) return MdofBounds(a, ctx, loop, section);
  if (a.fn_hz.empty()) throw std::invalid_argument("[[analysis]] '" + a.id + "': an SDOF loop needs fn_hz");
  return SdofBounds(a, ctx, loop, section);
}

}  // namespace rths::report::detail
