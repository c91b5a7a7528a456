#pragma once
/// @file
/// The compensator flags every subcommand shares (--compensator, --delay-steps, --delay,
/// --sample-rate, --beta, --gamma, --w1, --w2, --allow-unstable) and their one path to a
/// compensator through compensation::CompensatorOptionsFor.

#include <limits>
#include <set>
#include <string>
#include <vector>

#include "compensation/compensator.hpp"
#include "compensation/compensator_settings.hpp"
#include "model/loop_description.hpp"
#include "model/servo_model.hpp"

namespace CLI {
class App;
}

namespace rths::cli {

/// The compensator flags as given on the command line.
struct CompensatorFlags {
  static constexpr int kNotGiven = std::numeric_limits<int>::min();
  std::string kind_flag = "--compensator";  // the flag that names the kind (`rths compensator` calls it --kind)
  std::string kind = "none";
  std::string delay;            // seconds, or auto; empty when not given
  int delay_steps = kNotGiven;  // samples; kNotGiven when not given
  double sample_rate_hz = 2000.0, beta = 0.0, gamma = 0.5, w1 = 3.0, w2 = 2.0;
  bool allow_unstable = false;
  std::vector<double> numerator_z, denominator_z;  // custom: a loop file's C(z), descending powers of z
};

/// Declares the flags on `app` (the kind flag only when `with_kind`), with their defaults in --help.
void AddCompensatorFlags(CLI::App& app, CompensatorFlags& flags, bool with_kind = true);

/// The settings the flags ask for; throws UsageError naming the flag for a malformed value.
compensation::CompensatorSettings CompensatorSettingsOf(const CompensatorFlags& flags);

/// The compensator the flags ask for with this servo (its estimated delay when none is given),
/// and how its delay was chosen. `servo` may be null when the delay must be given.
struct ResolvedCompensator {
  compensation::CompensatorChoice choice;
  compensation::Compensator compensator;
  bool compensated() const { return compensator.kind() != compensation::CompensatorKind::kNone; }
};
ResolvedCompensator ResolveCompensator(const CompensatorFlags& flags, const model::ServoModel* servo);

/// The flags named in `given` (a flag given on the command line) override the loop file's
/// `[compensator]` settings; the others leave them as the file has them.
void ApplyCompensatorFlags(const CompensatorFlags& flags, const std::set<std::string>& given, model::CompensatorDescription* loop);

}  // namespace rths::cli
