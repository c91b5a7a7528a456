// The paper study end to end (speed target: < 30 s without LaTeX, < 2 min with it, on
// 2 cores), split by analysis. Baseline in the same run: the study without LaTeX on one thread
// (the margin curves of an analysis run in parallel over compensators and weights otherwise).
//
//   bench_study [studies/paper.toml] [--out DIR]

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <omp.h>

#include "report/study.hpp"
#include "report/study_runner.hpp"

using namespace rths::report;

int main(int argc, char** argv) {
  std::string file = std::string(RTHS_SOURCE_DIR) + "/studies/paper.toml";
  std::string out = (std::filesystem::temp_directory_path() / "rths_study_bench").string();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else
      file = a;
  }
  const Study study = LoadStudy(file);
  auto run = [&](bool latex, int threads, const std::string& dir) {
    omp_set_num_threads(threads);
    StudyRunOptions o;
    o.output_dir = dir;
    o.compile = latex;
    std::filesystem::remove_all(dir);
    return RunStudy(study, o);
  };
  const int threads = omp_get_num_procs();
  const StudySummary no_latex = run(false, threads, out + "/no_latex");
  const StudySummary with_latex = run(true, threads, out + "/with_latex");
  const StudySummary one_thread = run(false, 1, out + "/one_thread");
  std::printf("bench_study: %s, %d threads\n", file.c_str(), threads);
  std::printf("  %-28s %-14s %10s %12s\n", "analysis", "kind", "time [s]", "1 thread [s]");
  for (std::size_t i = 0; i < no_latex.analyses.size(); ++i)
    std::printf("  %-28s %-14s %10.3f %12.3f\n", no_latex.analyses[i].id.c_str(), no_latex.analyses[i].kind.c_str(),
                no_latex.analyses[i].seconds, one_thread.analyses[i].seconds);
  std::printf("  %-28s %-14s %10.3f %12.3f   (target < 30 s)\n", "total without LaTeX", "", no_latex.total_time_s, one_thread.total_time_s);
  std::printf("  %-28s %-14s %10.3f\n", "latexmk", "", with_latex.latex_time_s);
  std::printf("  %-28s %-14s %10.3f   (target < 120 s; %s)\n", "total with LaTeX", "", with_latex.total_time_s,
              to_string(with_latex.compile_status).c_str());
  return 0;
}
