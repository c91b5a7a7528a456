#include "cli/command_common.hpp"
#include "cli/commands.hpp"
#include "cli/in_process.hpp"
#include "model/loop_file.hpp"
#include "stability/engine_choice.hpp"
#include "report/atomic_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

namespace rths::cli {

double ParseNumber(const std::string& text, const std::string& what) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (text.empty() || end == begin || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw UsageError(fmt::format("{} = '{}': must be a finite number", what, text));
  return v;
}

std::vector<double> ParseList(const std::string& text, const std::string& what, std::size_t max_count) {
  if (text.empty()) throw UsageError(what + " is empty: give a list '1,5,10' or a range 'START:STOP:COUNT'");
  std::vector<double> out;
  if (text.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream in(text);
    for (std::string p; std::getline(in, p, ':');) parts.push_back(p);
    if (parts.size() != 3 || text.back() == ':')
      throw UsageError(fmt::format("{} = '{}': a range must be START:STOP:COUNT", what, text));
    const double start = ParseNumber(parts[0], what + " START");
    const double stop = ParseNumber(parts[1], what + " STOP");
    const double count = ParseNumber(parts[2], what + " COUNT");
    if (count < 2 || count != std::floor(count))
      throw UsageError(fmt::format("{} = '{}': COUNT must be a whole number >= 2", what, text));
    if (count > static_cast<double>(max_count))
      throw UsageError(fmt::format("{} = '{}': {:g} points is more than the limit of {}", what, text, count, max_count));
    if (!(stop > start)) throw UsageError(fmt::format("{} = '{}': STOP must be greater than START", what, text));
    if (!std::isfinite(stop - start)) throw UsageError(fmt::format("{} = '{}': the range is too wide to represent", what, text));
    const int n = static_cast<int>(count);
    for (int i = 0; i < n; ++i) out.push_back(start + (stop - start) * i / (n - 1));
    return out;
  }
  std::stringstream in(text);
  for (std::string p; std::getline(in, p, ',');) out.push_back(ParseNumber(p, what + " item"));
  if (text.back() == ',') throw UsageError(fmt::format("{} = '{}': trailing comma", what, text));
  if (out.size() > max_count)
    throw UsageError(fmt::format("{}: {} values is more than the limit of {}", what, out.size(), max_count));
  return out;
}

std::pair<double, double> ParseBand(const std::string& text, const std::string& what) {
  const auto colon = text.find(':');
  if (colon == std::string::npos || text.find(':', colon + 1) != std::string::npos)
    throw UsageError(what + " = '" + text + "': must be LOW:HIGH in Hz, e.g. 0.1:100");
  const double lo = ParseNumber(text.substr(0, colon), what);
  const double hi = ParseNumber(text.substr(colon + 1), what);
  if (!(lo > 0.0 && hi > lo))
    throw UsageError(fmt::format("{} = {:g}:{:g} Hz: must satisfy 0 < LOW < HIGH (an empty or inverted band)", what, lo, hi));
  return {lo, hi};
}

model::ServoModel ParseServo(const std::string& servo, const std::string& preset) {
  if (!servo.empty() && !preset.empty()) throw UsageError("--servo and --servo-preset: give one of them, not both");
  if (servo.empty() && preset.empty()) throw UsageError("no servo model: give --servo a3,a2,a1,a0 or --servo-preset tang2018|experimental");
  if (!preset.empty()) {
    try {
      return model::ServoModel::Preset(preset);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--servo-preset: ") + e.what());
    }
  }
  const std::vector<double> a = ParseList(servo, "--servo");
  if (a.size() != 4) throw UsageError(fmt::format("--servo = '{}': must be four coefficients a3,a2,a1,a0 (Eq. 1)", servo));
  model::ServoModel m = model::ServoModel(a[0], a[1], a[2], a[3], "--servo");
  m.RequireStable("--servo");
  return m;
}

model::LoopDescription LoopOfFlags(const std::string& servo, const std::string& preset, const std::string& loop) {
  if (loop.empty() && servo.empty() && preset.empty())
    throw UsageError("no rig: give --loop FILE, --servo a3,a2,a1,a0 or --servo-preset tang2018|experimental");
  if (loop.empty()) return model::LoopDescription::FromServo(ParseServo(servo, preset), 0.10, preset);
  if (!servo.empty() || !preset.empty()) throw UsageError("--loop and --servo/--servo-preset: give one description of the actuator, not both");
  return ReadLoop(loop);
}

model::LoopDescription ReadLoop(const std::string& path) {
  if (const InProcessContext* context = CurrentInProcessContext()) {
    const auto it = context->loops.find(path);
    if (it != context->loops.end()) return *it->second;
  }
  return model::ReadLoopFile(path);
}

void ApplyUncertaintyFlag(double uncertainty, model::LoopDescription* loop) {
  if (!(uncertainty > 0.0 && uncertainty < 1.0)) throw UsageError(fmt::format("--uncertainty = {:g}: must be in (0, 1)", uncertainty));
  if (!loop->UncertainParameters().empty())
    throw UsageError("--uncertainty: the loop file's named parameters set its box; --uncertainty is the Eq. 13 box of a preset or "
                     "coefficient actuator");
  loop->relative_uncertainty = uncertainty;
}

void ApplyDampingRatioFlag(double damping_ratio, bool given, model::LoopDescription* loop) {
  if (!given && loop->damping_ratio) return;
  if (!(damping_ratio > 0.0 && damping_ratio < 1.0)) throw UsageError(fmt::format("--damping-ratio = {:g}: must be in (0, 1)", damping_ratio));
  loop->damping_ratio = damping_ratio;
}

void CheckGroundMotionScaleFlags(double pga_m_s2, double scale, bool pga_given, bool scale_given) {
  if (pga_given && !(std::isfinite(pga_m_s2) && pga_m_s2 > 0.0)) throw UsageError(fmt::format("--pga = {:g} m/s^2: must be > 0", pga_m_s2));
  if (scale_given && !(std::isfinite(scale) && scale > 0.0))
    throw UsageError(fmt::format("--ground-motion-scale = {:g}: must be finite and > 0", scale));
  if (pga_given && scale_given)
    throw UsageError("--ground-motion-scale and --pga both scale the record: give one of them (a factor, or the PGA to scale to)");
}

simulation::GroundMotion ReadGroundMotionFlag(const std::string& path, const std::string& units) {
  std::optional<simulation::AccelerationUnit> unit;
  if (!units.empty()) {
    try {
      unit = simulation::ParseAccelerationUnit(units, "--ground-motion-units");
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  return simulation::ReadGroundMotionFile(path, unit, "--ground-motion-units");
}

void WriteFileAtomically(const std::string& path, const std::string& text) {
  if (InProcessContext* context = CurrentInProcessContext()) {
    const auto it = context->files.find(path);
    if (it != context->files.end()) {
      it->second = text;
      return;
    }
  }
  if (path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  try {
    report::WriteFileAtomically(path, text);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

namespace {
bool& OmitTimings() {
  static bool omit = false;
  return omit;
}

void RemoveTimings(nlohmann::json& j) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      const std::string& key = it.key();
      if ((key.size() >= 7 && key.compare(key.size() - 7, 7, "_time_s") == 0) || key == "threads") {
        it = j.erase(it);
      } else {
        RemoveTimings(*it);
        ++it;
      }
    }
  } else if (j.is_array()) {
    for (auto& x : j) RemoveTimings(x);
  }
}
}  // namespace

void WriteJson(const std::string& path, const nlohmann::json& json) {
  if (InProcessContext* context = CurrentInProcessContext(); context && path == "-") {
    context->json = json;
    return;
  }
  if (!OmitTimings()) {
    WriteFileAtomically(path, json.dump(2) + "\n");
    return;
  }
  nlohmann::json copy = json;
  RemoveTimings(copy);
  WriteFileAtomically(path, copy.dump(2) + "\n");
}

std::string WithoutInternalNames(const std::string& message) {
  // Library messages name their option structs ("VirtualRthsOptions::sample_rate_hz = ..."), which
  // mean nothing to a user of the command line: keep the setting's name, drop the type's.
  static const std::regex kInternal(R"(\b[A-Z][A-Za-z0-9]*(Options|Settings|Spec|Summary)::)");
  return std::regex_replace(message, kInternal, "");
}

std::string PrintableLine(const std::string& text, std::size_t max_length) {
  // Messages may quote the content of a user's file: bytes that are not printable ASCII (a binary
  // file, another encoding) are shown as '?', line breaks as spaces, and the line is cut.
  std::string out;
  for (unsigned char c : text) {
    if (out.size() >= max_length) {
      out += "...";
      break;
    }
    out += (c == '\n' || c == '\r' || c == '\t') ? ' ' : (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  return out;
}

namespace {

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string NearestFlag(const std::string& given, const std::vector<std::string>& flags) {
  std::string best;
  std::size_t best_distance = std::string::npos;
  for (const auto& f : flags) {
    const std::size_t d = EditDistance(given, f);
    if (d < best_distance) {
      best_distance = d;
      best = f;
    }
  }
  // A suggestion only for a near miss: at most a third of the flag's letters wrong (and 3 at most).
  const std::size_t allowed = std::min<std::size_t>(3, std::max<std::size_t>(1, given.size() / 3));
  return best_distance <= allowed ? best : std::string();
}

namespace {

// "The following arguments were not expected: 5 --fnn" -> one line naming each unknown flag and
// the nearest flag of the subcommand.
std::string ExplainExtras(const CLI::ParseError& e, const CLI::App& app) {
  const std::string what = e.what();
  const auto colon = what.find(": ");
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands()) sub = s;
  if (colon == std::string::npos || sub == nullptr) return what;
  std::vector<std::string> flags;
  for (const CLI::Option* o : sub->get_options())
    for (const auto& n : o->get_lnames()) flags.push_back("--" + n);
  std::stringstream in(what.substr(colon + 2));
  std::vector<std::string> parts;
  for (std::string token; in >> token;) {
    if (token.rfind("--", 0) != 0) continue;
    const std::string name = token.substr(0, token.find('='));
    const std::string near = NearestFlag(name, flags);
    parts.push_back(near.empty() ? fmt::format("unknown flag {}", name) : fmt::format("unknown flag {} (did you mean {}?)", name, near));
  }
  if (parts.empty()) return what;
  std::string out = sub->get_name() + ": ";
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? "; " : "") + parts[i];
  return out + "; see rths " + sub->get_name() + " --help";
}

}  // namespace

std::string ParseErrorLine(const CLI::ParseError& e, const CLI::App& app) {
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) return PrintableLine(ExplainExtras(e, app));
  return PrintableLine(e.what());
}

std::vector<std::pair<CLI::App*, std::function<void()>>> SetUpProgram(CLI::App& app, const std::vector<Command>& commands,
                                                                      bool* reproducible) {
  app.require_subcommand(1);
  app.set_version_flag("--version", "rths 0.1.0");
  app.add_flag("--reproducible", *reproducible,
               "leave out of the JSON what depends on the run, not the inputs (every *_time_s field, the thread "
               "count), so that the same inputs give byte-identical files");
  std::vector<std::pair<CLI::App*, std::function<void()>>> actions;
  for (const auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name);
    // --help shows every option's default (an option without one says so in its own text).
    sub->option_defaults()->always_capture_default();
    actions.emplace_back(sub, c.add(*sub));
    // A NaN or minimal-int default stands for "not given": its own text says what happens then.
    for (CLI::Option* o : sub->get_options())
      if (o->get_default_str() == "nan" || o->get_default_str() == std::to_string(std::numeric_limits<int>::min()))
        o->default_str("");
  }
  return actions;
}

int RunMain(int argc, const char* const* argv) {
  CLI::App app{kProgramDescription};
  const auto actions = SetUpProgram(app, AllCommands(), &OmitTimings());
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "rths: " << ParseErrorLine(e, app) << "\n";
    return 2;
  }
  try {
    for (auto& [sub, run] : actions)
      if (sub->parsed()) run();
  } catch (const std::exception& e) {
    const FailureReport report = ReportFailure(e);
    std::cerr << "rths: " << report.line << "\n";
    return report.status;
  }
  return 0;
}

FailureReport ReportFailure(const std::exception& e) {
  if (dynamic_cast<const std::invalid_argument*>(&e)) return {2, PrintableLine(WithoutInternalNames(e.what()))};
  // Paths come from the user: a folder that cannot be created or written is bad input.
  if (dynamic_cast<const std::filesystem::filesystem_error*>(&e)) return {2, PrintableLine(e.what())};
  return {1, "internal error: " + PrintableLine(e.what())};
}

}  // namespace rths::cli
