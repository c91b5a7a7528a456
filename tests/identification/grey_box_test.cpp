// Grey box: the named parameters of a loop file's actuator fitted to a record of that actuator
// with other values, the record made by the test's own closed form of the benchmark's plant.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <map>
#include <random>

#include <toml++/toml.h>

#include "identification/frequency_response_estimate.hpp"
#include "identification/grey_box.hpp"
#include "identification/identify.hpp"
#include "model/loop_file.hpp"
#include "rational_records.hpp"

namespace {

using rths::identification::EstimateFrequencyResponse;
using rths::identification::FitLoopParameters;
using rths::identification::SelectFitBand;

const std::string kLoop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_actuator_sdof.toml";

// The benchmark's transfer system (the loop file's expression), written out here.
struct Plant {
  double gain = 1.0261, a1b0 = 2.1283e13, a2 = 4.2297e6, a3 = 3.3, beta1 = 425, beta2 = 9.9976e4, me = 29.13, ce = 114.6,
         ke = 1.19e6, tau = 0.001;
  std::complex<double> operator()(std::complex<double> s) const {
    return gain * a1b0 / ((s * s + beta1 * s + beta2) * ((s + a3) * (me * s * s + ce * s + ke) + a2 * s) + a1b0) *
           std::exp(-s * tau);
  }
};

}  // namespace

TEST_CASE("the grey box recovers the benchmark plant's a3 beta1 and beta2 within their intervals", "[grey_box]") {
  const auto loop = rths::model::ReadLoopFile(kLoop);
  Plant truth;
  truth.a3 = 4.4;        // nominal 3.3, sigma 1.3
  truth.beta1 = 430.0;   // nominal 425, sigma 3.3
  truth.beta2 = 1.03e5;  // nominal 9.9976e4, sigma 3.3e3
  const auto record = rths::test::Record(truth, 7, 30.0, 4096.0, 40.0, 0.0005);
  const auto band = SelectFitBand(EstimateFrequencyResponse(record.command, record.measured, record.sample_rate_hz));
  const auto fit = FitLoopParameters(band, loop, {"a3", "beta1", "beta2"});
  REQUIRE(fit.fitted);
  CHECK(fit.stable);
  const std::map<std::string, double> expected = {{"a3", truth.a3}, {"beta1", truth.beta1}, {"beta2", truth.beta2}};
  for (const auto& p : fit.parameters) {
    INFO(p.name << " = " << p.value << " [" << p.lower_95 << ", " << p.upper_95 << "], truth " << expected.at(p.name));
    // The 95 % interval, widened to about 4 standard deviations for the rare miss.
    CHECK(std::abs(p.value - expected.at(p.name)) < 4.0 * p.std);
    CHECK(p.lower_95 < p.value);
    CHECK(p.value < p.upper_95);
  }
  CHECK(fit.fit_rms_db < 0.1);
}

TEST_CASE("the grey box recovers a3 beta1 and beta2 from a chirp record in the frequency domain", "[grey_box]") {
  const auto loop = rths::model::ReadLoopFile(kLoop);
  Plant truth;
  truth.a3 = 4.4;
  truth.beta1 = 430.0;
  truth.beta2 = 1.03e5;
  // A chirp 0.2-100 Hz (past the plant's pair near 67 Hz), 20 s at 4096 Hz, 10 mm.
  const auto record = rths::test::RecordOf(truth, rths::test::Chirp(20.0, 4096.0, 0.2, 100.0, 0.01), 4096.0, 2e-6, 9);
  const auto band = SelectFitBand(EstimateFrequencyResponse(record.command, record.measured, record.sample_rate_hz));
  const auto fit = FitLoopParameters(band, loop, {"a3", "beta1", "beta2"});
  INFO(fit.message);
  REQUIRE(fit.fitted);
  CHECK(fit.stable);
  const std::map<std::string, double> expected = {{"a3", truth.a3}, {"beta1", truth.beta1}, {"beta2", truth.beta2}};
  for (const auto& p : fit.parameters) {
    INFO(p.name << " = " << p.value << " [" << p.lower_95 << ", " << p.upper_95 << "], truth " << expected.at(p.name));
    CHECK(p.lower_95 < expected.at(p.name));
    CHECK(expected.at(p.name) < p.upper_95);
    // The linear sweep spends 0.4 s below 2 Hz, where a3 (4.4 rad/s) acts: its interval is wide
    // and says so; beta1 and beta2 act near 50 Hz and are placed to a few per cent.
    if (p.name == "a3")
      CHECK(p.upper_95 / p.lower_95 > 2.0);
    else
      CHECK(std::abs(p.value - expected.at(p.name)) < 0.02 * expected.at(p.name));
  }
}

TEST_CASE("the grey box in the time domain recovers a3 beta1 and beta2 from step bang-bang and earthquake-tracking records", "[grey_box]") {
  const auto loop = rths::model::ReadLoopFile(kLoop);
  Plant truth;
  truth.a3 = 4.4;
  truth.beta1 = 430.0;
  truth.beta2 = 1.03e5;
  const double fs = 4096.0;
  std::vector<std::pair<std::string, std::vector<double>>> commands;
  // Steps to random levels every 0.5 s.
  {
    std::mt19937_64 gen(11);
    std::uniform_real_distribution<double> level(-0.01, 0.01);
    std::vector<double> u(static_cast<std::size_t>(6.0 * fs));
    double v = 0.0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      if (k % static_cast<std::size_t>(0.5 * fs) == 0) v = level(gen);
      u[k] = v;
    }
    commands.emplace_back("steps", u);
  }
  commands.emplace_back("bang-bang", rths::test::BangBang(6.0, fs, 1.0, 0.01));
  {
    // The first 12 s of an earthquake-tracking command (mm, to m).
    std::vector<double> u = rths::test::EarthquakeTrackingCommand(fs);
    u.resize(static_cast<std::size_t>(12.0 * fs));
    for (double& x : u) x *= 1e-3;
    commands.emplace_back("earthquake tracking", u);
  }
  for (const auto& [name, u] : commands) {
    const auto record = rths::test::RecordOf(truth, u, fs, 2e-6, 21);
    rths::identification::TimeStructureOptions to;
    double lo = 0, hi = 0;
    const auto fit = rths::identification::FitLoopParametersTime(record, loop, {"a3", "beta1", "beta2"}, to, lo, hi);
    INFO(name << ": " << fit.message);
    REQUIRE(fit.fitted);
    CHECK(fit.stable);
    CHECK(fit.domain == "time");
    const std::map<std::string, double> expected = {{"a3", truth.a3}, {"beta1", truth.beta1}, {"beta2", truth.beta2}};
    for (const auto& p : fit.parameters) {
      INFO(p.name << " = " << p.value << " [" << p.lower_95 << ", " << p.upper_95 << "], truth " << expected.at(p.name));
      CHECK(std::abs(p.value - expected.at(p.name)) < 4.0 * p.std);
      CHECK(std::abs(p.value - expected.at(p.name)) < 0.05 * expected.at(p.name));
    }
  }
}

TEST_CASE("the grey box refuses unknown repeated and inert parameter names", "[grey_box]") {
  const auto loop = rths::model::ReadLoopFile(kLoop);
  const auto record = rths::test::Record(Plant{}, 3, 8.0, 4096.0, 40.0, 0.0005);
  const auto band = SelectFitBand(EstimateFrequencyResponse(record.command, record.measured, record.sample_rate_hz));
  CHECK_THROWS_WITH(FitLoopParameters(band, loop, {"a4"}), Catch::Contains("'a4' is not a parameter"));
  CHECK_THROWS_WITH(FitLoopParameters(band, loop, {"a3", "a3"}), Catch::Contains("named twice"));
  CHECK_THROWS_WITH(FitLoopParameters(band, loop, {}), Catch::Contains("at least one"));
}

TEST_CASE("The grey box's loop file parses back to the same document with the fitted parameter replaced", "[grey_box]") {
  // Strings with quotes, a tab and a backslash, floats below 1 in arrays, integers, booleans,
  // nested and inline tables and an array of tables.
  const std::string text = R"toml(
[actuator]
expression = "k / (s + a)"   # a comment
delay = "tau"
note = "a \"quoted\" name\twith a tab and a \\ backslash"
[parameters]
k = { nominal = 2.0, range = [1.5, 2.5] }
a = { nominal = 30.0 }
tau = { nominal = 0.001, range = [0.0005, 0.0015] }
[structure]
damping_ratio = 0.02
frequencies = [0.25, 1e-07, -0.003]
[specimen]
term = "stiffness"
[specimen.extra]
count = 3
on = true
[[extra]]
x = 1
[[extra]]
x = -2
flags = [true, false]
)toml";
  rths::identification::GreyBoxFit fit;
  fit.names = {"a"};
  rths::identification::StructureParameter q;
  q.name = "a";
  q.value = 31.5;
  q.lower_95 = 30.125;
  q.upper_95 = 32.875;
  fit.parameters = {q};
  const std::string written = rths::identification::FormatGreyBoxLoopFile(text, fit, "rec.csv", "rig.toml");
  INFO(written);
  const toml::table back = toml::parse(written);
  toml::table expected = toml::parse(text);
  expected["parameters"].as_table()->insert_or_assign("a", toml::table{{"nominal", 31.5}, {"range", toml::array{30.125, 32.875}}});
  CHECK(back == expected);
}

TEST_CASE("identify fits the grey box to a bang-bang record as read: the offset and drift with the model", "[grey_box]") {
  // A 1 Hz square wave of 10 mm for 6 s at 4096 Hz (too few excited bins: the time domain), the
  // measurement offset by 2 mm and drifting 0.1 mm/s. Each signal detrended on its own line
  // before the fit left an NRMSE of 0.016 here; the record's own limit is its start (the periodic
  // steady state, against a model at rest before the record) at about 0.002.
  Plant truth;
  truth.a3 = 4.4;
  truth.beta1 = 430.0;
  truth.beta2 = 1.03e5;
  const double fs = 4096.0;
  auto record = rths::test::RecordOf(truth, rths::test::BangBang(6.0, fs, 1.0, 0.01), fs, 2e-6, 6);
  for (std::size_t k = 0; k < record.size(); ++k) record.measured[k] += 0.002 + 1e-4 * record.time_s[k];
  rths::identification::IdentifyOptions o;
  o.model = "loop";
  o.grey_box_loop_file = kLoop;
  o.fit_parameters = {"a3", "beta1", "beta2"};
  const auto s = rths::identification::Identify(record, o);
  INFO(s.domain_note << "; " << s.preprocessing);
  CHECK(s.domain == "time");
  REQUIRE(s.grey_box);
  REQUIRE(s.grey_box->fitted);
  CHECK(s.grey_box->time_nrmse < 0.004);
  const std::map<std::string, double> expected = {{"a3", truth.a3}, {"beta1", truth.beta1}, {"beta2", truth.beta2}};
  for (const auto& p : s.grey_box->parameters) {
    INFO(p.name << " = " << p.value << " [" << p.lower_95 << ", " << p.upper_95 << "], truth " << expected.at(p.name));
    CHECK(std::abs(p.value - expected.at(p.name)) < 4.0 * p.std);
    CHECK(std::abs(p.value - expected.at(p.name)) < 0.02 * expected.at(p.name));
  }
  CHECK_THAT(s.preprocessing, Catch::Contains("offset and drift fitted with the model"));
}
