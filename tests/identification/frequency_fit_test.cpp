#include "identification/frequency_fit.hpp"

#include <cmath>

#include <catch2/catch.hpp>

#include "identification/virtual_lab.hpp"

using namespace rths;
using namespace rths::identification;

namespace {
// On a record with noise only, chi^2 / dof of the right model is 1 within sampling error; the
// coherence-based variance and the Hann bins' correlation put it within [0.7, 1.3] for ~500 residuals.
constexpr double kScaleLow = 0.7, kScaleHigh = 1.3;
// The fitted response must match the true one within the estimate's own noise: 3 x eps (~1e-3).
constexpr double kResponseTolerance = 3e-3;
}  // namespace

TEST_CASE("The four-pole fit of a clean record reproduces the servo's response at the noise level") {
  for (const std::string name : {"tang2018", "experimental"}) {
    const auto servo = model::ServoModel::Preset(name);
    VirtualLabOptions lab;
    lab.duration_s = 120.0;
    const auto d = GenerateVirtualLabRecord(servo, {}, lab);
    const auto band = SelectFitBand(EstimateFrequencyResponse(d.command, d.measured, d.sample_rate_hz));
    const auto fit = FitFourPole(band);
    INFO(name << ": " << fit.message);
    CHECK(fit.status == FitStatus::kConverged);
    CHECK(fit.scale > kScaleLow);
    CHECK(fit.scale < kScaleHigh);
    for (double w : band.omega_rad_s)
      CHECK(std::abs(fit.Response(w) - servo.FrequencyResponse(w)) / std::abs(servo.FrequencyResponse(w)) <
            kResponseTolerance);
    // The coefficients lie within 4 standard deviations of the truth.
    for (int k = 0; k < 4; ++k)
      CHECK(std::abs(fit.servo.coefficients()[k] - servo.coefficients()[k]) < 4.0 * fit.coefficient_std[k]);
  }
}

TEST_CASE("A command without energy in the band or an incoherent response is refused") {
  VirtualLabOptions lab;
  lab.duration_s = 60.0;
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto d = GenerateVirtualLabRecord(servo, {}, lab);
  const auto e = EstimateFrequencyResponse(d.command, d.measured, d.sample_rate_hz);
  FrequencyFitOptions o;
  o.band_min_hz = 100.0;
  o.band_max_hz = 200.0;
  CHECK_THROWS_WITH(SelectFitBand(e, o), Catch::Contains("no energy in the band"));
  const std::vector<double> zero(d.command.size(), 0.0);
  CHECK_THROWS_WITH(SelectFitBand(EstimateFrequencyResponse(zero, d.measured, d.sample_rate_hz)),
                    Catch::Contains("no energy"));
  // Measurement drowned in noise: coherence far below 0.5.
  lab.noise_rms = 1.0;
  const auto noisy = GenerateVirtualLabRecord(servo, {}, lab);
  CHECK_THROWS_WITH(SelectFitBand(EstimateFrequencyResponse(noisy.command, noisy.measured, noisy.sample_rate_hz)),
                    Catch::Contains("coherence too low"));
}

TEST_CASE("The intersample factor is the hold's: zoh lags half a sample, foh is real, bl is one") {
  FitBand band;
  band.sample_time_s = 1.0 / 1024.0;
  const double w = 2 * 3.14159265358979323846 * 30.0, t = band.sample_time_s;
  // Closed forms: zoh e^{-jwT/2} sinc(wT/2), foh sinc^2(wT/2); sinc(x) = sin(x)/x.
  constexpr double kRoundOff = 1e-14;
  const double sinc = std::sin(0.5 * w * t) / (0.5 * w * t);
  band.intersample = InterSample::kZeroOrderHold;
  CHECK(std::abs(band.Hold(w) - std::polar(sinc, -0.5 * w * t)) < kRoundOff);
  band.intersample = InterSample::kFirstOrderHold;
  CHECK(std::abs(band.Hold(w) - std::complex<double>(sinc * sinc)) < kRoundOff);
  band.intersample = InterSample::kBandLimited;
  CHECK(band.Hold(w) == std::complex<double>(1.0));
  CHECK(ParseInterSample("foh") == InterSample::kFirstOrderHold);
  CHECK(to_string(ParseInterSample("bl")) == "bl");
  CHECK_THROWS_WITH(ParseInterSample("linear"), Catch::Contains("zoh, foh, bl"));
}
