#include "identification/diagnosis.hpp"

#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "identification/identify.hpp"
#include "identification/virtual_lab.hpp"

using namespace rths;

namespace {
// Tolerances of issue 7 on the recovered parameter (relative).
constexpr double kDelayTolerance = 0.15;
constexpr double kGainTolerance = 0.01;
constexpr double kResonanceFrequencyTolerance = 0.03;
constexpr double kLagPoleTolerance = 0.30;
constexpr double kBacklashWidthTolerance = 0.30;
// Records of 120 s instead of the paper's 600 s: the parameters' standard errors on these records
// are below a fifth of the tolerances above (e.g. delay 0.2 ms of 2.5-5 ms), and the tests stay fast.
constexpr double kRecordSeconds = 120.0;

struct Case {
  std::string servo, effect, parameter;
  double tolerance;
};

identification::IdentificationSummary Run(const std::string& servo, const std::string& effect, std::uint64_t seed) {
  identification::VirtualLabOptions lab;
  lab.duration_s = kRecordSeconds;
  lab.seed = seed;
  std::vector<model::ActuatorEffect> effects;
  if (effect != "none") effects.push_back(model::ActuatorEffect::Parse(effect));
  // The effect goes into the data only: Identify is not told about it.
  const auto record = identification::GenerateVirtualLabRecord(model::ServoModel::Preset(servo), effects, lab);
  return identification::Identify(record);
}
}  // namespace

TEST_CASE("Chi-square quantiles match their closed forms") {
  // chi^2_1 at 1e-6: z_{5e-7}^2 = 4.891638^2; chi^2_2: -2 ln(1e-6).
  CHECK_THAT(identification::ChiSquareQuantile(1, 1e-6), Catch::Matchers::WithinRel(23.928, 1e-4));
  CHECK_THAT(identification::ChiSquareQuantile(2, 1e-6), Catch::Matchers::WithinRel(27.631, 1e-4));
  CHECK_THAT(identification::ChiSquareQuantile(1, 0.05), Catch::Matchers::WithinRel(3.8415, 1e-4));
}

TEST_CASE("Each undeclared effect is named and its parameter recovered, and the error halves") {
  const std::vector<Case> cases = {
      {"experimental", "transport_delay:delay_s=0.0025", "delay_s", kDelayTolerance},
      {"experimental", "transport_delay:delay_s=0.005", "delay_s", kDelayTolerance},
      {"tang2018", "transport_delay:delay_s=0.004", "delay_s", kDelayTolerance},
      {"experimental", "gain_error:gain=0.95", "gain", kGainTolerance},
      {"tang2018", "gain_error:gain=1.04", "gain", kGainTolerance},
      {"experimental", "extra_lag:pole_hz=15", "pole_hz", kLagPoleTolerance},
      {"tang2018", "extra_lag:pole_hz=8", "pole_hz", kLagPoleTolerance},
      {"experimental", "resonance:freq_hz=20,damping_ratio=0.1", "freq_hz", kResonanceFrequencyTolerance},
      {"tang2018", "resonance:freq_hz=12,damping_ratio=0.05", "freq_hz", kResonanceFrequencyTolerance},
      {"experimental", "backlash:width=0.02", "width", kBacklashWidthTolerance},
      {"tang2018", "backlash:width=0.01", "width", kBacklashWidthTolerance},
  };
  std::uint64_t seed = 11;
  for (const auto& c : cases) {
    const auto truth = model::ActuatorEffect::Parse(c.effect);
    const auto s = Run(c.servo, c.effect, seed++);
    INFO(c.servo << " " << c.effect << ": " << s.BriefReport() << "\n" << s.diagnosis.evidence);
    REQUIRE(s.diagnosis.Name() == model::to_string(truth.kind));
    CHECK_THAT(s.diagnosis.effects.front().effect.Param(c.parameter),
               Catch::Matchers::WithinRel(truth.Param(c.parameter), c.tolerance));
    // "The error after is less than half the error before", for the error that noise does not
    // explain: once the model is right the raw error sits at the noise floor, which no model lowers.
    if (truth.IsLinear()) {
      // Fitted in the frequency domain: the weighted residual's excess over the estimate's own
      // noise floor at least halves, in magnitude and in phase.
      CHECK(s.frf_after.ExcessDb() < 0.5 * s.frf_before.ExcessDb());
      CHECK(s.frf_after.ExcessDeg() < 0.5 * s.frf_before.ExcessDeg());
    } else {
      // Fitted in the time domain: the simulation error's excess over the sensor noise halves.
      const double floor = identification::VirtualLabOptions{}.noise_rms / s.time_before.output_std;
      auto excess = [&](double nrmse) { return std::sqrt(std::max(0.0, nrmse * nrmse - floor * floor)); };
      CHECK(excess(s.after.time_nrmse) < 0.5 * excess(s.before.time_nrmse));
    }
  }
}

TEST_CASE("Noise-only records are diagnosed as none for every seed") {
  for (const std::string servo : {"experimental", "tang2018"})
    for (std::uint64_t seed : {101u, 202u, 303u}) {
      const auto s = Run(servo, "none", seed);
      INFO(servo << " seed " << seed << ": " << s.diagnosis.evidence);
      CHECK(s.diagnosis.Name() == "none");
    }
}
