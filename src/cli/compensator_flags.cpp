#include "cli/compensator_flags.hpp"

#include <cmath>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/command_common.hpp"

namespace rths::cli {

void AddCompensatorFlags(CLI::App& app, CompensatorFlags& f, bool with_kind) {
  if (with_kind) app.add_option("--compensator", f.kind, "none | lae | ic | plc (its Tustin equivalent in the loop)")->capture_default_str();
  app.add_option("--delay-steps", f.delay_steps, "compensator delay [samples], >= 1")
      ->default_str("the estimated delay of the servo, rounded to samples");
  app.add_option("--delay", f.delay, "compensator delay [s], or auto: the servo's largest phase delay over 0.1-30 Hz, unrounded");
  app.add_option("--sample-rate", f.sample_rate_hz, "controller sample rate [Hz]")->capture_default_str();
  app.add_option("--beta", f.beta, "LAE Newmark beta (Table 2), [0, 0.5]")->capture_default_str();
  app.add_option("--gamma", f.gamma, "LAE Newmark gamma (Table 2), [0.5, 1]")->capture_default_str();
  app.add_option("--w1", f.w1, "PLC weighting W1 (Eq. 19)")->capture_default_str();
  app.add_option("--w2", f.w2, "PLC weighting W2 (Eq. 19)")->capture_default_str();
  app.add_flag("--allow-unstable", f.allow_unstable, "build an unstable PLC anyway (its loop is then unstable at every ratio)");
}

compensation::CompensatorSettings CompensatorSettingsOf(const CompensatorFlags& f) {
  compensation::CompensatorSettings s;
  try {
    s.kind = compensation::ParseCompensatorKind(f.kind);
  } catch (const std::invalid_argument&) {
    throw UsageError(fmt::format("{} = '{}': must be none, lae, ic or plc", f.kind_flag, f.kind));
  }
  s.numerator_z = f.numerator_z;
  s.denominator_z = f.denominator_z;
  if (s.kind == compensation::CompensatorKind::kCustom && f.numerator_z.empty())
    throw UsageError(fmt::format("{} = custom: give a custom C(z) in a loop file; here none, lae, ic or plc", f.kind_flag));
  if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
  s.sample_rate_hz = f.sample_rate_hz;
  if (!f.delay.empty() && f.delay_steps != CompensatorFlags::kNotGiven)
    throw UsageError("--delay and --delay-steps: give one of them, not both");
  if (f.delay_steps != CompensatorFlags::kNotGiven) {
    if (f.delay_steps < 1) throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
    s.delay_steps = f.delay_steps;
  }
  if (f.delay == "auto") {
    s.estimate_exact = true;
  } else if (!f.delay.empty()) {
    const double d = ParseNumber(f.delay, "--delay");
    if (!(d > 0.0)) throw UsageError(fmt::format("--delay = {:g} s: must be > 0 (or auto)", d));
    s.delay_s = d;
  }
  if (!(f.beta >= 0.0 && f.beta <= 0.5)) throw UsageError(fmt::format("--beta = {:g}: must be in [0, 0.5] (Newmark beta of Table 2)", f.beta));
  if (!(f.gamma >= 0.5 && f.gamma <= 1.0))
    throw UsageError(fmt::format("--gamma = {:g}: must be in [0.5, 1] (Newmark gamma of Table 2)", f.gamma));
  if (!std::isfinite(f.w1)) throw UsageError(fmt::format("--w1 = {:g}: must be finite", f.w1));
  if (!std::isfinite(f.w2)) throw UsageError(fmt::format("--w2 = {:g}: must be finite", f.w2));
  s.beta = f.beta;
  s.gamma = f.gamma;
  s.w1 = f.w1;
  s.w2 = f.w2;
  s.allow_unstable = f.allow_unstable;
  return s;
}

ResolvedCompensator ResolveCompensator(const CompensatorFlags& f, const model::ServoModel* servo) {
  const compensation::CompensatorSettings s = CompensatorSettingsOf(f);
  try {
    ResolvedCompensator r{servo ? compensation::CompensatorOptionsFor(*servo, s) : compensation::CompensatorOptionsFor(s), {}};
    r.compensator = compensation::MakeCompensator(r.choice.options);
    return r;
  } catch (const UsageError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("{} {}: {}", f.kind_flag, f.kind, e.what()));
  }
}

void ApplyCompensatorFlags(const CompensatorFlags& cf, const std::set<std::string>& flags, model::CompensatorDescription* c) {
  auto given = [&](const char* flag) { return flags.count(flag) > 0; };
  if (given("--compensator")) c->kind = cf.kind;
  if (given("--delay-steps") || given("--delay")) {
    c->delay_steps.reset();
    c->delay_s.reset();
    c->delay_auto = false;
  }
  if (given("--delay-steps")) c->delay_steps = cf.delay_steps;
  if (given("--delay")) {
    if (cf.delay == "auto") c->delay_auto = true;
    else c->delay_s = ParseNumber(cf.delay, "--delay");
  }
  if (given("--sample-rate")) c->sample_rate_hz = cf.sample_rate_hz;
  if (given("--beta")) c->beta = cf.beta;
  if (given("--gamma")) c->gamma = cf.gamma;
  if (given("--w1")) c->w1 = cf.w1;
  if (given("--w2")) c->w2 = cf.w2;
}

}  // namespace rths::cli
