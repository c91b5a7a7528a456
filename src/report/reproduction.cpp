#include "report/reproduction.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "model/rths_loop.hpp"
#include "model/servo_model.hpp"
#include "report/latex.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"
#include "uncertainty/weight_spec.hpp"
#include "compensation/compensator.hpp"

namespace rths::report {

namespace {

using model::ServoModel;
using model::SpecimenTerm;
using Compensator = std::optional<lti::TransferFunction>;

constexpr double kTwoPi = 6.283185307179586;
/// A margin counts as "100 %" when it is within this of 1: the margins are exact crossings or
/// roots of quadratics, so 1 is returned exactly when no loss of stability occurs in [0, 1].
constexpr double kFullRatioTolerance = 1e-9;

struct Margins {
  double nominal = 0.0;
  double robust = 0.0;
};

Margins MarginsAt(const ServoModel& servo, SpecimenTerm term, double fn_hz, double xi, const Compensator& c,
                  const uncertainty::Weight* weight) {
  const model::RthsLoop loop({fn_hz, xi}, term, servo, c);
  Margins m;
  m.nominal = stability::ComputeNominalMargin(loop.Affine()).ratio;
  m.robust = weight ? stability::ComputeRobustMargin(loop, *weight).ratio : std::numeric_limits<double>::quiet_NaN();
  return m;
}

std::vector<double> FrequencySteps(double hi_hz, int steps) {
  std::vector<double> f;
  for (int i = 1; i <= steps; ++i) f.push_back(hi_hz * i / steps);
  return f;
}

/// The largest fn in [lo, hi] such that `holds` is true on a grid of [lo, fn] (the first grid
/// point where it fails, refined by bisection to `resolution`). hi when it never fails, lo when it
/// already fails at lo.
double LastFrequencyWhere(const std::function<bool(double)>& holds, double lo, double hi, int steps, double resolution) {
  if (!holds(lo)) return lo;
  double prev = lo;
  for (int i = 1; i <= steps; ++i) {
    const double f = lo + (hi - lo) * i / steps;
    if (!holds(f)) {
      double a = prev, b = f;
      while (b - a > resolution) {
        const double m = 0.5 * (a + b);
        (holds(m) ? a : b) = m;
      }
      return a;
    }
    prev = f;
  }
  return hi;
}

std::string Percent(double ratio, int digits = 1) { return FormatFixed(100.0 * ratio, digits) + " %"; }

class RowBuilder {
 public:
  explicit RowBuilder(ReproductionSummary* s) : s_(s) {}
  void Set(const std::string& id, double ours, const std::string& text, const std::string& reading) {
    ReproductionRow& r = Row(id);
    r.computed = true;
    r.ours = ours;
    r.ours_text = text;
    r.agrees = Agrees(r.claim, ours);
    r.reading = reading;
  }
  void SetHolds(const std::string& id, bool holds, double ours, const std::string& text, const std::string& reading) {
    ReproductionRow& r = Row(id);
    r.computed = true;
    r.ours = ours;
    r.ours_text = text;
    r.agrees = holds;
    r.reading = reading;
  }

 private:
  ReproductionRow& Row(const std::string& id) {
    for (auto& r : s_->rows)
      if (r.claim.id == id) return r;
    throw std::logic_error("reproduction: no row " + id);
  }
  ReproductionSummary* s_;
};

std::string Sci(double v) { return fmt::format("{:.4g}", v); }

void Section3(const ReproductionOptions& o, RowBuilder& rows, ReproductionSummary& s) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const char* names[] = {"a3", "a2", "a1", "a0"};
  for (int k = 0; k < 4; ++k) {
    rows.Set(fmt::format("eq13_{}_min", names[k]), box.Lower(k), Sci(box.Lower(k)), "0.9 x Eq. 12");
    rows.Set(fmt::format("eq13_{}_max", names[k]), box.Upper(k), Sci(box.Upper(k)), "1.1 x Eq. 12");
  }
  const double p = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kLeastDampedPair);
  const auto w = uncertainty::PaperWeight(servo);
  rows.Set("eq15_pole", p, fmt::format("{:.2f}", p), "Eq. 14, least-damped pole pair of Eq. 12");
  const double zero_coefficient = w.rational()->num()[0] / w.rational()->den()[1];
  rows.Set("eq15_zero_coefficient", zero_coefficient, fmt::format("{:.4g}", zero_coefficient), "0.85/p, W normalised to a monic denominator");

  // Fig. 7: coverage of the normalised perturbations by W between 0.001 Hz and 100 Hz.
  double worst = 0.0, worst_f = 0.0;
  for (int i = 0; i <= 2500; ++i) {
    const double f = std::pow(10.0, -3.0 + 5.0 * i / 2500.0);
    const double r = uncertainty::VertexEnvelope(box, kTwoPi * f).value / w.Magnitude(kTwoPi * f);
    if (r > worst) {
      worst = r;
      worst_f = f;
    }
  }
  rows.SetHolds("s32_fig7_cover", worst <= 1.0, worst,
                fmt::format("max r/|W| = {:.3f} at {:.3g} Hz", worst, worst_f), "2501 log-spaced frequencies, 16 vertices");

  const double xi = o.damping_ratio;
  auto nominal = [&](double fn) { return MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, std::nullopt, nullptr).nominal; };
  const double full_until = LastFrequencyWhere([&](double fn) { return nominal(fn) >= 1.0 - kFullRatioTolerance; }, 0.01, 5.0,
                                               500, o.threshold_resolution_hz);
  rows.SetHolds("s32_full_stiffness_below_hz", full_until >= 0.5, full_until, fmt::format("100 % up to {:.2f} Hz", full_until),
                "nominal, Eq. 12, exact crossing");
  double max_above_6 = 0.0;
  for (double fn : FrequencySteps(20.0, o.frequency_steps))
    if (fn >= 6.0) max_above_6 = std::max(max_above_6, nominal(fn));
  const double ten_percent_from =
      LastFrequencyWhere([&](double fn) { return nominal(fn) >= 0.10; }, 0.5, 20.0, 400, o.threshold_resolution_hz);
  rows.Set("s32_below_10pct_above_6hz", max_above_6,
           fmt::format("max {} on [6, 20] Hz (10 % at {:.2f} Hz)", Percent(max_above_6), ten_percent_from),
           "nominal, Eq. 12");
  s.contradictions.push_back(
      {"Eq. 14's pole rule against Eq. 15", [&] {
         const auto poles = servo.Poles();
         std::string t = "The poles of Eq.~12 are ";
         std::vector<std::string> items;
         for (const auto& z : poles)
           if (z.imag() >= 0.0)
             items.push_back(fmt::format("${:.2f} \\pm {:.2f}j$ (damping ratio {:.2f})", z.real(), z.imag(), -z.real() / std::abs(z)));
         for (std::size_t i = 0; i < items.size(); ++i) t += (i ? " and " : "") + items[i];
         const double p_small = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kSmallestRealPart);
         t += fmt::format(
             ". Eq.~14 takes $p$ as ``the real part of the stable pole closest to the imaginary axis'', which gives "
             "$p = {:.2f}$; Eq.~15 prints $p = 221.11$, which is the real part of the \\emph{{least-damped}} pair "
             "(our value {:.2f}). Eq.~15 is reproduced by the least-damped reading, which this report uses. ",
             p_small, p);
         const auto w_small = uncertainty::PaperWeight(servo, {uncertainty::PaperWeightPoleRule::kSmallestRealPart, 0.85});
         const auto m_ld = MarginsAt(servo, SpecimenTerm::kStiffness, 5.0, xi, std::nullopt, &w);
         const auto m_sr = MarginsAt(servo, SpecimenTerm::kStiffness, 5.0, xi, std::nullopt, &w_small);
         t += fmt::format(
             "The choice matters: at $f_n = 5$~Hz the robust stiffness ratio is {:.4f} with the least-damped reading "
             "and {:.4f} with the literal reading.",
             m_ld.robust, m_sr.robust);
         return t;
       }()});
  const auto env = uncertainty::VertexEnvelopeWeight(box);
  std::string t = "With Eq.~15's $W$ taken literally the robust stiffness margin of Eq.~12 is lower than with the worst-case "
                  "vertex envelope $r(\\omega)=\\max_v |G_v/G - 1|$: ";
  std::vector<std::string> cells;
  for (double fn : {1.0, 2.0, 5.0, 10.0, 20.0}) {
    const auto a = MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, std::nullopt, &w);
    const auto b = MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, std::nullopt, &env);
    cells.push_back(fmt::format("{:g}~Hz: {:.4f} vs {:.4f} ({:+.1f} \\%)", fn, a.robust, b.robust, 100.0 * (a.robust / b.robust - 1.0)));
  }
  for (std::size_t i = 0; i < cells.size(); ++i) t += (i ? "; " : "") + cells[i];
  t += ". Which reading reproduces which statement is in the conclusions below, drawn from the computed rows.";
  s.contradictions.push_back({"Eq. 15's weight against the envelope (Table 1, Section 4.3)", t});
}

void Section6(const ReproductionOptions& o, RowBuilder& rows) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const auto w = uncertainty::PaperWeight(servo);
  const double xi = o.damping_ratio;
  const auto grid = FrequencySteps(20.0, o.frequency_steps);
  double mass_nominal_max = 0.0, mass_robust_min = 1.0;
  for (double fn : grid) {
    const auto m = MarginsAt(servo, SpecimenTerm::kMass, fn, xi, std::nullopt, &w);
    mass_nominal_max = std::max(mass_nominal_max, m.nominal);
    mass_robust_min = std::min(mass_robust_min, m.robust);
  }
  const auto m20 = MarginsAt(servo, SpecimenTerm::kMass, 20.0, xi, std::nullopt, &w);
  const std::string grid_text = fmt::format("{} steps on (0, 20] Hz", o.frequency_steps);
  rows.Set("s61_mass_nominal_max", mass_nominal_max, Percent(mass_nominal_max), "nominal, max over " + grid_text);
  rows.Set("s61_mass_nominal_20hz", m20.nominal, Percent(m20.nominal), "nominal at 20 Hz");
  rows.Set("s61_mass_robust_min", mass_robust_min, Percent(mass_robust_min), "robust, Eq. 15 W, min over " + grid_text);
  double damping_nominal_min = 1.0;
  for (double fn : grid)
    damping_nominal_min = std::min(damping_nominal_min, MarginsAt(servo, SpecimenTerm::kDamping, fn, xi, std::nullopt, nullptr).nominal);
  rows.SetHolds("s62_damping_nominal_full", damping_nominal_min >= 1.0 - kFullRatioTolerance, damping_nominal_min,
                "min " + Percent(damping_nominal_min), "nominal, min over " + grid_text);
  const double onset = LastFrequencyWhere(
      [&](double fn) {
        return MarginsAt(servo, SpecimenTerm::kDamping, fn, xi, std::nullopt, &w).robust >= 1.0 - kFullRatioTolerance;
      },
      0.1, 20.0, 199, o.threshold_resolution_hz);
  rows.Set("s62_damping_robust_onset", onset, fmt::format("{:.2f} Hz", onset), "robust, Eq. 15 W: last fn with 100 %");
  const auto d20 = MarginsAt(servo, SpecimenTerm::kDamping, 20.0, xi, std::nullopt, &w);
  rows.Set("s62_damping_robust_20hz", d20.robust, Percent(d20.robust), "robust, Eq. 15 W, at 20 Hz");
}

void Section52(const ReproductionOptions& o, RowBuilder& rows) {
  const ServoModel servo = ServoModel::Preset("experimental");
  const model::ParameterBox box(servo, 0.10);
  const auto w = uncertainty::PaperWeight(servo);
  const auto env = uncertainty::VertexEnvelopeWeight(box);
  const model::RthsLoop loop({5.0, o.damping_ratio}, SpecimenTerm::kStiffness, servo);
  const double nominal = stability::ComputeNominalMargin(loop.Affine()).ratio;
  const double robust_w = stability::ComputeRobustMargin(loop, w).ratio;
  const double robust_env = stability::ComputeRobustMargin(loop, env).ratio;
  const double exact = stability::ComputeParametricMargin(loop, box).ratio;
  rows.Set("s52_nominal_5hz", nominal, fmt::format("{:.4f}", nominal), "nominal, Eq. 22, exact crossing");
  rows.Set("s52_robust_5hz", robust_w, fmt::format("{:.4f}", robust_w),
           fmt::format("robust with Eq. 14's W for Eq. 22; envelope gives {:.4f}, exact parametric {:.4f}", robust_env, exact));
}

Compensator Continuous(compensation::CompensatorKind kind, const compensation::CompensatorOptions& base) {
  compensation::CompensatorOptions opt = base;
  opt.kind = kind;
  return compensation::MakeCompensator(opt).continuous();
}

/// Numerator and denominator of C(z) in descending powers, normalised so that the denominator's
/// leading coefficient is that of the paper's form (1 for LAE and IC; W1 for PLC): the scale is
/// chosen so that the denominator's lowest non-zero coefficient is 1 for PLC.
void Descending(const lti::TransferFunction& tf, std::vector<double>* num, std::vector<double>* den) {
  *num = tf.num().Descending();
  *den = tf.den().Descending();
}

// Numbers the conclusions need beside the rows.
struct Findings {
  double robust_full_envelope_hz = 0.0;  // last fn with 100 % robust stiffness, all three compensators, envelope
  double robust_full_paper_hz = 0.0;     // the same with Eq. 15's W
};

struct CompensatorSet {
  compensation::DelayEstimate delay;  // the estimated delay of Eq. 12
  int steps12 = 24;                   // whole steps of IC and PLC for Eq. 12
  compensation::Compensator lae, ic, plc;
};

// The compensators of Eq. 12 as the paper builds them, and the rows of their coefficients (Eqs. 17, 18, 20) and Tustin fit.
CompensatorSet CompensatorRows(const ReproductionOptions& o, RowBuilder& rows) {
  using compensation::CompensatorKind;
  const ServoModel servo = ServoModel::Preset("tang2018");
  compensation::DelayEstimateOptions de;
  de.sample_rate_hz = o.sample_rate_hz;
  const auto delay = compensation::EstimateDelay(servo, de);
  const int steps12 = o.tang2018_delay_steps > 0 ? o.tang2018_delay_steps : delay.delay_steps;
  rows.Set("s41_delay_s", delay.delay_s, fmt::format("{:.2f} ms", 1e3 * delay.delay_s), delay.rule);
  rows.Set("s41_delay_steps", delay.delay_steps, fmt::format("{} ({:.2f})", delay.delay_steps, delay.steps_exact), delay.rule);

  compensation::CompensatorOptions lae_opt;
  lae_opt.kind = CompensatorKind::kLae;
  lae_opt.sample_rate_hz = o.sample_rate_hz;
  lae_opt.delay_s = delay.delay_s;
  const auto lae = compensation::MakeCompensator(lae_opt);
  std::vector<double> num, den;
  Descending(lae.discrete(), &num, &den);
  const double scale = den.front();
  // C(z) = (b2 z^2 + b1 z + b0)/z^2 after cancelling z: the numerator has three coefficients.
  const std::string lae_reading = fmt::format("Table 2, beta = 0, gamma = 0.5, tau = {:.3f} ms ({:.2f} steps)", 1e3 * delay.delay_s,
                                              delay.steps_exact);
  if (num.size() >= 3) {
    rows.Set("eq17_b2", num[0] / scale, fmt::format("{:.1f}", num[0] / scale), lae_reading);
    rows.Set("eq17_b1", num[1] / scale, fmt::format("{:.1f}", num[1] / scale), lae_reading);
    rows.Set("eq17_b0", num[2] / scale, fmt::format("{:.1f}", num[2] / scale), lae_reading);
  }
  compensation::CompensatorOptions steps_opt;
  steps_opt.sample_rate_hz = o.sample_rate_hz;
  steps_opt.delay_steps = steps12;
  steps_opt.kind = CompensatorKind::kIc;
  const auto ic = compensation::MakeCompensator(steps_opt);
  Descending(ic.discrete(), &num, &den);
  if (num.size() >= 2) {
    const std::string reading = fmt::format("Eq. 18 formula, n = {}", steps12);
    rows.Set("eq18_b1", num[0] / den[0], fmt::format("{:g}", num[0] / den[0]), reading);
    rows.Set("eq18_b0", num[1] / den[0], fmt::format("{:g}", num[1] / den[0]), reading);
  }
  steps_opt.kind = CompensatorKind::kPlc;
  const auto plc = compensation::MakeCompensator(steps_opt);
  Descending(plc.discrete(), &num, &den);
  if (num.size() >= 3 && den.size() >= 3) {
    const double k = den[2];  // Eq. 20's form has the denominator's constant term 1
    const std::string reading = fmt::format("Eq. 19 with denominator W1 z^2 + W2 z + 1, W1 = 3, W2 = 2, alpha = {}", steps12);
    rows.Set("eq20_b2", num[0] / k, fmt::format("{:g}", num[0] / k), reading);
    rows.Set("eq20_b1", num[1] / k, fmt::format("{:g}", num[1] / k), reading);
    rows.Set("eq20_b0", num[2] / k, fmt::format("{:g}", num[2] / k), reading);
    rows.Set("eq20_a2", den[0] / k, fmt::format("{:g}", den[0] / k), reading);
    rows.Set("eq20_a1", den[1] / k, fmt::format("{:g}", den[1] / k), reading);
  }
  const double limit = std::min({lae.agreement_limit_hz(), ic.agreement_limit_hz(), plc.agreement_limit_hz()});
  rows.SetHolds("s42_tustin_250hz", limit >= 250.0, limit, fmt::format("agree to {:.0f} Hz", limit),
                "smallest agreement limit (1 dB, 5 deg) of the three compensators");
  return {delay, steps12, lae, ic, plc};
}

// Section 4.3: the compensated stiffness margins of Eq. 12 (LAE with the estimated tau, IC and PLC with whole steps).
void Section43Rows(const ReproductionOptions& o, const CompensatorSet& set, RowBuilder& rows, Findings* findings) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const Compensator c_lae = set.lae.continuous(), c_ic = set.ic.continuous(), c_plc = set.plc.continuous();
  const double xi = o.damping_ratio;
  const model::ParameterBox box(servo, 0.10);
  const auto env = uncertainty::VertexEnvelopeWeight(box);
  const auto w = uncertainty::PaperWeight(servo);
  const auto grid = FrequencySteps(20.0, o.frequency_steps);
  double lae_nominal_min = 1.0;
  bool plc_better = true;
  double ic_plc_full_until = 20.0;
  for (double fn : grid) {
    lae_nominal_min = std::min(lae_nominal_min, MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, c_lae, nullptr).nominal);
    const double a = MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, c_ic, nullptr).nominal;
    const double b = MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, c_plc, nullptr).nominal;
    plc_better = plc_better && b >= a - kFullRatioTolerance;
  }
  for (const Compensator* c : {&c_ic, &c_plc})
    ic_plc_full_until = std::min(
        ic_plc_full_until,
        LastFrequencyWhere([&](double fn) { return MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, *c, nullptr).nominal >= 1.0 - kFullRatioTolerance; },
                           0.1, 20.0, 199, o.threshold_resolution_hz));
  rows.SetHolds("s43_lae_nominal_full", lae_nominal_min >= 1.0 - kFullRatioTolerance, lae_nominal_min,
                "min " + Percent(lae_nominal_min), "nominal, LAE (Eq. 17), (0, 20] Hz");
  // "Drops significantly above 8 Hz", read as: below 80 % at every fn above 8 Hz.
  double ic_plc_max_above_8 = 0.0;
  for (double fn : grid)
    if (fn > 8.0)
      for (const Compensator* c : {&c_ic, &c_plc})
        ic_plc_max_above_8 = std::max(ic_plc_max_above_8, MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, *c, nullptr).nominal);
  rows.SetHolds("s43_ic_plc_drop_8hz", ic_plc_max_above_8 < 0.8, ic_plc_max_above_8,
                fmt::format("max {} above 8 Hz; 100 % up to {:.2f} Hz", Percent(ic_plc_max_above_8), ic_plc_full_until),
                fmt::format("nominal, IC and PLC ({} steps): read as below 80 % at every fn above 8 Hz", set.steps12));
  rows.SetHolds("s43_plc_better_than_ic", plc_better, plc_better ? 1.0 : 0.0, plc_better ? "PLC >= IC" : "PLC < IC somewhere",
                "nominal margins compared on " + std::to_string(o.frequency_steps) + " frequencies");
  // Last fn with a robust margin of 100 %, per compensator.
  auto robust_full_until = [&](const uncertainty::Weight& weight, std::string* text) {
    double until = 20.0;
    const char* names[] = {"LAE", "IC", "PLC"};
    int k = 0;
    for (const Compensator* c : {&c_lae, &c_ic, &c_plc}) {
      const double f = LastFrequencyWhere(
          [&](double fn) { return MarginsAt(servo, SpecimenTerm::kStiffness, fn, xi, *c, &weight).robust >= 1.0 - kFullRatioTolerance; },
          0.1, 20.0, 199, o.threshold_resolution_hz);
      *text += fmt::format("{}{} {:.2f}", k ? ", " : "", names[k], f);
      ++k;
      until = std::min(until, f);
    }
    return until;
  };
  std::string env_text, w_text;
  const double full_env = robust_full_until(env, &env_text);
  const double full_w = robust_full_until(w, &w_text);  // the Eq. 15 W reading goes into the text and the conclusions
  findings->robust_full_envelope_hz = full_env;
  findings->robust_full_paper_hz = full_w;
  rows.SetHolds("s43_robust_full_below_1p8", full_env >= 1.8, full_env, "100 % up to: " + env_text + " Hz",
                fmt::format("robust, envelope weight; with Eq. 15 W: {} Hz", w_text));
  const double lae20_env = MarginsAt(servo, SpecimenTerm::kStiffness, 20.0, xi, c_lae, &env).robust;
  const double lae20_w = MarginsAt(servo, SpecimenTerm::kStiffness, 20.0, xi, c_lae, &w).robust;
  rows.Set("s43_lae_robust_20hz", lae20_env, Percent(lae20_env), fmt::format("robust, envelope weight (Eq. 15 W: {})", Percent(lae20_w)));
}

// Section 5.2: Eq. 22 with its compensators (the study's delay, else the estimate: 18 steps).
void Section52CompensatedRows(const ReproductionOptions& o, RowBuilder& rows) {
  using compensation::CompensatorKind;
  compensation::DelayEstimateOptions de;
  de.sample_rate_hz = o.sample_rate_hz;
  const double xi = o.damping_ratio;
    const ServoModel exp = ServoModel::Preset("experimental");
    const auto w22 = uncertainty::PaperWeight(exp);
    compensation::CompensatorOptions e;
    e.sample_rate_hz = o.sample_rate_hz;
    e.delay_steps = o.experimental_delay_steps > 0 ? o.experimental_delay_steps : compensation::EstimateDelay(exp, de).delay_steps;
    bool below_all = true, between_all = true;
    double robust5_min = 1.0, robust15_max = 0.0;
    std::string t5, t15;
    for (auto kind : {CompensatorKind::kLae, CompensatorKind::kIc, CompensatorKind::kPlc}) {
      const Compensator c = Continuous(kind, e);
      const auto m5 = MarginsAt(exp, SpecimenTerm::kStiffness, 5.0, xi, c, &w22);
      const auto m15 = MarginsAt(exp, SpecimenTerm::kStiffness, 15.0, xi, c, &w22);
      below_all = below_all && 0.20 < m5.robust;
      between_all = between_all && m15.robust < 0.20 && 0.20 < m15.nominal;
      robust5_min = std::min(robust5_min, m5.robust);
      robust15_max = std::max(robust15_max, m15.robust);
      t5 += fmt::format("{}{} {:.2f}", t5.empty() ? "" : ", ", compensation::to_string(kind), m5.robust);
      t15 += fmt::format("{}{} {:.2f}-{:.2f}", t15.empty() ? "" : ", ", compensation::to_string(kind), m15.robust, m15.nominal);
    }
    const std::string reading = fmt::format("Eq. 22, {} steps, Eq. 14 W", e.delay_steps);
    // Ours is the computed margin the statement rests on: the smallest robust margin at 5 Hz
    // (0.20 must be below it), the largest robust margin at 15 Hz (0.20 must be above it).
    rows.SetHolds("s52_p020_compensated_5hz", below_all, robust5_min, "robust " + t5, reading + "; ours = the smallest robust margin");
    rows.SetHolds("s52_p020_between_15hz", between_all, robust15_max, t15,
                  reading + " (robust-nominal); ours = the largest robust margin");
}

// Section 6: compensated mass (robust smaller than none) and damping (100 %).
void Section6CompensatedRows(const ReproductionOptions& o, const CompensatorSet& set, RowBuilder& rows) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const Compensator c_lae = set.lae.continuous(), c_ic = set.ic.continuous(), c_plc = set.plc.continuous();
  const double xi = o.damping_ratio;
  const auto w = uncertainty::PaperWeight(servo);
    bool smaller = true, damping_full = true;
    double worst_gain = -1.0;
    for (double fn : FrequencySteps(20.0, 40)) {
      const double none = MarginsAt(servo, SpecimenTerm::kMass, fn, xi, std::nullopt, &w).robust;
      for (const Compensator* c : {&c_lae, &c_ic, &c_plc}) {
        const double r = MarginsAt(servo, SpecimenTerm::kMass, fn, xi, *c, &w).robust;
        smaller = smaller && r <= none + kFullRatioTolerance;
        worst_gain = std::max(worst_gain, r - none);
        damping_full = damping_full && MarginsAt(servo, SpecimenTerm::kDamping, fn, xi, *c, &w).robust >= 1.0 - kFullRatioTolerance;
      }
    }
    rows.SetHolds("s61_mass_compensated_smaller", smaller, worst_gain, fmt::format("max gain {:+.3f}", worst_gain),
                  "robust, Eq. 15 W, 40 frequencies on (0, 20] Hz");
    rows.SetHolds("s62_damping_compensated_full", damping_full, damping_full ? 1.0 : 0.0, damping_full ? "100 % throughout" : "below 100 % somewhere",
                  "robust, Eq. 15 W, 40 frequencies on (0, 20] Hz");
}

// The contradictions of the compensators: Eq. 19's denominator and Eq. 17's delay.
void CompensatorContradictions(const ReproductionOptions& o, const CompensatorSet& set, ReproductionSummary& s) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const compensation::Compensator& plc = set.plc;
  const compensation::DelayEstimate& delay = set.delay;
  const int steps12 = set.steps12;
    auto eval = [](const std::vector<double>& desc, double z) {
      double v = 0.0;
      for (double c : desc) v = v * z + c;
      return v;
    };
    const double w1 = 3.0, w2 = 2.0, alpha = 24.0;
    const std::vector<double> num19 = {w1 + (w1 + w2 + 1.0) * alpha, w2 - (w1 + w2 + 1.0) * alpha, 1.0};
    const std::vector<double> den_printed = {w2, w2, 1.0}, den_fixed = {w1, w2, 1.0};
    std::string t = fmt::format(
        "Eq.~19 as printed has the denominator $W_2 z^2 + W_2 z + 1$. With $W_1 = 3$, $W_2 = 2$, $\\alpha = 24$ its numerator is "
        "${:g} z^2 {:+g} z + {:g}$ (as in Eq.~20), but the printed denominator gives ${:g} z^2 + {:g} z + {:g}$ and a DC gain "
        "$C(1) = {:.4f}$, while Eq.~20 prints $3z^2 + 2z + 1$, i.e.\\ $W_1 z^2 + W_2 z + 1$, with $C(1) = {:.4f}$. ",
        num19[0], num19[1], num19[2], den_printed[0], den_printed[1], den_printed[2], eval(num19, 1.0) / eval(den_printed, 1.0),
        eval(num19, 1.0) / eval(den_fixed, 1.0));
    t += fmt::format("The toolkit's PLC (built from its formula) has DC gain {:.6f}; it uses $W_1 z^2 + W_2 z + 1$.", plc.dc_gain());
    s.contradictions.push_back({"Eq. 19's denominator", t});

    std::vector<double> n24, d24;
    compensation::LaeTable2Coefficients(0.0, 0.5, 1.0 / o.sample_rate_hz, 24.0 / o.sample_rate_hz, &n24, &d24);
    // Table 2's coefficients are z^4..z^0; the denominator's z^3 term normalises, the numerator's z^3..z^1 remain.
    const double dn = d24[1];
    std::string u = fmt::format(
        "Section~4.1 says the delay of Eq.~12 is 11.83~ms, ``nearly 24 steps''. Table~2 with $\\beta = 0$, $\\gamma = 0.5$ and "
        "exactly $\\tau/\\Delta t = 24$ gives $C_{{LAE}}(z) = ({:.1f} z^2 {:+.1f} z {:+.1f})/z^2$, not Eq.~17's "
        "$(317.3 z^2 - 608.8 z + 292.6)/z^2$. ",
        n24[1] / dn, n24[2] / dn, n24[3] / dn);
    // Which tau/dt reproduces 317.3: solve the z^2 coefficient n^2 + 3n + 2 = 2 * 317.3 (beta = 0, gamma = 0.5) by bisection on the toolkit's formula.
    double lo = 20.0, hi = 28.0;
    for (int i = 0; i < 60; ++i) {
      const double m = 0.5 * (lo + hi);
      std::vector<double> nm, dm;
      compensation::LaeTable2Coefficients(0.0, 0.5, 1.0 / o.sample_rate_hz, m / o.sample_rate_hz, &nm, &dm);
      (nm[1] / dm[1] < 317.3 ? lo : hi) = m;
    }
    u += fmt::format(
        "Eq.~17's leading coefficient 317.3 corresponds to $\\tau/\\Delta t = {:.3f}$ ($\\tau = {:.3f}$~ms, back-derived here, "
        "not printed); the phase delay of Eq.~12 at 20~Hz is {:.3f}~ms ({:.2f} steps). This report builds the LAE from the "
        "estimated delay ({}) and IC/PLC from {} whole steps.",
        0.5 * (lo + hi), 1e3 * 0.5 * (lo + hi) / o.sample_rate_hz, 1e3 * compensation::PhaseDelayS(servo, kTwoPi * 20.0),
        compensation::PhaseDelayS(servo, kTwoPi * 20.0) * o.sample_rate_hz, EscapeLatex(delay.rule), steps12);
    s.contradictions.push_back({"Eq. 17 against 24 delay steps", u});
}

void Compensation(const ReproductionOptions& o, RowBuilder& rows, ReproductionSummary& s, Findings* findings) {
  const CompensatorSet set = CompensatorRows(o, rows);
  Section43Rows(o, set, rows, findings);
  Section52CompensatedRows(o, rows);
  Section6CompensatedRows(o, set, rows);
  CompensatorContradictions(o, set, s);
}

void Inputs(const ReproductionInputs& in, RowBuilder& rows) {
  if (!in.table1.empty()) {
    double at_pkn_min = 1.0, at_pkn_max = 0.0, at_pku_max = 0.0, q1_max = 0.0;
    double at_pkn_mean = 0.0;
    for (const auto& r : in.table1) {
      at_pku_max = std::max(at_pku_max, r.unstable_fraction[0]);
      q1_max = std::max(q1_max, r.unstable_fraction[1]);
      at_pkn_min = std::min(at_pkn_min, r.unstable_fraction[4]);
      at_pkn_max = std::max(at_pkn_max, r.unstable_fraction[4]);
      at_pkn_mean += r.unstable_fraction[4] / static_cast<double>(in.table1.size());
    }
    const std::string n = fmt::format("{} natural frequencies; {}", in.table1.size(), in.table1_reading);
    rows.Set("s32_mc_half_at_pkn", at_pkn_mean,
             fmt::format("mean {} ({}-{})", Percent(at_pkn_mean), Percent(at_pkn_min), Percent(at_pkn_max)), n);
    rows.Set("s32_mc_none_at_pku", at_pku_max, "max " + Percent(at_pku_max, 2), n);
    rows.Set("s32_mc_first_quartile", q1_max, "max " + Percent(q1_max, 2), n);
  }
  for (const auto& [id, holds] : in.simulation_verdicts) {
    const auto it = in.simulation_texts.find(id);
    rows.SetHolds(id, holds, holds ? 1.0 : 0.0, holds ? "holds" : "does not hold", it == in.simulation_texts.end() ? "" : it->second);
  }
}

const ReproductionRow* FindRow(const ReproductionSummary& s, const std::string& id) {
  for (const auto& r : s.rows)
    if (r.claim.id == id) return &r;
  return nullptr;
}

// Which reading of the weight reproduces which statement, from the computed rows only.
std::string Conclusions(const ReproductionSummary& s, const Findings& f, const ReproductionInputs& in) {
  std::string t;
  // Section 4.3's "100 % with all three compensators below 1.8 Hz", for both weights.
  const double e = f.robust_full_envelope_hz, w = f.robust_full_paper_hz;
  const bool e_holds = e >= 1.8, w_holds = w >= 1.8;
  const char* closer = std::abs(e - 1.8) < std::abs(w - 1.8) ? "the envelope" : "Eq.~15's $W$";
  t += fmt::format(
      "Section~4.3's 1.8~Hz statement: with the vertex envelope the three compensators keep 100~\\% of the stiffness up to "
      "{:.2f}~Hz (the statement {}), with Eq.~15's $W$ up to {:.2f}~Hz (it {}); {} is the closer to 1.8~Hz. ",
      e, e_holds ? "holds" : "fails", w, w_holds ? "holds" : "fails", closer);
  // Table 1, when a monte_carlo analysis ran: its difference from the printed table.
  if (!in.table1.empty()) {
    double sum = 0.0;
    int cells = 0;
    for (const auto& r : in.table1)
      for (const auto& p : PaperTable1())
        if (std::abs(p.fn_hz - r.fn_hz) < 1e-9)
          for (int c = 0; c < 5; ++c) {
            sum += std::abs(100.0 * r.unstable_fraction[c] - p.unstable_percent[c]);
            ++cells;
          }
    if (cells > 0)
      t += fmt::format("Table~1 ({}): mean $|$ours $-$ paper$|$ = {:.2f} percentage points over {} cells. ",
                       EscapeLatex(in.table1_reading), sum / cells, cells);
  }
  // Section 6's mass and damping statements, computed with Eq. 15's W taken literally.
  int agree = 0, computed = 0;
  for (const char* id : {"s61_mass_robust_min", "s61_mass_compensated_smaller", "s62_damping_robust_onset", "s62_damping_robust_20hz",
                         "s62_damping_compensated_full"})
    if (const ReproductionRow* r = FindRow(s, id); r && r->computed) {
      ++computed;
      agree += r->agrees ? 1 : 0;
    }
  t += fmt::format("Section~6's robust mass and damping statements, computed with Eq.~15's $W$ taken literally: {} of {} agree.",
                   agree, computed);
  return t;
}

}  // namespace

void ReproductionOptions::Validate() const {
  if (!(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("ReproductionOptions::damping_ratio = {:g} must be in (0, 1)", damping_ratio));
  if (!(sample_rate_hz > 0.0)) throw std::invalid_argument(fmt::format("ReproductionOptions::sample_rate_hz = {:g} must be > 0", sample_rate_hz));
  if (experimental_delay_steps < 0)
    throw std::invalid_argument(fmt::format("ReproductionOptions::experimental_delay_steps = {} must be >= 0", experimental_delay_steps));
  if (tang2018_delay_steps < 0)
    throw std::invalid_argument(fmt::format("ReproductionOptions::tang2018_delay_steps = {} must be >= 0", tang2018_delay_steps));
  if (frequency_steps < 10) throw std::invalid_argument(fmt::format("ReproductionOptions::frequency_steps = {} must be >= 10", frequency_steps));
  if (!(threshold_resolution_hz > 0.0 && threshold_resolution_hz < 0.1))
    throw std::invalid_argument(fmt::format("ReproductionOptions::threshold_resolution_hz = {:g} must be in (0, 0.1)", threshold_resolution_hz));
}

std::string ReproductionRow::AgreementText() const {
  if (!computed) return "n/a";
  return agrees ? "yes" : "no";
}

int ReproductionSummary::agreeing() const {
  return static_cast<int>(std::count_if(rows.begin(), rows.end(), [](const ReproductionRow& r) { return r.computed && r.agrees; }));
}
int ReproductionSummary::computed() const {
  return static_cast<int>(std::count_if(rows.begin(), rows.end(), [](const ReproductionRow& r) { return r.computed; }));
}
std::string ReproductionSummary::BriefReport() const {
  return fmt::format("reproduction: {} of {} statements computed, {} agree with the paper, {:.2f} s", computed(), rows.size(), agreeing(),
                     solve_time_s);
}

bool Agrees(const PaperClaim& claim, double ours) {
  if (!std::isfinite(ours)) return false;
  switch (claim.kind) {
    case ClaimKind::kEquals: {
      // Half a unit of the last printed digit, plus a relative 1e-9 for the binary representation
      // of the printed decimal itself.
      const double tol = 0.5 * claim.resolution + 1e-9 * std::fabs(claim.value);
      return std::fabs(ours - claim.value) <= tol;
    }
    case ClaimKind::kLessThan: return ours < claim.value;
    case ClaimKind::kMoreThan: return ours > claim.value;
    case ClaimKind::kHolds: return false;  // yes/no claims carry their own verdict (RowBuilder::SetHolds)
  }
  return false;
}

ReproductionSummary ComputeReproduction(const ReproductionOptions& options, const ReproductionInputs& inputs) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  ReproductionSummary s;
  for (const auto& c : PaperClaims()) s.rows.push_back({c, false, std::numeric_limits<double>::quiet_NaN(), "--", false, ""});
  RowBuilder rows(&s);
  Section3(options, rows, s);
  Section6(options, rows);
  Section52(options, rows);
  Findings findings;
  Compensation(options, rows, s, &findings);
  Inputs(inputs, rows);
  s.conclusions = Conclusions(s, findings, inputs);
  for (auto& r : s.rows)
    if (!r.computed && r.reading.empty()) {
      if (r.claim.id.rfind("s32_mc_", 0) == 0)
        r.reading = "needs the Monte Carlo of Table 1 (monte_carlo analysis)";
      else if (r.claim.id.rfind("s52_sim_", 0) == 0)
        r.reading = "needs the virtual RTHS (virtual_rths analysis)";
      else
        r.reading = "not computed";
    }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace rths::report
