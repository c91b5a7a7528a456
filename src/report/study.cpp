#include "report/study.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "identification/model_structure.hpp"
#include "model/loop_file.hpp"
#include "model/loop_file_detail.hpp"
#include "model/toml_table_reader_detail.hpp"

namespace rths::report {

namespace {

using model::detail::Join;
using model::detail::RequireTable;
using model::detail::TableReader;
using model::detail::TypeName;

struct KindName {
  AnalysisKind kind;
  const char* name;
};
constexpr KindName kKinds[] = {
    {AnalysisKind::kServoResponse, "servo_response"}, {AnalysisKind::kPerturbations, "perturbations"},
    {AnalysisKind::kMarginCurve, "margin_curve"},     {AnalysisKind::kEquations, "equations"},
    {AnalysisKind::kCompensators, "compensators"},    {AnalysisKind::kMonteCarlo, "monte_carlo"},
    {AnalysisKind::kVirtualRths, "virtual_rths"},     {AnalysisKind::kIdentification, "identification"},
    {AnalysisKind::kReproduction, "reproduction"},    {AnalysisKind::kSoftware, "software"},
    {AnalysisKind::kMinConservatism, "min_conservatism"}, {AnalysisKind::kLoopMargins, "loop_margins"}, {AnalysisKind::kCompensatorDesign, "compensator_design"},
    {AnalysisKind::kRobustBounds, "robust_bounds"}, {AnalysisKind::kEvaluation, "evaluation"},
};

std::vector<std::string> CommonKeys() { return {"kind", "id", "title", "caption"}; }

std::vector<std::string> KeysOf(AnalysisKind kind) {
  std::vector<std::string> k = CommonKeys();
  auto add = [&](std::initializer_list<const char*> more) { k.insert(k.end(), more.begin(), more.end()); };
  switch (kind) {
    // With `loop` instead of `servo`: the loop's actuator at the corners of its parameter box.
    case AnalysisKind::kServoResponse: add({"servo", "loop", "frequency_min_hz", "frequency_max_hz", "points"}); break;
    case AnalysisKind::kPerturbations: add({"servo", "loop", "frequency_min_hz", "frequency_max_hz", "points", "weights"}); break;
    case AnalysisKind::kMarginCurve: add({"servo", "term", "fn_hz", "weights", "compensators", "parametric", "nominal"}); break;
    case AnalysisKind::kEquations: add({"servo", "compensators"}); break;
    // With `loop` instead of `servo`: the loop file's [compensator] settings for each kind.
    case AnalysisKind::kCompensators: add({"servo", "loop", "compensators", "frequency_min_hz", "frequency_max_hz", "points"}); break;
    // With `loop` instead of `servo`: the loop file's distributions (compensators, SDOF fn_hz and ratios).
    case AnalysisKind::kMonteCarlo: add({"servo", "loop", "fn_hz", "samples", "seed", "weights", "compensators", "ratios"}); break;
    // With `loop` instead of `servo`: the loop file's plant, with the effects beyond it.
    case AnalysisKind::kVirtualRths:
      add({"servo", "loop", "term", "fn_hz", "ratios", "compensators", "ground_motion", "pga", "duration_s", "effects"});
      break;
    case AnalysisKind::kIdentification:
      add({"servo", "effects", "seed", "duration_s", "fn_hz", "data", "time_column", "command_column",
           "measured_column", "force_column", "command_scale", "measured_scale", "force_scale", "sample_rate_hz",
           "intersample", "model", "domain"});
      break;
    // With `loop` instead of `servo`: any SDOF loop, its weights against the certified box bounds.
    case AnalysisKind::kMinConservatism: add({"servo", "loop", "fn_hz"}); break;
    case AnalysisKind::kLoopMargins: add({"loop", "term", "fn_hz", "weights", "compensators", "parametric"}); break;
    case AnalysisKind::kRobustBounds: add({"loop", "term", "fn_hz", "compensators", "samples", "seed", "box_sigmas"}); break;
    case AnalysisKind::kReproduction: break;
    case AnalysisKind::kSoftware: break;
    case AnalysisKind::kCompensatorDesign:
      // With `loop` instead of `servo`: any SDOF loop, as `rths design --loop` designs for it.
      add({"servo", "loop", "term", "fn_hz", "weights", "compensators", "ground_motion", "pga", "duration_s", "ratios", "max_pole_radius",
           "max_hf_gain", "max_tracking_error", "tracking_band_hz"});
      break;
    case AnalysisKind::kEvaluation:
      add({"loops", "ground_motions", "ground_motion_scale", "pga", "trials", "seed", "instrumentation", "controllers", "certified",
           "growth_threshold_per_s"});
      break;
  }
  return k;
}

ServoSpec ReadServo(const toml::table& t, const std::string& file, int index) {
  TableReader r(t, fmt::format("[[servo]] #{}", index + 1), file);
  ServoSpec s;
  const auto name = r.String("name");
  if (!name || name->empty()) r.FailTable("needs a non-empty name = \"...\"");
  s.name = *name;
  TableReader named(t, "[[servo]] '" + s.name + "'", file);
  named.Get("name");
  const auto preset = named.String("preset");
  const toml::node* coeffs = t.get("coefficients");
  const auto list = named.NumberList("coefficients");
  if (preset && list) named.Fail(*coeffs, "coefficients", "give either preset or coefficients, not both");
  if (!preset && !list) named.FailTable("needs preset = \"tang2018\" | \"experimental\" or coefficients = [a3, a2, a1, a0]");
  if (preset) {
    try {
      const auto m = model::ServoModel::Preset(*preset);
      s.preset = *preset;
      s.coefficients = m.coefficients();
    } catch (const std::invalid_argument& e) {
      named.Fail(*t.get("preset"), "preset", e.what());
    }
  } else {
    if (list->size() != 4) named.Fail(*coeffs, "coefficients", fmt::format("expected 4 numbers [a3, a2, a1, a0], got {}", list->size()));
    std::copy(list->begin(), list->end(), s.coefficients.begin());
    try {
      model::ServoModel::FromArray(s.coefficients, "coefficients").RequireStable("coefficients");
    } catch (const std::invalid_argument& e) {
      named.Fail(*coeffs, "coefficients", e.what());
    }
  }
  if (const auto u = named.Number("uncertainty")) {
    if (!(*u > 0.0 && *u < 1.0)) named.Fail(*t.get("uncertainty"), "uncertainty", fmt::format("{:g} must be in (0, 1)", *u));
    s.uncertainty = *u;
  }
  if (const auto d = named.Integer("delay_steps")) {
    if (*d < 1 || *d > 10000) named.Fail(*t.get("delay_steps"), "delay_steps", fmt::format("{} must be in [1, 10000]", *d));
    s.delay_steps = static_cast<int>(*d);
  }
  if (const auto d = named.Number("delay_s")) {
    if (!(*d > 0.0 && *d < 10.0)) named.Fail(*t.get("delay_s"), "delay_s", fmt::format("{:g} s must be in (0, 10)", *d));
    s.delay_s = *d;
  }
  s.estimate_delay = named.Bool("estimate_delay").value_or(false);
  const int delay_keys = (s.delay_steps > 0) + (s.delay_s > 0.0) + s.estimate_delay;
  if (delay_keys > 1) named.FailTable("give at most one of delay_steps, delay_s and estimate_delay = true");
  named.Finish({"name", "preset", "coefficients", "uncertainty", "delay_steps", "delay_s", "estimate_delay"});
  return s;
}

// The keys of an evaluation analysis (pga and seed are read with the other kinds').
void ReadEvaluationKeys(const toml::table& t, TableReader& r, const Study& study, AnalysisSpec* a) {
  const auto loops = r.StringList("loops");
  if (!loops) r.FailTable("needs loops = [\"NAME\", ...] naming [[loop]] tables (the cases, the benchmark's four)");
  for (const auto& name : *loops) {
    const LoopSpec* loop = nullptr;
    try {
      loop = &study.Loop(name);
    } catch (const std::invalid_argument& e) {
      r.Fail(*t.get("loops"), "loops", e.what());
    }
    if (!loop->description.is_mdof())
      r.Fail(*t.get("loops"), "loops",
             fmt::format("[[loop]] '{}' ({}) is an SDOF loop; the evaluation runs the benchmark's MDOF procedure (structure.mass, damping and "
                         "stiffness with specimen.impedance)",
                         name, loop->description.source));
    if (std::count(loops->begin(), loops->end(), name) > 1) r.Fail(*t.get("loops"), "loops", fmt::format("'{}' is named twice", name));
  }
  a->loops = *loops;
  const auto records = r.StringList("ground_motions");
  if (!records) r.FailTable("needs ground_motions = [\"FILE.AT2\", ...] (files relative to the study file)");
  a->ground_motions = *records;
  a->scale_to_pga = t.contains("pga");
  if (const auto v = r.Number("ground_motion_scale")) {
    if (!(*v > 0.0)) r.Fail(*t.get("ground_motion_scale"), "ground_motion_scale", fmt::format("{:g} must be > 0", *v));
    if (a->scale_to_pga)
      r.Fail(*t.get("ground_motion_scale"), "ground_motion_scale", "give ground_motion_scale (a factor, the benchmark's 0.4) or pga (a peak "
                                                                   "ground acceleration in m/s^2), not both");
    a->ground_motion_scale = *v;
  }
  if (const auto v = r.Integer("trials")) {
    if (*v < 1 || *v > 100000) r.Fail(*t.get("trials"), "trials", fmt::format("{} must be in [1, 100000] (trial 1 is the nominal plant)", *v));
    a->trials = static_cast<int>(*v);
  }
  a->instrumentation = r.Bool("instrumentation").value_or(true);
  a->certified = r.Bool("certified").value_or(false);
  if (const auto v = r.Number("growth_threshold_per_s")) {
    if (!(*v >= 0.0 && *v <= 10.0))
      r.Fail(*t.get("growth_threshold_per_s"), "growth_threshold_per_s",
             fmt::format("{:g} 1/s must be in [0, 10] (a run is stable when its free vibration grows slower than this)", *v));
    a->growth_threshold_per_s = *v;
  }
  if (const auto v = r.StringList("controllers")) {
    for (const auto& name : *v) {
      try {
        study.Controller(name);
      } catch (const std::invalid_argument& e) {
        r.Fail(*t.get("controllers"), "controllers", e.what());
      }
      if (std::count(v->begin(), v->end(), name) > 1) r.Fail(*t.get("controllers"), "controllers", fmt::format("'{}' is named twice", name));
    }
    a->controllers = *v;
  }
}

ControllerSpec ReadControllerSpec(const toml::table& t, const std::string& file, const std::string& directory, int index) {
  TableReader first(t, fmt::format("[[controller]] #{}", index + 1), file);
  const auto name = first.String("name");
  if (!name || name->empty()) first.FailTable("needs a non-empty name = \"...\" (an evaluation names it with controllers = [...])");
  TableReader r(t, "[[controller]] '" + *name + "'", file);
  r.Get("name");
  ControllerSpec c;
  c.name = *name;
  if (const auto path = r.String("file")) {
    c.file = *path;
    const std::filesystem::path p = std::filesystem::path(*path).is_absolute() ? std::filesystem::path(*path)
                                                                                 : std::filesystem::path(directory) / *path;
    model::LoopDescription source;
    try {
      source = model::ReadLoopFile(p.string());
    } catch (const std::invalid_argument& e) {
      r.Fail(*t.get("file"), "file", e.what());
    }
    if (!source.controller.present())
      r.Fail(*t.get("file"), "file", fmt::format("'{}' has no [controller] table to take", *path));
    c.controller = source.controller;
  }
  // Or the [controller] keys inline (feedback, feedforward, sample_rate_hz, discretisation), as a
  // loop file writes them; without sample_rate_hz the controller runs at each loop's rate.
  const bool inline_controller = t.contains("feedback") || t.contains("feedforward") || t.contains("sample_rate_hz") || t.contains("discretisation");
  if (inline_controller) {
    if (c.controller) r.Fail(*t.get("file"), "file", "give file or the [controller] keys (feedback, feedforward, ...), not both");
    c.controller = model::detail::ParseControllerKeys(t, file, "[[controller]] '" + *name + "'", {"name", "file", "compensator"});
    for (const char* key : {"feedback", "feedforward", "sample_rate_hz", "discretisation"}) r.Get(key);
  }
  if (const auto kind = r.String("compensator")) {
    if (*kind != "none" && *kind != "lae" && *kind != "ic" && *kind != "plc")
      r.Fail(*t.get("compensator"), "compensator", fmt::format("'{}' is not one of none, lae, ic, plc", *kind));
    c.compensator = *kind;
  }
  r.Finish({"name", "file", "compensator", "feedback", "feedforward", "sample_rate_hz", "discretisation"});
  return c;
}

AnalysisSpec ReadAnalysis(const toml::table& t, const std::string& file, int index, const Study& study) {
  TableReader first(t, fmt::format("[[analysis]] #{}", index + 1), file);
  AnalysisSpec a;
  a.line = first.line();
  const auto kind = first.String("kind");
  if (!kind) first.FailTable("needs kind = \"" + Join(AnalysisKindNames(), "\" | \"") + "\"");
  try {
    a.kind = ParseAnalysisKind(*kind);
  } catch (const std::invalid_argument& e) {
    first.Fail(*t.get("kind"), "kind", e.what());
  }
  const auto id = first.String("id");
  if (!id) first.FailTable("needs id = \"...\" (the file stem of its figures)");
  if (!std::regex_match(*id, std::regex("[A-Za-z0-9_-]+"))) first.Fail(*t.get("id"), "id", "'" + *id + "' must match [A-Za-z0-9_-]+");
  a.id = *id;
  TableReader r(t, "[[analysis]] '" + a.id + "' (kind " + *kind + ")", file);
  const auto accepted = KeysOf(a.kind);
  auto accepts = [&](const char* key) { return std::find(accepted.begin(), accepted.end(), key) != accepted.end(); };
  // monte_carlo takes a [[servo]] (the paper's Table 1 set-up) or a [[loop]] (its own distributions);
  // virtual_rths a [[servo]] or a [[loop]], each with optional true-actuator effects.
  const bool loop_monte_carlo = a.kind == AnalysisKind::kMonteCarlo && t.contains("loop");
  const bool loop_virtual_rths = a.kind == AnalysisKind::kVirtualRths && t.contains("loop");
  const bool loop_conservatism = a.kind == AnalysisKind::kMinConservatism && t.contains("loop");
  const bool loop_design = a.kind == AnalysisKind::kCompensatorDesign && t.contains("loop");
  const bool loop_response = a.kind == AnalysisKind::kServoResponse && t.contains("loop");
  const bool loop_compensators = a.kind == AnalysisKind::kCompensators && t.contains("loop");
  const bool loop_perturbations = a.kind == AnalysisKind::kPerturbations && t.contains("loop");
  const bool on_loop =
      loop_monte_carlo || loop_virtual_rths || loop_conservatism || loop_design || loop_response || loop_compensators || loop_perturbations;
  if ((loop_conservatism || loop_design || loop_response || loop_compensators || loop_perturbations) && t.contains("servo"))
    r.Fail(*t.get("servo"), "servo", "give servo or loop, not both");
  if (loop_virtual_rths) {
    if (t.contains("servo")) r.Fail(*t.get("servo"), "servo", "give servo or loop, not both");
  }
  if (a.kind == AnalysisKind::kMonteCarlo) {
    for (const char* key : {"weights"})
      if (loop_monte_carlo && t.contains(key)) r.Fail(*t.get(key), key, "is for a monte_carlo on a servo, not on a loop");
    for (const char* key : {"compensators", "ratios"})
      if (!loop_monte_carlo && t.contains(key)) r.Fail(*t.get(key), key, "is for a monte_carlo on a loop (loop = \"NAME\")");
    if (loop_monte_carlo && t.contains("servo")) r.Fail(*t.get("servo"), "servo", "give servo or loop, not both");
  }
  r.Get("kind");
  r.Get("id");
  a.title = r.String("title").value_or(a.id);
  a.caption = r.String("caption").value_or("");
  if (accepts("servo") && !on_loop) {
    if (const auto s = r.String("servo")) {
      a.servo = *s;
      try {
        study.Servo(a.servo);
      } catch (const std::invalid_argument& e) {
        r.Fail(*t.get("servo"), "servo", e.what());
      }
    } else if (!study.servos.empty()) {
      a.servo = study.servos.front().name;
    } else {
      r.FailTable("needs servo = \"NAME\" naming a [[servo]] table");
    }
  }
  if (accepts("loop") && (on_loop || (a.kind != AnalysisKind::kMonteCarlo && a.kind != AnalysisKind::kVirtualRths &&
                                      a.kind != AnalysisKind::kMinConservatism && a.kind != AnalysisKind::kCompensatorDesign &&
                                      a.kind != AnalysisKind::kServoResponse && a.kind != AnalysisKind::kCompensators &&
                                      a.kind != AnalysisKind::kPerturbations))) {
    const auto s = r.String("loop");
    if (!s) r.FailTable("needs loop = \"NAME\" naming a [[loop]] table");
    a.loop = *s;
    try {
      study.Loop(a.loop);
    } catch (const std::invalid_argument& e) {
      r.Fail(*t.get("loop"), "loop", e.what());
    }
  }
  if (accepts("term"))
    if (const auto s = r.String("term")) {
      try {
        a.term = model::ParseSpecimenTerm(*s);
      } catch (const std::invalid_argument& e) {
        r.Fail(*t.get("term"), "term", e.what());
      }
    }
  if (accepts("fn_hz")) {
    if (const auto v = r.NumberList("fn_hz")) {
      for (double f : *v)
        if (!(f > 0.0 && f <= 1000.0)) r.Fail(*t.get("fn_hz"), "fn_hz", fmt::format("{:g} Hz must be in (0, 1000]", f));
      a.fn_hz = *v;
    } else if (a.kind == AnalysisKind::kMarginCurve || (a.kind == AnalysisKind::kMonteCarlo && !loop_monte_carlo) ||
               (a.kind == AnalysisKind::kVirtualRths && !loop_virtual_rths) ||
               a.kind == AnalysisKind::kMinConservatism ||
               a.kind == AnalysisKind::kCompensatorDesign) {
      r.FailTable("needs fn_hz = [...] or {start, stop, count}");
    }
  }
  auto check_names = [&](const char* key, const std::vector<std::string>& names, const std::regex& ok, const char* accepted_text) {
    for (const auto& n : names)
      if (!std::regex_match(n, ok)) r.Fail(*t.get(key), key, fmt::format("'{}' is not one of {}", n, accepted_text));
  };
  if (accepts("weights"))
    if (const auto v = r.StringList("weights")) {
      check_names("weights", *v, std::regex("paper|paper-smallest-real-part|envelope|box-envelope|fitted:[1-4]"),
                  "paper, paper-smallest-real-part, envelope, box-envelope, fitted:N (N = 1..4)");
      a.weights = *v;
    }
  if (accepts("compensators")) {
    // On a loop file: `custom` is the file's own C(z), and without the key the analysis keeps the
    // file's own compensator (never silently none).
    const LoopSpec* of_loop = a.loop.empty() ? nullptr : &study.Loop(a.loop);
    if (const auto v = r.StringList("compensators")) {
      if (a.kind == AnalysisKind::kCompensatorDesign) {
        check_names("compensators", *v, std::regex("lae|ic|plc|custom-family"), "lae, ic, plc, custom-family");
      } else if (of_loop) {
        check_names("compensators", *v, std::regex("none|lae|ic|plc|custom"), "none, lae, ic, plc, custom");
        for (const auto& n : *v)
          if (n == "custom" && of_loop->description.compensator.kind != "custom")
            r.Fail(*t.get("compensators"), "compensators",
                   fmt::format("'custom' is the loop file's own C(z), and loop '{}' ({}) has compensator kind '{}' (give [compensator] kind = "
                               "\"custom\" with numerator_z and denominator_z)",
                               a.loop, of_loop->description.source, of_loop->description.compensator.kind));
      } else {
        check_names("compensators", *v, std::regex("none|lae|ic|plc"), "none, lae, ic, plc");
      }
      a.compensators = *v;
    } else if (of_loop && a.kind != AnalysisKind::kCompensatorDesign) {
      a.compensators = {of_loop->description.compensator.kind};
    }
  }
  if (accepts("parametric")) a.parametric = r.Bool("parametric").value_or(a.parametric);
  if (accepts("nominal")) a.nominal = r.Bool("nominal").value_or(a.nominal);
  if (accepts("frequency_min_hz")) a.frequency_min_hz = r.Number("frequency_min_hz").value_or(a.frequency_min_hz);
  if (accepts("frequency_max_hz")) a.frequency_max_hz = r.Number("frequency_max_hz").value_or(a.frequency_max_hz);
  if (!(a.frequency_min_hz > 0.0 && a.frequency_max_hz > a.frequency_min_hz))
    r.FailTable(fmt::format("frequency_min_hz = {:g} and frequency_max_hz = {:g}: need 0 < min < max", a.frequency_min_hz,
                            a.frequency_max_hz));
  if (accepts("points"))
    if (const auto v = r.Integer("points")) {
      if (*v < 10 || *v > 100000) r.Fail(*t.get("points"), "points", fmt::format("{} must be in [10, 100000]", *v));
      a.points = static_cast<int>(*v);
    }
  if (accepts("samples"))
    if (const auto v = r.Integer("samples")) {
      if (*v < 1 || *v > 10000000) r.Fail(*t.get("samples"), "samples", fmt::format("{} must be in [1, 1e7]", *v));
      a.samples = static_cast<int>(*v);
    }
  if (accepts("seed"))
    if (const auto v = r.Integer("seed")) {
      if (*v < 0) r.Fail(*t.get("seed"), "seed", fmt::format("{} must be >= 0", *v));
      a.seed = static_cast<std::uint64_t>(*v);
    }
  if (accepts("ratios"))
    if (const auto v = r.NumberList("ratios")) {
      for (double p : *v)
        if (!(p >= 0.0 && p <= 1.0)) r.Fail(*t.get("ratios"), "ratios", fmt::format("{:g} must be in [0, 1]", p));
      a.ratios = *v;
    }
  if (accepts("ground_motion")) a.ground_motion = r.String("ground_motion").value_or("");
  if (accepts("pga"))
    if (const auto v = r.Number("pga")) {
      if (!(*v > 0.0)) r.Fail(*t.get("pga"), "pga", fmt::format("{:g} m/s^2 must be > 0", *v));
      a.pga = *v;
    }
  if (accepts("duration_s"))
    if (const auto v = r.Number("duration_s")) {
      if (!(*v >= 0.0)) r.Fail(*t.get("duration_s"), "duration_s", fmt::format("{:g} s must be >= 0", *v));
      a.duration_s = *v;
    }
  if (accepts("effects")) a.effects = r.StringList("effects", /*allow_empty=*/true).value_or(std::vector<std::string>{});
  if (accepts("max_pole_radius"))
    if (const auto v = r.Number("max_pole_radius")) {
      if (!(*v > 0.0 && *v < 1.0)) r.Fail(*t.get("max_pole_radius"), "max_pole_radius", fmt::format("{:g} must be in (0, 1)", *v));
      a.max_pole_radius = *v;
    }
  if (accepts("max_hf_gain"))
    if (const auto v = r.Number("max_hf_gain")) {
      if (!(*v >= 1.0)) r.Fail(*t.get("max_hf_gain"), "max_hf_gain", fmt::format("{:g} must be >= 1", *v));
      a.max_hf_gain = *v;
    }
  if (accepts("max_tracking_error"))
    if (const auto v = r.Number("max_tracking_error")) {
      if (!(*v > 0.0)) r.Fail(*t.get("max_tracking_error"), "max_tracking_error", fmt::format("{:g} must be > 0", *v));
      a.max_tracking_error = *v;
    }
  if (accepts("tracking_band_hz"))
    if (const auto v = r.Number("tracking_band_hz")) {
      if (!(*v > 0.0)) r.Fail(*t.get("tracking_band_hz"), "tracking_band_hz", fmt::format("{:g} Hz must be > 0", *v));
      a.tracking_band_hz = *v;
    }
  if (accepts("data")) a.data = r.String("data").value_or("");
  if (accepts("time_column")) a.time_column = r.String("time_column").value_or(a.time_column);
  if (accepts("command_column")) a.command_column = r.String("command_column").value_or(a.command_column);
  if (accepts("measured_column")) a.measured_column = r.String("measured_column").value_or(a.measured_column);
  if (accepts("force_column")) a.force_column = r.String("force_column").value_or(a.force_column);
  for (const char* key : {"command_column", "measured_column"})
    if (accepts(key) && t.contains(key) && r.String(key)->empty()) r.Fail(*t.get(key), key, "must not be empty");
  for (auto [key, scale] : {std::pair<const char*, double*>{"command_scale", &a.command_scale},
                            {"measured_scale", &a.measured_scale},
                            {"force_scale", &a.force_scale}})
    if (accepts(key))
      if (const auto v = r.Number(key)) {
        if (!(std::isfinite(*v) && *v != 0.0)) r.Fail(*t.get(key), key, fmt::format("{:g} must be finite and non-zero", *v));
        *scale = *v;
      }
  if (accepts("force_scale") && t.contains("force_scale") && a.force_column.empty())
    r.Fail(*t.get("force_scale"), "force_scale", "needs force_column");
  if (accepts("sample_rate_hz"))
    if (const auto v = r.Number("sample_rate_hz")) {
      if (!(std::isfinite(*v) && *v > 0.0)) r.Fail(*t.get("sample_rate_hz"), "sample_rate_hz", fmt::format("{:g} Hz must be finite and > 0", *v));
      a.record_sample_rate_hz = *v;
    }
  if (accepts("intersample")) {
    a.intersample = r.String("intersample").value_or(a.intersample);
    if (a.intersample != "zoh" && a.intersample != "foh" && a.intersample != "bl")
      r.Fail(*t.get("intersample"), "intersample", "'" + a.intersample + "' must be zoh, foh or bl");
  }
  if (accepts("model")) {
    a.model = r.String("model").value_or(a.model);
    if (a.model != "auto" && a.model != "four-pole") {
      try {
        identification::ParseModelStructure(a.model);
      } catch (const std::invalid_argument&) {
        r.Fail(*t.get("model"), "model",
               "'" + a.model + "' must be auto, four-pole, lag-delay, tf:NP,NZ or tf:NP,NZ+delay (1 <= NP <= 8, 0 <= NZ <= NP)");
      }
    }
  }
  if (accepts("domain")) {
    a.domain = r.String("domain").value_or(a.domain);
    if (a.domain != "auto" && a.domain != "frequency" && a.domain != "time")
      r.Fail(*t.get("domain"), "domain", "'" + a.domain + "' must be auto, frequency or time");
    if (a.domain == "time" && a.model == "four-pole")
      r.Fail(*t.get("domain"), "domain",
             "'time' fits the model structures (model = \"auto\", \"lag-delay\" or \"tf:NP,NZ[+delay]\"); four-pole, the default "
             "model, is fitted in the frequency domain");
  }
  if (a.kind == AnalysisKind::kEvaluation) ReadEvaluationKeys(t, r, study, &a);
  if (accepts("box_sigmas"))
    if (const auto v = r.NumberList("box_sigmas")) {
      for (double x : *v)
        if (!(x > 0.0 && x <= 10.0)) r.Fail(*t.get("box_sigmas"), "box_sigmas", fmt::format("{:g} must be in (0, 10]", x));
      a.box_sigmas = *v;
    }
  r.Finish(accepted);
  return a;
}

}  // namespace

model::ServoModel ServoSpec::Model() const { return model::ServoModel::FromArray(coefficients, "servo '" + name + "'"); }

std::string to_string(AnalysisKind kind) {
  for (const auto& k : kKinds)
    if (k.kind == kind) return k.name;
  return "unknown";
}

std::vector<std::string> AnalysisKindNames() {
  std::vector<std::string> out;
  for (const auto& k : kKinds) out.emplace_back(k.name);
  return out;
}

AnalysisKind ParseAnalysisKind(const std::string& text) {
  for (const auto& k : kKinds)
    if (text == k.name) return k.kind;
  throw std::invalid_argument("analysis kind '" + text + "' is not one of " + Join(AnalysisKindNames()));
}

const LoopSpec& Study::Loop(const std::string& name) const {
  for (const auto& l : loops)
    if (l.name == name) return l;
  std::vector<std::string> names;
  for (const auto& l : loops) names.push_back(l.name);
  throw std::invalid_argument("no [[loop]] named '" + name + "'" + (names.empty() ? std::string(" (the study has none)") : " (defined: " + Join(names) + ")"));
}

const ControllerSpec& Study::Controller(const std::string& name) const {
  for (const auto& c : controllers)
    if (c.name == name) return c;
  std::vector<std::string> names;
  for (const auto& c : controllers) names.push_back(c.name);
  throw std::invalid_argument("no [[controller]] named '" + name + "'" +
                              (names.empty() ? std::string(" (the study has none)") : " (defined: " + Join(names) + ")"));
}

model::LoopDescription ControllerSpec::Apply(const model::LoopDescription& loop) const {
  model::LoopDescription out = loop;
  if (controller) {
    out.controller = *controller;
    // One rate for the loop, the controller's (as a loop file's [controller] sets it); an inline
    // controller without sample_rate_hz runs at the loop's.
    if (out.controller.sample_rate_hz > 0.0)
      out.compensator.sample_rate_hz = out.controller.sample_rate_hz;
    else
      out.controller.sample_rate_hz = out.compensator.sample_rate_hz;
  }
  if (!compensator.empty()) out.compensator.kind = compensator;
  try {
    out.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("[[controller]] '{}' on {}: {}", name, loop.source, e.what()));
  }
  return out;
}

const ServoSpec& Study::Servo(const std::string& name) const {
  for (const auto& s : servos)
    if (s.name == name) return s;
  std::vector<std::string> names;
  for (const auto& s : servos) names.push_back(s.name);
  throw std::invalid_argument("no [[servo]] named '" + name + "' (defined: " + (names.empty() ? "none" : Join(names)) + ")");
}

Study ParseStudy(const std::string& text, const std::string& file, const std::string& directory) {
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(fmt::format("{}:{}: {}", file, e.source().begin.line, e.description()));
  }
  Study study;
  study.file = file;
  study.directory = directory;
  TableReader top(root, "the top level", file);
  if (const toml::node* n = top.Get("study")) {
    TableReader r(RequireTable(*n, "study", file), "[study]", file);
    study.title = r.String("title").value_or(study.title);
    study.author = r.String("author").value_or("");
    study.abstract = r.String("abstract").value_or("");
    study.output = r.String("output").value_or("");
    study.compile = r.Bool("compile").value_or(true);
    study.template_file = r.String("template").value_or("");
    r.Finish({"title", "author", "abstract", "output", "compile", "template"});
  }
  if (const toml::node* n = top.Get("defaults")) {
    const toml::table& t = RequireTable(*n, "defaults", file);
    TableReader r(t, "[defaults]", file);
    if (const auto v = r.Number("damping_ratio")) {
      if (!(*v > 0.0 && *v < 1.0)) r.Fail(*t.get("damping_ratio"), "damping_ratio", fmt::format("{:g} must be in (0, 1)", *v));
      study.damping_ratio = *v;
    }
    if (const auto v = r.Number("sample_rate_hz")) {
      if (!(*v > 0.0)) r.Fail(*t.get("sample_rate_hz"), "sample_rate_hz", fmt::format("{:g} Hz must be > 0", *v));
      study.sample_rate_hz = *v;
    }
    if (const auto v = r.Integer("delay_steps")) {
      if (*v < 1 || *v > 10000) r.Fail(*t.get("delay_steps"), "delay_steps", fmt::format("{} must be in [1, 10000]", *v));
      study.delay_steps = static_cast<int>(*v);
    }
    r.Finish({"damping_ratio", "sample_rate_hz", "delay_steps"});
  }
  auto array_of_tables = [&](const char* key) -> const toml::array* {
    const toml::node* n = top.Get(key);
    if (!n) return nullptr;
    const toml::array* a = n->as_array();
    if (!a || !a->is_array_of_tables())
      throw std::invalid_argument(fmt::format("{}:{}: key '{}': expected an array of tables [[{}]], got {}", file,
                                              n->source().begin.line, key, key, TypeName(n->type())));
    return a;
  };
  if (const toml::array* servos = array_of_tables("servo")) {
    int i = 0;
    for (const auto& node : *servos) {
      ServoSpec s = ReadServo(*node.as_table(), file, i++);
      for (const auto& other : study.servos)
        if (other.name == s.name)
          throw std::invalid_argument(fmt::format("{}:{}: [[servo]] name '{}' is defined twice", file, node.source().begin.line, s.name));
      study.servos.push_back(std::move(s));
    }
  }
  if (const toml::array* loops = array_of_tables("loop")) {
    for (const auto& node : *loops) {
      const toml::table& t = *node.as_table();
      TableReader r(t, "[[loop]]", file);
      const auto name = r.String("name");
      const auto path = r.String("file");
      if (!name) r.FailTable("needs name = \"...\" (analyses name it with loop = \"...\")");
      LoopSpec l;
      l.name = *name;
      if (path) {
        if (t.size() != 2) r.FailTable("with file = \"...\", give no loop tables inline");
        const std::filesystem::path p = std::filesystem::path(*path).is_absolute() ? std::filesystem::path(*path)
                                                                                      : std::filesystem::path(directory) / *path;
        l.description = model::ReadLoopFile(p.string());
      } else {
        l.description = model::detail::ParseLoopTable(t, file, "[[loop]] '" + l.name + "'", {"name"});
      }
      for (const auto& other : study.loops)
        if (other.name == l.name)
          throw std::invalid_argument(fmt::format("{}:{}: [[loop]] name '{}' is defined twice", file, node.source().begin.line, l.name));
      study.loops.push_back(std::move(l));
    }
  }
  if (const toml::array* controllers = array_of_tables("controller")) {
    int i = 0;
    for (const auto& node : *controllers) {
      ControllerSpec c = ReadControllerSpec(*node.as_table(), file, directory, i++);
      for (const auto& other : study.controllers)
        if (other.name == c.name)
          throw std::invalid_argument(fmt::format("{}:{}: [[controller]] name '{}' is defined twice", file, node.source().begin.line, c.name));
      study.controllers.push_back(std::move(c));
    }
  }
  if (const toml::array* analyses = array_of_tables("analysis")) {
    int i = 0;
    for (const auto& node : *analyses) {
      AnalysisSpec a = ReadAnalysis(*node.as_table(), file, i++, study);
      for (const auto& other : study.analyses)
        if (other.id == a.id)
          throw std::invalid_argument(fmt::format("{}:{}: [[analysis]] id '{}' is used twice", file, node.source().begin.line, a.id));
      study.analyses.push_back(std::move(a));
    }
  }
  top.Finish({"study", "defaults", "servo", "loop", "controller", "analysis"});
  if (study.analyses.empty()) throw std::invalid_argument(file + ": the study has no [[analysis]] table: nothing to do");
  return study;
}

Study LoadStudy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("study file '" + path + "': cannot be opened");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string directory = std::filesystem::path(path).parent_path().string();
  return ParseStudy(ss.str(), path, directory.empty() ? "." : directory);
}

}  // namespace rths::report
