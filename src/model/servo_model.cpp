#include "model/servo_model.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"

namespace rths::model {

ServoModel::ServoModel(double a3, double a2, double a1, double a0, const std::string& source) : a_{a3, a2, a1, a0} {
  static const char* names[] = {"a3", "a2", "a1", "a0"};
  for (int k = 0; k < 4; ++k) {
    if (!std::isfinite(a_[k]) || !(a_[k] > 0.0))
      throw std::invalid_argument(fmt::format("servo coefficient {} = {:g} in {}: must be finite and > 0", names[k], a_[k], source));
  }
}

ServoModel ServoModel::FromArray(const std::array<double, 4>& a, const std::string& source) {
  return ServoModel(a[0], a[1], a[2], a[3], source);
}

ServoModel ServoModel::Preset(const std::string& name) {
  if (name == "tang2018") return ServoModel(714.5, 3.393e5, 6.469e7, 5.659e9, "preset tang2018 (Eq. 12)");
  if (name == "experimental") return ServoModel(954.5, 5.712e5, 1.716e8, 1.942e10, "preset experimental (Eq. 22)");
  throw std::invalid_argument("servo preset '" + name + "': must be one of tang2018, experimental");
}

std::vector<std::string> ServoModel::PresetNames() { return {"tang2018", "experimental"}; }

lti::Polynomial ServoModel::Denominator() const { return lti::Polynomial{a0(), a1(), a2(), a3(), 1.0}; }

lti::TransferFunction ServoModel::TransferFunction() const {
  return lti::TransferFunction(lti::Polynomial{a0()}, Denominator());
}

std::complex<double> ServoModel::FrequencyResponse(double omega) const {
  const std::complex<double> s(0.0, omega);
  return a0() / ((((s + a3()) * s + a2()) * s + a1()) * s + a0());
}

std::vector<std::complex<double>> ServoModel::Poles() const { return Denominator().Roots(); }

bool ServoModel::IsStable() const { return lti::IsHurwitz(Denominator()); }

void ServoModel::RequireStable(const std::string& source) const {
  if (IsStable()) return;
  std::ostringstream poles;
  for (const auto& p : Poles()) poles << " " << fmt::format("{:.4g}{:+.4g}j", p.real(), p.imag());
  throw std::invalid_argument(fmt::format(
      "servo model in {} (a3={:g}, a2={:g}, a1={:g}, a0={:g}) has poles in the closed right half-plane:{}; "
      "the Nyquist argument (P = 0, Section 3.1) needs a stable actuator model",
      source, a3(), a2(), a1(), a0(), poles.str()));
}

double ServoModel::FrequencyScale() const { return std::pow(a0(), 0.25); }

ParameterBox::ParameterBox(ServoModel nominal, double relative_half_width)
    : nominal_(std::move(nominal)), half_width_(relative_half_width) {
  if (!std::isfinite(relative_half_width) || relative_half_width < 0.0 || relative_half_width >= 1.0)
    throw std::invalid_argument(fmt::format("uncertainty = {:g}: the relative half-width of the box must be in [0, 1)", relative_half_width));
}

double ParameterBox::Lower(int k) const { return nominal_.coefficients()[k] * (1.0 - half_width_); }
double ParameterBox::Upper(int k) const { return nominal_.coefficients()[k] * (1.0 + half_width_); }

std::vector<ServoModel> ParameterBox::Vertices() const {
  std::vector<ServoModel> v;
  for (int i = 0; i < 16; ++i) {
    std::array<double, 4> u{};
    for (int k = 0; k < 4; ++k) u[k] = (i >> k) & 1;
    v.push_back(At(u));
  }
  return v;
}

ServoModel ParameterBox::At(const std::array<double, 4>& unit) const {
  std::array<double, 4> a{};
  for (int k = 0; k < 4; ++k) a[k] = Lower(k) + unit[k] * (Upper(k) - Lower(k));
  return ServoModel::FromArray(a, "parameter box");
}

std::vector<std::pair<int, int>> ParameterBox::Edges() const {
  std::vector<std::pair<int, int>> e;
  for (int i = 0; i < 16; ++i)
    for (int k = 0; k < 4; ++k)
      if (!((i >> k) & 1)) e.emplace_back(i, i | (1 << k));
  return e;
}

std::vector<ServoModel> ParameterBox::UniformSamples(std::size_t count, std::mt19937_64& generator) const {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ServoModel> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    std::array<double, 4> x{};
    for (auto& v : x) v = u(generator);
    out.push_back(At(x));
  }
  return out;
}

}  // namespace rths::model
