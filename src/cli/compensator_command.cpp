// `rths compensator`: a delay compensator from its formula, its Tustin equivalent and where they agree.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/compensator_flags.hpp"
#include "report/result_json.hpp"
#include "compensation/compensator.hpp"

namespace rths::cli {

namespace {

struct CompensatorCommandFlags {
  std::string servo, servo_preset, json;
  CompensatorFlags compensator;
};

std::string Row(const std::vector<double>& c) {
  std::string out;
  for (double x : c) out += fmt::format(" {:.10g}", x);
  return out;
}

void RunCompensator(const CompensatorCommandFlags& f) {
  std::optional<model::ServoModel> servo;
  if (!f.servo.empty() || !f.servo_preset.empty()) servo = ParseServo(f.servo, f.servo_preset);
  const CompensatorFlags& flags = f.compensator;
  if (!servo && flags.delay_steps == CompensatorFlags::kNotGiven && (flags.delay.empty() || flags.delay == "auto") &&
      flags.kind != "none")
    throw UsageError("--delay-steps N or --delay S is required without --servo/--servo-preset (whose estimated delay is the default)");
  const ResolvedCompensator resolved = ResolveCompensator(flags, servo ? &*servo : nullptr);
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
            app.add_option("--kind", f->compensator.kind, "lae | ic | plc")->required();
            AddCompensatorFlags(app, f->compensator, /*with_kind=*/false);
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0 (its estimated delay is the default)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 | experimental (its estimated delay is the default)");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f] { RunCompensator(*f); };
          }};
}

}  // namespace rths::cli
