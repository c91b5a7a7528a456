#pragma once
/// @file
/// The whole chain of Section 5 on measured data: frequency response -> four-pole fit ->
/// residual -> diagnosis of the missing effect -> augmented model -> error and margins before
/// and after.
///
/// Margins of the augmented model. model::RthsLoop takes the four-pole servo and a rational,
/// continuous factor in series (its "compensator" slot: the loop is a product, so the place of a
/// factor in the chain does not matter), so every linear effect enters as a rational factor: lag,
/// resonance and gain exactly, the transport delay as its (n, n) Pade approximant. The order n is
/// chosen so that the approximant's phase error is negligible where margins are decided:
/// n = clamp(ceil(omega_P tau) + 3, 3, 10), omega_P = 2 pi 50 Hz (well above the crossings of the
/// 1-20 Hz structures of the paper). The nominal margin is then exact for the approximant
/// (stability::ComputeNominalMargin) and the robust margin is Eq. (8) with the weight of
/// stability::ChooseLoopWeight on the loop of the +/- box around the (augmented model's) four-pole part. Backlash
/// and friction are not linear: the margins "after" are those of the linear part. When another
/// explanation is as good as the chosen one (Diagnosis::ambiguous_models), the margins "after" are
/// the smaller of the two (a tool that must never say "stable" wrongly takes the worse of two equal
/// explanations), and `pessimistic_model` names the one they come from.
///
/// Stationarity: the chosen linear model is refitted to each half of the record (its own Welch
/// estimate, started from the whole record's fit); a parameter whose halves differ by more than
/// z standard deviations of the difference raises a warning, z the two-sided normal quantile at
/// 10^-3 / m (m parameters compared, Bonferroni).

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "identification/diagnosis.hpp"
#include "identification/frequency_fit.hpp"
#include "identification/frequency_response_estimate.hpp"
#include "identification/grey_box.hpp"
#include "identification/measured_data.hpp"
#include "identification/model_structure.hpp"
#include "identification/residual_analysis.hpp"
#include "lti/transfer_function.hpp"
#include "model/actuator_effects.hpp"
#include "model/structure.hpp"
#include "stability/margin_analysis.hpp"
#include "stability/margins.hpp"

namespace rths::identification {

/// With `domain = auto`, a band of fewer excited bins than this is fitted in the time domain
/// (except by `four-pole`, which is fitted in the frequency domain only): two per parameter of the
/// largest structure of the ladder (AutoLadder).
inline constexpr std::size_t kMinFrequencyDomainBins = 16;

/// The loop in which margins are recomputed, and the weight.
struct LoopScenario {
  double fn_hz = 5.0;           // natural frequency of the structure [Hz] (Section 5.2 uses 5 Hz)
  double damping_ratio = 0.02;  // structural damping ratio
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::string weight = "paper";      // stability::ChooseLoopWeight spec
  double box_half_width = 0.10;      // relative half-width of the parameter box (Eq. 13)
  int pade_order = 0;                // 0: automatic (see file comment), else 1..12
  void Validate() const;
};

/// Settings of Identify.
struct IdentifyOptions {
  /// The model structure: `four-pole` (Eq. 1 with the diagnosis of missing effects), `auto` (the
  /// ladder of model_structure.hpp, chosen by held-out validation) or one structure
  /// (ParseModelStructure).
  std::string model = "four-pole";
  /// Where a structure other than four-pole (or the grey box) is fitted: `auto` (the frequency
  /// domain when the record's estimate has a band of at least kMinFrequencyDomainBins excited
  /// bins, else the time domain), `frequency` or `time`.
  std::string domain = "auto";
  /// model = "loop" (grey box): the loop file whose actuator parameters `fit_parameters` are fitted.
  std::string grey_box_loop_file;
  std::vector<std::string> fit_parameters;
  WelchOptions welch;
  FrequencyFitOptions fit;
  DiagnosisOptions diagnosis;
  LoopScenario loop;
  int correlation_lags = 25;  // lags of the resid-style tests (MATLAB default 25)
  bool check_stationarity = true;  // refit the halves of the record (see file comment)
  bool remove_offset_and_drift = true;  // subtract least-squares lines from command and measurement first
  void Validate() const;
};

/// Error of a model against the record.
struct ModelErrors {
  double frf_rms_db = 0.0;   ///< weighted RMS magnitude residual [dB]
  double frf_rms_deg = 0.0;  ///< weighted RMS phase residual [deg]
  double time_nrmse = 0.0;   ///< normalised RMS simulation error over the whole record
};

/// Nominal and robust margins of one actuator model in the LoopScenario.
struct LoopMargins {
  stability::NominalMargin nominal;
  stability::RobustMargin robust;
  int pade_order = 0;  ///< order of the delay's Pade approximant (0: no delay)
  bool computed = true;   ///< false when the model is not a stable positive four-pole model
  std::string model;      ///< which model they are of ("four-pole", "four-pole+transport_delay", ...)
  std::string note;       ///< why not computed, or which explanation was the more pessimistic
};

/// Margins of an identified structure, by the loop engine on the loop file of the structure
/// (FormatStructureLoopFile): the numbers `rths margin --loop` gives for the file `--write-loop`
/// writes. The structure's parameters span their 95 % intervals in the file's box; a pole that is
/// not identified stays at its fitted value.
struct StructureMargins {
  bool computed = false;
  std::string note;               ///< why not computed, or what the margins rest on
  stability::MarginPoint point;
  std::string weight;             ///< the weight's spec
  bool weight_covers_box = false;
  /// The crossing frequency lies outside identified_band_hz: the margin rests on the model's
  /// extrapolation.
  bool nominal_extrapolated = false;
  bool robust_extrapolated = false;
  std::string loop_text;          ///< the loop file the margins are of
};

/// The comparison of the record's two halves.
struct StationarityCheck {
  bool checked = false;
  bool stationary = true;
  /// Parameters whose halves differ beyond their uncertainty: name, first, second, |difference| / std.
  struct Difference {
    std::string parameter;
    double first = 0.0, second = 0.0, z = 0.0;
  };
  std::vector<Difference> differences;  ///< every compared parameter
  std::string message;
};

/// Everything Identify found.
struct IdentificationSummary {
  FrequencyResponseEstimate estimate;
  FitBand band;
  ModelFit plain;            ///< the four-pole fit
  Diagnosis diagnosis;       ///< the effect, its parameters, the augmented model's servo part
  ModelErrors before, after;
  FrfResiduals frf_before, frf_after;
  TimeResiduals time_before, time_after;
  LoopMargins margins_before, margins_after;
  /// The linear model the nominal margin "after" is of: the diagnosis's (servo and linear
  /// effects), or an equally good explanation with a smaller margin.
  ModelFit after_model;
  StationarityCheck stationarity;
  /// `model` of the options; with a structure other than four-pole (or auto): the structures
  /// tried, the choice and its margins. The sequential diagnosis of missing effects (Diagnose)
  /// runs on the four-pole structure (diagnosis_run); with another structure chosen, its
  /// nonlinear candidates and the tests of "explained" run on that structure (DiagnoseStructure:
  /// structure_diagnosis_run, `diagnosis` holds it and diagnosis_note sums it up).
  std::string model_request = "four-pole";
  std::optional<StructureSelection> structure;
  std::optional<GreyBoxFit> grey_box;  ///< model = "loop"
  StructureMargins structure_margins;
  bool diagnosis_run = true;
  bool structure_diagnosis_run = false;
  std::vector<double> structure_diagnosis_simulation;  ///< the record predicted by the diagnosed structure
  /// In the time domain: the record as read predicted by the model "after", with the measurement's
  /// fitted offset and drift (time_after's prediction); empty in the frequency domain.
  std::vector<double> time_prediction;
  std::string domain = "frequency";  ///< where the model was fitted: frequency | time
  std::string domain_note;           ///< why the time domain, when it was
  std::string diagnosis_note;
  double identified_band_min_hz = 0.0, identified_band_max_hz = 0.0;  ///< the fitted bins' range
  std::string preprocessing;  ///< what was removed before the fit (offsets, drift)
  std::vector<std::string> warnings;  ///< e.g. non-stationary record
  double seconds = 0.0;
  /// One line: the chosen structure (when a selection ran), the diagnosed effects, errors and
  /// margins before -> after.
  std::string BriefReport() const;
};

/// The stages of Identify, for a progress report: the H1 estimate, the four-pole fit, the
/// diagnosis, the residuals, the margins and the stationarity check.
inline constexpr std::size_t kIdentifyStages = 6;
/// Called by Identify after each stage: stages done, of kIdentifyStages.
using IdentifyProgress = std::function<void(std::size_t stages_done, std::size_t stages_total)>;

/// Runs the chain. Throws std::invalid_argument for unusable data (see EstimateFrequencyResponse
/// and SelectFitBand) or invalid options. A four-pole fit that is not a stable positive model is
/// not a refusal: it is reported (margins_before not computed) and the augmented fits still run.
/// `progress`, when given, is called after each stage.
IdentificationSummary Identify(const MeasuredData& data, const IdentifyOptions& options = {}, const IdentifyProgress& progress = {});

/// The margins of an identified structure in the scenario (see StructureMargins); `source` names
/// the record in the loop file's comment.
StructureMargins ComputeStructureMargins(const StructureFit& fit, const IdentifyOptions& options, double band_min_hz,
                                         double band_max_hz, const std::string& source);

/// The automatic Pade order for a delay (see file comment).
int AutomaticPadeOrder(double delay_s);
/// The (n, n) Pade approximant of e^{-s tau}.
lti::TransferFunction PadeDelay(double delay_s, int order);
/// The rational factor of a linear effect (identity for none, backlash, noise).
lti::TransferFunction EffectTransferFunction(const model::ActuatorEffect& effect, int pade_order = 0);
/// The rational factor of an identified effect (identity for backlash and friction).
lti::TransferFunction EffectTransferFunction(const IdentifiedEffect& effect, int pade_order = 0);

/// Margins of servo x effects in the scenario.
LoopMargins ComputeLoopMargins(const model::ServoModel& servo, const std::vector<model::ActuatorEffect>& effects,
                               const LoopScenario& scenario);
/// Margins of servo x identified effects in the scenario (nonlinear effects left out).
LoopMargins ComputeLoopMargins(const model::ServoModel& servo, const std::vector<IdentifiedEffect>& effects,
                               const LoopScenario& scenario);

/// The record's measured signal predicted by a linear model, filtered in the frequency domain with
/// the band's intersample factor (detail: zero-padded FFT, u = 0 before the record).
std::vector<double> SimulateLinearModel(const ModelFit& model, const FitBand& band, const std::vector<double>& command,
                                        double sample_rate_hz);
/// The record's measured signal predicted by an identified structure: the command filtered by the
/// structure at rest before the record, as the time-domain fits simulate it (SimulateStructureTime:
/// exact under a zero-order hold; only the band's intersample is read, so a time-domain fit passes
/// a band without bins).
std::vector<double> SimulateStructure(const StructureFit& fit, const FitBand& band, const std::vector<double>& command,
                                      double sample_rate_hz);

}  // namespace rths::identification
