#pragma once
/// @file
/// The JSON of each result, one writer per result type, the same keys whichever engine computed
/// it (stability::ChooseEngine): the command line and any other client write these. Every
/// summary carries `status` and `message` (what it means, whether it is proven); numbers that do
/// not apply are null. README.md's JSON section lists the schema.

#include <nlohmann/json.hpp>

#include "compensation/compensator.hpp"
#include "compensation/loop_compensator.hpp"
#include "design/compensator_design.hpp"
#include "identification/identify.hpp"
#include "identification/model_structure.hpp"
#include "model/loop_description.hpp"
#include "simulation/evaluation.hpp"
#include "simulation/virtual_rths.hpp"
#include "simulation/stability_verdict.hpp"
#include "stability/engine_choice.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/conservatism.hpp"
#include "stability/family_monte_carlo.hpp"
#include "stability/margins.hpp"
#include "stability/robust_bounds.hpp"
#include "stability/table1.hpp"
#include "stability/tracking_margins.hpp"
#include "uncertainty/weight_spec.hpp"

namespace rths::report {

/// A finite number, or null.
nlohmann::json JsonNumber(double x);
/// The nominal margin: {ratio, crossing_frequency_hz, limited, status, message, method}.
nlohmann::json ScaleMarginJson(const stability::ScaleMargin& m);
/// The smallest margin over the box's corners: {ratio, crossing_frequency_hz, worst_parameters,
/// vertices, certified (always false: an upper bound), status "upper_bound", message, method}.
nlohmann::json VertexBoundJson(const stability::VertexMargin& v);
/// The Edge Theorem's exact margin over the Eq. 13 box: {ratio, crossing_frequency_hz,
/// worst_parameters {a3..a0}, vertex, margins_evaluated, certified, status, message, method}.
nlohmann::json ExactBoxMarginJson(const stability::ParametricMargin& p);
/// Eq. 8's robust margin: {ratio, weight, critical_frequency_hz, status, message}.
nlohmann::json RobustMarginJson(const stability::RobustMargin& r, bool weight_covers_box);
/// Certified bounds over the box: {lower_bound, upper_bound, gap, relative_gap, limited,
/// worst_parameters, crossing_frequency_hz, method, certified (stability::IsCertified), status,
/// message, boxes, plants_evaluated}.
nlohmann::json RobustBoundJson(const stability::RobustBoundSummary& bounds);
/// The `rths compensator` contract: {kind, inputs {sample_rate_hz, delay_steps, delay_s, beta,
/// gamma, w1, w2, allow_unstable}, discrete {num, den} (descending powers of z),
/// continuous_tustin {num, den} (descending powers of s), dc_gain, agreement_limit_hz, latex}.
nlohmann::json CompensatorJson(const compensation::Compensator& compensator);
/// The compensator a loop's commands use: CompensatorJson with `stable`, `delay_source` and the
/// `delay_estimate` it used ({delay_s, delay_steps, steps_exact, rule}, or null); null for none.
nlohmann::json LoopCompensatorJson(const compensation::LoopCompensator& built);
/// `rths compensator`'s JSON: CompensatorJson with `inputs.delay_estimate` ({delay_s, rule} when the
/// delay was estimated) and `inputs.delay_source`.
nlohmann::json ChosenCompensatorJson(const compensation::CompensatorChoice& choice, const compensation::Compensator& compensator);
/// The loop as analysed: {source, actuator_form, actuator {num, den}, delay_s, delay_formula,
/// parameters, relative_uncertainty, damping_ratio, mdof, sampled_data}.
nlohmann::json LoopJson(const model::LoopDescription& loop);
/// The `[controller]` echo: rate, discretisation, each block's keys and its C(s) and C(z), the
/// plant; null without a controller.
nlohmann::json ControllerJson(const model::LoopDescription& loop);
/// The `[instrumentation]` echo; null without the table.
nlohmann::json InstrumentationJson(const model::InstrumentationDescription& instrumentation);
/// allmargin's result: crossovers[] {frequency_hz, phase_margin_deg, delay_margin_s},
/// phase_crossovers[] {frequency_hz, gain_margin}, gain_margin, gm_frequency_hz, phase_margin_deg,
/// pm_frequency_hz, delay_margin_s, dm_frequency_hz, stable, method (infinite margins are null;
/// discrete loops add sample_time_s and delay_margin_samples).
nlohmann::json AllMarginsJson(const stability::AllMargins& margins);
/// `tracking_margins`: {continuous, discrete, over_box {checked, certified_stable, bound, message}};
/// null without a feedback controller.
nlohmann::json TrackingMarginsJson(const std::optional<stability::TrackingMargins>& margins);
/// {eq1_family, why_not_eq1}.
nlohmann::json EngineJson(const stability::EngineChoice& engine);
/// One SDOF natural frequency: {fn_hz, nominal, robust, critical_frequency_hz, parametric_exact,
/// vertex_bound, robust_parametric} (null where not computed or not exact).
nlohmann::json MarginPointJson(const stability::MarginPoint& p, bool weight_covers_box);
/// {term, weight, weight_covers_box, weight_coverage, compensator, delay_s, damping_ratio,
/// solve_time_s, points}.
nlohmann::json MarginCurveJson(const stability::MarginCurve& c, double damping_ratio);
/// An MDOF loop: {stable, specimen_scale_margin, specimen_scale_*, delay_margin_s,
/// delay_margin_frequency_hz, phase_margin_deg, vertex_bound, robust_parametric
/// {specimen_scale_margin, delay_margin_s} or null, solve_time_s}.
nlohmann::json MdofLoopJson(const stability::MdofLoopSummary& s, double scale_searched_to);
/// The verdict of a virtual RTHS: {stable, growth_rate_per_s, growth_rate_std_error_per_s,
/// verdict_status, verdict, tail_start_s, tail_end_s, oscillation_frequency_hz}.
nlohmann::json StabilityVerdictJson(const simulation::StabilityVerdict& v);
/// `weight_fit` of a fitted weight ({order, num, den, certified, status, message, fit_time_s}),
/// null for the other weights.
nlohmann::json WeightFitJson(const uncertainty::WeightChoice& chosen);

/// One test of a loop Monte Carlo: {test, unstable, unstable_fraction, ci95, worst_sample
/// {index, parameters, spectral_abscissa, stable} or null}.
nlohmann::json MonteCarloTestJson(const stability::MonteCarloTest& t);
/// A loop Monte Carlo (`rths montecarlo` without --table1): {samples, seed, threads, distributions
/// [{name, law, nominal, sigma, lower, upper}], the continuous test's fields (MonteCarloTestJson)
/// at the top level, sampled_data (the Schur test's fields with sample_rate_hz,
/// computation_delay_steps, specimen_force, conventions) or null, solve_time_s}.
nlohmann::json MonteCarloJson(const stability::MonteCarloSummary& s, const model::LoopDescription& loop);
/// A virtual RTHS run (`rths simulate`), whichever engine ran it: {stable, growth_rate_per_s,
/// growth_rate_std_error_per_s, verdict_status, verdict, tail_start_s, tail_end_s,
/// oscillation_frequency_hz, status (completed | diverged), diverged_at_s, conventions,
/// length_unit, peak_desired, peak_achieved, peak_storey_displacement (one per DOF of the
/// numerical substructure [m]), peak_reference, peak_reference_storey_displacement (one per DOF of
/// the reference structure), tracking_nrmse, tracking_peak_error, reference_nrmse, evaluation
/// (EvaluationCriteriaJson), evaluation_samples, evaluation_message, peak_specimen_force_n,
/// force_capacity_n, capacity_exceeded, capacity_exceeded_at_s, controller, instrumentation
/// {enabled, displacement_noise_std_m, force_noise_std_n, converter_range, converter_resolution,
/// force_converter_range, force_converter_resolution, noise_seed} (null when not enabled), steps,
/// steps_requested, excitation_end_s, elapsed_time_s}; null where a figure does not apply.
nlohmann::json VirtualRthsJson(const simulation::VirtualRthsSummary& s);
/// One Ipopt weight fit (`rths conservatism`'s `fits[]`).
nlohmann::json WeightFitSummaryJson(const uncertainty::WeightFitSummary& fit);
/// The paper's Table 1 as computed (`rths montecarlo --table1`'s `table1`, a monte_carlo analysis
/// of a [[servo]]'s `table1`).
nlohmann::json Table1Json(const stability::Table1Summary& t);
/// One compensator design (`rths design`'s `designs[]`, a compensator_design analysis's
/// `designs`): the design, its margin under the objective's name, and the paper (default) setting.
nlohmann::json CompensatorDesignJson(const design::DesignSummary& s, const design::DesignOptions& options);
/// The benchmark's criteria: {J1, ..., J9}, unrounded (J1 in ms, J2-J9 in %), null where NaN.
nlohmann::json EvaluationCriteriaJson(const simulation::EvaluationCriteria& c);
/// The margins beside an evaluation (`rths evaluate`'s `margins`): MdofLoopJson with `included`
/// (specimen_scale_margin and delay_margin_s, with `certified` also vertex_bound and
/// robust_parametric) and `certified_bounds` (both certified bounds computed and proven).
nlohmann::json EvaluationMarginsJson(const stability::MdofLoopSummary& margins, double scale_searched_to, bool certified);
/// One loop under one record (an entry of `rths evaluate`'s `results[]`): {loop (its source),
/// ground_motion (as given), ground_motion_scale, pga_m_s2, record_samples, sample_rate_hz,
/// instrumentation, noise_seed (null without instrumentation), controller, conventions, trials,
/// unstable, unstable_fraction, capacity_exceeded, capacity_exceeded_fraction, force_capacity_n,
/// peak_specimen_force_n, nominal, mean, std, max (EvaluationCriteriaJson), evaluated_trials,
/// margins (as given: EvaluationMarginsJson), trial_results [{trial, parameters (`values` of the
/// trial), stable, diverged, capacity_exceeded, peak_specimen_force_n, evaluation,
/// evaluation_message}], solve_time_s}.
nlohmann::json RecordEvaluationJson(const model::LoopDescription& loop, const std::string& ground_motion,
                                    const simulation::RecordEvaluation& evaluation, const std::vector<model::ParameterValues>& values,
                                    const nlohmann::json& margins);

/// A model structure fitted to a record: {structure, parameter_count, fitted, stable, domain,
/// parameters [{name, value, std, confidence_95 [lower, upper] (an open end null), identified,
/// note}], chi_square_per_dof, fit_rms_db, fit_rms_deg, aic, message}.
nlohmann::json StructureFitJson(const identification::StructureFit& fit);
/// The model `rths identify` chose (its JSON's `model`): {requested, domain, domain_note,
/// identified_band_hz, selection [StructureFitJson of each structure tried with validation_chi2,
/// validation_rms_db, validation_rms_deg, criterion (AIC), equally_good, chosen, note], validation,
/// message, the chosen refit's StructureFitJson keys, margins (MarginPointJson with weight,
/// nominal.extrapolated, robust.extrapolated and note; {computed false, note} when not computed)}.
/// With `four-pole` asked for: structure "four-pole", stable, an empty selection and null
/// validation and margins (the four-pole chain's own keys hold its fit).
nlohmann::json IdentifiedModelJson(const identification::IdentificationSummary& s);

/// The conservatism of a loop's weights (`rths conservatism`'s keys after `inputs` and
/// `compensator`, a min_conservatism analysis's results), the same keys whichever engine ran:
/// certification, reference (exact | certified_bounds), fit_band, fit_runs, weights_fitted, the
/// times, fits[], auto_fits[], points_auto_better, paper_weight, and terms[]: per term its points,
/// each with `parametric` (the exact box margin; null outside the Eq. 1 family) and its crossing
/// frequency, the certified bounds (`robust_parametric`), `vertex_bound`, the weights' margins
/// (`paper`, `envelope`, `fitted[]`, `fitted_auto[]`: ratio, conservatism, conservatism_at_most,
/// critical_frequency_hz, covers_box, coverage; a fit also order, certified, mean_gap_db),
/// auto_band_hz and auto_beats_uniform (null with the uniform band) and `min_conservatism`.
nlohmann::json ConservatismJson(const stability::ConservatismResult& result);

}  // namespace rths::report
