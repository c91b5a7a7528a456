#pragma once
/// @file
/// Study files (TOML): what to analyse and which figures and tables to produce.
///
/// A study has a `[study]` table (title, author, abstract, output folder, compile), optional
/// `[defaults]` (damping_ratio, sample_rate_hz, delay_steps), one `[[servo]]` table per servo
/// model (name, preset or coefficients, uncertainty), `[[loop]]` tables (loop files),
/// `[[controller]]` tables (variants of loops an evaluation compares) and one `[[analysis]]` table per section of
/// the report (kind, id, title, caption and the kind's own keys). LoadStudy rejects unknown keys
/// and wrong types with the key's name, the file and the line.

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/loop_description.hpp"
#include "model/servo_model.hpp"
#include "model/structure.hpp"

namespace rths::report {

/// A `[[servo]]` table.
struct ServoSpec {
  std::string name;            ///< referenced by analyses (`servo = "NAME"`)
  std::string preset;          ///< tang2018 | experimental, or empty when coefficients were given
  std::array<double, 4> coefficients{};  ///< {a3, a2, a1, a0} of Eq. (1)
  double uncertainty = 0.10;   ///< relative half-width of the parameter box (Eq. 13)
  int delay_steps = 0;         ///< compensator design delay [samples]; 0 = the study default
  double delay_s = 0.0;        ///< compensator design delay [s] when > 0 (LAE as is, IC/PLC rounded to steps)
  bool estimate_delay = false; ///< design delay = the servo's estimated delay tau, unrounded for LAE (Section 4.1; reproduces Eq. 17)
  model::ServoModel Model() const;
};

/// What an analysis computes and how the report shows it.
enum class AnalysisKind {
  kServoResponse,   ///< Fig. 6: servo frequency response with the 16 vertices of the box
  kPerturbations,   ///< Fig. 7: normalised perturbations, weights and the vertex envelope (of a [[servo]], or of any loop = "NAME")
  kMarginCurve,     ///< Figs. 8, 10, 13, 17-19: nominal, robust (per weight) and exact parametric margins
  kEquations,       ///< Eq. 13, 15 (and the compensators' Eqs. 17-20 when available) typeset from the symbolic model
  kCompensators,    ///< Fig. 9: the compensators, discrete vs Tustin
  kMonteCarlo,      ///< Table 1: Monte Carlo unstable probabilities beside the paper's
  kVirtualRths,     ///< Figs. 14-16: virtual RTHS time histories; on a [[loop]] (loop = "NAME") every storey's displacement
  kIdentification,  ///< the measured-data loop: residuals, diagnosis, margins before and after
  kLoopMargins,     ///< margins of a [[loop]] (any actuator, exact delay, MDOF): table, Nyquist and margin figures
  kRobustBounds,    ///< certified lower / upper bounds of a [[loop]]'s margins over its box, and its Monte Carlo
  kMinConservatism, ///< conservatism of the paper, envelope and fitted weights against the exact margin, all three terms
  kReproduction,    ///< the reproduction table and the paper's contradictions
  kSoftware,        ///< the software versions used
  kCompensatorDesign,  ///< compensators tuned for the largest certified margin under constraints
  kEvaluation,      ///< the RTHS benchmark's procedure (`rths evaluate`) over [[loop]]s and [[controller]] variants: J1-J9, margins
};
std::string to_string(AnalysisKind kind);
/// Parses the `kind` key; throws std::invalid_argument listing the accepted kinds.
AnalysisKind ParseAnalysisKind(const std::string& text);
std::vector<std::string> AnalysisKindNames();

/// An `[[analysis]]` table. Fields not used by the kind keep their defaults (LoadStudy rejects
/// keys that the kind does not accept).
struct AnalysisSpec {
  AnalysisKind kind = AnalysisKind::kMarginCurve;
  std::string id;               ///< file stem of its figure(s): [A-Za-z0-9_-]+, unique in the study
  std::string title;            ///< section title (plain text, escaped for LaTeX)
  std::string caption;          ///< figure caption / paragraph (plain text, escaped)
  std::string servo;            ///< name of a [[servo]]
  model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  std::vector<double> fn_hz;    ///< natural frequencies [Hz] (array, or {start, stop, count})
  std::vector<std::string> weights{"paper"};       ///< paper | envelope | fitted:N
  std::vector<std::string> compensators{"none"};   ///< none | lae | ic | plc
  bool parametric = true;       ///< also the exact parametric margin (Edge Theorem)
  bool nominal = true;          ///< draw the nominal margin
  double frequency_min_hz = 0.01;   ///< frequency axis of response figures [Hz]
  double frequency_max_hz = 1000.0;
  int points = 400;             ///< points of response figures
  int samples = 10000;          ///< Monte Carlo samples per case
  std::uint64_t seed = 1;       ///< Monte Carlo / noise seed
  std::vector<double> ratios;   ///< specimen ratios of time histories
  std::string ground_motion;    ///< AT2 file (relative to the study file, or with ${shared}/)
  /// identification: a lab record (text or .mat, relative to the study file) instead of a virtual
  /// one, read as identification::MeasuredDataOptions says: its columns (names, or 1-based indices
  /// `#N`; .mat variables), their scales, the sample rate of a record without a time column, and
  /// the command's intersample behaviour (zoh | foh | bl).
  std::string data;
  std::string time_column;      ///< empty: a column named `time` if there is one, else row / sample rate
  std::string command_column = "command", measured_column = "measured";
  std::string force_column;     ///< the specimen force; empty: not read
  double command_scale = 1.0, measured_scale = 1.0, force_scale = 1.0;
  double record_sample_rate_hz = 0.0;  ///< key sample_rate_hz [Hz]; 0: not given
  std::string intersample = "zoh";
  /// identification: the model structure (identification::IdentifyOptions::model): `four-pole`
  /// (Eq. 1 and the diagnosis of missing effects, the default), `auto` (the ladder, chosen by
  /// held-out validation), `lag-delay` or `tf:NP,NZ[+delay]`.
  std::string model = "four-pole";
  /// identification: where a structure other than four-pole is fitted (IdentifyOptions::domain):
  /// `auto` (the frequency domain when the record's estimate has a usable band), `frequency` or `time`.
  std::string domain = "auto";
  double pga = 1.0;             ///< peak ground acceleration [m/s^2]
  double duration_s = 0.0;      ///< simulated duration [s]; 0 = the whole record
  std::vector<std::string> effects;  ///< actuator effects of the "true actuator" (identification, virtual_rths)
  std::string loop;             ///< name of a [[loop]] (loop_margins, robust_bounds, and monte_carlo / virtual_rths on a loop)
  /// compensator_design's constraints (design::DesignConstraints; infinite = not imposed).
  double max_pole_radius = std::numeric_limits<double>::infinity();
  double max_hf_gain = std::numeric_limits<double>::infinity();
  double max_tracking_error = std::numeric_limits<double>::infinity();
  double tracking_band_hz = 20.0;
  std::vector<double> box_sigmas;  ///< robust_bounds of an MDOF loop: the box half-widths [sigma] of the figure
  /// evaluation: the cases (names of MDOF [[loop]]s), the records (files relative to the study
  /// file: PEER .AT2 in g), each multiplied by ground_motion_scale or, when scale_to_pga, scaled to
  /// a PGA of `pga`; `trials` per case and record (trial 1 nominal, then plants drawn with `seed`),
  /// with the loops' [instrumentation] or ideal sensors; the variants compared (names of
  /// [[controller]] tables; empty: the loops as they are); `certified`: also the certified bounds of
  /// the margins over the box (`rths evaluate --certified`); growth_threshold_per_s: the verdict's
  /// (`--growth-threshold`: sensor noise keeps a stable loop ringing at its floor, whose fitted
  /// growth rate is near 0 from either side).
  std::vector<std::string> loops;
  std::vector<std::string> ground_motions;
  double ground_motion_scale = 1.0;
  bool scale_to_pga = false;
  int trials = 1;
  bool instrumentation = true;
  std::vector<std::string> controllers;
  bool certified = false;
  double growth_threshold_per_s = 0.0;
  int line = 0;                 ///< line of the table in the study file
};

/// A `[[controller]]` table: one variant of an evaluation's loops. `file` names a loop file
/// (relative to the study file) whose `[controller]` replaces each loop's, or the table holds the
/// `[controller]` keys itself (feedback, feedforward, sample_rate_hz, discretisation; without a
/// rate the controller runs at each loop's); `compensator` (none |
/// lae | ic | plc) replaces each loop's series compensator, designed for the variant's loop as
/// the loop analyses design it. A key left out keeps each loop's own (a table of a name alone is
/// the loops as they are, the baseline of a comparison).
struct ControllerSpec {
  std::string name;
  std::string file;  ///< as given; empty: each loop keeps its own [controller]
  std::optional<model::ControllerDescription> controller;  ///< the file's [controller], or the inline one
  std::string compensator;  ///< empty: each loop keeps its own [compensator]
  /// `loop` with this variant's controller and compensator kind (Validate()d; messages name the
  /// loop file and the variant). Throws std::invalid_argument.
  model::LoopDescription Apply(const model::LoopDescription& loop) const;
};

/// A `[[loop]]` table: `name`, and `file = "loop.toml"` (relative to the study file) or the
/// loop-file tables inline (parameters, actuator, structure, specimen, compensator, ...).
struct LoopSpec {
  std::string name;
  model::LoopDescription description;
};

/// A whole study.
struct Study {
  std::string file;             ///< the study file as given
  std::string directory;        ///< folder of the study file (relative paths start here)
  std::string title = "RTHS robust stability study";
  std::string author;
  std::string abstract;
  std::string output;           ///< output folder; empty = reports/<file stem>
  bool compile = true;          ///< compile report.tex with latexmk
  std::string template_file;    ///< LaTeX template; empty = the built-in reports/template/report.tex
  double damping_ratio = 0.02;  ///< structural damping ratio xi (Section 3.2)
  double sample_rate_hz = 2000.0;  ///< controller rate [Hz] (Section 4.1)
  int delay_steps = 0;          ///< default compensator delay [samples]; 0 = each servo's estimated delay (compensation::CompensatorOptionsFor)
  std::vector<ServoSpec> servos;
  std::vector<LoopSpec> loops;
  std::vector<ControllerSpec> controllers;
  std::vector<AnalysisSpec> analyses;
  const LoopSpec& Loop(const std::string& name) const;
  const ControllerSpec& Controller(const std::string& name) const;
  const ServoSpec& Servo(const std::string& name) const;
};

/// Reads and validates a study file. Throws std::invalid_argument naming the file, the line and
/// the key for a syntax error, an unknown key, a wrong type or an out-of-range value.
Study LoadStudy(const std::string& path);
/// The same from text (`file` names it in messages; relative paths start at `directory`).
Study ParseStudy(const std::string& text, const std::string& file, const std::string& directory = ".");

}  // namespace rths::report
