#include "identification/identified_effect.hpp"

#include <cmath>

#include <catch2/catch.hpp>

using namespace rths::identification;

TEST_CASE("An identified effect's factor, interval and model equivalent follow its parameters") {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kRoundOff = 1e-12;
  IdentifiedEffect r;
  r.kind = Candidate::kResonance;
  r.params = {{"freq_hz", 20.0}, {"damping_ratio", 0.1}, {"zero_freq_hz", 18.0}, {"zero_damping_ratio", 0.05}};
  // At the zero's frequency the numerator is 2 j zeta_z; at DC the factor is 1.
  const double wz = 2 * kPi * 18.0, wr = 2 * kPi * 20.0;
  const std::complex<double> s(0.0, wz);
  const std::complex<double> expected =
      std::complex<double>(0.0, 2 * 0.05) / (1.0 + 2 * 0.1 * s / wr + s * s / (wr * wr));
  CHECK(std::abs(r.FrequencyFactor(wz) - expected) < kRoundOff);
  CHECK(std::abs(r.FrequencyFactor(0.0) - 1.0) < kRoundOff);
  CHECK_FALSE(r.ModelEffect().has_value());  // the model module has no resonance with a zero

  IdentifiedEffect lag;
  lag.kind = Candidate::kExtraLag;
  lag.params = {{"pole_hz", 40.0}};
  lag.std = {{"pole_hz", 5.0}};
  const auto [lo, hi] = lag.Confidence95("pole_hz");
  CHECK_THAT(lo, Catch::Matchers::WithinAbs(40.0 - 1.959964 * 5.0, 1e-5));
  CHECK_THAT(hi, Catch::Matchers::WithinAbs(40.0 + 1.959964 * 5.0, 1e-5));
  lag.identified = false;
  CHECK(std::isinf(lag.Confidence95("pole_hz").second));
  REQUIRE(lag.ModelEffect().has_value());
  CHECK(lag.ModelEffect()->ToString() == "extra_lag:pole_hz=40");
  CHECK(lag.ToString() == "extra_lag:pole_hz=40");
  CHECK_THROWS_WITH(lag.Param("delay_s"), Catch::Contains("delay_s"));
  CHECK(IsLinear(Candidate::kGainError));
  CHECK_FALSE(IsLinear(Candidate::kFriction));
}
