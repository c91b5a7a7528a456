// The diagnosis of missing effects on a chosen structure other than four-pole: the nonlinear
// candidates and the tests of "explained", on records made here (the exact periodic steady state
// of a rational actuator, then the play operator or the friction written out in the test, then
// sensor noise), not by the library.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include <unsupported/Eigen/FFT>

#include "identification/identify.hpp"
#include "rational_records.hpp"

namespace {

using rths::identification::Identify;
using rths::identification::IdentifyOptions;
using rths::identification::MakeMeasuredData;
using rths::identification::MeasuredData;
using rths::test::kPi;

// First order plus delay: one real pole at 7 Hz, 3.5 ms.
std::complex<double> LagDelay(std::complex<double> s) {
  return 1.02 / (1.0 + s / (2 * kPi * 7.0)) * std::exp(-s * 0.0035);
}

// The record of LagDelay under low-passed noise with the output passed through `effect`
// (displacement x and its velocity v, both noise-free), then sensor noise.
template <class Effect>
MeasuredData WithOutputEffect(const MeasuredData& clean, std::uint64_t seed, const Effect& effect) {
  // The velocity of the steady state: the same periodic record differentiated spectrally.
  const int n = static_cast<int>(clean.size());
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, clean.measured);
  for (int b = 0; b < n; ++b) spectrum[b] *= std::complex<double>(0.0, 2 * kPi * 1000.0 * (b <= n / 2 ? b : b - n) / n);
  std::vector<std::complex<double>> v;
  fft.inv(v, spectrum);
  std::mt19937_64 gen(seed + 77);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<double> y(clean.size());
  double out = 0.0;  // the play operator's state
  for (std::size_t k = 0; k < y.size(); ++k) y[k] = effect(clean.measured[k], v[k].real(), out) + noise(gen);
  return MakeMeasuredData(clean.time_s, clean.command, y, "generated");
}

template <class Effect>
MeasuredData WithOutputEffect(std::uint64_t seed, const Effect& effect) {
  return WithOutputEffect(rths::test::Record(LagDelay, seed, 40.0, 1000.0, 20.0, 0.0), seed, effect);
}

// The play operator of width w, written out here: the output follows once x leaves the band.
double Play(double x, double w, double& out) {
  if (x > out + w / 2) out = x - w / 2;
  if (x < out - w / 2) out = x + w / 2;
  return out;
}

}  // namespace

TEST_CASE("The diagnosis on the structure chosen for a lag-delay actuator with backlash finds the backlash and its width", "[structure_diagnosis]") {
  const double width = 0.02;  // of a 0.15 RMS command
  const MeasuredData d = WithOutputEffect(3, [&](double x, double, double& out) { return Play(x, width, out); });
  IdentifyOptions o;
  o.model = "auto";
  const auto s = Identify(d, o);
  REQUIRE(s.structure);
  REQUIRE(s.structure->chosen >= 0);
  INFO(s.structure->message << "; " << s.diagnosis.evidence);
  CHECK_FALSE(s.diagnosis_run);
  CHECK(s.structure_diagnosis_run);
  REQUIRE_FALSE(s.diagnosis.effects.empty());
  const auto& e = s.diagnosis.effects.front().effect;
  CHECK(rths::identification::to_string(e.kind) == "backlash");
  CHECK(e.Param("width") == Approx(width).epsilon(0.05));
  const auto ci = e.Confidence95("width");
  CHECK(ci.first < e.Param("width"));
  CHECK(e.Param("width") < ci.second);
  CHECK(s.structure->model.stable);
  // The prediction with the effect explains the record better than the structure alone.
  CHECK(s.after.time_nrmse < s.before.time_nrmse);
}

TEST_CASE("The diagnosis on the structure chosen for a lag-delay actuator with Coulomb friction finds the friction", "[structure_diagnosis]") {
  const double coulomb = 0.01;
  const MeasuredData d = WithOutputEffect(5, [&](double x, double v, double&) { return x - coulomb * ((v > 0) - (v < 0)); });
  IdentifyOptions o;
  o.model = "auto";
  const auto s = Identify(d, o);
  REQUIRE(s.structure);
  REQUIRE(s.structure->chosen >= 0);
  INFO(s.structure->message << "; " << s.diagnosis.evidence);
  CHECK(s.structure_diagnosis_run);
  REQUIRE_FALSE(s.diagnosis.effects.empty());
  const auto& e = s.diagnosis.effects.front().effect;
  CHECK(rths::identification::to_string(e.kind) == "friction");
  CHECK(e.Param("coulomb") == Approx(coulomb).epsilon(0.1));
}

TEST_CASE("The diagnosis on a chosen structure finds nothing on clean records and calls them explained", "[structure_diagnosis]") {
#ifdef RTHS_SANITIZED
  const int seeds = 1;
#else
  const int seeds = 5;
#endif
  int explained = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const MeasuredData d = WithOutputEffect(20 + seed, [](double x, double, double&) { return x; });
    IdentifyOptions o;
    o.model = "auto";
    const auto s = Identify(d, o);
    REQUIRE(s.structure);
    REQUIRE(s.structure->chosen >= 0);
    INFO("seed " << seed << ": " << s.diagnosis.evidence);
    CHECK(s.structure_diagnosis_run);
    CHECK(s.diagnosis.effects.empty());
    CHECK(s.diagnosis.Name() == (s.diagnosis.explained ? "none" : "unexplained"));
    if (s.diagnosis.explained) ++explained;
    // Each candidate was fitted and tested, none significant.
    CHECK(s.diagnosis.candidates.size() == 2);
    for (const auto& c : s.diagnosis.candidates) CHECK_FALSE(c.significant);
  }
  CHECK(explained == seeds);
}

TEST_CASE("In the time domain the diagnosis on the chosen structure finds the backlash of an earthquake-tracking record", "[structure_diagnosis]") {
  // 20 s of the command of an RTHS test (too few excited bins for the frequency domain) through
  // the lag-delay actuator, its periodic steady state, then the play operator and sensor noise.
  const double fs = 1000.0;
  const std::vector<double> full = rths::test::EarthquakeTrackingCommand(fs);
  const std::vector<double> u(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(20.0 * fs));
  double u2 = 0.0;
  for (double x : u) u2 += x * x;
  const double width = 0.05 * std::sqrt(u2 / static_cast<double>(u.size()));  // 5 % of the command's RMS
  const MeasuredData clean = rths::test::RecordOf(LagDelay, u, fs, 0.0, 1);
  const MeasuredData d = WithOutputEffect(clean, 9, [&](double x, double, double& out) { return Play(x, width, out); });
  IdentifyOptions o;
  o.model = "auto";
  const auto s = Identify(d, o);
  INFO(s.domain_note << "; " << s.diagnosis.evidence);
  CHECK(s.domain == "time");
  REQUIRE(s.structure);
  REQUIRE(s.structure->chosen >= 0);
  CHECK(s.structure_diagnosis_run);
  REQUIRE_FALSE(s.diagnosis.effects.empty());
  const auto& e = s.diagnosis.effects.front().effect;
  CHECK(rths::identification::to_string(e.kind) == "backlash");
  // Within 4 standard deviations of the truth (one record) and 5 %.
  CHECK(std::abs(e.Param("width") - width) < 4.0 * e.std.at("width"));
  CHECK(e.Param("width") == Approx(width).epsilon(0.05));
  CHECK(s.structure->model.stable);
  // The likelihood ratio against the structure alone refitted on the same samples.
  CHECK(s.diagnosis.effects.front().statistic > s.diagnosis.effects.front().threshold);
  CHECK(s.after.time_nrmse < 0.05);
}
