#pragma once
/// @file
/// The analyses of a study, each writing its figures and returning its LaTeX section. Internal to
/// the report module (study_runner.cpp dispatches on AnalysisSpec::kind).

#include <ostream>
#include <complex>
#include <string>
#include <vector>

#include <optional>

#include "compensation/compensator_settings.hpp"
#include "lti/transfer_function.hpp"
#include "report/figure.hpp"
#include "report/reproduction.hpp"
#include "report/study.hpp"
#include "simulation/ground_motion.hpp"

namespace rths::report::detail {

/// What every analysis needs.
struct Context {
  const Study* study = nullptr;
  std::string out_dir;          ///< absolute output folder
  FigureOptions figure_options;
  std::ostream* progress = nullptr;
};

/// What an analysis produced.
struct Section {
  std::string latex;                 ///< the section, starting with \section
  std::vector<std::string> files;    ///< files written, relative to the output folder
  std::string note;                  ///< one-line result or why it was left out
};

/// A `\begin{figure}` that inputs a cairolatex figure, with a caption (LaTeX) and label.
std::string FigureLatex(const FigureFiles& files, const std::string& caption_latex, const std::string& label);
/// Writes the figure and records its files in `section`.
FigureFiles AddFigure(const FigureSpec& spec, const Context& ctx, Section* section);

Section ServoResponse(const AnalysisSpec& a, const Context& ctx);
Section Perturbations(const AnalysisSpec& a, const Context& ctx);
Section MarginCurve(const AnalysisSpec& a, const Context& ctx);
Section Equations(const AnalysisSpec& a, const Context& ctx);
Section Compensators(const AnalysisSpec& a, const Context& ctx);
Section MonteCarlo(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section VirtualRths(const AnalysisSpec& a, const Context& ctx, ReproductionInputs* inputs);
Section Identification(const AnalysisSpec& a, const Context& ctx);
Section MinConservatism(const AnalysisSpec& a, const Context& ctx);  // analyses_conservatism.cpp
Section LoopMargins(const AnalysisSpec& a, const Context& ctx);      // analyses_loop.cpp
Section Reproduction(const AnalysisSpec& a, const Context& ctx, const ReproductionSummary& summary);
/// The analysis' ground motion (ground_motion relative to the study file, scaled to pga, cut to
/// duration_s with 10 s of zeros after it, at the study's rate). Throws std::invalid_argument
/// naming the key when it is missing or the file does not exist.
simulation::GroundMotion StudyExcitation(const AnalysisSpec& a, const Context& ctx);
/// Issue 15: the best designs per compensator and natural frequency (analyses_design.cpp).
Section CompensatorDesignAnalysis(const AnalysisSpec& a, const Context& ctx);

/// The compensator named none|lae|ic|plc for a servo of the study, through
/// compensation::CompensatorOptionsFor: the delay from the servo's delay_steps / delay_s /
/// estimate_delay, else the study's [defaults] delay_steps, else the servo's estimated delay.
compensation::CompensatorChoice CompensatorChoiceFor(const std::string& name, const ServoSpec& servo, const Study& study);
/// The continuous (Tustin) equivalent of CompensatorChoiceFor's compensator; nullopt for none.
std::optional<lti::TransferFunction> ContinuousCompensator(const std::string& name, const ServoSpec& servo, const Study& study);
/// A sentence saying how the compensators of this servo are designed (delay, rate).
std::string CompensatorDesign(const ServoSpec& servo, const Study& study);
/// The compensators' equations (Table 2, Eqs. 17-20) for the equations analysis.
std::string CompensatorEquations(const AnalysisSpec& a, const Context& ctx);
/// "none", "LAE", "IC", "PLC".
std::string CompensatorLabel(const std::string& name);
/// The weight's name for legends: "Eq. 15 W", "vertex envelope", "fitted W (order N)".
std::string WeightLabel(const std::string& spec);
/// The indices of the frequencies of `grid` nearest to the wanted ones (without duplicates).
std::vector<std::size_t> NearestIndices(const std::vector<double>& grid, const std::vector<double>& wanted);
/// Logarithmically spaced frequencies [Hz].
std::vector<double> LogGrid(double lo_hz, double hi_hz, int points);

/// The section heading with the user's title escaped, and the caption paragraph.
std::string Heading(const AnalysisSpec& a);

/// Unwrapped phase [deg] along a frequency grid, starting from the principal value.
std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h);

}  // namespace rths::report::detail
