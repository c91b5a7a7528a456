#include "identification/closed_loop_scenario.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "model/loop_file.hpp"
#include "simulation/ground_motion.hpp"
#include "stability/margin_analysis.hpp"
#include "support/eq1_virtual_rths.hpp"

using namespace rths;
using namespace rths::identification;

TEST_CASE("Closing the loop: an undeclared delay makes p = 0.14 at 5 Hz unsafe and identification predicts it") {
  const ClosedLoopScenarioOptions options;  // Eq. 22, 5 Hz stiffness, p = 0.14, 2 ms delay, 120 s record
  const auto s = RunClosedLoopScenario(options);
  INFO(s.BriefReport() << "\n" << s.identification.diagnosis.evidence);
  CHECK(s.model_says_stable);  // Eq. 22 alone: margin 0.148 > 0.14 (Section 5.2's prediction)
  CHECK(s.truly_unstable);
  REQUIRE(s.identification.diagnosis.Name() == "transport_delay");
  CHECK(s.augmented_predicts_instability);
  // The augmented model's margin is the true actuator's within the delay's uncertainty: a 3 %
  // error on 2 ms moves the 5 Hz margin by well under 0.005.
  constexpr double kMarginAgreement = 0.005;
  CHECK_THAT(s.augmented_margin, Catch::Matchers::WithinAbs(s.true_margin, kMarginAgreement));
}

TEST_CASE("The delay's Pade order converges: margins with order n and n + 2 agree") {
  const auto servo = model::ServoModel::Preset("experimental");
  const auto delay = model::ActuatorEffect::Parse("transport_delay:delay_s=0.004");
  LoopScenario a, b;
  a.pade_order = AutomaticPadeOrder(0.004);
  b.pade_order = a.pade_order + 2;
  // Differences of Pade orders beyond the automatic one are at the level of the crossing search.
  constexpr double kPadeConvergence = 1e-6;
  CHECK_THAT(ComputeLoopMargins(servo, {delay}, a).nominal.ratio,
             Catch::Matchers::WithinAbs(ComputeLoopMargins(servo, {delay}, b).nominal.ratio, kPadeConvergence));
}

TEST_CASE("The identified delay's margins (Pade) equal the exact-delay margins of the loop engine") {
  // A different algorithm: the loop engine keeps e^{-s tau} exact (frequency sweep + root
  // refinement on the quasi-polynomial), identification replaces it by its (n, n) Pade approximant.
  const auto servo = model::ServoModel::Preset("experimental");
  const auto& c = servo.coefficients();
  for (double tau : {0.001, 0.002, 0.004, 0.008}) {
    const auto delay = model::ActuatorEffect::Parse(fmt::format("transport_delay:delay_s={}", tau));
    const auto loop = model::ParseLoopText(fmt::format("[actuator]\ncoefficients = [{:.17g}, {:.17g}, {:.17g}, {:.17g}]\ndelay_s = {}\n"
                                                       "[structure]\ndamping_ratio = 0.02\n",
                                                       c[0], c[1], c[2], c[3], tau),
                                           "exact_delay.toml");
    const auto weight = stability::MakeLoopWeight("paper", loop);
    for (auto term : model::AllSpecimenTerms())
      for (double fn : {1.0, 5.0, 10.0, 20.0}) {
        LoopScenario scenario;
        scenario.fn_hz = fn;
        scenario.term = term;
        const double pade = ComputeLoopMargins(servo, {delay}, scenario).nominal.ratio;
        stability::MarginOptions o;
        o.natural_frequencies_hz = {fn};
        o.compute_robust = o.compute_parametric = o.compute_robust_parametric = false;
        const double exact = stability::ComputeMarginCurve(loop, term, weight, std::nullopt, "none", o).points.at(0).nominal.scale;
        INFO(model::to_string(term) << " at " << fn << " Hz, tau = " << tau << " s: Pade " << pade << ", exact " << exact);
        // The automatic order keeps the phase error below 1e-3 rad up to 50 Hz, far above these
        // crossings; both crossing searches refine to ~1e-9. Measured: 2e-10 at most.
        constexpr double kPadeAgreement = 1e-6;
        CHECK_THAT(pade, Catch::Matchers::WithinAbs(exact, kPadeAgreement * std::max(exact, 1e-3)));
      }
  }
}

TEST_CASE("The virtual RTHS with the true actuator goes unstable at p = 0.14, as the augmented model predicts") {
  const auto servo = model::ServoModel::Preset("experimental");
  simulation::GroundMotionOptions g;
  g.pad_s = 10.0;
  const auto excitation = simulation::PrepareGroundMotion(simulation::HarmonicGroundMotion(0.5, 2.0, 4.0, 2000.0), g);
  simulation::Eq1VirtualRthsOptions o;
  o.structure = model::Structure{5.0, 0.02};
  o.term = model::SpecimenTerm::kStiffness;
  o.ratio = 0.14;
  o.effects = {model::ActuatorEffect::Parse("transport_delay:delay_s=0.002")};
  const simulation::Eq1VirtualRths with_delay(servo, excitation, o);
  const auto run = with_delay.Run();
  INFO(run.BriefReport());
  CHECK_FALSE(run.stable);
  // Below the augmented model's margin (0.12) the same true actuator is stable.
  const auto safe = with_delay.Run(0.10);
  INFO(safe.BriefReport());
  CHECK(safe.stable);
}
