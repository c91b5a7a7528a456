// Certified robust bounds over parameter boxes: the lower bound against random plants and the
// box's corners (stability of each plant checked by Routh's test, independently of the bound's
// zero exclusion), the upper bound against its own plant, the gap against the tolerance, and a
// multilinear family whose worst plant is interior.

#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "compensation/loop_compensator.hpp"
#include "lti/stability_tests.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"
#include "stability/robust_bounds.hpp"

using namespace rths;

namespace {

constexpr double kTwoPi = 6.283185307179586;

lti::Polynomial P(std::initializer_list<double> ascending) { return lti::Polynomial(ascending); }

// The benchmark's actuator written out here (not through the loop file's GiNaC path):
// G = gain a1b0 / ((s^2 + b1 s + b2)((s + a3)(me s^2 + ce s + ke) + a2 s) + a1b0).
struct BenchmarkPlant {
  double a3, beta1, beta2, ke;
  lti::Polynomial den() const {
    const double me = 29.13, ce = 114.6, a2 = 4.2297e6, a1b0 = 2.1283e13;
    return P({beta2, beta1, 1.0}) * (P({a3, 1.0}) * P({ke, ce, me}) + P({0.0, a2})) + P({a1b0});
  }
  lti::Polynomial num() const { return P({1.0261 * 2.1283e13}); }
  lti::Polynomial impedance() const { return P({ke, 114.6, 29.13}); }
};

// chi(s; lambda) = D_a H_d + lambda N_a H_n Z_e of the MDOF loop, and its Routh test.
bool BenchmarkStable(const BenchmarkPlant& q, const lti::TransferFunction& h, double lambda) {
  return lti::IsHurwitz(q.den() * h.den() + q.num() * h.num() * q.impedance() * lambda);
}

}  // namespace

TEST_CASE("Robust scale bound of the benchmark loop is below every random plant's margin and met by its worst plant", "[robust_bounds]") {
  const model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const stability::ParametricLoopFamily family = stability::MakeMdofFamily(loop, h, std::nullopt);
  REQUIRE(family.names == std::vector<std::string>{"a3", "beta1", "beta2", "ke"});
  stability::ScaleMarginOptions scale;
  scale.scale_max = 1000.0;
  const stability::RobustBoundSummary r = stability::ComputeRobustScaleBound(family, scale);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  REQUIRE(r.status == stability::RobustBoundStatus::kConverged);
  CHECK(r.upper_bound - r.lower_bound <= 0.01 * r.upper_bound);

  // Every plant of 20,000 uniform draws (and every corner) is stable on a grid of scales in
  // [0, lower_bound]; the grid's 16 steps stand in for "every scale", the exact crossing for the
  // first 2,000 draws checks the margin itself.
  std::mt19937_64 rng(20261215);
  std::vector<std::uniform_real_distribution<double>> u;
  for (std::size_t i = 0; i < 4; ++i) u.emplace_back(family.lower[i], family.upper[i]);
  constexpr int kDraws = 20000;
  constexpr int kExactDraws = 2000;
  int failures = 0;
  double smallest_margin = 1e9;
  for (int n = 0; n < kDraws + 16; ++n) {
    BenchmarkPlant q{};
    if (n < 16) {
      q = {(n & 1) ? family.upper[0] : family.lower[0], (n & 2) ? family.upper[1] : family.lower[1],
           (n & 4) ? family.upper[2] : family.lower[2], (n & 8) ? family.upper[3] : family.lower[3]};
    } else {
      q = {u[0](rng), u[1](rng), u[2](rng), u[3](rng)};
    }
    for (int j = 0; j <= 16; ++j)
      if (!BenchmarkStable(q, h, r.lower_bound * j / 16.0)) ++failures;
    if (n < 16 + kExactDraws) {
      stability::DelayedAffineLoop l;
      l.a = q.den() * h.den();
      l.b_delayed = q.num() * h.num() * q.impedance();
      smallest_margin = std::min(smallest_margin, stability::ComputeScaleMargin(l, scale).scale);
    }
  }
  CHECK(failures == 0);
  CHECK(r.lower_bound <= smallest_margin);
  CHECK(r.upper_bound <= smallest_margin);  // the search found a plant at least as bad as any drawn

  // The upper bound is a plant's margin: the worst plant is stable just below it and unstable just above.
  constexpr double kEdge = 1e-4;  // relative step either side of the crossing (the crossing is exact to ~1e-10)
  const BenchmarkPlant worst{r.worst_parameters.at("a3"), r.worst_parameters.at("beta1"), r.worst_parameters.at("beta2"),
                             r.worst_parameters.at("ke")};
  CHECK(BenchmarkStable(worst, h, r.upper_bound * (1.0 - kEdge)));
  CHECK_FALSE(BenchmarkStable(worst, h, r.upper_bound * (1.0 + kEdge)));
}

TEST_CASE("Robust bound gap closes as the tolerance shrinks", "[robust_bounds]") {
  const model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const stability::ParametricLoopFamily family = stability::MakeMdofFamily(loop, h, std::nullopt);
  stability::ScaleMarginOptions scale;
  scale.scale_max = 1000.0;
  double previous_gap = 1e9, previous_lower = 0.0;
  for (double tolerance : {0.1, 0.03, 0.003}) {
    stability::RobustBoundOptions o;
    o.relative_tolerance = tolerance;
    const auto r = stability::ComputeRobustScaleBound(family, scale, o);
    INFO(r.BriefReport());
    REQUIRE(r.status == stability::RobustBoundStatus::kConverged);
    CHECK(r.gap <= tolerance * r.upper_bound);
    CHECK(r.gap <= previous_gap);
    CHECK(r.lower_bound >= previous_lower * (1.0 - 1e-12));
    previous_gap = r.gap;
    previous_lower = r.lower_bound;
  }
}

TEST_CASE("Robust bound finds an interior worst plant that the vertices miss", "[robust_bounds]") {
  // A first-order lag times a notch whose frequency sqrt(q) moves across the structure's
  // crossing: (s^2 + c1 s + q)/(s^2 + c2 s + q) lags most just below sqrt(q), so the stiffness
  // margin is smallest for a q inside the box. q enters linearly (multilinear, degree 1).
  const model::Structure structure{5.0, 0.02};
  const double w0 = kTwoPi * 5.0;
  const double c1 = 0.1 * w0, c2 = 1.0 * w0, lag = 0.004;
  stability::ParametricLoopFamily f;
  f.names = {"q"};
  f.lower = {std::pow(kTwoPi * 2.0, 2)};
  f.upper = {std::pow(kTwoPi * 12.0, 2)};
  f.nominal = {std::pow(kTwoPi * 6.0, 2)};
  f.degrees = {1};
  f.loop_at = [&](const std::vector<double>& q) {
    const lti::TransferFunction g(P({q[0], c1, 1.0}), P({1.0, lag}) * P({q[0], c2, 1.0}));
    return stability::MakeSdofLoop(g, 0.0, structure, model::SpecimenTerm::kStiffness, std::nullopt);
  };
  const auto r = stability::ComputeRobustScaleBound(f);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  // Brute force over 2,001 plants of the box.
  double brute = 1e9, brute_q = 0.0;
  for (int i = 0; i <= 2000; ++i) {
    const double q = f.lower[0] + (f.upper[0] - f.lower[0]) * i / 2000.0;
    const double m = stability::ComputeScaleMargin(f.loop_at({q})).scale;
    if (m < brute) {
      brute = m;
      brute_q = q;
    }
  }
  const double vertex = std::min(stability::ComputeScaleMargin(f.loop_at(f.lower)).scale, stability::ComputeScaleMargin(f.loop_at(f.upper)).scale);
  INFO("brute force " << brute << " at q = " << brute_q << ", vertices " << vertex);
  CHECK(r.lower_bound <= brute);
  CHECK(r.upper_bound <= brute / (1.0 - 0.01));  // lower <= true minimum <= brute and the gap is within 1 %
  CHECK(vertex > r.upper_bound * 1.05);          // the vertex answer is well above the box's margin
  CHECK(vertex > r.lower_bound);
  const double q_worst = r.worst_parameters.at("q");
  const double width = f.upper[0] - f.lower[0];
  CHECK(q_worst > f.lower[0] + 0.05 * width);
  CHECK(q_worst < f.upper[0] - 0.05 * width);
}

TEST_CASE("Robust bound with an exact delay is below every sampled plant's swept margin", "[robust_bounds]") {
  // Eq. 1 actuator with a3 and a0 uncertain (a0 also in the numerator: degree 1 each), a delay.
  const model::Structure structure{8.0, 0.02};
  stability::ParametricLoopFamily f;
  f.names = {"a3", "a0"};
  f.lower = {954.5 * 0.8, 1.942e10 * 0.8};
  f.upper = {954.5 * 1.2, 1.942e10 * 1.2};
  f.nominal = {954.5, 1.942e10};
  f.degrees = {1, 1};
  constexpr double kDelay = 0.002;
  f.loop_at = [&](const std::vector<double>& q) {
    const lti::TransferFunction g(P({q[1]}), P({q[1], 1.716e8, 5.712e5, q[0], 1.0}));
    return stability::MakeSdofLoop(g, kDelay, structure, model::SpecimenTerm::kStiffness, std::nullopt);
  };
  const auto r = stability::ComputeRobustScaleBound(f);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  CHECK(r.status == stability::RobustBoundStatus::kConverged);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double smallest = 1e9;
  for (int n = 0; n < 500; ++n) {
    const std::vector<double> q{f.lower[0] + u(rng) * (f.upper[0] - f.lower[0]), f.lower[1] + u(rng) * (f.upper[1] - f.lower[1])};
    smallest = std::min(smallest, stability::ComputeScaleMargin(f.loop_at(q)).scale);
  }
  CHECK(r.lower_bound <= smallest);
  CHECK(r.upper_bound <= smallest * (1.0 + 1e-9));
}

TEST_CASE("Robust bound withdraws the certificate when the loop is not polynomial of the stated degree", "[robust_bounds]") {
  const model::Structure structure{5.0, 0.02};
  stability::ParametricLoopFamily f;
  f.names = {"k"};
  f.lower = {1.0};
  f.upper = {4.0};
  f.nominal = {2.0};
  f.degrees = {1};  // wrong: the loop below is quadratic in k
  f.loop_at = [&](const std::vector<double>& q) {
    const lti::TransferFunction g(P({q[0] * q[0] * 1e4}), P({q[0] * q[0] * 1e4, 200.0, 1.0}));
    return stability::MakeSdofLoop(g, 0.0, structure, model::SpecimenTerm::kStiffness, std::nullopt);
  };
  const auto r = stability::ComputeRobustScaleBound(f);
  CHECK_FALSE(r.certified);
  CHECK(r.status == stability::RobustBoundStatus::kNotPolynomial);
  CHECK(r.lower_bound == 0.0);
  f.degrees = {2};
  const auto ok = stability::ComputeRobustScaleBound(f);
  CHECK(ok.certified);
  CHECK(ok.lower_bound > 0.0);
}

TEST_CASE("Robust bound over a transport delay that is a parameter of the box, with another parameter, is certified below every plant",
          "[robust_bounds]") {
  // tau in [2, 3] ms enters only the delay, wn only the rational part: a bound that held one delay
  // would certify the nominal delay's margin, above the margin of the box's longest delay.
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\nwn = { nominal = 120.0, sigma = 12.0 }\ntau = { nominal = 0.0025, range = [0.002, 0.003] }\n[actuator]\n"
      "expression = \"wn^2/(s^2 + 1.2*wn*s + wn^2)\"\ndelay_s = \"tau\"\n[structure]\ndamping_ratio = 0.02\n",
      "tau.toml");
  const model::Structure structure{2.0, 0.02};
  const auto family = stability::MakeSdofFamily(loop, structure, model::SpecimenTerm::kStiffness, std::nullopt);
  const auto r = stability::ComputeRobustScaleBound(family);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  CHECK(r.status == stability::RobustBoundStatus::kConverged);
  // Every plant built here from its own wn and delay (wn's box is +/- 1 sigma: [108, 132]).
  auto margin_of = [&](double wn, double tau) {
    const lti::TransferFunction g(P({wn * wn}), P({wn * wn, 1.2 * wn, 1.0}));
    return stability::ComputeScaleMargin(stability::MakeSdofLoop(g, tau, structure, model::SpecimenTerm::kStiffness, std::nullopt)).scale;
  };
  const double nominal_delay_worst = std::min(margin_of(108.0, 0.0025), margin_of(132.0, 0.0025));
  const double longest = std::min(margin_of(108.0, 0.003), margin_of(132.0, 0.003));
  CHECK(longest < nominal_delay_worst);
  CHECK(r.lower_bound <= longest);
  CHECK(r.upper_bound <= longest * (1.0 + 1e-9));
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int n = 0; n < 300; ++n) CHECK(r.lower_bound <= margin_of(108.0 + 24.0 * u(rng), 0.002 + 0.001 * u(rng)));
  // Each plant of the family carries its own delay.
  std::vector<double> q;
  for (const auto& name : family.names) q.push_back(name == "tau" ? 0.003 : 120.0);
  CHECK(family.loop_at(q).delay_s == 0.003);
}

TEST_CASE("Robust bound options and families reject bad fields", "[robust_bounds]") {
  stability::RobustBoundOptions o;
  o.relative_tolerance = 0.0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  o = {};
  o.max_boxes = 0;
  CHECK_THROWS_AS(o.Validate(), std::invalid_argument);
  stability::ParametricLoopFamily f;
  f.names = {"x"};
  f.lower = {2.0};
  f.upper = {1.0};
  f.nominal = {1.5};
  f.degrees = {1};
  f.loop_at = [](const std::vector<double>&) { return stability::DelayedAffineLoop{}; };
  CHECK_THROWS_AS(f.Validate(), std::invalid_argument);
}

TEST_CASE("Coefficient box: the certified lower bound equals the Edge Theorem margin within 1e-4", "[robust_bounds]") {
  // Eq. 13 box of the Tang (2018) servo (Eq. 12) at +/-10 %: the Edge Theorem is exact there, so
  // the branch and bound's certified bound must meet it; a relative gap of 2e-4 on ratios below
  // 0.5 keeps the lower bound within 1e-4 of any value between the bounds.
  constexpr double kAgreement = 1e-4;  // the tolerance, absolute on the ratio
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  for (auto term : {model::SpecimenTerm::kStiffness, model::SpecimenTerm::kMass}) {
    for (double fn : {1.0, 4.0, 10.0}) {
      const model::RthsLoop loop({fn, 0.02}, term, servo);
      const stability::ParametricMargin edge = stability::ComputeParametricMargin(loop, box);
      INFO(model::to_string(term) << " fn = " << fn << ": " << edge.certificate);
      CHECK(edge.certified);
      stability::RobustBoundOptions o;
      o.relative_tolerance = 2e-4;
      const auto r = stability::ComputeRobustScaleBound(stability::MakeCoefficientBoxFamily(loop, box), {}, o);
      INFO(r.FullReport());
      REQUIRE(r.certified);
      CHECK(r.status == stability::RobustBoundStatus::kConverged);
      CHECK_THAT(r.lower_bound, Catch::WithinAbs(edge.ratio, kAgreement));
      CHECK(r.lower_bound <= edge.ratio * (1.0 + 1e-9));
    }
  }
}

TEST_CASE("Robust delay bound of the compensated benchmark loop is below every sampled plant's delay margin", "[robust_bounds]") {
  // PLC makes the benchmark loop stable at lambda = 1; the extra delay that destabilises it is
  // bounded over the box and compared with the gain-crossover delay margin of sampled plants (a
  // different algorithm: exact crossovers of |L| = 1, not zero exclusion).
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  loop.compensator.kind = "plc";
  const auto plc = compensation::MakeLoopCompensator(loop).compensator;
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, plc.continuous());
  const auto r = stability::ComputeRobustDelayBound(family, 1.0);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  REQUIRE(r.status == stability::RobustBoundStatus::kConverged);
  CHECK(r.lower_bound > 0.0);
  std::mt19937_64 rng(99);
  std::vector<std::uniform_real_distribution<double>> u;
  for (std::size_t i = 0; i < 4; ++i) u.emplace_back(family.lower[i], family.upper[i]);
  double smallest = 1e9;
  for (int n = 0; n < 2000; ++n) {
    const std::vector<double> q{u[0](rng), u[1](rng), u[2](rng), u[3](rng)};
    const auto d = stability::ComputeDelayMargin(family.loop_at(q), 1.0);
    REQUIRE(d.stable);
    smallest = std::min(smallest, d.delay_margin_s);
  }
  CHECK(r.lower_bound <= smallest);
  CHECK(r.upper_bound <= smallest * (1.0 + 1e-9));
  // The worst plant's own delay margin is the upper bound.
  std::vector<double> worst;
  for (const auto& name : family.names) worst.push_back(r.worst_parameters.at(name));
  CHECK_THAT(stability::ComputeDelayMargin(family.loop_at(worst), 1.0).delay_margin_s, Catch::WithinRel(r.upper_bound, 1e-12));
}

TEST_CASE("Robust bound over a delay that is a parameter covers the longest delay of the box", "[robust_bounds]") {
  // Eq. 22's actuator with its delay a parameter of the box (as `identify --write-loop` writes
  // it): the worst plant has the longest delay, whose margin must not be above the lower bound.
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\ntau = { nominal = 0.002, range = [0.001, 0.004] }\n[actuator]\npreset = \"experimental\"\ndelay_s = \"tau\"\n"
      "[structure]\ndamping_ratio = 0.02\n",
      "delay_box.toml");
  const model::Structure structure{5.0, 0.02};
  const stability::ParametricLoopFamily f = stability::MakeSdofFamily(loop, structure, model::SpecimenTerm::kStiffness, std::nullopt);
  REQUIRE(f.degrees == std::vector<int>{1});
  CHECK(f.loop_at({0.004}).delay_s == 0.004);
  // Each plant built here from the preset's coefficients and its own delay.
  const lti::TransferFunction g = model::ServoModel::Preset("experimental").TransferFunction();
  auto margin_at = [&](double tau) {
    return stability::ComputeScaleMargin(stability::MakeSdofLoop(g, tau, structure, model::SpecimenTerm::kStiffness, std::nullopt)).scale;
  };
  const auto r = stability::ComputeRobustScaleBound(f);
  INFO(r.FullReport());
  REQUIRE(r.certified);
  CHECK(r.status == stability::RobustBoundStatus::kConverged);
  const double longest = margin_at(0.004);
  CHECK(longest < margin_at(0.002));  // the delay matters: the nominal margin would be a false bound
  CHECK(r.lower_bound <= longest);
  CHECK(r.upper_bound == Approx(longest).epsilon(1e-6));
  CHECK(r.worst_parameters.at("tau") == Approx(0.004));
  for (double tau = 0.001; tau <= 0.004; tau += 0.0001) CHECK(r.lower_bound <= margin_at(tau));
  // The sampled family reproduces each plant's delay.
  const auto poly = stability::PolynomialLoopFamily::Build(f);
  REQUIRE(poly.has_value());
  CHECK(poly->At({0.003}).delay_s == Approx(0.003).epsilon(1e-12));

  // A delay that is not a polynomial of the stated degree withdraws the certificate.
  const model::LoopDescription rational = model::ParseLoopText(
      "[parameters]\nw = { nominal = 1.5, range = [1, 2] }\n[actuator]\npreset = \"experimental\"\ndelay_s = \"0.003/w\"\n"
      "[structure]\ndamping_ratio = 0.02\n",
      "rational_delay.toml");
  const auto nr = stability::ComputeRobustScaleBound(stability::MakeSdofFamily(rational, structure, model::SpecimenTerm::kStiffness, std::nullopt));
  CHECK_FALSE(nr.certified);
  CHECK(nr.status == stability::RobustBoundStatus::kNotPolynomial);
  CHECK(nr.message.find("delay") != std::string::npos);
}

namespace {

// |G_q e^{-jw tau_q} / (G_0 e^{-jw tau_0}) - 1| of the benchmark actuator, from BenchmarkPlant.
double BenchmarkPerturbation(const BenchmarkPlant& q, const BenchmarkPlant& q0, double w) {
  const std::complex<double> z(0.0, w);
  auto at = [&](const lti::Polynomial& p) {
    std::complex<double> acc = 0.0;
    for (int j = p.degree(); j >= 0; --j) acc = acc * z + p[j];
    return acc;
  };
  auto g = [&](const BenchmarkPlant& p) { return at(p.num()) / at(p.den()); };
  return std::abs(g(q) / g(q0) - 1.0);
}

}  // namespace

TEST_CASE("The true envelope of the benchmark actuator covers 100,000 random interior plants at +/-10 % and +/-30 % boxes",
          "[robust_bounds][box_envelope]") {
  model::LoopDescription loop = model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml");
  const BenchmarkPlant q0{3.3, 425.0, 9.9976e4, 1.19e6};
  const std::vector<double> frequencies_hz{0.5, 2.0, 5.0, 10.0, 20.0, 35.0, 50.0, 80.0, 120.0, 200.0};
  for (double half : {0.10, 0.30}) {
    for (auto& p : loop.parameters)
      if (p.IsUncertain()) {
        p.lower = p.nominal * (1.0 - half);
        p.upper = p.nominal * (1.0 + half);
      }
    const auto envelope = stability::ActuatorBoxEnvelope::Build(stability::ActuatorFamily(loop));
    REQUIRE(envelope.has_value());
    std::vector<double> upper;
    for (double f : frequencies_hz) {
      const auto p = envelope->At(kTwoPi * f);
      INFO("half-width " << half << ", " << f << " Hz");
      CHECK(p.status == uncertainty::BoxEnvelopeStatus::kCertified);
      CHECK(p.lower <= p.upper);
      CHECK(p.upper - p.lower <= 1e-2 * p.upper * (1.0 + 1e-12));
      upper.push_back(p.upper);
      // The attained value is the perturbation of the reported plant (order a3, beta1, beta2, ke).
      const BenchmarkPlant worst{p.worst[0], p.worst[1], p.worst[2], p.worst[3]};
      CHECK(BenchmarkPerturbation(worst, q0, kTwoPi * f) == Approx(p.lower).epsilon(1e-6));
    }
    std::mt19937_64 rng(half == 0.10 ? 11 : 13);
    std::uniform_real_distribution<double> u(-half, half);
    int exceed = 0;
    double worst_ratio = 0.0;
    for (int n = 0; n < 100000; ++n) {
      const BenchmarkPlant q{3.3 * (1.0 + u(rng)), 425.0 * (1.0 + u(rng)), 9.9976e4 * (1.0 + u(rng)), 1.19e6 * (1.0 + u(rng))};
      for (std::size_t i = 0; i < frequencies_hz.size(); ++i) {
        const double r = BenchmarkPerturbation(q, q0, kTwoPi * frequencies_hz[i]);
        worst_ratio = std::max(worst_ratio, r / upper[i]);
        if (r > upper[i] * (1.0 + 1e-9)) ++exceed;
      }
    }
    INFO("half-width " << half << ": largest r/upper " << worst_ratio);
    CHECK(exceed == 0);
    CHECK(worst_ratio > 0.5);  // the bound is not vacuous
  }
}

TEST_CASE("The true envelope finds an interior worst plant that the vertices miss", "[robust_bounds][box_envelope]") {
  // G = k/(s^2 + 0.2 s + k), k in [50, 200]: at w = sqrt(120) the plant k = 120 resonates, inside
  // the box; brute force over a dense grid of k is the reference.
  stability::ParametricLoopFamily f;
  f.names = {"k"};
  f.lower = {50.0};
  f.upper = {200.0};
  f.nominal = {100.0};
  f.degrees = {1};
  f.loop_at = [](const std::vector<double>& q) {
    stability::DelayedAffineLoop l;
    l.a = P({q[0], 0.2, 1.0});
    l.b_delayed = P({q[0]});
    return l;
  };
  const auto envelope = stability::ActuatorBoxEnvelope::Build(f);
  REQUIRE(envelope.has_value());
  const double w = std::sqrt(120.0);
  auto r = [&](double k) {
    const std::complex<double> z(0.0, w);
    return std::abs((k / (z * z + 0.2 * z + k)) / (100.0 / (z * z + 0.2 * z + 100.0)) - 1.0);
  };
  double brute = 0.0, at_brute = 0.0;
  for (int i = 0; i <= 150000; ++i) {
    const double k = 50.0 + 150.0 * i / 150000.0;
    if (r(k) > brute) {
      brute = r(k);
      at_brute = k;
    }
  }
  const auto p = envelope->At(w);
  INFO("status " << uncertainty::to_string(p.status) << ", " << p.boxes << " boxes, [" << p.lower << ", " << p.upper << "]");
  CHECK_FALSE(p.at_vertex);
  CHECK(std::max(r(50.0), r(200.0)) < 0.5 * p.lower);  // the vertices see far less
  CHECK(p.upper >= brute * (1.0 - 1e-12));
  CHECK(p.lower >= brute * (1.0 - 1e-2));
  CHECK(p.worst[0] == Approx(at_brute).epsilon(1e-2));
}

TEST_CASE("The true envelope over a delay that is a parameter bounds every delayed plant", "[robust_bounds][box_envelope]") {
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\ntau = { nominal = 0.002, range = [0.001, 0.004] }\nwn = { nominal = 120, range = [100, 140] }\n"
      "[actuator]\nexpression = \"wn^2/(s^2 + 0.9*wn*s + wn^2)\"\ndelay_s = \"tau\"\n[structure]\ndamping_ratio = 0.02\n",
      "delay_env.toml");
  const auto envelope = stability::ActuatorBoxEnvelope::Build(stability::ActuatorFamily(loop));
  REQUIRE(envelope.has_value());
  auto r = [](double tau, double wn, double w) {
    const std::complex<double> z(0.0, w);
    auto g = [&](double t, double n) { return n * n / (z * z + 0.9 * n * z + n * n) * std::exp(-z * t); };
    return std::abs(g(tau, wn) / g(0.002, 120.0) - 1.0);
  };
  for (double f : {1.0, 10.0, 40.0, 100.0}) {
    const double w = kTwoPi * f;
    const auto p = envelope->At(w);
    double brute = 0.0;
    for (int i = 0; i <= 200; ++i)
      for (int j = 0; j <= 200; ++j) brute = std::max(brute, r(0.001 + 0.003 * i / 200.0, 100.0 + 40.0 * j / 200.0, w));
    INFO(f << " Hz: upper " << p.upper << ", brute force " << brute);
    CHECK(p.upper >= brute * (1.0 - 1e-12));
    CHECK(p.upper <= brute * 1.02);
  }
  // As a weight: the loop's box-envelope is this bound and says it covers the box.
  const uncertainty::Weight weight = stability::MakeLoopWeight("box-envelope", loop);
  CHECK(weight.covers_box());
  CHECK(weight.Magnitude(kTwoPi * 10.0) == Approx(envelope->At(kTwoPi * 10.0).upper));
}

TEST_CASE("The true envelope of the Eq. 13 box agrees with the coefficient-box envelope's branch and bound", "[robust_bounds][box_envelope]") {
  // Two algorithms for the same box: the named-parameter family (interpolated, centred bounds)
  // and uncertainty::BoxEnvelope (affine zonotope in a3..a0). Each certified value must lie
  // within the other's [lower, upper].
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  for (double half : {0.1, 0.3}) {
    const model::LoopDescription loop = model::LoopDescription::FromServo(servo, half);
    const auto envelope = stability::ActuatorBoxEnvelope::Build(stability::ActuatorFamily(loop));
    REQUIRE(envelope.has_value());
    const model::ParameterBox box(servo, half);
    for (double f : {1.0, 5.0, 20.0, 60.0, 150.0}) {
      const auto a = envelope->At(kTwoPi * f);
      const auto b = uncertainty::BoxEnvelope(box, kTwoPi * f);
      INFO(half << ", " << f << " Hz: [" << a.lower << ", " << a.upper << "] vs [" << b.lower << ", " << b.upper << "]");
      CHECK(a.lower <= b.upper * (1.0 + 1e-9));
      CHECK(b.lower <= a.upper * (1.0 + 1e-9));
    }
  }
}

TEST_CASE("The robust margin with the true envelope is below the margin of every sampled plant of a named box with a delay",
          "[robust_bounds][box_envelope]") {
  // Small gain with a weight that covers the box is sufficient: Eq. 8's ratio must not exceed the
  // margin of any plant of the box (each built here from its parameters and its own delay).
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\ntau = { nominal = 0.002, range = [0.001, 0.003] }\nwn = { nominal = 120, relative = 0.1 }\n"
      "[actuator]\nexpression = \"wn^2/(s^2 + 0.9*wn*s + wn^2)\"\ndelay_s = \"tau\"\n[structure]\ndamping_ratio = 0.02\n",
      "named_delay.toml");
  const uncertainty::Weight weight = stability::MakeLoopWeight("box-envelope", loop);
  stability::MarginOptions o;
  o.natural_frequencies_hz = {1.0, 5.0, 10.0};
  o.compute_robust_parametric = false;
  const auto curve = stability::ComputeMarginCurve(loop, model::SpecimenTerm::kStiffness, weight, std::nullopt, "none", o);
  REQUIRE(curve.weight_covers_box);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& point : curve.points) {
    REQUIRE(point.robust.has_value());
    const model::Structure structure{point.fn_hz, 0.02};
    double smallest = 1.0;
    for (int n = 0; n < 300; ++n) {
      const double tau = n < 4 ? (n % 2 ? 0.003 : 0.001) : 0.001 + 0.002 * u(rng);
      const double wn = n < 4 ? (n / 2 ? 132.0 : 108.0) : 108.0 + 24.0 * u(rng);
      const lti::TransferFunction g(P({wn * wn}), P({wn * wn, 0.9 * wn, 1.0}));
      smallest = std::min(smallest, stability::ComputeScaleMargin(
                                        stability::MakeSdofLoop(g, tau, structure, model::SpecimenTerm::kStiffness, std::nullopt)).scale);
    }
    INFO(point.fn_hz << " Hz: robust " << point.robust->ratio << ", smallest sampled " << smallest);
    CHECK(point.robust->ratio <= smallest * (1.0 + 1e-9));
    CHECK(point.robust->ratio > 0.5 * smallest);  // and not vacuous
  }
}

namespace {

// The SDOF family of the not-polynomial test above (degree 2 in k, certified), with the loop
// replaced by `bad` (NaN or infinity in every coefficient) where `spoilt(k)` holds.
stability::ParametricLoopFamily SpoiltFamily(std::function<bool(double)> spoilt, double bad, double delay_s = 0.0) {
  const model::Structure structure{5.0, 0.02};
  stability::ParametricLoopFamily f;
  f.names = {"k"};
  f.lower = {1.0};
  f.upper = {4.0};
  f.nominal = {2.0};
  f.degrees = {2};
  f.loop_at = [=](const std::vector<double>& q) {
    const lti::TransferFunction g(P({q[0] * q[0] * 1e4}), P({q[0] * q[0] * 1e4, 200.0, 1.0}));
    stability::DelayedAffineLoop l = stability::MakeSdofLoop(g, delay_s, structure, model::SpecimenTerm::kStiffness, std::nullopt);
    if (spoilt(q[0])) {
      l.a = l.a * bad;
      l.b_free = l.b_free * bad;
      l.b_delayed = l.b_delayed * bad;
    }
    return l;
  };
  return f;
}

}  // namespace

TEST_CASE("Robust bounds withdraw the certificate when the loop is NaN or infinite over part of the box", "[robust_bounds][fail_closed]") {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  // k > 3 holds the grid point k = 4; k in (3.2, 3.3) holds only the check point k = 3.25.
  const std::vector<std::function<bool(double)>> parts{[](double k) { return k > 3.0; }, [](double k) { return k > 3.2 && k < 3.3; }};
  for (double bad : {nan, inf})
    for (std::size_t part = 0; part < parts.size(); ++part) {
      INFO("bad value " << bad << ", part " << part);
      const auto scale = stability::ComputeRobustScaleBound(SpoiltFamily(parts[part], bad));
      CHECK_FALSE(scale.certified);
      CHECK(scale.status == stability::RobustBoundStatus::kNonFinite);
      CHECK(scale.lower_bound == 0.0);
      CHECK_THAT(scale.message, Catch::Contains("non-finite"));
      const auto delay = stability::ComputeRobustDelayBound(SpoiltFamily(parts[part], bad, 0.01), 0.5);
      CHECK_FALSE(delay.certified);
      CHECK(delay.status == stability::RobustBoundStatus::kNonFinite);
      CHECK(delay.lower_bound == 0.0);
    }
  // The same family without the spoilt part is certified (the test's own control).
  const auto ok = stability::ComputeRobustScaleBound(SpoiltFamily([](double) { return false; }, nan));
  CHECK(ok.certified);
  CHECK(ok.lower_bound > 0.0);
}

TEST_CASE("Robust bound keeps its certificate where only the squares of the discs would overflow", "[robust_bounds]") {
  // A = s + 1e200 (1 + 0.1 q), B = 1: the root -(1e200 (1 + 0.1 q) + lambda) stays in the left
  // half-plane for every lambda >= 0 and q, so the bound is the cap, 1. |A(jw)|^2 near 1e200 rad/s
  // is 1e400: the disc contact is computed on discs scaled to order one, so it proves it (before,
  // the squares overflowed and the certificate was withdrawn; the benchmark's loop with its sample
  // controller, of order 13, met the same overflow). A NaN or an infinity in an enclosure itself
  // still withdraws it (the test above).
  stability::ParametricLoopFamily f;
  f.names = {"q"};
  f.lower = {-1.0};
  f.upper = {1.0};
  f.nominal = {0.0};
  f.degrees = {1};
  f.loop_at = [](const std::vector<double>& q) {
    stability::DelayedAffineLoop l;
    l.a = P({1e200 * (1.0 + 0.1 * q[0]), 1.0});
    l.b_free = P({1.0});
    return l;
  };
  const auto r = stability::ComputeRobustScaleBound(f);
  CHECK(r.certified);
  CHECK(r.lower_bound == 1.0);
}

TEST_CASE("The polynomial representation's error bound covers the loop's departure from it over the box", "[robust_bounds][fail_closed]") {
  // Declared multilinear, but with a quadratic term eps k^2 in A's constant coefficient, small
  // enough to pass the check points (relative 1e-7): the interpolant on k = 1, 4 misses it by up
  // to eps (k - 1)(4 - k) at k = 2.5, more than at the check points (k = 1.75 and 3.25).
  const model::Structure structure{5.0, 0.02};
  const double eps = 1e-3;
  stability::ParametricLoopFamily f;
  f.names = {"k"};
  f.lower = {1.0};
  f.upper = {4.0};
  f.nominal = {2.0};
  f.degrees = {1};
  f.loop_at = [&](const std::vector<double>& q) {
    const lti::TransferFunction g(P({q[0] * 1e4}), P({q[0] * 1e4, 200.0, 1.0}));
    stability::DelayedAffineLoop l = stability::MakeSdofLoop(g, 0.0, structure, model::SpecimenTerm::kStiffness, std::nullopt);
    l.a = l.a + P({eps * q[0] * q[0]});
    return l;
  };
  const auto fast = stability::PolynomialLoopFamily::Build(f);
  REQUIRE(fast);
  const stability::DelayedAffineLoop error = fast->ErrorBound();
  REQUIRE(error.a.degree() >= 0);
  const double deviation_max = eps * 1.5 * 1.5;  // at k = 2.5
  CHECK(error.a[0] >= deviation_max);
  for (int i = 0; i <= 300; ++i) {
    const double k = 1.0 + 3.0 * i / 300.0;
    const stability::DelayedAffineLoop exact = f.loop_at({k}), fitted = fast->At({k});
    for (int j = 0; j <= exact.a.degree(); ++j) {
      INFO("k = " << k << ", coefficient " << j << " of A");
      CHECK(std::abs(exact.a[j] - fitted.a[j]) <= (j <= error.a.degree() ? error.a[j] : 0.0));
    }
  }
  // Where the loop is exactly polynomial the bound is rounding only: the benchmark-size family
  // above without the quadratic term stays certified (the error adds ~1e-15 of each coefficient).
  const auto cert = stability::ComputeRobustScaleBound(SpoiltFamily([](double) { return false; }, 0.0));
  CHECK(cert.certified);
  CHECK(cert.status == stability::RobustBoundStatus::kConverged);
}
