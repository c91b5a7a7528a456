// `rths simulate`: a virtual RTHS in the time domain: the discrete loop at the controller
// rate under a ground motion, with a stability verdict and the time histories.

#include <cmath>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/compensator_flags.hpp"
#include "compensation/compensator.hpp"
#include "simulation/virtual_rths.hpp"
#include <set>
#include "report/result_json.hpp"
#include "compensation/loop_compensator.hpp"
#include "model/loop_file.hpp"
#include "simulation/loop_virtual_rths.hpp"
#include "stability/loop_sampled_data.hpp"

namespace rths::cli {

namespace {

struct SimulateFlags {
  std::string servo, servo_preset, true_servo, term = "stiffness", ground_motion, scheme = "central_difference";
  std::string json, out;
  std::vector<std::string> effects;
  double fn_hz = std::nan(""), ratio = std::nan(""), pga_m_s2 = std::nan(""), damping_ratio = 0.02;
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
  if (!std::isnan(f.pga_m_s2) && !(std::isfinite(f.pga_m_s2) && f.pga_m_s2 > 0.0))
    throw UsageError(fmt::format("--pga = {:g} m/s^2: must be > 0", f.pga_m_s2));
  if (f.ground_motion.empty()) throw UsageError("--ground-motion is required: a PEER .AT2 file");
}

simulation::GroundMotion PrepareExcitation(const SimulateFlags& f, double sample_rate_hz, simulation::GroundMotion* raw) {
  *raw = simulation::ReadAt2File(f.ground_motion);
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = f.pga_m_s2;
  go.sample_rate_hz = sample_rate_hz;
  go.pad_s = f.pad_s;
  return simulation::PrepareGroundMotion(*raw, go);
}

// `--loop FILE`: the virtual RTHS of any loop (any actuator and delay, MDOF, custom C(z)) with the
// file's [sampled_data] conventions; flags given on the command line override the file.
void RunSimulateOfLoop(const SimulateFlags& f) {
  auto given = [&](const char* flag) { return f.given.count(flag) > 0; };
  if (!f.servo.empty() || !f.servo_preset.empty())
    throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
  for (const char* flag : {"--true-servo", "--effect"})
    if (given(flag)) throw UsageError(std::string(flag) + ": not available with --loop (the loop file's actuator is the true actuator)");
  model::LoopDescription loop = model::ReadLoopFile(f.loop);
  ApplyCompensatorFlags(f.compensator, f.given, &loop.compensator);
  if (given("--damping-ratio") || !loop.damping_ratio) loop.damping_ratio = f.damping_ratio;
  if (!(*loop.damping_ratio > 0.0 && *loop.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", *loop.damping_ratio));
  CheckExcitationFlags(f);
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const compensation::Compensator& compensator = built.compensator;
  const std::optional<compensation::DelayEstimate>& estimate = built.choice.estimate;
  const bool compensated = built.compensated();
  const std::optional<lti::TransferFunction> discrete =
      compensated ? std::optional<lti::TransferFunction>(compensator.discrete()) : std::nullopt;
  const double rate = loop.compensator.sample_rate_hz;
  simulation::LoopVirtualRthsOptions o;
  o.sample_rate_hz = rate;
  o.conventions = loop.sampled_data;
  o.verdict.growth_threshold_per_s = f.growth_threshold_per_s;
  try {
    o.scheme = model::ParseIntegrationScheme(f.scheme);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--scheme: ") + e.what());
  }
  o.keep_histories = !f.out.empty();
  nlohmann::json inputs = {{"loop", loop.source},
                           {"mdof", loop.is_mdof()},
                           {"delay_s", loop.actuator.delay_s},
                           {"ground_motion", f.ground_motion},
                           {"pad_s", f.pad_s},
                           {"sample_rate_hz", rate},
                           {"scheme", model::to_string(o.scheme)},
                           {"compensator", compensation::to_string(compensator.kind())},
                           {"computation_delay_steps", loop.sampled_data.computation_delay_steps},
                           {"specimen_force", loop.sampled_data.specimen_force},
                           {"growth_threshold_per_s", f.growth_threshold_per_s}};
  simulation::GroundMotion raw;
  std::optional<simulation::LoopVirtualRths> rths;
  double scale = 0.0;
  std::string header;
  const lti::TransferFunction actuator = loop.ActuatorAt();
  if (loop.is_mdof()) {
    if (given("--fn") || given("--ratio") || given("--term"))
      throw UsageError("--fn/--ratio/--term: an MDOF loop (" + loop.source + ") takes --scale, the specimen scale lambda");
    if (!(std::isfinite(f.scale) && f.scale >= 0.0)) throw UsageError(fmt::format("--scale = {:g}: must be >= 0", f.scale));
    scale = f.scale;
    const simulation::GroundMotion excitation = PrepareExcitation(f, rate, &raw);
    try {
      rths.emplace(actuator, loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), discrete, excitation, o);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(loop.source + ": " + e.what());
    }
    inputs["scale"] = scale;
    header = fmt::format("MDOF loop {} ({} DOF), specimen scale {:g}", loop.source, loop.mdof->dofs(), scale);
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
    if (std::isnan(f.ratio)) throw UsageError("--ratio is required: the specimen ratio p in [0, 1]");
    // The numerical substructure keeps (1 - p) of the structure: p = 1 leaves nothing to integrate.
    if (!(f.ratio >= 0.0 && f.ratio < 1.0))
      throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1) (the numerical substructure keeps 1 - p of the structure)", f.ratio));
    scale = f.ratio;
    const model::Structure structure{f.fn_hz, *loop.damping_ratio};
    const simulation::GroundMotion excitation = PrepareExcitation(f, rate, &raw);
    try {
      rths.emplace(actuator, loop.actuator.delay_s, structure, term, discrete, excitation, o);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(loop.source + ": " + e.what());
    }
    inputs["term"] = model::to_string(term);
    inputs["fn_hz"] = f.fn_hz;
    inputs["damping_ratio"] = *loop.damping_ratio;
    inputs["ratio"] = f.ratio;
    header = fmt::format("SDOF loop {}, {} term, fn = {:g} Hz, xi = {:g}, ratio {:g}", loop.source, model::to_string(term), f.fn_hz,
                         *loop.damping_ratio, f.ratio);
  }
  const simulation::LoopVirtualRthsSummary s = rths->Run(scale);
  nlohmann::json out = {{"command", "simulate"}, {"inputs", inputs}};
  if (compensated) {
    out["compensator"] = report::CompensatorJson(compensator);
    if (estimate) out["compensator"]["delay_estimate"] = {{"delay_s", estimate->delay_s}, {"rule", estimate->rule}};
  }
  out.update(report::LoopVirtualRthsJson(s));
  if (!f.out.empty()) out["histories_csv"] = f.out;
  if (!f.out.empty()) WriteFileAtomically(f.out, s.HistoriesCsv());
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") {
    std::cout << header << ", compensator " << compensation::to_string(compensator.kind())
              << (compensated ? " (" + built.choice.Describe() + ")" : std::string())
              << fmt::format(", transport delay {:g} s\n", loop.actuator.delay_s);
    std::cout << fmt::format("ground motion {} ({} points at {:g} s), padded {:g} s\n", f.ground_motion, raw.size(), raw.time_step_s, f.pad_s);
    std::cout << s.FullReport();
    if (!f.out.empty()) std::cout << "  histories:      " << f.out << "\n";
  }
}


// Checks the flags that need no model; returns the specimen term.
model::SpecimenTerm CheckFlags(const SimulateFlags& f) {
  model::SpecimenTerm term;
  try {
    term = model::ParseSpecimenTerm(f.term);
  } catch (const std::invalid_argument&) {
    throw UsageError("--term = '" + f.term + "': must be stiffness, mass or damping");
  }
  if (std::isnan(f.fn_hz)) throw UsageError("--fn is required: the natural frequency of the whole structure [Hz]");
  if (!(std::isfinite(f.fn_hz) && f.fn_hz > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: must be > 0", f.fn_hz));
  if (std::isnan(f.ratio)) throw UsageError("--ratio is required: the specimen ratio p in [0, 1)");
  // The numerical substructure keeps (1 - p) of the structure: p = 1 leaves nothing to integrate.
  if (!(f.ratio >= 0.0 && f.ratio < 1.0))
    throw UsageError(fmt::format("--ratio = {:g}: must be in [0, 1) (the numerical substructure keeps 1 - p of the structure)", f.ratio));
  if (!(f.damping_ratio > 0.0 && f.damping_ratio < 1.0))
    throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", f.damping_ratio));
  if (!(std::isfinite(f.compensator.sample_rate_hz) && f.compensator.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be > 0", f.compensator.sample_rate_hz));
  if (!(std::isfinite(f.pad_s) && f.pad_s >= 0.0)) throw UsageError(fmt::format("--pad = {:g} s: must be >= 0", f.pad_s));
  if (!std::isnan(f.pga_m_s2) && !(std::isfinite(f.pga_m_s2) && f.pga_m_s2 > 0.0))
    throw UsageError(fmt::format("--pga = {:g} m/s^2: must be > 0", f.pga_m_s2));
  if (f.ground_motion.empty()) throw UsageError("--ground-motion is required: a PEER .AT2 file");
  return term;
}

// The virtual RTHS options of the flags, with the compensator through the shared path.
simulation::VirtualRthsOptions OptionsOf(const SimulateFlags& f, model::SpecimenTerm term, const ResolvedCompensator& resolved) {
  simulation::VirtualRthsOptions o;
  o.structure = {f.fn_hz, f.damping_ratio};
  o.term = term;
  o.ratio = f.ratio;
  o.sample_rate_hz = f.compensator.sample_rate_hz;
  o.noise_seed = f.noise_seed;
  o.verdict.growth_threshold_per_s = f.growth_threshold_per_s;
  try {
    o.scheme = model::ParseIntegrationScheme(f.scheme);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--scheme: ") + e.what());
  }
  o.compensator = resolved.choice.options;
  if (!f.true_servo.empty()) {
    const std::vector<double> a = ParseList(f.true_servo, "--true-servo");
    if (a.size() != 4)
      throw UsageError(fmt::format("--true-servo = '{}': must be four coefficients a3,a2,a1,a0 (Eq. 1)", f.true_servo));
    o.true_servo = model::ServoModel(a[0], a[1], a[2], a[3], "--true-servo");
    o.true_servo->RequireStable("--true-servo");
  }
  for (const auto& spec : f.effects) {
    try {
      o.effects.push_back(model::ActuatorEffect::Parse(spec));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--effect: ") + e.what());
    }
  }
  return o;
}

// The documented JSON of one run.
nlohmann::json SimulateJson(const SimulateFlags& f, const model::ServoModel& servo, const simulation::GroundMotion& raw,
                            const simulation::GroundMotion& excitation, const simulation::VirtualRths& rths,
                            const ResolvedCompensator& resolved, const simulation::VirtualRthsSummary& s) {
  const simulation::VirtualRthsOptions& o = rths.options();
  const model::SpecimenTerm term = o.term;
  const bool compensated = o.compensator.kind != compensation::CompensatorKind::kNone;
  nlohmann::json effects = nlohmann::json::array();
  for (const auto& e : o.effects) effects.push_back(e.ToString());
  nlohmann::json out = {{"command", "simulate"}};
  out["inputs"] = {{"servo", ServoJson(servo)},
                   {"servo_preset", f.servo_preset},
                   {"true_servo", ServoJson(rths.true_servo())},
                   {"effects", effects},
                   {"noise_seed", f.noise_seed},
                   {"term", model::to_string(term)},
                   {"fn_hz", f.fn_hz},
                   {"damping_ratio", f.damping_ratio},
                   {"ratio", f.ratio},
                   {"ground_motion", f.ground_motion},
                   {"record_pga_m_s2", raw.PeakAcceleration()},
                   {"record_time_step_s", raw.time_step_s},
                   {"record_points", raw.size()},
                   {"pga_m_s2", excitation.PeakAcceleration()},
                   {"pad_s", f.pad_s},
                   {"sample_rate_hz", f.compensator.sample_rate_hz},
                   {"scheme", model::to_string(o.scheme)},
                   {"compensator", compensation::to_string(o.compensator.kind)},
                   {"delay_steps", compensated ? nlohmann::json(o.compensator.DelaySteps()) : nlohmann::json(nullptr)},
                   {"delay_s", compensated ? nlohmann::json(o.compensator.DelayS()) : nlohmann::json(nullptr)},
                   {"delay_source", compensation::to_string(resolved.choice.source)},
                   {"growth_threshold_per_s", f.growth_threshold_per_s}};
  out["stable"] = s.stable;
  out["growth_rate_per_s"] = s.growth_rate_per_s;
  out["growth_rate_std_error_per_s"] = s.verdict.growth_rate_std_error_per_s;
  out["verdict_status"] = simulation::to_string(s.verdict.status);
  out["verdict"] = s.verdict.message;
  out["tail_start_s"] = s.verdict.tail_start_s;
  out["tail_end_s"] = s.verdict.tail_end_s;
  out["oscillation_frequency_hz"] = s.verdict.oscillation_frequency_hz;
  out["status"] = simulation::to_string(s.status);
  out["diverged_at_s"] = s.status == simulation::VirtualRthsStatus::kDiverged ? nlohmann::json(s.divergence_time_s)
                                                                                 : nlohmann::json(nullptr);
  out["length_unit"] = "m";
  out["peak_desired"] = s.peak_desired;
  out["peak_achieved"] = s.peak_achieved;
  out["peak_reference"] = s.peak_reference;
  out["tracking_nrmse"] = s.tracking_nrmse;
  out["tracking_peak_error"] = s.tracking_peak_error;
  out["reference_nrmse"] = s.reference_nrmse;
  out["steps"] = s.steps;
  out["steps_requested"] = s.steps_requested;
  out["excitation_end_s"] = s.excitation_end_s;
  out["elapsed_time_s"] = s.elapsed_s;
  return out;
}

void RunSimulate(const SimulateFlags& f) {
  if (!f.loop.empty()) {
    RunSimulateOfLoop(f);
    return;
  }
  if (f.given.count("--scale")) throw UsageError("--scale: only with --loop (an MDOF loop's specimen scale)");
  const model::ServoModel servo = ParseServo(f.servo, f.servo_preset);
  const model::SpecimenTerm term = CheckFlags(f);
  const ResolvedCompensator resolved = ResolveCompensator(f.compensator, &servo);
  const simulation::VirtualRthsOptions o = OptionsOf(f, term, resolved);

  const simulation::GroundMotion raw = simulation::ReadAt2File(f.ground_motion);
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = f.pga_m_s2;
  go.sample_rate_hz = f.compensator.sample_rate_hz;
  go.pad_s = f.pad_s;
  const simulation::GroundMotion excitation = simulation::PrepareGroundMotion(raw, go);
  const simulation::VirtualRths rths(servo, excitation, o);
  const simulation::VirtualRthsSummary s = rths.Run();

  nlohmann::json out = SimulateJson(f, servo, raw, excitation, rths, resolved, s);
  if (!f.out.empty()) out["histories_csv"] = f.out;

  if (!f.out.empty()) WriteFileAtomically(f.out, s.HistoriesCsv());
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") {
    std::cout << fmt::format("{} term, fn = {:g} Hz, xi = {:g}, servo {}, compensator {}, scheme {}\n",
                             model::to_string(term), f.fn_hz, f.damping_ratio,
                             f.servo_preset.empty() ? std::string("--servo") : f.servo_preset,
                             resolved.choice.Describe(),
                             model::to_string(o.scheme));
    std::cout << fmt::format("ground motion {} ({} points at {:g} s), PGA {:.4g} m/s^2, padded {:g} s\n", f.ground_motion,
                             raw.size(), raw.time_step_s, excitation.PeakAcceleration(), f.pad_s);
    if (!o.effects.empty()) std::cout << "true actuator effects: " << out["inputs"]["effects"].dump() << "\n";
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
            app.add_option("--ground-motion", f->ground_motion, "PEER NGA .AT2 record (units of g)");
            app.add_option("--pga", f->pga_m_s2, "scale the record to this peak ground acceleration [m/s^2]")
                ->default_str("the record's own PGA");
            app.add_option("--pad", f->pad_s, "seconds of zeros after the record for the free-vibration verdict");
            app.add_option("--scheme", f->scheme, "central_difference (explicit) | newmark_average (implicit)");
            AddCompensatorFlags(app, f->compensator);
            app.add_option("--true-servo", f->true_servo, "the true actuator's a3,a2,a1,a0 (parametric perturbation)");
            app.add_option("--effect", f->effects, "true-actuator effect NAME:PARAM=VALUE,... (repeatable)");
            app.add_option("--noise-seed", f->noise_seed, "seed of the noise effect");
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
