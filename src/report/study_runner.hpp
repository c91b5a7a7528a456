#pragma once
/// @file
/// Runs a study: every analysis, its figures (CSV + cairolatex PDF + PNG), the LaTeX report and
/// its compilation with latexmk.

#include <ostream>
#include <string>
#include <vector>

#include "report/reproduction.hpp"
#include "report/study.hpp"

namespace rths::report {

/// Options of RunStudy.
struct StudyRunOptions {
  std::string output_dir;           // where the report goes; empty = the study's `output`, else reports/<study stem>
  bool compile = true;              // run latexmk (also requires the study's compile = true)
  std::string latexmk = "latexmk";  // the latexmk executable
  std::string gnuplot = "gnuplot";  // the gnuplot executable
  std::ostream* progress = nullptr; // one line per step (the CLI passes std::cerr); nullptr = quiet
  /// Also progress bars on `progress`: one over the analyses (with an estimate of the time left)
  /// and one inside each long analysis (margin curves, Table 1's Monte Carlo, virtual RTHS runs).
  /// The CLI sets it when stderr is a terminal (stability::detail::StderrShowsProgress).
  bool progress_bars = false;
  bool force = false;               // write into a non-empty output folder that holds no earlier run's summary.json
  /// Throws std::invalid_argument naming the field.
  void Validate() const;
};

/// How the LaTeX compilation ended.
enum class CompileStatus {
  kCompiled,   ///< report.pdf written
  kSkipped,    ///< not requested (compile = false)
  kNoLatex,    ///< latexmk not found: .tex, figures and data are written; the message says how to compile
  kFailed,     ///< latexmk failed; see report.log
};
std::string to_string(CompileStatus status);

/// Time and output of one analysis.
struct AnalysisRecord {
  std::string id;
  std::string kind;
  double seconds = 0.0;        ///< computation and figures [s]
  std::vector<std::string> files;  ///< files written, relative to the output folder
  std::string note;            ///< why it was left out, or a one-line result
  /// The analysis' numbers as JSON text (the library's result writers, report/result_json.hpp),
  /// summary.json's `results`; empty when the analysis writes none.
  std::string results_json;
};

/// The outcome of RunStudy.
struct StudySummary {
  std::string study_file;      ///< the study file as given
  std::string output_dir;
  std::string tex_file;        ///< report.tex (relative to output_dir)
  std::string pdf_file;        ///< report.pdf when compiled, else empty
  CompileStatus compile_status = CompileStatus::kSkipped;
  std::string message;         ///< compilation outcome and how to compile by hand
  std::vector<AnalysisRecord> analyses;
  bool has_reproduction = false;
  ReproductionSummary reproduction;
  double analysis_time_s = 0.0;  ///< all analyses and figures [s]
  double latex_time_s = 0.0;     ///< latexmk [s]
  double total_time_s = 0.0;
  /// Every file this run wrote, relative to output_dir (summary.json included): the files a
  /// later run into the same folder may replace.
  std::vector<std::string> written_files;
  /// One line: output, analyses, reproduction agreement, times.
  std::string BriefReport() const;
  /// One line per analysis with its time, then the compilation.
  std::string FullReport() const;
};

/// summary.json (and `rths study --json`): the summary's fields, one entry per analysis, the
/// reproduction rows and the written files, as indented JSON.
std::string StudySummaryJson(const StudySummary& summary);

/// Runs every analysis of the study, writes `<out>/report.tex`, `<out>/figures/*`,
/// `<out>/data/*` and `<out>/summary.json`, and compiles report.pdf. The output folder is
/// handled by StagedOutputFolder: a non-empty folder without an earlier run's summary.json is
/// refused unless options.force, and only the earlier run's files are replaced. Bad input throws
/// std::invalid_argument; a failed LaTeX run is a status.
StudySummary RunStudy(const Study& study, const StudyRunOptions& options = {});

}  // namespace rths::report
