#include "identification/loop_file_writer.hpp"

#include <cmath>
#include <cstdio>

namespace rths::identification {
namespace {

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string Array(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + Num(v[i]);
  return out + "]";
}

// The loop file's name of an effect parameter.
std::string ParameterName(Candidate kind, const std::string& name) {
  switch (kind) {
    case Candidate::kTransportDelay:
    case Candidate::kGainError: return name;
    case Candidate::kExtraLag: return "lag_" + name;
    case Candidate::kResonance: return "resonance_" + name;
    default: return to_string(kind) + "_" + name;
  }
}

std::string Parameter(const std::string& name, double nominal, double sigma) {
  std::string out = name + " = { nominal = " + Num(nominal);
  if (std::isfinite(sigma)) out += ", sigma = " + Num(sigma);
  return out + " }\n";
}

}  // namespace

std::string FormatLoopFile(const IdentificationSummary& s, const IdentifyOptions& options, const std::string& source) {
  const ModelFit& m = s.after_model;
  std::string out = "# Loop file written by `rths identify` from " + source + " (" +
                    to_string(options.fit.intersample) + " intersample).\n";
  out += "# Diagnosis: " + s.diagnosis.Name();
  for (const auto& e : s.diagnosis.effects) out += "; " + e.effect.ToString();
  out += "\n# Actuator: the four-pole servo of Eq. (1)";
  for (const auto& e : m.effects) out += " x " + to_string(e.kind);
  out += " (" + s.margins_after.model + ").\n";
  if (!s.margins_after.note.empty()) out += "# " + s.margins_after.note + ".\n";
  for (const auto& e : s.diagnosis.effects)
    if (!IsLinear(e.effect.kind))
      out += "# " + e.effect.ToString() + " is nonlinear: not in the actuator below (its linear part is).\n";
  for (const auto& w : s.warnings) out += "# warning: " + w + "\n";
  out += "\n[parameters]  # nominal: the fitted value; sigma: the fit's standard deviation\n";
  static const char* names[] = {"a3", "a2", "a1", "a0"};
  for (int k = 0; k < 4; ++k) out += Parameter(names[k], m.servo.coefficients()[k], m.coefficient_std[k]);
  for (const auto& e : m.effects)
    for (const auto& [name, value] : e.params)
      out += Parameter(ParameterName(e.kind, name), value, e.std.count(name) ? e.std.at(name) : std::nan(""));

  lti::TransferFunction g = m.servo.TransferFunction();
  double delay = 0.0;
  for (const auto& e : m.effects) {
    if (e.kind == Candidate::kTransportDelay) {
      delay += e.Param("delay_s");
      continue;
    }
    g = g * EffectTransferFunction(e);
  }
  out += "\n[actuator]  # G(s) = numerator / denominator, descending powers of s";
  out += delay > 0.0 ? ", times the exact delay e^(-s delay_s)\n" : "\n";
  out += "numerator = " + Array(g.num().Descending()) + "\n";
  out += "denominator = " + Array(g.den().Descending()) + "\n";
  if (delay > 0.0) out += "delay_s = " + Num(delay) + "\n";
  out += "\n[uncertainty]\nrelative = " + Num(options.loop.box_half_width) + "\n";
  return out;
}

}  // namespace rths::identification
