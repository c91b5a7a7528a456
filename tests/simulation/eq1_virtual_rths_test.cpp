#include "support/eq1_virtual_rths.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "model/rths_loop.hpp"
#include "stability/margins.hpp"
#include "support/eq1_sampled_data.hpp"

using namespace rths;
using namespace rths::simulation;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

const std::string kElCentro = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
constexpr double kRate = 2000.0;  // the paper's controller rate (Section 4.1, 5.1)

// Section 5.2's excitation: El Centro 1940 NS scaled to a PGA of 1 m/s^2, at 2000 Hz, padded with
// 20 s of zeros for the free vibration.
const GroundMotion& ElCentroAt1() {
  static const GroundMotion g = [] {
    GroundMotionOptions o;
    o.target_pga_m_s2 = 1.0;
    o.sample_rate_hz = kRate;
    o.pad_s = 20.0;
    return PrepareGroundMotion(ReadAt2File(kElCentro), o);
  }();
  return g;
}

// A short excitation (two cycles at fn) followed by 30 s of free vibration: enough tail for
// growth rates of 0.01 1/s (fn = 1 Hz at 10 % from the margin) to change the envelope by 30 %.
GroundMotion Burst(double fn_hz) { return ZeroPadded(HarmonicGroundMotion(1.0, fn_hz, 2.0 / fn_hz, kRate), 30.0); }

model::ServoModel SlowPlant() {
  // Eq. 12 with time stretched three times (every pole divided by 3): a plant slow enough for the
  // damping term to have a margin below 0.9 at 10 Hz.
  const auto t = model::ServoModel::Preset("tang2018");
  const double a = 1.0 / 3.0;
  return model::ServoModel(t.a3() * a, t.a2() * a * a, t.a1() * a * a * a, t.a0() * a * a * a * a, "slow plant");
}

Eq1VirtualRthsOptions Options(double fn_hz, model::SpecimenTerm term) {
  Eq1VirtualRthsOptions o;
  o.structure = {fn_hz, 0.02};
  o.term = term;
  o.sample_rate_hz = kRate;
  return o;
}

}  // namespace

TEST_CASE("Verdict is stable at 0.9 x and unstable at 1.1 x the exact sampled-data margin") {
  // The margin is stability::ComputeSampledDataMargin: the same discrete loop
  // -- integrator, specimen-force filter, ZOH servo -- that the simulation runs.
  struct Case {
    const char* plant;
    model::SpecimenTerm term;
    double fn_hz;
    model::IntegrationScheme scheme;
  };
  using model::IntegrationScheme;
  using model::SpecimenTerm;
  const Case cases[] = {
      {"tang2018", SpecimenTerm::kStiffness, 1.0, IntegrationScheme::kCentralDifference},
      {"tang2018", SpecimenTerm::kStiffness, 5.0, IntegrationScheme::kCentralDifference},
      {"tang2018", SpecimenTerm::kStiffness, 20.0, IntegrationScheme::kCentralDifference},
      {"tang2018", SpecimenTerm::kMass, 5.0, IntegrationScheme::kCentralDifference},
      {"experimental", SpecimenTerm::kStiffness, 5.0, IntegrationScheme::kCentralDifference},
      {"experimental", SpecimenTerm::kStiffness, 10.0, IntegrationScheme::kNewmarkAverageAcceleration},
      {"experimental", SpecimenTerm::kMass, 10.0, IntegrationScheme::kNewmarkAverageAcceleration},
      {"slow", SpecimenTerm::kDamping, 10.0, IntegrationScheme::kCentralDifference},
      {"slow", SpecimenTerm::kStiffness, 2.0, IntegrationScheme::kNewmarkAverageAcceleration},
  };
  for (const Case& c : cases) {
    const model::ServoModel servo = std::string(c.plant) == "slow" ? SlowPlant() : model::ServoModel::Preset(c.plant);
    Eq1VirtualRthsOptions o = Options(c.fn_hz, c.term);
    o.scheme = c.scheme;
    stability::SampledDataOptions so;
    so.sample_rate_hz = kRate;
    so.scheme = c.scheme;
    const auto margin = stability::ComputeSampledDataMargin(o.structure, c.term, servo, std::nullopt, so);
    INFO(c.plant << " " << model::to_string(c.term) << " fn = " << c.fn_hz << " Hz, " << model::to_string(c.scheme)
                 << ": sampled-data margin " << margin.ratio);
    REQUIRE(margin.limited);
    REQUIRE(1.1 * margin.ratio <= 1.0);
    const Eq1VirtualRths rths(servo, Burst(c.fn_hz), o);
    const auto below = rths.Run(0.9 * margin.ratio);
    const auto above = rths.Run(1.1 * margin.ratio);
    INFO("0.9 x: " << below.BriefReport() << "\n1.1 x: " << above.BriefReport());
    REQUIRE(below.stable);
    REQUIRE(below.growth_rate_per_s < 0.0);
    REQUIRE_FALSE(above.stable);
    REQUIRE(above.growth_rate_per_s > 0.0);
  }
}

TEST_CASE("Section 5.2: Eq. 22 at 5 Hz under El Centro is stable at p = 0.08 and unstable at p = 0.20 uncompensated") {
  const auto servo = model::ServoModel::Preset("experimental");
  const Eq1VirtualRths rths(servo, ElCentroAt1(), Options(5.0, model::SpecimenTerm::kStiffness));
  const auto low = rths.Run(0.08);
  const auto high = rths.Run(0.20);
  INFO(low.BriefReport() << "\n" << high.BriefReport());
  REQUIRE(low.stable);
  REQUIRE_FALSE(high.stable);
  // Fig. 14: the stable test follows the structure; the reference peak is the whole structure's.
  REQUIRE(low.peak_reference > 0.0);
  REQUIRE(low.status == Eq1VirtualRthsStatus::kCompleted);
}

TEST_CASE("Section 5.2: p = 0.20 at 5 Hz on Eq. 22 is stable with each of LAE, IC and PLC (18 steps)") {
  const auto servo = model::ServoModel::Preset("experimental");
  for (auto kind : {compensation::CompensatorKind::kLae, compensation::CompensatorKind::kIc, compensation::CompensatorKind::kPlc}) {
    Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
    o.compensator.kind = kind;
    o.compensator.delay_steps = 18;  // Section 5.1: 18 steps at 2000 Hz for Eq. 22
    o.compensator.sample_rate_hz = kRate;
    const Eq1VirtualRths rths(servo, ElCentroAt1(), o);
    const auto s = rths.Run(0.20);
    INFO(compensation::to_string(kind) << ": " << s.BriefReport());
    REQUIRE(s.stable);
    // Fig. 15: compensated tracking is far better than uncompensated (NRMSE ~0.26 without).
    REQUIRE(s.tracking_nrmse < 0.1);
  }
}

TEST_CASE("An undeclared 2 ms transport delay makes p = 0.14 at 5 Hz on Eq. 22 unstable though the analysis says stable") {
  const auto servo = model::ServoModel::Preset("experimental");
  const model::Structure structure{5.0, 0.02};
  // The nominal analysis of the model: both readings allow more than 0.14 (Section 5.2: 0.15).
  const auto continuous =
      stability::ComputeNominalMargin(model::RthsLoop(structure, model::SpecimenTerm::kStiffness, servo).Affine());
  const auto sampled = stability::ComputeSampledDataMargin(structure, model::SpecimenTerm::kStiffness, servo, std::nullopt);
  REQUIRE(continuous.ratio > 0.14);
  REQUIRE(sampled.ratio > 0.14);
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
  const auto as_modelled = Eq1VirtualRths(servo, ElCentroAt1(), o).Run(0.14);
  o.effects.push_back(model::ActuatorEffect::Parse("transport_delay:delay_s=0.002"));
  const auto with_delay = Eq1VirtualRths(servo, ElCentroAt1(), o).Run(0.14);
  INFO("as modelled: " << as_modelled.BriefReport() << "\nwith 2 ms delay: " << with_delay.BriefReport());
  REQUIRE(as_modelled.stable);
  REQUIRE_FALSE(with_delay.stable);
}

TEST_CASE("The true actuator without effects is the continuous servo under a zero-order hold") {
  // With p = 0 the loop is open: the achieved displacement is the servo's response to the held
  // command. Integrate Eq. (1) independently (RK4, 200 substeps a sample) and compare.
  const auto servo = model::ServoModel::Preset("experimental");
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
  const GroundMotion g = HarmonicGroundMotion(1.0, 5.0, 0.5, kRate);
  const auto s = Eq1VirtualRths(servo, g, o).Run(0.0);
  const auto& a = servo.coefficients();  // a3, a2, a1, a0
  double x[4] = {0, 0, 0, 0};
  auto deriv = [&](const double* y, double u, double* d) {
    d[0] = y[1];
    d[1] = y[2];
    d[2] = y[3];
    d[3] = a[3] * (u - y[0]) - a[2] * y[1] - a[1] * y[2] - a[0] * y[3];
  };
  constexpr int kSub = 200;
  const double h = 1.0 / kRate / kSub;
  double worst = 0.0, peak = 0.0;
  for (std::size_t k = 0; k + 1 < s.steps; ++k) {
    const double u = s.histories.command[k];
    for (int j = 0; j < kSub; ++j) {
      double k1[4], k2[4], k3[4], k4[4], t[4];
      deriv(x, u, k1);
      for (int i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k1[i];
      deriv(t, u, k2);
      for (int i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k2[i];
      deriv(t, u, k3);
      for (int i = 0; i < 4; ++i) t[i] = x[i] + h * k3[i];
      deriv(t, u, k4);
      for (int i = 0; i < 4; ++i) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    worst = std::max(worst, std::abs(s.histories.achieved_displacement[k + 1] - x[0]));
    peak = std::max(peak, std::abs(x[0]));
  }
  // RK4 with |p| h < 3e-3 has a relative error ~ (|p| h)^4 per unit time, far below 1e-9; the
  // exact ZOH is exact up to round-off.
  constexpr double kExactHoldRel = 1e-9;
  REQUIRE(worst <= kExactHoldRel * peak);
}

TEST_CASE("With no specimen the desired displacement follows the ode5 reference of the whole structure") {
  // At p = 0 the numerical substructure is the whole structure: central difference against ode5.
  // The central difference's period error (w dt)^2 / 24 (w dt = 0.016 at 5 Hz) keeps the two
  // within a small fraction of the response; 1 % of the RMS is a generous bound.
  constexpr double kSchemeAgreement = 0.01;
  const auto servo = model::ServoModel::Preset("experimental");
  const auto s = Eq1VirtualRths(servo, ElCentroAt1(), Options(5.0, model::SpecimenTerm::kStiffness)).Run(0.0);
  REQUIRE(s.reference_nrmse < kSchemeAgreement);
  REQUIRE(s.stable);
  REQUIRE_THAT(s.peak_desired, WithinRel(s.peak_reference, kSchemeAgreement));
}

TEST_CASE("A sweep gives the same verdicts and figures as single runs") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const Eq1VirtualRths rths(servo, Burst(5.0), Options(5.0, model::SpecimenTerm::kStiffness));
  const std::vector<double> ratios{0.0, 0.05, 0.1, 0.13, 0.2};
  const auto sweep = rths.Sweep(ratios);
  REQUIRE(sweep.size() == ratios.size());
  for (std::size_t i = 0; i < ratios.size(); ++i) {
    const auto single = rths.Run(ratios[i]);
    REQUIRE(sweep[i].stable == single.stable);
    REQUIRE(sweep[i].growth_rate_per_s == single.growth_rate_per_s);
    REQUIRE(sweep[i].peak_desired == single.peak_desired);
    REQUIRE(sweep[i].histories.desired_displacement.empty());
  }
  REQUIRE(sweep.front().stable);
  REQUIRE_FALSE(sweep.back().stable);
}

TEST_CASE("Histories CSV has a header and one row per simulated sample") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto s = Eq1VirtualRths(servo, Burst(5.0), Options(5.0, model::SpecimenTerm::kStiffness)).Run(0.05);
  const std::string csv = s.HistoriesCsv();
  std::istringstream in(csv);
  std::string header;
  std::getline(in, header);
  REQUIRE(header ==
          "time_s,ground_acceleration_m_s2,desired_displacement_m,command_m,achieved_displacement_m,"
          "restoring_force_per_mass_m_s2,reference_displacement_m");
  std::size_t rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  REQUIRE(rows == s.steps);
  REQUIRE(s.steps == s.steps_requested);
}

TEST_CASE("Virtual RTHS rejects a ratio outside 0 to 1, mismatched rates and a too-slow controller") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion g = Burst(5.0);
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
  o.ratio = 1.5;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, g, o), Catch::Contains("ratio = 1.5"));
  o.ratio = -0.1;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, g, o), Catch::Contains("[0, 1]"));
  o.ratio = 0.0;
  const Eq1VirtualRths ok(servo, g, o);
  REQUIRE_THROWS_WITH(ok.Run(2.0), Catch::Contains("[0, 1]"));
  o.term = model::SpecimenTerm::kMass;
  o.ratio = 1.0;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, g, o), Catch::Contains("p < 1"));
  o = Options(5.0, model::SpecimenTerm::kStiffness);
  o.sample_rate_hz = 1000.0;  // the excitation is at 2000 Hz
  o.compensator.sample_rate_hz = 1000.0;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, g, o), Catch::Contains("does not match the controller rate"));
  o = Options(5.0, model::SpecimenTerm::kStiffness);
  o.compensator.sample_rate_hz = 1000.0;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, g, o), Catch::Contains("compensator.sample_rate_hz"));
  // The servo's poles of Eq. 12 reach ~70 Hz: 100 Hz cannot resolve them.
  o = Options(5.0, model::SpecimenTerm::kStiffness);
  o.sample_rate_hz = 100.0;
  o.compensator.sample_rate_hz = 100.0;
  const GroundMotion slow = HarmonicGroundMotion(1.0, 1.0, 1.0, 100.0);
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, slow, o), Catch::Contains("highest frequency of interest"));
  o.structure.natural_frequency_hz = 60.0;
  REQUIRE_THROWS_WITH(Eq1VirtualRths(servo, slow, o), Catch::Contains("twice the natural frequency"));
}

TEST_CASE("A parametrically perturbed true actuator moves the boundary to the perturbed plant's margin") {
  // Table 1's lesson: the nominal margin is not robust. Take the vertex of the +/-10 % box with the
  // smallest sampled-data margin as the true actuator; the analysis of the model allows more.
  const auto model_servo = model::ServoModel::Preset("tang2018");
  const model::Structure structure{5.0, 0.02};
  const auto nominal = stability::ComputeSampledDataMargin(structure, model::SpecimenTerm::kStiffness, model_servo, std::nullopt);
  model::ServoModel worst = model_servo;
  double worst_margin = nominal.ratio;
  for (const auto& v : model::ParameterBox(model_servo, 0.10).Vertices()) {
    const double m = stability::ComputeSampledDataMargin(structure, model::SpecimenTerm::kStiffness, v, std::nullopt).ratio;
    if (m < worst_margin) {
      worst_margin = m;
      worst = v;
    }
  }
  INFO("model margin " << nominal.ratio << ", worst vertex margin " << worst_margin);
  REQUIRE(worst_margin < 0.9 * nominal.ratio);
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
  o.true_servo = worst;
  const Eq1VirtualRths rths(model_servo, Burst(5.0), o);
  REQUIRE(rths.Run(0.9 * worst_margin).stable);
  REQUIRE_FALSE(rths.Run(1.1 * worst_margin).stable);
  // Between the two margins: stable by the model's analysis, unstable in the (perturbed) test.
  REQUIRE_FALSE(rths.Run(0.5 * (worst_margin + nominal.ratio)).stable);
}

TEST_CASE("Actuator effects reach the true actuator: a neutral effect changes nothing, a real one does") {
  const auto servo = model::ServoModel::Preset("tang2018");
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kStiffness);
  const auto plain = Eq1VirtualRths(servo, Burst(5.0), o).Run(0.1);
  o.effects = {model::ActuatorEffect::Parse("gain_error:gain=1")};  // routed through model::ActuatorSimulator
  const auto neutral = Eq1VirtualRths(servo, Burst(5.0), o).Run(0.1);
  o.effects = {model::ActuatorEffect::Parse("extra_lag:pole_hz=50")};
  const auto lagged = Eq1VirtualRths(servo, Burst(5.0), o).Run(0.1);
  // The state-space simulator and the ZOH transfer function are two exact discretisations of one
  // plant, equal up to round-off (~1e-12 of the response); the fitted rate, a smooth function of the
  // history, agrees to a few orders of magnitude more than this bound.
  constexpr double kImplementationsAgreeRel = 1e-8;
  REQUIRE_THAT(neutral.growth_rate_per_s, WithinRel(plain.growth_rate_per_s, kImplementationsAgreeRel));
  REQUIRE(plain.stable);
  // A 50 Hz lag adds ~3 ms of delay near 5 Hz: p = 0.1, stable as modelled, becomes unstable.
  REQUIRE_FALSE(lagged.stable);
}

TEST_CASE("The fitted growth rate is the dominant pole of the sampled-data characteristic polynomial") {
  // sigma = ln|z_max| / dt for the root of chi(z; p) (stability::BuildSampledDataLoop) of largest
  // modulus: the verdict's figure is the loop's own least-damped pole, measured from the time history.
  struct Case {
    const char* plant;
    model::SpecimenTerm term;
    double fn_hz, ratio;
  };
  const Case cases[] = {{"tang2018", model::SpecimenTerm::kStiffness, 5.0, 0.08},
                        {"experimental", model::SpecimenTerm::kStiffness, 2.0, 0.40},
                        {"experimental", model::SpecimenTerm::kMass, 5.0, 0.60}};
  // The envelope fit over > 20 s of a clean single-mode decay; other modes have died out after the
  // settle time. The rates compared are 0.01 .. 5 1/s; 2 % of the rate (and 1e-3 1/s) is far tighter
  // than the separation the verdict needs.
  constexpr double kPoleAgreementRel = 0.02;
  constexpr double kPoleAgreementAbs = 1e-3;
  for (const Case& c : cases) {
    const auto servo = model::ServoModel::Preset(c.plant);
    const Eq1VirtualRthsOptions o = Options(c.fn_hz, c.term);
    const auto loop = stability::BuildSampledDataLoop(o.structure, c.term, servo, std::nullopt);
    double largest = 0.0;
    for (const auto& z : loop.Characteristic(c.ratio).Roots()) largest = std::max(largest, std::abs(z));
    const double sigma = std::log(largest) * kRate;
    const auto s = Eq1VirtualRths(servo, Burst(c.fn_hz), o).Run(c.ratio);
    INFO(c.plant << " " << model::to_string(c.term) << " fn " << c.fn_hz << " p " << c.ratio << ": pole sigma " << sigma
                 << ", fitted " << s.growth_rate_per_s << " (" << s.verdict.message << ")");
    REQUIRE(s.verdict.status == VerdictStatus::kFitted);
    REQUIRE_THAT(s.growth_rate_per_s, WithinAbs(sigma, std::max(kPoleAgreementAbs, kPoleAgreementRel * std::abs(sigma))));
  }
}

TEST_CASE("A sweep checks every ratio before its parallel region: the mass term at p = 1 throws, it does not abort") {
  const auto servo = model::ServoModel::Preset("tang2018");
  const GroundMotion g = Burst(5.0);
  Eq1VirtualRthsOptions o = Options(5.0, model::SpecimenTerm::kMass);
  o.ratio = 0.0;
  const Eq1VirtualRths rths(servo, g, o);
  CHECK_THROWS_AS(rths.Sweep({0.1, 0.5, 1.0, 0.2}), std::invalid_argument);
  CHECK_THROWS_WITH(rths.Sweep({0.1, 1.0}), Catch::Contains("p < 1"));
  CHECK_THROWS_WITH(rths.Sweep({0.1, 1.5}), Catch::Contains("[0, 1]"));
  CHECK(rths.Sweep({0.0, 0.05}).size() == 2);
}
