#include <catch2/catch.hpp>

#include <cmath>

#include "lti/transfer_function.hpp"

using rths::lti::Polynomial;
using rths::lti::TransferFunction;

TEST_CASE("Tustin conversion matches the discrete response at low frequency and maps DC to DC") {
  const double t = 1.0 / 2000.0;
  // IC of Eq. (18): (25z - 24)/z.
  const TransferFunction ic(Polynomial{-24.0, 25.0}, Polynomial{0.0, 1.0}, t);
  const TransferFunction c = ic.TustinToContinuous();
  constexpr double kDcRel = 1e-12;
  CHECK_THAT(c.DcGain(), Catch::Matchers::WithinRel(ic.DcGain(), kDcRel));
  CHECK_THAT(ic.DcGain(), Catch::Matchers::WithinRel(1.0, kDcRel));
  // Tustin is exact at the warped frequency: H_c(j (2/T) tan(wT/2)) = H_d(e^{jwT}).
  for (double f : {1.0, 50.0, 400.0}) {
    const double w = 2 * M_PI * f;
    const double warped = 2.0 / t * std::tan(w * t / 2.0);
    CHECK(std::abs(c.FrequencyResponse(warped) - ic.FrequencyResponse(w)) < 1e-9 * std::abs(ic.FrequencyResponse(w)));
  }
  // And back again.
  const TransferFunction back = c.TustinToDiscrete(t);
  for (double f : {3.0, 300.0})
    CHECK(std::abs(back.FrequencyResponse(2 * M_PI * f) - ic.FrequencyResponse(2 * M_PI * f)) < 1e-9);
}

TEST_CASE("Transfer function products and stability") {
  const TransferFunction a(Polynomial{1.0}, Polynomial{1.0, 1.0});
  const TransferFunction b(Polynomial{2.0}, Polynomial{-1.0, 1.0});
  CHECK(a.IsStable());
  CHECK_FALSE(b.IsStable());
  CHECK_FALSE((a * b).IsStable());
  CHECK_THAT((a * b).DcGain(), Catch::Matchers::WithinAbs(-2.0, 0.0));
}
