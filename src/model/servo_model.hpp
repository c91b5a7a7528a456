#pragma once
/// @file
/// The servo-hydraulic four-pole model of Eq. (1) and its parameter box (Eq. 2 / Eq. 13).

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"

namespace rths::model {

/// The four-pole servo-hydraulic model of Eq. (1):
/// @f[ G_s(s) = \frac{a_0}{s^4 + a_3 s^3 + a_2 s^2 + a_1 s + a_0} @f]
/// Coefficients in s^-k units (s in rad/s). Unit DC gain by construction.
class ServoModel {
 public:
  /// Coefficients in Eq. (1)'s order a3, a2, a1, a0. Throws std::invalid_argument when one is
  /// non-positive or non-finite, naming it (`source` names where it came from, e.g. a flag).
  ServoModel(double a3, double a2, double a1, double a0, const std::string& source = "servo model");
  /// From {a3, a2, a1, a0}.
  static ServoModel FromArray(const std::array<double, 4>& a3_to_a0, const std::string& source = "servo model");
  /// Named presets: `tang2018` (Eq. 12, Tang et al. 2018, used in Sections 3-4 and 6) and
  /// `experimental` (Eq. 22, identified in Section 5.1). Throws for an unknown name.
  static ServoModel Preset(const std::string& name);
  static std::vector<std::string> PresetNames();

  double a3() const { return a_[0]; }
  double a2() const { return a_[1]; }
  double a1() const { return a_[2]; }
  double a0() const { return a_[3]; }
  /// {a3, a2, a1, a0}.
  const std::array<double, 4>& coefficients() const { return a_; }

  /// The denominator s^4 + a3 s^3 + a2 s^2 + a1 s + a0.
  lti::Polynomial Denominator() const;
  lti::TransferFunction TransferFunction() const;
  std::complex<double> FrequencyResponse(double omega_rad_s) const;
  /// Poles, as complex numbers [rad/s].
  std::vector<std::complex<double>> Poles() const;
  /// True when all four poles lie in the open left half-plane (Routh, scaled).
  bool IsStable() const;
  /// Throws std::invalid_argument when the model has a pole in the closed right half-plane:
  /// the Nyquist argument of Section 3.1 assumes P = 0 open-loop unstable poles.
  void RequireStable(const std::string& source = "servo model") const;
  /// The natural frequency scale a0^(1/4) [rad/s], used to scale s.
  double FrequencyScale() const;

 private:
  std::array<double, 4> a_;
};

/// The box of Eq. (2) / Eq. (13): each coefficient within (1 +/- relative_half_width) x nominal.
class ParameterBox {
 public:
  /// Throws std::invalid_argument unless 0 <= relative_half_width < 1.
  explicit ParameterBox(ServoModel nominal, double relative_half_width = 0.10);

  const ServoModel& nominal() const { return nominal_; }
  double relative_half_width() const { return half_width_; }
  double Lower(int k) const;  ///< bound of coefficient k in {a3, a2, a1, a0} order
  double Upper(int k) const;

  /// The 16 vertices, vertex i taking the upper bound of coefficient k when bit k of i is set
  /// (k in {a3, a2, a1, a0} order).
  std::vector<ServoModel> Vertices() const;
  /// The point with unit-box coordinates u_k in [0, 1] (0 = lower bound).
  ServoModel At(const std::array<double, 4>& unit) const;
  /// The 32 edges of the box, each a pair of vertex indices differing in one bit.
  std::vector<std::pair<int, int>> Edges() const;
  /// Independent uniform samples, each coefficient uniform within its interval. The generator is
  /// the caller's, so results carry the caller's seed.
  std::vector<ServoModel> UniformSamples(std::size_t count, std::mt19937_64& generator) const;

 private:
  ServoModel nominal_;
  double half_width_;
};

}  // namespace rths::model
