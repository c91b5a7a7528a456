#include <catch2/catch.hpp>

#include <random>
#include <set>

#include "model/servo_model.hpp"

using rths::model::ParameterBox;
using rths::model::ServoModel;

TEST_CASE("Presets are Eq. (12) and Eq. (22)") {
  const auto t = ServoModel::Preset("tang2018");
  CHECK(t.a3() == 714.5);
  CHECK(t.a0() == 5.659e9);
  const auto e = ServoModel::Preset("experimental");
  CHECK(e.a2() == 5.712e5);
  CHECK(e.a1() == 1.716e8);
  CHECK_THROWS_WITH(ServoModel::Preset("nope"), Catch::Contains("tang2018"));
}

TEST_CASE("Servo coefficients must be positive and finite") {
  CHECK_THROWS_WITH(ServoModel(714.5, -3.4e5, 6.469e7, 5.659e9, "test"), Catch::Contains("a2") && Catch::Contains("> 0"));
  CHECK_THROWS_WITH(ServoModel(NAN, 3.4e5, 6.469e7, 5.659e9), Catch::Contains("a3"));
  CHECK_THROWS(ServoModel(1.0, 1.0, 1.0, INFINITY));
}

TEST_CASE("A servo model with right-half-plane poles is refused with its poles named") {
  // s^4 + s^3 + s^2 + 10 s + 100: positive coefficients, but unstable (Routh).
  const ServoModel m(1.0, 1.0, 10.0, 100.0);
  CHECK_FALSE(m.IsStable());
  CHECK_THROWS_WITH(m.RequireStable("--servo"), Catch::Contains("right half-plane") && Catch::Contains("P = 0"));
  CHECK(ServoModel::Preset("tang2018").IsStable());
}

TEST_CASE("The box of Eq. (13) has the printed bounds") {
  const ParameterBox box(ServoModel::Preset("tang2018"), 0.10);
  // Eq. (13), printed to four significant figures.
  constexpr double kPrinted = 5e-4;
  CHECK_THAT(box.Lower(0), Catch::Matchers::WithinRel(643.1, kPrinted));
  CHECK_THAT(box.Upper(0), Catch::Matchers::WithinRel(786.0, kPrinted));
  CHECK_THAT(box.Lower(1), Catch::Matchers::WithinRel(3.054e5, kPrinted));
  CHECK_THAT(box.Upper(1), Catch::Matchers::WithinRel(3.732e5, kPrinted));
  CHECK_THAT(box.Lower(2), Catch::Matchers::WithinRel(5.822e7, kPrinted));
  CHECK_THAT(box.Upper(2), Catch::Matchers::WithinRel(7.116e7, kPrinted));
  CHECK_THAT(box.Lower(3), Catch::Matchers::WithinRel(5.093e9, kPrinted));
  CHECK_THAT(box.Upper(3), Catch::Matchers::WithinRel(6.225e9, kPrinted));
}

TEST_CASE("The box has 16 distinct vertices and 32 edges along one coordinate each") {
  const ParameterBox box(ServoModel::Preset("tang2018"), 0.10);
  const auto v = box.Vertices();
  std::set<std::array<double, 4>> distinct;
  for (const auto& m : v) distinct.insert(m.coefficients());
  CHECK(distinct.size() == 16);
  const auto e = box.Edges();
  CHECK(e.size() == 32);
  for (const auto& [i, j] : e) CHECK(__builtin_popcount(static_cast<unsigned>(i ^ j)) == 1);
}

TEST_CASE("Uniform samples stay in the box and depend only on the seed") {
  const ParameterBox box(ServoModel::Preset("experimental"), 0.10);
  std::mt19937_64 g1(7), g2(7);
  const auto a = box.UniformSamples(500, g1);
  const auto b = box.UniformSamples(500, g2);
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].coefficients() == b[i].coefficients());
    for (int k = 0; k < 4; ++k) {
      CHECK(a[i].coefficients()[k] >= box.Lower(k));
      CHECK(a[i].coefficients()[k] <= box.Upper(k));
    }
  }
  CHECK_THROWS_WITH(ParameterBox(ServoModel::Preset("experimental"), 1.0), Catch::Contains("[0, 1)"));
}
