// `rths compensator`: a delay compensator from its formula, its Tustin equivalent and where they agree.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/command_common.hpp"
#include "cli/commands.hpp"
#include "cli/compensator_flags.hpp"
#include "report/result_json.hpp"
#include "compensation/compensator.hpp"
#include "compensation/loop_compensator.hpp"

namespace rths::cli {

namespace {

struct CompensatorCommandFlags {
  std::string servo, servo_preset, loop, json;
  CompensatorFlags compensator;
  std::set<std::string> given;  // the flags given on the command line (they override the loop file)
};

// --loop: the loop file's [compensator] table with --kind as its kind and the flags given over its
// keys, built for the loop's actuator (its estimated delay when none is given), as every command
// that takes a loop builds it (compensation::MakeLoopCompensator).
ResolvedCompensator LoopCompensatorOfFlags(const CompensatorCommandFlags& f) {
  model::LoopDescription loop = ReadLoop(f.loop);
  const CompensatorFlags& flags = f.compensator;
  if (flags.kind != "custom") CompensatorSettingsOf(flags);  // the flags' own checks, naming them
  ApplyCompensatorFlags(flags, f.given, &loop.compensator);
  if (f.given.count("--allow-unstable")) loop.compensator.allow_unstable = flags.allow_unstable;
  try {
    compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop, flags.kind);
    return {std::move(built.choice), std::move(built.compensator)};
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("--loop {} --kind {}: {}", f.loop, flags.kind, e.what()));
  }
}

std::string Row(const std::vector<double>& c) {
  std::string out;
  for (double x : c) out += fmt::format(" {:.10g}", x);
  return out;
}

void RunCompensator(const CompensatorCommandFlags& f) {
  const CompensatorFlags& flags = f.compensator;
  if (!f.loop.empty() && (!f.servo.empty() || !f.servo_preset.empty()))
    throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
  if (flags.kind == "custom" && f.loop.empty())
    throw UsageError("--kind custom is a loop file's own C(z): give --loop FILE with [compensator] kind = \"custom\"");
  std::optional<model::ServoModel> servo;
  if (!f.servo.empty() || !f.servo_preset.empty()) servo = ParseServo(f.servo, f.servo_preset);
  if (!servo && f.loop.empty() && flags.delay_steps == CompensatorFlags::kNotGiven && (flags.delay.empty() || flags.delay == "auto") &&
      flags.kind != "none")
    throw UsageError("--delay-steps N or --delay S is required without --servo/--servo-preset/--loop (whose estimated delay is the default)");
  const ResolvedCompensator resolved = f.loop.empty() ? ResolveCompensator(flags, servo ? &*servo : nullptr) : LoopCompensatorOfFlags(f);
  const compensation::Compensator& c = resolved.compensator;
  const compensation::CompensatorOptions& o = c.options();
  const std::optional<compensation::DelayEstimate>& estimate = resolved.choice.estimate;
  const nlohmann::json out = report::ChosenCompensatorJson(resolved.choice, c);
  if (!c.is_stable()) std::cerr << "warning: the " << flags.kind << " compensator is unstable (reported as asked by --allow-unstable)\n";
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json == "-") return;
  std::string text = fmt::format("compensator {} (tau = {:.6g} s at {:g} Hz)\n", resolved.choice.Describe(), o.DelayS(), o.sample_rate_hz);
  if (estimate) text += "  delay estimate: " + estimate->rule + "\n";
  text += fmt::format("  C(z) num (z^n..z^0):{}\n  C(z) den           :{}\n", Row(c.discrete().num().Descending()),
                      Row(c.discrete().den().Descending()));
  text += fmt::format("  C(s) num (s^n..s^0):{}\n  C(s) den           :{}\n", Row(c.continuous().num().Descending()),
                      Row(c.continuous().den().Descending()));
  text += fmt::format("  DC gain {:.12g}; {}; Tustin agrees within 1 dB / 5 deg below {:.1f} Hz\n", c.dc_gain(),
                      c.is_stable() ? "stable" : "UNSTABLE", c.agreement_limit_hz());
  text += "  formula: " + c.latex() + "\n  here:    " + c.latex_numeric() + "\n";
  std::cout << text;
}

}  // namespace

Command CompensatorCommand() {
  return {"compensator", [](CLI::App& app) -> std::function<void()> {
            app.description("A delay compensator (LAE Table 2, IC Eq. 18, PLC Eq. 19): C(z), its Tustin C(s), agreement limit");
            auto f = std::make_shared<CompensatorCommandFlags>();
            f->compensator.kind_flag = "--kind";
            app.add_option("--kind", f->compensator.kind, "lae | ic | plc (custom: the --loop file's own C(z))")->required();
            AddCompensatorFlags(app, f->compensator, /*with_kind=*/false);
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0 (its estimated delay is the default)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 | experimental (its estimated delay is the default)");
            app.add_option("--loop", f->loop, "loop file (TOML): its actuator's estimated delay and its [compensator] keys; flags override them");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              for (const CLI::Option* o : app.get_options())
                if (o->count() > 0) f->given.insert(o->get_name());
              RunCompensator(*f);
            };
          }};
}

}  // namespace rths::cli
