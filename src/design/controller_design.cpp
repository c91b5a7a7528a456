#include "design/controller_design.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "compensation/loop_compensator.hpp"
#include "design/compensator_design.hpp"
#include "lti/check.hpp"
#include "lti/constants.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/tracking_margins.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::design {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Objectives closer than this (relative, and absolute below 1) are equal: the certified bounds are
// computed to ~1e-12, and a move must gain more than rounding to count.
constexpr double kObjectiveTie = 1e-9;
// A constraint within this relative distance of its bound, or a value within this fraction of a
// range end, is reported active.
constexpr double kActiveRelative = 1e-3;
// Candidates that break a constraint are cheap but not free: at most this many per evaluation of
// the budget, so that a search in an infeasible region ends too.
constexpr int kCandidatesPerEvaluation = 10;

constexpr const char* kCertifiedMethod = "certified lower bound over the parameter box (branch and bound)";

using Name = ControllerParameter::Name;

// The named numbers (the coefficients of rational blocks are named with their index).
const ControllerParameter kAllParameters[] = {
    ControllerParameter::kFeedbackKp,      ControllerParameter::kFeedbackKi,      ControllerParameter::kFeedbackKd,
    ControllerParameter::kFeedbackTf,      ControllerParameter::kFeedforwardGain, ControllerParameter::kFeedforwardZero,
    ControllerParameter::kFeedforwardPole, ControllerParameter::kCompensatorDelayScale,
};
// The arrays of rational blocks, as `--tune` names them before the index.
const std::pair<Name, const char*> kCoefficientArrays[] = {{Name::kFeedbackNumerator, "feedback.numerator"},
                                                           {Name::kFeedbackDenominator, "feedback.denominator"},
                                                           {Name::kFeedforwardNumerator, "feedforward.numerator"},
                                                           {Name::kFeedforwardDenominator, "feedforward.denominator"}};

bool IsFeedback(ControllerParameter p) {
  switch (p.name) {
    case Name::kFeedbackKp:
    case Name::kFeedbackKi:
    case Name::kFeedbackKd:
    case Name::kFeedbackTf:
    case Name::kFeedbackNumerator:
    case Name::kFeedbackDenominator: return true;
    default: return false;
  }
}

// The kinds of block that have the parameter.
bool KindHas(const std::string& kind, ControllerParameter p) {
  switch (p.name) {
    case Name::kFeedbackKp:
    case Name::kFeedbackKi: return kind == "pi" || kind == "pid";
    case Name::kFeedbackKd:
    case Name::kFeedbackTf: return kind == "pid";
    case Name::kFeedforwardGain:
    case Name::kFeedforwardZero:
    case Name::kFeedforwardPole: return kind == "lead";
    case Name::kCompensatorDelayScale: return false;  // the loop's [compensator], not a block's
    case Name::kFeedbackNumerator:
    case Name::kFeedbackDenominator:
    case Name::kFeedforwardNumerator:
    case Name::kFeedforwardDenominator: return kind == "rational";
  }
  return false;
}

std::string KindsOf(ControllerParameter p) {
  switch (p.name) {
    case Name::kFeedbackKp:
    case Name::kFeedbackKi: return "pi or pid";
    case Name::kFeedbackKd:
    case Name::kFeedbackTf: return "pid";
    case Name::kCompensatorDelayScale: return "a [compensator] of kind lae, ic or plc";
    case Name::kFeedforwardGain:
    case Name::kFeedforwardZero:
    case Name::kFeedforwardPole: return "lead";
    default: return "rational (numerator and denominator)";
  }
}

double& Field(model::ControllerBlock& b, ControllerParameter p) {
  switch (p.name) {
    case Name::kFeedbackKp: return b.kp;
    case Name::kFeedbackKi: return b.ki;
    case Name::kFeedbackKd: return b.kd;
    case Name::kFeedbackTf: return b.tf;
    case Name::kFeedforwardGain: return b.gain;
    case Name::kFeedforwardZero: return b.zero;
    case Name::kFeedforwardPole: return b.pole;
    case Name::kFeedbackNumerator:
    case Name::kFeedforwardNumerator:
      RTHS_CHECK(p.index >= 0 && static_cast<std::size_t>(p.index) < b.numerator.size());
      return b.numerator[static_cast<std::size_t>(p.index)];
    case Name::kFeedbackDenominator:
    case Name::kFeedforwardDenominator:
      RTHS_CHECK(p.index >= 0 && static_cast<std::size_t>(p.index) < b.denominator.size());
      return b.denominator[static_cast<std::size_t>(p.index)];
    case Name::kCompensatorDelayScale: break;  // not a block's number (KindHas is false)
  }
  RTHS_CHECK(false);
  return b.kp;
}

// The size of the array a coefficient indexes.
std::size_t ArraySize(const model::ControllerBlock& b, ControllerParameter p) {
  return p.name == Name::kFeedbackNumerator || p.name == Name::kFeedforwardNumerator ? b.numerator.size() : b.denominator.size();
}

std::string Names(const std::vector<ControllerParameter>& v) {
  std::string out;
  for (auto p : v) out += (out.empty() ? "" : ", ") + to_string(p);
  return out;
}

// True when a is a strictly larger objective than b (beyond rounding).
bool Exceeds(double a, double b) { return std::isfinite(b) ? a > b + kObjectiveTie * std::max(1.0, std::abs(b)) : a > b; }

// The scan coordinate u in [0, 1] of a range and back.
double ToUnit(const ControllerParameterRange& r, double x) {
  const double u = r.log_scale ? (std::log(std::abs(x)) - std::log(std::abs(r.lower))) / (std::log(std::abs(r.upper)) - std::log(std::abs(r.lower)))
                               : (x - r.lower) / (r.upper - r.lower);
  return std::clamp(std::isfinite(u) ? u : 0.0, 0.0, 1.0);
}
double FromUnit(const ControllerParameterRange& r, double u) {
  if (u <= 0.0) return r.lower;
  if (u >= 1.0) return r.upper;
  if (!r.log_scale) return r.lower + u * (r.upper - r.lower);
  const double sign = r.lower > 0.0 ? 1.0 : -1.0;
  return sign * std::exp(std::log(std::abs(r.lower)) + u * (std::log(std::abs(r.upper)) - std::log(std::abs(r.lower))));
}

std::string Value(double x, const char* format = "{:.4g}") {
  if (std::isnan(x)) return "-";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return fmt::format(format, x);
}

// Everything stability::ComputeTrackingMargins reads from a loop (the plant's parameters and
// box, the actuator, the specimen impedance that sets the box's degrees, the controller), exactly:
// loops with one key have one tracking loop (the benchmark's four cases share the rig).
std::string TrackingKey(const model::LoopDescription& loop) {
  std::string k;
  for (const auto& p : loop.parameters) k += fmt::format("{}={:a},{:a},{:a},{:a};", p.name, p.nominal, p.sigma, p.lower, p.upper);
  const auto& a = loop.actuator;
  k += fmt::format("|{}|{}|", model::to_string(a.form), a.preset);
  for (const auto& f : a.numerator) k += f + ",";
  k += "/";
  for (const auto& f : a.denominator) k += f + ",";
  k += fmt::format("|{}|{:a}|{}|{:a}|{:a}|{}|", a.expression, a.delay_s, a.delay_formula, loop.relative_uncertainty, loop.box_sigmas, loop.impedance);
  const auto& c = loop.controller;
  k += fmt::format("{:a}|{}|", c.sample_rate_hz, c.discretisation);
  for (const auto* b : {&c.feedback, &c.feedforward}) {
    if (!*b) {
      k += "-|";
      continue;
    }
    const model::ControllerBlock& x = **b;
    k += fmt::format("{}:{:a},{:a},{:a},{:a},{:a},{:a},{:a},{}:", x.kind, x.kp, x.ki, x.kd, x.tf, x.gain, x.zero, x.pole, x.variable);
    for (double v : x.numerator) k += fmt::format("{:a},", v);
    k += "/";
    for (double v : x.denominator) k += fmt::format("{:a},", v);
    k += "|";
  }
  return k;
}
// Frequencies of the pointwise tracking bound against the baseline.
constexpr int kTrackingCurvePoints = 200;

// |C(e^{jwT}) T(jw) e^{-jw tau} - 1| on the grid f_k = band k / kTrackingCurvePoints, k = 1..N.
std::vector<double> TrackingCurve(const lti::TransferFunction& series, const lti::TransferFunction& t, double tau, double band_hz) {
  std::vector<double> out;
  for (int k = 1; k <= kTrackingCurvePoints; ++k) {
    const double w = 2.0 * lti::kPi * band_hz * k / kTrackingCurvePoints;
    out.push_back(std::abs(series.FrequencyResponse(w) * t.FrequencyResponse(w) * std::polar(1.0, -w * tau) - 1.0));
  }
  return out;
}

// The baseline's curve of one loop file (its own controller and series compensator).
std::vector<double> BaselineTrackingCurve(const model::LoopDescription& loop, double band_hz) {
  const compensation::LoopCompensator built = compensation::MakeLoopCompensator(loop);
  const double T = 1.0 / loop.controller.sample_rate_hz;
  const lti::TransferFunction series =
      built.compensated() ? built.compensator.discrete() : lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  return TrackingCurve(series, loop.ActuatorAt(), loop.DelayAt(), band_hz);
}

using TrackingCache = std::map<std::string, std::optional<stability::TrackingMargins>>;

// The constraints of one loop under a candidate controller: every value computed and every
// broken constraint listed (a search outside the feasible set moves by how far it is from it).
// `built` receives the loop's compensator for the margins (nullopt when the loop is not valid).
LoopDesignResult Constraints(const model::LoopDescription& candidate, const ControllerDesignOptions& options, TrackingCache* cache,
                             std::optional<compensation::LoopCompensator>* built) {
  LoopDesignResult r;
  r.loop = candidate.source;
  r.mdof = candidate.is_mdof();
  const auto& k = options.constraints;
  try {
    // The loop file's rules, among them the benchmark's: a controller whose continuous closed
    // tracking loop is unstable at nominal is refused.
    candidate.Validate();
    *built = compensation::MakeLoopCompensator(candidate);
  } catch (const std::invalid_argument& e) {
    r.message = e.what();
    built->reset();
    r.violated.push_back("valid_loop");
    return r;
  }
  const compensation::Compensator& c = (*built)->compensator;
  const double T = 1.0 / candidate.controller.sample_rate_hz;
  if ((*built)->compensated()) {
    r.pole_radius = PoleRadius(c.discrete());
    r.hf_gain = NyquistGain(c.discrete());
    if (r.pole_radius > k.max_pole_radius) r.violated.push_back("max_pole_radius");
    if (r.hf_gain > k.max_hf_gain) r.violated.push_back("max_hf_gain");
  }
  const lti::TransferFunction t = candidate.ActuatorAt();
  const double tau = candidate.DelayAt();
  const lti::TransferFunction series =
      (*built)->compensated() ? c.discrete() : lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  r.tracking_error = TrackingError(series, [&t, tau](double w) { return t.FrequencyResponse(w) * std::polar(1.0, -w * tau); },
                                   k.tracking_band_hz);
  if (r.tracking_error > k.max_tracking_error.value_or(kInf)) r.violated.push_back("max_tracking_error");
  if (const auto b = k.baseline_tracking_curve.find(candidate.source); b != k.baseline_tracking_curve.end()) {
    const std::vector<double> curve = TrackingCurve(series, t, tau, k.tracking_band_hz);
    r.tracking_excess = 0.0;
    for (std::size_t i = 0; i < curve.size(); ++i) r.tracking_excess = std::max(r.tracking_excess, curve[i] / std::max(b->second[i], k.tracking_floor));
    if (r.tracking_excess > 1.0) r.violated.push_back("tracking_no_worse");
  }
  const std::string key = TrackingKey(candidate);
  auto cached = cache->find(key);
  if (cached == cache->end()) cached = cache->emplace(key, stability::ComputeTrackingMargins(candidate, options.robust_bounds)).first;
  const std::optional<stability::TrackingMargins>& tracking = cached->second;
  r.phase_margin_deg = kInf;
  if (!tracking) {
    // A feedforward alone closes no loop: the tracking loop is the stable plant (validated) times C_ff.
    r.tracking_stable = true;
  } else {
    r.tracking_stable = tracking->continuous.stable && tracking->discrete.stable;
    for (const auto& x : tracking->discrete.crossovers) r.phase_margin_deg = std::min(r.phase_margin_deg, x.phase_margin_deg);
    if (tracking->box.checked) r.tracking_box_stable = tracking->box.certified_stable;
  }
  if (!r.tracking_stable) r.violated.push_back("tracking_stable");
  if (r.phase_margin_deg < k.min_phase_margin_deg) r.violated.push_back("min_phase_margin");
  if (r.tracking_box_stable && !*r.tracking_box_stable) r.violated.push_back("tracking_box_stable");
  r.feasible = r.violated.empty();
  return r;
}

// The RTHS margins of one loop, through the functions `rths margin --loop` calls, with its options.
void Margins(const model::LoopDescription& candidate, const compensation::LoopCompensator& built, const ControllerDesignOptions& options,
             LoopDesignResult* r) {
  const std::optional<lti::TransferFunction> continuous =
      built.compensated() ? std::optional<lti::TransferFunction>(built.compensator.continuous()) : std::nullopt;
  const std::string name = compensation::to_string(built.compensator.kind());
  stability::MarginOptions m;
  m.robust_bounds = options.robust_bounds;
  m.compute_robust_delay = false;
  r->margins_computed = true;
  if (candidate.is_mdof()) {
    const auto s = stability::ComputeMdofLoop(candidate, continuous, name, m);
    r->nominal_margin = s.specimen_scale.scale;
    if (s.robust_scale) {
      r->certified = stability::IsCertified(*s.robust_scale);
      r->certified_margin = r->certified ? s.robust_scale->lower_bound : 0.0;
      r->upper_bound = s.robust_scale->upper_bound;
      r->margin_method = kCertifiedMethod;
    } else {
      r->certified_margin = r->upper_bound = r->nominal_margin;
      r->margin_method = "nominal margin (nothing is uncertain)";
    }
    return;
  }
  m.natural_frequencies_hz = options.natural_frequencies_hz;
  m.damping_ratio = options.damping_ratio;
  m.compute_robust = false;
  m.compute_parametric = false;
  const uncertainty::Weight weight = stability::MakeLoopWeight("paper", candidate);  // not used: no robust (Eq. 8) margin is asked
  const auto curve = stability::ComputeMarginCurve(candidate, candidate.term.value_or(options.term), weight, continuous, name, m);
  r->certified = true;
  r->certified_margin = r->upper_bound = r->nominal_margin = kInf;
  for (const auto& p : curve.points) {
    r->nominal_margin = std::min(r->nominal_margin, p.nominal.scale);
    double lower = p.nominal.scale, upper = p.nominal.scale;
    if (p.robust_parametric) {
      const bool proven = stability::IsCertified(*p.robust_parametric);
      r->certified = r->certified && proven;
      lower = proven ? p.robust_parametric->lower_bound : 0.0;
      upper = p.robust_parametric->upper_bound;
    } else {
      r->certified = false;
    }
    if (lower < r->certified_margin) r->certified_margin = lower, r->critical_fn_hz = p.fn_hz;
    r->upper_bound = std::min(r->upper_bound, upper);
  }
  r->margin_method = curve.points.front().robust_parametric ? kCertifiedMethod : "nominal margin (nothing is uncertain)";
}

// How far a loop's constraint values are from the feasible set: 0 when feasible; the relative
// excess of the tracking error and of the phase margin's shortfall, the series compensator's
// excess, and large steps for the constraints without a scale (an invalid loop, an unstable
// tracking loop), so that a search from an infeasible start first finds the feasible set.
double Violation(const LoopDesignResult& r, const ControllerDesignConstraints& k) {
  double v = 0.0;
  for (const auto& name : r.violated) {
    if (name == "valid_loop") v += 1e9;
    else if (name == "tracking_stable") v += 1e6;
    else if (name == "tracking_box_stable") v += 1e3;
    else if (name == "max_tracking_error") v += r.tracking_error / *k.max_tracking_error - 1.0;
    else if (name == "tracking_no_worse") v += r.tracking_excess - 1.0;
    else if (name == "min_phase_margin") v += (k.min_phase_margin_deg - r.phase_margin_deg) / std::max(1.0, std::abs(k.min_phase_margin_deg));
    else if (name == "max_pole_radius") v += r.pole_radius / k.max_pole_radius - 1.0;
    else if (name == "max_hf_gain") v += r.hf_gain / k.max_hf_gain - 1.0;
  }
  return v;
}

// A candidate over every loop: the constraints of all loops, then, when all are met, the margins
// in `order`, stopping at the first loop whose certified margin does not exceed `cutoff` (the
// point's objective is then that margin, an upper bound of its true objective: *complete false).
// With `every`, the margins of every valid loop are computed whatever breaks (the objective too
// when every loop is valid).
ControllerDesignPoint EvaluatePoint(const std::vector<model::LoopDescription>& loops, const std::vector<ControllerParameter>& free,
                                    const std::vector<double>& values, const ControllerDesignOptions& options, bool every, double cutoff,
                                    const std::vector<std::size_t>& order, double* violation, bool* margins, bool* complete) {
  ControllerDesignPoint p;
  p.values = values;
  *margins = false;
  *complete = true;
  *violation = 0.0;
  std::vector<model::LoopDescription> candidates;
  std::vector<std::optional<compensation::LoopCompensator>> built(loops.size());
  TrackingCache tracking;
  bool valid = true;
  p.feasible = true;
  for (std::size_t i = 0; i < loops.size(); ++i) {
    candidates.push_back(WithDesignValues(loops[i], free, values));
    p.per_loop.push_back(Constraints(candidates[i], options, &tracking, &built[i]));
    p.feasible = p.feasible && p.per_loop[i].feasible;
    valid = valid && built[i].has_value();
    *violation += Violation(p.per_loop[i], options.constraints);
  }
  if (!p.feasible && !every) return p;
  double objective = kInf, upper = kInf;
  for (std::size_t i : order) {
    if (!built[i]) continue;
    *margins = true;
    Margins(candidates[i], *built[i], options, &p.per_loop[i]);
    objective = std::min(objective, p.per_loop[i].certified_margin);
    upper = std::min(upper, p.per_loop[i].upper_bound);
    if (!every && !Exceeds(p.per_loop[i].certified_margin, cutoff) && i != order.back()) {
      *complete = false;
      p.objective = objective;
      return p;
    }
  }
  if (valid) p.objective = objective, p.upper_bound = upper;
  return p;
}

std::vector<std::size_t> Identity(std::size_t n) {
  std::vector<std::size_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

// The loops in ascending order of a point's certified margins (the one that binds first).
std::vector<std::size_t> BindingOrder(const ControllerDesignPoint& p) {
  std::vector<std::size_t> v = Identity(p.per_loop.size());
  if (!p.feasible) return v;
  std::stable_sort(v.begin(), v.end(), [&p](std::size_t a, std::size_t b) {
    const double x = p.per_loop[a].certified_margin, y = p.per_loop[b].certified_margin;
    return (std::isnan(x) ? kInf : x) < (std::isnan(y) ? kInf : y);
  });
  return v;
}

// The search: candidates in the scan coordinate u, cached, counted against the budget. Points
// are ranked feasible first, by objective; infeasible ones by their violation (Violation).
class Search {
 public:
  struct Entry {
    ControllerDesignPoint point;
    double violation = kInf;  // 0 when feasible
    bool complete = false;    // the objective is the point's (not an upper bound from a stopped evaluation)
    int sequence = 0;         // order of first evaluation (ties keep the earlier)
  };

  Search(const std::vector<model::LoopDescription>& loops, const ControllerDesignOptions& options, std::vector<ControllerParameter> free,
         std::vector<ControllerParameterRange> ranges, std::vector<double> start)
      : loops_(loops), options_(options), free_(std::move(free)), ranges_(std::move(ranges)), start_(std::move(start)) {
    // A start on the scan grid up to rounding (the default range [v/10, 10 v] puts v at 1/2 in
    // log scale) is put on it, so that the scan passes through the start itself.
    const double n = options.scan_points - 1;
    for (std::size_t d = 0; d < free_.size(); ++d) {
      const double u = ToUnit(ranges_[d], start_[d]);
      start_u_.push_back(std::abs(u - std::round(u * n) / n) < 1e-12 ? std::round(u * n) / n : u);
    }
  }

  const std::vector<double>& start_u() const { return start_u_; }
  bool BudgetLeft() const {
    return evaluations_ < options_.max_evaluations && candidates_ < kCandidatesPerEvaluation * options_.max_evaluations;
  }
  int candidates() const { return candidates_; }
  int evaluations() const { return evaluations_; }

  // The values at u; the start's own coordinate gives the start's value exactly (not through exp
  // and log), so the baseline is a point of the search.
  std::vector<double> Values(const std::vector<double>& u) const {
    std::vector<double> v(u.size());
    for (std::size_t d = 0; d < u.size(); ++d) v[d] = u[d] == start_u_[d] && InRange(d) ? start_[d] : FromUnit(ranges_[d], u[d]);
    return v;
  }

  // The candidate at u. Against a feasible `reference`, its margins stop once it cannot exceed
  // the reference's objective, the loops taken in the reference's binding order.
  const Entry& Evaluate(const std::vector<double>& u, const Entry* reference = nullptr) {
    const bool against = reference && reference->point.feasible;
    const double cutoff = against ? reference->point.objective : -kInf;
    auto it = cache_.find(u);
    if (it != cache_.end() && (it->second.complete || !Exceeds(it->second.point.objective, cutoff))) return it->second;
    ++candidates_;
    bool margins = false, complete = false;
    Entry e;
    e.point = EvaluatePoint(loops_, free_, Values(u), options_, false, cutoff,
                            against ? BindingOrder(reference->point) : Identity(loops_.size()), &e.violation, &margins, &complete);
    e.complete = complete;
    e.sequence = it != cache_.end() ? it->second.sequence : sequence_++;
    if (margins) ++evaluations_;
    Tally(e.point);
    auto& slot = cache_[u];
    slot = e;
    return slot;
  }

  // A point evaluated in full elsewhere (the baseline), entered as the candidate at u.
  void Seed(const std::vector<double>& u, const ControllerDesignPoint& point, double violation) {
    ++candidates_;
    bool margins = false;
    for (const auto& r : point.per_loop) margins = margins || r.margins_computed;
    if (margins) ++evaluations_;
    Tally(point);
    cache_[u] = Entry{point, violation, true, sequence_++};
  }

  // a is a better point than b: feasible with a larger objective, or feasible against
  // infeasible, or both infeasible and a nearer the feasible set. An evaluation stopped early is
  // never better (it stopped because it could not be).
  static bool Better(const Entry& a, const Entry& b) {
    if (!a.complete) return false;
    if (!b.complete) return true;
    if (a.point.feasible != b.point.feasible) return a.point.feasible;
    if (a.point.feasible) return Exceeds(a.point.objective, b.point.objective);
    return a.violation < b.violation * (1.0 - kObjectiveTie);
  }

  // Every complete point, best first (equal ones: the earlier first).
  std::vector<std::pair<std::vector<double>, Entry>> Ranked() const {
    std::vector<std::pair<std::vector<double>, Entry>> out;
    for (const auto& [u, e] : cache_)
      if (e.complete) out.emplace_back(u, e);
    std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
      if (Better(a.second, b.second)) return true;
      if (Better(b.second, a.second)) return false;
      return a.second.sequence < b.second.sequence;
    });
    return out;
  }

  // Per constraint: how many candidates broke it, and the best value any candidate reached.
  struct Tallied {
    int broken = 0;     // candidates that break it (in some loop)
    int met = 0;        // valid candidates that meet it in every loop
    double best = kNaN;  // the best value reached (tracking error: smallest; phase margin: largest)
  };
  const std::map<std::string, Tallied>& tally() const { return tally_; }

 private:
  bool InRange(std::size_t d) const { return start_[d] >= ranges_[d].lower && start_[d] <= ranges_[d].upper; }

  void Tally(const ControllerDesignPoint& p) {
    auto best = [this](const char* name, double value, bool larger_is_better) {
      if (std::isnan(value)) return;
      Tallied& t = tally_[name];
      if (std::isnan(t.best) || (larger_is_better ? value > t.best : value < t.best)) t.best = value;
    };
    // The worst loop's value of each constraint for this candidate is what a bound must admit.
    double error = -kInf, phase = kInf;
    bool error_known = true, phase_known = true;
    std::set<std::string> broken;
    for (const auto& r : p.per_loop) broken.insert(r.violated.begin(), r.violated.end());
    for (const auto& v : broken) ++tally_[v].broken;
    if (!broken.count("valid_loop"))
      for (const char* name : {"valid_loop", "tracking_stable", "tracking_box_stable", "max_tracking_error", "tracking_no_worse", "min_phase_margin",
                               "max_pole_radius", "max_hf_gain"})
        if (!broken.count(name)) ++tally_[name].met;
    for (const auto& r : p.per_loop) {
      error_known = error_known && !std::isnan(r.tracking_error);
      phase_known = phase_known && !std::isnan(r.phase_margin_deg);
      if (!std::isnan(r.tracking_error)) error = std::max(error, r.tracking_error);
      if (!std::isnan(r.phase_margin_deg)) phase = std::min(phase, r.phase_margin_deg);
    }
    if (error_known) best("max_tracking_error", error, false);
    if (phase_known) best("min_phase_margin", phase, true);
  }

  const std::vector<model::LoopDescription>& loops_;
  const ControllerDesignOptions& options_;
  std::vector<ControllerParameter> free_;
  std::vector<ControllerParameterRange> ranges_;
  std::vector<double> start_, start_u_;
  std::map<std::vector<double>, Entry> cache_;
  std::map<std::string, Tallied> tally_;
  int candidates_ = 0, evaluations_ = 0, sequence_ = 0;
};

// Why no candidate is feasible: the constraints no candidate met, or, when each was met by some
// candidate, all the ones broken (they cannot be met together).
std::string InfeasibleMessage(const Search& search, const ControllerDesignOptions& options, std::vector<std::string>* unmet) {
  const auto& k = options.constraints;
  std::vector<std::pair<std::string, Search::Tallied>> never, broken;
  for (const auto& [name, t] : search.tally()) {
    if (t.broken == 0) continue;
    broken.emplace_back(name, t);
    if (t.met == 0) never.emplace_back(name, t);
  }
  const bool together = never.empty();
  auto& list = together ? broken : never;
  std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.second.broken > b.second.broken; });
  std::string out;
  for (const auto& [name, t] : list) {
    unmet->push_back(name);
    std::string what;
    if (name == "max_tracking_error")
      what = fmt::format("max_tracking_error = {:g} over 0-{:g} Hz (the smallest reached {})", k.max_tracking_error.value_or(kInf), k.tracking_band_hz,
                         Value(t.best));
    else if (name == "tracking_no_worse")
      what = fmt::format("tracking no worse than the baseline at every frequency of 0-{:g} Hz (floor {:g})", k.tracking_band_hz, k.tracking_floor);
    else if (name == "min_phase_margin")
      what = fmt::format("min_phase_margin = {:g} deg (the largest reached {} deg)", k.min_phase_margin_deg, Value(t.best));
    else if (name == "max_pole_radius")
      what = fmt::format("max_pole_radius = {:g} of the series compensator", k.max_pole_radius);
    else if (name == "max_hf_gain")
      what = fmt::format("max_hf_gain = {:g} of the series compensator", k.max_hf_gain);
    else if (name == "tracking_stable")
      what = "the closed tracking loop stable at nominal";
    else if (name == "tracking_box_stable")
      what = "the closed tracking loop certified stable over the parameter box";
    else
      what = "a valid loop (the loop file's rules)";
    out += (out.empty() ? "" : "; ") + fmt::format("{} (broken by {} of them)", what, t.broken);
  }
  if (out.empty()) return fmt::format("no candidate controller was examined ({} candidates)", search.candidates());
  return fmt::format("no candidate controller of {} meets {}: {}", search.candidates(),
                     together ? "every constraint at once (each is met by some)" : "these constraints", out);
}

}  // namespace

std::string to_string(ControllerParameter parameter) {
  switch (parameter.name) {
    case Name::kFeedbackKp: return "feedback.kp";
    case Name::kFeedbackKi: return "feedback.ki";
    case Name::kFeedbackKd: return "feedback.kd";
    case Name::kFeedbackTf: return "feedback.tf";
    case Name::kFeedforwardGain: return "feedforward.gain";
    case Name::kFeedforwardZero: return "feedforward.zero";
    case Name::kFeedforwardPole: return "feedforward.pole";
    case Name::kCompensatorDelayScale: return "compensator.delay_scale";
    default: break;
  }
  for (const auto& [name, text] : kCoefficientArrays)
    if (name == parameter.name) return fmt::format("{}[{}]", text, parameter.index);
  return "?";
}

std::vector<ControllerParameter> ParseControllerParameters(const std::string& list) {
  std::vector<ControllerParameter> out;
  std::vector<ControllerParameter> all(std::begin(kAllParameters), std::end(kAllParameters));
  const std::string accepted = Names(all) + ", feedback.numerator[i], feedback.denominator[i], feedforward.numerator[i], "
                                            "feedforward.denominator[i] (rational blocks, i from 0 at the highest power)";
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    std::optional<ControllerParameter> parsed;
    const auto it = std::find_if(all.begin(), all.end(), [&](ControllerParameter p) { return to_string(p) == name; });
    if (it != all.end()) parsed = *it;
    const std::size_t open = name.find('[');
    if (!parsed && open != std::string::npos && name.back() == ']') {
      const std::string array = name.substr(0, open), digits = name.substr(open + 1, name.size() - open - 2);
      const bool numeric = !digits.empty() && digits.size() <= 3 && std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
      for (const auto& [n, text] : kCoefficientArrays)
        if (numeric && array == text) parsed = ControllerParameter{n, std::stoi(digits)};
    }
    if (!parsed) throw std::invalid_argument(fmt::format("controller parameter '{}': must be one of {}", name, accepted));
    if (std::find(out.begin(), out.end(), *parsed) == out.end()) out.push_back(*parsed);
    start = comma + 1;
  }
  return out;
}

double ControllerValue(const model::ControllerDescription& controller, ControllerParameter parameter, const std::string& source) {
  if (parameter == ControllerParameter::kCompensatorDelayScale)
    throw std::invalid_argument(fmt::format("{}: compensator.delay_scale is the loop's [compensator], not a number of its [controller]", source));
  const bool feedback = IsFeedback(parameter);
  const auto& block = feedback ? controller.feedback : controller.feedforward;
  const char* name = feedback ? "feedback" : "feedforward";
  if (!block) throw std::invalid_argument(fmt::format("{}: {}: the [controller] has no {} block", source, to_string(parameter), name));
  if (!KindHas(block->kind, parameter))
    throw std::invalid_argument(fmt::format("{}: {}: controller.{} is kind = \"{}\", which has no such number ({} has it)", source,
                                            to_string(parameter), name, block->kind, KindsOf(parameter)));
  if (parameter.coefficient() && static_cast<std::size_t>(parameter.index) >= ArraySize(*block, parameter))
    throw std::invalid_argument(fmt::format("{}: {}: controller.{} has {} coefficients there (indices 0 to {})", source, to_string(parameter), name,
                                            ArraySize(*block, parameter), ArraySize(*block, parameter) - 1));
  model::ControllerBlock copy = *block;
  return Field(copy, parameter);
}

void SetControllerValue(model::ControllerDescription* controller, ControllerParameter parameter, double value) {
  RTHS_CHECK(parameter != ControllerParameter::kCompensatorDelayScale);
  auto& block = IsFeedback(parameter) ? controller->feedback : controller->feedforward;
  RTHS_CHECK(block && KindHas(block->kind, parameter));
  Field(*block, parameter) = value;
}

double CompensatorDesignDelayS(const model::LoopDescription& loop) {
  const std::string& kind = loop.compensator.kind;
  if (kind != "lae" && kind != "ic" && kind != "plc")
    throw std::invalid_argument(fmt::format("{}: compensator.delay_scale: the [compensator] is kind = \"{}\", which has no design delay to scale "
                                            "(give kind = \"lae\", \"ic\" or \"plc\")",
                                            loop.source, kind));
  return compensation::LoopCompensatorChoice(loop).options.DelayS();
}

model::LoopDescription WithDesignValues(const model::LoopDescription& loop, const std::vector<ControllerParameter>& free,
                                        const std::vector<double>& values) {
  RTHS_CHECK(free.size() == values.size());
  model::LoopDescription out = loop;
  for (std::size_t i = 0; i < free.size(); ++i) {
    if (free[i] != ControllerParameter::kCompensatorDelayScale) {
      SetControllerValue(&out.controller, free[i], values[i]);
      continue;
    }
    out.compensator.delay_s = values[i] * CompensatorDesignDelayS(loop);
    out.compensator.delay_steps.reset();
    out.compensator.delay_auto = false;
  }
  return out;
}

std::vector<ControllerParameter> DefaultControllerParameters(const model::ControllerDescription& controller) {
  std::vector<ControllerParameter> out;
  if (controller.feedback && KindHas(controller.feedback->kind, ControllerParameter::kFeedbackKp)) {
    out.push_back(ControllerParameter::kFeedbackKp);
    out.push_back(ControllerParameter::kFeedbackKi);
    if (controller.feedback->kind == "pid") out.push_back(ControllerParameter::kFeedbackKd);
  }
  if (controller.feedforward && controller.feedforward->kind == "lead") {
    out.push_back(ControllerParameter::kFeedforwardGain);
    out.push_back(ControllerParameter::kFeedforwardZero);
  }
  return out;
}

ControllerParameterRange DefaultControllerRange(ControllerParameter parameter, double value) {
  if (!std::isfinite(value) || value == 0.0)
    throw std::invalid_argument(fmt::format("{} = {:g}: the default range [value/10, 10 value] needs a non-zero value; give a range",
                                            to_string(parameter), value));
  // A compensator leads by about the delay it compensates: half to twice it.
  if (parameter == ControllerParameter::kCompensatorDelayScale && value > 0.0) return {parameter, value / 2.0, value * 2.0, true};
  return value > 0.0 ? ControllerParameterRange{parameter, value / 10.0, value * 10.0, true}
                     : ControllerParameterRange{parameter, value * 10.0, value / 10.0, true};
}

std::string to_string(ControllerDesignStatus status) {
  switch (status) {
    case ControllerDesignStatus::kConverged: return "converged";
    case ControllerDesignStatus::kBudgetExhausted: return "budget_exhausted";
    case ControllerDesignStatus::kInfeasible: return "infeasible";
  }
  return "?";
}

void ControllerDesignOptions::Validate() const {
  const auto& c = constraints;
  if (c.max_tracking_error && !(*c.max_tracking_error > 0.0))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::max_tracking_error = {:g} must be > 0", *c.max_tracking_error));
  if (!std::isfinite(c.tracking_band_hz) || !(c.tracking_band_hz > 0.0))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::tracking_band_hz = {:g} must be finite and > 0", c.tracking_band_hz));
  if (!(std::isfinite(c.tracking_floor) && c.tracking_floor > 0.0))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::tracking_floor = {:g} must be finite and > 0", c.tracking_floor));
  if (std::isnan(c.min_phase_margin_deg) || c.min_phase_margin_deg == kInf || c.min_phase_margin_deg > 180.0)
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::min_phase_margin_deg = {:g} must be <= 180 (or -inf: not imposed)",
                                            c.min_phase_margin_deg));
  if (!std::isinf(c.max_pole_radius) && !(c.max_pole_radius > 0.0 && c.max_pole_radius < 1.0))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::max_pole_radius = {:g} must be in (0, 1)", c.max_pole_radius));
  if (std::isnan(c.max_hf_gain) || !(c.max_hf_gain >= 1.0))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::max_hf_gain = {:g} must be >= 1", c.max_hf_gain));
  for (std::size_t i = 0; i < free.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (free[i] == free[j]) throw std::invalid_argument(fmt::format("ControllerDesignOptions::free names {} twice", to_string(free[i])));
  for (const auto& r : ranges) {
    if (!std::isfinite(r.lower) || !std::isfinite(r.upper) || !(r.upper > r.lower))
      throw std::invalid_argument(fmt::format("ControllerDesignOptions::ranges: {} in [{:g}, {:g}]: need finite lower < upper",
                                              to_string(r.parameter), r.lower, r.upper));
    if (r.log_scale && !(r.lower > 0.0 || r.upper < 0.0))
      throw std::invalid_argument(fmt::format("ControllerDesignOptions::ranges: {} in [{:g}, {:g}] in log scale: the range must not contain 0",
                                              to_string(r.parameter), r.lower, r.upper));
  }
  for (double fn : natural_frequencies_hz)
    if (!std::isfinite(fn) || !(fn > 0.0)) throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", fn));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("ControllerDesignOptions::damping_ratio = {:g} must be in (0, 1)", damping_ratio));
  if (max_evaluations < 1) throw std::invalid_argument(fmt::format("ControllerDesignOptions::max_evaluations = {} must be >= 1", max_evaluations));
  if (scan_points < 3 || scan_points % 2 == 0)
    throw std::invalid_argument(fmt::format("ControllerDesignOptions::scan_points = {} must be odd and >= 3", scan_points));
  if (refine_starts < 1) throw std::invalid_argument(fmt::format("ControllerDesignOptions::refine_starts = {} must be >= 1", refine_starts));
  if (!(refine_tolerance > 0.0 && refine_tolerance < 1.0))
    throw std::invalid_argument(fmt::format("ControllerDesignOptions::refine_tolerance = {:g} must be in (0, 1)", refine_tolerance));
  robust_bounds.Validate();
}

void CheckSharedController(const std::vector<model::LoopDescription>& loops) {
  if (loops.empty()) throw std::invalid_argument("controller design: no loop given");
  for (const auto& loop : loops)
    if (!loop.controller.present())
      throw std::invalid_argument(fmt::format("{}: has no [controller] table: nothing to tune (the controller design tunes the loops' shared "
                                              "tracking controller)",
                                              loop.source));
  const auto& first = loops.front();
  for (const auto& loop : loops) {
    if (loop.controller.sample_rate_hz != first.controller.sample_rate_hz)
      throw std::invalid_argument(fmt::format("{}: controller.sample_rate_hz = {:g} Hz differs from {:g} Hz in {}: the loops share one controller, "
                                              "at one rate",
                                              loop.source, loop.controller.sample_rate_hz, first.controller.sample_rate_hz, first.source));
    if (loop.is_mdof() != first.is_mdof())
      throw std::invalid_argument(fmt::format("{} is {} and {} is {}: the objective is the smallest of one margin (MDOF specimen scale or SDOF "
                                              "ratio), so the loops must be all MDOF or all SDOF",
                                              loop.source, loop.is_mdof() ? "MDOF" : "SDOF", first.source, first.is_mdof() ? "MDOF" : "SDOF"));
  }
}

std::vector<double> ControllerStart(const std::vector<model::LoopDescription>& loops, const std::vector<ControllerParameter>& free) {
  std::vector<double> start;
  for (auto p : free) {
    if (p == ControllerParameter::kCompensatorDelayScale) {
      for (const auto& loop : loops) (void)CompensatorDesignDelayS(loop);  // each loop has a delay to scale
      start.push_back(1.0);
      continue;
    }
    const double v = ControllerValue(loops.front().controller, p, loops.front().source);
    for (std::size_t i = 1; i < loops.size(); ++i) {
      const double w = ControllerValue(loops[i].controller, p, loops[i].source);
      if (w != v)
        throw std::invalid_argument(fmt::format("{} = {:.17g} in {} but {:.17g} in {}: one controller is designed for every loop, so its free "
                                                "parameters must start equal",
                                                to_string(p), w, loops[i].source, v, loops.front().source));
    }
    start.push_back(v);
  }
  return start;
}

ControllerDesignPoint EvaluateController(const std::vector<model::LoopDescription>& loops, const std::vector<ControllerParameter>& free,
                                         const std::vector<double>& values, const ControllerDesignOptions& options) {
  RTHS_CHECK(free.size() == values.size());
  bool margins = false, complete = false;
  double violation = 0.0;
  return EvaluatePoint(loops, free, values, options, true, -kInf, Identity(loops.size()), &violation, &margins, &complete);
}

ControllerDesignSummary DesignController(const std::vector<model::LoopDescription>& loops, const ControllerDesignOptions& options) {
  options.Validate();
  CheckSharedController(loops);
  const auto start_time = std::chrono::steady_clock::now();
  ControllerDesignSummary s;
  const double nyquist_hz = 0.5 * loops.front().controller.sample_rate_hz;
  if (!(options.constraints.tracking_band_hz < nyquist_hz))
    throw std::invalid_argument(fmt::format("ControllerDesignConstraints::tracking_band_hz = {:g} Hz must be below the controller's Nyquist "
                                            "frequency {:g} Hz",
                                            options.constraints.tracking_band_hz, nyquist_hz));
  if (!loops.front().is_mdof() && options.natural_frequencies_hz.empty())
    throw std::invalid_argument("ControllerDesignOptions::natural_frequencies_hz is empty: SDOF loops need natural frequencies");
  s.parameters = options.free.empty() ? DefaultControllerParameters(loops.front().controller) : options.free;
  if (s.parameters.empty())
    throw std::invalid_argument(fmt::format("{}: the controller has no named numbers to tune by default (rational blocks): name them",
                                            loops.front().source));
  const std::vector<double> start = ControllerStart(loops, s.parameters);
  for (std::size_t d = 0; d < s.parameters.size(); ++d) {
    const auto it = std::find_if(options.ranges.begin(), options.ranges.end(), [&](const auto& r) { return r.parameter == s.parameters[d]; });
    s.ranges.push_back(it != options.ranges.end() ? *it : DefaultControllerRange(s.parameters[d], start[d]));
  }
  for (const auto& r : options.ranges)
    if (std::find(s.parameters.begin(), s.parameters.end(), r.parameter) == s.parameters.end())
      throw std::invalid_argument(fmt::format("ControllerDesignOptions::ranges names {}, which is not free ({})", to_string(r.parameter),
                                              Names(s.parameters)));
  const std::size_t dims = s.parameters.size();

  // The baseline: the loop files' own controller, every constraint and margin computed. Without a
  // tracking-error bound given, its own (the largest over the loops) is the bound.
  ControllerDesignOptions resolved = options;
  if (!options.constraints.max_tracking_error) {
    // No worse than the baseline at every frequency of the band (its curve per loop file).
    resolved.constraints.max_tracking_error = kInf;
    for (const auto& loop : loops)
      resolved.constraints.baseline_tracking_curve[loop.source] = BaselineTrackingCurve(loop, options.constraints.tracking_band_hz);
  }
  s.baseline = EvaluateController(loops, s.parameters, start, resolved);
  s.max_tracking_error = *resolved.constraints.max_tracking_error;
  Search search(loops, resolved, s.parameters, s.ranges, start);

  // The baseline is a point of the search when inside the ranges.
  bool start_in_range = true;
  for (std::size_t d = 0; d < dims; ++d) start_in_range = start_in_range && start[d] >= s.ranges[d].lower && start[d] <= s.ranges[d].upper;
  int baseline_evaluations = 0;
  if (start_in_range) {
    double violation = 0.0;
    for (const auto& r : s.baseline.per_loop) violation += Violation(r, resolved.constraints);
    search.Seed(search.start_u(), s.baseline, violation);
  }
  else
    for (const auto& r : s.baseline.per_loop) baseline_evaluations = r.margins_computed ? 1 : baseline_evaluations;

  // The scan: each parameter along its axis through the start.
  const double spacing = 1.0 / (options.scan_points - 1);
  std::vector<double> best_axis = search.start_u();
  for (std::size_t d = 0; d < dims && search.BudgetLeft(); ++d) {
    const Search::Entry* best = nullptr;
    for (int k = 0; k < options.scan_points && search.BudgetLeft(); ++k) {
      std::vector<double> u = search.start_u();
      u[d] = k * spacing;
      const Search::Entry& e = search.Evaluate(u);
      if (Search::Better(e, best ? *best : Search::Entry{})) best = &e, best_axis[d] = u[d];
    }
  }
  // The axes' best values together (a separable guess).
  if (search.BudgetLeft() && best_axis != search.start_u()) search.Evaluate(best_axis);

  // The pattern search from the best distinct points: +/- one step along each parameter, moving
  // to the best improvement and then once more along the same direction while that improves;
  // the steps halve when no poll improves. From an infeasible start, "best" is the smallest
  // violation until the feasible set is reached.
  auto ranked = search.Ranked();
  ranked.resize(std::min<std::size_t>(ranked.size(), static_cast<std::size_t>(options.refine_starts)));
  bool converged = true;
  for (const auto& [start_u, start_entry] : ranked) {
    std::vector<double> here = start_u;
    Search::Entry current = start_entry;
    std::vector<double> step(dims, spacing);
    std::vector<double> direction;
    auto small = [&] { return std::all_of(step.begin(), step.end(), [&](double h) { return h < options.refine_tolerance; }); };
    while (!small()) {
      if (!search.BudgetLeft()) {
        converged = false;
        break;
      }
      if (!direction.empty()) {
        std::vector<double> u = here;
        for (std::size_t d = 0; d < dims; ++d) u[d] = std::clamp(u[d] + direction[d], 0.0, 1.0);
        if (u != here) {
          const Search::Entry& e = search.Evaluate(u, &current);
          if (Search::Better(e, current)) {
            here = u, current = e;
            continue;
          }
        }
        direction.clear();
      }
      std::vector<double> next;
      Search::Entry best = current;
      for (std::size_t d = 0; d < dims && search.BudgetLeft(); ++d) {
        for (double sign : {-1.0, 1.0}) {
          std::vector<double> u = here;
          u[d] = std::clamp(u[d] + sign * step[d], 0.0, 1.0);
          if (u[d] == here[d] || !search.BudgetLeft()) continue;
          const Search::Entry& e = search.Evaluate(u, &best);
          if (Search::Better(e, best)) best = e, next = u;
        }
      }
      if (!next.empty()) {
        direction.resize(dims);
        for (std::size_t d = 0; d < dims; ++d) direction[d] = next[d] - here[d];
        here = next, current = best;
      } else if (search.BudgetLeft()) {
        for (auto& h : step) h /= 2.0;
      }
    }
  }

  ranked = search.Ranked();
  s.candidates = search.candidates();
  s.evaluations = search.evaluations() + baseline_evaluations;
  if (ranked.empty() || !ranked.front().second.point.feasible) {
    s.status = ControllerDesignStatus::kInfeasible;
    s.message = InfeasibleMessage(search, resolved, &s.unmet);
    s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
    return s;
  }
  const auto& [best_u, best] = ranked.front();
  s.design = best.point;
  s.status = converged ? ControllerDesignStatus::kConverged : ControllerDesignStatus::kBudgetExhausted;
  s.message = converged ? fmt::format("steps below {:g} of every range", options.refine_tolerance)
                        : fmt::format("the budget of {} evaluations ended the search", options.max_evaluations);
  for (const auto& loop : loops) s.controllers.push_back(WithDesignValues(loop, s.parameters, s.design.values).controller);
  s.better = std::isnan(s.baseline.objective) || Exceeds(s.design.objective, s.baseline.objective);
  s.certified_better = std::isfinite(s.baseline.upper_bound) ? s.design.objective > s.baseline.upper_bound : false;
  const auto& k = options.constraints;
  for (const auto& r : s.design.per_loop) {
    if (std::isfinite(s.max_tracking_error) && r.tracking_error >= s.max_tracking_error * (1.0 - kActiveRelative))
      s.active_constraints.push_back("max_tracking_error (" + std::filesystem::path(r.loop).filename().string() + ")");
    if (std::isfinite(k.min_phase_margin_deg) && r.phase_margin_deg <= k.min_phase_margin_deg + kActiveRelative * std::max(1.0, std::abs(k.min_phase_margin_deg)))
      s.active_constraints.push_back("min_phase_margin (" + std::filesystem::path(r.loop).filename().string() + ")");
  }
  for (std::size_t d = 0; d < dims; ++d) {
    if (best_u[d] <= kActiveRelative) s.active_constraints.push_back(to_string(s.parameters[d]) + "_lower");
    if (best_u[d] >= 1.0 - kActiveRelative) s.active_constraints.push_back(to_string(s.parameters[d]) + "_upper");
  }
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return s;
}

std::string ControllerDesignSummary::BriefReport() const {
  if (!IsUsable()) return "controller design: infeasible: " + message;
  std::string values;
  for (std::size_t i = 0; i < parameters.size(); ++i) values += fmt::format(" {} = {:.6g}", to_string(parameters[i]), design.values[i]);
  return fmt::format("controller design over {} loops: certified margin {:.4f} (baseline {}{}) at{}; {} evaluations, {} candidates, {:.2f} s, {}",
                     design.per_loop.size(), design.objective, Value(baseline.objective, "{:.4f}"), baseline.feasible ? "" : ", breaks a constraint",
                     values, evaluations, candidates, solve_time_s, to_string(status));
}

std::string ControllerDesignSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  if (!IsUsable()) return out;
  out += fmt::format("  {:<23} {:>14} {:>14}   {}\n", "parameter", "baseline", "design", "range");
  for (std::size_t i = 0; i < parameters.size(); ++i)
    out += fmt::format("  {:<23} {:>14.6g} {:>14.6g}   [{:g}, {:g}]{}\n", to_string(parameters[i]), baseline.values[i], design.values[i],
                       ranges[i].lower, ranges[i].upper, ranges[i].log_scale ? " log" : "");
  auto table = [&out](const char* title, const ControllerDesignPoint& p) {
    out += fmt::format("  {}: objective {}{}\n", title, Value(p.objective, "{:.4f}"), p.feasible ? "" : " (breaks a constraint)");
    out += fmt::format("    {:<38} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}  {}\n", "loop", "certified", "upper", "nominal", "track err", "PM [deg]",
                       "box", "feasible");
    for (const auto& r : p.per_loop) {
      std::string broken;
      for (const auto& v : r.violated) broken += (broken.empty() ? " (" : ", ") + v;
      if (!broken.empty()) broken += ")";
      const std::string box = !r.tracking_box_stable ? "-" : *r.tracking_box_stable ? "stable" : "NOT";
      std::string name = std::filesystem::path(r.loop).filename().string();
      if (name.size() > 38) name = name.substr(0, 35) + "...";
      // A bound over a box that is not proven is marked, as `rths margin` marks it.
      const bool unproven = r.margins_computed && !r.certified && r.margin_method == kCertifiedMethod;
      const std::string at = r.margins_computed && !r.mdof && std::isfinite(r.critical_fn_hz) ? fmt::format(" at fn {:g} Hz", r.critical_fn_hz) : "";
      out += fmt::format("    {:<38} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}  {}{}{}\n", name, Value(r.certified_margin, "{:.4f}") + (unproven ? "?" : ""),
                         Value(r.upper_bound, "{:.4f}"), Value(r.nominal_margin, "{:.4f}"), Value(r.tracking_error), Value(r.phase_margin_deg, "{:.2f}"),
                         box, r.feasible ? "yes" : "no", broken, at);
    }
  };
  table("baseline (the loop files' controller)", baseline);
  table("design", design);
  std::string active;
  for (const auto& a : active_constraints) active += (active.empty() ? "" : ", ") + a;
  out += fmt::format("  {}; active: {}; {}\n", certified_better ? "certified better than the baseline (its lower bound exceeds the baseline's upper bound)"
                                              : better           ? "better than the baseline, but not certified (within the bounds' gap)"
                                                                 : "not better than the baseline",
                     active.empty() ? "none" : active, message);
  return out;
}

}  // namespace rths::design
