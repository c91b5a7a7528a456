// `rths compensator`: a delay compensator from its formula, its Tustin equivalent and where they agree.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/margin_json.hpp"
#include "compensation/compensator.hpp"

namespace rths::cli {

namespace {

constexpr int kNotGiven = std::numeric_limits<int>::min();

struct CompensatorFlags {
  std::string kind, delay, servo, servo_preset, json;
  int delay_steps = kNotGiven;
  double sample_rate_hz = 2000.0, beta = 0.0, gamma = 0.5, w1 = 3.0, w2 = 2.0;
  bool allow_unstable = false;
};

std::string Row(const std::vector<double>& c) {
  std::string out;
  for (double x : c) out += fmt::format(" {:.10g}", x);
  return out;
}

void RunCompensator(const CompensatorFlags& f) {
  compensation::CompensatorOptions o;
  try {
    o.kind = compensation::ParseCompensatorKind(f.kind);
  } catch (const std::invalid_argument&) {
    throw UsageError("--kind = '" + f.kind + "': must be lae, ic, plc (or none)");
  }
  if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
  o.sample_rate_hz = f.sample_rate_hz;
  if (!f.delay.empty() && f.delay_steps != kNotGiven) throw UsageError("--delay and --delay-steps: give one of them, not both");
  if (f.delay_steps != kNotGiven && f.delay_steps < 1)
    throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
  if (f.delay.empty() && f.delay_steps == kNotGiven && o.kind != compensation::CompensatorKind::kNone)
    throw UsageError("--delay-steps N or --delay S (or --delay auto with --servo/--servo-preset) is required");
  if (f.delay_steps != kNotGiven) o.delay_steps = f.delay_steps;
  std::optional<compensation::DelayEstimate> estimate;
  if (f.delay == "auto") {
    const model::ServoModel servo = ParseServo(f.servo, f.servo_preset);
    compensation::DelayEstimateOptions d;
    d.sample_rate_hz = f.sample_rate_hz;
    estimate = compensation::EstimateDelay(servo, d);
    o.delay_s = estimate->delay_s;
  } else if (!f.delay.empty()) {
    o.delay_s = ParseNumber(f.delay, "--delay");
    if (!(o.delay_s > 0.0)) throw UsageError(fmt::format("--delay = {:g} s: must be > 0 (or auto)", o.delay_s));
  } else if (!f.servo.empty() || !f.servo_preset.empty()) {
    throw UsageError("--servo/--servo-preset are only used with --delay auto");
  }
  o.beta = f.beta;
  o.gamma = f.gamma;
  o.w1 = f.w1;
  o.w2 = f.w2;
  o.allow_unstable = f.allow_unstable;
  compensation::Compensator c;
  try {
    c = compensation::MakeCompensator(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--kind ") + f.kind + ": " + e.what());
  }
  nlohmann::json out = CompensatorToJson(c);
  if (estimate) out["inputs"]["delay_estimate"] = {{"delay_s", estimate->delay_s}, {"rule", estimate->rule}};
  if (!c.is_stable()) std::cerr << "warning: the " << f.kind << " compensator is unstable (reported as asked by --allow-unstable)\n";
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json == "-") return;
  std::string text = fmt::format("compensator {} at {:g} Hz, delay {} steps ({:.6g} s){}\n", f.kind, o.sample_rate_hz, o.DelaySteps(),
                                 o.DelayS(), estimate ? " estimated: " + estimate->rule : "");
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
            auto f = std::make_shared<CompensatorFlags>();
            app.add_option("--kind", f->kind, "lae | ic | plc")->required();
            app.add_option("--delay-steps", f->delay_steps, "actuator delay in samples (>= 1)");
            app.add_option("--delay", f->delay, "actuator delay [s], or auto (largest phase delay of --servo/--servo-preset over 0.1-30 Hz)");
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0 (for --delay auto)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 | experimental (for --delay auto)");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--beta", f->beta, "LAE Newmark beta, [0, 0.5]");
            app.add_option("--gamma", f->gamma, "LAE Newmark gamma, [0.5, 1]");
            app.add_option("--w1", f->w1, "PLC weighting W1");
            app.add_option("--w2", f->w2, "PLC weighting W2");
            app.add_flag("--allow-unstable", f->allow_unstable, "report an unstable compensator instead of refusing it");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f] { RunCompensator(*f); };
          }};
}

}  // namespace rths::cli
