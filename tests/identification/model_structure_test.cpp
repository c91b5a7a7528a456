// Model structures other than Eq. (1): parsing, the stable-by-construction fit and the choice by
// held-out validation, on records made here by an independent generator (the exact periodic
// steady state of a rational actuator with a delay, aliases included), not by the library.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <random>
#include <tuple>

#include "identification/frequency_fit.hpp"
#include "identification/frequency_response_estimate.hpp"
#include "identification/identify.hpp"
#include "identification/model_structure.hpp"
#include "rational_records.hpp"

namespace {

using rths::identification::AutoLadder;
using rths::identification::EstimateFrequencyResponse;
using rths::identification::FitBand;
using rths::identification::FitStructure;
using rths::identification::MakeMeasuredData;
using rths::identification::MeasuredData;
using rths::identification::ModelStructure;
using rths::identification::ParseModelStructure;
using rths::identification::SelectFitBand;
using rths::identification::SelectStructure;
using rths::identification::SelectStructureTime;
using rths::identification::StructureSelectionOptions;
using rths::test::Record;
using rths::test::Tf;

constexpr double kPi = 3.14159265358979323846;

FitBand BandOf(const MeasuredData& d) {
  return SelectFitBand(EstimateFrequencyResponse(d.command, d.measured, d.sample_rate_hz));
}

// First order plus delay: one real pole at 7 Hz, 3.5 ms (the shape of a servo-hydraulic press).
std::complex<double> LagDelay(std::complex<double> s) {
  return 1.02 / (1.0 + s / (2 * kPi * 7.0)) * std::exp(-s * 0.0035);
}
// Two poles: 15 Hz, damping 0.55.
std::complex<double> TwoPole(std::complex<double> s) {
  const double w = 2 * kPi * 15.0;
  return 0.98 / (1.0 + 2 * 0.55 * s / w + s * s / (w * w));
}
// Three poles and a zero: a pair at 12 Hz (damping 0.4), a real pole at 9 Hz, a zero at 20 Hz.
std::complex<double> ThreePoleZero(std::complex<double> s) {
  const double w = 2 * kPi * 12.0;
  return (1.0 + s / (2 * kPi * 20.0)) / ((1.0 + 2 * 0.4 * s / w + s * s / (w * w)) * (1.0 + s / (2 * kPi * 9.0)));
}

}  // namespace

TEST_CASE("model structures parse by their tfest-like names and refuse others", "[model_structure]") {
  CHECK(ParseModelStructure("lag-delay").Name() == "lag-delay");
  CHECK(ParseModelStructure("tf:1,0+delay").Name() == "lag-delay");
  CHECK(ParseModelStructure("four-pole").four_pole);
  const ModelStructure s = ParseModelStructure("tf:3,1+delay");
  CHECK(s.poles == 3);
  CHECK(s.zeros == 1);
  CHECK(s.delay);
  CHECK(s.ParameterCount() == 6);
  for (const char* bad : {"tf:", "tf:3", "tf:2,3", "tf:0,0", "tf:9,0", "tf:2,x", "tf:2,0+lag", "lag", "tf:2,0 "})
    CHECK_THROWS_WITH(ParseModelStructure(bad), Catch::Contains("accepted: auto, four-pole, lag-delay"));
}

TEST_CASE("a first-order-plus-delay actuator is fitted stable with its parameters in their intervals", "[model_structure]") {
  const MeasuredData d = Record(LagDelay, 3);
  const FitBand band = BandOf(d);
  const auto fit = FitStructure(band, ParseModelStructure("lag-delay"));
  REQUIRE(fit.fitted);
  CHECK(fit.stable);
  const auto within = [&](const std::string& name, double truth) {
    const auto& p = fit.Parameter(name);
    INFO(name << " = " << p.value << " [" << p.lower_95 << ", " << p.upper_95 << "], truth " << truth);
    // 95 % intervals: allow the rare miss by widening to 4 standard deviations.
    CHECK(std::abs(p.value - truth) < 4.0 * p.std);
    CHECK(std::abs(p.value - truth) < 0.02 * truth);
  };
  within("gain", 1.02);
  within("pole_hz", 7.0);
  within("delay_s", 0.0035);
  CHECK(fit.fit_rms_db < 0.1);
  CHECK(fit.fit_rms_deg < 0.5);
  // The rational part and the delay give back the generator's response in band.
  for (double f : {1.0, 5.0, 15.0}) {
    const std::complex<double> s(0.0, 2 * kPi * f);
    CHECK(std::abs(fit.Response(s.imag()) / LagDelay(s) - 1.0) < 0.01);
    const std::complex<double> rational = fit.Rational()(s) * std::exp(-s * fit.DelaySeconds());
    CHECK(std::abs(rational / fit.Response(s.imag()) - 1.0) < 1e-9);
  }
}

TEST_CASE("a pole far beyond the band is reported as not identified", "[model_structure]") {
  // lag-delay truth fitted with two poles and a delay: the second pole trades with the delay.
  const MeasuredData d = Record(LagDelay, 5);
  const auto fit = FitStructure(BandOf(d), ParseModelStructure("tf:2,0+delay"));
  REQUIRE(fit.fitted);
  CHECK(fit.stable);
  bool any_unidentified = false;
  for (const auto& p : fit.parameters)
    if (!p.identified) any_unidentified = true;
  CHECK(any_unidentified);
}

TEST_CASE("auto picks the generating structure or an equivalent one in at least 9 of 10 seeds", "[model_structure]") {
  struct Case {
    const char* name;
    Tf g;
    std::vector<std::string> accepted;
  };
  const std::vector<Case> cases = {
      {"first order plus delay", LagDelay, {"lag-delay"}},
      {"two poles", TwoPole, {"tf:2,0"}},
      {"three poles and a zero", ThreePoleZero, {"tf:3,1"}},
  };
#ifdef RTHS_SANITIZED
  const int seeds = 2;
#else
  const int seeds = 10;
#endif
  for (const auto& c : cases) {
    int hits = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      const MeasuredData d = Record(c.g, 100 + seed, 30.0);
      const auto sel = SelectStructure(d, BandOf(d), StructureSelectionOptions{});
      REQUIRE(sel.chosen >= 0);
      const auto& chosen = sel.trials[sel.chosen];
      const std::string name = chosen.fit.structure.Name();
      if (std::find(c.accepted.begin(), c.accepted.end(), name) != c.accepted.end()) ++hits;
      // A structure with more parameters is chosen only when it validates better than every simpler one.
      for (const auto& t : sel.trials)
        if (t.fit.fitted && t.fit.stable && t.fit.structure.ParameterCount() < chosen.fit.structure.ParameterCount()) {
          INFO(c.name << " seed " << seed << ": chose " << name << " over " << t.fit.structure.Name());
          CHECK(t.validation_chi2 > chosen.validation_chi2);
          CHECK_FALSE(t.equally_good);
        }
      CHECK(sel.model.stable);
    }
    INFO(c.name << ": " << hits << " of " << seeds);
    CHECK(hits >= seeds - seeds / 10);
  }
}

TEST_CASE("Identify in the time domain returns with and without a progress callback and reports every stage once", "[model_structure]") {
  const MeasuredData d = Record(LagDelay, 9, 8.0);
  rths::identification::IdentifyOptions o;
  o.model = "lag-delay";
  o.domain = "time";
  const auto plain = rths::identification::Identify(d, o);
  CHECK(plain.domain == "time");
  REQUIRE(plain.structure);
  REQUIRE(plain.structure->chosen >= 0);
  CHECK(plain.structure->model.stable);
  std::vector<std::size_t> seen;
  rths::identification::Identify(d, o, [&](std::size_t done, std::size_t total) {
    CHECK(total == rths::identification::kIdentifyStages);
    seen.push_back(done);
  });
  std::vector<std::size_t> expected(rths::identification::kIdentifyStages);
  for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = i + 1;
  CHECK(seen == expected);
}

TEST_CASE("auto on chirp and bang-bang records picks the generating structure", "[model_structure]") {
  // Chirp from 0.2 Hz, 40 s at 1 kHz, in the frequency domain: at least 9 of 10 seeds.
#ifdef RTHS_SANITIZED
  const int seeds = 2;
#else
  const int seeds = 10;
#endif
  // The sweep reaches past each rig's dynamics, as a lab's does: 25 Hz, and 40 Hz for the rig
  // whose zero lies at 20 Hz.
  for (const auto& [name, g, expected, top_hz] : std::vector<std::tuple<std::string, Tf, std::string, double>>{
           {"first order plus delay", LagDelay, "lag-delay", 25.0},
           {"two poles", TwoPole, "tf:2,0", 25.0},
           {"three poles and a zero", ThreePoleZero, "tf:3,1", 40.0}}) {
    int hits = 0;
    std::string chosen_names;
    for (int seed = 1; seed <= seeds; ++seed) {
      const MeasuredData d = rths::test::RecordOf(g, rths::test::Chirp(40.0, 1000.0, 0.2, top_hz, 0.2), 1000.0, 0.002, seed);
      const auto sel = SelectStructure(d, BandOf(d), StructureSelectionOptions{});
      REQUIRE(sel.chosen >= 0);
      if (sel.trials[sel.chosen].fit.structure.Name() == expected) ++hits;
      chosen_names += sel.trials[sel.chosen].fit.structure.Name() + " ";
      CHECK(sel.model.stable);
    }
    INFO(name << " under a chirp: " << hits << " of " << seeds << " (" << chosen_names << ")");
    CHECK(hits >= seeds - seeds / 10);
  }
  // Bang-bang positioning at 0.125 Hz, 16 s at 1 kHz: a few excited bins, the time domain.
  rths::identification::TimeStructureOptions to;
  std::vector<std::tuple<std::string, Tf, std::string>> generators = {{"first order plus delay", LagDelay, "lag-delay"}};
#ifndef RTHS_SANITIZED
  generators.emplace_back("two poles", TwoPole, "tf:2,0");
#endif
  for (const auto& [name, g, expected] : generators) {
    const MeasuredData d = rths::test::RecordOf(g, rths::test::BangBang(16.0, 1000.0, 8.0), 1000.0, 0.002, 5);
    double lo = 0, hi = 0;
    const auto sel = SelectStructureTime(d, AutoLadder(), to, lo, hi);
    REQUIRE(sel.chosen >= 0);
    INFO(name << ": " << sel.message);
    CHECK(sel.trials[sel.chosen].fit.structure.Name() == expected);
    CHECK(sel.model.stable);
    if (expected == "lag-delay") {
      CHECK(sel.model.Parameter("pole_hz").value == Approx(7.0).epsilon(0.02));
      CHECK(sel.model.Parameter("delay_s").value == Approx(0.0035).margin(0.0003));
    }
  }
}

TEST_CASE("auto on an earthquake-tracking record (El Centro through a 2 Hz structure) picks the generating structure", "[model_structure]") {
  const double fs = 1000.0;
  const std::vector<double> u = rths::test::EarthquakeTrackingCommand(fs);
  const MeasuredData d = rths::test::RecordOf(LagDelay, u, fs, 0.002, 17);
  rths::identification::IdentifyOptions o;
  o.model = "auto";
  const auto s = rths::identification::Identify(d, o);
  REQUIRE(s.structure);
  REQUIRE(s.structure->chosen >= 0);
  INFO(s.domain << ": " << s.structure->message << "; " << s.domain_note);
  for (const auto& t : s.structure->trials)
    UNSCOPED_INFO(t.fit.structure.Name() << ": fitted " << t.fit.fitted << " stable " << t.fit.stable << " validation "
                                         << t.validation_chi2 << " equally good " << t.equally_good << " " << t.note << " "
                                         << t.fit.message);
  CHECK(s.structure->model.structure.Name() == "lag-delay");
  const auto& pole = s.structure->model.Parameter("pole_hz");
  const auto& delay = s.structure->model.Parameter("delay_s");
  INFO("pole " << pole.value << " +- " << pole.std << " Hz, delay " << delay.value << " +- " << delay.std << " s");
  // The command's power lies below a few Hz, where the lag and the delay act as one phase delay
  // tau + 1 / (2 pi f_p): that sum is identified, the split only within its (honest) intervals.
  CHECK(delay.value + 1.0 / (2 * kPi * pole.value) == Approx(0.0035 + 1.0 / (2 * kPi * 7.0)).epsilon(0.02));
  CHECK(std::abs(pole.value - 7.0) < 4.0 * pole.std);
  CHECK(std::abs(delay.value - 0.0035) < 4.0 * delay.std);
}

TEST_CASE("The stationarity check of a structure flags a gain that changes between the halves and passes a steady rig", "[model_structure]") {
  const MeasuredData steady = Record(LagDelay, 31, 40.0);
  rths::identification::IdentifyOptions o;
  o.model = "lag-delay";
  const auto s = rths::identification::Identify(steady, o);
  INFO(s.stationarity.message);
  CHECK(s.stationarity.checked);
  CHECK(s.stationarity.stationary);
  // The same command; the second half measured through a 5 % larger gain.
  const auto louder = [](std::complex<double> x) { return 1.05 * LagDelay(x); };
  const MeasuredData other = rths::test::RecordOf(louder, steady.command, steady.sample_rate_hz, 0.002, 32);
  std::vector<double> measured = steady.measured;
  for (std::size_t k = measured.size() / 2; k < measured.size(); ++k) measured[k] = other.measured[k];
  const auto changed = rths::identification::Identify(MakeMeasuredData(steady.time_s, steady.command, measured, "changed"), o);
  INFO(changed.stationarity.message);
  CHECK(changed.stationarity.checked);
  CHECK_FALSE(changed.stationarity.stationary);
  CHECK_THAT(changed.stationarity.message, Catch::Contains("gain"));
}

TEST_CASE("auto on a staircase of steps identifies the three-pole actuator with a zero in the time domain", "[model_structure]") {
  // Steps to random levels every 1.5 s, 18 s at 1 kHz.
  std::mt19937_64 gen(41);
  std::uniform_real_distribution<double> level(-1.0, 1.0);
  std::vector<double> u(18000);
  double v = 0.0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    if (k % 1500 == 0) v = level(gen);
    u[k] = v;
  }
  const MeasuredData d = rths::test::RecordOf(ThreePoleZero, u, 1000.0, 0.002, 43);
  rths::identification::TimeStructureOptions to;
  double lo = 0, hi = 0;
  const auto sel = SelectStructureTime(d, AutoLadder(), to, lo, hi);
  REQUIRE(sel.chosen >= 0);
  INFO(sel.message);
  CHECK(sel.trials[sel.chosen].fit.structure.Name() == "tf:3,1");
  CHECK(sel.model.stable);
  if (sel.model.structure.Name() == "tf:3,1") {
    const std::map<std::string, double> truth = {{"gain", 1.0},      {"freq1_hz", 12.0}, {"damping1", 0.4},
                                                 {"pole_hz", 9.0},  {"zero_c1", 1.0 / (2 * kPi * 20.0)}};
    for (const auto& p : sel.model.parameters) {
      INFO(p.name << " = " << p.value << " +- " << p.std << ", truth " << truth.at(p.name));
      CHECK(std::abs(p.value - truth.at(p.name)) < std::max(4.0 * p.std, 0.01 * std::abs(truth.at(p.name))));
    }
  }
}

namespace {

// `auto` (domain auto) on records of each generator under the excitation `e`, seeds 1..10: the
// generating structure in at least 9 of them, and a structure with more parameters only when it
// validates better than every simpler one.
void ExpectTimeDomainAutoPicksGenerating(const std::string& e) {
  // The excitations labs have, each record 1 kHz with white sensor noise (0.002), fitted with
  // `domain = auto` (their bands hold too few excited bins for the frequency domain).
  const double fs = 1000.0;
  const std::vector<double> earthquake = rths::test::EarthquakeTrackingCommand(fs);
  const auto excitation = [&](const std::string& name, int seed) {
    std::mt19937_64 gen(static_cast<std::uint64_t>(seed));
    if (name == "steps") {  // random levels every 1 to 2 s, 12 s
      std::uniform_real_distribution<double> level(-1.0, 1.0), hold(1.0, 2.0);
      std::vector<double> u(static_cast<std::size_t>(12.0 * fs));
      double v = level(gen), next = hold(gen);
      for (std::size_t k = 0; k < u.size(); ++k) {
        if (k / fs >= next) v = level(gen), next += hold(gen);
        u[k] = v;
      }
      return u;
    }
    if (name == "bang-bang") {  // +-1, period 2 to 4 s, 16 s
      std::uniform_real_distribution<double> period(2.0, 4.0);
      return rths::test::BangBang(16.0, fs, period(gen));
    }
    // 20 s of the earthquake-tracking command from a start of 0 to 4.5 s
    const std::size_t from = static_cast<std::size_t>(0.5 * (seed - 1) * fs);
    return std::vector<double>(earthquake.begin() + from, earthquake.begin() + from + static_cast<std::size_t>(20.0 * fs));
  };
  struct Generator {
    const char* name;
    Tf g;
    std::vector<std::string> accepted;
  };
  const std::vector<Generator> generators = {
      {"first order plus delay", LagDelay, {"lag-delay"}},
      {"two poles", TwoPole, {"tf:2,0"}},
      {"three poles and a zero", ThreePoleZero, {"tf:3,1"}},
  };
#ifdef RTHS_SANITIZED
  const int seeds = 1;
#else
  const int seeds = 10;
#endif
  rths::identification::IdentifyOptions o;
  o.model = "auto";
  for (const auto& g : generators) {
    int hits = 0, false_alarms = 0;
    std::string chosen_names, alarms;
    for (int seed = 1; seed <= seeds; ++seed) {
      const MeasuredData d = rths::test::RecordOf(g.g, excitation(e, seed), fs, 0.002, 500 + seed);
      const auto s = rths::identification::Identify(d, o);
      INFO(g.name << " under " << e << ", seed " << seed << ": " << s.domain_note);
      CHECK(s.domain == "time");
      REQUIRE(s.structure);
      REQUIRE(s.structure->chosen >= 0);
      const auto& sel = *s.structure;
      const auto& chosen = sel.trials[sel.chosen];
      const std::string name = chosen.fit.structure.Name();
      chosen_names += name + " ";
      if (std::find(g.accepted.begin(), g.accepted.end(), name) != g.accepted.end()) ++hits;
      // A structure with more parameters is chosen only when it validates better than every simpler one.
      for (const auto& t : sel.trials)
        if (t.fit.fitted && t.fit.stable && t.fit.structure.ParameterCount() < chosen.fit.structure.ParameterCount()) {
          INFO("chose " << name << " over " << t.fit.structure.Name());
          CHECK(t.validation_chi2 > chosen.validation_chi2);
          CHECK_FALSE(t.equally_good);
        }
      CHECK(sel.model.stable);
      // The diagnosis ran on the chosen structure; a linear record has no nonlinear effect.
      CHECK(s.structure_diagnosis_run);
      if (!s.diagnosis.effects.empty()) ++false_alarms, alarms += s.diagnosis.Name() + " (seed " + std::to_string(seed) + ") ";
    }
    INFO(g.name << " under " << e << ": " << hits << " of " << seeds << " (" << chosen_names << "); false alarms: " << alarms);
    CHECK(hits >= seeds - seeds / 10);
    CHECK(false_alarms <= seeds / 10);
  }
}

}  // namespace

TEST_CASE("auto in the time domain picks the generating structure under random steps in at least 9 of 10 seeds", "[model_structure]") {
  ExpectTimeDomainAutoPicksGenerating("steps");
}

TEST_CASE("auto in the time domain picks the generating structure under bang-bang positioning in at least 9 of 10 seeds", "[model_structure]") {
  ExpectTimeDomainAutoPicksGenerating("bang-bang");
}

TEST_CASE("auto in the time domain picks the generating structure under earthquake tracking in at least 9 of 10 seeds", "[model_structure]") {
  ExpectTimeDomainAutoPicksGenerating("earthquake tracking");
}

TEST_CASE("The time-domain fit is exact for a held command: a first-order actuator with a fractional delay integrated by RK4", "[model_structure]") {
  // x' = (K u(t - tau) - x) wp, u held between samples (ZOH), integrated here by RK4 at 64
  // substeps per sample from rest; random steps every 0.2 to 0.6 s, 12 s at 200 Hz, a pole at
  // 3 Hz, a delay of 2.375 samples (152 substeps: every switch of the delayed input falls on a
  // substep, which RK4 needs to stay exact), sensor noise 0.0005 (SNR about 1000): an independent
  // integration of the held command against the time-domain model's sampled response.
  const double fs = 200.0, T = 1.0 / fs, K = 0.95, wp = 2 * rths::test::kPi * 3.0, tau = 2.375 * T;
  std::mt19937_64 gen(31);
  std::uniform_real_distribution<double> level(-1.0, 1.0), hold(0.2, 0.6);
  const std::size_t n = static_cast<std::size_t>(12.0 * fs);
  std::vector<double> u(n), y(n), t(n);
  double v = level(gen), next = hold(gen);
  for (std::size_t k = 0; k < n; ++k) {
    if (k * T >= next) v = level(gen), next += hold(gen);
    u[k] = v;
    t[k] = k * T;
  }
  const auto input = [&](double time) {  // u(time - tau), held, 0 before the record
    const double s = (time - tau) / T;
    if (s < 0.0) return 0.0;
    return u[std::min(n - 1, static_cast<std::size_t>(std::floor(s + 1e-12)))];
  };
  const auto f = [&](double time, double x) { return (K * input(time) - x) * wp; };
  std::normal_distribution<double> noise(0.0, 0.0005);
  double x = 0.0;
  const int sub = 64;
  const double h = T / sub;
  for (std::size_t k = 0; k < n; ++k) {
    y[k] = x + noise(gen);
    for (int i = 0; i < sub; ++i) {
      const double t0 = k * T + i * h;
      const double k1 = f(t0, x), k2 = f(t0 + h / 2, x + h / 2 * k1), k3 = f(t0 + h / 2, x + h / 2 * k2),
                   k4 = f(t0 + h, x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
  rths::identification::IdentifyOptions o;
  o.model = "lag-delay";
  o.domain = "time";
  const auto s = rths::identification::Identify(MakeMeasuredData(t, u, y, "rk4"), o);
  REQUIRE(s.structure);
  REQUIRE(s.structure->chosen >= 0);
  const auto& m = s.structure->model;
  INFO(m.message << "; " << s.diagnosis.evidence);
  const std::map<std::string, double> truth = {{"gain", K}, {"pole_hz", 3.0}, {"delay_s", tau}};
  for (const auto& [name, value] : truth) {
    const auto& p = m.Parameter(name);
    INFO(name << " = " << p.value << " +- " << p.std << ", truth " << value);
    CHECK(std::abs(p.value - value) < 4.0 * p.std);
  }
  // The residual is the sensor noise: its NRMSE within 10 % of the noise's over the record's RMS.
  double y2 = 0.0;
  for (double yk : y) y2 += yk * yk;
  CHECK(s.after.time_nrmse < 1.1 * 0.0005 / std::sqrt(y2 / static_cast<double>(n)));
  // No nonlinear effect is found in a linear record.
  CHECK(s.structure_diagnosis_run);
  CHECK(s.diagnosis.effects.empty());
}
