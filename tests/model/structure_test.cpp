#include <catch2/catch.hpp>

#include "model/structure.hpp"

using namespace rths::model;

TEST_CASE("Structure validation names the offending field") {
  CHECK_THROWS_WITH((Structure{0.0, 0.02}.Validate()), Catch::Contains("fn = 0"));
  CHECK_THROWS_WITH((Structure{1.0, 1.0}.Validate()), Catch::Contains("damping ratio = 1"));
  CHECK_THROWS_WITH((Structure{1.0, 0.0}.Validate()), Catch::Contains("(0, 1)"));
  CHECK_NOTHROW((Structure{1.0, 0.02}.Validate()));
}

TEST_CASE("Specimen terms parse and print") {
  for (auto t : AllSpecimenTerms()) CHECK(ParseSpecimenTerm(to_string(t)) == t);
  CHECK_THROWS_WITH(ParseSpecimenTerm("stifness"), Catch::Contains("stiffness, mass, damping"));
}

TEST_CASE("D0 - p N is the numerical substructure's denominator of Eqs. 11, 24, 26") {
  const Structure st{2.0, 0.05};
  const double w = st.omega_n(), p = 0.3;
  const auto d0 = StructureDenominator(st);
  CHECK((d0 - SpecimenPolynomial(st, SpecimenTerm::kStiffness) * p).Descending() ==
        std::vector<double>{1.0, 2 * 0.05 * w, (1 - p) * w * w});
  CHECK((d0 - SpecimenPolynomial(st, SpecimenTerm::kMass) * p).Descending() == std::vector<double>{1 - p, 2 * 0.05 * w, w * w});
  const auto damping = (d0 - SpecimenPolynomial(st, SpecimenTerm::kDamping) * p).Descending();
  CHECK_THAT(damping[1], Catch::Matchers::WithinRel(2 * 0.05 * w * (1 - p), 1e-15));
}
