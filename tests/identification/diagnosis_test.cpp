#include "identification/diagnosis.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "identification/identify.hpp"
#include "lab_records.hpp"
#include "well_formed_diagnosis.hpp"

using namespace rths;
using namespace rths::identification;
using rths::test::Hold;
using rths::test::RecordSpec;

namespace {

// Records of 60 s at 1024 Hz: long enough for the automatic Welch length (4096 points, 0.25 Hz
// bins, 29 averages) to resolve every effect below, short enough for the tests to stay fast.
constexpr double kRecordSeconds = 60.0;
// Coverage: the true value must lie in the reported 95 % interval in at least 9 of 10 seeds (the
// issue's 90 %). Under the sanitizers (every call about ten times slower) two seeds, one covered:
// that build looks for memory and undefined-behaviour errors, the release build for the coverage.
#ifdef RTHS_SANITIZED
constexpr int kSeeds = 2;
constexpr int kMinCovered = 1;
#else
constexpr int kSeeds = 10;
constexpr int kMinCovered = 9;
#endif

using Factor = std::function<std::complex<double>(std::complex<double>)>;

Factor Delay(double tau) {
  return [tau](std::complex<double> s) { return std::exp(-s * tau); };
}
Factor Gain(double g) {
  return [g](std::complex<double>) { return std::complex<double>(g); };
}
Factor Lag(double pole_hz) {
  return [pole_hz](std::complex<double> s) { return 1.0 / (1.0 + s / (2 * test::kPi * pole_hz)); };
}
Factor Resonance(double fr, double zr, double fz = 0.0, double zz = 0.0) {
  return [=](std::complex<double> s) {
    const double wr = 2 * test::kPi * fr;
    std::complex<double> num = 1.0;
    if (fz > 0.0) {
      const double wz = 2 * test::kPi * fz;
      num = 1.0 + 2 * zz * s / wz + s * s / (wz * wz);
    }
    return num / (1.0 + 2 * zr * s / wr + s * s / (wr * wr));
  };
}
Factor Product(Factor a, Factor b) {
  return [a, b](std::complex<double> s) { return a(s) * b(s); };
}

InterSample ToInterSample(Hold h) {
  return h == Hold::kZoh ? InterSample::kZeroOrderHold
                         : h == Hold::kFoh ? InterSample::kFirstOrderHold : InterSample::kBandLimited;
}

IdentificationSummary Run(const RecordSpec& r, bool nonlinear_candidates = true) {
  IdentifyOptions o;
  o.fit.intersample = ToInterSample(r.hold);
  o.diagnosis.include_backlash = o.diagnosis.include_friction = nonlinear_candidates;
  o.check_stationarity = false;
  return Identify(test::MakeRecord(r), o);
}

RecordSpec Spec(const std::array<double, 4>& servo, Factor f, Hold hold, std::uint64_t seed) {
  RecordSpec r;
  r.servo = servo;
  r.factor = std::move(f);
  r.hold = hold;
  r.seconds = kRecordSeconds;
  r.seed = seed;
  return r;
}

// The effect of that kind in the diagnosis, or in an explanation it reports as equally good
// (ambiguous_with), or nullptr.
const IdentifiedEffect* Find(const Diagnosis& d, Candidate kind) {
  for (const auto& e : d.effects)
    if (e.effect.kind == kind) return &e.effect;
  for (const auto& m : d.ambiguous_models)
    for (const auto& e : m.effects)
      if (e.kind == kind) return &e;
  return nullptr;
}

// Each candidate is found (named, or reported as an equally good explanation), the record
// explained, with the truth in its 95 % interval in >= 9 of 10 seeds, on both actuators, for one
// intersample convention.
struct Truth {
  std::array<double, 4> servo;
  double value;
  Factor factor;
};

void CheckCoverage(Candidate kind, const std::string& parameter, const std::vector<Truth>& truths, Hold hold) {
  for (const auto& [servo, truth, factor] : truths) {
    int covered = 0;
    for (int seed = 1; seed <= kSeeds; ++seed) {
      const auto s = Run(Spec(servo, factor, hold, 100 + seed), false);
      INFO("seed " << seed << ": " << s.BriefReport() << "\n" << s.diagnosis.evidence);
      REQUIRE(!s.diagnosis.effects.empty());
      CHECK(s.diagnosis.explained);
      const IdentifiedEffect* e = Find(s.diagnosis, kind);
      REQUIRE(e != nullptr);
      const auto [lo, hi] = e->Confidence95(parameter);
      if (lo <= truth && truth <= hi) ++covered;
    }
    INFO(to_string(kind) << " " << parameter << " = " << truth << ", actuator a0 = " << servo[3]);
    CHECK(covered >= kMinCovered);
  }
}

}  // namespace

TEST_CASE("Chi-square quantiles match their closed forms and tables") {
  // chi^2_1 at 1e-6: z_{5e-7}^2 = 4.891638^2; chi^2_2: -2 ln(1e-6); chi^2_3, chi^2_4 at 0.05 from the
  // standard tables (7.8147, 9.4877), chi^2_3 at 1e-6 = 30.664 (Wilson-Hilferty gives 30.6).
  CHECK_THAT(ChiSquareQuantile(1, 1e-6), Catch::Matchers::WithinRel(23.928, 1e-4));
  CHECK_THAT(ChiSquareQuantile(2, 1e-6), Catch::Matchers::WithinRel(27.631, 1e-4));
  CHECK_THAT(ChiSquareQuantile(1, 0.05), Catch::Matchers::WithinRel(3.8415, 1e-4));
  CHECK_THAT(ChiSquareQuantile(3, 0.05), Catch::Matchers::WithinRel(7.8147, 1e-4));
  CHECK_THAT(ChiSquareQuantile(4, 0.05), Catch::Matchers::WithinRel(9.4877, 1e-4));
  CHECK_THAT(ChiSquareQuantile(3, 1e-6), Catch::Matchers::WithinRel(30.664, 1e-3));
  CHECK_THAT(NormalUpperQuantile(0.025), Catch::Matchers::WithinRel(1.959964, 1e-6));
}

TEST_CASE("A transport delay is covered by its interval under zoh") {
  CheckCoverage(Candidate::kTransportDelay, "delay_s", {{test::kExperimental, 0.003, Delay(0.003)}, {test::kTang2018, 0.003, Delay(0.003)}}, Hold::kZoh);
}
TEST_CASE("A transport delay is covered by its interval under foh") {
  CheckCoverage(Candidate::kTransportDelay, "delay_s", {{test::kExperimental, 0.003, Delay(0.003)}, {test::kTang2018, 0.003, Delay(0.003)}}, Hold::kFoh);
}
TEST_CASE("A transport delay is covered by its interval under bl") {
  CheckCoverage(Candidate::kTransportDelay, "delay_s", {{test::kExperimental, 0.003, Delay(0.003)}, {test::kTang2018, 0.003, Delay(0.003)}}, Hold::kBl);
}
TEST_CASE("A strong gain error of 0.90 is covered by its interval under zoh") {
  CheckCoverage(Candidate::kGainError, "gain", {{test::kExperimental, 0.90, Gain(0.90)}, {test::kTang2018, 0.90, Gain(0.90)}}, Hold::kZoh);
}
TEST_CASE("A strong gain error of 0.90 is covered by its interval under foh") {
  CheckCoverage(Candidate::kGainError, "gain", {{test::kExperimental, 0.90, Gain(0.90)}, {test::kTang2018, 0.90, Gain(0.90)}}, Hold::kFoh);
}
TEST_CASE("A strong gain error of 0.90 is covered by its interval under bl") {
  CheckCoverage(Candidate::kGainError, "gain", {{test::kExperimental, 0.90, Gain(0.90)}, {test::kTang2018, 0.90, Gain(0.90)}}, Hold::kBl);
}
// A lag is identifiable when its pole stands apart from the servo's (from 17 Hz up for Eq. 12 and
// Eq. 22): a pole among the servo's own is largely absorbed by the four-pole part, and what is
// left is the phase slope that a short delay gives as well (then the two are reported as ambiguous).
const std::vector<Truth> kLags = {{test::kExperimental, 4.0, Lag(4.0)}, {test::kTang2018, 4.0, Lag(4.0)}};

TEST_CASE("An extra lag inside the band is covered by its interval under zoh") {
  CheckCoverage(Candidate::kExtraLag, "pole_hz", kLags, Hold::kZoh);
}
TEST_CASE("An extra lag inside the band is covered by its interval under foh") {
  CheckCoverage(Candidate::kExtraLag, "pole_hz", kLags, Hold::kFoh);
}
TEST_CASE("An extra lag inside the band is covered by its interval under bl") {
  CheckCoverage(Candidate::kExtraLag, "pole_hz", kLags, Hold::kBl);
}
TEST_CASE("A resonance with a zero within 10 % of its pole is covered by its interval under zoh") {
  CheckCoverage(Candidate::kResonance, "freq_hz", {{test::kExperimental, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}, {test::kTang2018, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}}, Hold::kZoh);
}
TEST_CASE("A resonance with a zero within 10 % of its pole is covered by its interval under foh") {
  CheckCoverage(Candidate::kResonance, "freq_hz", {{test::kExperimental, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}, {test::kTang2018, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}}, Hold::kFoh);
}
TEST_CASE("A resonance with a zero within 10 % of its pole is covered by its interval under bl") {
  CheckCoverage(Candidate::kResonance, "freq_hz", {{test::kExperimental, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}, {test::kTang2018, 17.0, Resonance(17.0, 0.05, 15.5, 0.05)}}, Hold::kBl);
}

TEST_CASE("Clean records give no false alarm: noise colours, excitations, quantisation, offset and drift") {
  struct Variant {
    std::string name;
    std::function<void(RecordSpec&)> apply;
  };
  const std::vector<Variant> variants = {
      {"white noise, noise excitation", [](RecordSpec&) {}},
      {"pink sensor noise", [](RecordSpec& r) { r.sensor = test::SensorNoise::kPink; }},
      {"low-pass sensor noise", [](RecordSpec& r) { r.sensor = test::SensorNoise::kLowPass; }},
      {"12-bit quantisation", [](RecordSpec& r) { r.quantisation_bits = 12; }},
      {"offset and drift", [](RecordSpec& r) { r.offset = 0.3, r.drift_per_s = 0.002; }},
      {"multisine", [](RecordSpec& r) { r.excitation = test::Excitation::kMultisine; }},
  };
  std::uint64_t seed = 500;
  for (const auto& servo : {test::kExperimental, test::kTang2018})
    for (const auto& v : variants) {
      RecordSpec r = Spec(servo, [](std::complex<double>) { return 1.0; }, Hold::kZoh, ++seed);
      v.apply(r);
      const auto s = Run(r);
      INFO(v.name << ", a0 = " << servo[3] << ": " << s.BriefReport() << "\n" << s.diagnosis.evidence);
      CHECK(s.diagnosis.Name() == "none");
      CHECK(s.diagnosis.explained);
    }
}

TEST_CASE("A chirp record is never given a confident name that leaves it unexplained") {
  // A sweep is not stationary within a Welch segment: windowing input and output of a moving
  // frequency biases H1 by more than its noise (the coherence-based variance does not see it), so
  // the four-pole fit of a clean chirp record stays above the noise floor. The diagnosis must then
  // say that something remains (explained false, naming the failed test), never name an effect as
  // the explanation.
  for (const auto& servo : {test::kExperimental, test::kTang2018}) {
    RecordSpec r = Spec(servo, [](std::complex<double>) { return 1.0; }, Hold::kZoh, 600);
    r.excitation = test::Excitation::kChirp;
    const auto s = Run(r);
    INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
    CHECK((s.diagnosis.effects.empty() || !s.diagnosis.explained));
    if (!s.diagnosis.explained) CHECK_FALSE(s.diagnosis.unexplained_by.empty());
  }
}

TEST_CASE("Two effects at once are both reported: delay + gain, lag + resonance") {
  struct TwoEffects {
    std::string name;
    Factor factor;
    Candidate first, second;
    std::string first_parameter, second_parameter;
    double first_truth, second_truth;
  };
  const std::vector<TwoEffects> cases = {
      {"delay 2 ms + gain 0.95", Product(Delay(0.002), Gain(0.95)), Candidate::kGainError, Candidate::kTransportDelay,
       "gain", "delay_s", 0.95, 0.002},
      {"lag 4 Hz + resonance 20 Hz", Product(Lag(4.0), Resonance(20.0, 0.08)), Candidate::kResonance,
       Candidate::kExtraLag, "freq_hz", "pole_hz", 20.0, 4.0},
  };
  std::uint64_t seed = 700;
  for (const auto& servo : {test::kExperimental, test::kTang2018})
    for (const auto& c : cases) {
      const auto s = Run(Spec(servo, c.factor, Hold::kZoh, ++seed));
      INFO(c.name << ", a0 = " << servo[3] << ": " << s.BriefReport() << "\n" << s.diagnosis.evidence);
      CHECK(s.diagnosis.explained);
      for (const auto& [kind, parameter, truth] : {std::make_tuple(c.first, c.first_parameter, c.first_truth),
                                                   std::make_tuple(c.second, c.second_parameter, c.second_truth)}) {
        const IdentifiedEffect* e = Find(s.diagnosis, kind);
        INFO(to_string(kind));
        REQUIRE(e != nullptr);
        // Within 4 standard deviations: one record, two parameters (the 95 % coverage is the
        // subject of the tests above).
        CHECK(std::abs(e->Param(parameter) - truth) < 4.0 * e->std.at(parameter));
      }
      // Each effect is reported at its value in the final model (all refitted jointly), not at the
      // value of the round that found it: the resonance found first absorbs part of the lag found
      // after it (its frequency was 4 to 9 standard deviations low at that round).
      for (const auto& found : s.diagnosis.effects) {
        const auto in_model = std::find_if(s.diagnosis.linear.effects.begin(), s.diagnosis.linear.effects.end(),
                                           [&](const IdentifiedEffect& e) { return e.kind == found.effect.kind; });
        REQUIRE(in_model != s.diagnosis.linear.effects.end());
        for (const auto& [name, value] : found.effect.params) {
          CHECK(value == in_model->Param(name));
          CHECK(found.effect.std.at(name) == in_model->std.at(name));
        }
      }
    }
}

TEST_CASE("Friction is named friction or unexplained, never another effect that explains the record") {
  std::uint64_t seed = 800;
  for (const auto& servo : {test::kExperimental, test::kTang2018})
    for (const auto& [coulomb, viscous] : {std::make_pair(0.005, 0.0), std::make_pair(0.003, 2e-4)}) {
      RecordSpec r = Spec(servo, [](std::complex<double>) { return 1.0; }, Hold::kZoh, ++seed);
      r.coulomb = coulomb;
      r.viscous_s = viscous;
      const auto s = Run(r);
      INFO("coulomb " << coulomb << ", viscous " << viscous << ", a0 = " << servo[3] << ": " << s.BriefReport()
                      << "\n" << s.diagnosis.evidence);
      CHECK((s.diagnosis.Name() == "friction" || !s.diagnosis.explained));
      if (s.diagnosis.Name() == "friction") {
        const auto& e = s.diagnosis.effects.front().effect;
        // Within 4 standard deviations of the truth (one record per case).
        CHECK(std::abs(e.Param("coulomb") - coulomb) < 4.0 * e.std.at("coulomb"));
      }
    }
}

TEST_CASE("Backlash is named and its width recovered") {
  std::uint64_t seed = 900;
  for (const auto& servo : {test::kExperimental, test::kTang2018}) {
    RecordSpec r = Spec(servo, [](std::complex<double>) { return 1.0; }, Hold::kZoh, ++seed);
    r.backlash_width = 0.02;
    const auto s = Run(r);
    INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
    REQUIRE(s.diagnosis.Name() == "backlash");
    const auto& e = s.diagnosis.effects.front().effect;
    CHECK(std::abs(e.Param("width") - 0.02) < 4.0 * e.std.at("width"));
  }
}

TEST_CASE("A 2 ms delay and a lag at the band edge are reported as ambiguous and the lag as not identified") {
  const auto s = Run(Spec(test::kExperimental, Delay(0.002), Hold::kZoh, 950));
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  REQUIRE(!s.diagnosis.effects.empty());
  const auto& first = s.diagnosis.effects.front();
  CHECK(first.effect.kind == Candidate::kTransportDelay);
  REQUIRE(first.ambiguous_with.size() == 1);
  CHECK(first.ambiguous_with.front() == "extra_lag");
  const IdentifiedEffect* lag = Find(s.diagnosis, Candidate::kExtraLag);
  REQUIRE(lag != nullptr);
  CHECK_FALSE(lag->identified);
  CHECK(std::isinf(lag->Confidence95("pole_hz").second));
}

namespace {

// The estimate, band and plain four-pole fit Identify would give the diagnosis.
struct Prepared {
  FitBand band;
  ModelFit plain;
};
Prepared Prepare(const MeasuredData& data, const WelchOptions& welch = {}) {
  Prepared p;
  p.band = SelectFitBand(EstimateFrequencyResponse(data.command, data.measured, data.sample_rate_hz, welch));
  p.plain = FitFourPole(p.band);
  return p;
}

const CandidateResult& TimeCandidate(const Diagnosis& d, Candidate kind) {
  const auto it = std::find_if(d.candidates.begin(), d.candidates.end(),
                               [&](const CandidateResult& c) { return c.domain == "time" && c.kind == kind; });
  REQUIRE(it != d.candidates.end());
  return *it;
}

}  // namespace

TEST_CASE("The time-domain candidates complete with finite results on a record of 204800 samples") {
  // 200 s at 1024 Hz with backlash, every sample in the time-domain fits; few LM iterations (the
  // length is what is tested, also under the sanitizers).
  RecordSpec r = Spec(test::kExperimental, Gain(1.0), Hold::kZoh, 990);
  r.seconds = 200.0;
  r.backlash_width = 0.02;
  const MeasuredData data = test::MakeRecord(r);
  REQUIRE(data.size() >= 200000);
  const Prepared p = Prepare(data);
  DiagnosisOptions o;
  o.time_samples = static_cast<int>(data.size());
  o.max_effects = 1;
  o.time_max_iterations = 2;
  const Diagnosis d = Diagnose(p.band, p.plain, data, {}, o);
  INFO(d.evidence);
  test::CheckWellFormed(d);
  for (Candidate kind : {Candidate::kBacklash, Candidate::kFriction}) {
    const CandidateResult& c = TimeCandidate(d, kind);
    INFO(c.note);
    CHECK_THAT(c.note, Catch::Contains("time-domain fit of " + std::to_string(data.size() - o.transient_samples) + " samples"));
    CHECK(std::isfinite(c.time_sse));
  }
}

TEST_CASE("An unstable four-pole model to start from makes the time-domain candidates not physical and says why") {
  // Positive coefficients that fail Hurwitz (a3 a2 < a1): the model's simulation diverges, so no
  // time-domain fit can start from it; the diagnosis must say so rather than read a fit that did
  // not run.
  const MeasuredData data = test::MakeRecord(Spec(test::kTang2018, Gain(1.0), Hold::kZoh, 991));
  Prepared p = Prepare(data);
  p.plain.servo = model::ServoModel(100.0, 1.0e4, 1.0e7, 1.0e9);
  REQUIRE_FALSE(p.plain.servo.IsStable());
  p.plain.status = FitStatus::kNotPhysical;
  DiagnosisOptions o;
  o.max_effects = 1;
  o.time_max_iterations = 2;
  const Diagnosis d = Diagnose(p.band, p.plain, data, {}, o);
  INFO(d.evidence);
  test::CheckWellFormed(d);
  CHECK_FALSE(d.explained);
  for (Candidate kind : {Candidate::kBacklash, Candidate::kFriction}) {
    const CandidateResult& c = TimeCandidate(d, kind);
    CHECK_FALSE(c.physical);
    CHECK_FALSE(c.significant);
    CHECK_THAT(c.note, Catch::Contains("not finite"));
  }
}

TEST_CASE("A record too short for the time-domain stretch leaves the nonlinear candidates and test (b) untested") {
  // 160 samples at 64 Hz with a 32-point Welch length (2 Hz bins): 80 are left after the transient
  // (half the record), fewer than the 128 the fits need.
  RecordSpec r = Spec(test::kTang2018, Gain(1.0), Hold::kZoh, 992);
  r.fs = 64.0;
  r.band_hz = 25.0;
  r.seconds = 160.0 / r.fs;
  const MeasuredData data = test::MakeRecord(r);
  WelchOptions welch;
  welch.fft_length = 32;
  FrequencyFitOptions fit;
  fit.min_coherence = 0.0;
  Prepared p;
  p.band = SelectFitBand(EstimateFrequencyResponse(data.command, data.measured, data.sample_rate_hz, welch), fit);
  p.plain = FitFourPole(p.band, fit);
  const Diagnosis d = Diagnose(p.band, p.plain, data, fit);
  INFO(d.evidence);
  test::CheckWellFormed(d);
  CHECK_FALSE(d.explained);
  CHECK_THAT(d.evidence, Catch::Contains("not tested"));
  for (Candidate kind : {Candidate::kBacklash, Candidate::kFriction}) {
    const CandidateResult& c = TimeCandidate(d, kind);
    CHECK_FALSE(c.significant);
    CHECK_THAT(c.note, Catch::Contains("fewer than the 128"));
  }
}
