#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "model/rths_loop.hpp"
#include "symbolic/symbolic_transfer_function.hpp"

using namespace rths;

TEST_CASE("The symbolic loop of Fig. 4 equals the numeric loop for every term") {
  std::mt19937_64 gen(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::pair<symbolic::SymbolicTerm, model::SpecimenTerm> terms[] = {
      {symbolic::SymbolicTerm::kStiffness, model::SpecimenTerm::kStiffness},
      {symbolic::SymbolicTerm::kMass, model::SpecimenTerm::kMass},
      {symbolic::SymbolicTerm::kDamping, model::SpecimenTerm::kDamping}};
  for (const auto& [st, mt] : terms) {
    const auto sym = symbolic::SymbolicLoop(st);
    for (int trial = 0; trial < 5; ++trial) {
      const double fn = 0.5 + 19.0 * u(gen), xi = 0.01 + 0.1 * u(gen), p = u(gen);
      const model::ServoModel servo(700 * (0.9 + 0.2 * u(gen)), 3.4e5, 6.5e7, 5.7e9 * (0.9 + 0.2 * u(gen)));
      const auto numeric = sym.Evaluate({{"p", p}, {"omega_n", 2 * M_PI * fn}, {"xi", xi}, {"a0", servo.a0()},
                                         {"a1", servo.a1()}, {"a2", servo.a2()}, {"a3", servo.a3()}});
      const model::RthsLoop loop({fn, xi}, mt, servo);
      for (double f : {0.3, 2.0, 15.0, 80.0}) {
        const auto expected = loop.LoopFrequencyResponse(p, 2 * M_PI * f);
        // Both sides are double-precision evaluations of the same rational function.
        CHECK(std::abs(numeric.FrequencyResponse(2 * M_PI * f) - expected) < 1e-9 * std::abs(expected));
      }
    }
  }
}

TEST_CASE("The symbolic loop prints as LaTeX with the paper's symbols") {
  const auto tex = symbolic::SymbolicLoop(symbolic::SymbolicTerm::kStiffness).Latex();
  CHECK_THAT(tex, Catch::Contains("\\frac{"));
  CHECK_THAT(tex, Catch::Contains("\\omega_{n}"));
  CHECK_THAT(tex, Catch::Contains("a_{0}"));
}

TEST_CASE("Tustin substitution done symbolically matches the numeric conversion") {
  const symbolic::SymbolicTransferFunction ic("(n+1)*z - n", "z", "z", {"n"});
  const auto cont = ic.TustinToContinuous("T");
  const auto a = cont.Evaluate({{"n", 24.0}, {"T", 5e-4}});
  const auto b = ic.Evaluate({{"n", 24.0}}, 5e-4).TustinToContinuous();
  for (double f : {1.0, 100.0, 700.0}) {
    const auto x = a.FrequencyResponse(2 * M_PI * f), y = b.FrequencyResponse(2 * M_PI * f);
    CHECK(std::abs(x - y) < 1e-10 * std::abs(y));
  }
}

TEST_CASE("Malformed formulas and missing parameters are clear errors") {
  CHECK_THROWS_WITH(symbolic::SymbolicTransferFunction("a0*(", "1", "s", {"a0"}), Catch::Contains("does not parse"));
  CHECK_THROWS_WITH(symbolic::SymbolicTransferFunction("q*s", "1", "s", {"a0"}), Catch::Contains("does not parse"));
  const symbolic::SymbolicTransferFunction tf("a0", "s + a0", "s", {"a0"});
  CHECK_THROWS_WITH(tf.Evaluate({}), Catch::Contains("'a0' has no value"));
}

TEST_CASE("Symbolic transfer functions can be built, used and destroyed on several threads at once") {
  // Each thread parses formulas in parameters of its own names (new entries of the process-wide
  // symbol table) and in shared ones, substitutes and evaluates them. Run serially, the same
  // formulas give the reference values; the parallel results must be the same numbers.
  constexpr int kThreads = 8;
  constexpr int kPerThread = 400;  // enough that an unguarded symbol table crashes (it did, SIGSEGV)
  auto work = [](int t, int i) {
    const std::string k = "kpar" + std::to_string(t) + "_" + std::to_string(i);
    const rths::symbolic::SymbolicTransferFunction g("a0", "s^2 + " + k + "*s + a0", "s", {k, "a0"});
    const auto h = g.ComplementarySensitivity();
    return h.Evaluate({{k, 1.0 + t}, {"a0", 2.0 + i}}, 0.0).DcGain();
  };
  std::vector<std::vector<double>> serial(kThreads, std::vector<double>(kPerThread));
  for (int t = 0; t < kThreads; ++t)
    for (int i = 0; i < kPerThread; ++i) serial[t][i] = work(t, i);
  std::vector<std::vector<double>> parallel(kThreads, std::vector<double>(kPerThread));
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        work(t + kThreads, i);  // names no serial run has made yet: the symbol table grows here
        parallel[t][i] = work(t, i);
      }
    });
  for (auto& th : threads) th.join();
  CHECK(parallel == serial);  // the same formulas, the same arithmetic: equal to the last bit
}

TEST_CASE("Parameter degrees are the highest powers in the expanded numerator and denominator") {
  // The benchmark's actuator: multilinear in a3, beta1, beta2, ke (degree 1 each), not in me.
  const symbolic::SymbolicTransferFunction g("gain*a1b0/((s^2+beta1*s+beta2)*((s+a3)*(me*s^2+ce*s+ke)+a2*s)+a1b0)", "s",
                                             {"gain", "a1b0", "a2", "a3", "beta1", "beta2", "me", "ce", "ke"});
  const auto d = g.ParameterDegrees();
  for (const char* name : {"gain", "a1b0", "a2", "a3", "beta1", "beta2", "me", "ce", "ke"}) CHECK(d.at(name) == 1);
  const symbolic::SymbolicTransferFunction q("k^2/(s + k*m^3)", "s", {"k", "m", "unused"});
  const auto e = q.ParameterDegrees();
  CHECK(e.at("k") == 2);
  CHECK(e.at("m") == 3);
  CHECK(e.at("unused") == 0);
}
