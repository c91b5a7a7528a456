// The loop file: every actuator form, named parameters shared between blocks, MDOF matrices, and
// one clear error naming the key for each bad input.

#include <catch2/catch.hpp>

#include <complex>
#include <string>

#include <fmt/format.h>

#include "model/interface_receptance.hpp"
#include "model/loop_file.hpp"

using namespace rths;

namespace {

// The benchmark control problem's plant (shared/data/rths_benchmark/README.md), written with
// names GiNaC also uses for functions (beta1, zeta are fine as parameter names).
const char* kBenchmarkLoop = R"toml(
[parameters]
gain = 1.0261
a1b0 = 2.1283e13
a2 = 4.2297e6
a3 = { nominal = 3.3, sigma = 1.3 }
beta1 = { nominal = 425, sigma = 3.3 }
beta2 = { nominal = 9.9976e4, sigma = 3.3e3 }
me = 29.13
ce = 114.6
ke = { nominal = 1.19e6, sigma = 5.0e4 }
[actuator]
expression = "gain*a1b0/((s^2+beta1*s+beta2)*((s+a3)*(me*s^2+ce*s+ke)+a2*s)+a1b0)"
[structure]
mass = [[1000, 0], [0, 1000]]
damping = [[2000, -500], [-500, 1000]]
stiffness = [[2.6e7, -1.2e7], [-1.2e7, 1.2e7]]
interface_dof = 1
[specimen]
impedance = "me*s^2 + ce*s + ke"
)toml";

std::string Eq12Loop(const std::string& actuator) { return "[actuator]\n" + actuator + "\n[structure]\ndamping_ratio = 0.02\n"; }

}  // namespace

TEST_CASE("Every actuator form of the loop file gives the same transfer function for the same plant") {
  constexpr double kSame = 1e-12;  // relative: the forms differ only by formatting and GiNaC's rational arithmetic
  const auto preset = model::ParseLoopText(Eq12Loop("preset = \"tang2018\""), "preset.toml").ActuatorAt();
  const auto servo = model::ServoModel::Preset("tang2018");
  const auto& c = servo.coefficients();
  const auto coefficients =
      model::ParseLoopText(Eq12Loop(fmt::format("coefficients = [{:.17g}, {:.17g}, {:.17g}, {:.17g}]", c[0], c[1], c[2], c[3])), "c.toml").ActuatorAt();
  const auto rational = model::ParseLoopText(
      Eq12Loop(fmt::format("numerator = [{:.17g}]\ndenominator = [1, {:.17g}, {:.17g}, {:.17g}, {:.17g}]", c[3], c[0], c[1], c[2], c[3])), "r.toml")
                            .ActuatorAt();
  const auto expression = model::ParseLoopText(
      fmt::format("[parameters]\nA3 = {:.17g}\nA2 = {:.17g}\nA1 = {:.17g}\nA0 = {:.17g}\n", c[0], c[1], c[2], c[3]) +
          Eq12Loop("expression = \"A0/(s^4 + A3*s^3 + A2*s^2 + A1*s + A0)\""),
      "e.toml")
                              .ActuatorAt();
  for (double w : {1.0, 30.0, 300.0, 3000.0}) {
    const auto ref = servo.FrequencyResponse(w);
    for (const auto* g : {&preset, &coefficients, &rational, &expression}) CHECK(std::abs(g->FrequencyResponse(w) / ref - 1.0) < kSame);
  }
}

TEST_CASE("A parameter shared between the actuator and the specimen is one value in both") {
  const auto loop = model::ParseLoopText(kBenchmarkLoop, "benchmark.toml");
  REQUIRE(loop.is_mdof());
  CHECK(loop.UncertainParameters() == std::vector<std::string>{"a3", "beta1", "beta2", "ke"});
  model::ParameterValues v = loop.NominalValues();
  v["ke"] = 1.25e6;
  const auto z = loop.ImpedanceAt(v);
  CHECK(z[0] == 1.25e6);
  // The actuator's DC gain gain*a1b0/(beta2*a3*ke + a1b0) moves with ke too (closed form).
  const double expected = 1.0261 * 2.1283e13 / (9.9976e4 * 3.3 * 1.25e6 + 2.1283e13);
  CHECK_THAT(loop.ActuatorAt(v).DcGain(), Catch::Matchers::WithinRel(expected, 1e-12));
  // 4 uncertain parameters at +/- 1 sigma (box_sigmas default 1): 16 corners.
  CHECK(loop.Vertices().size() == 16);
}

TEST_CASE("The interface receptance equals a direct complex solve of the numerical substructure") {
  constexpr double kSolveAgreement = 1e-9;  // eigenvalue-built polynomials against an LU solve
  const auto loop = model::ParseLoopText(kBenchmarkLoop, "benchmark.toml");
  const auto z = loop.ImpedanceAt();
  const auto h = model::InterfaceReceptance(*loop.mdof, z);
  for (double w : {0.5, 20.0, 150.0, 900.0}) {
    const std::complex<double> s(0.0, w);
    Eigen::MatrixXcd d = loop.mdof->mass.cast<std::complex<double>>() * s * s + loop.mdof->damping.cast<std::complex<double>>() * s +
                         loop.mdof->stiffness.cast<std::complex<double>>();
    d(0, 0) -= z[2] * s * s + z[1] * s + z[0];
    Eigen::VectorXcd e = Eigen::VectorXcd::Zero(2);
    e[0] = 1.0;
    const std::complex<double> direct = d.lu().solve(e)[0];
    CHECK(std::abs(h.FrequencyResponse(w) / direct - 1.0) < kSolveAgreement);
  }
}

TEST_CASE("Bad loop files are refused with one message naming the key") {
  struct Case {
    const char* name;
    std::string text;
    std::vector<std::string> says;
  };
  const std::string sdof = "[structure]\ndamping_ratio = 0.02\n";
  const std::string mdof_tail = "interface_dof = 1\n[specimen]\nimpedance = \"2*s^2 + 3*s + 100\"\n";
  const std::vector<Case> cases{
      {"unknown parameter", "[actuator]\nexpression = \"k/(s+k2)\"\n[parameters]\nk = 1\n" + sdof, {"actuator.expression", "k2"}},
      {"non-rational expression", "[actuator]\nexpression = \"exp(-s)/(s+1)\"\n" + sdof, {"actuator.expression", "not a rational function"}},
      {"improper actuator", "[actuator]\nnumerator = [1, 0, 0]\ndenominator = [1, 1]\n" + sdof, {"actuator", "improper"}},
      {"non-symmetric mass",
       "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[1, 0.5], [0, 1]]\ndamping = [[1, 0], [0, 1]]\nstiffness = [[10, 0], [0, 10]]\n" + mdof_tail,
       {"structure.mass", "not symmetric"}},
      {"indefinite mass",
       "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[1, 2], [2, 1]]\ndamping = [[1, 0], [0, 1]]\nstiffness = [[10, 0], [0, 10]]\n" + mdof_tail,
       {"structure.mass", "positive definite"}},
      {"interface DOF out of range",
       "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[10, 0], [0, 10]]\ndamping = [[1, 0], [0, 1]]\nstiffness = [[1000, 0], [0, 1000]]\n"
       "interface_dof = 3\n[specimen]\nimpedance = \"1\"\n",
       {"interface_dof", "1..2"}},
      {"impedance of degree 3",
       "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[10, 0], [0, 10]]\ndamping = [[1, 0], [0, 1]]\nstiffness = [[1000, 0], [0, 1000]]\n"
       "interface_dof = 1\n[specimen]\nimpedance = \"s^3 + 1\"\n",
       {"specimen.impedance", "degree 3"}},
      {"custom C(z) with a zero denominator",
       "[actuator]\npreset = \"tang2018\"\n" + sdof + "[compensator]\nkind = \"custom\"\nnumerator = [1]\ndenominator = [0, 0]\n",
       {"denominator", "zero"}},
      {"preset and expression", "[actuator]\npreset = \"tang2018\"\nexpression = \"1/(s+1)\"\n" + sdof, {"[actuator]", "preset and expression"}},
      {"unknown key", "[actuator]\npreset = \"tang2018\"\nwhatever = 1\n" + sdof, {"whatever", "accepted"}},
      {"sigma <= 0", "[parameters]\nk = { nominal = 1, sigma = 0 }\n[actuator]\nexpression = \"k/(s+1)\"\n" + sdof, {"parameters.k", "sigma"}},
      {"range lo >= hi", "[parameters]\nk = { nominal = 1, range = [2, 1] }\n[actuator]\nexpression = \"k/(s+1)\"\n" + sdof, {"parameters.k", "range"}},
      {"nominal outside range", "[parameters]\nk = { nominal = 5, range = [1, 2] }\n[actuator]\nexpression = \"k/(s+1)\"\n" + sdof,
       {"parameters.k", "outside"}},
      {"box_sigmas <= 0", "[actuator]\npreset = \"tang2018\"\n[uncertainty]\nbox_sigmas = 0\n" + sdof, {"box_sigmas"}},
      {"uncertain parameter no block uses", "[parameters]\nk = { nominal = 1, sigma = 0.1 }\n[actuator]\nexpression = \"1/(s+1)\"\n" + sdof,
       {"parameters.k", "no block uses it"}},
      {"delay formula in s", "[parameters]\ntau = 0.001\n[actuator]\npreset = \"tang2018\"\ndelay_s = \"tau*s\"\n" + sdof, {"delay_s", "must not depend on s"}},
      {"negative delay formula", "[parameters]\ntau = -0.001\n[actuator]\npreset = \"tang2018\"\ndelay_s = \"tau\"\n" + sdof, {"delay_s", ">= 0"}},
      {"unstable actuator", "[actuator]\nnumerator = [1]\ndenominator = [1, -1]\n" + sdof, {"actuator", "right half-plane"}},
  };
  for (const auto& c : cases) {
    INFO(c.name);
    try {
      model::ParseLoopText(c.text, "bad.toml");
      FAIL("accepted");
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      INFO(message);
      CHECK(message.rfind("bad.toml", 0) == 0);
      CHECK(message.find('\n') == std::string::npos);
      for (const auto& s : c.says) CHECK(message.find(s) != std::string::npos);
    }
  }
}

TEST_CASE("A delay written as a formula varies with its parameter at the corners of the box") {
  const auto loop = model::ParseLoopText(
      "[parameters]\ntau = { nominal = 0.002, range = [0.0015, 0.003] }\n[actuator]\npreset = \"experimental\"\ndelay_s = \"tau\"\n"
      "[structure]\ndamping_ratio = 0.02\n",
      "tau.toml");
  CHECK(loop.actuator.delay_s == 0.002);
  const auto v = loop.Vertices();
  REQUIRE(v.size() == 2);
  CHECK(v[0].delay_s == 0.0015);
  CHECK(v[1].delay_s == 0.003);
}

TEST_CASE("The uncertainty box of a loop: named parameters with their degrees, or the Eq. 13 box of a3..a0") {
  const auto named = model::ParseLoopText(
      "[parameters]\nk = { nominal = 2.0, sigma = 0.5 }\nc = { nominal = 1.0, range = [0.5, 2.0] }\nm = 3.0\n[uncertainty]\nbox_sigmas = 1.6\n"
      "[actuator]\nexpression = \"k^2*1e4/(s^2 + c*100*s + k^2*1e4)\"\n",
      "named.toml");
  const model::UncertaintyBox box = named.Box();
  REQUIRE(box.size() == 2);
  CHECK_FALSE(box.coefficient_box);
  const std::size_t ik = box.names[0] == "k" ? 0 : 1, ic = 1 - ik;
  REQUIRE(box.names[ik] == "k");
  REQUIRE(box.names[ic] == "c");
  CHECK(box.degrees[ik] == 2);
  CHECK(box.degrees[ic] == 1);
  CHECK(box.lower[ik] == 2.0 - 1.6 * 0.5);
  CHECK(box.upper[ic] == 2.0);
  // Not normalised: at k = 3 the numerator is 9e4 as written (the denominator's s^2 coefficient 1).
  const auto g = named.ActuatorPolynomialsAt({{"k", 3.0}});
  CHECK_THAT(g.num()[0] / g.den()[2], Catch::WithinRel(9e4, 1e-12));
  const auto eq1 = model::ParseLoopText("[actuator]\npreset = \"tang2018\"\n[uncertainty]\nrelative = 0.2\n", "eq1.toml");
  const model::UncertaintyBox cb = eq1.Box();
  REQUIRE(cb.coefficient_box);
  // In name order, as a box of named parameters a0..a3 is: one box however it is written.
  REQUIRE(cb.names == std::vector<std::string>{"a0", "a1", "a2", "a3"});
  const auto servo = model::ServoModel::Preset("tang2018");
  for (int k = 0; k < 4; ++k) {
    const double a = servo.coefficients()[static_cast<std::size_t>(3 - k)];  // coefficients() is a3..a0
    CHECK_THAT(cb.lower[k], Catch::WithinRel(0.8 * a, 1e-12));
    CHECK_THAT(cb.upper[k], Catch::WithinRel(1.2 * a, 1e-12));
  }
  // a0 moves the numerator with it (G(0) = 1 at every plant).
  const auto a = eq1.ActuatorPolynomialsAt({{"a0", cb.upper[3]}, {"a3", cb.lower[0]}});
  CHECK_THAT(a.num()[0], Catch::WithinRel(a.den()[0], 1e-12));
  CHECK_THAT(a.den()[3], Catch::WithinRel(cb.lower[0], 1e-12));
}

TEST_CASE("WithControllerValues replaces the controller's numbers, keeps the rest of the text, and reads back exactly") {
  const std::string text = std::string(kBenchmarkLoop) +
                           "[controller]  # the tracking controller\n"
                           "sample_rate_hz = 4096\n"
                           "feedback = { kind = \"pi\", kp = 2, ki = 95 }  # u = C (y_p - x_m)\n"
                           "feedforward = { kind = \"lead\", gain = 50.8316336, zero = 168.6036181, pole = 8570.397339 }\n";
  // Values that need all 17 digits, and one the block does not have yet (a pid's kd is optional).
  const double kp = 1.0 / 3.0, zero = 168.6036181 * (1.0 + 1e-15);
  const std::string out = model::WithControllerValues(text, "test", {{"feedback.kp", kp}, {"feedforward.zero", zero}});
  const auto loop = model::ParseLoopText(out, "test");
  CHECK(loop.controller.feedback->kp == kp);
  CHECK(loop.controller.feedback->ki == 95.0);
  CHECK(loop.controller.feedforward->zero == zero);
  CHECK(loop.controller.feedforward->pole == 8570.397339);
  // Only the two numbers changed: the comments and every other line are as written.
  CHECK(out.find("# the tracking controller") != std::string::npos);
  CHECK(out.find("ki = 95 }  # u = C (y_p - x_m)") != std::string::npos);
  CHECK(out.substr(0, std::string(kBenchmarkLoop).size()) == kBenchmarkLoop);

  // A key the block lacks is added: in an inline table and in a standard one.
  const std::string pid = std::string(kBenchmarkLoop) + "[controller]\nsample_rate_hz = 4096\nfeedback = { kind = \"pid\", kp = 2, ki = 95 }\n";
  const auto with_kd = model::ParseLoopText(model::WithControllerValues(pid, "test", {{"feedback.kd", 1e-6}, {"feedback.tf", 1e-3}}), "test");
  CHECK(with_kd.controller.feedback->kd == 1e-6);
  CHECK(with_kd.controller.feedback->tf == 1e-3);
  const std::string standard = std::string(kBenchmarkLoop) + "[controller]\nsample_rate_hz = 4096\n[controller.feedback]\nkind = \"pid\"\nkp = 2\nki = 95\n";
  const auto table = model::ParseLoopText(model::WithControllerValues(standard, "test", {{"feedback.kp", 2.5}, {"feedback.kd", 1e-6}, {"feedback.tf", 1e-3}}), "test");
  CHECK(table.controller.feedback->kp == 2.5);
  CHECK(table.controller.feedback->kd == 1e-6);
  CHECK(table.controller.feedback->tf == 1e-3);
  CHECK_THROWS_WITH(model::WithControllerValues(kBenchmarkLoop, "lab.toml", {{"feedback.kp", 1.0}}),
                    Catch::Contains("lab.toml") && Catch::Contains("[controller]"));
  CHECK_THROWS_WITH(model::WithControllerValues(text, "lab.toml", {{"feedback.kind", 1.0}}), Catch::Contains("controller.feedback.kind"));
}

TEST_CASE("WithCompensatorDelay sets the compensator's delay_s, drops its other delay keys and keeps the rest of the text") {
  const std::string text =
      "# a rig\n[actuator]\npreset = \"tang2018\"\n[compensator]\nkind = \"ic\"  # the inverse compensator\ndelay_steps = 18\n"
      "sample_rate_hz = 2000\n[structure]\ndamping_ratio = 0.02\n";
  const double delay = 0.0123456789012345;
  const std::string out = model::WithCompensatorDelay(text, "test", delay);
  CHECK(out.find("delay_steps") == std::string::npos);
  CHECK(out.find("# the inverse compensator") != std::string::npos);
  CHECK(out.find("# a rig") != std::string::npos);
  const auto loop = model::ParseLoopText(out, "test");
  REQUIRE(loop.compensator.delay_s);
  CHECK(*loop.compensator.delay_s == delay);  // the shortest text that reads back exactly
  CHECK_FALSE(loop.compensator.delay_steps);
  CHECK(loop.compensator.kind == "ic");
  CHECK(loop.compensator.sample_rate_hz == 2000.0);
  // delay_s already there is replaced; delay = "auto" goes.
  const auto again = model::ParseLoopText(model::WithCompensatorDelay("[actuator]\npreset = \"tang2018\"\n[compensator]\nkind = \"lae\"\n"
                                                                     "delay = \"auto\"\n", "t", 0.01), "t");
  CHECK(*again.compensator.delay_s == 0.01);
  CHECK_FALSE(again.compensator.delay_auto);
  const auto replaced = model::ParseLoopText(model::WithCompensatorDelay(out, "t", 0.02), "t");
  CHECK(*replaced.compensator.delay_s == 0.02);
  CHECK_THROWS_WITH(model::WithCompensatorDelay("[actuator]\npreset = \"tang2018\"\n", "nofile.toml", 0.01),
                    Catch::Contains("nofile.toml") && Catch::Contains("[compensator]"));
  CHECK_THROWS_WITH(model::WithCompensatorDelay("compensator = { kind = \"lae\" }\n[actuator]\npreset = \"tang2018\"\n", "inline.toml", 0.01),
                    Catch::Contains("inline"));
  CHECK_THROWS_WITH(model::WithCompensatorDelay(text, "t", -1.0), Catch::Contains("delay_s"));
}

TEST_CASE("WithControllerValues replaces a rational block's coefficient and refuses one it lacks") {
  const std::string text = "[actuator]\npreset = \"tang2018\"\n[controller]\nsample_rate_hz = 2000\n"
                           "feedback = { numerator = [2, 95], denominator = [1, 0] }  # (2 s + 95)/s\n";
  const double v = 2.5727938898739;
  const std::string out = model::WithControllerValues(text, "t", {{"feedback.numerator[0]", v}, {"feedback.denominator[1]", 0.5}});
  CHECK(out.find("# (2 s + 95)/s") != std::string::npos);
  const auto loop = model::ParseLoopText(out, "t");
  REQUIRE(loop.controller.feedback);
  CHECK(loop.controller.feedback->numerator == std::vector<double>{v, 95.0});
  CHECK(loop.controller.feedback->denominator == std::vector<double>{1.0, 0.5});
  CHECK_THROWS_WITH(model::WithControllerValues(text, "t", {{"feedback.numerator[2]", 1.0}}), Catch::Contains("has 2"));
  CHECK_THROWS_WITH(model::WithControllerValues(text, "t", {{"feedback.zeros[0]", 1.0}}), Catch::Contains("no such coefficient"));
}
