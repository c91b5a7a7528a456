#include "simulation/virtual_rths.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "model/loop_file.hpp"
#include "simulation/evaluation_criteria.hpp"
#include "support/eq1_virtual_rths.hpp"
#include "stability/sampled_data_scale_margin.hpp"

using namespace rths;
using namespace rths::simulation;

namespace {

constexpr double kRate = 2000.0;

GroundMotion Burst(double f_hz) { return ZeroPadded(HarmonicGroundMotion(1.0, f_hz, 2.0 / f_hz, kRate), 30.0); }

VirtualRthsOptions Options(int d, const std::string& force) {
  VirtualRthsOptions o;
  o.sample_rate_hz = kRate;
  o.conventions.computation_delay_steps = d;
  o.conventions.specimen_force = force;
  o.keep_histories = false;
  return o;
}

stability::LoopSampledDataOptions SampledDataMarginOptions(int d, const std::string& force) {
  stability::LoopSampledDataOptions o;
  o.sample_rate_hz = kRate;
  o.conventions.computation_delay_steps = d;
  o.conventions.specimen_force = force;
  return o;
}

stability::SampledDataScaleOptions Scale(double scale_max) {
  stability::SampledDataScaleOptions o;
  o.scale_max = scale_max;
  return o;
}

// The public benchmark's 3-storey building (case 1) with its 5th-order plant (studies/loops),
// with a transport delay of 0.0043 s.
model::LoopDescription Benchmark() {
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  loop.actuator.delay_s = 0.0043;
  return loop;
}

}  // namespace

TEST_CASE("The virtual RTHS of an Eq. 1 loop with the default conventions runs the existing virtual RTHS") {
  // Same discrete loop; the actuator runs as a state recursion here and as the difference
  // equation of z G_zoh there: they agree to round-off relative to the response's peak.
  constexpr double kRoundOff = 1e-9;
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion g = Burst(5.0);
  for (auto term : model::AllSpecimenTerms()) {
    Eq1VirtualRthsOptions o;
    o.structure = {5.0, 0.02};
    o.term = term;
    o.ratio = 0.1;  // stable for every term at 5 Hz: both runs complete
    o.sample_rate_hz = kRate;
    o.compensator.sample_rate_hz = kRate;
    const Eq1VirtualRths reference(servo, g, o);
    const auto a = reference.Run();
    VirtualRthsOptions lo = Options(0, "reconstructed");
    lo.keep_histories = true;
    const VirtualRths general(servo.TransferFunction(), 0.0, o.structure, term, std::nullopt, g, lo);
    const auto b = general.Run(0.1);
    REQUIRE(a.stable);
    REQUIRE(a.histories.desired_displacement.size() == b.histories.desired_displacement.size());
    for (std::size_t k = 0; k < b.steps; k += 97)
      CHECK_THAT(b.histories.desired_displacement[k], Catch::Matchers::WithinAbs(a.histories.desired_displacement[k], kRoundOff * a.peak_desired));
    // The figures the command line reports, through the one result type (AsVirtualRthsSummary). An NRMSE
    // divides histories equal to kRoundOff of the peak by an RMS some ten times below the peak.
    constexpr double kNrmseRoundOff = 100.0 * kRoundOff;
    const VirtualRthsSummary c = AsVirtualRthsSummary(a);
    CHECK(c.steps == b.steps);
    CHECK(c.steps_requested == b.steps_requested);
    CHECK(c.conventions == b.conventions);
    CHECK(c.peak_reference == b.peak_reference);  // the same ode5 solution of the same structure
    REQUIRE(b.histories.reference_displacement.size() == b.steps);
    CHECK(c.histories.reference_displacement == b.histories.reference_displacement);
    CHECK_THAT(b.reference_nrmse, Catch::Matchers::WithinAbs(c.reference_nrmse, kNrmseRoundOff));
    CHECK_THAT(b.tracking_peak_error, Catch::Matchers::WithinAbs(c.tracking_peak_error, kRoundOff * a.peak_desired));
    CHECK_THAT(b.tracking_nrmse, Catch::Matchers::WithinAbs(c.tracking_nrmse, kNrmseRoundOff));
  }
}

TEST_CASE("A true actuator's effects in the virtual RTHS of any loop match the Eq. 1 true-actuator simulator") {
  // The reference is simulation::Eq1VirtualRths, whose true actuator is model::ActuatorSimulator: its
  // own balanced state space of the servo and the effects in series, the delay split inside the
  // sample. Here the same true actuator is a loop's physical plant (WithEffects: rational factors
  // in series, delays and backlash added) run by the loop's state recursion.
  const auto model_servo = model::ServoModel::Preset("tang2018");
  const model::ServoModel true_servo(1.04 * model_servo.a3(), 0.97 * model_servo.a2(), model_servo.a1(), 1.06 * model_servo.a0(), "true");
  const GroundMotion g = Burst(5.0);
  const std::vector<std::vector<std::string>> cases = {
      {"transport_delay:delay_s=0.00115"},  // 2.3 samples: whole and fractional
      {"extra_lag:pole_hz=40", "resonance:freq_hz=25,damping_ratio=0.3", "gain_error:gain=0.95", "transport_delay:delay_s=0.0004"},
      {"backlash:width=1e-4"},               // about 2 % of the interface displacement's peak (6 mm)
      {"backlash:width=5e-5", "extra_lag:pole_hz=60"}};
  for (const auto& specs : cases)
    for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kDamping}) {
      std::vector<model::ActuatorEffect> effects;
      std::string name;
      for (const auto& spec : specs) {
        effects.push_back(model::ActuatorEffect::Parse(spec));
        name += spec + " ";
      }
      INFO(name << model::to_string(term));
      Eq1VirtualRthsOptions o;
      o.structure = {5.0, 0.02};
      o.term = term;
      o.ratio = 0.05;
      o.sample_rate_hz = kRate;
      o.compensator.sample_rate_hz = kRate;
      o.true_servo = true_servo;
      o.effects = effects;
      const auto a = Eq1VirtualRths(model_servo, g, o).Run();
      VirtualRthsOptions lo = Options(0, "reconstructed");
      lo.keep_histories = true;
      const VirtualRths general(model_servo.TransferFunction(), 0.0, o.structure, term, std::nullopt, g, lo);
      PhysicalPlant truth;
      truth.plant = true_servo.TransferFunction();
      const auto b = general.Run(o.ratio, WithEffects(truth, effects));
      REQUIRE(a.stable);
      REQUIRE(b.stable);
      REQUIRE(a.histories.desired_displacement.size() == b.histories.desired_displacement.size());
      constexpr double kRoundOff = 1e-9;
      double worst = 0.0;
      for (std::size_t k = 0; k < b.steps; ++k) {
        worst = std::max(worst, std::abs(b.histories.desired_displacement[k] - a.histories.desired_displacement[k]));
        // The reference's achieved displacement is the measured one: without noise, the same.
        worst = std::max(worst, std::abs(b.histories.measured_displacement[k] - a.histories.achieved_displacement[k]));
      }
      INFO("worst difference " << worst << " of a peak " << a.peak_desired);
      CHECK(worst <= kRoundOff * a.peak_desired);
      // The effects change the run: the true plant is not the model's.
      CHECK(std::abs(b.peak_achieved - general.Run(o.ratio).peak_achieved) > 1e-4 * b.peak_achieved);
    }
}

TEST_CASE("Backlash refuses a measured force and a negative width") {
  const auto servo = model::ServoModel::Preset("tang2018");
  PhysicalPlant play;
  play.plant = servo.TransferFunction();
  play.backlash_width = 1e-5;
  const VirtualRths measured(servo.TransferFunction(), 0.0, {3.0, 0.02}, model::SpecimenTerm::kStiffness, std::nullopt, Burst(3.0),
                                 Options(0, "measured"));
  CHECK_THROWS_WITH(measured.Run(0.1, play), Catch::Contains("backlash") && Catch::Contains("measured"));
  play.backlash_width = -1.0;
  const VirtualRths reconstructed(servo.TransferFunction(), 0.0, {3.0, 0.02}, model::SpecimenTerm::kStiffness, std::nullopt, Burst(3.0),
                                      Options(0, "reconstructed"));
  CHECK_THROWS_WITH(reconstructed.Run(0.1, play), Catch::Contains("backlash width"));
}

TEST_CASE("Virtual RTHS of a delayed SDOF loop: stable at 0.95x and unstable at 1.05x the sampled-data margin") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const double tau = 2.3e-3;  // 4.6 samples: whole and fractional
  for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass})
    for (const char* force : {"reconstructed", "measured"})
      for (int d : {0, 1}) {
        const model::Structure st{3.0, 0.02};
        const auto m = stability::ComputeSampledDataScaleMargin(
            stability::BuildSdofSampledDataLoop(servo.TransferFunction(), tau, st, term, std::nullopt, SampledDataMarginOptions(d, force)), Scale(1.0));
        REQUIRE(m.limited);
        const VirtualRths rths(servo.TransferFunction(), tau, st, term, std::nullopt, Burst(3.0), Options(d, force));
        INFO(model::to_string(term) << " " << force << " d " << d << ": margin " << m.ratio);
        const auto below = rths.Run(0.95 * m.ratio), above = rths.Run(std::min(1.05 * m.ratio, 0.999));
        INFO(below.BriefReport() << " / " << above.BriefReport());
        CHECK(below.stable);
        CHECK_FALSE(above.stable);
      }
}

TEST_CASE("Virtual RTHS of an MDOF loop: stable at 0.95x and unstable at 1.05x the sampled-data specimen scale margin") {
  const auto loop = Benchmark();
  for (const char* force : {"reconstructed", "measured"})
    for (int d : {0, 2}) {
      const auto m = stability::ComputeSampledDataScaleMargin(
          stability::BuildMdofSampledDataLoop(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt,
                                              SampledDataMarginOptions(d, force)),
          Scale(10.0));
      REQUIRE(m.limited);
      const VirtualRths rths(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt, Burst(2.0),
                                 Options(d, force));
      INFO(force << " d " << d << ": margin " << m.ratio << " at " << m.crossing_frequency_hz << " Hz");
      const auto below = rths.Run(0.95 * m.ratio), above = rths.Run(1.05 * m.ratio);
      INFO(below.BriefReport() << " / " << above.BriefReport());
      CHECK(below.stable);
      CHECK_FALSE(above.stable);
    }
}

TEST_CASE("The loop virtual RTHS refuses an excitation at another rate and a measured force it cannot sample") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion slow = HarmonicGroundMotion(1.0, 1.0, 1.0, 1000.0);
  CHECK_THROWS_AS(VirtualRths(servo.TransferFunction(), 0.0, {2.0, 0.02}, model::SpecimenTerm::kMass, std::nullopt, slow,
                                  Options(0, "reconstructed")),
                  std::invalid_argument);
  const lti::TransferFunction g1(lti::Polynomial{9.0e6, 1.2e4, 30.0}, lti::Polynomial{9.0e6, 1.2e5, 450.0, 1.0});
  CHECK_THROWS_AS(VirtualRths(g1, 0.0, {2.0, 0.02}, model::SpecimenTerm::kMass, std::nullopt, Burst(2.0), Options(0, "measured")),
                  std::invalid_argument);
}

namespace {

const std::string kElCentro = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";

model::LoopDescription SampleController(int benchmark_case = 1) {
  return model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case" + std::to_string(benchmark_case) +
                             "_sample_controller.toml");
}

// The benchmark's plant written as its differential equations, the state [v, v', x, x', x'']: the
// servo valve v'' + beta1 v' + beta2 v = gain u - x, the actuator with the specimen
// ((s + a3)(me s^2 + ce s + ke) + a2 s) x = a1b0 v; the load cell reads me x'' + ce x' + ke x.
struct BenchmarkPlant {
  double gain, a1b0, a2, a3, beta1, beta2, me, ce, ke;
  explicit BenchmarkPlant(const model::ParameterValues& p)
      : gain(p.at("gain")), a1b0(p.at("a1b0")), a2(p.at("a2")), a3(p.at("a3")), beta1(p.at("beta1")), beta2(p.at("beta2")), me(p.at("me")),
        ce(p.at("ce")), ke(p.at("ke")) {}
  std::array<double, 5> Derivative(const std::array<double, 5>& s, double u) const {
    const double v = s[0], dv = s[1], x = s[2], dx = s[3], ddx = s[4];
    return {dv, gain * u - x - beta1 * dv - beta2 * v, dx, ddx,
            (a1b0 * v - (ce + a3 * me) * ddx - (ke + a3 * ce + a2) * dx - a3 * ke * x) / me};
  }
  // Classical RK4 over `h` with u held.
  void Step(std::array<double, 5>& s, double u, double h) const {
    auto add = [](const std::array<double, 5>& a, const std::array<double, 5>& b, double c) {
      std::array<double, 5> r;
      for (std::size_t i = 0; i < 5; ++i) r[i] = a[i] + c * b[i];
      return r;
    };
    const auto k1 = Derivative(s, u), k2 = Derivative(add(s, k1, h / 2), u), k3 = Derivative(add(s, k2, h / 2), u),
               k4 = Derivative(add(s, k3, h), u);
    for (std::size_t i = 0; i < 5; ++i) s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
  double Force(const std::array<double, 5>& s) const { return me * s[4] + ce * s[3] + ke * s[2]; }
};

// First-order difference equation y_k = (b0 x_k + b1 x_{k-1} - a1 y_{k-1}).
struct FirstOrder {
  double b0, b1, a1, x1 = 0.0, y1 = 0.0;
  double Step(double x) {
    const double y = b0 * x + b1 * x1 - a1 * y1;
    x1 = x;
    y1 = y;
    return y;
  }
};

// Tustin by hand, s = (2/T)(z - 1)/(z + 1). PI kp + ki/s: u_k = u_{k-1} + (kp + ki T/2) e_k + (ki T/2 - kp) e_{k-1}.
FirstOrder TustinPi(double kp, double ki, double T) { return {kp + ki * T / 2.0, ki * T / 2.0 - kp, -1.0}; }
// Lead g (s + z0)/(s + p0): (2/T + p0) y_k + (p0 - 2/T) y_{k-1} = g [(2/T + z0) x_k + (z0 - 2/T) x_{k-1}].
FirstOrder TustinLead(double g, double z0, double p0, double T) {
  const double c = 2.0 / T, d = c + p0;
  return {g * (c + z0) / d, g * (z0 - c) / d, (p0 - c) / d};
}

}  // namespace

TEST_CASE("The virtual RTHS with the benchmark's sample controller matches RK4 on the plant's equations with the controllers held between samples") {
  // Case 1 without instrumentation: the library's exact ZOH recursion of G(s) under the discrete
  // controllers against a second integration written here: RK4 with 16 steps per controller
  // sample on the plant's own differential equations (not its transfer function), the PI and lead
  // discretised by hand, the central difference on the partition and RK4 on the whole structure
  // for the reference. The brief's criterion: J1-J9 within 1 %; the two integrations differ by
  // RK4's error, O((w h)^4) with w h < 0.05 at the plant's fastest pole, so the histories agree far
  // closer (1e-6 of their peak, checked too).
  constexpr double kCriteriaRelTol = 0.01;
  constexpr double kHistoryRelTol = 1e-6;
  constexpr int kSubsteps = 16;
  const model::LoopDescription loop = SampleController(1);
  REQUIRE(loop.sampled_data.specimen_force == "measured");
  REQUIRE(loop.sampled_data.computation_delay_steps == 1);
  const double rate = loop.compensator.sample_rate_hz, T = 1.0 / rate;
  const GroundMotion raw = ReadAt2File(kElCentro);
  GroundMotionOptions go;
  go.scale = 0.4;
  go.sample_rate_hz = rate;
  go.pad_s = 0.0;
  const GroundMotion g = PrepareGroundMotion(raw, go);
  VirtualRthsOptions o;
  o.instrumentation_enabled = false;
  o.record_samples = RecordSamples(raw, go);
  const VirtualRthsSummary lib = MakeVirtualRths(loop, std::nullopt, g, o).Run(1.0);
  REQUIRE(lib.controller);
  REQUIRE_FALSE(lib.instrumentation.enabled);
  REQUIRE(lib.evaluation_samples == g.size());

  // The second integration.
  const BenchmarkPlant plant(loop.NominalValues());
  const auto& st = *loop.mdof;
  REQUIRE(st.interface_dof == 0);
  Eigen::MatrixXd mn = st.mass, cn = st.damping, kn = st.stiffness;
  mn(0, 0) -= plant.me;
  cn(0, 0) -= plant.ce;
  kn(0, 0) -= plant.ke;
  const Eigen::PartialPivLU<Eigen::MatrixXd> lead_matrix(mn / (T * T) + cn / (2.0 * T));
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(3);
  const auto& fb = *loop.controller.feedback;
  const auto& ff = *loop.controller.feedforward;
  FirstOrder pi = TustinPi(fb.kp, fb.ki, T), lead = TustinLead(ff.gain, ff.zero, ff.pole, T);
  std::array<double, 5> s{};
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3), x_prev = x;
  double f_previous = 0.0;
  const std::size_t n = g.size();
  EvaluationSignals e;
  e.sample_time_s = T;
  e.storeys.assign(3, std::vector<double>(n));
  e.measured.resize(n);
  e.target.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double xm = s[2], f = plant.Force(s);
    e.measured[k] = xm;
    e.target[k] = x[0];
    for (int i = 0; i < 3; ++i) e.storeys[static_cast<std::size_t>(i)][k] = x[i];
    Eigen::VectorXd rhs = -st.mass * ones * g.acceleration_m_s2[k] - kn * x + mn * (2.0 * x - x_prev) / (T * T) + cn * x_prev / (2.0 * T);
    rhs[0] -= f_previous;  // the load cell's force one sample late
    const Eigen::VectorXd x_next = lead_matrix.solve(rhs);
    const double u = pi.Step(lead.Step(x_next[0]) - xm);
    for (int j = 0; j < kSubsteps; ++j) plant.Step(s, u, T / kSubsteps);
    x_prev = x;
    x = x_next;
    f_previous = f;
  }
  // The reference: RK4 on M x'' + C x' + K x = -M 1 ag, ag linear between samples.
  const Eigen::MatrixXd minv = st.mass.inverse();
  e.reference.assign(3, std::vector<double>(n));
  Eigen::VectorXd rx = Eigen::VectorXd::Zero(3), rv = rx;
  auto accel = [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& vv, double a) -> Eigen::VectorXd {
    return minv * (-st.damping * vv - st.stiffness * xx) - ones * a;
  };
  for (std::size_t k = 0; k < n; ++k) {
    for (int i = 0; i < 3; ++i) e.reference[static_cast<std::size_t>(i)][k] = rx[i];
    const double a0 = g.acceleration_m_s2[k], a1 = k + 1 < n ? g.acceleration_m_s2[k + 1] : 0.0;
    const double h = T / kSubsteps;
    for (int j = 0; j < kSubsteps; ++j) {
      auto a_at = [&](double frac) { return a0 + (a1 - a0) * (j + frac) / kSubsteps; };
      const Eigen::VectorXd k1x = rv, k1v = accel(rx, rv, a_at(0.0));
      const Eigen::VectorXd k2x = rv + h / 2 * k1v, k2v = accel(rx + h / 2 * k1x, rv + h / 2 * k1v, a_at(0.5));
      const Eigen::VectorXd k3x = rv + h / 2 * k2v, k3v = accel(rx + h / 2 * k2x, rv + h / 2 * k2v, a_at(0.5));
      const Eigen::VectorXd k4x = rv + h * k3v, k4v = accel(rx + h * k3x, rv + h * k3v, a_at(1.0));
      rx += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
      rv += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
  const EvaluationCriteria mine = ComputeEvaluationCriteria(e);
  const auto a = lib.evaluation.Values(), b = mine.Values();
  for (std::size_t i = 0; i < 9; ++i) {
    INFO("J" << i + 1 << ": library " << a[i] << ", RK4 " << b[i]);
    REQUIRE(std::isfinite(b[i]));
    CHECK_THAT(a[i], Catch::Matchers::WithinRel(b[i], kCriteriaRelTol));
  }
  CHECK(lib.evaluation.J1 == mine.J1);  // a whole number of samples
  const auto& h = lib.histories;
  double peak = 0.0, err = 0.0, ref_err = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    peak = std::max(peak, std::abs(e.measured[k]));
    err = std::max(err, std::abs(h.achieved_displacement[k] - e.measured[k]));
    for (std::size_t i = 0; i < 3; ++i) {
      err = std::max(err, std::abs(h.storey_displacement[i][k] - e.storeys[i][k]));
      ref_err = std::max(ref_err, std::abs(h.reference_storey_displacement[i][k] - e.reference[i][k]));
    }
  }
  INFO("peak " << peak << ", largest difference " << err << ", reference " << ref_err);
  CHECK(err <= kHistoryRelTol * peak);
  CHECK(ref_err <= kHistoryRelTol * peak);
}

TEST_CASE("Sensor noise has the RMS of its power over the controller period, the same realisation in every run") {
  // The benchmark's noise powers over T = 1/4096 s: 6.25e-14 * 4096 m^2 and 1.16e-3 * 4096 N^2 per
  // sample. 50 s are 204,800 samples: the sample RMS of a normal sequence has a relative standard
  // error of 1/sqrt(2 N) = 0.16 %, so 2 % is over 12 standard errors.
  constexpr double kRmsRelTol = 0.02;
  model::LoopDescription loop = SampleController(1);
  loop.instrumentation.converter_range.reset();
  loop.instrumentation.converter_resolution.reset();  // the noise alone, no quantisation
  const double T = 1.0 / loop.compensator.sample_rate_hz;
  const GroundMotion g = HarmonicGroundMotion(0.5, 2.0, 50.0, loop.compensator.sample_rate_hz);
  VirtualRthsOptions o;
  const VirtualRths rths = MakeVirtualRths(loop, std::nullopt, g, o);
  const VirtualRthsSummary s = rths.Run(1.0);
  REQUIRE(s.instrumentation.enabled);
  REQUIRE(s.steps == g.size());
  double sx = 0.0, sf = 0.0, mean_x = 0.0;
  for (std::size_t k = 0; k < s.steps; ++k) {
    const double nx = s.histories.measured_displacement[k] - s.histories.achieved_displacement[k];
    const double nf = s.histories.specimen_force[k] - s.histories.physical_force[k];  // scale 1: the load cell's noise
    sx += nx * nx;
    sf += nf * nf;
    mean_x += nx;
  }
  const double n = static_cast<double>(s.steps);
  CHECK_THAT(std::sqrt(sx / n), Catch::Matchers::WithinRel(std::sqrt(6.25e-14 / T), kRmsRelTol));
  CHECK_THAT(std::sqrt(sf / n), Catch::Matchers::WithinRel(std::sqrt(1.16e-3 / T), kRmsRelTol));
  // Zero mean: the sample mean of N draws has the standard error RMS / sqrt(N); 5 of them.
  CHECK(std::abs(mean_x / n) < 5.0 * std::sqrt(6.25e-14 / T) / std::sqrt(n));
  // The same seed gives the same noise in every run (a trial changes only the plant); another seed
  // another realisation.
  const VirtualRthsSummary again = rths.Run(1.0);
  CHECK(again.histories.measured_displacement == s.histories.measured_displacement);
  loop.instrumentation.noise_seed = 2;
  const VirtualRthsSummary other = MakeVirtualRths(loop, std::nullopt, g, o).Run(1.0);
  CHECK(other.histories.measured_displacement != s.histories.measured_displacement);
  // Without instrumentation the measurement is the plant's displacement.
  o.instrumentation_enabled = false;
  const VirtualRthsSummary ideal = MakeVirtualRths(loop, std::nullopt, g, o).Run(1.0);
  CHECK(ideal.histories.measured_displacement == ideal.histories.achieved_displacement);
  CHECK_FALSE(ideal.instrumentation.enabled);
}

TEST_CASE("The converters quantise to their resolution and saturate at their range") {
  // A constructed case: coarse converters (0.04 mm steps, +-0.4 mm; the force in 5 N steps up to
  // +-300 N) on the benchmark's loop under a 3 m/s^2 harmonic motion whose response exceeds both.
  model::LoopDescription loop = SampleController(1);
  auto& ins = loop.instrumentation;
  ins.displacement_noise_power.reset();
  ins.force_noise_power.reset();
  constexpr double kRange = 4e-4, kStep = 4e-5;
  ins.converter_range = kRange;
  ins.converter_resolution = kStep;
  ins.force_converter_range = 300.0;
  ins.force_converter_resolution = 5.0;
  const GroundMotion g = HarmonicGroundMotion(3.0, 2.0, 4.0, loop.compensator.sample_rate_hz);
  const VirtualRthsSummary s = MakeVirtualRths(loop, std::nullopt, g, VirtualRthsOptions{}).Run(1.0);
  const auto& h = s.histories;
  // On the grid: |v / q - round(v / q)| is round-off, a few ulp of v / q (below 1e4 here).
  constexpr double kOnGrid = 1e-9;
  auto on_grid = [](double v, double q) { return std::abs(v / q - std::round(v / q)) < kOnGrid; };
  std::size_t saturated = 0, force_saturated = 0;
  for (std::size_t k = 0; k < s.steps; ++k) {
    const double xm = h.measured_displacement[k], u = h.command[k], f = h.specimen_force[k], x = h.achieved_displacement[k];
    INFO("sample " << k << ": x_m " << xm << " (plant " << x << "), u " << u << ", f " << f);
    REQUIRE(std::abs(xm) <= kRange);
    REQUIRE(std::abs(u) <= kRange);
    REQUIRE(std::abs(f) <= 300.0);
    REQUIRE(on_grid(xm, kStep));
    REQUIRE(on_grid(u, kStep));
    REQUIRE(on_grid(f, 5.0));
    if (std::abs(x) > kRange + kStep / 2) {
      ++saturated;
      REQUIRE(std::abs(xm) == kRange);
    } else if (std::abs(x) < kRange - kStep / 2) {
      REQUIRE(std::abs(xm - x) <= kStep / 2 * (1.0 + 1e-9));  // the nearest step
    }
    if (std::abs(h.physical_force[k]) > 300.0 + 2.5) {
      ++force_saturated;
      REQUIRE(std::abs(f) == 300.0);
    }
  }
  CHECK(saturated > 0);
  CHECK(force_saturated > 0);
}

TEST_CASE("Without a controller or instrumentation the loop file's virtual RTHS is the transfer system's, and the MDOF reference fills J4-J9") {
  // benchmark_case1.toml has neither: MakeVirtualRths runs ActuatorAt (= PlantAt) exactly as
  // the constructor with it does.
  model::LoopDescription loop = Benchmark();
  loop.compensator.sample_rate_hz = loop.controller.sample_rate_hz = kRate;
  const GroundMotion g = Burst(2.0);
  VirtualRthsOptions o = Options(0, "reconstructed");
  o.keep_histories = true;
  const VirtualRthsSummary a = MakeVirtualRths(loop, std::nullopt, g, o).Run(0.5);
  const VirtualRthsSummary b =
      VirtualRths(loop.ActuatorAt(), loop.actuator.delay_s, *loop.mdof, loop.ImpedanceAt(), std::nullopt, g, o).Run(0.5);
  CHECK(a.histories.desired_displacement == b.histories.desired_displacement);
  CHECK(a.histories.command == a.histories.target);
  CHECK_FALSE(a.controller);
  REQUIRE(a.peak_reference_storey_displacement.size() == 3);
  CHECK(std::isfinite(a.evaluation.J9));
  CHECK(a.evaluation_samples > 0);
  CHECK(std::isnan(a.peak_specimen_force_n) == false);
  CHECK(std::isnan(a.force_capacity_n));
  CHECK_FALSE(a.capacity_exceeded);
}

TEST_CASE("A trial's plant changes the run and the nominal plant given again reproduces it and the force capacity is reported but not enforced") {
  model::LoopDescription loop = SampleController(1);
  loop.instrumentation.force_capacity_n = 1000.0;  // below the peak force of this motion
  const GroundMotion g = HarmonicGroundMotion(1.5, 2.0, 3.0, loop.compensator.sample_rate_hz);
  VirtualRthsOptions o;
  o.keep_histories = false;
  const VirtualRths rths = MakeVirtualRths(loop, std::nullopt, g, o);
  const VirtualRthsSummary nominal = rths.Run(1.0);
  const VirtualRthsSummary same = rths.Run(1.0, PhysicalPlantAt(loop));
  CHECK(same.evaluation.J2 == nominal.evaluation.J2);
  CHECK(same.peak_specimen_force_n == nominal.peak_specimen_force_n);
  model::ParameterValues stiff = loop.NominalValues();
  stiff["ke"] *= 1.1;
  const VirtualRthsSummary other = rths.Run(1.0, PhysicalPlantAt(loop, stiff));
  CHECK(other.evaluation.J2 != nominal.evaluation.J2);
  CHECK(nominal.capacity_exceeded);
  CHECK(nominal.peak_specimen_force_n > 1000.0);
  CHECK(nominal.capacity_exceeded_at_s > 0.0);
  CHECK(nominal.steps == g.size());  // the run went on
}
