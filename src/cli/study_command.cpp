// `rths study FILE [--out DIR]`: runs a study file and writes its LaTeX report.

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "cli/commands.hpp"
#include "report/study.hpp"
#include "report/study_runner.hpp"
#include "stability/progress_bar.hpp"

namespace rths::cli {

namespace {

struct StudyFlags {
  std::string file, out, json, latexmk = "latexmk", gnuplot = "gnuplot";
  bool no_latex = false;
  bool quiet = false;
  bool force = false;
};

void RunStudyCommand(const StudyFlags& f) {
  const report::Study study = report::LoadStudy(f.file);
  report::StudyRunOptions o;
  o.output_dir = f.out;
  o.compile = !f.no_latex;
  o.latexmk = f.latexmk;
  o.gnuplot = f.gnuplot;
  o.progress = f.quiet ? nullptr : &std::cerr;
  o.progress_bars = !f.quiet && stability::detail::StderrShowsProgress();
  o.force = f.force;
  const report::StudySummary s = report::RunStudy(study, o);
  if (!f.json.empty()) {
    nlohmann::json j = {{"command", "study"}};
    j.update(nlohmann::json::parse(report::StudySummaryJson(s)));
    WriteJson(f.json, j);
  }
  if (f.json != "-") std::cout << s.FullReport();
  if (s.compile_status == report::CompileStatus::kFailed) throw std::runtime_error(s.message);
}

}  // namespace

Command StudyCommand() {
  return {"study", [](CLI::App& app) -> std::function<void()> {
            app.description("Run a study file (TOML): figures, tables and the LaTeX report");
            auto f = std::make_shared<StudyFlags>();
            app.add_option("file", f->file, "the study file, e.g. studies/paper.toml")->required();
            app.add_option("--out", f->out, "output folder (default: the study's output, else reports/<study name>)");
            app.add_flag("--no-latex", f->no_latex, "write report.tex, figures and data but do not run latexmk");
            app.add_option("--latexmk", f->latexmk, "the latexmk executable");
            app.add_option("--gnuplot", f->gnuplot, "the gnuplot executable");
            app.add_flag("--quiet", f->quiet, "no progress on stderr (step lines, and bars when stderr is a terminal)");
            app.add_flag("--force", f->force, "write into a non-empty output folder that holds no earlier run (its other files stay)");
            app.add_option("--json", f->json, "write a JSON summary to FILE (- for stdout)");
            return [f] { RunStudyCommand(*f); };
          }};
}

}  // namespace rths::cli
