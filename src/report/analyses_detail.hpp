#pragma once
/// @file
/// The analyses of a study, each writing its figures and returning its LaTeX section. Internal to
/// the report module (study_runner.cpp dispatches on AnalysisSpec::kind).

#include <ostream>
#include <complex>
#include <string>
#include <utility>
#include <vector>

#include <optional>
#include <memory>

#include <nlohmann/json.hpp>

#include "compensation/compensator_settings.hpp"
#include "lti/transfer_function.hpp"
#include "uncertainty/weight.hpp"
#include "report/figure.hpp"
#include "report/reproduction.hpp"
#include "report/study.hpp"
#include "simulation/ground_motion.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/progress_bar.hpp"
#include "lti/constants.hpp"

namespace rths::report::detail {

/// What every analysis needs.
struct Context {
  const Study* study = nullptr;
  std::string out_dir;          ///< absolute output folder
  FigureOptions figure_options;
  std::ostream* progress = nullptr;
  bool progress_bars = false;   ///< bars inside long analyses, on `progress` (StudyRunOptions::progress_bars)
};

/// A progress bar inside an analysis over `steps` steps, drawn on the study's progress stream when
/// the study shows bars (labelled with the analysis id), else inactive.
stability::detail::ProgressBar AnalysisBar(const AnalysisSpec& a, std::size_t steps, const Context& ctx);
/// Runs `body(name)` for each of the analysis' compensators in order, with the analysis' bar
/// (AnalysisBar) advancing over them.
template <class Body>
void ForEachCompensator(const AnalysisSpec& a, const Context& ctx, Body&& body) {
  auto bar = AnalysisBar(a, a.compensators.size(), ctx);
  for (std::size_t i = 0; i < a.compensators.size(); ++i) {
    bar.Update(i);
    body(a.compensators[i]);
  }
  bar.Update(a.compensators.size());
}

/// What an analysis produced.
struct Section {
  std::string latex;                 ///< the section, starting with \section
  std::vector<std::string> files;    ///< files written, relative to the output folder
  std::string note;                  ///< one-line result or why it was left out
  /// The analysis' numbers, written by the library's result writers (report/result_json.hpp),
  /// for summary.json's `results`; null when the analysis has none there.
  nlohmann::json results;
};

/// A `\begin{figure}` that inputs a cairolatex figure, with a caption (LaTeX) and label.
std::string FigureLatex(const FigureFiles& files, const std::string& caption_latex, const std::string& label);
/// Writes the figure and records its files in `section`.
FigureFiles AddFigure(const FigureSpec& spec, const Context& ctx, Section* section);
/// Writes `data` as `data/<stem>.csv` and records it in `section`.
void AddDataCsv(const std::string& stem, const FigureData& data, const Context& ctx, Section* section);
/// AddFigure, and the figure's table also as `data/<id>.csv` (AddDataCsv).
FigureFiles AddFigureAndData(const FigureSpec& spec, const Context& ctx, Section* section);

Section ServoResponse(const AnalysisSpec& a, const Context& ctx);
/// Fig. 7's perturbations and weights; each weight's coverage of the envelope goes into `inputs`.
Section Perturbations(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
/// Margin curves; each curve goes into `inputs` for the reproduction table.
Section MarginCurve(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section Equations(const AnalysisSpec& a, const Context& ctx);
/// Fig. 9's compensators; each compensator goes into `inputs` for the reproduction table.
Section Compensators(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section MonteCarlo(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section VirtualRths(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section Identification(const AnalysisSpec& a, const Context& ctx);
Section MinConservatism(const AnalysisSpec& a, const Context& ctx);  // analyses_conservatism.cpp
Section LoopMargins(const AnalysisSpec& a, const Context& ctx);      // analyses_loop.cpp
/// A [[loop]]'s compensator named `name` (none | lae | ic | plc | custom), built for the loop's
/// actuator through compensation::MakeLoopCompensator (analyses_loop.cpp).
struct LoopCompensatorOf {
  std::string name;
  std::optional<lti::TransferFunction> continuous;  ///< the Tustin equivalent; empty for none
  std::optional<lti::TransferFunction> discrete;    ///< C(z) at the loop's rate; empty for none
  std::string design;                               ///< "PLC, 103 steps = 25.15 ms, estimated at 4096 Hz"
};
LoopCompensatorOf BuildLoopCompensator(const model::LoopDescription& loop, const std::string& name);
Section RobustBounds(const AnalysisSpec& a, const Context& ctx);     // analyses_robust.cpp
/// `monte_carlo` on a [[loop]]: the loop file's distributions, the continuous and the
/// sampled-data test, per compensator (MDOF at lambda = 1, SDOF at each fn_hz and ratio).
Section LoopMonteCarlo(const AnalysisSpec& a, const Context& ctx);  // analyses_robust.cpp
Section Reproduction(const AnalysisSpec& a, const Context& ctx, const ReproductionSummary& summary);
/// The analysis' ground motion (ground_motion relative to the study file, scaled to pga, cut to
/// duration_s with 10 s of zeros after it, at `sample_rate_hz`, by default the study's rate).
/// Throws std::invalid_argument naming the key when it is missing or the file does not exist.
simulation::GroundMotion StudyExcitation(const AnalysisSpec& a, const Context& ctx, std::optional<double> sample_rate_hz = std::nullopt);
/// `virtual_rths` on a [[loop]]: the time-domain loop (simulation::VirtualRths) under the
/// analysis' ground motion at the loop's rate, per compensator (MDOF at lambda = 1, SDOF at each
/// fn_hz and ratio), every storey's displacement drawn (analyses_loop_simulation.cpp).
Section LoopVirtualRthsAnalysis(const AnalysisSpec& a, const Context& ctx);
/// `compensator_design`: the best designs per compensator and natural frequency (analyses_design.cpp).
Section CompensatorDesignAnalysis(const AnalysisSpec& a, const Context& ctx);
/// `evaluation`: the RTHS benchmark's procedure (simulation::EvaluateLoopRecord, as `rths
/// evaluate` runs it) for every variant ([[controller]]), case ([[loop]]) and record: the criteria
/// J1-J9 in the benchmark's table and as grouped bars, the first case's nominal tracking, the
/// tracking loop's Nyquist plot and margins, and the margins per variant and case
/// (analyses_evaluation.cpp).
Section Evaluation(const AnalysisSpec& a, const Context& ctx);

/// The compensator named none|lae|ic|plc for a servo of the study, through
/// compensation::CompensatorOptionsFor: the delay from the servo's delay_steps / delay_s /
/// estimate_delay, else the study's [defaults] delay_steps, else the servo's estimated delay.
compensation::CompensatorChoice CompensatorChoiceFor(const std::string& name, const ServoSpec& servo, const Study& study);
/// The continuous (Tustin) equivalent of CompensatorChoiceFor's compensator; nullopt for none.
std::optional<lti::TransferFunction> ContinuousCompensator(const std::string& name, const ServoSpec& servo, const Study& study);
/// The analysis' `effects` parsed (model::ActuatorEffect::Parse); a bad one throws
/// std::invalid_argument naming the analysis and the study file.
std::vector<model::ActuatorEffect> AnalysisEffects(const AnalysisSpec& a, const Context& ctx);
/// A virtual RTHS of a servo's loop (model::LoopDescription::FromServo) at one SDOF site: the
/// virtual RTHS of any loop at the study's controller rate with the compensator `compensator`
/// (kNone: none) designed on the model, and a true actuator with `effects` beyond it
/// (simulation::WithEffects; the noise effect as the only sensor noise, seed 0). Run at each ratio.
class ServoVirtualRths {
 public:
  ServoVirtualRths(const model::ServoModel& servo, const simulation::GroundMotion& excitation, const model::Structure& structure,
                   model::SpecimenTerm term, const compensation::CompensatorOptions& compensator, const std::vector<model::ActuatorEffect>& effects,
                   double sample_rate_hz);
  simulation::VirtualRthsSummary Run(double ratio) const;

 private:
  std::unique_ptr<simulation::VirtualRths> rths_;
  std::optional<simulation::PhysicalPlant> truth_;  // empty: the model is the true actuator
};
/// A sentence saying how the compensators of this servo are designed (delay, rate).
std::string CompensatorDesign(const ServoSpec& servo, const Study& study);
/// The compensators' equations (Table 2, Eqs. 17-20) for the equations analysis.
std::string CompensatorEquations(const AnalysisSpec& a, const Context& ctx);
/// "none", "LAE", "IC", "PLC".
std::string CompensatorLabel(const std::string& name);
/// The weight's name for legends: "Eq. 15 W" (Eq. 14's rule for Eq. 12's actuator; "Eq. 14 W" for
/// any other or when `servo` is null), "vertex envelope", "fitted W, order N".
std::string WeightLabel(const std::string& spec, const ServoSpec* servo = nullptr);
/// True for the paper's actuators (Eq. 12, Eq. 22): only their figures cite the paper's.
bool IsPaperServo(const ServoSpec& servo);
/// " (cf.\ Fig.~N of the paper)" for the paper's actuators, else empty.
std::string PaperFigure(const ServoSpec& servo, int figure);
/// The weight a study names for a rig's loop (a [[servo]]'s is its Eq. 1 loop): paper |
/// paper-smallest-real-part (Eq. 14 read literally) | envelope | box-envelope | fitted:N, as every
/// command chooses it (stability::ChooseLoopWeight).
uncertainty::Weight StudyWeight(const std::string& spec, const model::LoopDescription& loop);
/// The x range [Hz] of a plot over these natural frequencies: from 0 for a dense grid that starts
/// near 0, else the points' span with a margin (so that a two-point plot is not squashed against 0).
std::pair<double, double> FrequencyAxisRange(const std::vector<double>& fn_hz);
/// The top of a ratio axis [0, 1.05] brought down to a little above the largest value of the
/// figure's columns other than `x_column` (curves of a fast actuator lie flat on [0, 1]).
void FitRatioAxisTop(FigureSpec& spec, const std::string& x_column);
/// Logarithmically spaced frequencies [Hz].
std::vector<double> LogGrid(double lo_hz, double hi_hz, int points);

/// The section heading with the user's title escaped, and the caption paragraph.
std::string Heading(const AnalysisSpec& a);

/// 2 pi.
using lti::kPi;
using lti::kTwoPi;

/// The weight of an analysis that takes one: the first of `weights` (a study file's list is never
/// empty, and AnalysisSpec's default is the paper's). Throws std::invalid_argument for an empty
/// list built in code.
const std::string& FirstWeight(const AnalysisSpec& a);
/// Grey levels of the compensators' curves (distinguishable when printed in greyscale).
inline constexpr const char* kCompensatorGreys[] = {"#000000", "#505050", "#808080", "#a0a0a0"};
/// Styles the curve of `method` (0, 1, ...: nominal, robust, ...) for compensator number
/// `compensator` of a figure that draws `compensators` of them. With one compensator each method
/// takes its own style of the cycle (grey, dash and marker all differ); with several, the
/// compensator gives the grey (kCompensatorGreys) and the marker, and the method the dash
/// pattern (method + 1), so that any two curves differ in marker or in dash, whatever their grey.
void StyleCompensatorCurve(Series* series, int compensator, int compensators, int method);
/// 20 log10 of a magnitude, two decimals, never "-0.00".
std::string Db(double magnitude);
/// A CSV column-safe name: letters and digits kept, everything else '_'.
std::string ColumnSafe(const std::string& s);
/// Axis label of a specimen term's ratio, plain text and LaTeX.
std::string TermAxis(model::SpecimenTerm term);
std::string TermAxisLatex(model::SpecimenTerm term);
/// The indices of `grid` nearest to the wanted values (without duplicates).
std::vector<std::size_t> NearestIndices(const std::vector<double>& grid, const std::vector<double>& wanted);
/// LaTeX of Eq. 1 with this servo's coefficients.
std::string ServoLatex(const model::ServoModel& m);
/// An identifier in \texttt whose underscores are the typewriter font's own glyph.
std::string TypewriterId(const std::string& id);

/// Unwrapped phase [deg] along a frequency grid, starting from the principal value.
std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h);

}  // namespace rths::report::detail
