#include "report/reproduction.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "compensation/compensator.hpp"
#include "model/servo_model.hpp"
#include "report/latex.hpp"
#include "report/reproduction_detail.hpp"
#include "uncertainty/weight.hpp"
#include "lti/constants.hpp"

namespace rths::report {

namespace reproduction_detail {

std::string Percent(double ratio, int digits) { return FormatFixed(100.0 * ratio, digits) + " %"; }

void RowBuilder::Set(const std::string& id, double ours, const std::string& text, const std::string& reading) {
  ReproductionRow& r = Row(id);
  r.computed = true;
  r.ours = ours;
  r.ours_text = text;
  r.agrees = Agrees(r.claim, ours);
  r.reading = reading;
}

void RowBuilder::SetHolds(const std::string& id, bool holds, double ours, const std::string& text, const std::string& reading) {
  ReproductionRow& r = Row(id);
  r.computed = true;
  r.ours = ours;
  r.ours_text = text;
  r.agrees = holds;
  r.reading = reading;
}

void RowBuilder::NotComputed(const std::vector<std::string>& ids, const std::string& needs) {
  for (const auto& id : ids) {
    ReproductionRow& r = Row(id);
    r.computed = false;
    r.ours_text = "--";
    r.reading = kNotComputedByStudy + std::string(": ") + needs;
  }
}

ReproductionRow& RowBuilder::Row(const std::string& id) {
  for (auto& r : s_->rows)
    if (r.claim.id == id) return r;
  throw std::logic_error("reproduction: no row " + id);
}

}  // namespace reproduction_detail

namespace {

using model::ServoModel;
using reproduction_detail::Findings;
using reproduction_detail::Percent;
using reproduction_detail::RowBuilder;

using lti::kTwoPi;

std::string Sci(double v) { return fmt::format("{:.4g}", v); }

// Section 3: the Eq. 13 box and Eq. 15's weight of the paper's servo model (model facts, no margins).
void Section3(RowBuilder& rows) {
  const ServoModel servo = ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const char* names[] = {"a3", "a2", "a1", "a0"};
  // Eq. 13 and Eq. 15 are statements about the paper's Eq. 12 itself, whichever servos the study has.
  for (int k = 0; k < 4; ++k) {
    rows.Set(fmt::format("eq13_{}_min", names[k]), box.Lower(k), Sci(box.Lower(k)), "0.9 x Eq. 12");
    rows.Set(fmt::format("eq13_{}_max", names[k]), box.Upper(k), Sci(box.Upper(k)), "1.1 x Eq. 12");
  }
  const double p = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kLeastDampedPair);
  const auto w = uncertainty::PaperWeight(servo);
  rows.Set("eq15_pole", p, fmt::format("{:.2f}", p), "Eq. 14, least-damped pole pair of Eq. 12");
  const double zero_coefficient = w.rational()->num()[0] / w.rational()->den()[1];
  rows.Set("eq15_zero_coefficient", zero_coefficient, fmt::format("{:.4g}", zero_coefficient), "0.85/p, W normalised to a monic denominator");

}

// C(z)'s numerator and denominator in descending powers.
void Descending(const lti::TransferFunction& tf, std::vector<double>* num, std::vector<double>* den) {
  *num = tf.num().Descending();
  *den = tf.den().Descending();
}

// The compensators of Eq. 12 that a compensators analysis of the study built (LAE, IC, PLC);
// nullptr for one it did not build.
struct CompensatorSet {
  const CompensatorResult* lae = nullptr;
  const CompensatorResult* ic = nullptr;
  const CompensatorResult* plc = nullptr;
  bool complete() const { return lae && ic && plc; }
};

CompensatorSet FindCompensators(const ReproductionInputs& in) {
  const std::array<double, 4> eq12 = ServoModel::Preset("tang2018").coefficients();
  CompensatorSet set;
  for (const auto& c : in.compensators) {
    if (c.servo != eq12) continue;
    const CompensatorResult** slot = c.name == "lae" ? &set.lae : c.name == "ic" ? &set.ic : c.name == "plc" ? &set.plc : nullptr;
    if (slot && !*slot) *slot = &c;
  }
  return set;
}

constexpr const char* kNeedsCompensators = "needs a compensators analysis of Eq. 12 with lae, ic and plc";

// Section 4.1's delay and the coefficients of Eqs. 17, 18, 20 and the Tustin fit, from the
// compensators the study's compensators analysis built for Eq. 12.
void CompensatorRows(const CompensatorSet& set, RowBuilder& rows) {
  if (set.lae && set.lae->estimate) {
    const auto& delay = *set.lae->estimate;
    const std::string reading = set.lae->analysis_id + ": " + delay.rule;
    rows.Set("s41_delay_s", delay.delay_s, fmt::format("{:.2f} ms", 1e3 * delay.delay_s), reading);
    rows.Set("s41_delay_steps", delay.delay_steps, fmt::format("{} ({:.2f})", delay.delay_steps, delay.steps_exact), reading);
  } else {
    rows.NotComputed({"s41_delay_s", "s41_delay_steps"}, "needs a compensators analysis of Eq. 12 whose LAE delay is estimated (estimate_delay)");
  }
  std::vector<double> num, den;
  if (set.lae) {
    Descending(set.lae->compensator.discrete(), &num, &den);
    const double scale = den.front();
    // C(z) = (b2 z^2 + b1 z + b0)/z^2 after cancelling z: the numerator has three coefficients.
    const std::string reading = set.lae->analysis_id + ": Table 2, beta = 0, gamma = 0.5, " + set.lae->design;
    if (num.size() >= 3) {
      rows.Set("eq17_b2", num[0] / scale, fmt::format("{:.1f}", num[0] / scale), reading);
      rows.Set("eq17_b1", num[1] / scale, fmt::format("{:.1f}", num[1] / scale), reading);
      rows.Set("eq17_b0", num[2] / scale, fmt::format("{:.1f}", num[2] / scale), reading);
    }
  } else {
    rows.NotComputed({"eq17_b2", "eq17_b1", "eq17_b0"}, kNeedsCompensators);
  }
  if (set.ic) {
    Descending(set.ic->compensator.discrete(), &num, &den);
    const std::string reading = set.ic->analysis_id + ": Eq. 18 formula, " + set.ic->design;
    if (num.size() >= 2) {
      rows.Set("eq18_b1", num[0] / den[0], fmt::format("{:g}", num[0] / den[0]), reading);
      rows.Set("eq18_b0", num[1] / den[0], fmt::format("{:g}", num[1] / den[0]), reading);
    }
  } else {
    rows.NotComputed({"eq18_b1", "eq18_b0"}, kNeedsCompensators);
  }
  if (set.plc) {
    Descending(set.plc->compensator.discrete(), &num, &den);
    if (num.size() >= 3 && den.size() >= 3) {
      const double k = den[2];  // Eq. 20's form has the denominator's constant term 1
      const std::string reading =
          set.plc->analysis_id + ": Eq. 19 with denominator W1 z^2 + W2 z + 1, W1 = 3, W2 = 2, " + set.plc->design;
      rows.Set("eq20_b2", num[0] / k, fmt::format("{:g}", num[0] / k), reading);
      rows.Set("eq20_b1", num[1] / k, fmt::format("{:g}", num[1] / k), reading);
      rows.Set("eq20_b0", num[2] / k, fmt::format("{:g}", num[2] / k), reading);
      rows.Set("eq20_a2", den[0] / k, fmt::format("{:g}", den[0] / k), reading);
      rows.Set("eq20_a1", den[1] / k, fmt::format("{:g}", den[1] / k), reading);
    }
  } else {
    rows.NotComputed({"eq20_b2", "eq20_b1", "eq20_b0", "eq20_a2", "eq20_a1"}, kNeedsCompensators);
  }
  if (set.complete()) {
    const double limit = std::min({set.lae->compensator.agreement_limit_hz(), set.ic->compensator.agreement_limit_hz(),
                                   set.plc->compensator.agreement_limit_hz()});
    rows.SetHolds("s42_tustin_250hz", limit >= 250.0, limit, fmt::format("agree to {:.0f} Hz", limit),
                  set.lae->analysis_id + ": smallest agreement limit (1 dB, 5 deg) of the three compensators");
  } else {
    rows.NotComputed({"s42_tustin_250hz"}, kNeedsCompensators);
  }
}

// The contradictions of the compensators: Eq. 19's denominator and Eq. 17's delay.
void CompensatorContradictions(const ReproductionOptions& o, const CompensatorSet& set, ReproductionSummary& s) {
  const ServoModel servo = ServoModel::Preset("tang2018");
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
    if (set.plc)
      t += fmt::format("The toolkit's PLC (built from its formula, \\texttt{{{}}}) has DC gain {:.6f}; it uses $W_1 z^2 + W_2 z + 1$.",
                       EscapeLatex(set.plc->analysis_id), set.plc->compensator.dc_gain());
    else
      t += "The toolkit's PLC uses $W_1 z^2 + W_2 z + 1$ (its DC gain is not computed by this study: it " + std::string(kNeedsCompensators) + ").";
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
        "not printed); the phase delay of Eq.~12 at 20~Hz is {:.3f}~ms ({:.2f} steps). ",
        0.5 * (lo + hi), 1e3 * 0.5 * (lo + hi) / o.sample_rate_hz, 1e3 * compensation::PhaseDelayS(servo, kTwoPi * 20.0),
        compensation::PhaseDelayS(servo, kTwoPi * 20.0) * o.sample_rate_hz);
    if (set.lae && set.ic)
      u += fmt::format("This study's compensators (\\texttt{{{}}}): {}; {}.", EscapeLatex(set.lae->analysis_id), EscapeLatex(set.lae->design),
                       EscapeLatex(set.ic->design));
    s.contradictions.push_back({"Eq. 17 against 24 delay steps", u});
}

void Compensation(const ReproductionOptions& o, const ReproductionInputs& in, RowBuilder& rows, ReproductionSummary& s) {
  const CompensatorSet set = FindCompensators(in);
  CompensatorRows(set, rows);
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
    const std::string n = fmt::format("{}; {} natural frequencies", in.table1_reading, in.table1.size());
    rows.Set("s32_mc_half_at_pkn", at_pkn_mean,
             fmt::format("mean {} ({}-{})", Percent(at_pkn_mean), Percent(at_pkn_min), Percent(at_pkn_max)), n);
    rows.Set("s32_mc_none_at_pku", at_pku_max, "max " + Percent(at_pku_max, 2), n);
    rows.Set("s32_mc_first_quartile", q1_max, "max " + Percent(q1_max, 2), n);
  }
  for (const auto& [id, holds] : in.simulation_verdicts) {
    const auto text = in.simulation_texts.find(id);
    const auto rate = in.simulation_growth_rates.find(id);
    const double growth = rate == in.simulation_growth_rates.end() ? std::numeric_limits<double>::quiet_NaN() : rate->second;
    rows.SetHolds(id, holds, growth,
                  std::string(holds ? "holds" : "does not hold") + (std::isnan(growth) ? "" : fmt::format(" (growth {:+.3f} 1/s)", growth)),
                  text == in.simulation_texts.end() ? "" : text->second);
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
  if (f.robust_full_envelope_hz && f.robust_full_paper_hz) {
    const double e = *f.robust_full_envelope_hz, w = *f.robust_full_paper_hz;
    const char* closer = std::abs(e - 1.8) < std::abs(w - 1.8) ? "the envelope" : "Eq.~15's $W$";
    t += fmt::format(
        "Section~4.3's 1.8~Hz statement: with the vertex envelope the three compensators keep 100~\\% of the stiffness up to "
        "{:g}~Hz (the statement {}), with Eq.~15's $W$ up to {:g}~Hz (it {}); {} is the closer to 1.8~Hz. ",
        e, reproduction_detail::Reaches(e, 1.8) ? "holds" : "fails", w, reproduction_detail::Reaches(w, 1.8) ? "holds" : "fails", closer);
  } else {
    t += "Section~4.3's 1.8~Hz statement: the robust stiffness margins of the three compensators with both the vertex envelope and "
         "Eq.~15's $W$ are not computed by this study. ";
  }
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
  Section3(rows);
  Findings findings;
  reproduction_detail::MarginRows(options, inputs, rows, s, &findings);
  Compensation(options, inputs, rows, s);
  Inputs(inputs, rows);
  s.conclusions = Conclusions(s, findings, inputs);
  for (auto& r : s.rows)
    if (!r.computed && r.reading.empty()) {
      if (r.claim.id.rfind("s32_mc_", 0) == 0)
        r.reading = std::string(kNotComputedByStudy) + ": needs the Monte Carlo of Table 1 (monte_carlo analysis)";
      else if (r.claim.id.rfind("s52_sim_", 0) == 0)
        r.reading = std::string(kNotComputedByStudy) + ": needs the virtual RTHS (virtual_rths analysis)";
      else
        r.reading = kNotComputedByStudy;
    }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace rths::report
