#include "identification/identified_effect.hpp"
#include "lti/constants.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace rths::identification {
namespace {
using lti::kPi;
// Two-sided 95 % point of the standard normal distribution.
constexpr double kZ95 = 1.959963984540054;
}  // namespace

std::string to_string(Candidate kind) {
  switch (kind) {
    case Candidate::kTransportDelay: return "transport_delay";
    case Candidate::kExtraLag: return "extra_lag";
    case Candidate::kResonance: return "resonance";
    case Candidate::kGainError: return "gain_error";
    case Candidate::kBacklash: return "backlash";
    case Candidate::kFriction: return "friction";
  }
  return "unknown";
}

std::vector<Candidate> AllCandidates() {
  return {Candidate::kTransportDelay, Candidate::kExtraLag, Candidate::kResonance,
          Candidate::kGainError,      Candidate::kBacklash, Candidate::kFriction};
}

bool IsLinear(Candidate kind) { return kind != Candidate::kBacklash && kind != Candidate::kFriction; }

double IdentifiedEffect::Param(const std::string& name) const {
  const auto it = params.find(name);
  if (it == params.end()) throw std::invalid_argument("effect " + to_string(kind) + " has no parameter '" + name + "'");
  return it->second;
}

std::pair<double, double> IdentifiedEffect::Confidence95(const std::string& name) const {
  const double v = Param(name);
  const auto it = std.find(name);
  const double s = it == std.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
  if (!identified && kind == Candidate::kExtraLag)
    return {std::isfinite(s) ? v - kZ95 * s : std::numeric_limits<double>::quiet_NaN(),
            std::numeric_limits<double>::infinity()};
  if (!std::isfinite(s)) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  return {v - kZ95 * s, v + kZ95 * s};
}

std::complex<double> IdentifiedEffect::FrequencyFactor(double w) const {
  const std::complex<double> s(0.0, w);
  switch (kind) {
    case Candidate::kTransportDelay: return std::exp(-s * Param("delay_s"));
    case Candidate::kExtraLag: return 1.0 / (1.0 + s / (2.0 * kPi * Param("pole_hz")));
    case Candidate::kResonance: {
      const double wr = 2.0 * kPi * Param("freq_hz"), z = Param("damping_ratio");
      std::complex<double> num = 1.0;
      if (params.count("zero_freq_hz")) {
        const double wz = 2.0 * kPi * Param("zero_freq_hz"), zz = Param("zero_damping_ratio");
        num = 1.0 + 2.0 * zz * s / wz + s * s / (wz * wz);
      }
      return num / (1.0 + 2.0 * z * s / wr + s * s / (wr * wr));
    }
    case Candidate::kGainError: return Param("gain");
    default: return 1.0;
  }
}

std::optional<model::ActuatorEffect> IdentifiedEffect::ModelEffect() const {
  switch (kind) {
    case Candidate::kTransportDelay:
      return model::ActuatorEffect::Make(model::EffectKind::kTransportDelay, {{"delay_s", Param("delay_s")}});
    case Candidate::kExtraLag:
      return model::ActuatorEffect::Make(model::EffectKind::kExtraLag, {{"pole_hz", Param("pole_hz")}});
    case Candidate::kGainError:
      return model::ActuatorEffect::Make(model::EffectKind::kGainError, {{"gain", Param("gain")}});
    case Candidate::kBacklash:
      return model::ActuatorEffect::Make(model::EffectKind::kBacklash, {{"width", Param("width")}});
    case Candidate::kResonance:
      if (params.count("zero_freq_hz")) return std::nullopt;
      return model::ActuatorEffect::Make(model::EffectKind::kResonance,
                                         {{"freq_hz", Param("freq_hz")}, {"damping_ratio", Param("damping_ratio")}});
    case Candidate::kFriction: return std::nullopt;
  }
  return std::nullopt;
}

std::string IdentifiedEffect::ToString() const {
  std::string out = to_string(kind);
  char sep = ':';
  for (const auto& [name, value] : params) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", value);
    out += sep + name + "=" + b;
    sep = ',';
  }
  return out;
}

std::complex<double> CombinedFactor(const std::vector<IdentifiedEffect>& effects, double w) {
  std::complex<double> f = 1.0;
  for (const auto& e : effects) f *= e.FrequencyFactor(w);
  return f;
}

}  // namespace rths::identification
