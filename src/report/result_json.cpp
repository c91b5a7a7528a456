#include "report/result_json.hpp"

#include <cmath>

#include <fmt/format.h>

#include "stability/sampled_data_scale_margin.hpp"
#include "stability/margin_curve.hpp"

namespace rths::report {

namespace {
std::string ScaleMarginMessage(const stability::ScaleMargin& m) {
  if (!m.message.empty()) return m.message;
  switch (m.status) {
    case stability::MarginStatus::kNonFinite: return "a non-finite value in the loop: nothing is proven (margin 0)";
    case stability::MarginStatus::kUnstableAtZero: return "the loop is unstable without the specimen: margin 0";
    case stability::MarginStatus::kFallbackBisection:
      return "the exact crossing disagreed with Routh's test; the margin was found by bisection on Routh's test";
    case stability::MarginStatus::kOk: break;
  }
  return m.limited ? fmt::format("the nominal loop first loses stability at this ratio ({})", m.method)
                   : fmt::format("no ratio up to {:g} destabilises the nominal loop ({})", m.scale, m.method);
}

}  // namespace

nlohmann::json JsonNumber(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json ScaleMarginJson(const stability::ScaleMargin& m) {
  return {{"ratio", m.scale},
          {"crossing_frequency_hz", JsonNumber(m.crossing_frequency_hz)},
          {"limited", m.limited},
          {"status", stability::to_string(m.status)},
          {"message", ScaleMarginMessage(m)},
          {"method", m.method}};
}

nlohmann::json VertexBoundJson(const stability::VertexMargin& v) {
  nlohmann::json worst = nlohmann::json::object();
  for (const auto& [k, x] : v.worst_parameters) worst[k] = x;
  return {{"ratio", v.scale},
          {"crossing_frequency_hz", JsonNumber(v.crossing_frequency_hz)},
          {"worst_parameters", v.limited ? worst : nlohmann::json(nullptr)},
          {"vertices", v.vertices},
          {"certified", false},
          {"status", "upper_bound"},
          {"message", "the smallest margin over the corners of the box: an upper bound of the margin over the box, not certified"},
          {"method", v.method}};
}

// The Edge Theorem's exact margin over the Eq. 1 family's coefficient box.
nlohmann::json ExactBoxMarginJson(const stability::ParametricMargin& p) {
  const auto& a = p.destabilising;
  const bool none = stability::NothingFails(p.ratio);
  return {{"ratio", p.ratio},
          {"crossing_frequency_hz", none ? nlohmann::json(nullptr) : JsonNumber(p.crossing_frequency_hz)},
          {"worst_parameters", none ? nlohmann::json(nullptr) : nlohmann::json({{"a3", a[0]}, {"a2", a[1]}, {"a1", a[2]}, {"a0", a[3]}})},
          {"vertex", !none && p.vertex >= 0 ? nlohmann::json(p.vertex) : nlohmann::json(nullptr)},
          {"margins_evaluated", p.margins_evaluated},
          {"certified", p.certified},
          {"status", p.certified ? "exact" : "not_proven"},
          {"message", p.certificate},
          {"method", "Edge Theorem over the Eq. 13 coefficient box"}};
}

nlohmann::json RobustMarginJson(const stability::RobustMargin& r, bool covers_box) {
  // A margin of 1 means nothing in [0, 1] fails: there is no critical frequency to report.
  const nlohmann::json critical = stability::NothingFails(r.ratio) ? nlohmann::json(nullptr) : JsonNumber(r.critical_frequency_hz);
  return {{"ratio", r.ratio},
          {"weight", r.weight},
          {"critical_frequency_hz", critical},
          {"status", stability::to_string(r.status)},
          {"message", covers_box ? "robust margin of Eq. 8 for a weight that covers the box"
                                 : "robust margin of Eq. 8 for a weight NOT proven to cover the box: not a guarantee over the box"}};
}

nlohmann::json LoopJson(const model::LoopDescription& loop) {
  nlohmann::json params = nlohmann::json::object();
  for (const auto& p : loop.parameters) {
    nlohmann::json q = {{"nominal", p.nominal}};
    if (std::isfinite(p.sigma)) q["sigma"] = p.sigma;
    if (std::isfinite(p.lower)) q["range"] = {p.lower, p.upper};
    params[p.name] = q;
  }
  const auto g = loop.ActuatorAt();
  return {{"source", loop.source},
          {"actuator_form", model::to_string(loop.actuator.form)},
          {"actuator", {{"num", g.num().Descending()}, {"den", g.den().Descending()}}},
          {"delay_s", loop.actuator.delay_s},
          {"delay_formula", loop.actuator.delay_formula.empty() ? nlohmann::json(nullptr) : nlohmann::json(loop.actuator.delay_formula)},
          {"parameters", params},
          {"relative_uncertainty", loop.UncertainParameters().empty() ? nlohmann::json(loop.relative_uncertainty) : nlohmann::json(nullptr)},
          {"damping_ratio", loop.damping_ratio ? nlohmann::json(*loop.damping_ratio) : nlohmann::json(nullptr)},
          {"mdof", loop.is_mdof()},
          {"sampled_data", {{"computation_delay_steps", loop.sampled_data.computation_delay_steps},
                            {"specimen_force", loop.sampled_data.specimen_force}}},
          {"controller", ControllerJson(loop)},
          {"instrumentation", InstrumentationJson(loop.instrumentation)}};
}

nlohmann::json ControllerJson(const model::LoopDescription& loop) {
  const model::ControllerDescription& c = loop.controller;
  if (!c.present()) return nullptr;
  const auto block = [&c](const std::optional<model::ControllerBlock>& b) -> nlohmann::json {
    if (!b) return nullptr;
    nlohmann::json j = {{"kind", b->kind}};
    if (b->kind == "pi" || b->kind == "pid") {
      j["kp"] = b->kp;
      j["ki"] = b->ki;
      if (b->kind == "pid") {
        j["kd"] = b->kd;
        j["tf"] = b->tf;
      }
    } else if (b->kind == "lead") {
      j["gain"] = b->gain;
      j["zero"] = b->zero;
      j["pole"] = b->pole;
    } else {
      j["numerator"] = b->numerator;
      j["denominator"] = b->denominator;
      j["variable"] = b->variable;
    }
    const lti::TransferFunction s = c.Continuous(b), z = c.Discrete(b);
    j["continuous"] = {{"num", s.num().Descending()}, {"den", s.den().Descending()}};
    j["discrete"] = {{"num", z.num().Descending()}, {"den", z.den().Descending()}};
    return j;
  };
  const lti::TransferFunction g = loop.PlantAt();
  return {{"sample_rate_hz", c.sample_rate_hz},
          {"discretisation", c.discretisation},
          {"feedback", block(c.feedback)},
          {"feedforward", block(c.feedforward)},
          {"plant", {{"num", g.num().Descending()}, {"den", g.den().Descending()}}},
          {"transfer_system", "C_ff C_fb G / (1 + C_fb G): loop.actuator is this closed tracking loop (continuous controllers)"}};
}

nlohmann::json InstrumentationJson(const model::InstrumentationDescription& i) {
  if (!i.present) return nullptr;
  const auto opt = [](const std::optional<double>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); };
  return {{"displacement_noise_power", opt(i.displacement_noise_power)},
          {"displacement_noise_rms", opt(i.displacement_noise_rms)},
          {"force_noise_power", opt(i.force_noise_power)},
          {"force_noise_rms", opt(i.force_noise_rms)},
          {"converter_range", opt(i.converter_range)},
          {"converter_resolution", JsonNumber(i.Resolution() > 0.0 ? i.Resolution() : std::nan(""))},
          {"converter_bits", i.converter_bits ? nlohmann::json(*i.converter_bits) : nlohmann::json(nullptr)},
          {"force_capacity_n", opt(i.force_capacity_n)},
          {"noise_seed", i.noise_seed}};
}

nlohmann::json AllMarginsJson(const stability::AllMargins& m) {
  nlohmann::json crossovers = nlohmann::json::array(), phase = nlohmann::json::array();
  for (const auto& c : m.crossovers)
    crossovers.push_back({{"frequency_hz", c.frequency_hz}, {"phase_margin_deg", c.phase_margin_deg}, {"delay_margin_s", JsonNumber(c.delay_margin_s)}});
  for (const auto& c : m.phase_crossovers) phase.push_back({{"frequency_hz", c.frequency_hz}, {"gain_margin", JsonNumber(c.gain_margin)}});
  nlohmann::json j = {{"crossovers", crossovers},
                      {"phase_crossovers", phase},
                      {"gain_margin", JsonNumber(m.gain_margin)},
                      {"gm_frequency_hz", JsonNumber(m.gm_frequency_hz)},
                      {"phase_margin_deg", JsonNumber(m.phase_margin_deg)},
                      {"pm_frequency_hz", JsonNumber(m.pm_frequency_hz)},
                      {"delay_margin_s", JsonNumber(m.delay_margin_s)},
                      {"dm_frequency_hz", JsonNumber(m.dm_frequency_hz)},
                      {"stable", m.stable},
                      {"method", m.method}};
  if (m.sample_time_s > 0.0) {
    j["sample_time_s"] = m.sample_time_s;
    j["delay_margin_samples"] = JsonNumber(m.delay_margin_s / m.sample_time_s);
  }
  return j;
}

nlohmann::json TrackingMarginsJson(const std::optional<stability::TrackingMargins>& t) {
  if (!t) return nullptr;
  nlohmann::json box = {{"checked", t->box.checked}, {"certified_stable", t->box.certified_stable}};
  if (t->box.checked) {
    box["bound"] = RobustBoundJson(t->box.bound);
    box["message"] = t->box.certified_stable ? "the closed tracking loop is stable for every plant of the parameter box (certified)"
                                             : "not proven stable for every plant of the box: " + t->box.bound.message;
  } else {
    box["message"] = "nothing is uncertain: only the nominal plant";
  }
  return {{"continuous", AllMarginsJson(t->continuous)}, {"discrete", AllMarginsJson(t->discrete)}, {"over_box", box}};
}

nlohmann::json RobustBoundJson(const stability::RobustBoundSummary& r) {
  nlohmann::json worst = nlohmann::json::object();
  for (const auto& [k, x] : r.worst_parameters) worst[k] = x;
  return {{"lower_bound", r.lower_bound},
          {"upper_bound", JsonNumber(r.upper_bound)},
          {"gap", JsonNumber(r.gap)},
          {"relative_gap", JsonNumber(r.relative_gap)},
          {"limited", r.limited},
          {"worst_parameters", worst},
          {"crossing_frequency_hz", JsonNumber(r.crossing_frequency_hz)},
          {"method", r.method},
          {"certified", stability::IsCertified(r)},
          {"status", stability::to_string(r.status)},
          {"message", r.message},
          {"boxes", r.boxes},
          {"plants_evaluated", r.plants_evaluated}};
}

nlohmann::json CompensatorJson(const compensation::Compensator& c) {
  const auto& o = c.options();
  return {{"kind", compensation::to_string(c.kind())},
          {"inputs",
           {{"sample_rate_hz", o.sample_rate_hz},
            {"delay_steps", o.DelaySteps()},
            {"delay_s", o.DelayS()},
            {"beta", o.beta},
            {"gamma", o.gamma},
            {"w1", o.w1},
            {"w2", o.w2},
            {"allow_unstable", o.allow_unstable}}},
          {"discrete", {{"num", c.discrete().num().Descending()}, {"den", c.discrete().den().Descending()}}},
          {"continuous_tustin", {{"num", c.continuous().num().Descending()}, {"den", c.continuous().den().Descending()}}},
          {"dc_gain", c.dc_gain()},
          {"agreement_limit_hz", c.agreement_limit_hz()},
          {"latex", c.latex()}};
}

namespace {

// The delay estimate a compensator was built for, one schema wherever it is written; null when
// the delay was given.
nlohmann::json DelayEstimateJson(const compensation::CompensatorChoice& choice) {
  const auto& e = choice.estimate;
  if (!e) return nullptr;
  return {{"delay_s", e->delay_s}, {"delay_steps", e->delay_steps}, {"steps_exact", e->steps_exact}, {"rule", e->rule}};
}

}  // namespace

nlohmann::json ChosenCompensatorJson(const compensation::CompensatorChoice& choice, const compensation::Compensator& compensator) {
  nlohmann::json out = CompensatorJson(compensator);
  if (choice.estimate) out["inputs"]["delay_estimate"] = DelayEstimateJson(choice);
  out["inputs"]["delay_source"] = compensation::to_string(choice.source);
  return out;
}

nlohmann::json LoopCompensatorJson(const compensation::LoopCompensator& built) {
  if (!built.compensated()) return nullptr;
  nlohmann::json j = CompensatorJson(built.compensator);
  j["stable"] = built.compensator.is_stable();
  j["delay_estimate"] = DelayEstimateJson(built.choice);
  j["delay_source"] = compensation::to_string(built.choice.source);
  return j;
}

nlohmann::json EngineJson(const stability::EngineChoice& engine) {
  return {{"eq1_family", engine.eq1()}, {"why_not_eq1", engine.why_not_eq1}};
}

nlohmann::json MarginPointJson(const stability::MarginPoint& p, bool weight_covers_box) {
  nlohmann::json q = {{"fn_hz", p.fn_hz}, {"nominal", ScaleMarginJson(p.nominal)}};
  q["robust"] = p.robust ? RobustMarginJson(*p.robust, weight_covers_box) : nlohmann::json(nullptr);
  q["critical_frequency_hz"] =
      p.robust && !stability::NothingFails(p.robust->ratio) ? JsonNumber(p.robust->critical_frequency_hz) : nlohmann::json(nullptr);
  q["parametric_exact"] = p.parametric_exact ? ExactBoxMarginJson(*p.parametric_exact) : nlohmann::json(nullptr);
  q["vertex_bound"] = p.vertex_bound ? VertexBoundJson(*p.vertex_bound) : nlohmann::json(nullptr);
  q["robust_parametric"] = p.robust_parametric ? RobustBoundJson(*p.robust_parametric) : nlohmann::json(nullptr);
  return q;
}

nlohmann::json MarginCurveJson(const stability::MarginCurve& c, double damping_ratio) {
  nlohmann::json curve = {{"term", model::to_string(c.term)},
                          {"weight", c.weight},
                          {"weight_covers_box", c.weight_covers_box},
                          {"weight_coverage", c.weight_coverage},
                          {"compensator", c.compensator},
                          {"delay_s", c.delay_s},
                          {"damping_ratio", damping_ratio},
                          {"solve_time_s", c.solve_time_s}};
  curve["points"] = nlohmann::json::array();
  for (const auto& p : c.points) curve["points"].push_back(MarginPointJson(p, c.weight_covers_box));
  return curve;
}

nlohmann::json MdofLoopJson(const stability::MdofLoopSummary& s, double scale_searched_to) {
  nlohmann::json out;
  out["stable"] = s.stable;
  out["specimen_scale_margin"] = s.specimen_scale.limited ? nlohmann::json(s.specimen_scale.scale) : nlohmann::json(nullptr);
  out["specimen_scale_crossing_frequency_hz"] = JsonNumber(s.specimen_scale.crossing_frequency_hz);
  out["specimen_scale_searched_to"] = scale_searched_to;
  out["specimen_scale_method"] = s.specimen_scale.method;
  out["specimen_scale_status"] = stability::to_string(s.specimen_scale.status);
  out["specimen_scale_message"] = ScaleMarginMessage(s.specimen_scale);
  out["delay_margin_s"] = s.delay.stable ? JsonNumber(s.delay.delay_margin_s) : nlohmann::json(nullptr);
  out["delay_margin_frequency_hz"] = JsonNumber(s.delay.frequency_hz);
  out["phase_margin_deg"] = JsonNumber(s.delay.phase_margin_deg);
  out["vertex_bound"] = s.vertex_bound ? VertexBoundJson(*s.vertex_bound) : nlohmann::json(nullptr);
  out["robust_parametric"] = s.robust_scale && s.robust_delay
                                 ? nlohmann::json({{"specimen_scale_margin", RobustBoundJson(*s.robust_scale)},
                                                   {"delay_margin_s", RobustBoundJson(*s.robust_delay)}})
                                 : nlohmann::json(nullptr);
  out["solve_time_s"] = s.solve_time_s;
  return out;
}

nlohmann::json WeightFitJson(const uncertainty::WeightChoice& chosen) {
  if (!chosen.fit) return nullptr;
  const auto& fit = *chosen.fit;
  return {{"order", fit.order},
          {"num", fit.NumeratorDescending()},
          {"den", fit.DenominatorDescending()},
          {"certified", fit.certified},
          {"status", uncertainty::to_string(fit.status)},
          {"message", chosen.weight.coverage()},
          {"fit_time_s", chosen.fit_time_s}};
}

nlohmann::json MonteCarloTestJson(const stability::MonteCarloTest& t) {
  nlohmann::json j = {{"test", t.test}, {"unstable", t.unstable}, {"unstable_fraction", t.unstable_fraction}, {"ci95", {t.ci95[0], t.ci95[1]}}};
  if (t.worst) {
    nlohmann::json p = nlohmann::json::object();
    for (const auto& [k, v] : t.worst->parameters) p[k] = v;
    j["worst_sample"] = {{"index", t.worst->index},
                         {"parameters", p},
                         {"spectral_abscissa", JsonNumber(t.worst->spectral_abscissa)},
                         {"stable", t.worst->stable}};
  } else {
    j["worst_sample"] = nullptr;
  }
  return j;
}

nlohmann::json MonteCarloJson(const stability::MonteCarloSummary& s, const model::LoopDescription& loop) {
  nlohmann::json out = {{"samples", s.samples}, {"seed", s.seed}, {"threads", s.threads}};
  nlohmann::json laws = nlohmann::json::array();
  for (const auto& d : s.distributions)
    laws.push_back({{"name", d.name},
                    {"law", d.law},
                    {"nominal", d.nominal},
                    {"sigma", d.law == "uniform" ? nlohmann::json(nullptr) : nlohmann::json(d.sigma)},
                    {"lower", JsonNumber(d.lower)},
                    {"upper", JsonNumber(d.upper)}});
  out["distributions"] = laws;
  out.update(MonteCarloTestJson(s.continuous));
  if (s.sampled_data) {
    nlohmann::json z = MonteCarloTestJson(*s.sampled_data);
    z["sample_rate_hz"] = loop.compensator.sample_rate_hz;
    z["computation_delay_steps"] = loop.sampled_data.computation_delay_steps;
    z["specimen_force"] = loop.sampled_data.specimen_force;
    z["conventions"] = stability::DescribeConventions(loop.sampled_data);
    out["sampled_data"] = z;
  } else {
    out["sampled_data"] = nullptr;
  }
  out["solve_time_s"] = s.solve_time_s;
  return out;
}

nlohmann::json EvaluationCriteriaJson(const simulation::EvaluationCriteria& c) {
  nlohmann::json out = nlohmann::json::object();
  const auto values = c.Values();
  for (std::size_t i = 0; i < values.size(); ++i) out[fmt::format("J{}", i + 1)] = JsonNumber(values[i]);
  return out;
}

nlohmann::json EvaluationMarginsJson(const stability::MdofLoopSummary& margins, double scale_searched_to, bool certified) {
  nlohmann::json j = MdofLoopJson(margins, scale_searched_to);
  nlohmann::json included = {"specimen_scale_margin", "delay_margin_s"};
  if (certified) {
    included.push_back("vertex_bound");
    included.push_back("robust_parametric");
  }
  j["included"] = included;
  j["certified_bounds"] = certified && margins.robust_scale && margins.robust_delay && stability::IsCertified(*margins.robust_scale) &&
                          stability::IsCertified(*margins.robust_delay);
  return j;
}

nlohmann::json RecordEvaluationJson(const model::LoopDescription& loop, const std::string& ground_motion,
                                    const simulation::RecordEvaluation& evaluation, const std::vector<model::ParameterValues>& values,
                                    const nlohmann::json& margins) {
  const simulation::EvaluationSummary& s = evaluation.summary;
  nlohmann::json trials = nlohmann::json::array();
  for (const auto& o : s.outcomes) {
    nlohmann::json p = nlohmann::json::object();
    for (const auto& [name, v] : values.at(o.trial - 1)) p[name] = v;
    trials.push_back({{"trial", o.trial},
                      {"parameters", p},
                      {"stable", o.stable},
                      {"diverged", o.diverged},
                      {"capacity_exceeded", o.capacity_exceeded},
                      {"peak_specimen_force_n", JsonNumber(o.peak_specimen_force_n)},
                      {"evaluation", EvaluationCriteriaJson(o.evaluation)},
                      {"evaluation_message", o.evaluation_message.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.evaluation_message)}});
  }
  const auto& capacity = loop.instrumentation.force_capacity_n;
  return {{"loop", loop.source},
          {"ground_motion", ground_motion},
          {"ground_motion_scale", JsonNumber(evaluation.ground_motion_scale)},
          {"pga_m_s2", evaluation.pga_m_s2},
          {"record_samples", evaluation.record_samples},
          {"sample_rate_hz", evaluation.sample_rate_hz},
          {"instrumentation", evaluation.instrumented},
          {"noise_seed", evaluation.instrumented ? nlohmann::json(loop.instrumentation.noise_seed) : nlohmann::json(nullptr)},
          {"controller", loop.controller.present()},
          {"conventions", stability::DescribeConventions(loop.sampled_data)},
          {"trials", s.trials},
          {"unstable", s.unstable},
          {"unstable_fraction", s.unstable_fraction},
          {"capacity_exceeded", s.capacity_exceeded},
          {"capacity_exceeded_fraction", s.capacity_exceeded_fraction},
          {"force_capacity_n", capacity ? nlohmann::json(*capacity) : nlohmann::json(nullptr)},
          {"peak_specimen_force_n", JsonNumber(s.peak_specimen_force_n)},
          {"nominal", EvaluationCriteriaJson(s.nominal)},
          {"mean", EvaluationCriteriaJson(s.mean)},
          {"std", EvaluationCriteriaJson(s.std)},
          {"max", EvaluationCriteriaJson(s.max)},
          {"evaluated_trials", s.evaluated},
          {"margins", margins},
          {"trial_results", trials},
          {"solve_time_s", s.solve_time_s}};
}

namespace {

nlohmann::json InstrumentationJson(const simulation::InstrumentationSummary& i) {
  if (!i.enabled) return nullptr;
  auto positive = [](double v) { return v > 0.0 ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"enabled", true},
          {"displacement_noise_std_m", i.displacement_noise_std_m},
          {"force_noise_std_n", i.force_noise_std_n},
          {"converter_range", positive(i.converter_range)},
          {"converter_resolution", positive(i.converter_resolution)},
          {"force_converter_range", positive(i.force_converter_range)},
          {"force_converter_resolution", positive(i.force_converter_resolution)},
          {"noise_seed", i.noise_seed}};
}

}  // namespace

nlohmann::json VirtualRthsJson(const simulation::VirtualRthsSummary& s) {
  const auto& v = s.verdict;
  return {{"stable", s.stable},
          {"growth_rate_per_s", JsonNumber(v.growth_rate_per_s)},
          {"growth_rate_std_error_per_s", JsonNumber(v.growth_rate_std_error_per_s)},
          {"verdict_status", simulation::to_string(v.status)},
          {"verdict", v.message},
          {"tail_start_s", JsonNumber(v.tail_start_s)},
          {"tail_end_s", JsonNumber(v.tail_end_s)},
          {"oscillation_frequency_hz", JsonNumber(v.oscillation_frequency_hz)},
          {"status", s.diverged ? "diverged" : "completed"},
          {"diverged_at_s", s.diverged ? JsonNumber(s.divergence_time_s) : nlohmann::json(nullptr)},
          {"conventions", s.conventions},
          {"length_unit", "m"},
          {"peak_desired", s.peak_desired},
          {"peak_achieved", s.peak_achieved},
          {"peak_storey_displacement", s.peak_storey_displacement},
          {"peak_reference", JsonNumber(s.peak_reference)},
          {"tracking_nrmse", s.tracking_nrmse},
          {"tracking_peak_error", s.tracking_peak_error},
          {"reference_nrmse", JsonNumber(s.reference_nrmse)},
          {"peak_reference_storey_displacement", s.peak_reference_storey_displacement},
          {"evaluation", EvaluationCriteriaJson(s.evaluation)},
          {"evaluation_samples", s.evaluation_samples},
          {"evaluation_message", s.evaluation_message.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.evaluation_message)},
          {"peak_specimen_force_n", JsonNumber(s.peak_specimen_force_n)},
          {"force_capacity_n", JsonNumber(s.force_capacity_n)},
          {"capacity_exceeded", s.capacity_exceeded},
          {"capacity_exceeded_at_s", JsonNumber(s.capacity_exceeded_at_s)},
          {"controller", s.controller},
          {"instrumentation", InstrumentationJson(s.instrumentation)},
          {"steps", s.steps},
          {"steps_requested", s.steps_requested},
          {"excitation_end_s", s.excitation_end_s},
          {"elapsed_time_s", s.elapsed_s}};
}

nlohmann::json StabilityVerdictJson(const simulation::StabilityVerdict& v) {
  return {{"stable", v.stable},
          {"growth_rate_per_s", v.growth_rate_per_s},
          {"growth_rate_std_error_per_s", v.growth_rate_std_error_per_s},
          {"verdict_status", simulation::to_string(v.status)},
          {"verdict", v.message},
          {"tail_start_s", v.tail_start_s},
          {"tail_end_s", v.tail_end_s},
          {"oscillation_frequency_hz", v.oscillation_frequency_hz}};
}

nlohmann::json StructureFitJson(const identification::StructureFit& fit) {
  nlohmann::json parameters = nlohmann::json::array();
  for (const auto& p : fit.parameters) {
    nlohmann::json q = {{"name", p.name}, {"value", JsonNumber(p.value)}, {"std", JsonNumber(p.std)},
                        {"confidence_95", {JsonNumber(p.lower_95), JsonNumber(p.upper_95)}}, {"identified", p.identified}};
    if (!p.note.empty()) q["note"] = p.note;
    parameters.push_back(q);
  }
  return {{"structure", fit.structure.Name()},
          {"parameter_count", fit.structure.ParameterCount()},
          {"fitted", fit.fitted},
          {"stable", fit.fitted && fit.stable},
          {"domain", fit.domain},
          {"parameters", parameters},
          {"chi_square_per_dof", JsonNumber(fit.scale)},
          {"fit_rms_db", JsonNumber(fit.fit_rms_db)},
          {"fit_rms_deg", JsonNumber(fit.fit_rms_deg)},
          {"aic", JsonNumber(fit.aic)},
          {"message", fit.message}};
}

nlohmann::json IdentifiedModelJson(const identification::IdentificationSummary& s) {
  nlohmann::json j;
  j["requested"] = s.model_request;
  j["domain"] = s.domain;
  j["domain_note"] = s.domain_note;
  j["identified_band_hz"] = {s.identified_band_min_hz, s.identified_band_max_hz};
  j["selection"] = nlohmann::json::array();
  const auto margins = [&]() -> nlohmann::json {
    const auto& m = s.structure_margins;
    if (!m.computed) return {{"computed", false}, {"note", m.note}};
    nlohmann::json mj = MarginPointJson(m.point, m.weight_covers_box);
    mj["weight"] = m.weight;
    mj["nominal"]["extrapolated"] = m.nominal_extrapolated;
    if (mj.contains("robust") && mj["robust"].is_object()) mj["robust"]["extrapolated"] = m.robust_extrapolated;
    mj["note"] = m.note;
    return mj;
  };
  if (s.grey_box) {
    const auto& g = *s.grey_box;
    nlohmann::json params = nlohmann::json::array();
    for (const auto& p : g.parameters)
      params.push_back({{"name", p.name}, {"value", JsonNumber(p.value)}, {"std", JsonNumber(p.std)},
                        {"confidence_95", {JsonNumber(p.lower_95), JsonNumber(p.upper_95)}}, {"identified", p.identified}});
    j["structure"] = "loop";
    j["fitted"] = g.fitted;
    j["stable"] = g.fitted && g.stable;
    j["parameters"] = params;
    j["chi_square_per_dof"] = JsonNumber(g.scale);
    j["fit_rms_db"] = JsonNumber(g.fit_rms_db);
    j["fit_rms_deg"] = JsonNumber(g.fit_rms_deg);
    j["time_nrmse"] = JsonNumber(g.time_nrmse);
    j["validation"] = nullptr;
    j["message"] = g.message;
    j["margins"] = margins();
    return j;
  }
  if (!s.structure) {
    j["structure"] = "four-pole";
    j["stable"] = s.plain.status != identification::FitStatus::kNotPhysical && s.plain.servo.IsStable();
    j["validation"] = nullptr;
    j["message"] = "the four-pole fit of Eq. (1) (model four-pole): no other structure tried";
    j["margins"] = nullptr;
    return j;
  }
  const auto& sel = *s.structure;
  for (const auto& t : sel.trials) {
    nlohmann::json q = StructureFitJson(t.fit);
    q["validation_chi2"] = JsonNumber(t.validation_chi2);
    q["validation_rms_db"] = JsonNumber(t.validation_rms_db);
    q["validation_rms_deg"] = JsonNumber(t.validation_rms_deg);
    q["criterion"] = JsonNumber(t.fit.aic);
    q["equally_good"] = t.equally_good;
    q["chosen"] = t.chosen;
    q["note"] = t.note;
    j["selection"].push_back(q);
  }
  j["validation"] = sel.validation;
  j["message"] = sel.message;
  if (sel.chosen < 0) {
    j["structure"] = nullptr;
    j["stable"] = false;
    j["margins"] = nullptr;
    return j;
  }
  j.update(StructureFitJson(sel.model));
  j["margins"] = margins();
  return j;
}

nlohmann::json ConservatismJson(const stability::ConservatismResult& r) {
  const auto entry = [](const stability::WeightMargin& m) {
    nlohmann::json j = {{"ratio", m.robust.ratio},
                        {"conservatism", JsonNumber(m.conservatism)},
                        {"conservatism_at_most", JsonNumber(m.conservatism_at_most)},
                        {"critical_frequency_hz", m.robust.critical_frequency_hz},
                        {"covers_box", m.covers_box},
                        {"coverage", m.coverage}};
    if (m.order > 0) {
      j["order"] = m.order;
      j["certified"] = m.covers_box;
      j["mean_gap_db"] = JsonNumber(m.mean_gap_db);
    }
    return j;
  };
  const auto entries = [&](const std::vector<stability::WeightMargin>& ms) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& m : ms) out.push_back(entry(m));
    return out;
  };
  const auto fits = [](const std::vector<uncertainty::WeightChoice>& choices) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& c : choices)
      if (c.fit) out.push_back(WeightFitSummaryJson(*c.fit));
    return out;
  };
  const bool with_auto = r.fit_band == stability::FitBand::kAuto;
  nlohmann::json out = {{"certification", r.Certification()},
                        {"reference", r.exact ? "exact" : "certified_bounds"},
                        {"fit_band", stability::to_string(r.fit_band)},
                        {"fit_runs", r.fit_runs},
                        {"weights_fitted", r.weights_fitted},
                        {"fit_time_s", r.fit_time_s},
                        {"margin_time_s", r.margin_time_s},
                        {"fits", fits(r.weights.choices)},
                        {"auto_fits", nlohmann::json::array()},
                        {"points_auto_better", r.points_auto_better},
                        {"paper_weight",
                         {{"mean_gap_db", JsonNumber(r.weights.paper_figures.mean_gap_db)},
                          {"max_coverage_ratio", JsonNumber(r.weights.paper_figures.max_coverage_ratio)},
                          {"certified", r.weights.choices.front().weight.covers_box()}}},
                        {"terms", nlohmann::json::array()}};
  for (const auto& b : r.auto_fits) out["auto_fits"].push_back({{"band_hz", {b.band_low_hz, b.band_high_hz}}, {"fits", fits(b.choices)}});
  for (const auto& s : r.terms) {
    nlohmann::json tj = {{"term", model::to_string(s.term)}, {"solve_time_s", s.solve_time_s}, {"points", nlohmann::json::array()}};
    for (const auto& p : s.points) {
      nlohmann::json pj = {{"fn_hz", p.fn_hz},
                           {"parametric", p.exact ? nlohmann::json(p.exact->ratio) : nlohmann::json(nullptr)},
                           {"parametric_crossing_frequency_hz", p.exact ? nlohmann::json(p.exact->crossing_frequency_hz) : nlohmann::json(nullptr)},
                           {"robust_parametric", RobustBoundJson(p.reference)},
                           {"vertex_bound", p.vertex_bound ? VertexBoundJson(*p.vertex_bound) : nlohmann::json(nullptr)},
                           {"paper", entry(p.paper)},
                           {"envelope", entry(p.envelope)},
                           {"fitted", entries(p.fitted)},
                           {"fitted_auto", with_auto ? entries(p.fitted_auto) : nlohmann::json::array()},
                           {"auto_band_hz", with_auto ? nlohmann::json({p.auto_band_low_hz, p.auto_band_high_hz}) : nlohmann::json(nullptr)},
                           {"auto_beats_uniform", with_auto ? nlohmann::json(p.auto_beats_uniform) : nlohmann::json(nullptr)}};
      if (p.best_ratio < 0.0)
        pj["min_conservatism"] = {{"ratio", nullptr}, {"order", nullptr}, {"conservatism", nullptr}, {"conservatism_at_most", nullptr}, {"weight", "none"}};
      else
        pj["min_conservatism"] = {{"ratio", p.best_ratio},
                                  {"order", p.best_order},
                                  {"conservatism", JsonNumber(p.best_conservatism)},
                                  {"conservatism_at_most", JsonNumber(p.best_conservatism_at_most)},
                                  {"weight", p.best_weight}};
      tj["points"].push_back(pj);
    }
    out["terms"].push_back(tj);
  }
  return out;
}

namespace {

nlohmann::json DesignParameters(const design::DesignSummary& s, const std::vector<double>& values) {
  nlohmann::json p = nlohmann::json::object();
  for (std::size_t i = 0; i < s.parameters.size(); ++i) p[design::to_string(s.parameters[i])] = values[i];
  return p;
}

}  // namespace

nlohmann::json CompensatorDesignJson(const design::DesignSummary& s, const design::DesignOptions& options) {
  const std::string margin = design::MarginName(s.objective);
  const auto paper = compensation::MakeCompensator(s.paper_compensator);
  nlohmann::json j = {{"compensator", design::to_string(s.family)},
                      {"fn_hz", s.fn_hz},
                      {"status", design::to_string(s.status)},
                      {"message", s.message},
                      {"objective", design::to_string(s.objective)},
                      {"margin_method", s.margin_method},
                      {margin, s.best.margin},
                      {"parameters", DesignParameters(s, s.best.values)},
                      {"discrete", {{"num", s.discrete.num().Descending()}, {"den", s.discrete.den().Descending()}}},
                      {"pole_radius", s.best.pole_radius},
                      {"hf_gain", s.best.hf_gain},
                      {"tracking_error", s.best.tracking_error},
                      {"tracking_band_hz", options.constraints.tracking_band_hz},
                      {"active_constraints", s.active_constraints},
                      {"evaluations", s.evaluations},
                      {"candidates", s.candidates},
                      {"solve_time_s", s.solve_time_s}};
  nlohmann::json ranges = nlohmann::json::object();
  for (const auto& r : s.ranges) ranges[design::to_string(r.parameter)] = {r.lower, r.upper};
  j["ranges"] = ranges;
  j["default"] = {{margin, s.paper.margin},
                  {"parameters", DesignParameters(s, s.paper.values)},
                  {"discrete", {{"num", paper.discrete().num().Descending()}, {"den", paper.discrete().den().Descending()}}},
                  {"pole_radius", s.paper.pole_radius},
                  {"hf_gain", s.paper.hf_gain},
                  {"tracking_error", s.paper.tracking_error},
                  {"meets_constraints", s.paper.feasible}};
  return j;
}

nlohmann::json Table1Json(const stability::Table1Summary& t) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : t.rows) {
    nlohmann::json row = {{"fn_hz", r.fn_hz},
                          {"p_kn", r.nominal.ratio},
                          {"p_ku", r.robust.ratio},
                          {"ratios", r.ratios},
                          {"unstable_percent", r.unstable_percent},
                          {"unstable", nlohmann::json::array()},
                          {"ci95_percent", nlohmann::json::array()}};
    for (const auto& c : r.cells) {
      row["unstable"].push_back(c.unstable);
      row["ci95_percent"].push_back({100.0 * c.ci95[0], 100.0 * c.ci95[1]});
    }
    row["paper_percent"] = r.paper_percent ? nlohmann::json(*r.paper_percent) : nlohmann::json(nullptr);
    row["difference_pp"] = r.difference_pp ? nlohmann::json(*r.difference_pp) : nlohmann::json(nullptr);
    if (r.parametric) {
      row["p_exact"] = r.parametric->ratio;
      row["unstable_below_p_exact"] = r.parametric_check->unstable;
      row["family_stable_below_p_exact"] = *r.family_stable_below_exact;
    }
    rows.push_back(row);
  }
  nlohmann::json j = {{"weight", t.weight},
                      {"compensator", t.compensator},
                      {"servo", {{"a3", t.servo[0]}, {"a2", t.servo[1]}, {"a1", t.servo[2]}, {"a0", t.servo[3]}}},
                      {"relative_half_width", t.relative_half_width},
                      {"damping_ratio", t.damping_ratio},
                      {"samples_per_cell", t.samples_per_cell},
                      {"seed", t.seed},
                      {"distribution", stability::to_string(t.distribution)},
                      {"columns", stability::Table1ColumnNames()},
                      {"compared_cells", t.compared_cells},
                      {"mean_absolute_difference_pp", t.mean_absolute_difference_pp},
                      {"max_absolute_difference_pp", t.max_absolute_difference_pp},
                      {"robust_column_all_stable", t.robust_column_all_stable},
                      {"checks", t.checks},
                      {"threads", t.threads},
                      {"margins_time_s", t.margins_time_s},
                      {"monte_carlo_time_s", t.monte_carlo_time_s},
                      {"parametric_time_s", t.parametric_time_s},
                      {"total_time_s", t.total_time_s},
                      {"rows", rows}};
  j["parametric_all_stable"] = t.parametric_all_stable ? nlohmann::json(*t.parametric_all_stable) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json WeightFitSummaryJson(const uncertainty::WeightFitSummary& f) {
  return {{"order", f.order},
          {"certified", f.certified},
          {"fit_status", uncertainty::to_string(f.status)},
          {"mean_gap_db", f.figures.mean_gap_db},
          {"max_coverage_ratio", f.figures.max_coverage_ratio},
          {"band_hz", {f.band_low_hz, f.band_high_hz}},
          {"coverage_hz", {f.coverage_low_hz, f.coverage_high_hz}},
          {"num", f.NumeratorDescending()},
          {"den", f.DenominatorDescending()},
          {"solve_time_s", f.solve_time_s}};
}

}  // namespace rths::report
