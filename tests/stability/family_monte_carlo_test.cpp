// Monte Carlo over a loop file's distributions: against an independent sampler that draws with
// its own generator and decides stability from the characteristic roots, reproducibility across
// thread counts, and the laws themselves.

#include <catch2/catch.hpp>

#include <fmt/format.h>

#include <cmath>
#include <complex>
#include <limits>
#include <map>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "lti/polynomial.hpp"
#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"
#include "model/rths_loop.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/family_monte_carlo.hpp"
#include "stability/margins.hpp"
#include "stability/monte_carlo.hpp"
#include "support/eq1_sampled_data.hpp"
#include "compensation/loop_compensator.hpp"

using namespace rths;
using model::SpecimenTerm;

namespace {

lti::Polynomial P(std::initializer_list<double> ascending) { return lti::Polynomial(ascending); }

model::LoopDescription Benchmark() { return model::ReadLoopFile(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml"); }

// A sampled RTHS loop written out by hand, independent of the z-domain polynomials: the actuator
// N(s)/D(s) in controllable canonical form, its input the held command delayed by tau = m T + delta,
// so that over one sample xi_{k+1} = Phi xi_k + Gamma_a c_{k-m} + Gamma_b c_{k-m+1} with both
// Gammas from the matrix exponential of [A B; 0 0] over the two parts of the sample; the command
// c_{k+1} (held over [kT, (k+1)T)) is C(z) of the desired displacement x_{k+1}[i], which the
// central difference of the numerical substructure M, C, K gives from the force of sample k,
// f_k = scale (ke x_m + ce (x_m - x_m') / T + me (x_m - 2 x_m' + x_m'') / T^2) at x_m = x_m(kT).
struct HandLoop {
  std::vector<double> num, den;        // actuator, ascending powers of s, den monic, deg num < deg den
  double delay_s = 0.0;
  Eigen::MatrixXd m, c, k;             // numerical substructure
  int interface_dof = 0;
  double ke = 0.0, ce = 0.0, me = 0.0;  // the specimen's force per unit scale
  double scale = 1.0;
  std::vector<double> cz_num{1.0}, cz_den{1.0};  // C(z), descending powers, cz_den monic, same length
  double sample_time_s = 1e-3;
};

// The closed-loop step map applied to each unit vector gives the loop's matrix; its largest
// eigenvalue modulus is the spectral radius of the sampled loop.
double HandSpectralRadius(const HandLoop& h) {
  const double T = h.sample_time_s;
  const int na = static_cast<int>(h.den.size()) - 1, n = static_cast<int>(h.m.rows());
  const int nc = static_cast<int>(h.cz_den.size()) - 1;
  const int steps = static_cast<int>(std::floor(h.delay_s / T + 1e-9));
  double delta = h.delay_s - steps * T;
  if (delta < 1e-9 * T) delta = 0.0;
  const int history = std::max(nc, steps + 1);
  // In the time scaled by w0 = D(0)^(1/na), s = w0 sigma, the companion matrix has entries of
  // order one (D(w0 sigma) / w0^na is monic in sigma), which keeps the exponential accurate.
  const double w0 = std::pow(std::abs(h.den[0]), 1.0 / na);
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(na + 1, na + 1);
  for (int r = 0; r + 1 < na; ++r) aug(r, r + 1) = 1.0;
  for (int j = 0; j < na; ++j) aug(na - 1, j) = -h.den[j] * std::pow(w0, j - na);
  aug(na - 1, na) = 1.0;
  const Eigen::MatrixXd e_late = (aug * (w0 * (T - delta))).exp(), e_early = (aug * (w0 * delta)).exp();
  const Eigen::MatrixXd phi = (aug * (w0 * T)).exp().topLeftCorner(na, na);
  const Eigen::VectorXd gamma_b = e_late.topRightCorner(na, 1);
  const Eigen::VectorXd gamma_a = e_late.topLeftCorner(na, na) * e_early.topRightCorner(na, 1);
  Eigen::RowVectorXd out = Eigen::RowVectorXd::Zero(na);
  for (int j = 0; j < static_cast<int>(h.num.size()); ++j) out(j) = h.num[j] * std::pow(w0, j - na);
  // State: xi (na), x_k (n), x_{k-1} (n), x_m(k-1), x_m(k-2), xd_k..xd_{k+1-nc}, c_k..c_{k+1-history}.
  const int o_x = na, o_xp = na + n, o_xm = na + 2 * n, o_xd = o_xm + 2, o_c = o_xd + nc, size = o_c + history;
  const Eigen::MatrixXd lead = h.m / (T * T) + h.c / (2.0 * T);
  const Eigen::PartialPivLU<Eigen::MatrixXd> lead_lu(lead);
  auto step = [&](const Eigen::VectorXd& s) {
    Eigen::VectorXd next = Eigen::VectorXd::Zero(size);
    const Eigen::VectorXd xi = s.head(na), x = s.segment(o_x, n), xp = s.segment(o_xp, n);
    const double xm = out.dot(xi), xm1 = s(o_xm), xm2 = s(o_xm + 1);
    const double f = h.scale * (h.ke * xm + h.ce * (xm - xm1) / T + h.me * (xm - 2.0 * xm1 + xm2) / (T * T));
    Eigen::VectorXd rhs = -h.k * x + 2.0 * h.m * x / (T * T) - (h.m / (T * T) - h.c / (2.0 * T)) * xp;
    rhs(h.interface_dof) -= f;
    const Eigen::VectorXd x_next = lead_lu.solve(rhs);
    const double xd = x_next(h.interface_dof);
    double c_next = h.cz_num[0] * xd;
    for (int j = 1; j <= nc; ++j) c_next += h.cz_num[j] * s(o_xd + j - 1) - h.cz_den[j] * s(o_c + j - 1);
    const double c_held = steps == 0 ? c_next : s(o_c + steps - 1), c_before = s(o_c + steps);
    next.head(na) = phi * xi + gamma_a * c_before + gamma_b * c_held;
    next.segment(o_x, n) = x_next;
    next.segment(o_xp, n) = x;
    next(o_xm) = xm;
    next(o_xm + 1) = xm1;
    if (nc > 0) {
      next(o_xd) = xd;
      for (int j = 1; j < nc; ++j) next(o_xd + j) = s(o_xd + j - 1);
    }
    next(o_c) = c_next;
    for (int j = 1; j < history; ++j) next(o_c + j) = s(o_c + j - 1);
    return next;
  };
  Eigen::MatrixXd a(size, size);
  for (int j = 0; j < size; ++j) a.col(j) = step(Eigen::VectorXd::Unit(size, j));
  return a.eigenvalues().cwiseAbs().maxCoeff();
}

// The SDOF stiffness loop at ratio p per unit mass: the numerical substructure 1, 2 xi w, (1 - p) w^2
// and the specimen's force p w^2 x_m.
HandLoop SdofStiffness(double fn_hz, double damping_ratio, double p) {
  const double w = 2.0 * M_PI * fn_hz;
  HandLoop h;
  h.m = Eigen::MatrixXd::Constant(1, 1, 1.0);
  h.c = Eigen::MatrixXd::Constant(1, 1, 2.0 * damping_ratio * w);
  h.k = Eigen::MatrixXd::Constant(1, 1, (1.0 - p) * w * w);
  h.ke = p * w * w;
  return h;
}

// The test loop of the SDOF cases: a third-order actuator of named parameters, a delay that is a
// parameter of its own, and a custom C(z) = (2.5 z - 1.5)/z (linear extrapolation 1.5 samples ahead).
std::string SdofLoopText(double tau_lo, double tau_hi) {
  return fmt::format(
      "[parameters]\nwn = {{ nominal = 120.0, sigma = 12.0 }}\nzeta = {{ nominal = 0.6, range = [0.45, 0.75] }}\n"
      "tau = {{ nominal = {}, range = [{}, {}] }}\n[actuator]\nexpression = \"60*wn^2/((s^2 + 2*zeta*wn*s + wn^2)*(s + 60))\"\n"
      "delay_s = \"tau\"\n[structure]\ndamping_ratio = 0.02\n[compensator]\nkind = \"custom\"\nnumerator = [2.5, -1.5]\n"
      "denominator = [1, 0]\nsample_rate_hz = 1000\n",
      0.5 * (tau_lo + tau_hi), tau_lo, tau_hi);
}

HandLoop SdofHand(double fn_hz, double p, double wn, double zeta, double tau) {
  HandLoop h = SdofStiffness(fn_hz, 0.02, p);
  h.den = {60.0 * wn * wn, wn * wn + 120.0 * zeta * wn, 2.0 * zeta * wn + 60.0, 1.0};
  h.num = {60.0 * wn * wn};
  h.delay_s = tau;
  h.cz_num = {2.5, -1.5};
  h.cz_den = {1.0, 0.0};
  return h;
}

// The independent sampler of the SDOF cases: its own generator and laws (a normal by std::normal_distribution,
// truncated to its range by redrawing, a uniform by std::uniform_real_distribution).
double HandUnstableFraction(double fn_hz, double p, double tau_lo, double tau_hi, int samples, std::size_t* unstable) {
  std::mt19937_64 rng(777);
  std::normal_distribution<double> wn(120.0, 12.0);
  std::uniform_real_distribution<double> zeta(0.45, 0.75), tau(tau_lo, tau_hi);
  *unstable = 0;
  for (int i = 0; i < samples; ++i) {
    const double q_wn = wn(rng), q_zeta = zeta(rng), q_tau = tau(rng);
    if (HandSpectralRadius(SdofHand(fn_hz, p, q_wn, q_zeta, q_tau)) >= 1.0) ++*unstable;
  }
  return static_cast<double>(*unstable) / samples;
}

// The C(z) of SdofLoopText at 1000 Hz.
lti::TransferFunction Extrapolation() { return lti::TransferFunction(P({-1.5, 2.5}), P({0.0, 1.0}), 1e-3); }

// The Monte Carlo of the SDOF test loop at (fn, p) with the sampled-data test, checked against
// the hand sampler: a fraction well inside (0, 1) and overlapping 95 % Wilson intervals (two
// independent estimates of one proportion). Returns the summary for further checks.
stability::MonteCarloSummary SdofAgainstHand(double fn_hz, double p, double tau_lo, double tau_hi, int samples, std::uint64_t seed) {
  const model::LoopDescription loop = model::ParseLoopText(SdofLoopText(tau_lo, tau_hi), "sdof.toml");
  const model::Structure structure{fn_hz, 0.02};
  const auto family = stability::MakeSdofFamily(loop, structure, SpecimenTerm::kStiffness, std::nullopt);
  const auto test = stability::MakeSdofSampledDataTest(loop, structure, SpecimenTerm::kStiffness, Extrapolation());
  stability::MonteCarloOptions o;
  o.samples = static_cast<std::size_t>(samples);
  o.seed = seed;
  o.threads = 2;
  const auto mc = stability::RunMonteCarlo(family, stability::LoopDistributions(loop), p, o, test);
  REQUIRE(mc.sampled_data);
  INFO(mc.FullReport());
  std::size_t unstable = 0;
  const double independent = HandUnstableFraction(fn_hz, p, tau_lo, tau_hi, samples, &unstable);
  INFO("independent fraction " << independent << ", Monte Carlo " << mc.sampled_data->unstable_fraction);
  REQUIRE(mc.sampled_data->unstable_fraction > 0.05);
  REQUIRE(mc.sampled_data->unstable_fraction < 0.95);
  const auto ci = stability::WilsonInterval(unstable, static_cast<std::size_t>(samples));
  CHECK(ci[0] <= mc.sampled_data->ci95[1]);
  CHECK(mc.sampled_data->ci95[0] <= ci[1]);
  REQUIRE(mc.sampled_data->worst);
  return mc;
}

}  // namespace

TEST_CASE("Loop Monte Carlo agrees with an independent root sampler within the binomial interval", "[loop_monte_carlo]") {
  const model::LoopDescription loop = Benchmark();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, std::nullopt);
  const auto laws = stability::LoopDistributions(loop);
  // A scale near the nominal specimen_scale_margin (0.634) leaves a fraction well inside (0, 1).
  constexpr double kScale = 0.62;
  stability::MonteCarloOptions o;
  o.samples = 20000;
  o.seed = 11;
  const auto mc = stability::RunMonteCarlo(family, laws, kScale, o);
  INFO(mc.FullReport());
  // Independent: std::normal_distribution, the benchmark's plant written out, roots' real parts.
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> a3(3.3, 1.3), b1(425.0, 3.3), b2(9.9976e4, 3.3e3), ke(1.19e6, 5.0e4);
  constexpr int kSamples = 20000;
  int unstable = 0;
  for (int n = 0; n < kSamples; ++n) {
    const double q_a3 = a3(rng), q_b1 = b1(rng), q_b2 = b2(rng), q_ke = ke(rng);
    const lti::Polynomial den = P({q_b2, q_b1, 1.0}) * (P({q_a3, 1.0}) * P({q_ke, 114.6, 29.13}) + P({0.0, 4.2297e6})) + P({2.1283e13});
    const lti::Polynomial chi = den * h.den() + P({1.0261 * 2.1283e13}) * h.num() * P({q_ke, 114.6, 29.13}) * kScale;
    double abscissa = -1e300;
    for (const auto& r : chi.Roots()) abscissa = std::max(abscissa, r.real());
    if (abscissa >= 0.0) ++unstable;
  }
  const double independent = static_cast<double>(unstable) / kSamples;
  INFO("independent fraction " << independent << ", Monte Carlo " << mc.continuous.unstable_fraction);
  REQUIRE(mc.continuous.unstable_fraction > 0.02);
  REQUIRE(mc.continuous.unstable_fraction < 0.98);
  // Two independent estimates of one proportion: their 95 % Wilson intervals overlap.
  const auto ci = stability::WilsonInterval(static_cast<std::size_t>(unstable), kSamples);
  CHECK(ci[0] <= mc.continuous.ci95[1]);
  CHECK(mc.continuous.ci95[0] <= ci[1]);
  CHECK(mc.continuous.worst);
  CHECK_FALSE(mc.continuous.worst->stable);
}

TEST_CASE("Loop Monte Carlo is the same for one thread and for two", "[loop_monte_carlo]") {
  const model::LoopDescription loop = Benchmark();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, std::nullopt);
  stability::MonteCarloOptions o;
  o.samples = 3000;
  o.threads = 1;
  const auto one = stability::RunMonteCarlo(family, stability::LoopDistributions(loop), 0.62, o);
  o.threads = 2;
  const auto two = stability::RunMonteCarlo(family, stability::LoopDistributions(loop), 0.62, o);
  CHECK(one.continuous.unstable == two.continuous.unstable);
  CHECK(one.continuous.worst->index == two.continuous.worst->index);
  CHECK(one.continuous.worst->spectral_abscissa == two.continuous.worst->spectral_abscissa);
}

TEST_CASE("Loop distributions: normal for sigma, truncated to a range, uniform over a range", "[loop_monte_carlo]") {
  const model::LoopDescription loop = model::ParseLoopText(
      "[parameters]\na = { nominal = 2.0, sigma = 0.5 }\nb = { nominal = 2.0, sigma = 0.5, range = [1.5, 3.0] }\n"
      "c = { nominal = 1.0, range = [0.5, 2.0] }\n[actuator]\nexpression = \"a*b*c*1e4/(s^2 + 100*s + a*b*c*1e4)\"\n",
      "laws.toml");
  const auto laws = stability::LoopDistributions(loop);
  REQUIRE(laws.size() == 3);
  CHECK(laws[0].law == "normal");
  CHECK(laws[1].law == "normal truncated to range");
  CHECK(laws[2].law == "uniform");
  constexpr int kDraws = 40000;
  double mean_a = 0.0, var_a = 0.0, min_b = 1e9, max_b = -1e9, mean_c = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    const auto q = stability::DrawParameters(laws, 3, static_cast<std::uint64_t>(i));
    mean_a += q[0] / kDraws;
    var_a += (q[0] - 2.0) * (q[0] - 2.0) / kDraws;
    min_b = std::min(min_b, q[1]);
    max_b = std::max(max_b, q[1]);
    mean_c += q[2] / kDraws;
    CHECK((q[2] >= 0.5 && q[2] <= 2.0));
  }
  // Standard errors: sigma/sqrt(n) = 0.0025 for the mean, ~0.0018 for the variance 0.25;
  // the uniform mean 1.25 has standard error 0.433/sqrt(n) = 0.0022. Five of each.
  CHECK_THAT(mean_a, Catch::WithinAbs(2.0, 0.0125));
  CHECK_THAT(var_a, Catch::WithinAbs(0.25, 0.009));
  CHECK(min_b >= 1.5);
  CHECK(max_b <= 3.0);
  CHECK_THAT(mean_c, Catch::WithinAbs(1.25, 0.011));
}

TEST_CASE("Sampled-data Monte Carlo of an SDOF loop with a parameter delay agrees with a loop written out by hand", "[loop_monte_carlo]") {
  // tau in [2, 3] ms at 1 kHz: whole-sample delays of 2 and 3 and every fraction; the Schur test
  // on the w image (K <= exact_shift_max).
  constexpr double kFn = 2.0, kRatio = 0.12;
  const auto mc = SdofAgainstHand(kFn, kRatio, 0.002, 0.003, 4000, 19);
  // The worst sample's spectral radius is the hand loop's at its parameters: roots of the w image
  // against eigenvalues of an O(1) matrix (scaled time); the two agree to ~1e-11 for a root of
  // |z| - 1 ~ 1e-4, so 1e-9 still tells a one-step or a fractional-delay slip (~1e-5) apart.
  constexpr double kRadiusTolerance = 1e-9;
  const auto& w = mc.sampled_data->worst->parameters;
  const double hand = HandSpectralRadius(SdofHand(kFn, kRatio, w.at("wn"), w.at("zeta"), w.at("tau")));
  CHECK_THAT(1.0 + mc.sampled_data->worst->spectral_abscissa, Catch::WithinAbs(hand, kRadiusTolerance));
  CHECK_FALSE(mc.sampled_data->worst->stable);
}

TEST_CASE("Sampled-data Monte Carlo of a loop with a long delay (factored form) agrees with the hand loop", "[loop_monte_carlo]") {
  // tau in [14, 15] ms at 1 kHz: K = 15 or 16 > exact_shift_max = 12, decided by the unit-circle
  // sweep on the factored form; the worst sample is then the smallest margin.
  constexpr double kFn = 2.0, kRatio = 0.086;
  const auto mc = SdofAgainstHand(kFn, kRatio, 0.014, 0.015, 1500, 23);
  CHECK(std::isnan(mc.sampled_data->worst->spectral_abscissa));
  const auto& w = mc.sampled_data->worst->parameters;
  CHECK(HandSpectralRadius(SdofHand(kFn, kRatio, w.at("wn"), w.at("zeta"), w.at("tau"))) > 1.0);
}

TEST_CASE("Sampled-data Monte Carlo of an MDOF loop keeps the numerical substructure nominal while the specimen varies", "[loop_monte_carlo]") {
  // Two DOF; k_e in the actuator (control-structure interaction) and in the specimen, uniform over
  // its range; a gain g normal. The hand loop builds the substructure from the nominal k_e.
  const std::string text =
      "[parameters]\nke = { nominal = 4.0e5, range = [3.0e5, 5.0e5] }\ng = { nominal = 1.0, sigma = 0.05 }\n"
      "[actuator]\nexpression = \"g*8.0e6/(s^3 + 300*s^2 + (4.0e4 + ke/50)*s + 8.0e6)\"\n"
      "[structure]\nmass = [[100.0, 0.0], [0.0, 50.0]]\ndamping = [[400.0, -150.0], [-150.0, 150.0]]\n"
      "stiffness = [[1.2e6, -4.0e5], [-4.0e5, 8.0e5]]\ninterface_dof = 2\n[specimen]\nimpedance = \"5*s^2 + 20*s + ke\"\n"
      "[compensator]\nkind = \"none\"\nsample_rate_hz = 2000\n";
  const model::LoopDescription loop = model::ParseLoopText(text, "mdof.toml");
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  const auto family = stability::MakeMdofFamily(loop, h, std::nullopt);
  const auto test = stability::MakeMdofSampledDataTest(loop, std::nullopt);
  auto hand = [&](double ke, double g, double lambda) {
    HandLoop l;
    l.m = loop.mdof->mass;
    l.c = loop.mdof->damping;
    l.k = loop.mdof->stiffness;
    l.interface_dof = 1;
    l.m(1, 1) -= 5.0;
    l.c(1, 1) -= 20.0;
    l.k(1, 1) -= 4.0e5;  // the nominal specimen
    l.me = 5.0;
    l.ce = 20.0;
    l.ke = ke;
    l.scale = lambda;
    l.den = {8.0e6, 4.0e4 + ke / 50.0, 300.0, 1.0};
    l.num = {g * 8.0e6};
    l.sample_time_s = 0.5e-3;
    return HandSpectralRadius(l);
  };
  // A scale where the nominal loop is close to its limit, found from the hand loop itself.
  double lo = 0.0, hi = 64.0;
  for (int i = 0; i < 60; ++i) (hand(4.0e5, 1.0, 0.5 * (lo + hi)) < 1.0 ? lo : hi) = 0.5 * (lo + hi);
  const double scale = lo;
  INFO("nominal hand-loop scale margin " << scale);
  REQUIRE(scale > 0.0);
  REQUIRE(scale < 64.0);
  stability::MonteCarloOptions o;
  o.samples = 3000;
  o.seed = 29;
  const auto mc = stability::RunMonteCarlo(family, stability::LoopDistributions(loop), scale, o, test);
  REQUIRE(mc.sampled_data);
  INFO(mc.FullReport());
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> ke(3.0e5, 5.0e5);
  std::normal_distribution<double> g(1.0, 0.05);
  std::size_t unstable = 0;
  for (int i = 0; i < 3000; ++i) {
    const double q_ke = ke(rng), q_g = g(rng);
    if (hand(q_ke, q_g, scale) >= 1.0) ++unstable;
  }
  INFO("independent unstable " << unstable << " of 3000, Monte Carlo " << mc.sampled_data->unstable);
  REQUIRE(mc.sampled_data->unstable_fraction > 0.05);
  REQUIRE(mc.sampled_data->unstable_fraction < 0.95);
  const auto ci = stability::WilsonInterval(unstable, 3000);
  CHECK(ci[0] <= mc.sampled_data->ci95[1]);
  CHECK(mc.sampled_data->ci95[0] <= ci[1]);
  constexpr double kRadiusTolerance = 1e-9;  // as in the SDOF case
  REQUIRE(mc.sampled_data->worst);
  const auto& w = mc.sampled_data->worst->parameters;
  CHECK_THAT(1.0 + mc.sampled_data->worst->spectral_abscissa, Catch::WithinAbs(hand(w.at("ke"), w.at("g"), scale), kRadiusTolerance));
}

TEST_CASE("Sampled-data Monte Carlo of the benchmark loop with PLC at lambda = 1 is the same for one thread and for two", "[loop_monte_carlo]") {
  const model::LoopDescription loop = Benchmark();
  const lti::TransferFunction h = model::InterfaceReceptance(*loop.mdof, loop.ImpedanceAt());
  model::LoopDescription plc = loop;
  plc.compensator.kind = "plc";
  const compensation::Compensator c = compensation::MakeLoopCompensator(plc).compensator;
  const auto family = stability::MakeMdofFamily(plc, h, c.continuous());
  const auto test = stability::MakeMdofSampledDataTest(plc, c.discrete());
  stability::MonteCarloOptions o;
  o.samples = 3000;
  o.seed = 2026;
  o.threads = 1;
  const auto one = stability::RunMonteCarlo(family, stability::LoopDistributions(plc), 1.0, o, test);
  o.threads = 2;
  const auto two = stability::RunMonteCarlo(family, stability::LoopDistributions(plc), 1.0, o, test);
  REQUIRE(one.sampled_data);
  REQUIRE(two.sampled_data);
  INFO(one.FullReport());
  CHECK(one.sampled_data->unstable == two.sampled_data->unstable);
  CHECK(one.sampled_data->worst->index == two.sampled_data->worst->index);
  CHECK(one.sampled_data->worst->spectral_abscissa == two.sampled_data->worst->spectral_abscissa);
  // PLC stabilises the benchmark at lambda = 1 (its nominal specimen_scale_margin is 2.5, README):
  // the worst sample of the box's distributions stays inside the unit circle.
  CHECK(one.sampled_data->worst->spectral_abscissa < 0.0);
}

TEST_CASE("The sampled-data test of an Eq. 1 coefficient box is the Eq. 1 engine's loop at each sample", "[loop_monte_carlo]") {
  // The general builder (any actuator) against BuildSampledDataLoop (ServoModel): one corner-ish
  // plant of the box, its characteristic roots' largest modulus. Both are exact ZOH loops of the
  // same plant: they agree to round-off of their root computations.
  constexpr double kSameRadius = 1e-9;
  const model::LoopDescription loop = model::ParseLoopText(
      "[actuator]\npreset = \"tang2018\"\n[structure]\ndamping_ratio = 0.02\n[compensator]\nkind = \"none\"\nsample_rate_hz = 2000\n", "eq1.toml");
  REQUIRE(loop.Box().coefficient_box);
  const model::Structure structure{5.0, 0.02};
  const lti::TransferFunction ic(P({-24.0, 25.0}), P({0.0, 1.0}), 0.5e-3);
  const auto test = stability::MakeSdofSampledDataTest(loop, structure, SpecimenTerm::kStiffness, ic);
  const auto laws = stability::LoopDistributions(loop);
  REQUIRE(laws.size() == 4);
  for (std::uint64_t i = 0; i < 5; ++i) {
    const std::vector<double> q = stability::DrawParameters(laws, 17, i);
    const auto mine = stability::TestSampledDataLoop(test.loop_of(test.plant_at(q)), 0.3);
    // The draws by name (the box lists a0..a3 in name order).
    std::map<std::string, double> a;
    for (std::size_t k = 0; k < laws.size(); ++k) a[laws[k].name] = q[k];
    const auto eq1 = stability::BuildSampledDataLoop(structure, SpecimenTerm::kStiffness, model::ServoModel(a.at("a3"), a.at("a2"), a.at("a1"), a.at("a0")), ic);
    double radius = 0.0;
    for (const auto& w : (eq1.a_w + eq1.b_w * 0.3).Roots()) radius = std::max(radius, std::abs((1.0 + w) / (1.0 - w)));
    CHECK_THAT(mine.spectral_radius, Catch::WithinAbs(radius, kSameRadius));
  }
}

TEST_CASE("An exception thrown by some samples of a loop Monte Carlo reaches the caller", "[loop_monte_carlo][fail_closed]") {
  // Not polynomial (e^q), so the samples call loop_at inside the parallel region; it throws for
  // q in (0.1, 0.3), clear of the representation's grid (q = +/-1) and check points (q = +/-0.5).
  stability::ParametricLoopFamily f;
  f.names = {"q"};
  f.lower = {-1.0};
  f.upper = {1.0};
  f.nominal = {0.0};
  f.degrees = {1};
  f.loop_at = [](const std::vector<double>& q) {
    if (q[0] > 0.1 && q[0] < 0.3) throw std::runtime_error(fmt::format("plant evaluation failed at q = {}", q[0]));
    stability::DelayedAffineLoop l;
    l.a = lti::Polynomial({2.0 + std::exp(q[0]), 3.0, 1.0});
    l.b_delayed = lti::Polynomial({1.0});
    l.delay_s = 0.01;
    return l;
  };
  const std::vector<stability::ParameterDistribution> laws{{"q", "uniform", 0.0, 0.0, -1.0, 1.0}};
  stability::MonteCarloOptions options;
  options.samples = 200;
  options.threads = 2;
  CHECK_THROWS_WITH(stability::RunMonteCarlo(f, laws, 0.5, options), Catch::Contains("plant evaluation failed"));
  // The fast (polynomial, multi-threaded) path: the margin of every sample with q != 0 throws (a
  // delayed term of A's degree is of neutral type).
  stability::ParametricLoopFamily g = f;
  g.loop_at = [](const std::vector<double>& q) {
    stability::DelayedAffineLoop l;
    l.a = lti::Polynomial({2.0, 3.0, 1.0});
    l.b_delayed = lti::Polynomial({1.0, 0.0, 0.5 + 0.5 * q[0]});
    l.delay_s = 0.01;
    return l;
  };
  REQUIRE(stability::PolynomialLoopFamily::Build(g));
  CHECK_THROWS_AS(stability::RunMonteCarlo(g, laws, 0.5, options), std::invalid_argument);
}

TEST_CASE("Loop Monte Carlo of the Eq. 13 box agrees with the Eq. 1 Monte Carlo within the 95 % intervals, uniform and normal",
          "[loop_monte_carlo]") {
  // The two draw different samples from one law; their unstable fractions are two estimates of one
  // proportion, so their Wilson intervals overlap. At the nominal margin the fraction is well
  // inside (0, 1), so the comparison has power.
  const auto servo = model::ServoModel::Preset("tang2018");
  const model::LoopDescription loop = model::LoopDescription::FromServo(servo, 0.10, "tang2018");
  const model::Structure structure{5.0, 0.02};
  const model::RthsLoop rths_loop(structure, SpecimenTerm::kStiffness, servo, std::nullopt);
  const double ratio = stability::ComputeNominalMargin(rths_loop.Affine()).ratio;
  const auto family = stability::MakeSdofFamily(loop, structure, SpecimenTerm::kStiffness, std::nullopt);
  constexpr std::size_t kSamples = 20000;
  for (const auto distribution : {stability::SamplingDistribution::kUniform, stability::SamplingDistribution::kNormal}) {
    stability::Eq1MonteCarloOptions eq1;
    eq1.samples = kSamples;
    eq1.seed = 7;
    eq1.distribution = distribution;
    eq1.progress = false;
    eq1.find_worst_sample = false;
    const auto a = stability::RunEq1MonteCarlo(rths_loop, model::ParameterBox(servo, 0.10), ratio, eq1);
    std::vector<stability::ParameterDistribution> laws = stability::LoopDistributions(loop);
    if (distribution == stability::SamplingDistribution::kNormal)
      for (auto& d : laws) {  // RunEq1MonteCarlo's normal law: nominal x (1 + sigma z), sigma = half-width / 3, untruncated
        d.law = "normal";
        d.sigma = 0.10 / 3.0 * d.nominal;
        d.lower = -std::numeric_limits<double>::infinity();
        d.upper = std::numeric_limits<double>::infinity();
      }
    stability::MonteCarloOptions o;
    o.samples = kSamples;
    o.seed = 7;
    o.find_worst_sample = false;
    const auto b = stability::RunMonteCarlo(family, laws, ratio, o);
    INFO(stability::to_string(distribution) << ": Eq. 1 " << a.unstable_fraction << ", loop " << b.continuous.unstable_fraction);
    REQUIRE(a.unstable_fraction > 0.05);
    REQUIRE(a.unstable_fraction < 0.95);
    CHECK(a.ci95[0] <= b.continuous.ci95[1]);
    CHECK(b.continuous.ci95[0] <= a.ci95[1]);
    CHECK_FALSE(b.continuous.worst);
  }
}
