#include <catch2/catch.hpp>

#include <cmath>

#include "model/rths_loop.hpp"

using namespace rths::model;

TEST_CASE("The affine decomposition reproduces 1 + L of the loop transfer function") {
  const auto servo = ServoModel::Preset("tang2018");
  for (auto term : AllSpecimenTerms()) {
    const RthsLoop loop({3.0, 0.02}, term, servo);
    for (double p : {0.1, 0.6}) {
      const auto l = loop.LoopTransferFunction(p);
      for (double f : {0.5, 3.0, 40.0}) {
        const std::complex<double> s(0.0, 2 * M_PI * f);
        const auto one_plus_l = 1.0 + l(s);
        const auto& a = loop.Affine();
        const auto ratio = (a.a(s) + p * a.b(s)) / (a.a(s) - p * (a.loop_num(s) - a.b(s)));
        CHECK(std::abs(one_plus_l - ratio) < 1e-10 * std::abs(one_plus_l));
      }
    }
  }
}

TEST_CASE("Stiffness loop at p matches Eq. (11) times the servo directly") {
  const auto servo = ServoModel::Preset("tang2018");
  const RthsLoop loop({5.0, 0.02}, SpecimenTerm::kStiffness, servo);
  const double w = 2 * M_PI * 5.0, p = 0.2;
  for (double f : {1.0, 5.0, 30.0}) {
    const std::complex<double> s(0.0, 2 * M_PI * f);
    const auto expected = p * w * w * servo.FrequencyResponse(2 * M_PI * f) / (s * s + 2 * 0.02 * w * s + (1 - p) * w * w);
    CHECK(std::abs(loop.LoopFrequencyResponse(p, 2 * M_PI * f) - expected) < 1e-12 * std::abs(expected));
  }
}
