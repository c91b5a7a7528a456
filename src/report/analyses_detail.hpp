#pragma once
/// @file
/// The analyses of a study, each writing its figures and returning its LaTeX section. Internal to
/// the report module (study_runner.cpp dispatches on AnalysisSpec::kind).

#include <ostream>
#include <complex>
#include <string>
#include <vector>

#include <optional>

#include "lti/transfer_function.hpp"
#include "report/figure.hpp"
#include "report/reproduction.hpp"
#include "report/study.hpp"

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
  bool included = true;              ///< false: not available in this build (latex explains it)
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
Section RobustBounds(const AnalysisSpec& a, const Context& ctx);     // analyses_robust.cpp
Section Reproduction(const AnalysisSpec& a, const Context& ctx, const ReproductionSummary& summary);

/// True when this build has the compensators (issue 3).
bool HaveCompensation();
/// The continuous (Tustin) compensator named none|lae|ic|plc for a servo of the study: delay from
/// the servo's delay_s / estimate_delay / delay_steps, else the study's delay_steps. nullopt for
/// none. Throws std::invalid_argument when the compensators are not in this build.
std::optional<lti::TransferFunction> ContinuousCompensator(const std::string& name, const ServoSpec& servo, const Study& study);
/// A sentence saying how the compensators of this servo are designed (delay, rate).
std::string CompensatorDesign(const ServoSpec& servo, const Study& study);
/// The compensators' equations (Table 2, Eqs. 17-20) for the equations analysis; a note when
/// the compensators are not in this build.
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
/// A section for an analysis this build cannot run.
Section Unavailable(const AnalysisSpec& a, const std::string& what);

/// Unwrapped phase [deg] along a frequency grid, starting from the principal value.
std::vector<double> UnwrappedPhaseDeg(const std::vector<std::complex<double>>& h);

}  // namespace rths::report::detail
