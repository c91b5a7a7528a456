#include "identification/virtual_lab.hpp"

#include <cmath>

#include <catch2/catch.hpp>

#include "identification/frequency_response_estimate.hpp"

using namespace rths;
using namespace rths::identification;

TEST_CASE("The identification signal has the paper's RMS and no energy above its band") {
  for (auto kind : {SignalKind::kBandLimitedNoise, SignalKind::kMultisine}) {
    VirtualLabOptions o;
    o.signal = kind;
    o.duration_s = 60.0;
    const auto u = MakeIdentificationSignal(o);
    CHECK(u.size() == 61440);
    double p = 0.0;
    for (double v : u) p += v * v;
    CHECK_THAT(std::sqrt(p / u.size()), Catch::Matchers::WithinRel(0.15, 1e-12));  // Section 5.1: 0.15 mm
    const auto e = EstimateFrequencyResponse(u, u, o.sample_rate_hz);
    double in = 0.0, out = 0.0;
    for (std::size_t i = 0; i < e.frequency_hz.size(); ++i)
      (e.frequency_hz[i] <= 31.0 ? in : out) += e.command_psd[i];
    CHECK(out < 1e-4 * in);  // Hann leakage only
  }
}

TEST_CASE("Virtual-lab records sample the measurement before the command acts and are seeded") {
  VirtualLabOptions o;
  o.duration_s = 2.0;
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto a = GenerateVirtualLabRecord(servo, {}, o);
  const auto b = GenerateVirtualLabRecord(servo, {}, o);
  CHECK(a.measured == b.measured);
  CHECK(a.measured[0] == 0.0);
  CHECK_THAT(a.sample_rate_hz, Catch::Matchers::WithinRel(1024.0, 1e-9));
  o.seed = 2;
  CHECK(GenerateVirtualLabRecord(servo, {}, o).command != a.command);
  CHECK_THROWS_AS(ParseSignalKind("chirp"), std::invalid_argument);
  o.band_max_hz = 600.0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
}
