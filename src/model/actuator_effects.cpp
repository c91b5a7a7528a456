#include "model/actuator_effects.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>

#include "lti/constants.hpp"

namespace rths::model {
namespace {

using lti::kTwoPi;

struct KindName {
  EffectKind kind;
  const char* name;
};
constexpr KindName kKindNames[] = {
    {EffectKind::kNone, "none"},           {EffectKind::kTransportDelay, "transport_delay"},
    {EffectKind::kExtraLag, "extra_lag"},  {EffectKind::kResonance, "resonance"},
    {EffectKind::kGainError, "gain_error"}, {EffectKind::kBacklash, "backlash"},
    {EffectKind::kNoise, "noise"},
};

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::string Format(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

// Series connection (first, then second): x = [x1; x2].
void AppendSeries(Eigen::MatrixXd& a, Eigen::VectorXd& b, Eigen::RowVectorXd& c, const Eigen::MatrixXd& a2,
                  const Eigen::VectorXd& b2, const Eigen::RowVectorXd& c2) {
  const Eigen::Index n1 = a.rows(), n2 = a2.rows();
  Eigen::MatrixXd an = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  an.topLeftCorner(n1, n1) = a;
  an.bottomRightCorner(n2, n2) = a2;
  an.bottomLeftCorner(n2, n1) = b2 * c;
  Eigen::VectorXd bn = Eigen::VectorXd::Zero(n1 + n2);
  bn.head(n1) = b;
  Eigen::RowVectorXd cn = Eigen::RowVectorXd::Zero(n1 + n2);
  cn.tail(n2) = c2;
  a = an;
  b = bn;
  c = cn;
}

// Phi(t) = e^{A t}, Gamma(t) = int_0^t e^{A s} ds B, from the exponential of [[A, B], [0, 0]] t.
void ZeroOrderHold(const Eigen::MatrixXd& a, const Eigen::VectorXd& b, double t, Eigen::MatrixXd& phi,
                   Eigen::VectorXd& gamma) {
  const Eigen::Index n = a.rows();
  if (t <= 0.0) {
    phi = Eigen::MatrixXd::Identity(n, n);
    gamma = Eigen::VectorXd::Zero(n);
    return;
  }
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 1, n + 1);
  m.topLeftCorner(n, n) = a * t;
  m.topRightCorner(n, 1) = b * t;
  const Eigen::MatrixXd e = m.exp();
  phi = e.topLeftCorner(n, n);
  gamma = e.topRightCorner(n, 1);
}

// Diagonal similarity x -> D x that equalises row and column norms (Parlett-Reinsch, as LAPACK's
// gebal, powers of 2): the canonical form of Eq. (1) has entries from 1 to a0 ~ 1e10, which the
// scaling-and-squaring exponential does not survive.
void Balance(Eigen::MatrixXd& a, Eigen::VectorXd& b, Eigen::RowVectorXd& c) {
  const Eigen::Index n = a.rows();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  for (int sweep = 0; sweep < 100; ++sweep) {
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      double col = 0.0, row = 0.0;
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          col += std::abs(a(j, i));
          row += std::abs(a(i, j));
        }
      if (col == 0.0 || row == 0.0) continue;
      double f = 1.0;
      const double total = col + row;
      while (col < row / 2.0) { col *= 2.0; row /= 2.0; f *= 2.0; }
      while (col >= row * 2.0) { col /= 2.0; row *= 2.0; f /= 2.0; }
      if ((col + row) < 0.95 * total) {
        changed = true;
        d(i) *= f;
        a.col(i) *= f;  // A <- D^-1 A D with D = diag(f) at i
        a.row(i) /= f;
      }
    }
    if (!changed) break;
  }
  // x = D z: z' = D^-1 A D z + D^-1 B u, y = C D z.
  b = d.cwiseInverse().asDiagonal() * b;
  c = c * d.asDiagonal();
}

}  // namespace

std::string to_string(EffectKind kind) {
  for (const auto& kn : kKindNames)
    if (kn.kind == kind) return kn.name;
  return "unknown";
}

EffectKind ParseEffectKind(const std::string& name) {
  for (const auto& kn : kKindNames)
    if (name == kn.name) return kn.kind;
  throw std::invalid_argument("actuator effect '" + name +
                              "': unknown; accepted: none, transport_delay, extra_lag, resonance, gain_error, "
                              "backlash, noise");
}

std::vector<EffectKind> AllEffectKinds() {
  std::vector<EffectKind> kinds;
  for (const auto& kn : kKindNames) kinds.push_back(kn.kind);
  return kinds;
}

std::vector<std::string> EffectParameterNames(EffectKind kind) {
  switch (kind) {
    case EffectKind::kNone: return {};
    case EffectKind::kTransportDelay: return {"delay_s"};
    case EffectKind::kExtraLag: return {"pole_hz"};
    case EffectKind::kResonance: return {"freq_hz", "damping_ratio"};
    case EffectKind::kGainError: return {"gain"};
    case EffectKind::kBacklash: return {"width"};
    case EffectKind::kNoise: return {"rms"};
  }
  return {};
}

ActuatorEffect ActuatorEffect::Make(EffectKind kind, std::map<std::string, double> params) {
  ActuatorEffect effect;
  effect.kind = kind;
  effect.params = std::move(params);
  effect.Validate();
  return effect;
}

ActuatorEffect ActuatorEffect::Parse(const std::string& spec) {
  const std::string text = Trim(spec);
  const auto colon = text.find(':');
  ActuatorEffect effect;
  try {
    effect.kind = ParseEffectKind(Trim(text.substr(0, colon)));
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument("actuator effect spec '" + spec + "': unknown effect '" +
                                Trim(text.substr(0, colon)) +
                                "'; accepted: none, transport_delay:delay_s=S, extra_lag:pole_hz=F, "
                                "resonance:freq_hz=F,damping_ratio=Z, gain_error:gain=G, backlash:width=W, "
                                "noise:rms=R");
  }
  if (colon != std::string::npos) {
    std::stringstream stream(text.substr(colon + 1));
    std::string item;
    while (std::getline(stream, item, ',')) {
      item = Trim(item);
      if (item.empty()) continue;
      const auto eq = item.find('=');
      if (eq == std::string::npos)
        throw std::invalid_argument("actuator effect spec '" + spec + "': parameter '" + item +
                                    "' must be key=value");
      const std::string key = Trim(item.substr(0, eq));
      const std::string value = Trim(item.substr(eq + 1));
      char* end = nullptr;
      const double v = std::strtod(value.c_str(), &end);
      if (value.empty() || end == nullptr || *end != '\0' || !std::isfinite(v))
        throw std::invalid_argument("actuator effect spec '" + spec + "': " + key + " = '" + value +
                                    "' must be a finite number");
      if (effect.params.count(key))
        throw std::invalid_argument("actuator effect spec '" + spec + "': parameter " + key + " given twice");
      effect.params[key] = v;
    }
  }
  try {
    effect.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("actuator effect spec '" + spec + "': " + e.what());
  }
  return effect;
}

std::string ActuatorEffect::ToString() const {
  std::string s = to_string(kind);
  const auto names = EffectParameterNames(kind);
  for (std::size_t i = 0; i < names.size(); ++i) {
    s += (i == 0 ? ":" : ",") + names[i] + "=";
    const auto it = params.find(names[i]);
    s += it == params.end() ? std::string("?") : Format(it->second);
  }
  return s;
}

void ActuatorEffect::Validate() const {
  const auto names = EffectParameterNames(kind);
  for (const auto& [key, value] : params) {
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      std::string accepted;
      for (const auto& n : names) accepted += (accepted.empty() ? "" : ", ") + n;
      throw std::invalid_argument("effect " + to_string(kind) + ": unknown parameter '" + key +
                                  "'; accepted: " + (accepted.empty() ? "none" : accepted));
    }
    if (!std::isfinite(value))
      throw std::invalid_argument("effect " + to_string(kind) + ": " + key + " = " + Format(value) +
                                  " must be finite");
  }
  for (const auto& n : names)
    if (!params.count(n))
      throw std::invalid_argument("effect " + to_string(kind) + ": parameter " + n + " is missing");
  auto require = [&](const std::string& key, bool ok, const std::string& rule) {
    if (!ok)
      throw std::invalid_argument("effect " + to_string(kind) + ": " + key + " = " + Format(params.at(key)) +
                                  " must be " + rule);
  };
  switch (kind) {
    case EffectKind::kNone: break;
    case EffectKind::kTransportDelay: require("delay_s", params.at("delay_s") >= 0.0, ">= 0"); break;
    case EffectKind::kExtraLag: require("pole_hz", params.at("pole_hz") > 0.0, "> 0"); break;
    case EffectKind::kResonance:
      require("freq_hz", params.at("freq_hz") > 0.0, "> 0");
      require("damping_ratio", params.at("damping_ratio") > 0.0 && params.at("damping_ratio") < 1.0, "in (0, 1)");
      break;
    case EffectKind::kGainError: require("gain", params.at("gain") > 0.0, "> 0"); break;
    case EffectKind::kBacklash: require("width", params.at("width") >= 0.0, ">= 0"); break;
    case EffectKind::kNoise: require("rms", params.at("rms") >= 0.0, ">= 0"); break;
  }
}

bool ActuatorEffect::IsLinear() const { return kind != EffectKind::kBacklash; }

double ActuatorEffect::Param(const std::string& name) const {
  const auto it = params.find(name);
  if (it == params.end())
    throw std::invalid_argument("effect " + to_string(kind) + ": parameter " + name + " is missing");
  return it->second;
}

std::complex<double> ActuatorEffect::FrequencyFactor(double omega_rad_s) const {
  const std::complex<double> jw(0.0, omega_rad_s);
  switch (kind) {
    case EffectKind::kTransportDelay: return std::exp(-jw * Param("delay_s"));
    case EffectKind::kExtraLag: return 1.0 / (1.0 + jw / (kTwoPi * Param("pole_hz")));
    case EffectKind::kResonance: {
      const double wr = kTwoPi * Param("freq_hz");
      const double z = Param("damping_ratio");
      return wr * wr / (wr * wr + 2.0 * z * wr * jw + jw * jw);
    }
    case EffectKind::kGainError: return Param("gain");
    default: return 1.0;
  }
}

lti::TransferFunction ActuatorEffect::RationalFactor() const {
  switch (kind) {
    case EffectKind::kExtraLag: {
      const double wp = kTwoPi * Param("pole_hz");
      return lti::TransferFunction(lti::Polynomial{wp}, lti::Polynomial{wp, 1.0});
    }
    case EffectKind::kResonance: {
      const double wr = kTwoPi * Param("freq_hz");
      return lti::TransferFunction(lti::Polynomial{wr * wr}, lti::Polynomial{wr * wr, 2.0 * Param("damping_ratio") * wr, 1.0});
    }
    case EffectKind::kGainError: return lti::TransferFunction(lti::Polynomial{Param("gain")}, lti::Polynomial{1.0});
    default: return lti::TransferFunction();
  }
}

std::complex<double> CombinedFrequencyFactor(const std::vector<ActuatorEffect>& effects, double omega_rad_s) {
  std::complex<double> f = 1.0;
  for (const auto& e : effects) f *= e.FrequencyFactor(omega_rad_s);
  return f;
}

ActuatorSimulator::ActuatorSimulator(const ServoModel& servo, std::vector<ActuatorEffect> effects,
                                     double sample_rate_hz, std::uint64_t noise_seed)
    : effects_(std::move(effects)), sample_rate_hz_(sample_rate_hz), noise_seed_(noise_seed) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0.0)
    throw std::invalid_argument("ActuatorSimulator sample_rate_hz = " + Format(sample_rate_hz) +
                                " must be finite and > 0");
  for (const auto& e : effects_) e.Validate();
  Build(servo);
  Reset();
}

void ActuatorSimulator::Build(const ServoModel& servo) {
  // Controllable canonical form of Eq. (1): y = a0 x1.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4, 4);
  a(0, 1) = a(1, 2) = a(2, 3) = 1.0;
  a(3, 0) = -servo.a0();
  a(3, 1) = -servo.a1();
  a(3, 2) = -servo.a2();
  a(3, 3) = -servo.a3();
  Eigen::VectorXd b = Eigen::VectorXd::Zero(4);
  b(3) = 1.0;
  Eigen::RowVectorXd c = Eigen::RowVectorXd::Zero(4);
  c(0) = servo.a0();
  double gain = 1.0;
  double noise_variance = 0.0;
  for (const auto& e : effects_) {
    switch (e.kind) {
      case EffectKind::kTransportDelay: delay_s_ += e.Param("delay_s"); break;
      case EffectKind::kExtraLag: {
        const double wp = kTwoPi * e.Param("pole_hz");
        AppendSeries(a, b, c, Eigen::MatrixXd::Constant(1, 1, -wp), Eigen::VectorXd::Constant(1, wp),
                     Eigen::RowVectorXd::Constant(1, 1.0));
        break;
      }
      case EffectKind::kResonance: {
        const double wr = kTwoPi * e.Param("freq_hz");
        const double z = e.Param("damping_ratio");
        Eigen::MatrixXd ar(2, 2);
        ar << 0.0, 1.0, -wr * wr, -2.0 * z * wr;
        Eigen::VectorXd br(2);
        br << 0.0, wr * wr;
        Eigen::RowVectorXd cr(2);
        cr << 1.0, 0.0;
        AppendSeries(a, b, c, ar, br, cr);
        break;
      }
      case EffectKind::kGainError: gain *= e.Param("gain"); break;
      case EffectKind::kBacklash: backlash_width_ += e.Param("width"); break;
      case EffectKind::kNoise: noise_variance += e.Param("rms") * e.Param("rms"); break;
      case EffectKind::kNone: break;
    }
  }
  noise_rms_ = std::sqrt(noise_variance);
  c = c * gain;
  Balance(a, b, c);
  c_ = c;
  const double t = 1.0 / sample_rate_hz_;
  const double samples = delay_s_ * sample_rate_hz_;
  delay_whole_samples_ = static_cast<int>(std::floor(samples));
  delay_fraction_ = samples - delay_whole_samples_;
  // Round-off just below an integer must not create a spurious tiny fraction.
  if (delay_fraction_ > 1.0 - 1e-12) {
    ++delay_whole_samples_;
    delay_fraction_ = 0.0;
  }
  ZeroOrderHold(a, b, delay_fraction_ * t, phi_a_, gamma_a_);
  ZeroOrderHold(a, b, (1.0 - delay_fraction_) * t, phi_b_, gamma_b_);
}

void ActuatorSimulator::Reset() {
  x_ = Eigen::VectorXd::Zero(phi_a_.rows());
  history_.assign(static_cast<std::size_t>(delay_whole_samples_) + 2, 0.0);
  backlash_output_ = 0.0;
  generator_.seed(noise_seed_);
  normal_.reset();
}

double ActuatorSimulator::Step(double command) {
  // history_[j] = u_{k-j} after the shift.
  std::rotate(history_.rbegin(), history_.rbegin() + 1, history_.rend());
  history_[0] = command;
  const std::size_t m = static_cast<std::size_t>(delay_whole_samples_);
  x_ = phi_b_ * (phi_a_ * x_ + gamma_a_ * history_[m + 1]) + gamma_b_ * history_[m];
  double y = c_.dot(x_);
  if (backlash_width_ > 0.0) {
    const double half = 0.5 * backlash_width_;
    backlash_output_ = std::clamp(backlash_output_, y - half, y + half);
    y = backlash_output_;
  }
  if (noise_rms_ > 0.0) y += noise_rms_ * normal_(generator_);
  return y;
}

std::vector<double> ActuatorSimulator::Simulate(const std::vector<double>& command) {
  Reset();
  std::vector<double> out(command.size());
  for (std::size_t k = 0; k < command.size(); ++k) out[k] = Step(command[k]);
  return out;
}

}  // namespace rths::model
