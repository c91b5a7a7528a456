#pragma once
/// @file
/// What every `rths` subcommand shares: parsing of servo models, frequency lists and ranges,
/// output of JSON (atomically) and of tables, and the error convention (exit status 2).

#include <array>
#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/loop_description.hpp"
#include "model/servo_model.hpp"
#include "simulation/ground_motion.hpp"

namespace CLI {
class App;
class ParseError;
}

namespace rths::cli {

/// Bad command-line input: the message names the flag, the value and what is accepted.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Parses a finite real number; `what` names the flag in the message.
double ParseNumber(const std::string& text, const std::string& what);
/// Parses "1,5,10" or "START:STOP:COUNT" (COUNT >= 2, linear spacing) into numbers; more than
/// `max_count` numbers are refused, naming the limit.
std::vector<double> ParseList(const std::string& text, const std::string& what, std::size_t max_count = 1000000);
/// Parses a band "LOW:HIGH" in Hz with 0 < LOW < HIGH; `what` names the flag in the message.
std::pair<double, double> ParseBand(const std::string& text, const std::string& what = "--band");
/// The servo model from `--servo a3,a2,a1,a0` or `--servo-preset NAME` (exactly one of them),
/// checked for stability.
model::ServoModel ParseServo(const std::string& servo, const std::string& preset);

/// The rig of the command line, the one input model of every command: `--loop FILE` reads a loop
/// file; `--servo` / `--servo-preset` build the loop model::LoopDescription::FromServo describes
/// (the Eq. 1 family with the Eq. 13 box of half-width 0.10). Exactly one of them.
model::LoopDescription LoopOfFlags(const std::string& servo, const std::string& preset, const std::string& loop);
/// The loop file `path` (model::ReadLoopFile), or the loop an in-process caller handed over under
/// that name (InProcessContext::loops): every subcommand reads `--loop` through this.
model::LoopDescription ReadLoop(const std::string& path);
/// `--uncertainty` given on the command line: the Eq. 13 box's half-width, in (0, 1); refused for
/// a loop whose named parameters set its box.
void ApplyUncertaintyFlag(double uncertainty, model::LoopDescription* loop);
/// `--damping-ratio`, in (0, 1): over the file's value when given, else only where the file has none.
void ApplyDampingRatioFlag(double damping_ratio, bool given, model::LoopDescription* loop);

/// `--pga` and `--ground-motion-scale`: each > 0 and finite, at most one of them given.
void CheckGroundMotionScaleFlags(double pga_m_s2, double scale, bool pga_given, bool scale_given);
/// The record of `--ground-motion PATH` with `--ground-motion-units UNITS` (empty: not given):
/// simulation::ReadGroundMotionFile, a bad unit naming the flag.
simulation::GroundMotion ReadGroundMotionFlag(const std::string& path, const std::string& units);

/// Writes text to `path` with report::WriteFileAtomically (a temporary file and a rename, so that
/// a failure leaves no partial file); "-" writes to stdout. A path an in-process caller asked to
/// keep (InProcessContext::files) is kept in memory instead.
void WriteFileAtomically(const std::string& path, const std::string& text);
/// Writes JSON (indented by 2) to `path` (see WriteFileAtomically). With the top-level flag
/// `rths --reproducible`, every field whose name ends in `_time_s` (wall-clock times) and the
/// `threads` field are left out, so that equal inputs give byte-identical files. In-process,
/// "-" hands the JSON to the caller (InProcessContext::json) instead of stdout.
void WriteJson(const std::string& path, const nlohmann::json& json);

/// One subcommand: its name registers it, `add` declares its flags on the CLI11 subcommand and
/// returns the action to run after parsing.
struct Command {
  std::string name;
  std::function<std::function<void()>(CLI::App&)> add;
};

/// The flag of `flags` nearest to `given` by edit distance when it is a near miss (a third of its
/// letters at most, 3 at most), else empty: the suggestion for a mistyped flag.
std::string NearestFlag(const std::string& given, const std::vector<std::string>& flags);

/// A library message without the names of internal types ("VirtualRthsOptions::ratio = 2" ->
/// "ratio = 2"): what RunMain prints for bad input.
std::string WithoutInternalNames(const std::string& message);

/// One line for stderr: non-printable bytes as '?', line breaks as spaces, at most
/// `max_length` characters.
std::string PrintableLine(const std::string& text, std::size_t max_length = 400);

/// The line RunMain prints after "rths: " for a command line CLI11 refuses (an unknown flag names
/// the nearest one, see NearestFlag); `app` is the program's parsed App.
std::string ParseErrorLine(const CLI::ParseError& e, const CLI::App& app);

/// How RunMain reports an exception of a subcommand: the exit status (2 for bad input, 1 for an
/// internal failure) and the line it prints after "rths: ".
struct FailureReport {
  int status = 1;
  std::string line;
};
FailureReport ReportFailure(const std::exception& e);

/// The program's one-line description (`rths --help`).
inline constexpr const char* kProgramDescription = "rths: robust stability analysis of real-time hybrid simulation";
/// Declares the program's top-level flags (`--reproducible` sets `*reproducible`) and the
/// subcommands `commands` on `app`; returns each subcommand with the action to run when it was
/// parsed. RunMain and RunInProcess set up the same program this way.
std::vector<std::pair<CLI::App*, std::function<void()>>> SetUpProgram(CLI::App& app, const std::vector<Command>& commands,
                                                                      bool* reproducible);

/// Runs the `rths` program: parses argv, runs the chosen subcommand. Returns the exit status:
/// 0 on success, 2 on bad input (one line on stderr), 1 on an internal failure.
int RunMain(int argc, const char* const* argv);

}  // namespace rths::cli
