#include "model/actuator_effects.hpp"

#include <cmath>
#include <complex>

#include <catch2/catch.hpp>

using rths::model::ActuatorEffect;
using rths::model::ActuatorSimulator;
using rths::model::EffectKind;
using rths::model::ServoModel;

namespace {
constexpr double kPi = 3.14159265358979323846;
// The simulator is exact (matrix exponential of a balanced realisation); what is left is
// round-off of ~1e4 steps of a well-conditioned recursion.
constexpr double kExactTolerance = 1e-9;
// Sampled sinusoid through an exact ZOH simulation against G(jw) times the hold's factor: the
// aliases of a 4-pole roll-off at 1024 Hz are below 1e-6 relative for a 5 Hz tone.
constexpr double kSteadyStateTolerance = 1e-4;

double SteadyStateGain(ActuatorSimulator& sim, double f_hz, double fs, std::complex<double>* phase_out) {
  // Least-squares fit of a cos + b sin over the last whole periods after settling.
  const int settle = static_cast<int>(5.0 * fs);
  const int count = static_cast<int>(std::round(10.0 * fs));  // 10 s: whole periods of a 5 Hz tone
  double ca = 0, sa = 0;
  for (int k = 0; k < settle + count; ++k) {
    const double u = std::sin(2 * kPi * f_hz * k / fs);
    const double y = sim.Step(u);  // y((k+1) T)
    if (k >= settle) {
      const double t = (k + 1) / fs;
      ca += y * std::cos(2 * kPi * f_hz * t);
      sa += y * std::sin(2 * kPi * f_hz * t);
    }
  }
  const std::complex<double> h(2 * sa / count, 2 * ca / count);
  *phase_out = h;
  return std::abs(h);
}
}  // namespace

TEST_CASE("Effect specs parse, validate and round-trip") {
  const auto e = ActuatorEffect::Parse("resonance:freq_hz=18,damping_ratio=0.05");
  CHECK(e.kind == EffectKind::kResonance);
  CHECK(e.Param("freq_hz") == 18.0);
  CHECK(ActuatorEffect::Parse(e.ToString()).params == e.params);
  CHECK(ActuatorEffect::Parse("none").kind == EffectKind::kNone);
  CHECK_FALSE(ActuatorEffect::Parse("backlash:width=0.01").IsLinear());
  CHECK_THROWS_AS(ActuatorEffect::Parse("warp:speed=9"), std::invalid_argument);
  CHECK_THROWS_AS(ActuatorEffect::Parse("transport_delay"), std::invalid_argument);
  CHECK_THROWS_AS(ActuatorEffect::Parse("transport_delay:delay_s=-1"), std::invalid_argument);
  CHECK_THROWS_AS(ActuatorEffect::Parse("transport_delay:delay_s=nan"), std::invalid_argument);
  CHECK_THROWS_AS(ActuatorEffect::Parse("extra_lag:pole_hz=5,gain=2"), std::invalid_argument);
  CHECK_THROWS_AS(ActuatorEffect::Parse("resonance:freq_hz=5,damping_ratio=1.5"), std::invalid_argument);
}

TEST_CASE("Frequency factors are the physical models of the effects") {
  const double w = 2 * kPi * 10.0;
  CHECK(std::abs(ActuatorEffect::Parse("transport_delay:delay_s=0.01").FrequencyFactor(w) -
                 std::polar(1.0, -w * 0.01)) < 1e-15);
  CHECK(std::abs(ActuatorEffect::Parse("extra_lag:pole_hz=10").FrequencyFactor(w) -
                 1.0 / std::complex<double>(1.0, 1.0)) < 1e-15);
  CHECK(std::abs(ActuatorEffect::Parse("resonance:freq_hz=10,damping_ratio=0.1").FrequencyFactor(w) -
                 1.0 / std::complex<double>(0.0, 0.2)) < 1e-12);
  CHECK(ActuatorEffect::Parse("backlash:width=1").FrequencyFactor(w) == 1.0);
}

TEST_CASE("The rational factors of the linear effects are their frequency factors") {
  for (const char* spec : {"extra_lag:pole_hz=40", "resonance:freq_hz=25,damping_ratio=0.3", "gain_error:gain=0.95", "backlash:width=1e-5",
                           "noise:rms=1e-6", "transport_delay:delay_s=0.002", "none"}) {
    const auto e = rths::model::ActuatorEffect::Parse(spec);
    const auto tf = e.RationalFactor();
    INFO(spec);
    // The transport delay is not rational: its factor 1 leaves the delay to the plant's delay_s.
    for (double w : {0.0, 3.0, 60.0, 157.0, 900.0}) {
      const std::complex<double> expected = e.kind == rths::model::EffectKind::kTransportDelay ? 1.0 : e.FrequencyFactor(w);
      CHECK(std::abs(tf.FrequencyResponse(w) - expected) <= 1e-12 * std::abs(expected));
    }
  }
}

TEST_CASE("The simulator's DC gain is the gain error and its delay is whole samples exactly") {
  const ServoModel servo = ServoModel::Preset("tang2018");
  ActuatorSimulator gain(servo, {ActuatorEffect::Parse("gain_error:gain=0.9")}, 1024.0);
  double y = 0.0;
  for (int k = 0; k < 4096; ++k) y = gain.Step(1.0);
  CHECK_THAT(y, Catch::Matchers::WithinAbs(0.9, kExactTolerance));
  // A delay of exactly 3 samples shifts the output by 3 samples.
  ActuatorSimulator plain(servo, {}, 1000.0), delayed(servo, {ActuatorEffect::Parse("transport_delay:delay_s=0.003")}, 1000.0);
  std::vector<double> a, b;
  for (int k = 0; k < 500; ++k) {
    const double u = std::sin(0.05 * k) + (k % 37 == 0 ? 1.0 : 0.0);
    a.push_back(plain.Step(u));
    b.push_back(delayed.Step(u));
  }
  for (int k = 3; k < 500; ++k) CHECK_THAT(b[k], Catch::Matchers::WithinAbs(a[k - 3], kExactTolerance));
}

TEST_CASE("A fractional delay on the held command matches G(jw) e^{-jw tau} times the hold") {
  const ServoModel servo = ServoModel::Preset("experimental");
  const double fs = 1024.0, f = 5.0, tau = 0.0123;  // 12.6 samples
  const auto effect = ActuatorEffect::Parse("transport_delay:delay_s=0.0123");
  ActuatorSimulator sim(servo, {effect}, fs);
  std::complex<double> h;
  SteadyStateGain(sim, f, fs, &h);
  const double w = 2 * kPi * f, t = 1.0 / fs;
  // Regressed against the sample's own time (k+1)T: G(jw) e^{-jw tau} times the ZOH factor.
  const std::complex<double> hold = (1.0 - std::exp(std::complex<double>(0, -w * t))) / std::complex<double>(0, w * t);
  const std::complex<double> expected = servo.FrequencyResponse(w) * std::polar(1.0, -w * tau) * hold;
  CHECK(std::abs(h - expected) < kSteadyStateTolerance);
}

TEST_CASE("Backlash is the play operator and noise is seeded") {
  const ServoModel servo = ServoModel::Preset("tang2018");
  ActuatorSimulator bl(servo, {ActuatorEffect::Parse("backlash:width=0.2")}, 1024.0), linear(servo, {}, 1024.0);
  // Against an independent play operator on the linear output: output moves only once the input has
  // taken up half the width on either side.
  double play = 0.0;
  for (int k = 0; k < 4096; ++k) {
    const double u = std::sin(2 * kPi * 2.0 * k / 1024.0) * (k < 2048 ? 1.0 : 0.05);
    const double y = linear.Step(u);
    play = std::min(std::max(play, y - 0.1), y + 0.1);
    CHECK_THAT(bl.Step(u), Catch::Matchers::WithinAbs(play, kExactTolerance));
  }
  ActuatorSimulator n1(servo, {ActuatorEffect::Parse("noise:rms=0.01")}, 1024.0, 7),
      n2(servo, {ActuatorEffect::Parse("noise:rms=0.01")}, 1024.0, 7);
  const auto a = n1.Simulate(std::vector<double>(100, 0.0));
  const auto b = n2.Simulate(std::vector<double>(100, 0.0));
  CHECK(a == b);
  CHECK(a[10] != 0.0);
}
