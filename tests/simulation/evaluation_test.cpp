#include "simulation/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "model/loop_file.hpp"
#include "stability/family_monte_carlo.hpp"

using namespace rths;
using namespace rths::simulation;

namespace {

model::LoopDescription SampleController() {
  return model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml");
}

// The first 6 s of El Centro scaled by 0.4, with 2 s of free vibration, at the loop's rate.
GroundMotion ShortRecord(double rate_hz, std::size_t* record_samples) {
  GroundMotion raw = ReadAt2File(std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2");
  raw.acceleration_m_s2.resize(600);
  GroundMotionOptions go;
  go.scale = 0.4;
  go.sample_rate_hz = rate_hz;
  go.pad_s = 2.0;
  *record_samples = RecordSamples(raw, go);
  return PrepareGroundMotion(raw, go);
}

}  // namespace

TEST_CASE("Trial 1 is the nominal plant and trial t the loop Monte Carlo's sample t - 2 of the seed") {
  const model::LoopDescription loop = SampleController();
  std::vector<model::ParameterValues> values;
  const std::vector<PhysicalPlant> plants = TrialPlants(loop, 4, 11, &values);
  REQUIRE(plants.size() == 4);
  REQUIRE(values.size() == 4);
  CHECK(values[0] == loop.NominalValues());
  CHECK(plants[0].plant.den().ascending() == loop.PlantAt().den().ascending());
  const auto laws = stability::LoopDistributions(loop);
  for (std::size_t t = 2; t <= 4; ++t) {
    const std::vector<double> q = stability::DrawParameters(laws, 11, t - 2);
    model::ParameterValues v;
    for (std::size_t i = 0; i < laws.size(); ++i) {
      v[laws[i].name] = q[i];
      CHECK(values[t - 1].at(laws[i].name) == q[i]);
    }
    CHECK(plants[t - 1].plant.den().ascending() == loop.PlantAt(v).den().ascending());
    CHECK(plants[t - 1].impedance.ascending() == loop.ImpedanceAt(v).ascending());  // k_e is shared by the plant and the specimen
  }
  CHECK_THROWS_AS(TrialPlants(loop, 0, 1), std::invalid_argument);
  model::LoopDescription fixed = loop;
  for (auto& p : fixed.parameters) p.sigma = std::nan("");
  CHECK_NOTHROW(TrialPlants(fixed, 1, 1));
  CHECK_THROWS_WITH(TrialPlants(fixed, 2, 1), Catch::Contains("no parameter is uncertain"));
}

TEST_CASE("The trials' outcomes and statistics do not depend on the number of threads") {
  const model::LoopDescription loop = SampleController();
  VirtualRthsOptions o;
  const GroundMotion g = ShortRecord(loop.compensator.sample_rate_hz, &o.record_samples);
  o.keep_histories = false;
  const VirtualRths rths = MakeVirtualRths(loop, std::nullopt, g, o);
  const std::vector<PhysicalPlant> plants = TrialPlants(loop, 5, 3);
  std::vector<EvaluationSummary> runs;
  for (int threads : {1, 2, 3}) {
    EvaluationOptions eo;
    eo.threads = threads;
    runs.push_back(EvaluateTrials(rths, plants, eo));
  }
  for (const auto& s : runs) {
    REQUIRE(s.outcomes.size() == 5);
    for (std::size_t t = 0; t < 5; ++t) {
      CHECK(s.outcomes[t].trial == t + 1);
      CHECK(s.outcomes[t].evaluation.Values() == runs[0].outcomes[t].evaluation.Values());
      CHECK(s.outcomes[t].peak_specimen_force_n == runs[0].outcomes[t].peak_specimen_force_n);
    }
    CHECK(s.mean.Values() == runs[0].mean.Values());
    CHECK(s.std.Values() == runs[0].std.Values());
    CHECK(s.max.Values() == runs[0].max.Values());
  }
  // Trial 1 is the nominal run; the statistics are those of the outcomes.
  const EvaluationSummary& s = runs[0];
  CHECK(s.nominal.Values() == rths.Run(1.0).evaluation.Values());
  CHECK(s.unstable == 0);
  for (std::size_t c = 0; c < 9; ++c) {
    double sum = 0.0, top = -1.0;
    for (const auto& t : s.outcomes) {
      sum += t.evaluation.Values()[c];
      top = std::max(top, t.evaluation.Values()[c]);
    }
    const double mean = sum / 5.0;
    double ss = 0.0;
    for (const auto& t : s.outcomes) ss += (t.evaluation.Values()[c] - mean) * (t.evaluation.Values()[c] - mean);
    // The same sums in the same order: equal to round-off of a few additions.
    CHECK_THAT(s.mean.Values()[c], Catch::Matchers::WithinRel(mean, 1e-12));
    CHECK_THAT(s.std.Values()[c], Catch::Matchers::WithinRel(std::sqrt(ss / 4.0), 1e-9));
    CHECK(s.max.Values()[c] == top);
    CHECK(s.evaluated[c] == 5);
  }
  // The plants differ, so the criteria do.
  CHECK(s.std.J4 > 0.0);
}

TEST_CASE("EvaluateLoopRecord prepares the record at the loop's rate, runs the trials and keeps the nominal run's histories on request") {
  const model::LoopDescription loop = SampleController();
  GroundMotion raw = ReadAt2File(std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2");
  raw.acceleration_m_s2.resize(600);
  const std::vector<PhysicalPlant> plants = TrialPlants(loop, 2, 3);
  RecordEvaluationOptions ro;
  ro.ground_motion.scale = 0.4;
  ro.ground_motion.pad_s = 2.0;
  ro.keep_nominal_histories = true;
  const RecordEvaluation r = EvaluateLoopRecord(loop, std::nullopt, plants, raw, ro);
  // The same trials by hand: ShortRecord is this preparation.
  VirtualRthsOptions o;
  const GroundMotion g = ShortRecord(loop.compensator.sample_rate_hz, &o.record_samples);
  o.keep_histories = false;
  const EvaluationSummary by_hand = EvaluateTrials(MakeVirtualRths(loop, std::nullopt, g, o), plants);
  for (std::size_t t = 0; t < 2; ++t) CHECK(r.summary.outcomes[t].evaluation.Values() == by_hand.outcomes[t].evaluation.Values());
  CHECK(r.ground_motion_scale == 0.4);
  CHECK(r.pga_m_s2 == g.PeakAcceleration());
  CHECK(r.record_samples == o.record_samples);
  CHECK(r.sample_rate_hz == loop.compensator.sample_rate_hz);
  CHECK(r.instrumented);
  // The nominal run with histories is trial 1 (the runs are deterministic).
  REQUIRE(r.nominal_run);
  CHECK(r.nominal_run->evaluation.Values() == r.summary.nominal.Values());
  CHECK(r.nominal_run->histories.measured_displacement.size() == r.nominal_run->steps);
  ro.keep_nominal_histories = false;
  ro.instrumentation_enabled = false;
  const RecordEvaluation ideal = EvaluateLoopRecord(loop, std::nullopt, plants, raw, ro);
  CHECK_FALSE(ideal.nominal_run);
  CHECK_FALSE(ideal.instrumented);
  ro.ground_motion.target_pga_m_s2 = 1.0;  // with scale 0.4: give one of the two
  CHECK_THROWS_WITH(EvaluateLoopRecord(loop, std::nullopt, plants, raw, ro), Catch::Contains("give one of the two"));
}
