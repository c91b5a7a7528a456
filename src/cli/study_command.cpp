// `rths study FILE [--out DIR]`: runs a study file and writes its LaTeX report.

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "cli/commands.hpp"
#include "report/study.hpp"
#include "report/study_runner.hpp"

namespace rths::cli {

namespace {

struct StudyFlags {
  std::string file, out, json, latexmk = "latexmk", gnuplot = "gnuplot";
  bool no_latex = false;
  bool quiet = false;
};

void RunStudyCommand(const StudyFlags& f) {
  const report::Study study = report::LoadStudy(f.file);
  report::StudyRunOptions o;
  o.output_dir = f.out;
  o.compile = !f.no_latex;
  o.latexmk = f.latexmk;
  o.gnuplot = f.gnuplot;
  o.progress = f.quiet ? nullptr : &std::cerr;
  const report::StudySummary s = report::RunStudy(study, o);
  if (!f.json.empty()) {
    nlohmann::json j = {{"command", "study"},
                        {"study", f.file},
                        {"output_dir", s.output_dir},
                        {"tex_file", s.tex_file},
                        {"pdf_file", s.pdf_file},
                        {"compile_status", report::to_string(s.compile_status)},
                        {"analysis_time_s", s.analysis_time_s},
                        {"latex_time_s", s.latex_time_s},
                        {"total_time_s", s.total_time_s}};
    for (const auto& a : s.analyses)
      j["analyses"].push_back({{"id", a.id}, {"kind", a.kind}, {"run_time_s", a.seconds}, {"included", a.included}, {"note", a.note}});
    if (s.has_reproduction) {
      j["reproduction"] = {{"computed", s.reproduction.computed()},
                           {"agreeing", s.reproduction.agreeing()},
                           {"rows", static_cast<int>(s.reproduction.rows.size())}};
    }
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
            app.add_flag("--quiet", f->quiet, "no progress on stderr");
            app.add_option("--json", f->json, "write a JSON summary to FILE (- for stdout)");
            return [f] { RunStudyCommand(*f); };
          }};
}

}  // namespace rths::cli
