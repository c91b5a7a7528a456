#include "identification/identify.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "identification/virtual_lab.hpp"
#include "lab_records.hpp"
#include "model/loop_file.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/virtual_rths.hpp"
#include "well_formed_diagnosis.hpp"

using namespace rths;
using namespace rths::identification;

TEST_CASE("The Pade approximant of a delay matches e^{-jw tau} in the band where margins are decided") {
  const double tau = 0.005;
  const auto tf = PadeDelay(tau, AutomaticPadeOrder(tau));
  // Phase error below 1e-3 rad up to 50 Hz (kPadeBandHz of identify.cpp) for the automatic order.
  constexpr double kPhaseTolerance = 1e-3;
  for (double f : {1.0, 5.0, 20.0, 50.0}) {
    const double w = 2 * 3.14159265358979323846 * f;
    const auto h = tf.FrequencyResponse(w);
    CHECK_THAT(std::abs(h), Catch::Matchers::WithinAbs(1.0, 1e-12));
    CHECK(std::abs(std::arg(h * std::polar(1.0, w * tau))) < kPhaseTolerance);
  }
}

TEST_CASE("Identify on a clean record keeps the four-pole model and its margins") {
  VirtualLabOptions lab;
  lab.duration_s = 60.0;
  const auto servo = model::ServoModel::Preset("experimental");
  const auto s = Identify(GenerateVirtualLabRecord(servo, {}, lab));
  CHECK(s.diagnosis.Name() == "none");
  CHECK(s.margins_after.nominal.ratio == s.margins_before.nominal.ratio);
  // The fitted model's margin is the true servo's: 0.148 at 5 Hz (stiffness), within the fit's
  // precision on 60 s (the response is matched to ~1e-3, which moves the margin by < 0.005).
  constexpr double kMarginTolerance = 0.005;
  CHECK_THAT(s.margins_before.nominal.ratio,
             Catch::Matchers::WithinAbs(ComputeLoopMargins(servo, std::vector<model::ActuatorEffect>{}, LoopScenario{}).nominal.ratio, kMarginTolerance));
  CHECK(s.frf_before.rms_deg < 2.0 * s.frf_before.noise_floor_deg);
}

TEST_CASE("Identify refuses a record shorter than two FFT segments") {
  VirtualLabOptions lab;
  lab.duration_s = 0.2;
  const auto d = GenerateVirtualLabRecord(model::ServoModel::Preset("tang2018"), {}, lab);
  CHECK_THROWS_WITH(Identify(d), Catch::Contains("shorter than two FFT segments"));
}

namespace {
using Factor = std::function<std::complex<double>(std::complex<double>)>;
identification::IdentificationSummary RunSpec(const test::RecordSpec& r) {
  IdentifyOptions o;
  o.diagnosis.include_backlash = o.diagnosis.include_friction = false;
  return Identify(test::MakeRecord(r), o);
}
}  // namespace

TEST_CASE("Strong effects on long low-noise records are not refused and are found") {
  // The refusals: 180 s with 1 um of noise, a resonance at 14-21 Hz with a nearby zero,
  // a gain of 0.90-0.95, a 2 ms delay with a gain of 0.95.
  struct Strong {
    std::string name;
    std::array<double, 4> servo;
    Factor factor;
    std::string first;
  };
  const auto resonance = [](double fr, double fz) {
    return [=](std::complex<double> s) {
      const double wr = 2 * test::kPi * fr, wz = 2 * test::kPi * fz;
      return (1.0 + 0.1 * s / wz + s * s / (wz * wz)) / (1.0 + 0.1 * s / wr + s * s / (wr * wr));
    };
  };
  const std::vector<Strong> cases = {
      {"resonance 14 Hz, zero 15 Hz", test::kExperimental, resonance(14.0, 15.0), "resonance"},
      {"resonance 21 Hz, zero 19 Hz", test::kTang2018, resonance(21.0, 19.0), "resonance"},
      {"gain 0.90", test::kTang2018, [](std::complex<double>) { return std::complex<double>(0.90); }, "gain_error"},
      {"delay 2 ms + gain 0.95", test::kExperimental,
       [](std::complex<double> s) { return 0.95 * std::exp(-0.002 * s); }, "gain_error"},
  };
  std::uint64_t seed = 40;
  for (const auto& c : cases) {
    test::RecordSpec r;
    r.servo = c.servo;
    r.factor = c.factor;
    r.seconds = 180.0;
    r.noise_rms = 0.001;
    r.seed = ++seed;
    const auto s = RunSpec(r);
    INFO(c.name << ": " << s.BriefReport() << "\n" << s.diagnosis.evidence << "\nplain fit: " << s.plain.message);
    CHECK(s.diagnosis.Name() == c.first);
    CHECK(s.diagnosis.explained);
    CHECK(s.margins_after.computed);
  }
}

TEST_CASE("With two equally good explanations the margin after is the more pessimistic one") {
  test::RecordSpec r;
  r.servo = test::kExperimental;
  r.factor = [](std::complex<double> s) { return std::exp(-0.002 * s); };
  r.seed = 77;
  const auto s = RunSpec(r);
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  REQUIRE(!s.diagnosis.ambiguous_models.empty());
  const auto& d = s.diagnosis;
  const auto chosen = ComputeLoopMargins(d.servo, d.Effects(), LoopScenario{});
  double lowest_nominal = chosen.nominal.ratio, lowest_robust = chosen.robust.ratio;
  for (const auto& m : d.ambiguous_models) {
    const auto alt = ComputeLoopMargins(m.servo, m.effects, LoopScenario{});
    lowest_nominal = std::min(lowest_nominal, alt.nominal.ratio);
    lowest_robust = std::min(lowest_robust, alt.robust.ratio);
  }
  CHECK(s.margins_after.nominal.ratio == lowest_nominal);
  CHECK(s.margins_after.robust.ratio == lowest_robust);
}

TEST_CASE("A gain drifting over the record is flagged as non-stationary and a steady one is not") {
  // Gain from 1.0 to 0.9 over the record: a linear, time-varying factor, made here by scaling the
  // response of the steady actuator sample by sample (slow against the actuator's dynamics).
  test::RecordSpec r;
  r.servo = test::kTang2018;
  r.seed = 88;
  r.noise_rms = 0.0;
  auto d = test::MakeRecord(r);
  std::mt19937_64 gen(89);
  std::normal_distribution<double> noise(0.0, 0.002);
  auto drifting = d;
  for (std::size_t k = 0; k < d.size(); ++k) {
    drifting.measured[k] *= 1.0 - 0.1 * static_cast<double>(k) / d.size();
    drifting.measured[k] += noise(gen);
    d.measured[k] += noise(gen);
  }
  IdentifyOptions o;
  o.diagnosis.include_backlash = o.diagnosis.include_friction = false;
  const auto steady = Identify(d, o);
  INFO(steady.stationarity.message);
  CHECK(steady.stationarity.checked);
  CHECK(steady.stationarity.stationary);
  const auto drift = Identify(drifting, o);
  INFO(drift.stationarity.message);
  CHECK(drift.stationarity.checked);
  CHECK_FALSE(drift.stationarity.stationary);
  CHECK(drift.warnings.size() == 1);
}

namespace {

// The MTS press record of the shared lab records (their README.md): 7 preamble lines (the last the
// column row Sample Number, Date/Time, CHANNEL0, CHANNEL1, CHANNEL2, Events), then one row a
// sample at 1 kHz; command = 10 x CHANNEL2 and measured = 10 x CHANNEL0 [mm], as the thesis reads them.
MeasuredData ReadMrDamperRecord() {
  const std::string path = std::string(RTHS_SHARED_DIR) + "/data/lab_records/mts_press_mr_damper_1A.txt";
  std::ifstream in(path);
  REQUIRE(in.good());
  std::string line;
  for (int i = 0; i < 7; ++i) std::getline(in, line);
  std::vector<double> t, u, y;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string f; std::getline(row, f, ',');) fields.push_back(f);
    if (fields.size() < 5) continue;
    t.push_back((std::stod(fields[0]) - 1.0) / 1000.0);
    y.push_back(10.0 * std::stod(fields[2]));
    u.push_back(10.0 * std::stod(fields[4]));
  }
  return MakeMeasuredData(t, u, y, path);
}

// The time-domain candidates of a diagnosis (backlash, friction) in its first round.
int TimeCandidates(const Diagnosis& d) {
  return static_cast<int>(std::count_if(d.candidates.begin(), d.candidates.end(),
                                        [](const CandidateResult& c) { return c.domain == "time"; }));
}

}  // namespace

// The three records below once crashed `rths identify` in the time-domain candidates: their four-pole
// fit is unstable, its time-domain simulation diverges, the fit stopped at once without a Jacobian
// and the effect's covariance was read from an empty matrix.
TEST_CASE("Identify completes on the MR-damper lab record with a well-formed diagnosis") {
  const MeasuredData d = ReadMrDamperRecord();
  REQUIRE(d.size() == 59100);
  const IdentificationSummary s = Identify(d);
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  test::CheckWellFormed(s.diagnosis);
  CHECK(TimeCandidates(s.diagnosis) == 2);
}

TEST_CASE("Identify completes on 70000 samples of a loop virtual RTHS record at 4096 Hz read from its CSV") {
  // `rths simulate --loop studies/loops/benchmark_actuator_sdof.toml --fn 10 --ratio 0.5
  // --damping-ratio 0.2 --ground-motion <El Centro, PEER> --pad 0 --out FILE`: the loop's rate is
  // 4096 Hz; the first 70,000 rows of FILE with their printed precision.
  const model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_actuator_sdof.toml");
  REQUIRE(loop.compensator.sample_rate_hz == 4096.0);
  simulation::GroundMotionOptions go;
  go.sample_rate_hz = loop.compensator.sample_rate_hz;
  go.pad_s = 0.0;
  const auto excitation = simulation::PrepareGroundMotion(
      simulation::ReadAt2File(std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2"), go);
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = loop.compensator.sample_rate_hz;
  o.conventions = loop.sampled_data;
  const simulation::VirtualRths rths(loop.ActuatorAt(), loop.actuator.delay_s, model::Structure{10.0, 0.2},
                                     model::SpecimenTerm::kStiffness, std::nullopt, excitation, o);
  const std::string csv = rths.Run(0.5).HistoriesCsv();
  constexpr int kRows = 70000;
  std::size_t end = 0;
  for (int line = 0; line <= kRows; ++line) end = csv.find('\n', end) + 1;
  const std::string path = std::string(RTHS_BINARY_DIR) + "/identify_loop_virtual_rths_70000.csv";
  std::ofstream(path) << csv.substr(0, end);
  MeasuredDataOptions columns;
  columns.time_column = "time_s";
  columns.command_column = "command_m";
  columns.measured_column = "achieved_displacement_m";
  const MeasuredData d = ReadMeasuredData(path, columns);
  REQUIRE(d.size() == static_cast<std::size_t>(kRows));
  const IdentificationSummary s = Identify(d);
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  test::CheckWellFormed(s.diagnosis);
  CHECK(TimeCandidates(s.diagnosis) == 2);
}

TEST_CASE("Identify completes on a 500-sample 50 Hz step record of a hydraulic cylinder") {
  // A first-order cylinder (corner 3 Hz, exact zero-order-hold response) stepping through
  // 0, 10, -5, 20, 0, 15, -10 mm every 1.43 s, with 0.05 mm of white sensor noise.
  constexpr double kFs = 50.0, kCornerHz = 3.0, kNoiseMm = 0.05;
  constexpr int kSamples = 500;
  const std::vector<double> levels = {0.0, 10.0, -5.0, 20.0, 0.0, 15.0, -10.0};
  const double hold_s = kSamples / kFs / levels.size();
  const double decay = std::exp(-2.0 * test::kPi * kCornerHz / kFs);
  std::mt19937_64 gen(1);
  std::normal_distribution<double> noise(0.0, kNoiseMm);
  std::vector<double> t(kSamples), u(kSamples), y(kSamples);
  double x = 0.0;
  for (int k = 0; k < kSamples; ++k) {
    t[k] = k / kFs;
    u[k] = levels[static_cast<std::size_t>(t[k] / hold_s) % levels.size()];
    y[k] = x + noise(gen);
    x = u[k] + (x - u[k]) * decay;
  }
  // Through the CSV a lab would write (FormatMeasuredData's %.10g): the rounding is part of the record.
  const std::string path = std::string(RTHS_BINARY_DIR) + "/identify_steps_50hz.csv";
  std::ofstream(path) << FormatMeasuredData(MakeMeasuredData(t, u, y, "50 Hz steps"));
  const IdentificationSummary s = Identify(ReadMeasuredData(path));
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  test::CheckWellFormed(s.diagnosis);
  CHECK(TimeCandidates(s.diagnosis) == 2);
}
