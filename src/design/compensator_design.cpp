#include "design/compensator_design.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/check.hpp"
#include "lti/constants.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margin_curve.hpp"

namespace rths::design {

namespace {

using lti::kPi;
// Margins closer than this are equal (margins saturate at 1 and are computed to ~1e-12).
constexpr double kMarginTie = 1e-9;
// A constraint whose value is within this relative distance of its bound is reported active.
constexpr double kActiveRelative = 1e-3;
// Grid of TrackingError.
constexpr int kTrackingGridPoints = 200;
// A compensator counts as stable only with every pole inside |z| < 1 - this: a double pole on the
// circle comes out of the root finder up to ~sqrt(machine epsilon) inside it.
constexpr double kStabilityMargin = 1e-6;

bool Contains(const std::vector<FreeParameter>& v, FreeParameter p) { return std::find(v.begin(), v.end(), p) != v.end(); }

std::string Names(const std::vector<FreeParameter>& v) {
  std::string out;
  for (auto p : v) out += (out.empty() ? "" : ", ") + to_string(p);
  return out.empty() ? "none" : out;
}

// Golden-section maximum of f on [a, b].
template <class F>
double GoldenMax(F f, double a, double b, int iterations, double* arg) {
  const double r = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - r * (b - a), d = a + r * (b - a);
  double fc = f(c), fd = f(d);
  for (int i = 0; i < iterations; ++i) {
    if (fc > fd) {
      b = d, d = c, fd = fc, c = b - r * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + r * (b - a), fd = f(d);
    }
  }
  *arg = fc > fd ? c : d;
  return std::max(fc, fd);
}

// True when sample a is a better design than b: a larger margin, or an equal one with a smaller noise gain.
bool Better(const DesignSample& a, const DesignSample& b) {
  if (!a.feasible || std::isnan(a.margin)) return false;
  if (!b.feasible || std::isnan(b.margin)) return true;
  if (a.margin > b.margin + kMarginTie) return true;
  if (a.margin < b.margin - kMarginTie) return false;
  return a.hf_gain < b.hf_gain;
}

}  // namespace

std::string to_string(DesignFamily family) {
  switch (family) {
    case DesignFamily::kLae: return "lae";
    case DesignFamily::kIc: return "ic";
    case DesignFamily::kPlc: return "plc";
    case DesignFamily::kCustomFamily: return "custom-family";
  }
  return "?";
}

DesignFamily ParseDesignFamily(const std::string& text) {
  if (text == "lae") return DesignFamily::kLae;
  if (text == "ic") return DesignFamily::kIc;
  if (text == "plc") return DesignFamily::kPlc;
  if (text == "custom-family") return DesignFamily::kCustomFamily;
  throw std::invalid_argument("compensator '" + text + "': must be lae, ic, plc or custom-family (nothing to design for none)");
}

std::string to_string(FreeParameter parameter) {
  switch (parameter) {
    case FreeParameter::kLeadTime: return "tau_s";
    case FreeParameter::kBeta: return "beta";
    case FreeParameter::kGamma: return "gamma";
    case FreeParameter::kDelaySteps: return "delay_steps";
    case FreeParameter::kW1: return "w1";
    case FreeParameter::kW2: return "w2";
    case FreeParameter::kAlpha: return "alpha";
    case FreeParameter::kLeadSteps: return "lead_steps";
    case FreeParameter::kCurvature: return "curvature";
  }
  return "?";
}

std::vector<FreeParameter> BaseParameters(DesignFamily family) {
  switch (family) {
    case DesignFamily::kLae: return {FreeParameter::kLeadTime};
    case DesignFamily::kIc: return {FreeParameter::kDelaySteps};
    case DesignFamily::kPlc: return {FreeParameter::kW1, FreeParameter::kW2};
    case DesignFamily::kCustomFamily: return {FreeParameter::kLeadSteps, FreeParameter::kCurvature};
  }
  return {};
}

std::vector<FreeParameter> OptionalParameters(DesignFamily family) {
  switch (family) {
    case DesignFamily::kLae: return {FreeParameter::kBeta, FreeParameter::kGamma};
    case DesignFamily::kPlc: return {FreeParameter::kAlpha};
    default: return {};
  }
}

std::vector<FreeParameter> ParseFreeParameters(const std::string& list, DesignFamily family) {
  std::vector<FreeParameter> out;
  const auto accepted = OptionalParameters(family);
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    const auto it = std::find_if(accepted.begin(), accepted.end(), [&](FreeParameter p) { return to_string(p) == name; });
    if (it == accepted.end())
      throw std::invalid_argument(fmt::format("free parameter '{}' for {}: must be one of {}", name, to_string(family),
                                              accepted.empty() ? std::string("(none: its parameters are always free)") : Names(accepted)));
    if (!Contains(out, *it)) out.push_back(*it);
    start = comma + 1;
  }
  return out;
}

std::string to_string(DesignObjective objective) {
  switch (objective) {
    case DesignObjective::kRobust: return "robust";
    case DesignObjective::kParametric: return "parametric";
    case DesignObjective::kNominal: return "nominal";
  }
  return "?";
}

std::string MarginName(DesignObjective objective) {
  return objective == DesignObjective::kParametric ? "parametric_exact" : to_string(objective);
}

DesignObjective ParseDesignObjective(const std::string& text) {
  if (text == "robust") return DesignObjective::kRobust;
  if (text == "parametric") return DesignObjective::kParametric;
  if (text == "nominal") return DesignObjective::kNominal;
  throw std::invalid_argument("objective '" + text + "': must be robust, parametric or nominal");
}

std::string to_string(DesignStatus status) { return status == DesignStatus::kOk ? "ok" : "infeasible"; }

void DesignOptions::Validate() const {
  for (auto p : extra_free)
    if (!Contains(OptionalParameters(family), p))
      throw std::invalid_argument(fmt::format("DesignOptions::extra_free has {}: {} accepts {}", to_string(p), to_string(family),
                                              Names(OptionalParameters(family))));
  if (delay_steps < 1) throw std::invalid_argument(fmt::format("DesignOptions::delay_steps = {} must be >= 1", delay_steps));
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("DesignOptions::sample_rate_hz = {:g} must be finite and > 0", sample_rate_hz));
  if (!std::isfinite(damping_ratio) || !(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("DesignOptions::damping_ratio = {:g} must be in (0, 1)", damping_ratio));
  const auto& c = constraints;
  if (!std::isinf(c.max_pole_radius) && !(c.max_pole_radius > 0.0 && c.max_pole_radius < 1.0))
    throw std::invalid_argument(fmt::format("max pole radius R = {:g}: must be in (0, 1) (a compensator pole on or outside the unit "
                                            "circle is unstable)", c.max_pole_radius));
  if (std::isnan(c.max_hf_gain) || !(c.max_hf_gain >= 1.0))
    throw std::invalid_argument(fmt::format("max high-frequency gain H = {:g}: must be >= 1 (|C(-1)| >= C(1) = 1 for a compensator "
                                            "with unit DC gain that leads in phase)", c.max_hf_gain));
  if (std::isnan(c.max_tracking_error) || !(c.max_tracking_error > 0.0))
    throw std::invalid_argument(fmt::format("max tracking error E = {:g}: must be > 0", c.max_tracking_error));
  if (!std::isfinite(c.tracking_band_hz) || !(c.tracking_band_hz > 0.0 && c.tracking_band_hz < 0.5 * sample_rate_hz))
    throw std::invalid_argument(fmt::format("tracking band F = {:g} Hz: must be > 0 and below the Nyquist frequency {:g} Hz",
                                            c.tracking_band_hz, 0.5 * sample_rate_hz));
  for (const auto& r : ranges)
    if (!std::isfinite(r.lower) || !std::isfinite(r.upper) || !(r.upper > r.lower))
      throw std::invalid_argument(fmt::format("DesignOptions::ranges: {} in [{:g}, {:g}]: need finite lower < upper",
                                              to_string(r.parameter), r.lower, r.upper));
  if (scan_points_1d < 3 || scan_points_2d < 3 || scan_points_3d < 3)
    throw std::invalid_argument(fmt::format("DesignOptions::scan_points = {}/{}/{}: each must be >= 3", scan_points_1d, scan_points_2d,
                                            scan_points_3d));
  if (refine_starts < 1) throw std::invalid_argument(fmt::format("DesignOptions::refine_starts = {} must be >= 1", refine_starts));
  if (!(refine_tolerance > 0.0 && refine_tolerance < 1.0))
    throw std::invalid_argument(fmt::format("DesignOptions::refine_tolerance = {:g} must be in (0, 1)", refine_tolerance));
  if (!(boundary_tolerance > 0.0 && boundary_tolerance <= refine_tolerance))
    throw std::invalid_argument(fmt::format("DesignOptions::boundary_tolerance = {:g} must be in (0, refine_tolerance]", boundary_tolerance));
  robust.Validate();
  parametric.Validate();
}

ParameterRange DefaultRange(FreeParameter parameter, const DesignOptions& options) {
  for (const auto& r : options.ranges)
    if (r.parameter == parameter) return r;
  const double dt = 1.0 / options.sample_rate_hz;
  const double n = options.delay_steps;
  switch (parameter) {
    case FreeParameter::kLeadTime: return {parameter, dt, 3.0 * n * dt, false};
    case FreeParameter::kBeta: return {parameter, 0.0, 0.5, false};
    case FreeParameter::kGamma: return {parameter, 0.5, 1.0, false};
    case FreeParameter::kDelaySteps: return {parameter, 1.0, 3.0 * n, true};
    case FreeParameter::kW1: return {parameter, 1.0, 12.0, false};
    case FreeParameter::kW2: return {parameter, -12.0, 12.0, false};
    case FreeParameter::kAlpha: return {parameter, 1.0, 3.0 * n, true};
    case FreeParameter::kLeadSteps: return {parameter, 0.5, 3.0 * n, false};
    case FreeParameter::kCurvature: return {parameter, -0.5, 1.5, false};
  }
  return {parameter, 0.0, 1.0, false};
}

compensation::CompensatorOptions CompensatorOptionsAt(const DesignOptions& options, const std::vector<FreeParameter>& parameters,
                                                      const std::vector<double>& values) {
  RTHS_CHECK(parameters.size() == values.size());
  auto value = [&](FreeParameter p, double fallback) {
    for (std::size_t i = 0; i < parameters.size(); ++i)
      if (parameters[i] == p) return values[i];
    return fallback;
  };
  compensation::CompensatorOptions o;
  o.sample_rate_hz = options.sample_rate_hz;
  o.delay_steps = options.delay_steps;
  o.beta = options.beta;
  o.gamma = options.gamma;
  o.w1 = options.w1;
  o.w2 = options.w2;
  switch (options.family) {
    case DesignFamily::kLae:
      o.kind = compensation::CompensatorKind::kLae;
      o.delay_s = value(FreeParameter::kLeadTime, options.delay_steps / options.sample_rate_hz);
      o.beta = value(FreeParameter::kBeta, options.beta);
      o.gamma = value(FreeParameter::kGamma, options.gamma);
      break;
    case DesignFamily::kIc:
      o.kind = compensation::CompensatorKind::kIc;
      o.delay_steps = static_cast<int>(std::lround(value(FreeParameter::kDelaySteps, options.delay_steps)));
      break;
    case DesignFamily::kPlc:
      o.kind = compensation::CompensatorKind::kPlc;
      o.w1 = value(FreeParameter::kW1, options.w1);
      o.w2 = value(FreeParameter::kW2, options.w2);
      o.delay_steps = static_cast<int>(std::lround(value(FreeParameter::kAlpha, options.delay_steps)));
      break;
    case DesignFamily::kCustomFamily: {
      const double lead = value(FreeParameter::kLeadSteps, options.delay_steps);
      const double second_moment = value(FreeParameter::kCurvature, 1.0) * lead * lead;
      const double c2 = 0.5 * (second_moment + lead);
      const double c1 = -2.0 * lead - second_moment;
      const double c0 = 1.0 - c1 - c2;
      o.kind = compensation::CompensatorKind::kCustom;
      o.numerator_z = {c0, c1, c2};
      o.denominator_z = {1.0, 0.0, 0.0};
      break;
    }
  }
  return o;
}

std::vector<double> PaperSetting(const DesignOptions& options, const std::vector<FreeParameter>& parameters) {
  std::vector<double> v;
  for (auto p : parameters) {
    switch (p) {
      case FreeParameter::kLeadTime: v.push_back(options.delay_steps / options.sample_rate_hz); break;
      case FreeParameter::kBeta: v.push_back(options.beta); break;
      case FreeParameter::kGamma: v.push_back(options.gamma); break;
      case FreeParameter::kDelaySteps:
      case FreeParameter::kAlpha:
      case FreeParameter::kLeadSteps: v.push_back(options.delay_steps); break;
      case FreeParameter::kW1: v.push_back(options.w1); break;
      case FreeParameter::kW2: v.push_back(options.w2); break;
      case FreeParameter::kCurvature: v.push_back(1.0); break;
    }
  }
  return v;
}

double PoleRadius(const lti::TransferFunction& discrete) {
  double r = 0.0;
  for (const auto& p : discrete.Poles()) r = std::max(r, std::abs(p));
  return r;
}

double NyquistGain(const lti::TransferFunction& discrete) { return std::abs(discrete(std::complex<double>(-1.0, 0.0))); }

double TrackingError(const lti::TransferFunction& discrete, const model::ServoModel& servo, double band_hz) {
  return TrackingError(discrete, [&servo](double w) { return servo.FrequencyResponse(w); }, band_hz);
}

double TrackingError(const lti::TransferFunction& discrete, const std::function<std::complex<double>(double)>& actuator, double band_hz) {
  RTHS_CHECK(discrete.is_discrete() && band_hz > 0.0);
  auto error = [&](double f_hz) {
    const double w = 2.0 * kPi * f_hz;
    return std::abs(discrete.FrequencyResponse(w) * actuator(w) - 1.0);
  };
  int best = 1;
  double worst = 0.0;
  for (int k = 1; k <= kTrackingGridPoints; ++k) {
    const double e = error(band_hz * k / kTrackingGridPoints);
    if (e > worst) worst = e, best = k;
  }
  const double lo = band_hz * (best - 1) / kTrackingGridPoints;
  const double hi = band_hz * std::min(best + 1, kTrackingGridPoints) / kTrackingGridPoints;
  double arg = 0.0;
  return std::max(worst, GoldenMax(error, std::max(lo, 1e-9 * band_hz), hi, 60, &arg));
}

double MarginOf(const compensation::Compensator& compensator, const model::ServoModel& servo, const model::ParameterBox& box,
                const uncertainty::Weight& weight, double fn_hz, const DesignOptions& options) {
  stability::Eq1MarginCurveOptions m;
  m.natural_frequencies_hz = {fn_hz};
  m.damping_ratio = options.damping_ratio;
  m.compute_robust = options.objective == DesignObjective::kRobust;
  m.compute_parametric = options.objective == DesignObjective::kParametric;
  m.robust = options.robust;
  m.parametric = options.parametric;
  const auto curve = stability::ComputeEq1MarginCurve(servo, options.term, box, weight, compensator.continuous(),
                                                      compensation::to_string(compensator.kind()), m);
  const auto& p = curve.points.front();
  switch (options.objective) {
    case DesignObjective::kRobust: return p.robust->ratio;
    case DesignObjective::kParametric: return p.parametric->ratio;
    case DesignObjective::kNominal: return p.nominal.ratio;
  }
  return 0.0;
}

double MarginOf(const compensation::Compensator& compensator, const model::LoopDescription& loop, const uncertainty::Weight& weight,
                double fn_hz, const DesignOptions& options) {
  stability::MarginOptions m;
  m.natural_frequencies_hz = {fn_hz};
  m.damping_ratio = options.damping_ratio;
  m.compute_robust = options.objective == DesignObjective::kRobust;
  m.compute_parametric = false;
  m.compute_robust_parametric = options.objective == DesignObjective::kParametric;
  m.robust = options.robust;
  const auto curve = stability::ComputeMarginCurve(loop, options.term, weight, compensator.continuous(),
                                                   compensation::to_string(compensator.kind()), m);
  const auto& p = curve.points.front();
  switch (options.objective) {
    case DesignObjective::kRobust: return p.robust->ratio;
    // Outside the Eq. 1 family the margin over the box is its certified lower bound; a bound that
    // is not proven counts as 0 (never a margin that may be false).
    case DesignObjective::kParametric:
      if (!p.robust_parametric) throw std::invalid_argument(loop.source + ": the parametric objective needs an uncertain box");
      return stability::IsCertified(*p.robust_parametric) ? p.robust_parametric->lower_bound : 0.0;
    case DesignObjective::kNominal: return p.nominal.scale;
  }
  return 0.0;
}

namespace {

// What a design evaluates a compensator against: the objective's margin of the compensated loop
// and the actuator's frequency response G(jw) e^{-jw tau} (the tracking constraint).
struct DesignPlant {
  std::function<double(const compensation::Compensator&, const DesignOptions&)> margin;
  std::function<std::complex<double>(double)> actuator;
  std::string margin_method;
};

DesignSummary Design(const DesignPlant& plant, const uncertainty::Weight& weight, double fn_hz, const DesignOptions& options);

// Evaluates candidate designs (constraints first, the margin only of feasible ones), counting.
class Evaluator {
 public:
  Evaluator(const DesignPlant& plant, const DesignOptions& options, std::vector<FreeParameter> parameters)
      : plant_(plant), options_(options), parameters_(std::move(parameters)) {}

  // The constraints of a candidate, without its margin.
  DesignSample Constraints(const std::vector<double>& values) {
    ++candidates_;
    DesignSample s;
    s.values = values;
    compensation::CompensatorOptions o = CompensatorOptionsAt(options_, parameters_, values);
    o.allow_unstable = true;
    Fill(compensation::MakeCompensator(o, compensation::CompensatorDetail::kTransferFunctions), &s);
    return s;
  }

  DesignSample Evaluate(const std::vector<double>& values, bool margin_even_if_infeasible = false) {
    const auto key = values;
    if (auto it = cache_.find(key); it != cache_.end() && (!margin_even_if_infeasible || !std::isnan(it->second.margin) || !it->second.stable))
      return it->second;
    ++candidates_;
    DesignSample s;
    s.values = values;
    compensation::CompensatorOptions o = CompensatorOptionsAt(options_, parameters_, values);
    o.allow_unstable = true;
    const compensation::Compensator c = compensation::MakeCompensator(o, compensation::CompensatorDetail::kTransferFunctions);
    Fill(c, &s);
    if (s.stable && (s.feasible || margin_even_if_infeasible)) {
      ++evaluations_;
      s.margin = plant_.margin(c, options_);
    }
    cache_[key] = s;
    return s;
  }
  int candidates() const { return candidates_; }
  int evaluations() const { return evaluations_; }

 private:
  void Fill(const compensation::Compensator& c, DesignSample* s) const {
    const auto& k = options_.constraints;
    s->pole_radius = PoleRadius(c.discrete());
    s->hf_gain = NyquistGain(c.discrete());
    s->tracking_error = std::isinf(k.max_tracking_error) ? std::numeric_limits<double>::quiet_NaN()
                                                         : TrackingError(c.discrete(), plant_.actuator, k.tracking_band_hz);
    s->stable = c.is_stable() && s->pole_radius < 1.0 - kStabilityMargin;
    s->feasible = s->stable && s->pole_radius <= k.max_pole_radius && s->hf_gain <= k.max_hf_gain &&
                  !(s->tracking_error > k.max_tracking_error);
  }

  const DesignPlant& plant_;
  const DesignOptions& options_;
  std::vector<FreeParameter> parameters_;
  std::map<std::vector<double>, DesignSample> cache_;
  int candidates_ = 0, evaluations_ = 0;
};

// Scan values of one range.
std::vector<double> ScanValues(const ParameterRange& r, int points) {
  std::vector<double> v;
  if (r.integer) {
    const long lo = std::lround(std::ceil(r.lower)), hi = std::lround(std::floor(r.upper));
    if (hi - lo + 1 <= points) {
      for (long i = lo; i <= hi; ++i) v.push_back(static_cast<double>(i));
      return v;
    }
    for (int i = 0; i < points; ++i) {
      const double x = std::round(lo + (hi - lo) * static_cast<double>(i) / (points - 1));
      if (v.empty() || x != v.back()) v.push_back(x);
    }
    return v;
  }
  for (int i = 0; i < points; ++i) v.push_back(r.lower + (r.upper - r.lower) * static_cast<double>(i) / (points - 1));
  return v;
}

// Why no scanned design is feasible: the constraints that no scanned stable design meets alone,
// or, when each can be met alone, their combination.
std::string InfeasibleMessage(const std::vector<DesignSample>& scan, const DesignOptions& options, const std::string& parameters,
                              std::vector<std::string>* unmet) {
  const auto& k = options.constraints;
  bool any_stable = false;
  double min_radius = INFINITY, min_gain = INFINITY, min_error = INFINITY;
  for (const auto& s : scan) {
    if (!s.stable) continue;
    any_stable = true;
    min_radius = std::min(min_radius, s.pole_radius);
    min_gain = std::min(min_gain, s.hf_gain);
    if (!std::isnan(s.tracking_error)) min_error = std::min(min_error, s.tracking_error);
  }
  const std::string where = fmt::format("{} design over the scanned range of {}", to_string(options.family), parameters);
  if (!any_stable) return fmt::format("no stable {} (every compensator pole inside the unit circle)", where);
  std::vector<std::string> alone;
  if (min_radius > k.max_pole_radius) unmet->push_back("max_pole_radius");
  if (min_gain > k.max_hf_gain) unmet->push_back("max_hf_gain");
  if (min_error > k.max_tracking_error) unmet->push_back("max_tracking_error");
  if (min_radius > k.max_pole_radius)
    alone.push_back(fmt::format("max pole radius R = {:g} cannot be met (smallest pole radius {:.4g})", k.max_pole_radius, min_radius));
  if (min_gain > k.max_hf_gain)
    alone.push_back(fmt::format("max high-frequency gain H = {:g} cannot be met (smallest |C(-1)| {:.4g})", k.max_hf_gain, min_gain));
  if (min_error > k.max_tracking_error)
    alone.push_back(fmt::format("max tracking error E = {:g} over 0-{:g} Hz cannot be met (smallest {:.4g})", k.max_tracking_error,
                                k.tracking_band_hz, min_error));
  if (!alone.empty()) {
    std::string out;
    for (const auto& a : alone) out += (out.empty() ? "" : "; ") + a;
    return out + ": no " + where;
  }
  std::vector<std::string> imposed;
  if (!std::isinf(k.max_pole_radius)) imposed.push_back(fmt::format("R = {:g}", k.max_pole_radius)), unmet->push_back("max_pole_radius");
  if (!std::isinf(k.max_hf_gain)) imposed.push_back(fmt::format("H = {:g}", k.max_hf_gain)), unmet->push_back("max_hf_gain");
  if (!std::isinf(k.max_tracking_error))
    imposed.push_back(fmt::format("E = {:g}", k.max_tracking_error)), unmet->push_back("max_tracking_error");
  std::string list;
  for (const auto& a : imposed) list += (list.empty() ? "" : ", ") + a;
  return fmt::format("the constraints {} cannot be met together (each can alone): no {}", list, where);
}

}  // namespace

namespace {

DesignSummary Design(const DesignPlant& plant, const uncertainty::Weight& weight, double fn_hz, const DesignOptions& options) {
  options.Validate();
  if (!std::isfinite(fn_hz) || !(fn_hz > 0.0))
    throw std::invalid_argument(fmt::format("natural frequency fn = {:g} Hz: must be finite and > 0", fn_hz));
  const auto start = std::chrono::steady_clock::now();
  DesignSummary s;
  s.family = options.family;
  s.objective = options.objective;
  s.fn_hz = fn_hz;
  s.weight = weight.name();
  s.margin_method = plant.margin_method;
  s.parameters = BaseParameters(options.family);
  for (auto p : OptionalParameters(options.family))
    if (Contains(options.extra_free, p)) s.parameters.push_back(p);
  for (auto p : s.parameters) s.ranges.push_back(DefaultRange(p, options));
  const std::size_t dims = s.parameters.size();
  RTHS_CHECK(dims >= 1 && dims <= 3);
  const int points = dims == 1 ? options.scan_points_1d : dims == 2 ? options.scan_points_2d : options.scan_points_3d;
  Evaluator evaluator(plant, options, s.parameters);

  // The coarse scan: every combination of the scan values.
  std::vector<std::vector<double>> axes;
  for (const auto& r : s.ranges) axes.push_back(ScanValues(r, points));
  std::vector<std::size_t> index(dims, 0);
  while (true) {
    std::vector<double> v(dims);
    for (std::size_t d = 0; d < dims; ++d) v[d] = axes[d][index[d]];
    s.scan.push_back(evaluator.Evaluate(v, options.evaluate_infeasible));
    std::size_t d = 0;
    while (d < dims && ++index[d] == axes[d].size()) index[d++] = 0;
    if (d == dims) break;
  }
  std::vector<DesignSample> ranked;
  for (const auto& x : s.scan)
    if (x.feasible) ranked.push_back(x);
  std::stable_sort(ranked.begin(), ranked.end(), Better);

  // The paper setting, through the same path as the design.
  {
    const auto v = PaperSetting(options, s.parameters);
    s.paper_compensator = CompensatorOptionsAt(options, s.parameters, v);
    s.paper_compensator.allow_unstable = true;
    const auto c = compensation::MakeCompensator(s.paper_compensator);
    s.paper.values = v;
    s.paper.pole_radius = PoleRadius(c.discrete());
    s.paper.hf_gain = NyquistGain(c.discrete());
    s.paper.tracking_error = TrackingError(c.discrete(), plant.actuator, options.constraints.tracking_band_hz);
    s.paper.stable = c.is_stable() && s.paper.pole_radius < 1.0 - kStabilityMargin;
    const auto& k = options.constraints;
    s.paper.feasible = s.paper.stable && s.paper.pole_radius <= k.max_pole_radius && s.paper.hf_gain <= k.max_hf_gain &&
                       !(s.paper.tracking_error > k.max_tracking_error);
    if (s.paper.stable) s.paper.margin = plant.margin(c, options);
  }

  if (ranked.empty()) {
    s.status = DesignStatus::kInfeasible;
    s.message = InfeasibleMessage(s.scan, options, Names(s.parameters), &s.unmet);
    s.candidates = evaluator.candidates();
    s.evaluations = evaluator.evaluations();
    s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return s;
  }

  // Pattern search from the best scan points and from the paper setting when it is feasible
  // (with three parameters the scan is coarse, and the paper setting often lies in the basin
  // of the best design): try +/- one step along each parameter, move to the best improvement,
  // halve the steps when none improves.
  DesignSample best = ranked.front();
  std::vector<DesignSample> starts(ranked.begin(), ranked.begin() + std::min<std::size_t>(options.refine_starts, ranked.size()));
  bool paper_in_range = true;
  for (std::size_t d = 0; d < dims; ++d)
    paper_in_range = paper_in_range && s.paper.values[d] >= s.ranges[d].lower && s.paper.values[d] <= s.ranges[d].upper;
  if (paper_in_range) {
    const DesignSample paper = evaluator.Evaluate(s.paper.values);
    if (paper.feasible) starts.push_back(paper);
  }
  // With extra free parameters, the design over the base parameters alone (the extra ones at
  // their fixed values) is a start too: the search only accepts improvements, so the larger
  // design is never worse than the smaller one.
  int sub_candidates = 0, sub_evaluations = 0;
  if (!options.extra_free.empty()) {
    DesignOptions base = options;
    base.extra_free.clear();
    base.evaluate_infeasible = false;
    const DesignSummary sub = Design(plant, weight, fn_hz, base);
    sub_candidates = sub.candidates;
    sub_evaluations = sub.evaluations;
    if (sub.status == DesignStatus::kOk) {
      std::vector<double> v = s.paper.values;
      for (std::size_t d = 0; d < dims; ++d)
        for (std::size_t e = 0; e < sub.parameters.size(); ++e)
          if (sub.parameters[e] == s.parameters[d]) v[d] = sub.best.values[e];
      const DesignSample embedded = evaluator.Evaluate(v);
      if (embedded.feasible) starts.push_back(embedded);
    }
  }
  for (const DesignSample& start_point : starts) {
    DesignSample here = start_point;
    std::vector<double> step(dims);
    for (std::size_t d = 0; d < dims; ++d)
      step[d] = axes[d].size() > 1 ? std::abs(axes[d][1] - axes[d][0]) : 0.5 * (s.ranges[d].upper - s.ranges[d].lower);
    auto small = [&] {
      for (std::size_t d = 0; d < dims; ++d) {
        const auto& r = s.ranges[d];
        if (r.integer ? step[d] >= 1.0 : step[d] > options.refine_tolerance * (r.upper - r.lower)) return false;
      }
      return true;
    };
    int guard = 0;
    // The last infeasible neighbour along each real parameter, for the boundary bisection.
    std::vector<std::vector<double>> blocked(dims);
    while (!small() && ++guard < 400) {
      DesignSample next = here;
      for (std::size_t d = 0; d < dims; ++d) {
        const auto& r = s.ranges[d];
        if (r.integer && step[d] < 1.0) continue;
        for (double sign : {-1.0, 1.0}) {
          std::vector<double> v = here.values;
          v[d] = std::clamp(v[d] + sign * step[d], r.lower, r.upper);
          if (r.integer) v[d] = std::round(v[d]);
          if (v[d] == here.values[d]) continue;
          const DesignSample trial = evaluator.Evaluate(v);
          if (!trial.feasible && !r.integer) blocked[d] = v;
          if (Better(trial, next)) next = trial;
        }
      }
      // Along a constraint that cuts the axes obliquely no axis step improves: then the
      // diagonal steps (every combination of -1, 0, +1 steps with two or more non-zero) slide along it.
      const bool hit = std::any_of(blocked.begin(), blocked.end(), [](const auto& b) { return !b.empty(); });
      if (!Better(next, here) && hit && dims >= 2) {
        std::vector<int> u(dims, -1);
        while (true) {
          if (std::count_if(u.begin(), u.end(), [](int x) { return x != 0; }) >= 2) {
            std::vector<double> v = here.values;
            for (std::size_t d = 0; d < dims; ++d) {
              const auto& r = s.ranges[d];
              if (r.integer && step[d] < 1.0) continue;
              v[d] = std::clamp(v[d] + u[d] * step[d], r.lower, r.upper);
              if (r.integer) v[d] = std::round(v[d]);
            }
            if (v != here.values) {
              const DesignSample trial = evaluator.Evaluate(v);
              if (Better(trial, next)) next = trial;
            }
          }
          std::size_t d = 0;
          while (d < dims && ++u[d] == 2) u[d++] = -1;
          if (d == dims) break;
        }
      }
      if (Better(next, here)) {
        here = next;
        for (auto& b : blocked) b.clear();
      } else {
        for (std::size_t d = 0; d < dims; ++d) step[d] = s.ranges[d].integer ? (step[d] >= 2.0 ? std::floor(step[d] / 2.0) : 0.5) : step[d] / 2.0;
      }
    }
    // A constraint that stopped the search: bisect between the design and its infeasible
    // neighbour on the constraints alone, then take the boundary point if its margin is better.
    for (std::size_t d = 0; d < dims; ++d) {
      if (blocked[d].empty()) continue;
      std::vector<double> inside = here.values, outside = blocked[d];
      const double tol = options.boundary_tolerance * (s.ranges[d].upper - s.ranges[d].lower);
      while (std::abs(outside[d] - inside[d]) > tol) {
        std::vector<double> mid = inside;
        mid[d] = 0.5 * (inside[d] + outside[d]);
        (evaluator.Constraints(mid).feasible ? inside : outside) = mid;
      }
      if (inside != here.values) {
        const DesignSample edge = evaluator.Evaluate(inside);
        if (Better(edge, here)) here = edge;
      }
    }
    if (Better(here, best)) best = here;
  }

  // The design, recomputed through the path of `rths margin`.
  s.compensator = CompensatorOptionsAt(options, s.parameters, best.values);
  const auto c = compensation::MakeCompensator(s.compensator);
  s.discrete = c.discrete();
  s.best = best;
  s.best.pole_radius = PoleRadius(s.discrete);
  s.best.hf_gain = NyquistGain(s.discrete);
  s.best.tracking_error = TrackingError(s.discrete, plant.actuator, options.constraints.tracking_band_hz);
  s.best.margin = plant.margin(c, options);
  const auto& k = options.constraints;
  auto near = [](double value, double bound) { return std::isfinite(bound) && value >= bound * (1.0 - kActiveRelative); };
  if (near(s.best.pole_radius, k.max_pole_radius)) s.active_constraints.push_back("max_pole_radius");
  if (near(s.best.hf_gain, k.max_hf_gain)) s.active_constraints.push_back("max_hf_gain");
  if (near(s.best.tracking_error, k.max_tracking_error)) s.active_constraints.push_back("max_tracking_error");
  for (std::size_t d = 0; d < dims; ++d) {
    const auto& r = s.ranges[d];
    const double tol = r.integer ? 0.0 : kActiveRelative * (r.upper - r.lower);
    if (best.values[d] <= r.lower + tol) s.active_constraints.push_back(to_string(r.parameter) + "_lower");
    if (best.values[d] >= r.upper - tol) s.active_constraints.push_back(to_string(r.parameter) + "_upper");
  }
  s.candidates = evaluator.candidates() + sub_candidates;
  s.evaluations = evaluator.evaluations() + sub_evaluations;
  s.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace

DesignSummary DesignCompensator(const model::ServoModel& servo, const model::ParameterBox& box, const uncertainty::Weight& weight,
                                double fn_hz, const DesignOptions& options) {
  const DesignPlant plant{[&](const compensation::Compensator& c, const DesignOptions& o) { return MarginOf(c, servo, box, weight, fn_hz, o); },
                          [&servo](double w) { return servo.FrequencyResponse(w); },
                          options.objective == DesignObjective::kParametric ? "exact margin over the Eq. 13 box (Edge Theorem)"
                                                                            : MarginName(options.objective) + " margin"};
  return Design(plant, weight, fn_hz, options);
}

DesignSummary DesignCompensator(const model::LoopDescription& loop, const uncertainty::Weight& weight, double fn_hz, const DesignOptions& options) {
  if (loop.is_mdof()) throw std::invalid_argument(loop.source + ": compensator design is for SDOF loops (a specimen term at a natural frequency)");
  // The engine choice: on the Eq. 1 family over its Eq. 13 box the Eq. 1 engine is the fast path
  // (the same numbers; the parametric objective is the Edge Theorem's exact margin there).
  const stability::EngineChoice engine = stability::ChooseEngine(loop);
  if (engine.eq1()) return DesignCompensator(engine.eq1_box->nominal(), *engine.eq1_box, weight, fn_hz, options);
  if (options.objective == DesignObjective::kParametric && loop.Box().size() == 0)
    throw std::invalid_argument(loop.source + ": --objective parametric needs an uncertain box (parameters with a range or sigma)");
  const lti::TransferFunction g = loop.ActuatorAt();
  const double tau = loop.actuator.delay_s;
  const DesignPlant plant{
      [&](const compensation::Compensator& c, const DesignOptions& o) { return MarginOf(c, loop, weight, fn_hz, o); },
      [g, tau](double w) { return g.FrequencyResponse(w) * std::polar(1.0, -w * tau); },
      options.objective == DesignObjective::kParametric ? "certified lower bound over the loop's box (branch and bound)"
                                                        : MarginName(options.objective) + " margin"};
  return Design(plant, weight, fn_hz, options);
}

std::string DesignSummary::BriefReport() const {
  if (status != DesignStatus::kOk)
    return fmt::format("{} at fn = {:g} Hz: infeasible: {}", to_string(family), fn_hz, message);
  std::string values;
  for (std::size_t i = 0; i < parameters.size(); ++i) values += fmt::format(" {} = {:.6g}", to_string(parameters[i]), best.values[i]);
  return fmt::format("{} at fn = {:g} Hz: {} margin {:.4f} (paper setting {:.4f}) at{}; {} margins in {:.2f} s", to_string(family), fn_hz,
                     MarginName(objective), best.margin, paper.margin, values, evaluations, solve_time_s);
}

std::string DesignSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  if (status != DesignStatus::kOk) return out;
  std::string active;
  for (const auto& a : active_constraints) active += (active.empty() ? "" : ", ") + a;
  auto error = [](double e) { return std::isnan(e) ? std::string("-") : fmt::format("{:.4g}", e); };
  out += fmt::format("  design: pole radius {:.4g}, |C(-1)| {:.4g}, tracking error {}; active: {}\n", best.pole_radius, best.hf_gain,
                     error(best.tracking_error), active.empty() ? "none" : active);
  out += fmt::format("  paper setting: margin {:.4f}, pole radius {:.4g}, |C(-1)| {:.4g}, tracking error {}{}\n", paper.margin,
                     paper.pole_radius, paper.hf_gain, error(paper.tracking_error), paper.feasible ? "" : " (breaks a constraint)");
  return out;
}

}  // namespace rths::design
