// `rths simulate`: a virtual RTHS in the time domain: the discrete loop at the controller
// rate under a ground motion, with a stability verdict and the time histories. --servo,
// --servo-preset and --loop describe one loop and the virtual RTHS of any loop runs it, with the
// loop's plant or a true actuator that differs from the loop's model (--true-servo, --effect).

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/compensator_flags.hpp"
#include "compensation/compensator.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "compensation/loop_compensator.hpp"
#include "model/loop_file.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/sampled_data_scale_margin.hpp"

namespace rths::cli {

namespace {

struct SimulateFlags {
  std::string servo, servo_preset, true_servo, term = "stiffness", ground_motion, scheme = "central_difference";
  std::string json, out;
  std::vector<std::string> effects;
  double fn_hz = std::nan(""), ratio = std::nan(""), pga_m_s2 = std::nan(""), damping_ratio = 0.02;
  double ground_motion_scale = 1.0;  // --ground-motion-scale
  std::string ground_motion_units;   // --ground-motion-units: g | m/s2 (empty: g for AT2, required otherwise)
  bool no_instrumentation = false;   // --no-instrumentation
  double pad_s = 20.0, growth_threshold_per_s = 0.0;
  CompensatorFlags compensator;  // its sample rate is the controller's
  std::uint64_t noise_seed = 0;
  std::string loop;             // --loop FILE
  double scale = 1.0;           // --scale: MDOF specimen scale lambda
  std::set<std::string> given;  // the flags given on the command line (they override the loop file)
};

nlohmann::json ServoJson(const model::ServoModel& s) {
  return {{"a3", s.a3()}, {"a2", s.a2()}, {"a1", s.a1()}, {"a0", s.a0()}};
}

void CheckExcitationFlags(const SimulateFlags& f) {
  if (!(std::isfinite(f.pad_s) && f.pad_s >= 0.0)) throw UsageError(fmt::format("--pad = {:g} s: must be >= 0", f.pad_s));
  CheckGroundMotionScaleFlags(f.pga_m_s2, f.ground_motion_scale, f.given.count("--pga") > 0, f.given.count("--ground-motion-scale") > 0);
  if (f.ground_motion.empty()) throw UsageError("--ground-motion is required: a PEER .AT2 file or two columns (time s, acceleration)");
}

// The loop of the command line: --loop reads one, --servo and --servo-preset build the one
// model::LoopDescription::FromServo describes, and the flags given on the command line override it.
model::LoopDescription LoopOf(const SimulateFlags& f) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (f.compensator.kind != "custom") CompensatorSettingsOf(f.compensator);
  ApplyCompensatorFlags(f.compensator, f.given, &loop.compensator);
  if (given("--allow-unstable")) loop.compensator.allow_unstable = f.compensator.allow_unstable;
  ApplyDampingRatioFlag(f.damping_ratio, given("--damping-ratio"), &loop);
  if (!(*loop.damping_ratio > 0.0 && *loop.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", *loop.damping_ratio));
  if (!(std::isfinite(loop.compensator.sample_rate_hz) && loop.compensator.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be > 0", loop.compensator.sample_rate_hz));
  return loop;
}

// What the true actuator has beyond the loop's model (--true-servo, --effect): empty when the
// loop's own actuator is the true one.
struct TrueActuator {
  std::optional<model::ServoModel> servo;
  std::vector<model::ActuatorEffect> effects;
  bool differs() const {
    return servo || std::any_of(effects.begin(), effects.end(), [](const model::ActuatorEffect& e) { return e.kind != model::EffectKind::kNone; });
  }
};

TrueActuator TrueActuatorOf(const SimulateFlags& f) {
  TrueActuator t;
  if (!f.true_servo.empty()) {
    const std::vector<double> a = ParseList(f.true_servo, "--true-servo");
    if (a.size() != 4) throw UsageError(fmt::format("--true-servo = '{}': must be four coefficients a3,a2,a1,a0 (Eq. 1)", f.true_servo));
    t.servo = model::ServoModel(a[0], a[1], a[2], a[3], "--true-servo");
    t.servo->RequireStable("--true-servo");
  }
  for (const auto& spec : f.effects) {
    try {
      t.effects.push_back(model::ActuatorEffect::Parse(spec));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--effect: ") + e.what());
    }
  }
  return t;
}

// A run of the loop's virtual RTHS with the plant it drives: the loop's own, or the true actuator's
// (simulation::TruePlantOf: --true-servo replaces the rational part of the loop's plant, its
// transport delay stays; the effects add to it). The loop's model, from which the compensator is
// designed, is unchanged. Errors of the true plant name the flags.
simulation::VirtualRthsSummary Run(const simulation::VirtualRths& rths, double scale, const std::optional<simulation::PhysicalPlant>& truth) {
  if (!truth) return rths.Run(scale);
  try {
    return rths.Run(scale, *truth);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--true-servo/--effect: ") + e.what());
  }
}

simulation::GroundMotionOptions ExcitationOptions(const SimulateFlags& f, double sample_rate_hz) {
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = f.pga_m_s2;
  go.scale = f.ground_motion_scale;
  go.sample_rate_hz = sample_rate_hz;
  go.pad_s = f.pad_s;
  return go;
}

// One path for every description of the rig and of the true actuator; one JSON schema
// (report::VirtualRthsJson).
void RunSimulate(const SimulateFlags& f) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  model::LoopDescription loop = LoopOf(f);
  CheckExcitationFlags(f);
  const TrueActuator true_actuator = TrueActuatorOf(f);
  const std::optional<simulation::PhysicalPlant> truth = simulation::TruePlantOf(loop, true_actuator.servo, true_actuator.effects);
  const double noise_rms = simulation::EffectNoiseRms(true_actuator.effects);
  if (given("--noise-seed") && !(noise_rms > 0.0) && !(loop.instrumentation.present && !f.no_instrumentation))
    throw UsageError("--noise-seed: only with --effect noise:rms=... or a loop file's [instrumentation] (without --no-instrumentation)");
  // The loop that runs: the loop as read (echoed in the JSON) with the noise effect's sensor noise
  // (simulation::WithEffectNoise; default seed 0 where it is the only instrumentation).
  const bool instrumented = loop.instrumentation.present && !f.no_instrumentation;
  model::LoopDescription run_loop = loop;
  run_loop.instrumentation = simulation::WithEffectNoise(loop.instrumentation, instrumented, noise_rms, 0, loop.compensator.sample_rate_hz);
  if (given("--noise-seed")) run_loop.instrumentation.noise_seed = f.noise_seed;
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const bool compensated = built.compensated();
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  const double rate = loop.compensator.sample_rate_hz;
  model::IntegrationScheme scheme;
  try {
    scheme = model::ParseIntegrationScheme(f.scheme);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--scheme: ") + e.what());
  }
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = rate;
  o.conventions = loop.sampled_data;
  o.verdict.growth_threshold_per_s = f.growth_threshold_per_s;
  o.scheme = scheme;
  o.keep_histories = !f.out.empty();
  o.instrumentation = run_loop.instrumentation;
  o.instrumentation_enabled = instrumented || noise_rms > 0.0;
  nlohmann::json effects = nlohmann::json::array();
  for (const auto& e : true_actuator.effects) effects.push_back(e.ToString());
  nlohmann::json inputs = {{"mdof", loop.is_mdof()},
                           {"term", nullptr},
                           {"fn_hz", nullptr},
                           {"damping_ratio", nullptr},
                           {"ratio", nullptr},
                           {"scale", nullptr},
                           {"ground_motion", f.ground_motion},
                           {"pad_s", f.pad_s},
                           {"sample_rate_hz", rate},
                           {"scheme", model::to_string(scheme)},
                           {"compensator", compensation::to_string(compensator.kind())},
                           {"delay_steps", compensated ? nlohmann::json(compensator.options().DelaySteps()) : nlohmann::json(nullptr)},
                           {"delay_s", compensated ? nlohmann::json(compensator.options().DelayS()) : nlohmann::json(nullptr)},
                           {"delay_source", compensation::to_string(built.choice.source)},
                           {"computation_delay_steps", loop.sampled_data.computation_delay_steps},
                           {"specimen_force", loop.sampled_data.specimen_force},
                           {"growth_threshold_per_s", f.growth_threshold_per_s},
                           {"true_servo", true_actuator.servo ? ServoJson(*true_actuator.servo) : nlohmann::json(nullptr)},
                           {"effects", effects},
                           {"noise_seed", o.instrumentation_enabled ? nlohmann::json(run_loop.instrumentation.noise_seed) : nlohmann::json(nullptr)},
                           {"instrumentation", instrumented},
                           {"controller", loop.controller.present()}};
  simulation::VirtualRthsSummary s;
  std::string header;
  const simulation::GroundMotion raw = ReadGroundMotionFlag(f.ground_motion, f.ground_motion_units);
  const simulation::GroundMotionOptions go = ExcitationOptions(f, rate);
  const simulation::GroundMotion excitation = simulation::PrepareGroundMotion(raw, go);
  o.record_samples = simulation::RecordSamples(raw, go);
  if (loop.is_mdof()) {
    if (given("--fn") || given("--ratio") || given("--term"))
      throw UsageError("--fn/--ratio/--term: an MDOF loop (" + loop.source + ") takes --scale, the specimen scale lambda");
    if (!(std::isfinite(f.scale) && f.scale >= 0.0)) throw UsageError(fmt::format("--scale = {:g}: must be >= 0", f.scale));
    const simulation::VirtualRths rths = simulation::MakeVirtualRths(run_loop, discrete, excitation, o);
    s = Run(rths, f.scale, truth);
    inputs["scale"] = f.scale;
    header = fmt::format("MDOF loop {} ({} DOF), specimen scale {:g}", loop.source, loop.mdof->dofs(), f.scale);
  } else {
    if (given("--scale")) throw UsageError("--scale: an SDOF loop takes --ratio (and --fn)");
    const std::string term_text = given("--term") || !loop.term ? f.term : model::to_string(*loop.term);
    model::SpecimenTerm term;
    try {
      term = model::ParseSpecimenTerm(term_text);
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + term_text + "': must be stiffness, mass or damping");
    }
    if (std::isnan(f.fn_hz)) throw UsageError("--fn is required: the natural frequency of the whole structure [Hz]");
    if (!(std::isfinite(f.fn_hz) && f.fn_hz > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: must be > 0", f.fn_hz));
    if (std::isnan(f.ratio)) throw UsageError("--ratio is required: the specimen ratio p in [0, 1)");
    // The numerical substructure keeps (1 - p) of the structure: p = 1 leaves nothing to integrate.
    if (!(f.ratio >= 0.0 && f.ratio < 1.0))
      throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1) (the numerical substructure keeps 1 - p of the structure)", f.ratio));
    const model::Structure structure{f.fn_hz, *loop.damping_ratio};
    const simulation::VirtualRths rths = simulation::MakeVirtualRths(run_loop, discrete, excitation, o, simulation::SdofSite{structure, term});
    s = Run(rths, f.ratio, truth);
    inputs["term"] = model::to_string(term);
    inputs["fn_hz"] = f.fn_hz;
    inputs["damping_ratio"] = *loop.damping_ratio;
    inputs["ratio"] = f.ratio;
    header = fmt::format("SDOF loop {}, {} term, fn = {:g} Hz, xi = {:g}, ratio {:g}", loop.source, model::to_string(term), f.fn_hz,
                         *loop.damping_ratio, f.ratio);
  }
  inputs["record_pga_m_s2"] = raw.PeakAcceleration();
  inputs["record_time_step_s"] = raw.time_step_s;
  inputs["record_points"] = raw.size();
  inputs["pga_m_s2"] = excitation.PeakAcceleration();
  inputs["ground_motion_scale"] = simulation::GroundMotionScaleFactor(raw, go);
  inputs["ground_motion_units"] = f.ground_motion_units.empty() ? nlohmann::json("g") : nlohmann::json(f.ground_motion_units);
  inputs["record_samples"] = o.record_samples;
  nlohmann::json engine = report::EngineJson(stability::ChooseEngine(loop));
  nlohmann::json out = {{"command", "simulate"}, {"loop", report::LoopJson(loop)}, {"engine", engine}, {"inputs", inputs}};
  out["compensator"] = report::LoopCompensatorJson(built);
  out.update(report::VirtualRthsJson(s));
  out["histories_csv"] = f.out.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.out);
  if (!f.out.empty()) WriteFileAtomically(f.out, s.HistoriesCsv());
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") {
    std::cout << header << ", compensator " << compensation::to_string(compensator.kind())
              << (compensated ? " (" + built.choice.Describe() + ")" : std::string())
              << fmt::format(", transport delay {:g} s, scheme {}\n", loop.actuator.delay_s, model::to_string(scheme));
    std::cout << fmt::format("ground motion {} ({} points at {:g} s), scale {:.6g}, PGA {:.4g} m/s^2, padded {:g} s\n", f.ground_motion,
                             raw.size(), raw.time_step_s, inputs["ground_motion_scale"].get<double>(), excitation.PeakAcceleration(), f.pad_s);
    if (true_actuator.differs()) std::cout << "true actuator: " << (true_actuator.servo ? inputs["true_servo"].dump() : "the loop's plant")
                                           << ", effects " << effects.dump() << "\n";
    std::cout << s.FullReport();
    if (!f.out.empty()) std::cout << "  histories:      " << f.out << "\n";
  }
}

}  // namespace

Command SimulateCommand() {
  return {"simulate", [](CLI::App& app) -> std::function<void()> {
            app.description("Virtual RTHS in the time domain: ground motion, compensator, true actuator, stability verdict");
            auto f = std::make_shared<SimulateFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0 of the model");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--loop", f->loop, "loop file (TOML): any actuator, delay, MDOF structure, compensator, [sampled_data]; flags override it");
            app.add_option("--scale", f->scale, "MDOF loop: the specimen scale lambda")->capture_default_str();
            app.add_option("--term", f->term, "stiffness | mass | damping");
            app.add_option("--fn", f->fn_hz, "natural frequency of the whole structure [Hz]")->default_str("required");
            app.add_option("--ratio", f->ratio, "specimen ratio p in [0, 1)")->default_str("required");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--ground-motion", f->ground_motion, "PEER NGA .AT2 record, or two columns: time [s], acceleration");
            app.add_option("--ground-motion-units", f->ground_motion_units, "g | m/s2: the record's acceleration unit")
                ->default_str("g for .AT2; required for two columns");
            app.add_option("--ground-motion-scale", f->ground_motion_scale, "multiply the record by this (the benchmark's 0.4; not with --pga)");
            app.add_option("--pga", f->pga_m_s2, "scale the record to this peak ground acceleration [m/s^2]")
                ->default_str("the record's own PGA");
            app.add_option("--pad", f->pad_s, "seconds of zeros after the record for the free-vibration verdict");
            app.add_option("--scheme", f->scheme, "central_difference (explicit) | newmark_average (implicit)");
            AddCompensatorFlags(app, f->compensator);
            app.add_option("--true-servo", f->true_servo, "the true plant's a3,a2,a1,a0 (Eq. 1), in place of the loop's (its delay stays)");
            app.add_option("--effect", f->effects, "true-actuator effect NAME:PARAM=VALUE,... beyond the loop's plant (repeatable)");
            app.add_option("--noise-seed", f->noise_seed, "seed of the noise effect, or of the loop's [instrumentation] noise")
                ->default_str("0 (effect), the loop file's noise_seed (instrumentation)");
            app.add_flag("--no-instrumentation", f->no_instrumentation, "ideal sensors and converters: ignore the loop's [instrumentation]");
            app.add_option("--growth-threshold", f->growth_threshold_per_s, "stable when the growth rate is below this [1/s]");
            app.add_option("--out", f->out, "write the time histories to FILE.csv");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunSimulate(*f);
            };
          }};
}

}  // namespace rths::cli
