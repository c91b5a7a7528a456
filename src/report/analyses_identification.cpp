// The identification analysis: the measured-data loop on a lab record or a virtual lab's.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <fmt/format.h>

#include "report/analyses_detail.hpp"
#include "report/atomic_file.hpp"
#include "report/latex.hpp"
#include "report/result_json.hpp"
#include "identification/identify.hpp"
#include "identification/virtual_lab.hpp"
#include "stability/margin_curve.hpp"
#include "stability/robust_bounds.hpp"

namespace rths::report::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A time-response figure draws at most this many samples.
constexpr std::size_t kMaxTimePoints = 4000;

// The effects found, in order ("none" without any), and whether something remains.
std::string DiagnosisText(const identification::Diagnosis& d) {
  std::string effects;
  for (const auto& e : d.effects) effects += (effects.empty() ? "" : " + ") + e.effect.ToString();
  if (!d.explained && effects.empty()) return "unexplained";
  if (!d.explained) return effects + " (not everything explained: the " + d.unexplained_by + " test fails)";
  return effects.empty() ? "none" : effects;
}

// The chosen structure's refit, or null when no structure selection ran or none was chosen.
const identification::StructureFit* ChosenStructure(const identification::IdentificationSummary& r) {
  return r.structure && r.structure->chosen >= 0 ? &r.structure->model : nullptr;
}

// What the model "after" is, for legends and the table's header.
std::string AfterLabel(const identification::IdentificationSummary& r) {
  if (r.diagnosis_run) return "augmented model (after)";
  const auto* chosen = ChosenStructure(r);
  return chosen ? "chosen " + chosen->structure.Name() + " (after)" : "four-pole (no structure chosen)";
}

Series Line(int x, int y, const std::string& title, int panel, int style, bool thin) {
  Series s;
  s.x_column = x;
  s.y_column = y;
  s.title = Text(title);
  s.y_axis = panel;
  s.style_index = style;
  s.thin = thin;
  return s;
}

// The measured FRF with its 99 % band, the four-pole fit, the chosen structure (its sampled
// response, as its fit compares it with the estimate) and, when the diagnosis ran, the augmented
// model (magnitude and phase).
FigureSpec IdentificationFrfFigure(const std::string& id, const identification::IdentificationSummary& r) {
  constexpr double kZ99 = 2.5758293035489;  // two-sided 99 % point of the standard normal
  FigureSpec spec;
  spec.id = id;
  spec.panels = 2;
  spec.height_cm = 10.0;
  spec.png_height_px = 800;
  const identification::StructureFit* chosen = ChosenStructure(r);
  std::vector<double> f;
  std::vector<std::complex<double>> h, before, after, structure;
  std::vector<double> hi_db, lo_db;
  for (std::size_t i = 0; i < r.band.size(); ++i) {
    const double w = r.band.omega_rad_s[i];
    f.push_back(w / kTwoPi);
    h.push_back(r.band.response[i]);
    before.push_back(r.plain.Response(w) * r.band.Hold(w));
    after.push_back(r.after_model.Response(w) * r.band.Hold(w));
    if (chosen) structure.push_back(chosen->SampledResponse(r.band, w));
    const double m = 20.0 * std::log10(std::abs(h.back())), e = r.band.relative_std_error[i];
    hi_db.push_back(m + 20.0 * std::log10(1.0 + kZ99 * e));
    lo_db.push_back(m + 20.0 * std::log10(std::max(1e-6, 1.0 - kZ99 * e)));
  }
  auto db = [](const std::vector<std::complex<double>>& v) {
    std::vector<double> out;
    for (const auto& x : v) out.push_back(20.0 * std::log10(std::abs(x)));
    return out;
  };
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, f.empty() ? 0.1 : f.front(), f.empty() ? 30.0 : f.back()};
  spec.panel_y = {Axis{{"Magnitude [dB]", "Magnitude [dB]"}, false, {}, {}},
                  Axis{{"Phase [deg]", "Phase [deg]"}, false, {}, {}}};
  spec.legend = "bottom left";
  const int x = spec.data.AddColumn("frequency_hz", f);
  auto add = [&](const std::vector<double>& y, const std::string& col, const std::string& title, int panel, int style,
                 bool thin) { spec.series.push_back(Line(x, spec.data.AddColumn(col, y), title, panel, style, thin)); };
  add(hi_db, "measured_band99_high_db", "99 % band of the estimate", 1, 0, true);
  add(lo_db, "measured_band99_low_db", "", 1, 0, true);
  add(db(h), "measured_db", "measured (Welch H1)", 1, 2, false);
  add(db(before), "four_pole_db", "four-pole fit (before)", 1, 1, false);
  // Without the diagnosis the model "after" is the chosen structure, drawn as the solid line.
  const int structure_style = r.diagnosis_run ? 3 : 0;
  if (r.diagnosis_run) add(db(after), "augmented_db", "augmented model (after)", 1, 0, false);
  if (chosen) add(db(structure), "structure_db", "chosen structure " + chosen->structure.Name(), 1, structure_style, false);
  add(UnwrappedPhaseDeg(h), "measured_phase_deg", "", 2, 2, false);
  add(UnwrappedPhaseDeg(before), "four_pole_phase_deg", "", 2, 1, false);
  if (r.diagnosis_run) add(UnwrappedPhaseDeg(after), "augmented_phase_deg", "", 2, 0, false);
  if (chosen) add(UnwrappedPhaseDeg(structure), "structure_phase_deg", "", 2, structure_style, false);
  return spec;
}

// The frequency-response residuals of the four-pole fit (before) and of the model after, with the
// 99 % band of the estimate.
FigureSpec IdentificationResidualFigure(const std::string& id, const identification::IdentificationSummary& r) {
  FigureSpec spec;
  spec.id = id;
  spec.panels = 2;
  spec.height_cm = 10.0;
  spec.png_height_px = 800;
  const auto& fb = r.frf_before;
  const auto& fa = r.frf_after;
  const std::size_t n = std::max(fb.frequency_hz.size(), fa.frequency_hz.size());
  auto pad = [&](const std::vector<double>& v) {
    std::vector<double> out(n, kNaN);
    std::copy(v.begin(), v.begin() + std::min(v.size(), n), out.begin());
    return out;
  };
  const double f_lo = std::max(1e-3, fb.frequency_hz.empty() ? 0.1 : fb.frequency_hz.front());
  const double f_hi = fb.frequency_hz.empty() ? 30.0 : fb.frequency_hz.back();
  spec.x = {{"Frequency [Hz]", "Frequency [Hz]"}, true, f_lo, f_hi};
  spec.panel_y = {Axis{{"Magnitude residual [dB]", "Magnitude residual [dB]"}, false, {}, {}},
                  Axis{{"Phase residual [deg]", "Phase residual [deg]"}, false, {}, {}}};
  spec.legend = "above";  // residuals can be anywhere in the panel
  const int xb = spec.data.AddColumn("frequency_before_hz", pad(fb.frequency_hz));
  const int xa = spec.data.AddColumn("frequency_after_hz", pad(fa.frequency_hz));
  auto add = [&](int x, const std::vector<double>& y, const std::string& col, const std::string& title, int panel, int style,
                 bool thin) { spec.series.push_back(Line(x, spec.data.AddColumn(col, pad(y)), title, panel, style, thin)); };
  std::vector<double> band_hi, band_lo, pband_hi, pband_lo;
  for (double b : fb.band_db) {
    band_hi.push_back(b);
    band_lo.push_back(-b);
  }
  for (double b : fb.band_deg) {
    pband_hi.push_back(b);
    pband_lo.push_back(-b);
  }
  add(xb, band_hi, "band99_db", "99 % band of the estimate", 1, 0, true);
  add(xb, band_lo, "band99_low_db", "", 1, 0, true);
  add(xb, fb.magnitude_db, "before_magnitude_db", "four-pole model (before)", 1, 1, false);
  add(xa, fa.magnitude_db, "after_magnitude_db", AfterLabel(r), 1, 0, false);
  add(xb, pband_hi, "band99_deg", "", 2, 0, true);
  add(xb, pband_lo, "band99_low_deg", "", 2, 0, true);
  add(xb, fb.phase_deg, "before_phase_deg", "", 2, 1, false);
  add(xa, fa.phase_deg, "after_phase_deg", "", 2, 0, false);
  return spec;
}

// The stretch of a time-domain record drawn: from the start of its validation third, ten periods
// of the identified band's lower edge (2 to 20 s), at most kMaxTimePoints samples (every sample
// drawn, so that no spike of the error is skipped).
struct TimeStretch {
  std::size_t first = 0, last = 0;
};
TimeStretch TimeStretchOf(std::size_t n, double sample_rate_hz, double band_min_hz) {
  const double seconds = std::clamp(band_min_hz > 0.0 ? 10.0 / band_min_hz : 20.0, 2.0, 20.0);
  const auto samples = std::min<std::size_t>(kMaxTimePoints, static_cast<std::size_t>(std::lround(seconds * sample_rate_hz)));
  TimeStretch s;
  s.first = 2 * n / 3;
  s.last = std::min(n, s.first + std::max<std::size_t>(samples, 2));
  return s;
}

// The measured response (offsets and drift removed, as fitted) against the chosen structure's
// simulation of the whole record from rest, over a stretch of it, and their difference.
FigureSpec IdentificationTimeFigure(const std::string& id, const identification::StructureFit& fit,
                                    const identification::MeasuredData& data, const std::vector<double>& simulated,
                                    const TimeStretch& stretch) {
  FigureSpec spec;
  spec.id = id;
  spec.panels = 2;
  spec.height_cm = 10.0;
  spec.png_height_px = 800;
  std::vector<double> t, measured, model, error;
  for (std::size_t k = stretch.first; k < stretch.last; ++k) {
    t.push_back(data.time_s[k]);
    measured.push_back(data.measured[k]);
    model.push_back(simulated[k]);
    error.push_back(data.measured[k] - simulated[k]);
  }
  spec.x = {{"Time [s]", "Time [s]"}, false, t.empty() ? 0.0 : t.front(), t.empty() ? 1.0 : t.back()};
  spec.panel_y = {Axis{{"Response", "Response"}, false, {}, {}}, Axis{{"Measured - simulated", "Measured $-$ simulated"}, false, {}, {}}};
  spec.legend = "above";  // a time history leaves no corner free
  const int x = spec.data.AddColumn("time_s", t);
  spec.series.push_back(Line(x, spec.data.AddColumn("measured", measured), "measured", 1, 2, false));
  spec.series.push_back(Line(x, spec.data.AddColumn("simulated", model), "simulated " + fit.structure.Name(), 1, 0, false));
  spec.series.push_back(Line(x, spec.data.AddColumn("error", error), "", 2, 0, false));
  return spec;
}

// A CSV cell: the text as is, quoted (RFC 4180) when it holds a comma, a quote or a line break.
std::string CsvText(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}
std::string CsvNumber(double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : ""; }

// data/<stem>.csv of text rows (the first is the header), recorded in `section`.
void AddTextCsv(const std::string& stem, const std::vector<std::vector<std::string>>& rows, const Context& ctx, Section* section) {
  std::string text;
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) text += (c ? "," : "") + CsvText(row[c]);
    text += "\n";
  }
  const std::string file = "data/" + stem + ".csv";
  WriteFileAtomically((std::filesystem::path(ctx.out_dir) / file).string(), text);
  section->files.push_back(file);
}

// The structures tried: data/<id>_structures.csv and the report's table.
std::vector<std::vector<std::string>> StructureRows(const identification::StructureSelection& sel) {
  std::vector<std::vector<std::string>> rows = {{"structure", "parameter_count", "fitted", "stable", "validation_chi2",
                                                 "validation_rms_db", "validation_rms_deg", "aic", "equally_good", "chosen", "note"}};
  for (const auto& t : sel.trials)
    rows.push_back({t.fit.structure.Name(), std::to_string(t.fit.structure.ParameterCount()), t.fit.fitted ? "1" : "0",
                    t.fit.fitted && t.fit.stable ? "1" : "0", CsvNumber(t.validation_chi2), CsvNumber(t.validation_rms_db),
                    CsvNumber(t.validation_rms_deg), CsvNumber(t.fit.aic), t.equally_good ? "1" : "0", t.chosen ? "1" : "0",
                    t.note});
  return rows;
}

std::vector<std::vector<std::string>> ParameterRows(const identification::StructureFit& fit) {
  std::vector<std::vector<std::string>> rows = {{"name", "value", "std", "lower_95", "upper_95", "identified", "note"}};
  for (const auto& p : fit.parameters)
    rows.push_back({p.name, CsvNumber(p.value), CsvNumber(p.std), CsvNumber(p.lower_95), CsvNumber(p.upper_95), p.identified ? "1" : "0",
                    p.note});
  return rows;
}

LatexTable StructureTable(const identification::StructureSelection& sel, const std::string& domain) {
  const bool time = domain == "time";
  LatexTable t;
  t.caption = "The model structures tried, each fitted to the estimation part of the record and evaluated on the validation part ("
              + EscapeLatex(sel.validation) + "). The chosen one: " + EscapeLatex(sel.message) + ".";
  t.header = {"structure", "parameters", time ? "validation NMSE" : "validation $\\chi^2$/residual", "RMS [dB]", "RMS [deg]", "equally good", ""};
  t.column_spec = "lrrrrcl";
  for (const auto& tr : sel.trials) {
    const std::string name = "\\texttt{" + EscapeLatex(tr.fit.structure.Name()) + "}";
    const std::string status = tr.chosen ? "\\textbf{chosen}" : !tr.fit.fitted ? "not fitted" : !tr.fit.stable ? "not stable" : "";
    t.rows.push_back({tr.chosen ? "\\textbf{" + name + "}" : name, std::to_string(tr.fit.structure.ParameterCount()),
                      std::isfinite(tr.validation_chi2) ? fmt::format("{:.4g}", tr.validation_chi2) : "--",
                      FormatFixed(tr.validation_rms_db, 3), FormatFixed(tr.validation_rms_deg, 2), tr.equally_good ? "yes" : "",
                      status});
  }
  return t;
}

std::string Significant(double v) {
  if (std::isnan(v)) return "--";
  if (std::isinf(v)) return v > 0 ? "$\\infty$" : "$-\\infty$";
  return fmt::format("{:.4g}", v);
}

LatexTable ParameterTable(const identification::StructureFit& fit, double band_min_hz, double band_max_hz) {
  LatexTable t;
  t.caption = fmt::format("Parameters of the chosen structure \\texttt{{{}}} refitted to the whole record (identified band "
                          "{:.3g}--{:.3g}~Hz), with their 95~\\% intervals. A pole the data cannot place is marked "
                          "``not identified'' (it stays in the model at its fitted value; its interval is open).",
                          EscapeLatex(fit.structure.Name()), band_min_hz, band_max_hz);
  t.header = {"parameter", "value", "95~\\% interval", ""};
  t.column_spec = "lrlp{6cm}";
  for (const auto& p : fit.parameters) {
    const bool interval = std::isfinite(p.lower_95) || std::isfinite(p.upper_95);
    // The library's note of a parameter that is not identified says so and why.
    const std::string note = !p.note.empty() ? EscapeLatex(p.note) : p.identified ? "" : "not identified";
    t.rows.push_back({"\\texttt{" + TypewriterId(p.name) + "}", Significant(p.value),
                      interval ? "[" + Significant(p.lower_95) + ", " + Significant(p.upper_95) + "]" : "--", note});
  }
  return t;
}

// The chosen structure's margins: nominal, robust with its weight, the certified lower bound over
// the 95 % box when computed, each said to be extrapolated when its crossing lies outside the band.
std::string StructureMarginsLatex(const identification::IdentificationSummary& r, double fn_hz, const std::string& id) {
  const auto& sm = r.structure_margins;
  const std::string name = EscapeLatex(ChosenStructure(r)->structure.Name());
  if (!sm.computed) return "Margins of \\texttt{" + name + "}: " + EscapeLatex(sm.note) + ".\\par\n";
  const auto& p = sm.point;
  LatexTable t;
  t.caption = fmt::format("Margins of the chosen structure \\texttt{{{}}} at $f_n = {:g}$~Hz: {}.", name, fn_hz, EscapeLatex(sm.note));
  if (sm.nominal_extrapolated || sm.robust_extrapolated)
    t.caption += " ``Extrapolated'' marks a margin whose crossing lies outside the identified band.";
  t.label = "tab:" + id + "_structure_margins";
  t.header = {"margin", "value", "at [Hz]", ""};
  t.column_spec = "lrrl";
  auto frequency = [](double hz) { return std::isfinite(hz) ? fmt::format("{:.3g}", hz) : std::string("--"); };
  t.rows.push_back({"nominal", (p.nominal.limited ? "" : "$\\ge$ ") + FormatFixed(p.nominal.scale, 4),
                    frequency(p.nominal.limited ? p.nominal.crossing_frequency_hz : kNaN), sm.nominal_extrapolated ? "extrapolated" : ""});
  if (p.robust) {
    const bool limited = !stability::NothingFails(p.robust->ratio);
    t.rows.push_back({"robust (" + EscapeLatex(WeightLabel(sm.weight)) + ")", FormatFixed(p.robust->ratio, 4),
                      frequency(limited ? p.robust->critical_frequency_hz : kNaN), sm.robust_extrapolated ? "extrapolated" : ""});
  }
  if (p.robust_parametric)
    t.rows.push_back({"certified lower bound over the 95~\\% box",
                      stability::IsCertified(*p.robust_parametric) ? FormatFixed(p.robust_parametric->lower_bound, 4) : "not proven",
                      "", ""});
  return ToLatex(t);
}

// The reader's warnings as sentences (empty without any).
std::string RecordWarnings(const identification::RecordReading& r) {
  std::string out;
  for (const auto& w : r.warnings) out += " Warning: " + w + ".";
  return out;
}

}  // namespace

Section Identification(const AnalysisSpec& a, const Context& ctx) {
  const ServoSpec& sv = ctx.study->Servo(a.servo);
  const model::ServoModel servo = sv.Model();
  const std::vector<model::ActuatorEffect> effects = AnalysisEffects(a, ctx);
  identification::VirtualLabOptions lab;
  if (a.duration_s > 0.0) lab.duration_s = a.duration_s;
  lab.seed = a.seed;
  identification::MeasuredData data;
  std::string data_path;
  if (a.data.empty()) {
    data = identification::GenerateVirtualLabRecord(servo, effects, lab);
  } else {
    // A lab record instead of a virtual one.
    data_path = (std::filesystem::path(ctx.study->directory) / a.data).lexically_normal().string();
    identification::MeasuredDataOptions columns;
    columns.time_column = a.time_column;
    columns.command_column = a.command_column;
    columns.measured_column = a.measured_column;
    columns.force_column = a.force_column;
    columns.command_scale = a.command_scale;
    columns.measured_scale = a.measured_scale;
    columns.force_scale = a.force_scale;
    columns.sample_rate_hz = a.record_sample_rate_hz;
    try {
      data = identification::ReadMeasuredData(data_path, columns);
    } catch (const std::invalid_argument& ex) {
      throw std::invalid_argument("data of [[analysis]] '" + a.id + "' in " + ctx.study->file + ": " + ex.what());
    }
  }
  identification::IdentifyOptions io;
  io.model = a.model;
  io.domain = a.domain;
  io.fit.intersample = identification::ParseInterSample(a.intersample);
  io.loop.fn_hz = a.fn_hz.empty() ? 5.0 : a.fn_hz.front();
  io.loop.damping_ratio = ctx.study->damping_ratio;
  io.loop.box_half_width = sv.uncertainty;
  auto bar = AnalysisBar(a, identification::kIdentifyStages, ctx);
  bar.Update(0);
  identification::IdentificationSummary r;
  try {
    r = identification::Identify(data, io, [&bar](std::size_t done, std::size_t) { bar.Update(done); });
  } catch (const std::invalid_argument& ex) {
    throw std::invalid_argument("[[analysis]] '" + a.id + "' in " + ctx.study->file + ": " + ex.what());
  }
  const identification::StructureFit* chosen = ChosenStructure(r);
  const bool time_domain = r.domain == "time";

  Section section;
  section.latex = Heading(a);
  std::string effects_text;
  for (const auto& e : effects) effects_text += (effects_text.empty() ? "" : ", ") + e.ToString();
  const std::string diagnosis =
      r.diagnosis_run ? fmt::format("\\textbf{{Diagnosed effect:}} \\texttt{{{}}}. {}", EscapeLatex(DiagnosisText(r.diagnosis)),
                                    EscapeLatex(r.diagnosis.evidence))
                      : "\\textbf{Diagnosis of missing effects:} " + EscapeLatex(r.diagnosis_note) + ".";
  if (!data_path.empty())
    section.latex += fmt::format("The lab record \\texttt{{{}}} ({} samples at {:g}~Hz, {} intersample; {}) is identified against servo model "
                                 "\\texttt{{{}}}'s margins. As read: {}.{}\\par\n",
                                 EscapeLatex(a.data), data.size(), data.sample_rate_hz, a.intersample,
                                 EscapeLatex(r.preprocessing), EscapeLatex(sv.name), EscapeLatex(data.record.BriefReport()),
                                 EscapeLatex(RecordWarnings(data.record)));
  else section.latex += fmt::format(
      "A virtual lab measures the ``true actuator'' (servo model \\texttt{{{}}}{}) for {:g}~s at {:g}~Hz with band-limited noise "
      "(seed {}); the toolkit estimates the frequency response (Welch H1), {} and recomputes the margins at $f_n = {:g}$~Hz.\\par\n",
      EscapeLatex(sv.name), effects_text.empty() ? "" : " with " + EscapeLatex(effects_text), lab.duration_s, lab.sample_rate_hz, lab.seed,
      r.structure ? "fits the model structures, chooses one by held-out validation"
                  : "fits the four-pole model, analyses the residuals, diagnoses the missing effect, fits the augmented model",
      io.loop.fn_hz);
  if (r.structure) {
    section.latex += fmt::format("\\textbf{{Model structure}} (\\texttt{{model = {}}}): fitted in the {} domain{}, identified band "
                                 "{:.3g}--{:.3g}~Hz; {}.\\par\n",
                                 EscapeLatex(a.model), r.domain, r.domain_note.empty() ? "" : " (" + EscapeLatex(r.domain_note) + ")",
                                 r.identified_band_min_hz, r.identified_band_max_hz,
                                 chosen ? "chosen: \\texttt{" + EscapeLatex(chosen->structure.Name()) + "}"
                                        : "no structure chosen: " + EscapeLatex(r.structure->message));
  }
  section.latex += diagnosis + "\n\n";

  if (!time_domain) {
    const FigureFiles frf_files = AddFigure(IdentificationFrfFigure(a.id + "_frf", r), ctx, &section);
    const FigureFiles residual_files = AddFigure(IdentificationResidualFigure(a.id, r), ctx, &section);
    section.latex += FigureLatex(frf_files,
                                 "Measured frequency response (Welch H1) with its 99~\\% band, the four-pole fit (before)" +
                                     std::string(r.diagnosis_run ? ", the augmented model (after)" : "") +
                                     (chosen ? " and the chosen structure \\texttt{" + EscapeLatex(chosen->structure.Name()) +
                                                   "} (its sampled response, hold and aliases included, as fitted)"
                                             : "") +
                                     ".",
                                 a.id + "_frf");
    section.latex += FigureLatex(residual_files, "Frequency-response residuals of the four-pole model (before) and of the " +
                                                     EscapeLatex(AfterLabel(r)) + ", with the 99~\\% band of the estimate.",
                                 a.id);
  } else if (chosen && r.time_prediction.size() == data.size()) {
    // The record as read (the time-domain fit takes it so) and the model's prediction of it from
    // rest, with the measurement's offset and drift as fitted.
    const identification::MeasuredData& fitted = data;
    const std::vector<double>& simulated = r.time_prediction;
    const TimeStretch stretch = TimeStretchOf(fitted.size(), fitted.sample_rate_hz, r.identified_band_min_hz);
    const FigureFiles time_files =
        AddFigure(IdentificationTimeFigure(a.id + "_time", *chosen, fitted, simulated, stretch), ctx, &section);
    section.latex += FigureLatex(
        time_files,
        fmt::format("Measured response (as read) and the chosen structure \\texttt{{{}}} simulated from rest, with the measurement's "
                    "offset and drift as fitted, over the whole record, {:.2f}--{:.2f}~s (the start of the validation third); below, their difference. "
                    "NRMSE over the record {:.4f}.",
                    EscapeLatex(chosen->structure.Name()), fitted.time_s[stretch.first], fitted.time_s[stretch.last - 1],
                    r.after.time_nrmse),
        a.id + "_time");
  }

  nlohmann::json results = {{"model", IdentifiedModelJson(r)}};
  if (r.structure) {
    section.latex += ToLatex(StructureTable(*r.structure, r.domain));
    AddTextCsv(a.id + "_structures", StructureRows(*r.structure), ctx, &section);
    if (chosen) {
      section.latex += ToLatex(ParameterTable(*chosen, r.identified_band_min_hz, r.identified_band_max_hz));
      AddTextCsv(a.id + "_parameters", ParameterRows(*chosen), ctx, &section);
      section.latex += StructureMarginsLatex(r, io.loop.fn_hz, a.id);
    }
  }
  section.results = std::move(results);

  LatexTable t;
  const std::string after_model = r.diagnosis_run ? "augmented" : r.margins_after.model;
  t.caption = r.diagnosis_run ? "The identification loop: model errors and margins before and after the diagnosed effect is added."
                              : "The identification loop: model errors and margins of the four-pole fit (before) and of the chosen structure "
                                "(after).";
  t.header = {"", "before (four-pole)", "after (" + EscapeLatex(after_model) + ")"};
  t.column_spec = "lrr";
  auto margin = [](const identification::LoopMargins& m, double v) { return m.computed ? FormatFixed(v, 4) : std::string("--"); };
  t.rows.push_back({"FRF residual RMS [dB]", FormatFixed(r.before.frf_rms_db, 3), FormatFixed(r.after.frf_rms_db, 3)});
  t.rows.push_back({"FRF residual RMS [deg]", FormatFixed(r.before.frf_rms_deg, 3), FormatFixed(r.after.frf_rms_deg, 3)});
  t.rows.push_back({"time-domain NRMSE", FormatFixed(r.before.time_nrmse, 4), FormatFixed(r.after.time_nrmse, 4)});
  t.rows.push_back({"nominal stiffness margin", margin(r.margins_before, r.margins_before.nominal.ratio),
                    margin(r.margins_after, r.margins_after.nominal.ratio)});
  t.rows.push_back({"robust stiffness margin (" + EscapeLatex(WeightLabel(io.loop.weight)) + ")",
                    margin(r.margins_before, r.margins_before.robust.ratio), margin(r.margins_after, r.margins_after.robust.ratio)});
  // The four-pole coefficients: none in the time domain (no four-pole fit), none "after" when a
  // structure other than four-pole is the model (its parameters are in their own table).
  const auto& m = r.plain.servo;
  const auto& d = r.diagnosis.servo;
  auto pair = [](bool shown, double x, double y) { return shown ? fmt::format("{:.4g}, {:.4g}", x, y) : std::string("--"); };
  t.rows.push_back({"fitted $a_3$, $a_2$", pair(!time_domain, m.a3(), m.a2()), pair(r.diagnosis_run, d.a3(), d.a2())});
  t.rows.push_back({"fitted $a_1$, $a_0$", pair(!time_domain, m.a1(), m.a0()), pair(r.diagnosis_run, d.a1(), d.a0())});
  section.latex += ToLatex(t);
  // The chosen structure's margin note is already in its margins' table.
  const bool note_in_table = !r.diagnosis_run && chosen;
  if (!r.margins_after.note.empty() && !note_in_table) section.latex += "Margins after: " + EscapeLatex(r.margins_after.note) + ".\\par\n";
  if (!r.margins_before.computed) section.latex += "Margins before: " + EscapeLatex(r.margins_before.note) + ".\\par\n";
  for (const auto& w : r.warnings) section.latex += "\\textbf{Warning:} " + EscapeLatex(w) + ".\\par\n";
  section.note = r.BriefReport();
  return section;
}


}  // namespace rths::report::detail
