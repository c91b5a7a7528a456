#include "report/output_folder.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <catch2/catch.hpp>

#include <unistd.h>

using rths::report::StagedOutputFolder;
namespace fs = std::filesystem;

namespace {

fs::path Fresh(const std::string& name) {
  const fs::path dir = fs::path(RTHS_BINARY_DIR) / "test_scratch" / ("output_folder_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void Write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// One run: writes the given files (and a summary.json listing them) through the staging folder.
void Run(const fs::path& out, const std::vector<std::string>& files, bool force = false) {
  StagedOutputFolder folder(out.string(), force);
  for (const auto& f : files) Write(folder.staging() / f, "new " + f);
  std::string list = "[";
  for (const auto& f : folder.Files()) list += "\"" + f + "\",";
  list += "\"summary.json\"]";
  Write(folder.staging() / "summary.json", "{\"written_files\": " + list + "}");
  folder.Install();
}

}  // namespace

TEST_CASE("A non-empty output folder without an earlier run's summary.json is refused and left as it was") {
  const fs::path root = Fresh("refuse");
  const fs::path out = root / "papers";
  Write(out / "thesis.tex", "mine");
  CHECK_THROWS_WITH(StagedOutputFolder(out.string(), false), Catch::Contains("papers") && Catch::Contains("--force"));
  CHECK(Read(out / "thesis.tex") == "mine");
  // Nothing else was written beside it: no staging folder is left.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(root)) entries += e.path() != out;
  CHECK(entries == 0);
}

TEST_CASE("With force the run writes into a user's folder and keeps the user's files") {
  const fs::path out = Fresh("force") / "papers";
  Write(out / "thesis.tex", "mine");
  Run(out, {"report.tex", "figures/a.csv"}, /*force=*/true);
  CHECK(Read(out / "thesis.tex") == "mine");
  CHECK(Read(out / "report.tex") == "new report.tex");
  CHECK(fs::exists(out / "figures" / "a.csv"));
}

TEST_CASE("A second run replaces only what the first run wrote") {
  const fs::path out = Fresh("rerun") / "report";
  Run(out, {"report.tex", "figures/old_figure.csv", "data/table.csv"});
  Write(out / "notes.txt", "the user's notes");
  Write(out / "figures" / "by_hand.svg", "the user's drawing");
  Run(out, {"report.tex", "figures/new_figure.csv"});
  CHECK(Read(out / "notes.txt") == "the user's notes");
  CHECK(Read(out / "figures" / "by_hand.svg") == "the user's drawing");
  CHECK(fs::exists(out / "figures" / "new_figure.csv"));
  CHECK_FALSE(fs::exists(out / "figures" / "old_figure.csv"));  // the first run's, not written again
  CHECK_FALSE(fs::exists(out / "data"));                         // the first run's folder, now empty
}

TEST_CASE("An earlier summary.json that names paths outside the folder removes nothing outside it") {
  const fs::path root = Fresh("outside");
  const fs::path out = root / "report";
  Write(root / "precious.txt", "keep");
  Write(out / "summary.json", "{\"written_files\": [\"../precious.txt\", \"/etc/hostname\"]}");
  Run(out, {"report.tex"});
  CHECK(Read(root / "precious.txt") == "keep");
}

TEST_CASE("Staging folders of interrupted runs into the same folder are removed but a live run's stays") {
  const fs::path root = Fresh("stale");
  const fs::path out = root / "report";
  // A pid above the kernel's limit (pid_max <= 4194304) is no running process.
  const fs::path stale = root / "report.partial-999999999";
  const fs::path live = root / ("report.partial-" + std::to_string(::getppid()));
  const fs::path other = root / "other.partial-999999999";
  Write(stale / "report.tex", "interrupted");
  Write(live / "report.tex", "running");
  Write(other / "report.tex", "another study");
  Run(out, {"report.tex"});
  CHECK_FALSE(fs::exists(stale));
  CHECK(fs::exists(live));
  CHECK(fs::exists(other));
}

TEST_CASE("A run that fails before Install leaves no staging folder and no output folder") {
  const fs::path root = Fresh("fail");
  const fs::path out = root / "report";
  {
    StagedOutputFolder folder(out.string(), false);
    Write(folder.staging() / "report.tex", "half");
  }
  CHECK_FALSE(fs::exists(out));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(root)) entries += e.is_directory();
  CHECK(entries == 0);
}
