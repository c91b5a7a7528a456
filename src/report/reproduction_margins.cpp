// The margin rows of the reproduction table (Sections 3.2, 4.3, 5.2, 6): each reads the margin
// curve a margin_curve analysis of the study computed, on that analysis' grid, and names it.
// Nothing is recomputed here; a row whose curve no analysis of the study computes says so.

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "model/servo_model.hpp"
#include "report/latex.hpp"
#include "report/reproduction_detail.hpp"
#include "uncertainty/weight.hpp"

namespace rths::report::reproduction_detail {

namespace {

using model::SpecimenTerm;
using Eq1MarginPoint = stability::MarginPoint;

// The box of the paper's statements: +-10 % on each coefficient (Eq. 13).
constexpr double kPaperHalfWidth = 0.10;
constexpr double kSameSetting = 1e-12;  // box half-widths and damping ratios are given, not computed

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const char* ServoLabel(const std::string& preset) { return preset == "tang2018" ? "Eq. 12" : "Eq. 22"; }

double Robust(const Eq1MarginPoint& p) { return p.robust ? p.robust->ratio : kNaN; }

const Eq1MarginPoint* At(const MarginCurveResult& r, double fn_hz) {
  for (const auto& p : r.curve.points)
    if (std::fabs(p.fn_hz - fn_hz) < kSameFrequencyHz) return &p;
  return nullptr;
}

// "fig08_stiffness (200 fn on [0.1, 20] Hz)".
std::string GridText(const MarginCurveResult& r) {
  const auto& p = r.curve.points;
  return fmt::format("{} ({} fn on [{:g}, {:g}] Hz)", r.analysis_id, p.size(), p.front().fn_hz, p.back().fn_hz);
}

// The last fn of the curve's grid, from `from_hz` on, before the first point where `holds` fails
// (0 when it fails at the first point): a threshold at the resolution of the analysis' grid.
double LastFnWhere(const MarginCurveResult& r, double from_hz, const std::function<bool(const Eq1MarginPoint&)>& holds) {
  double last = 0.0;
  for (const auto& p : r.curve.points) {
    if (p.fn_hz < from_hz - kSameFrequencyHz) continue;
    if (!holds(p)) return last;
    last = p.fn_hz;
  }
  return last;
}

bool Full(double ratio) { return ratio >= 1.0 - kFullRatioTolerance; }

// The curve a row needs.
struct Need {
  std::string preset;  // tang2018 (Eq. 12) | experimental (Eq. 22)
  SpecimenTerm term = SpecimenTerm::kStiffness;
  std::string compensator = "none";
  std::string weight;             // empty: any weight (the nominal margin does not depend on it)
  double reaches_hz = 0.0;        // the grid must reach this fn (statements "up to 20 Hz")
  std::vector<double> at_hz;      // the grid must hold these fn
  bool parametric = false;        // the exact parametric margin must have been computed
  std::string Describe() const {
    std::string at;
    for (double f : at_hz) at += fmt::format("{}{:g}", at.empty() ? "" : ", ", f);
    return fmt::format("needs a margin_curve analysis of {} ({}, compensator {}{}{}{}{})", ServoLabel(preset), model::to_string(term),
                       compensator, weight.empty() ? "" : ", weight " + weight,
                       reaches_hz > 0.0 ? fmt::format(", fn up to {:g} Hz", reaches_hz) : "",
                       at.empty() ? "" : ", fn = " + at + " Hz", parametric ? ", parametric = true" : "");
  }
};

// The study's margin curves, looked up by what a row needs.
class Curves {
 public:
  Curves(const ReproductionInputs& in, double damping_ratio) : in_(in), damping_ratio_(damping_ratio) {}
  // The matching curve with the most points; nullptr when no analysis of the study computed one.
  const MarginCurveResult* Find(const Need& n) const {
    const std::array<double, 4> coefficients = model::ServoModel::Preset(n.preset).coefficients();
    const MarginCurveResult* best = nullptr;
    for (const auto& r : in_.margin_curves) {
      const auto& c = r.curve;
      if (c.points.empty() || r.coefficients != coefficients || c.term != n.term || r.compensator != n.compensator) continue;
      if (std::fabs(r.relative_half_width - kPaperHalfWidth) > kSameSetting || std::fabs(r.damping_ratio - damping_ratio_) > kSameSetting)
        continue;
      if (!n.weight.empty() && (r.weight != n.weight || !c.points.front().robust)) continue;
      if (n.parametric && !c.points.front().parametric_exact) continue;
      if (c.points.back().fn_hz < n.reaches_hz - kSameFrequencyHz) continue;
      if (!std::all_of(n.at_hz.begin(), n.at_hz.end(), [&](double f) { return At(r, f) != nullptr; })) continue;
      if (!best || c.points.size() > best->curve.points.size()) best = &r;
    }
    return best;
  }

 private:
  const ReproductionInputs& in_;
  double damping_ratio_;
};

// Fig. 7: the largest r/|W| of Eq. 15's W, from a perturbations analysis of Eq. 12.
void Fig7Cover(const ReproductionInputs& in, RowBuilder& rows) {
  const std::array<double, 4> coefficients = model::ServoModel::Preset("tang2018").coefficients();
  const WeightCoverageResult* best = nullptr;
  for (const auto& c : in.coverages)
    if (c.servo == coefficients && std::fabs(c.relative_half_width - kPaperHalfWidth) <= kSameSetting && c.weight == "paper" &&
        (!best || c.points > best->points))
      best = &c;
  if (!best) return rows.NotComputed({"s32_fig7_cover"}, "needs a perturbations analysis of Eq. 12 with the weight paper");
  rows.SetHolds("s32_fig7_cover", best->worst_ratio <= 1.0, best->worst_ratio,
                fmt::format("max r/|W| = {:.3f} at {:.3g} Hz", best->worst_ratio, best->worst_frequency_hz),
                fmt::format("{}: {} log-spaced frequencies on [{:.3g}, {:.3g}] Hz, 16 vertices", best->analysis_id, best->points,
                            best->band_low_hz, best->band_high_hz));
}

// Section 3.2: the nominal stiffness margin of Eq. 12 (Fig. 8).
void Section32(const Curves& curves, RowBuilder& rows) {
  const Need n{"tang2018", SpecimenTerm::kStiffness, "none", "", 20.0, {}, false};
  const MarginCurveResult* c = curves.Find(n);
  if (!c) return rows.NotComputed({"s32_full_stiffness_below_hz", "s32_below_10pct_above_6hz"}, n.Describe());
  const double full_until = LastFnWhere(*c, 0.0, [](const Eq1MarginPoint& p) { return Full(p.nominal.scale); });
  rows.SetHolds("s32_full_stiffness_below_hz", Reaches(full_until, 0.5), full_until, fmt::format("100 % up to {:g} Hz", full_until),
                "nominal, Eq. 12, " + GridText(*c) + ": the last fn before the first below 100 %");
  double max_above_6 = 0.0;
  for (const auto& p : c->curve.points)
    if (p.fn_hz >= 6.0 - kSameFrequencyHz) max_above_6 = std::max(max_above_6, p.nominal.scale);
  const double ten_until = LastFnWhere(*c, 0.5, [](const Eq1MarginPoint& p) { return p.nominal.scale >= 0.10; });
  rows.Set("s32_below_10pct_above_6hz", max_above_6,
           fmt::format("max {} on [6, 20] Hz (10 % or more up to {:g} Hz)", Percent(max_above_6), ten_until),
           "nominal, Eq. 12, " + GridText(*c));
}

// Eq. 14's pole rule against Eq. 15: the poles, both values of p, and the robust margins of both
// readings at 5 Hz when the study computes them.
void PoleRuleContradiction(const Curves& curves, ReproductionSummary& s) {
  const auto servo = model::ServoModel::Preset("tang2018");
  const double p = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kLeastDampedPair);
  const double p_small = uncertainty::PaperWeightPole(servo, uncertainty::PaperWeightPoleRule::kSmallestRealPart);
  std::string t = "The poles of Eq.~12 are ";
  std::vector<std::string> items;
  for (const auto& z : servo.Poles())
    if (z.imag() >= 0.0)
      items.push_back(fmt::format("${:.2f} \\pm {:.2f}j$ (damping ratio {:.2f})", z.real(), z.imag(), -z.real() / std::abs(z)));
  for (std::size_t i = 0; i < items.size(); ++i) t += (i ? " and " : "") + items[i];
  t += fmt::format(
      ". Eq.~14 takes $p$ as ``the real part of the stable pole closest to the imaginary axis'', which gives "
      "$p = {:.2f}$; Eq.~15 prints $p = 221.11$, which is the real part of the \\emph{{least-damped}} pair "
      "(our value {:.2f}). Eq.~15 is reproduced by the least-damped reading, which this report uses. ",
      p_small, p);
  const Need ld{"tang2018", SpecimenTerm::kStiffness, "none", "paper", 0.0, {5.0}, false};
  Need literal = ld;
  literal.weight = "paper-smallest-real-part";
  const MarginCurveResult* a = curves.Find(ld);
  const MarginCurveResult* b = curves.Find(literal);
  if (a && b)
    t += fmt::format(
        "The choice matters: at $f_n = 5$~Hz the robust stiffness ratio is {:.4f} with the least-damped reading "
        "(\\texttt{{{}}}) and {:.4f} with the literal reading (\\texttt{{{}}}).",
        Robust(*At(*a, 5.0)), EscapeLatex(a->analysis_id), Robust(*At(*b, 5.0)), EscapeLatex(b->analysis_id));
  else
    t += "The robust margins of the two readings are not computed by this study (it " + EscapeLatex((a ? literal : ld).Describe()) + ").";
  s.contradictions.push_back({"Eq. 14's pole rule against Eq. 15", t});
}

// Eq. 15's W against the vertex envelope, at the natural frequencies both curves hold.
void WeightContradiction(const Curves& curves, ReproductionSummary& s) {
  const Need w{"tang2018", SpecimenTerm::kStiffness, "none", "paper", 0.0, {}, false};
  Need e = w;
  e.weight = "envelope";
  std::string t = "With Eq.~15's $W$ taken literally the robust stiffness margin of Eq.~12 is lower than with the worst-case "
                  "vertex envelope $r(\\omega)=\\max_v |G_v/G - 1|$: ";
  const MarginCurveResult* a = curves.Find(w);
  const MarginCurveResult* b = curves.Find(e);
  std::vector<std::string> cells;
  if (a && b)
    for (double fn : {1.0, 2.0, 5.0, 10.0, 20.0}) {
      const Eq1MarginPoint* pa = At(*a, fn);
      const Eq1MarginPoint* pb = At(*b, fn);
      if (!pa || !pb) continue;
      cells.push_back(fmt::format("{:g}~Hz: {:.4f} vs {:.4f} ({:+.1f} \\%)", fn, Robust(*pa), Robust(*pb),
                                  100.0 * (Robust(*pa) / Robust(*pb) - 1.0)));
    }
  if (cells.empty()) {
    t += "not computed by this study (it " + EscapeLatex((a ? e : w).Describe()) + " at 1, 2, 5, 10 or 20 Hz).";
  } else {
    for (std::size_t i = 0; i < cells.size(); ++i) t += (i ? "; " : "") + cells[i];
    t += a == b || a->analysis_id == b->analysis_id ? fmt::format(" (\\texttt{{{}}})", EscapeLatex(a->analysis_id))
                                                    : fmt::format(" (\\texttt{{{}}} and \\texttt{{{}}})", EscapeLatex(a->analysis_id),
                                                                  EscapeLatex(b->analysis_id));
  }
  t += ". Which reading reproduces which statement is in the conclusions below, drawn from the computed rows.";
  s.contradictions.push_back({"Eq. 15's weight against the envelope (Table 1, Section 4.3)", t});
}

// Section 6: mass (Fig. 17) and damping (Fig. 19) without compensation.
void Section6(const Curves& curves, RowBuilder& rows) {
  const Need mass_nominal{"tang2018", SpecimenTerm::kMass, "none", "", 20.0, {20.0}, false};
  if (const MarginCurveResult* c = curves.Find(mass_nominal)) {
    double nominal_max = 0.0;
    for (const auto& p : c->curve.points) nominal_max = std::max(nominal_max, p.nominal.scale);
    const double at20 = At(*c, 20.0)->nominal.scale;
    rows.Set("s61_mass_nominal_max", nominal_max, Percent(nominal_max), "nominal, max over " + GridText(*c));
    rows.Set("s61_mass_nominal_20hz", at20, Percent(at20), "nominal at 20 Hz of " + c->analysis_id);
  } else {
    rows.NotComputed({"s61_mass_nominal_max", "s61_mass_nominal_20hz"}, mass_nominal.Describe());
  }
  const Need mass_robust{"tang2018", SpecimenTerm::kMass, "none", "paper", 20.0, {}, false};
  if (const MarginCurveResult* c = curves.Find(mass_robust)) {
    double robust_min = 1.0;
    for (const auto& p : c->curve.points) robust_min = std::min(robust_min, Robust(p));
    rows.Set("s61_mass_robust_min", robust_min, Percent(robust_min), "robust, Eq. 15 W, min over " + GridText(*c));
  } else {
    rows.NotComputed({"s61_mass_robust_min"}, mass_robust.Describe());
  }
  const Need damping_nominal{"tang2018", SpecimenTerm::kDamping, "none", "", 20.0, {}, false};
  if (const MarginCurveResult* c = curves.Find(damping_nominal)) {
    double nominal_min = 1.0;
    for (const auto& p : c->curve.points) nominal_min = std::min(nominal_min, p.nominal.scale);
    rows.SetHolds("s62_damping_nominal_full", Full(nominal_min), nominal_min, "min " + Percent(nominal_min),
                  "nominal, min over " + GridText(*c));
  } else {
    rows.NotComputed({"s62_damping_nominal_full"}, damping_nominal.Describe());
  }
  const Need damping_robust{"tang2018", SpecimenTerm::kDamping, "none", "paper", 20.0, {20.0}, false};
  if (const MarginCurveResult* c = curves.Find(damping_robust)) {
    const double onset = LastFnWhere(*c, 0.0, [](const Eq1MarginPoint& p) { return Full(Robust(p)); });
    rows.Set("s62_damping_robust_onset", onset, fmt::format("{:g} Hz", onset),
             "robust, Eq. 15 W, " + GridText(*c) + ": the last fn before the first below 100 %");
    const double at20 = Robust(*At(*c, 20.0));
    rows.Set("s62_damping_robust_20hz", at20, Percent(at20), "robust, Eq. 15 W, at 20 Hz of " + c->analysis_id);
  } else {
    rows.NotComputed({"s62_damping_robust_onset", "s62_damping_robust_20hz"}, damping_robust.Describe());
  }
}

// Section 5.2: Eq. 22 at 5 Hz without compensation (Fig. 13).
void Section52(const Curves& curves, RowBuilder& rows) {
  const Need n{"experimental", SpecimenTerm::kStiffness, "none", "paper", 0.0, {5.0}, false};
  const MarginCurveResult* c = curves.Find(n);
  if (!c) return rows.NotComputed({"s52_nominal_5hz", "s52_robust_5hz"}, n.Describe());
  const Eq1MarginPoint& p = *At(*c, 5.0);
  rows.Set("s52_nominal_5hz", p.nominal.scale, fmt::format("{:.4f}", p.nominal.scale), "nominal, Eq. 22, at 5 Hz of " + c->analysis_id);
  // The other readings at 5 Hz, when an analysis of the study computes them.
  std::string others;
  Need e = n;
  e.weight = "envelope";
  if (const MarginCurveResult* ce = curves.Find(e)) others += fmt::format("; envelope gives {:.4f} ({})", Robust(*At(*ce, 5.0)), ce->analysis_id);
  Need x = n;
  x.weight.clear();
  x.parametric = true;
  if (const MarginCurveResult* cx = curves.Find(x))
    others += fmt::format("; exact parametric {:.4f} ({})", At(*cx, 5.0)->parametric_exact->ratio, cx->analysis_id);
  rows.Set("s52_robust_5hz", Robust(p), fmt::format("{:.4f}", Robust(p)),
           "robust with Eq. 14's W for Eq. 22, at 5 Hz of " + c->analysis_id + others);
}

// The curves of the three compensators for one need (compensator replaced); empty when one is missing.
std::vector<const MarginCurveResult*> Compensated(const Curves& curves, Need n, Need* missing) {
  std::vector<const MarginCurveResult*> out;
  for (const char* kind : {"lae", "ic", "plc"}) {
    n.compensator = kind;
    const MarginCurveResult* c = curves.Find(n);
    if (!c) {
      *missing = n;
      return {};
    }
    out.push_back(c);
  }
  return out;
}

// "fig10_stiffness_compensated (LAE, tau = 11.85 ms (23.7 steps), estimated; IC, 24 steps ...)".
std::string Designs(const std::vector<const MarginCurveResult*>& cs) {
  std::string ids, designs;
  for (const auto* c : cs) {
    if (ids.find(c->analysis_id) == std::string::npos) ids += (ids.empty() ? "" : ", ") + c->analysis_id;
    designs += (designs.empty() ? "" : "; ") + c->compensator_design;
  }
  return ids + " (" + designs + ")";
}

// Section 4.3: the compensated stiffness margins of Eq. 12 (Fig. 10).
void Section43(const Curves& curves, RowBuilder& rows, Findings* findings) {
  const Need lae_nominal{"tang2018", SpecimenTerm::kStiffness, "lae", "", 20.0, {}, false};
  if (const MarginCurveResult* c = curves.Find(lae_nominal)) {
    double lae_min = 1.0;
    for (const auto& p : c->curve.points) lae_min = std::min(lae_min, p.nominal.scale);
    rows.SetHolds("s43_lae_nominal_full", Full(lae_min), lae_min, "min " + Percent(lae_min),
                  "nominal, " + c->compensator_design + ", min over " + GridText(*c));
  } else {
    rows.NotComputed({"s43_lae_nominal_full"}, lae_nominal.Describe());
  }
  Need ic_need = lae_nominal;
  ic_need.compensator = "ic";
  Need plc_need = lae_nominal;
  plc_need.compensator = "plc";
  const MarginCurveResult* ic = curves.Find(ic_need);
  const MarginCurveResult* plc = curves.Find(plc_need);
  if (ic && plc) {
    // Ours is the smallest PLC - IC difference of the nominal margins (at least 0 when PLC is better).
    double least_gain = 1.0;
    int compared = 0;
    for (const auto& b : plc->curve.points)
      if (const Eq1MarginPoint* a = At(*ic, b.fn_hz)) {
        least_gain = std::min(least_gain, b.nominal.scale - a->nominal.scale);
        ++compared;
      }
    const bool plc_better = compared > 0 && least_gain >= -kFullRatioTolerance;
    // "Drops significantly above 8 Hz", read as: below 80 % at every fn above 8 Hz.
    double max_above_8 = 0.0;
    for (const auto* c : {ic, plc})
      for (const auto& p : c->curve.points)
        if (p.fn_hz > 8.0 + kSameFrequencyHz) max_above_8 = std::max(max_above_8, p.nominal.scale);
    const double full_until = std::min(LastFnWhere(*ic, 0.0, [](const Eq1MarginPoint& p) { return Full(p.nominal.scale); }),
                                       LastFnWhere(*plc, 0.0, [](const Eq1MarginPoint& p) { return Full(p.nominal.scale); }));
    rows.SetHolds("s43_ic_plc_drop_8hz", max_above_8 < 0.8, max_above_8,
                  fmt::format("max {} above 8 Hz; 100 % up to {:g} Hz", Percent(max_above_8), full_until),
                  "nominal, " + Designs({ic, plc}) + ": read as below 80 % at every fn above 8 Hz");
    rows.SetHolds("s43_plc_better_than_ic", plc_better, least_gain,
                  fmt::format("{}; min PLC - IC {:+.4f}", plc_better ? "PLC >= IC" : "PLC < IC somewhere", least_gain),
                  fmt::format("nominal margins compared at the {} common fn of {}", compared, Designs({ic, plc})));
  } else {
    rows.NotComputed({"s43_ic_plc_drop_8hz", "s43_plc_better_than_ic"}, (ic ? plc_need : ic_need).Describe());
  }
  // The last fn with a robust margin of 100 %, all three compensators, for one weight.
  auto full_until = [&](const std::string& weight, std::string* text, Need* missing) -> std::optional<double> {
    const auto cs = Compensated(curves, {"tang2018", SpecimenTerm::kStiffness, "", weight, 20.0, {}, false}, missing);
    if (cs.empty()) return std::nullopt;
    double until = 20.0;
    const char* names[] = {"LAE", "IC", "PLC"};
    for (std::size_t k = 0; k < cs.size(); ++k) {
      const double f = LastFnWhere(*cs[k], 0.0, [](const Eq1MarginPoint& p) { return Full(Robust(p)); });
      *text += fmt::format("{}{} {:g}", k ? ", " : "", names[k], f);
      until = std::min(until, f);
    }
    *text += " Hz (" + cs.front()->analysis_id + ")";
    return until;
  };
  std::string env_text, w_text;
  Need env_missing, w_missing;
  findings->robust_full_envelope_hz = full_until("envelope", &env_text, &env_missing);
  findings->robust_full_paper_hz = full_until("paper", &w_text, &w_missing);
  if (const auto& e = findings->robust_full_envelope_hz)
    rows.SetHolds("s43_robust_full_below_1p8", Reaches(*e, 1.8), *e, "100 % up to: " + env_text,
                  "robust, envelope weight, the last fn before the first below 100 %; with Eq. 15 W: " +
                      (findings->robust_full_paper_hz ? w_text : "not computed by this study"));
  else
    rows.NotComputed({"s43_robust_full_below_1p8"}, env_missing.Describe());
  const Need lae_env{"tang2018", SpecimenTerm::kStiffness, "lae", "envelope", 0.0, {20.0}, false};
  Need lae_w = lae_env;
  lae_w.weight = "paper";
  if (const MarginCurveResult* c = curves.Find(lae_env)) {
    const double v = Robust(*At(*c, 20.0));
    const MarginCurveResult* cw = curves.Find(lae_w);
    const std::string w = cw ? Percent(Robust(*At(*cw, 20.0))) + " in " + cw->analysis_id : "not computed by this study";
    rows.Set("s43_lae_robust_20hz", v, Percent(v), fmt::format("robust, envelope weight, at 20 Hz of {} (Eq. 15 W: {})", c->analysis_id, w));
  } else {
    rows.NotComputed({"s43_lae_robust_20hz"}, lae_env.Describe());
  }
}

// Section 5.2: Eq. 22 with its compensators at p = 0.20 (Fig. 13).
void Section52Compensated(const Curves& curves, RowBuilder& rows) {
  Need missing;
  const auto cs = Compensated(curves, {"experimental", SpecimenTerm::kStiffness, "", "paper", 0.0, {5.0, 15.0}, false}, &missing);
  if (cs.empty()) return rows.NotComputed({"s52_p020_compensated_5hz", "s52_p020_between_15hz"}, missing.Describe());
  bool below_all = true, between_all = true;
  double robust5_min = 1.0, robust15_max = 0.0;
  std::string t5, t15;
  for (const auto* c : cs) {
    const Eq1MarginPoint& m5 = *At(*c, 5.0);
    const Eq1MarginPoint& m15 = *At(*c, 15.0);
    below_all = below_all && 0.20 < Robust(m5);
    between_all = between_all && Robust(m15) < 0.20 && 0.20 < m15.nominal.scale;
    robust5_min = std::min(robust5_min, Robust(m5));
    robust15_max = std::max(robust15_max, Robust(m15));
    t5 += fmt::format("{}{} {:.2f}", t5.empty() ? "" : ", ", c->compensator, Robust(m5));
    t15 += fmt::format("{}{} {:.2f}-{:.2f}", t15.empty() ? "" : ", ", c->compensator, Robust(m15), m15.nominal.scale);
  }
  const std::string reading = "Eq. 22, Eq. 14 W, " + Designs(cs);
  // Ours is the computed margin the statement rests on: the smallest robust margin at 5 Hz
  // (0.20 must be below it), the largest robust margin at 15 Hz (0.20 must be above it).
  rows.SetHolds("s52_p020_compensated_5hz", below_all, robust5_min, "robust " + t5, reading + "; ours = the smallest robust margin");
  rows.SetHolds("s52_p020_between_15hz", between_all, robust15_max, t15, reading + " (robust-nominal); ours = the largest robust margin");
}

// Section 6: compensated mass (Fig. 18: robust smaller than none) and damping (100 %).
void Section6Compensated(const Curves& curves, RowBuilder& rows) {
  const Need none{"tang2018", SpecimenTerm::kMass, "none", "paper", 20.0, {}, false};
  Need missing;
  const MarginCurveResult* n = curves.Find(none);
  const auto mass = n ? Compensated(curves, none, &missing) : std::vector<const MarginCurveResult*>{};
  if (!n) missing = none;
  if (!mass.empty()) {
    bool smaller = true;
    double worst_gain = -1.0;
    int compared = 0;
    for (const auto& p : n->curve.points)
      for (const auto* c : mass)
        if (const Eq1MarginPoint* q = At(*c, p.fn_hz)) {
          smaller = smaller && Robust(*q) <= Robust(p) + kFullRatioTolerance;
          worst_gain = std::max(worst_gain, Robust(*q) - Robust(p));
          ++compared;
        }
    rows.SetHolds("s61_mass_compensated_smaller", smaller, worst_gain, fmt::format("max gain {:+.3f}", worst_gain),
                  fmt::format("robust, Eq. 15 W, {} (fn, compensator) pairs: {} against {}", compared, n->analysis_id, Designs(mass)));
  } else {
    rows.NotComputed({"s61_mass_compensated_smaller"}, missing.Describe());
  }
  const auto damping = Compensated(curves, {"tang2018", SpecimenTerm::kDamping, "", "paper", 20.0, {}, false}, &missing);
  if (damping.empty()) return rows.NotComputed({"s62_damping_compensated_full"}, missing.Describe());
  double worst = 1.0;
  for (const auto* c : damping)
    for (const auto& p : c->curve.points) worst = std::min(worst, Robust(p));
  rows.SetHolds("s62_damping_compensated_full", Full(worst), worst, Full(worst) ? "100 % throughout" : "min " + Percent(worst),
                fmt::format("robust, Eq. 15 W, min over {} fn of {}", damping.front()->curve.points.size(), Designs(damping)));
}

}  // namespace

void MarginRows(const ReproductionOptions& o, const ReproductionInputs& inputs, RowBuilder& rows, ReproductionSummary& s,
                Findings* findings) {
  const Curves curves(inputs, o.damping_ratio);
  Fig7Cover(inputs, rows);
  Section32(curves, rows);
  PoleRuleContradiction(curves, s);
  WeightContradiction(curves, s);
  Section6(curves, rows);
  Section52(curves, rows);
  Section43(curves, rows, findings);
  Section52Compensated(curves, rows);
  Section6Compensated(curves, rows);
}

}  // namespace rths::report::reproduction_detail
