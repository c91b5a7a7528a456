// `rths identify`: four-pole fit of a lab record, diagnosis of the missing effect, margins before/after.

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "identification/identify.hpp"
#include "identification/loop_file_writer.hpp"
#include "report/result_json.hpp"
#include "stability/progress_bar.hpp"

namespace rths::cli {
namespace {

struct IdentifyFlags {
  std::string data, model = "auto", domain = "auto", loop_file, report, json, write_loop, term = "stiffness", weight = "paper", intersample = "zoh";
  std::string fit;  // --fit NAME,... (the grey box)
  std::string time_column, command_column = "command", measured_column = "measured", force_column;
  double command_scale = 1.0, measured_scale = 1.0, force_scale = 1.0, sample_rate_hz = 0.0;
  int fft_length = 0;
  double band_min_hz = std::nan(""), band_max_hz = std::nan("");
  double fn_hz = 5.0, damping_ratio = 0.02, uncertainty = 0.10, false_alarm = 1e-6;
  bool no_backlash = false, no_friction = false;
  bool quiet = false;  // --quiet: no progress bar
  std::set<std::string> given;  // the flags given on the command line
};

nlohmann::json Finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json ErrorsJson(const identification::ModelErrors& e) {
  return {{"frf_rms_db", e.frf_rms_db}, {"frf_rms_deg", e.frf_rms_deg}, {"time_nrmse", e.time_nrmse}};
}

nlohmann::json MarginsJson(const identification::LoopMargins& m) {
  if (!m.computed) return {{"computed", false}, {"model", m.model}, {"note", m.note}, {"nominal", nullptr}, {"robust", nullptr}};
  nlohmann::json j = {{"computed", true},
                      {"model", m.model},
                      {"nominal", m.nominal.ratio},
                      {"nominal_crossing_hz", Finite(m.nominal.crossing_frequency_hz)},
                      {"nominal_status", stability::to_string(m.nominal.status)},
                      {"robust", m.robust.ratio},
                      {"robust_critical_hz", Finite(m.robust.critical_frequency_hz)},
                      {"robust_status", stability::to_string(m.robust.status)},
                      {"weight", m.robust.weight}};
  if (m.pade_order > 0) j["pade_order"] = m.pade_order;
  if (!m.note.empty()) j["note"] = m.note;
  return j;
}

nlohmann::json EffectJson(const identification::IdentifiedEffect& e) {
  nlohmann::json params = nlohmann::json::object(), sd = nlohmann::json::object(), ci = nlohmann::json::object();
  for (const auto& [name, value] : e.params) {
    params[name] = value;
    sd[name] = Finite(e.std.count(name) ? e.std.at(name) : std::nan(""));
    const auto [lo, hi] = e.Confidence95(name);
    ci[name] = {Finite(lo), Finite(hi)};  // an open end (a lag pole that is not identified) is null
  }
  nlohmann::json j = {{"effect", identification::to_string(e.kind)}, {"params", params}, {"std", sd},
                      {"confidence_95", ci}, {"identified", e.identified}};
  if (!e.note.empty()) j["note"] = e.note;
  return j;
}

nlohmann::json ServoJson(const model::ServoModel& s, const std::array<double, 4>& sd, const std::string& name) {
  return {{"name", name}, {"a3", s.a3()}, {"a2", s.a2()}, {"a1", s.a1()}, {"a0", s.a0()},
          {"std", {{"a3", sd[0]}, {"a2", sd[1]}, {"a1", sd[2]}, {"a0", sd[3]}}}};
}

nlohmann::json CorrelationJson(const identification::CorrelationTest& t) {
  return {{"bound_99", t.bound}, {"violations", t.violations}, {"passed", t.passed}, {"lags", t.lags}, {"values", t.values}};
}

std::string ResidualCsv(const identification::FrfResiduals& r) {
  std::string s = "frequency_hz,magnitude_db,phase_deg,band_db,band_deg\n";
  for (std::size_t i = 0; i < r.frequency_hz.size(); ++i)
    s += fmt::format("{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", r.frequency_hz[i], r.magnitude_db[i], r.phase_deg[i],
                     r.band_db[i], r.band_deg[i]);
  return s;
}

std::string CorrelationCsv(const identification::TimeResiduals& before, const identification::TimeResiduals& after) {
  std::string s = "test,lag,before,after,bound_before,bound_after\n";
  for (std::size_t i = 0; i < before.whiteness.lags.size(); ++i)
    s += fmt::format("autocorrelation,{},{:.6g},{:.6g},{:.6g},{:.6g}\n", before.whiteness.lags[i], before.whiteness.values[i],
                     after.whiteness.values[i], before.whiteness.bound, after.whiteness.bound);
  for (std::size_t i = 0; i < before.input_correlation.lags.size(); ++i)
    s += fmt::format("input_correlation,{},{:.6g},{:.6g},{:.6g},{:.6g}\n", before.input_correlation.lags[i],
                     before.input_correlation.values[i], after.input_correlation.values[i],
                     before.input_correlation.bound, after.input_correlation.bound);
  return s;
}

// How the record was read: the columns, scales, sample rate and its source, the preamble.
nlohmann::json RecordJson(const identification::RecordReading& r) {
  auto column = [](const identification::RecordColumn& c) -> nlohmann::json {
    if (!c.read) return nullptr;
    return {{"name", c.name.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.name)},
            {"index", c.index > 0 ? nlohmann::json(c.index) : nlohmann::json(nullptr)}};
  };
  nlohmann::json preamble = nlohmann::json::object();
  for (const auto& [key, value] : r.preamble)
    if (!preamble.contains(key)) preamble[key] = value;
  return {{"path", r.path},
          {"format", r.format},
          {"delimiter", r.delimiter.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.delimiter)},
          {"rows", r.rows},
          {"skipped_preamble_lines", r.skipped_preamble_lines},
          {"header", r.header},
          {"columns", {{"time", column(r.time)}, {"command", column(r.command)}, {"measured", column(r.measured)}, {"force", column(r.force)}}},
          {"command_scale", r.command_scale},
          {"measured_scale", r.measured_scale},
          {"force_scale", r.force_scale},
          {"sample_rate_hz", r.sample_rate_hz},
          {"sample_rate_source", identification::to_string(r.sample_rate_source)},
          {"time_resolution_s", r.time_resolution_s},
          {"preamble", preamble},
          {"warnings", r.warnings}};
}

// The reader's settings from the flags, each checked here so that the message names the flag.
identification::MeasuredDataOptions RecordOptionsOfFlags(const IdentifyFlags& f) {
  identification::MeasuredDataOptions o;
  o.time_column = f.time_column;
  o.command_column = f.command_column;
  o.measured_column = f.measured_column;
  o.force_column = f.force_column;
  for (const auto& [flag, value] : {std::pair<const char*, const std::string&>{"--command-column", f.command_column},
                                    {"--measured-column", f.measured_column}})
    if (value.empty()) throw UsageError(std::string(flag) + " must not be empty");
  for (const auto& [flag, scale] : {std::pair<const char*, double>{"--command-scale", f.command_scale},
                                    {"--measured-scale", f.measured_scale},
                                    {"--force-scale", f.force_scale}})
    if (!(std::isfinite(scale) && scale != 0.0)) throw UsageError(fmt::format("{} = {:g}: must be finite and non-zero", flag, scale));
  if (f.given.count("--force-scale") && f.force_column.empty()) throw UsageError("--force-scale needs --force-column");
  if (f.given.count("--sample-rate")) {
    if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
      throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
    o.sample_rate_hz = f.sample_rate_hz;
  }
  o.command_scale = f.command_scale;
  o.measured_scale = f.measured_scale;
  o.force_scale = f.force_scale;
  return o;
}

std::string MarginText(double v, bool computed) { return computed ? fmt::format("{:.4f}", v) : "-"; }

// The human-readable summary printed without --json.
std::string Table(const identification::IdentificationSummary& s, const identification::IdentifyOptions& o) {
  const auto& d = s.diagnosis;
  std::string t = fmt::format("identify ({} intersample, {} bins {:.3g}-{:.3g} Hz, {:.3f} s): diagnosis {}{}\n",
                              identification::to_string(o.fit.intersample), s.band.size(), s.band.min_hz, s.band.max_hz,
                              s.seconds, s.diagnosis_run || s.structure_diagnosis_run ? d.Name() : std::string("not run"),
                              !(s.diagnosis_run || s.structure_diagnosis_run) || d.explained ? ""
                              : d.effects.empty()             ? " (no candidate is significant; the residual stays above the noise floor)"
                                                              : " (not everything is explained: the " + d.unexplained_by + " test fails)");
  if (!s.domain_note.empty()) t += "  " + s.domain_note + "\n";
  if (s.grey_box) {
    const auto& g = *s.grey_box;
    t += fmt::format("  grey box ({}): {}, {:.3f} dB {:.2f} deg RMS\n", g.message, g.fitted && g.stable ? "stable" : "NOT stable",
                     g.fit_rms_db, g.fit_rms_deg);
    for (const auto& p : g.parameters) t += fmt::format("    {:<12} = {:.6g} [{:.6g}, {:.6g}]\n", p.name, p.value, p.lower_95, p.upper_95);
    const auto& sm = s.structure_margins;
    if (sm.computed) {
      t += fmt::format("  margins at {:g} Hz: nominal {:.4f}{}", o.loop.fn_hz, sm.point.nominal.scale,
                       sm.nominal_extrapolated ? " (extrapolated: crossing outside the identified band)" : "");
      if (sm.point.robust) t += fmt::format(", robust ({}) {:.4f}", sm.weight, sm.point.robust->ratio);
      if (sm.point.robust_parametric)
        t += fmt::format(", certified lower bound {}", sm.point.robust_parametric->certified
                                                           ? fmt::format("{:.4f}", sm.point.robust_parametric->lower_bound)
                                                           : std::string("not proven"));
      t += "\n";
    } else {
      t += "  margins: " + sm.note + "\n";
    }
  }
  if (s.structure) {
    const auto& sel = *s.structure;
    t += fmt::format("  model structures tried ({}):\n", sel.validation);
    for (const auto& tr : sel.trials)
      t += fmt::format("    {} {:<14} {:>2} parameters  validation chi^2/residual {:>10.4g}  {:.3f} dB {:.2f} deg{}\n",
                       tr.chosen ? "*" : " ", tr.fit.structure.Name(), tr.fit.structure.ParameterCount(), tr.validation_chi2,
                       tr.validation_rms_db, tr.validation_rms_deg, tr.fit.fitted ? "" : "  (" + tr.fit.message + ")");
    if (sel.chosen >= 0) {
      const auto& m = sel.model;
      t += fmt::format("  model {} ({}), {}: {:.3f} dB {:.2f} deg RMS over {:.3g}-{:.3g} Hz\n", m.structure.Name(),
                       sel.message, m.stable ? "stable" : "NOT stable", m.fit_rms_db, m.fit_rms_deg, s.identified_band_min_hz,
                       s.identified_band_max_hz);
      for (const auto& p : m.parameters)
        t += fmt::format("    {:<12} = {:.5g} [{:.5g}, {:.5g}]{}\n", p.name, p.value, p.lower_95, p.upper_95,
                         p.identified ? "" : " (not identified)");
      const auto& sm = s.structure_margins;
      if (sm.computed) {
        t += fmt::format("  margins of {} at {:g} Hz: nominal {:.4f}{}", m.structure.Name(), o.loop.fn_hz, sm.point.nominal.scale,
                         sm.nominal_extrapolated ? " (extrapolated: crossing outside the identified band)" : "");
        if (sm.point.robust) t += fmt::format(", robust ({}) {:.4f}{}", sm.weight, sm.point.robust->ratio, sm.robust_extrapolated ? " (extrapolated)" : "");
        if (sm.point.robust_parametric)
          t += fmt::format(", certified lower bound over the 95 % box {}",
                           sm.point.robust_parametric->certified ? fmt::format("{:.4f}", sm.point.robust_parametric->lower_bound)
                                                                      : std::string("not proven"));
        t += "\n";
      } else {
        t += "  margins of the structure: " + sm.note + "\n";
      }
    }
    if (!s.diagnosis_run) t += "  diagnosis " + s.diagnosis_note + "\n";
  }
  for (const auto& e : d.effects) {
    t += fmt::format("  {:<16}", identification::to_string(e.effect.kind));
    for (const auto& [name, value] : e.effect.params) {
      const auto [lo, hi] = e.effect.Confidence95(name);
      t += fmt::format(" {} = {:.5g} [{:.5g}, {:.5g}]", name, value, lo, hi);
    }
    if (!e.effect.identified) t += " (not identified)";
    if (!e.ambiguous_with.empty()) {
      std::string alt;
      for (const auto& a : e.ambiguous_with) alt += (alt.empty() ? "" : ", ") + a;
      t += " (as good: " + alt + ")";
    }
    t += "\n";
  }
  t += fmt::format("  {:<28} {:>12} {:>12}\n", "", "before", "after");
  t += fmt::format("  {:<28} {:>12.4f} {:>12.4f}\n", "FRF residual RMS [dB]", s.before.frf_rms_db, s.after.frf_rms_db);
  t += fmt::format("  {:<28} {:>12.4f} {:>12.4f}\n", "FRF residual RMS [deg]", s.before.frf_rms_deg, s.after.frf_rms_deg);
  t += fmt::format("  {:<28} {:>12.4f} {:>12.4f}\n", "time-domain NRMSE", s.before.time_nrmse, s.after.time_nrmse);
  t += fmt::format("  {:<28} {:>12} {:>12}\n", fmt::format("nominal margin ({:g} Hz)", o.loop.fn_hz),
                   MarginText(s.margins_before.nominal.ratio, s.margins_before.computed),
                   MarginText(s.margins_after.nominal.ratio, s.margins_after.computed));
  t += fmt::format("  {:<28} {:>12} {:>12}\n", "robust margin (" + o.loop.weight + ")",
                   MarginText(s.margins_before.robust.ratio, s.margins_before.computed),
                   MarginText(s.margins_after.robust.ratio, s.margins_after.computed));
  if (!s.margins_after.note.empty()) t += "  margins after: " + s.margins_after.note + "\n";
  t += "  preprocessing: " + s.preprocessing + "\n";
  for (const auto& w : s.warnings) t += "  warning: " + w + "\n";
  return t;
}

void RunIdentify(const IdentifyFlags& f) {
  if (f.data.empty()) throw UsageError("--data FILE.csv is required");
  identification::IdentifyOptions o;
  // --model, --domain, --loop and --fit together are checked by IdentifyOptions::Validate below.
  o.model = f.model;
  o.domain = f.domain;
  o.grey_box_loop_file = f.loop_file;
  if (!f.fit.empty()) {
    std::string name;
    for (char c : f.fit + ",") {
      if (c == ',') {
        if (name.empty()) throw UsageError("--fit = '" + f.fit + "': an empty name");
        o.fit_parameters.push_back(name);
        name.clear();
      } else if (c != ' ') {
        name += c;
      }
    }
  }
  const identification::MeasuredDataOptions columns = RecordOptionsOfFlags(f);
  o.welch.fft_length = f.fft_length;
  o.fit.band_min_hz = f.band_min_hz;
  o.fit.band_max_hz = f.band_max_hz;
  o.diagnosis.false_alarm = f.false_alarm;
  o.diagnosis.include_backlash = !f.no_backlash;
  o.diagnosis.include_friction = !f.no_friction;
  o.loop.fn_hz = f.fn_hz;
  o.loop.damping_ratio = f.damping_ratio;
  o.loop.weight = f.weight;
  o.loop.box_half_width = f.uncertainty;
  try {
    o.fit.intersample = identification::ParseInterSample(f.intersample);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--intersample: ") + e.what());
  }
  try {
    o.loop.term = model::ParseSpecimenTerm(f.term);
    o.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("identify: ") + e.what());
  }
  const identification::MeasuredData data = identification::ReadMeasuredData(f.data, columns);
  // Echoed before the fit, so that what was read is on screen even if the fit then fails.
  if (f.json != "-") {
    std::cout << "record: " << data.record.BriefReport() << "\n";
    for (const auto& w : data.record.warnings) std::cout << "  warning: " << w << "\n";
    std::cout << std::flush;
  }
  const identification::IdentificationSummary s = [&] {
    stability::detail::ProgressBar bar("identify", identification::kIdentifyStages, !f.quiet);
    bar.Update(0);
    try {
      return identification::Identify(data, o, [&bar](std::size_t done, std::size_t) { bar.Update(done); });
    } catch (const std::invalid_argument& e) {
      throw UsageError("--data " + f.data + ": " + e.what());
    }
  }();
  const auto& d = s.diagnosis;
  nlohmann::json effects = nlohmann::json::array();
  for (const auto& e : d.effects) {
    nlohmann::json j = EffectJson(e.effect);
    j["evidence"] = e.evidence;
    j["ambiguous_with"] = e.ambiguous_with;
    effects.push_back(j);
  }
  nlohmann::json candidates = nlohmann::json::array();
  for (const auto& c : d.candidates)
    candidates.push_back({{"effect", identification::to_string(c.kind)},
                          {"round", c.round + 1},
                          {"fitted", c.physical ? c.effect.ToString() : std::string("not physical")},
                          {"domain", c.domain},
                          {"statistic", c.statistic},
                          {"threshold", c.threshold},
                          {"significant", c.significant},
                          {"note", c.note}});
  nlohmann::json out;
  out["four_pole"] = ServoJson(s.plain.servo, s.plain.coefficient_std, "four-pole");
  out["four_pole"]["status"] = identification::to_string(s.plain.status);
  out["model"] = report::IdentifiedModelJson(s);
  out["identified_band_hz"] = out["model"]["identified_band_hz"];
  out["intersample"] = identification::to_string(o.fit.intersample);
  out["preprocessing"] = s.preprocessing;
  out["frequency_response"] = {{"fft_length", s.estimate.fft_length},
                               {"fft_length_automatic", s.estimate.automatic_length},
                               {"segments", s.estimate.segments},
                               {"sample_rate_hz", s.estimate.sample_rate_hz},
                               {"band_min_hz", s.band.min_hz},
                               {"band_max_hz", s.band.max_hz},
                               {"bins", s.band.size()},
                               {"median_coherence", s.band.median_coherence},
                               {"message", s.estimate.message}};
  out["error_before"] = ErrorsJson(s.before);
  nlohmann::json first = d.effects.empty() ? nlohmann::json::object() : EffectJson(d.effects.front().effect);
  out["diagnosis"] = {{"effect", d.Name()},
                      {"explained", d.explained},
                      {"effects", effects},
                      {"params", first.value("params", nlohmann::json::object())},
                      {"std", first.value("std", nlohmann::json::object())},
                      {"confidence_95", first.value("confidence_95", nlohmann::json::object())},
                      {"ambiguous_with", d.effects.empty() ? nlohmann::json::array() : nlohmann::json(d.effects.front().ambiguous_with)},
                      {"evidence", d.evidence},
                      {"chi_square_z", d.chi_square_z},
                      {"nonlinearity_statistic", d.nonlinearity_statistic},
                      {"nonlinearity_threshold", d.nonlinearity_threshold},
                      {"false_alarm", o.diagnosis.false_alarm},
                      {"candidates", candidates},
                      {"model", s.diagnosis_run              ? nlohmann::json("four-pole")
                                : s.structure_diagnosis_run ? nlohmann::json(s.structure->model.structure.Name())
                                                            : nlohmann::json(nullptr)},
                      {"unexplained_by", d.explained || !(s.diagnosis_run || s.structure_diagnosis_run)
                                             ? nlohmann::json(nullptr)
                                             : nlohmann::json{{"test", d.unexplained_by},
                                                              {"statistic", d.unexplained_statistic},
                                                              {"threshold", d.unexplained_threshold}}},
                      {"run", s.diagnosis_run || s.structure_diagnosis_run}};
  if (!s.diagnosis_run && !s.structure_diagnosis_run) out["diagnosis"]["effect"] = nullptr;
  if (!s.diagnosis_run) out["diagnosis"]["note"] = s.diagnosis_note;
  out["error_after"] = ErrorsJson(s.after);
  std::string model_name = "four-pole";
  nlohmann::json model_effects = nlohmann::json::array();
  for (const auto& e : d.effects) {
    model_name += "+" + identification::to_string(e.effect.kind);
    model_effects.push_back(e.effect.ToString());
  }
  out["augmented_model"] = ServoJson(d.servo, d.coefficient_std, model_name);
  out["augmented_model"]["effects"] = model_effects;
  out["augmented_model"]["effect"] = d.effects.empty() ? "none" : d.effects.front().effect.ToString();
  nlohmann::json halves = nlohmann::json::array();
  for (const auto& x : s.stationarity.differences)
    halves.push_back({{"parameter", x.parameter}, {"first_half", x.first}, {"second_half", x.second}, {"z", Finite(x.z)}});
  out["stationarity"] = {{"checked", s.stationarity.checked}, {"stationary", s.stationarity.stationary},
                         {"message", s.stationarity.message}, {"halves", halves}};
  out["warnings"] = s.warnings;
  out["margins"] = {{"fn_hz", o.loop.fn_hz},
                    {"term", model::to_string(o.loop.term)},
                    {"damping_ratio", o.loop.damping_ratio},
                    {"uncertainty", o.loop.box_half_width},
                    {"before", MarginsJson(s.margins_before)},
                    {"after", MarginsJson(s.margins_after)}};
  out["residual_tests"] = {
      {"before", {{"whiteness", CorrelationJson(s.time_before.whiteness)}, {"input_correlation", CorrelationJson(s.time_before.input_correlation)}}},
      {"after", {{"whiteness", CorrelationJson(s.time_after.whiteness)}, {"input_correlation", CorrelationJson(s.time_after.input_correlation)}}}};
  out["solve_time_s"] = s.seconds;
  out["record"] = RecordJson(data.record);
  if (!f.report.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(f.report, ec);
    if (ec) throw UsageError("--report = '" + f.report + "': cannot create the directory: " + ec.message());
    const std::filesystem::path dir(f.report);
    WriteFileAtomically((dir / "residuals_before.csv").string(), ResidualCsv(s.frf_before));
    WriteFileAtomically((dir / "residuals_after.csv").string(), ResidualCsv(s.frf_after));
    WriteFileAtomically((dir / "residual_correlation.csv").string(), CorrelationCsv(s.time_before, s.time_after));
    WriteJson((dir / "identify.json").string(), out);
  }
  if (!f.write_loop.empty()) {
    if ((s.structure || s.grey_box) && !s.diagnosis_run) {
      if (s.structure_margins.loop_text.empty())
        throw UsageError("--write-loop: no structure gave a stable model: " + s.structure_margins.note);
      WriteFileAtomically(f.write_loop, s.structure_margins.loop_text);
    } else {
      WriteFileAtomically(f.write_loop, identification::FormatLoopFile(s, o, f.data));
    }
    out["loop_file"] = f.write_loop;
  }
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << Table(s, o) << (f.write_loop.empty() ? "" : "  loop file: " + f.write_loop + "\n");
}

}  // namespace

Command IdentifyCommand() {
  return {"identify", [](CLI::App& app) -> std::function<void()> {
            app.description("Fit the four-pole model to a lab record, diagnose the missing actuator effects one after the other "
                            "(or say the record is unexplained), margins before/after, the identified actuator as a loop file");
            auto f = std::make_shared<IdentifyFlags>();
            app.add_option("--data", f->data,
                           "the record: delimited text (comma, semicolon or tab; a preamble before the column row is "
                           "skipped, its Sampling Rate read) or a MATLAB .mat file (v5 or v7.3) with the named variables");
            app.add_option("--model", f->model,
                           "auto (the default: a ladder of structures chosen by held-out validation) | four-pole (Eq. 1, "
                           "with the diagnosis of missing effects) | lag-delay | tf:NP,NZ[+delay] | loop (grey box: "
                           "--loop FILE --fit NAMES)");
            app.add_option("--loop", f->loop_file, "--model loop: the loop file whose actuator parameters are fitted (grey box)");
            app.add_option("--fit", f->fit, "--model loop: the parameters to fit, comma-separated (e.g. a3,beta1,beta2)");
            app.add_option("--domain", f->domain,
                           "auto (the default: frequency domain when the record has a usable band of at least 16 excited bins, else time domain) | "
                           "frequency | time (output-error fit of the structures)");
            app.add_option("--write-loop", f->write_loop,
                           "write the identified actuator as a loop file (TOML) for `rths margin --loop FILE`");
            app.add_option("--report", f->report, "directory for residual figures data (CSV) and the JSON");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout); without it a table is printed");
            app.add_option("--intersample", f->intersample,
                           "the command between samples (MATLAB iddata InterSample): zoh (held by a DAC, the "
                           "default) | foh (linear between samples) | bl (band-limited)");
            app.add_option("--time-column", f->time_column,
                           "the time column [s]: a name or a 1-based index #N (.mat: a variable); default: a column named "
                           "time if there is one, else time = row / sample rate");
            app.add_option("--command-column", f->command_column, "the command column: a name or #N (.mat: a variable)");
            app.add_option("--measured-column", f->measured_column, "the measured column: a name or #N (.mat: a variable)");
            app.add_option("--force-column", f->force_column, "the specimen force column (optional; read and echoed): a name or #N");
            app.add_option("--sample-rate", f->sample_rate_hz,
                           "sample rate [Hz] of a record without a time column (time = row / rate); overrides the "
                           "preamble's Sampling Rate");
            app.add_option("--command-scale", f->command_scale, "multiplies the command as read (e.g. 10 for 10 mm/V)");
            app.add_option("--measured-scale", f->measured_scale, "multiplies the measured displacement as read");
            app.add_option("--force-scale", f->force_scale, "multiplies the force as read");
            app.add_option("--fft-length", f->fft_length, "Welch FFT length (0: automatic, 16384 for long records)");
            app.add_option("--band-min", f->band_min_hz, "lower edge of the fitted band [Hz] (default: excited band)");
            app.add_option("--band-max", f->band_max_hz, "upper edge of the fitted band [Hz] (default: excited band)");
            app.add_option("--fn", f->fn_hz, "natural frequency of the structure for the margins [Hz]");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio for the margins");
            app.add_option("--term", f->term, "stiffness | mass | damping");
            app.add_option("--weight", f->weight, "paper | envelope | fitted:N");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the parameter box");
            app.add_option("--false-alarm", f->false_alarm, "per-candidate false-alarm probability of the diagnosis");
            app.add_flag("--no-backlash", f->no_backlash, "skip the (time-domain) backlash candidate");
            app.add_flag("--no-friction", f->no_friction, "skip the (time-domain) Coulomb + viscous friction candidate");
            app.add_flag("--quiet", f->quiet, "no progress bar on stderr");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunIdentify(*f);
            };
          }};
}

}  // namespace rths::cli
