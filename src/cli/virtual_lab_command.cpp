// `rths virtual-lab`: lab records (time,command,measured) from a servo model with undeclared effects.

#include <cmath>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "identification/virtual_lab.hpp"
#include "model/actuator_effects.hpp"

namespace rths::cli {
namespace {

struct VirtualLabFlags {
  std::string servo, servo_preset, signal = "noise", out, json;
  std::vector<std::string> effects;
  identification::VirtualLabOptions lab;
};

void RunVirtualLab(const VirtualLabFlags& f) {
  const model::ServoModel servo = ParseServo(f.servo, f.servo_preset);
  std::vector<model::ActuatorEffect> effects;
  for (const auto& spec : f.effects) {
    try {
      effects.push_back(model::ActuatorEffect::Parse(spec));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--effect: ") + e.what());
    }
  }
  identification::VirtualLabOptions lab = f.lab;
  if (!(lab.duration_s > 0.0) || !std::isfinite(lab.duration_s))
    throw UsageError(fmt::format("--duration = {:g} s: must be finite and > 0", lab.duration_s));
  if (!(lab.sample_rate_hz > 0.0) || !std::isfinite(lab.sample_rate_hz))
    throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", lab.sample_rate_hz));
  try {
    lab.signal = identification::ParseSignalKind(f.signal);
    lab.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("virtual-lab: ") + e.what());
  }
  if (f.out.empty()) throw UsageError("--out FILE.csv is required");
  const auto record = identification::GenerateVirtualLabRecord(servo, effects, lab);
  WriteFileAtomically(f.out, identification::FormatMeasuredData(record));
  if (!f.json.empty()) {
    nlohmann::json effect_list = nlohmann::json::array();
    for (const auto& e : effects) effect_list.push_back(e.ToString());
    WriteJson(f.json, {{"command", "virtual-lab"},
                       {"out", f.out},
                       {"samples", record.size()},
                       {"duration_s", lab.duration_s},
                       {"sample_rate_hz", lab.sample_rate_hz},
                       {"signal", identification::to_string(lab.signal)},
                       {"band_min_hz", lab.band_min_hz},
                       {"band_max_hz", lab.band_max_hz},
                       {"command_rms", lab.command_rms},
                       {"noise_rms", lab.noise_rms},
                       {"seed", lab.seed},
                       {"intersample", "zoh"},
                       {"servo", {{"a3", servo.a3()}, {"a2", servo.a2()}, {"a1", servo.a1()}, {"a0", servo.a0()}}},
                       {"effects", effect_list}});
  }
  if (f.out != "-" && f.json != "-")
    std::cout << fmt::format("wrote {} samples ({:g} s at {:g} Hz, {} signal, command RMS {:g}, noise RMS {:g}) to {}\n",
                             record.size(), lab.duration_s, lab.sample_rate_hz, identification::to_string(lab.signal),
                             lab.command_rms, lab.noise_rms, f.out);
}

}  // namespace

Command VirtualLabCommand() {
  return {"virtual-lab", [](CLI::App& app) -> std::function<void()> {
            app.description("Generate a lab record (time,command,measured) from a servo model with actuator effects");
            auto f = std::make_shared<VirtualLabFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--effect", f->effects,
                           "NAME:PARAM=VALUE,... (repeatable): transport_delay:delay_s, extra_lag:pole_hz, "
                           "resonance:freq_hz,damping_ratio, gain_error:gain, backlash:width, noise:rms");
            app.add_option("--duration", f->lab.duration_s, "record length [s] (paper: 600)");
            app.add_option("--sample-rate", f->lab.sample_rate_hz, "sampling rate [Hz] (paper: 1024)");
            app.add_option("--signal", f->signal, "noise (band-limited white noise, Section 5.1) | multisine");
            app.add_option("--band-min", f->lab.band_min_hz, "lower band edge [Hz]");
            app.add_option("--band-max", f->lab.band_max_hz, "upper band edge [Hz] (paper: 30)");
            app.add_option("--rms", f->lab.command_rms, "command RMS [length unit] (paper: 0.15 mm)");
            app.add_option("--noise-rms", f->lab.noise_rms, "sensor noise RMS [length unit]");
            app.add_option("--seed", f->lab.seed, "seed of the signal (seed) and the noise (seed + 1)");
            app.add_option("--out", f->out, "output CSV file (- for stdout)");
            app.add_option("--json", f->json, "write a JSON summary of the record to FILE (- for stdout)");
            return [f] { RunVirtualLab(*f); };
          }};
}

}  // namespace rths::cli
