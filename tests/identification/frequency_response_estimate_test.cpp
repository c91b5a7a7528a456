#include "identification/frequency_response_estimate.hpp"

#include <cmath>

#include <catch2/catch.hpp>

#include "identification/virtual_lab.hpp"

using namespace rths;
using namespace rths::identification;

namespace {
constexpr double kPi = 3.14159265358979323846;
// Without sensor noise the H1 estimate still differs from the true ZOH response by the leakage of
// non-periodic segments (output of one segment driven by the input of the previous one); that
// error lowers the coherence like noise does, so the estimate's own standard error eps covers it:
// each bin within 4 eps (a 4-sigma bound over ~25 bins).
constexpr double kSigmas = 4.0;
// Leakage at 1 Hz bins with a Hann window keeps the coherence above this.
constexpr double kLeakageCoherence = 0.99;
}  // namespace

TEST_CASE("Welch H1 of a noise-free record is the servo's ZOH response within its own standard error") {
  const auto servo = model::ServoModel::Preset("tang2018");
  VirtualLabOptions lab;
  lab.duration_s = 30.0;
  lab.noise_rms = 0.0;
  const auto d = GenerateVirtualLabRecord(servo, {}, lab);
  WelchOptions o;
  o.fft_length = 1024;
  const auto e = EstimateFrequencyResponse(d.command, d.measured, d.sample_rate_hz, o);
  CHECK(e.fft_length == 1024);
  CHECK_FALSE(e.automatic_length);
  for (std::size_t i = 0; i < e.frequency_hz.size(); ++i) {
    const double f = e.frequency_hz[i];
    if (f < 2.0 || f > 25.0) continue;
    const double w = 2 * kPi * f, t = 1.0 / d.sample_rate_hz;
    const std::complex<double> hold = (1.0 - std::exp(std::complex<double>(0, -w * t))) / std::complex<double>(0, w * t);
    const std::complex<double> truth = servo.FrequencyResponse(w) * hold;
    CHECK(std::abs(e.response[i] - truth) / std::abs(truth) < kSigmas * e.relative_std_error[i]);
    CHECK(e.coherence[i] > kLeakageCoherence);
  }
}

TEST_CASE("The automatic FFT length is the paper's for long records and smaller for short ones") {
  WelchOptions o;
  CHECK(AutomaticFftLength(614400, o) == 16384);  // Section 5.1: 600 s at 1024 Hz
  CHECK(AutomaticFftLength(61440, o) == 4096);
  CHECK_THROWS_WITH(AutomaticFftLength(300, o), Catch::Contains("shorter than two FFT segments"));
  o.fft_length = 4096;
  const std::vector<double> x(6000, 1.0);
  CHECK_THROWS_WITH(EstimateFrequencyResponse(x, x, 1024.0, o), Catch::Contains("shorter than two FFT segments"));
}

TEST_CASE("The Hann window's bin-correlation factor is 1 + 2 (2/3)^2 + 2 (1/6)^2") {
  CHECK_THAT(FrequencyWindowCorrelation(1024), Catch::Matchers::WithinRel(1.0 + 8.0 / 9.0 + 1.0 / 18.0, 1e-9));
}
