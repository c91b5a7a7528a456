// `rths conservatism`: how much margin the paper's weight (Eq. 14) throws away against the exact
// parametric margin, how much fitted weights win back, and the minimum-conservatism margin.

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli/commands.hpp"
#include "compensation/compensator.hpp"
#include "compensation/loop_compensator.hpp"
#include "report/result_json.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/conservatism.hpp"

namespace rths::cli {

namespace {

constexpr int kNotGiven = std::numeric_limits<int>::min();

struct ConservatismFlags {
  std::string servo, servo_preset, term = "all", fn, orders = "1-4", band = "0.1:100", fit_band = "uniform";
  std::string compensator = "none", json;
  double uncertainty = 0.10, damping_ratio = 0.02, sample_rate_hz = 2000.0;
  int delay_steps = kNotGiven;
  std::string loop;                 // --loop FILE (any SDOF loop)
  bool uncertainty_given = false;   // --uncertainty overrides the loop file's
  bool damping_ratio_given = false, compensator_given = false, sample_rate_given = false;
};

/// "1-4" (a range of orders) or "2" (one order), each in 1..4.
std::vector<int> ParseOrders(const std::string& text) {
  auto order = [&](const std::string& part) {
    if (part.size() != 1 || part[0] < '1' || part[0] > '4')
      throw UsageError("--orders = '" + text + "': orders must be whole numbers in 1..4, as 1-4 or a single order like 2");
    return part[0] - '0';
  };
  const auto dash = text.find('-');
  if (dash == std::string::npos) return {order(text)};
  const int lo = order(text.substr(0, dash)), hi = order(text.substr(dash + 1));
  if (hi < lo) throw UsageError("--orders = '" + text + "': the range must increase (e.g. 1-4)");
  std::vector<int> out;
  for (int k = lo; k <= hi; ++k) out.push_back(k);
  return out;
}

// One path for every loop: the weights are the paper's (Eq. 14 from the actuator's poles), the true
// envelope of the box (box-envelope, the floor of the disk model) and Ipopt's fits of each order to
// it, each set against the margin over the box: the exact margin where the loop is the Eq. 1 family
// (stability::ChooseEngine), else its certified bounds (the true margin p lies in [lower, upper], so
// the conservatism 1 - r/p lies in [1 - r/lower, 1 - r/upper]). The minimum-conservatism margin is
// the largest robust margin among the weights that cover the box.
void RunConservatism(const ConservatismFlags& f) {
  model::LoopDescription loop = LoopOfFlags(f.servo, f.servo_preset, f.loop);
  if (f.uncertainty_given) ApplyUncertaintyFlag(f.uncertainty, &loop);
  if (loop.is_mdof())
    throw UsageError("--loop " + f.loop + ": `rths conservatism` compares weights on the ratio margin of an SDOF loop at --fn; an MDOF loop's "
                     "certified bounds are in `rths margin --loop`");
  if (loop.Box().size() == 0) throw UsageError(loop.source + ": nothing is uncertain, so there is no weight to compare");
  stability::ConservatismOptions options;
  if (f.term != "all") {
    try {
      options.terms = {model::ParseSpecimenTerm(f.term)};
    } catch (const std::invalid_argument&) {
      throw UsageError("--term = '" + f.term + "': must be stiffness, mass, damping or all");
    }
  } else if (loop.term) {
    options.terms = {*loop.term};
  }
  options.margins.natural_frequencies_hz = ParseList(f.fn, "--fn");
  for (double fn : options.margins.natural_frequencies_hz)
    if (!(fn > 0.0)) throw UsageError(fmt::format("--fn = {:g} Hz: natural frequencies must be > 0", fn));
  ApplyDampingRatioFlag(f.damping_ratio, f.damping_ratio_given, &loop);
  options.margins.damping_ratio = *loop.damping_ratio;
  options.orders = ParseOrders(f.orders);
  const auto [band_lo, band_hi] = ParseBand(f.band);
  options.fit.band_low_hz = band_lo;
  options.fit.band_high_hz = band_hi;
  if (!(band_lo >= options.fit.coverage_low_hz && band_hi <= options.fit.coverage_high_hz))
    throw UsageError(fmt::format("--band = {:g}:{:g} Hz: must lie within the coverage range {:g}:{:g} Hz", band_lo, band_hi,
                                 options.fit.coverage_low_hz, options.fit.coverage_high_hz));
  if (f.fit_band != "auto" && f.fit_band != "uniform") throw UsageError("--fit-band = '" + f.fit_band + "': must be auto or uniform");
  options.fit_band = stability::ParseFitBand(f.fit_band);
  if (f.compensator_given) {
    if (f.compensator != "none" && f.compensator != "lae" && f.compensator != "ic" && f.compensator != "plc")
      throw UsageError("--compensator = '" + f.compensator + "': must be none, lae, ic or plc");
    loop.compensator.kind = f.compensator;
  }
  if (f.delay_steps != kNotGiven) {
    if (f.delay_steps < 1) throw UsageError(fmt::format("--delay-steps = {}: must be >= 1", f.delay_steps));
    loop.compensator.delay_steps = f.delay_steps;
    loop.compensator.delay_s.reset();
    loop.compensator.delay_auto = false;
  }
  if (f.sample_rate_given) {
    if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0))
      throw UsageError(fmt::format("--sample-rate = {:g} Hz: must be finite and > 0", f.sample_rate_hz));
    loop.compensator.sample_rate_hz = f.sample_rate_hz;
  }
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const std::optional<lti::TransferFunction> compensator =
      built.compensated() ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  const std::string cname = compensation::to_string(built.compensator.kind());
  const stability::ConservatismResult result = stability::ComputeConservatism(loop, compensator, cname, options);

  nlohmann::json out = {{"command", "conservatism"}, {"loop", report::LoopJson(loop)}, {"engine", report::EngineJson(stability::ChooseEngine(loop))}};
  out["inputs"] = {{"servo", f.servo.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.servo)},
                   {"servo_preset", f.servo_preset},
                   {"loop", f.loop},
                   {"uncertainty", loop.UncertainParameters().empty() ? nlohmann::json(loop.relative_uncertainty) : nlohmann::json(nullptr)},
                   {"fn_hz", options.margins.natural_frequencies_hz},
                   {"orders", options.orders},
                   {"band_hz", {band_lo, band_hi}},
                   {"fit_band", f.fit_band},
                   {"damping_ratio", options.margins.damping_ratio},
                   {"compensator", cname},
                   {"terms", nlohmann::json::array()}};
  for (auto t : options.terms) out["inputs"]["terms"].push_back(model::to_string(t));
  out["compensator"] = report::LoopCompensatorJson(built);
  out.update(report::ConservatismJson(result));
  if (!f.json.empty()) WriteJson(f.json, out);
  if (f.json != "-") std::cout << loop.source << ": " << result.FullReport();
}

}  // namespace

Command ConservatismCommand() {
  return {"conservatism", [](CLI::App& app) -> std::function<void()> {
            app.description("Conservatism of the paper's, the envelope's and fitted weights against the exact parametric margin, "
                            "and the minimum-conservatism margin");
            auto f = std::make_shared<ConservatismFlags>();
            app.add_option("--servo", f->servo, "Eq. 1 coefficients a3,a2,a1,a0");
            app.add_option("--loop", f->loop, "loop file (TOML): any SDOF loop (weights against the exact box margin on the Eq. 1 family, else its certified bounds)");
            app.add_option("--servo-preset", f->servo_preset, "tang2018 (Eq. 12) | experimental (Eq. 22)");
            app.add_option("--uncertainty", f->uncertainty, "relative half-width of the Eq. 13 box of a preset or coefficient actuator");
            app.add_option("--term", f->term, "stiffness | mass | damping | all");
            app.add_option("--fn", f->fn, "natural frequencies [Hz]: 1,5,10 or START:STOP:COUNT")->required();
            app.add_option("--orders", f->orders, "orders of the fitted weights: 1-4, or one order such as 2");
            app.add_option("--band", f->band, "band of the fits' mean gap, LOW:HIGH [Hz]");
            app.add_option("--fit-band", f->fit_band,
                           "uniform | auto: also fit, per point, over the band around the frequency where the robust "
                           "condition is tightest (coverage kept over the whole range)");
            app.add_option("--damping-ratio", f->damping_ratio, "structural damping ratio xi");
            app.add_option("--compensator", f->compensator, "none | lae | ic | plc (Tustin equivalent in the loop)");
            app.add_option("--delay-steps", f->delay_steps, "compensator delay in samples")
                ->default_str("the estimated delay of the servo, rounded to samples");
            app.add_option("--sample-rate", f->sample_rate_hz, "controller sample rate [Hz]");
            app.add_option("--json", f->json, "write JSON to FILE (- for stdout)");
            return [f, &app] {
              f->uncertainty_given = app.count("--uncertainty") > 0;
              f->damping_ratio_given = app.count("--damping-ratio") > 0;
              f->compensator_given = app.count("--compensator") > 0;
              f->sample_rate_given = app.count("--sample-rate") > 0;
              RunConservatism(*f);
            };
          }};
}

}  // namespace rths::cli
