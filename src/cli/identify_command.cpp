// `rths identify`: four-pole fit of a lab record, diagnosis of the missing effect, margins before/after.

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "identification/identify.hpp"

namespace rths::cli {
namespace {

struct IdentifyFlags {
  std::string data, model = "four-pole", report, json = "-", term = "stiffness", weight = "paper";
  std::string time_column = "time", command_column = "command", measured_column = "measured";
  int fft_length = 0;
  double band_min_hz = std::nan(""), band_max_hz = std::nan("");
  double fn_hz = 5.0, damping_ratio = 0.02, uncertainty = 0.10, false_alarm = 1e-6;
  bool no_backlash = false;
};

nlohmann::json Finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json ErrorsJson(const identification::ModelErrors& e) {
  return {{"frf_rms_db", e.frf_rms_db}, {"frf_rms_deg", e.frf_rms_deg}, {"time_nrmse", e.time_nrmse}};
}

nlohmann::json MarginsJson(const identification::LoopMargins& m) {
  nlohmann::json j = {{"nominal", m.nominal.ratio},
                      {"nominal_crossing_hz", Finite(m.nominal.crossing_frequency_hz)},
                      {"nominal_status", stability::to_string(m.nominal.status)},
                      {"robust", m.robust.ratio},
                      {"robust_critical_hz", Finite(m.robust.critical_frequency_hz)},
                      {"robust_status", stability::to_string(m.robust.status)},
                      {"weight", m.robust.weight}};
  if (m.pade_order > 0) j["pade_order"] = m.pade_order;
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

void RunIdentify(const IdentifyFlags& f) {
  if (f.data.empty()) throw UsageError("--data FILE.csv is required");
  if (f.model != "four-pole") throw UsageError("--model = '" + f.model + "': must be four-pole");
  identification::IdentifyOptions o;
  identification::MeasuredDataOptions columns;
  columns.time_column = f.time_column;
  columns.command_column = f.command_column;
  columns.measured_column = f.measured_column;
  o.welch.fft_length = f.fft_length;
  o.fit.band_min_hz = f.band_min_hz;
  o.fit.band_max_hz = f.band_max_hz;
  o.diagnosis.false_alarm = f.false_alarm;
  o.diagnosis.include_backlash = !f.no_backlash;
  o.loop.fn_hz = f.fn_hz;
  o.loop.damping_ratio = f.damping_ratio;
  o.loop.weight = f.weight;
  o.loop.box_half_width = f.uncertainty;
  try {
    o.loop.term = model::ParseSpecimenTerm(f.term);
    o.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("identify: ") + e.what());
  }
  const identification::MeasuredData data = identification::ReadMeasuredData(f.data, columns);
  const identification::IdentificationSummary s = [&] {
    try {
      return identification::Identify(data, o);
    } catch (const std::invalid_argument& e) {
      throw UsageError("--data " + f.data + ": " + e.what());
    }
  }();
  const auto& d = s.diagnosis;
  nlohmann::json params = nlohmann::json::object(), ci = nlohmann::json::object(), sd = nlohmann::json::object();
  for (const auto& [name, value] : d.effect.params) {
    params[name] = value;
    const double e = d.effect_std.count(name) ? d.effect_std.at(name) : std::nan("");
    sd[name] = Finite(e);
    ci[name] = {Finite(value - 1.959964 * e), Finite(value + 1.959964 * e)};
  }
  nlohmann::json candidates = nlohmann::json::array();
  for (const auto& c : d.candidates)
    candidates.push_back({{"effect", model::to_string(c.kind)},
                          {"fitted", c.physical ? c.effect.ToString() : std::string("not physical")},
                          {"domain", c.domain},
                          {"statistic", c.statistic},
                          {"threshold", c.threshold},
                          {"significant", c.significant}});
  nlohmann::json out;
  out["model"] = ServoJson(s.plain.servo, s.plain.coefficient_std, "four-pole");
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
  out["diagnosis"] = {{"effect", model::to_string(d.effect.kind)},
                      {"params", params},
                      {"std", sd},
                      {"confidence_95", ci},
                      {"evidence", d.evidence},
                      {"false_alarm", o.diagnosis.false_alarm},
                      {"candidates", candidates}};
  out["error_after"] = ErrorsJson(s.after);
  out["augmented_model"] = ServoJson(d.servo, d.coefficient_std,
                                     d.effect.kind == model::EffectKind::kNone ? "four-pole"
                                                                               : "four-pole+" + model::to_string(d.effect.kind));
  out["augmented_model"]["effect"] = d.effect.ToString();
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
  WriteJson(f.json, out);
  if (f.json != "-") std::cout << s.BriefReport() << "\n" << d.evidence << "\n";
}

}  // namespace

Command IdentifyCommand() {
  return {"identify", [](CLI::App& app) -> std::function<void()> {
            app.description("Fit the four-pole model to a lab record, diagnose the missing actuator effect, margins before/after");
            auto f = std::make_shared<IdentifyFlags>();
            app.add_option("--data", f->data, "CSV with a header row: time [s], command, measured");
            app.add_option("--model", f->model, "four-pole (Eq. 1)");
            app.add_option("--report", f->report, "directory for residual figures data (CSV) and the JSON");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout, the default)");
            app.add_option("--time-column", f->time_column, "name of the time column");
            app.add_option("--command-column", f->command_column, "name of the command column");
            app.add_option("--measured-column", f->measured_column, "name of the measured column");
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
            return [f] { RunIdentify(*f); };
          }};
}

}  // namespace rths::cli
