#include "identification/loop_file_writer.hpp"

#include <cmath>
#include <map>

#include <catch2/catch.hpp>
#include <toml++/toml.h>

#include "lab_records.hpp"
#include "lti/stability_tests.hpp"
#include "model/loop_file.hpp"

using namespace rths;
using namespace rths::identification;

namespace {

// (n, n) Pade approximant of e^{-s tau}, ascending coefficients, written out here.
std::pair<lti::Polynomial, lti::Polynomial> Pade(double tau, int n) {
  Eigen::VectorXd num(n + 1), den(n + 1);
  double c = 1.0;
  for (int k = 0; k <= n; ++k) {
    num(k) = c * std::pow(-tau, k);
    den(k) = c * std::pow(tau, k);
    c *= static_cast<double>(n - k) / ((2.0 * n - k) * (k + 1.0));
  }
  return {lti::Polynomial(num), lti::Polynomial(den)};
}

// Nominal stiffness margin at fn, xi = 0.02 (NOTES.md's loop) of G = num/den e^{-s tau}: the
// largest p with chi(p) = (s^2 + 2 xi wn s + (1 - p) wn^2) den P_d + p wn^2 num P_n Hurwitz on [0, p],
// by a scan in steps of 1e-3 and bisection (independent of the stability module).
double StiffnessMargin(const lti::Polynomial& num, const lti::Polynomial& den, double tau, double fn) {
  const double wn = 2 * test::kPi * fn, xi = 0.02;
  const auto pade = tau > 0.0 ? Pade(tau, 8) : std::make_pair(lti::Polynomial{1.0}, lti::Polynomial{1.0});
  const lti::Polynomial& pn = pade.first;  // not a structured binding: a lambda cannot capture one in C++17
  const lti::Polynomial& pd = pade.second;
  auto stable = [&](double p) {
    const lti::Polynomial structure{(1.0 - p) * wn * wn, 2 * xi * wn, 1.0};
    return lti::IsHurwitz(structure * den * pd + (p * wn * wn) * (num * pn));
  };
  double lo = 0.0;
  for (double p = 1e-3; p <= 1.0; p += 1e-3) {
    if (!stable(p)) {
      double hi = p;
      for (int i = 0; i < 40; ++i) {
        const double mid = 0.5 * (lo + hi);
        (stable(mid) ? lo : hi) = mid;
      }
      return lo;
    }
    lo = p;
  }
  return 1.0;
}

}  // namespace

TEST_CASE("The loop file parses back and its margin is the true actuator's within the fit's uncertainty") {
  test::RecordSpec r;
  r.servo = test::kExperimental;
  r.factor = [](std::complex<double> s) { return 0.95 * std::exp(-0.002 * s); };
  r.seconds = 120.0;
  r.seed = 31;
  IdentifyOptions o;
  o.diagnosis.include_backlash = o.diagnosis.include_friction = false;
  const auto s = Identify(test::MakeRecord(r), o);
  INFO(s.BriefReport() << "\n" << s.diagnosis.evidence);
  const std::string text = FormatLoopFile(s, o, "test record");
  INFO(text);
  const toml::table file = toml::parse(text);
  // Read back by the loop-file parser that `rths margin --loop` uses.
  const model::LoopDescription loop = model::ParseLoopText(text, "identified.toml");
  const lti::TransferFunction g = loop.ActuatorAt();
  const lti::Polynomial num = g.num(), den = g.den();
  const double tau = loop.DelayAt();
  CHECK(loop.UncertainParameters().size() >= 4);
  CHECK(file["uncertainty"]["relative"].value<double>() == o.loop.box_half_width);
  for (const char* p : {"a3", "a2", "a1", "a0"}) {
    CHECK(file["parameters"][p]["nominal"].value<double>().has_value());
    CHECK(file["parameters"][p]["sigma"].value<double>().value_or(-1.0) > 0.0);
  }
  // The written actuator is the model the margins "after" are of: its margin is theirs.
  const double written = StiffnessMargin(num, den, tau, o.loop.fn_hz);
  constexpr double kPadeAndBisection = 1e-4;  // order 8 vs the library's automatic order, bisection to 1e-12
  CHECK_THAT(written, Catch::Matchers::WithinAbs(s.margins_after.nominal.ratio, kPadeAndBisection));

  // The same actuator rebuilt from [parameters] (servo, gain, lag, delay: what this record's
  // diagnosis can hold), then each parameter moved by 2 sigma in turn: the margin's spread.
  std::map<std::string, std::pair<double, double>> params;
  for (const auto& [key, node] : *file["parameters"].as_table())
    params[std::string(key.str())] = {node.as_table()->get("nominal")->value<double>().value(),
                                      node.as_table()->get("sigma")->value<double>().value()};
  auto margin_of = [&](const std::map<std::string, std::pair<double, double>>& p) {
    auto v = [&](const char* k, double fallback) { return p.count(k) ? p.at(k).first : fallback; };
    lti::Polynomial n{v("a0", 0) * v("gain", 1.0)};
    lti::Polynomial d{v("a0", 0), v("a1", 0), v("a2", 0), v("a3", 0), 1.0};
    if (p.count("lag_pole_hz")) d = d * lti::Polynomial{1.0, 1.0 / (2 * test::kPi * v("lag_pole_hz", 1.0))};
    return StiffnessMargin(n, d, v("delay_s", 0.0), o.loop.fn_hz);
  };
  CHECK_THAT(margin_of(params), Catch::Matchers::WithinAbs(written, kPadeAndBisection));
  double spread = 0.0;
  for (const auto& [name, value] : params) {
    auto moved = params;
    moved[name].first += 2.0 * value.second;
    spread += std::abs(margin_of(moved) - written);
  }
  const auto& a = r.servo;
  const double truth =
      StiffnessMargin(lti::Polynomial{0.95 * a[3]}, lti::Polynomial{a[3], a[2], a[1], a[0], 1.0}, 0.002, o.loop.fn_hz);
  INFO("written " << written << ", true " << truth << ", spread " << spread);
  CHECK(std::abs(written - truth) <= spread);
}
