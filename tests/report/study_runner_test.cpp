#include "report/study_runner.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <random>
#include <sstream>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include "identification/model_structure.hpp"
#include "identification/virtual_lab.hpp"
#include "model/rths_loop.hpp"
#include "report/analyses_detail.hpp"
#include "report/paper_reference.hpp"
#include "stability/margins.hpp"
#include "uncertainty/weight.hpp"
#include <algorithm>
#include <vector>

using namespace rths;
using namespace rths::report;
namespace fs = std::filesystem;

namespace {

std::string Slurp(const std::string& command) {
  std::string out;
  if (FILE* p = popen(command.c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    pclose(p);
  }
  return out;
}

std::string FirstLine(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  return line;
}

/// The agreement column of the reproduction row of `id` in pdftotext -layout output: the first
/// of yes / no / n/a after the id on its line; empty when the row is missing.
std::string AgreementInPdf(const std::string& text, const std::string& id) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto at = line.find(id);
    if (at == std::string::npos) continue;
    const std::string rest = line.substr(at + id.size());
    if (!rest.empty() && rest[0] != ' ') continue;  // a longer id with this prefix
    std::istringstream tokens(rest);
    std::string t;
    while (tokens >> t)
      if (t == "yes" || t == "no" || t == "n/a") return t;
    return "?";
  }
  return "";
}

/// Agreement with a printed value at its printed precision: half a unit of the last digit.
bool RoundsTo(double ours, double printed, double unit) { return std::fabs(ours - printed) <= 0.5 * unit + 1e-9 * std::fabs(printed); }

double Nominal(const char* preset, model::SpecimenTerm term, double fn) {
  const model::RthsLoop loop({fn, 0.02}, term, model::ServoModel::Preset(preset));
  return stability::ComputeNominalMargin(loop.Affine()).ratio;
}
double RobustPaperWeight(const char* preset, model::SpecimenTerm term, double fn) {
  const auto servo = model::ServoModel::Preset(preset);
  const model::RthsLoop loop({fn, 0.02}, term, servo);
  return stability::ComputeRobustMargin(loop, uncertainty::PaperWeight(servo)).ratio;
}

struct PaperRun {
  fs::path out;
  StudySummary summary;
  std::string text;  // pdftotext -layout of report.pdf
};

const PaperRun& RunPaperOnce() {
  static const PaperRun run = [] {
    PaperRun r;
    // One folder per process: ctest runs the test cases of this executable in parallel.
    r.out = fs::path(RTHS_BINARY_DIR) / "test_output" / ("paper_study-" + std::to_string(::getpid()));
    fs::remove_all(r.out);
    const Study study = LoadStudy(std::string(RTHS_SOURCE_DIR) + "/studies/paper.toml");
    StudyRunOptions o;
    o.output_dir = r.out.string();
    r.summary = RunStudy(study, o);
    if (r.summary.compile_status == CompileStatus::kCompiled)
      r.text = Slurp("pdftotext -layout '" + (r.out / "report.pdf").string() + "' -");
    return r;
  }();
  return run;
}


/// Runs an inline study into a fresh folder test_output/<name>-<pid> with latexmk left out.
StudySummary RunInlineWithoutLatex(const std::string& toml, const std::string& name, fs::path* out) {
  *out = fs::path(RTHS_BINARY_DIR) / "test_output" / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(*out);
  StudyRunOptions o;
  o.output_dir = out->string();
  o.latexmk = "/nonexistent/latexmk";
  return RunStudy(ParseStudy(toml, "inline.toml"), o);
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}


// A fresh output folder for one test's study, removed when the test ends.
struct ScratchOutput {
  fs::path path;
  explicit ScratchOutput(const std::string& name)
      : path(fs::path(RTHS_BINARY_DIR) / "test_output" / (name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
  }
  ~ScratchOutput() { fs::remove_all(path); }
  // Runs an inline study into the folder (LaTeX not compiled unless the study asks).
  StudySummary Run(const std::string& toml, std::ostream* progress = nullptr, const std::string& directory = ".") const {
    StudyRunOptions o;
    o.output_dir = path.string();
    o.progress = progress;
    return RunStudy(ParseStudy(toml, "inline.toml", directory), o);
  }
};

// The rows of the report's table labelled `label` that start with one of `first_cells`; each must
// carry a sampled-data fraction (a Monte Carlo row without one has "--" there).
int MonteCarloRows(const std::string& tex, const std::string& label, std::initializer_list<const char*> first_cells) {
  const auto at = tex.find(label);
  REQUIRE(at != std::string::npos);
  const std::string table = tex.substr(at, tex.find("\\end{tabular}", at) - at);
  int rows = 0;
  for (const char* cell : first_cells) {
    const std::string start = std::string("\n") + cell + " &";
    for (std::size_t p = table.find(start); p != std::string::npos; p = table.find(start, p + 1)) {
      ++rows;
      CHECK(table.substr(p, table.find('\n', p + 1) - p).find("& -- &") == std::string::npos);
    }
  }
  return rows;
}

// One legend entry of a figure's gnuplot script and what tells it apart in print, whatever its
// grey: a band its fill; bars their fill and its colour; points their marker (and colour); a line
// its dash and marker, or without a marker its dash, colour and width.
struct LegendEntry {
  std::string title;
  std::string look;
  bool line = false;
  bool marker = false;
};

// The value after `key` in a plot item, up to the next space ("" when absent).
std::string ItemField(const std::string& item, const std::string& key) {
  const auto at = item.find(key);
  if (at == std::string::npos) return "";
  const auto start = at + key.size();
  return item.substr(start, item.find(' ', start) - start);
}

// The legend entries of each plot command of a figure's script (both terminals, every panel).
std::vector<std::vector<LegendEntry>> LegendEntries(const std::string& script) {
  std::vector<std::vector<LegendEntry>> plots;
  std::istringstream in(script);
  std::string line, command;
  while (std::getline(in, line)) {
    if (command.empty() && line.rfind("plot ", 0) != 0) continue;
    command += line + "\n";
    if (!line.empty() && line.back() == '\\') continue;
    std::vector<LegendEntry> entries;
    const std::string separator = ", \\\n";
    for (std::size_t start = 0; start < command.size();) {
      const auto end = std::min(command.find(separator, start), command.size());
      const std::string item = command.substr(start, end - start);
      start = end + separator.size();
      const auto t = item.find(" title '");
      if (t == std::string::npos) continue;
      LegendEntry e;
      e.title = item.substr(t + 8, item.find('\'', t + 8) - t - 8);
      const std::string colour = ItemField(item, "rgb '").substr(0, 7);
      const std::string point = ItemField(item, " pt ");
      if (item.find("filledcurves") != std::string::npos) {
        e.look = "band " + colour;
      } else if (item.find(" with boxes ") != std::string::npos) {
        const auto fs = item.find(" fs ");
        e.look = "bars " + colour + " " + item.substr(fs, item.find(" border", fs) - fs);
      } else if (item.find(" with points ") != std::string::npos) {
        e.look = "points pt " + point + " " + colour;
      } else {
        e.line = true;
        e.marker = !point.empty();
        e.look = "line dt " + ItemField(item, " dt ") + (e.marker ? " pt " + point : " " + colour + " lw " + ItemField(item, " lw "));
      }
      entries.push_back(e);
    }
    plots.push_back(entries);
    command.clear();
  }
  return plots;
}

// Checks every figure of a study's output for print: within each plot no two legend entries
// look alike in greyscale; every legend's box is opaque and widened beyond gnuplot's estimate, a
// legend beside the plot stands right of the plot's margin; a lambda reaches LaTeX as \lambda.
// Returns the number of figures checked.
int CheckFiguresForPrint(const fs::path& out) {
  int figures = 0;
  for (const auto& entry : fs::directory_iterator(out / "figures")) {
    if (entry.path().extension() != ".gp") continue;
    ++figures;
    INFO(entry.path().filename().string());
    const std::string script = ReadText(entry.path());
    for (const auto& plot : LegendEntries(script))
      for (std::size_t i = 0; i < plot.size(); ++i)
        for (std::size_t j = i + 1; j < plot.size(); ++j) {
          INFO("'" << plot[i].title << "' and '" << plot[j].title << "' both draw " << plot[i].look);
          CHECK(plot[i].look != plot[j].look);
        }
    std::istringstream lines(script);
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("set key ", 0) != 0) continue;
      INFO(line);
      CHECK(line.find(" box opaque ") != std::string::npos);
      CHECK(std::stoi(ItemField(line + " ", " width ")) >= 1);
      if (line.rfind("set key at screen ", 0) == 0) {
        std::string margin;
        std::getline(lines, margin);
        REQUIRE(margin.rfind("set rmargin at screen ", 0) == 0);
        CHECK(std::stod(margin.substr(22)) < std::stod(line.substr(18)));
      }
    }
    fs::path tex = entry.path();
    tex.replace_extension(".tex");
    if (!fs::exists(tex)) continue;
    const std::string latex = ReadText(tex);
    for (auto at = latex.find("lambda"); at != std::string::npos; at = latex.find("lambda", at + 1)) {
      INFO(latex.substr(at > 20 ? at - 20 : 0, 40));
      CHECK((at > 0 && latex[at - 1] == '\\'));
    }
  }
  return figures;
}

}  // namespace

static void PaperPdfHoldsEveryReproductionRow() {
  const PaperRun& run = RunPaperOnce();
  REQUIRE(run.summary.compile_status == CompileStatus::kCompiled);
  REQUIRE(fs::file_size(run.out / "report.pdf") > 10000);
  REQUIRE(!run.text.empty());
  for (const auto& claim : PaperClaims()) {
    INFO(claim.id);
    CHECK(AgreementInPdf(run.text, claim.id) != "");
    CHECK(AgreementInPdf(run.text, claim.id) != "?");
  }
  CHECK(run.text.find("Where the paper contradicts itself") != std::string::npos);
  CHECK(run.text.find("Software versions") != std::string::npos);
  // Nothing runs off the page: LaTeX reports every box wider than the text (the loop transfer
  // functions and the software table did).
  std::ifstream log(run.out / "report.log");
  REQUIRE(log);
  std::string line, overfull;
  while (std::getline(log, line))
    if (line.rfind("Overfull \\hbox", 0) == 0) overfull += line + "\n";
  CHECK(overfull == "");
}

static void PaperAgreementMatchesTheToolkit() {
  const PaperRun& run = RunPaperOnce();
  REQUIRE(!run.text.empty());
  const auto eq12 = model::ServoModel::Preset("tang2018");
  std::map<std::string, bool> expected;
  // Eq. 13 prints the box bounds of Eq. 12 to four significant digits.
  expected["eq13_a3_min"] = RoundsTo(0.9 * eq12.a3(), 643.1, 0.1);
  expected["eq13_a0_max"] = RoundsTo(1.1 * eq12.a0(), 6.225e9, 0.001e9);
  // Eq. 15 prints p = 221.11.
  expected["eq15_pole"] = RoundsTo(uncertainty::PaperWeightPole(eq12, uncertainty::PaperWeightPoleRule::kLeastDampedPair), 221.11, 0.01);
  // Section 5.2 prints p_kn = 0.15 and p_ku = 0.11 for Eq. 22 at 5 Hz.
  expected["s52_nominal_5hz"] = RoundsTo(Nominal("experimental", model::SpecimenTerm::kStiffness, 5.0), 0.15, 0.01);
  expected["s52_robust_5hz"] = RoundsTo(RobustPaperWeight("experimental", model::SpecimenTerm::kStiffness, 5.0), 0.11, 0.01);
  // Section 6.1: more than 63 % of the mass at 20 Hz (nominal); Section 6.2: more than 76 % of the damping at 20 Hz (robust).
  expected["s61_mass_nominal_20hz"] = Nominal("tang2018", model::SpecimenTerm::kMass, 20.0) > 0.63;
  expected["s62_damping_robust_20hz"] = RobustPaperWeight("tang2018", model::SpecimenTerm::kDamping, 20.0) > 0.76;
  // Section 3.2: less than 10 % of the stiffness above 6 Hz (nominal, Eq. 12).
  double max_above_6 = 0.0;
  for (double fn = 6.0; fn <= 20.0; fn += 0.5) max_above_6 = std::max(max_above_6, Nominal("tang2018", model::SpecimenTerm::kStiffness, fn));
  expected["s32_below_10pct_above_6hz"] = max_above_6 < 0.10;
  for (const auto& [id, agrees] : expected) {
    INFO(id);
    CHECK(AgreementInPdf(run.text, id) == (agrees ? "yes" : "no"));
  }
}

static void PaperFiguresHaveTheirColumns() {
  const PaperRun& run = RunPaperOnce();
  const fs::path fig = run.out / "figures";
  const std::map<std::string, std::string> header_starts = {
      {"fig06_servo_response", "frequency_hz,vertex00_magnitude_db,vertex00_phase_deg,"},
      {"fig07_perturbations", "frequency_hz,vertex00_db,"},
      {"fig08_stiffness", "fn_hz,nominal_none,robust_paper_none,parametric_none,robust_envelope_none"},
      {"fig17_mass", "fn_hz,nominal_none,robust_paper_none,parametric_none,robust_envelope_none"},
      {"fig19_damping", "fn_hz,nominal_none,robust_paper_none,parametric_none,robust_envelope_none"},
  };
  for (const auto& [id, header] : header_starts) {
    INFO(id);
    for (const char* ext : {".csv", ".gp", ".tex", ".pdf", ".png"}) {
      REQUIRE(fs::exists(fig / (id + ext)));
      CHECK(fs::file_size(fig / (id + ext)) > 0);
    }
    CHECK(FirstLine(fig / (id + ".csv")).rfind(header, 0) == 0);
  }
  CHECK(FirstLine(fig / "fig07_perturbations.csv").find("envelope_db,weight_paper_db") != std::string::npos);
  CHECK(FirstLine(fig / "fig06_servo_response.csv").find("nominal_magnitude_db,nominal_phase_deg") != std::string::npos);
  for (const auto& a : run.summary.analyses) {
    INFO(a.id);
    for (const auto& f : a.files) CHECK(fs::file_size(run.out / f) > 0);
  }
}

TEST_CASE("Without latexmk the study still writes the .tex, figures and data and says how to compile") {
  const fs::path out = fs::path(RTHS_BINARY_DIR) / "test_output" / ("no_latex-" + std::to_string(::getpid()));
  fs::remove_all(out);
  const Study study = ParseStudy(R"(
[study]
title = "No TeX here & 100 % escaped"
[[servo]]
name = "eq12"
preset = "tang2018"
[[analysis]]
kind = "margin_curve"
id = "k"
fn_hz = [1, 5, 10]
parametric = false
)",
                                 "inline.toml");
  StudyRunOptions o;
  o.output_dir = out.string();
  o.latexmk = "/nonexistent/latexmk";
  const StudySummary s = RunStudy(study, o);
  CHECK(s.compile_status == CompileStatus::kNoLatex);
  CHECK_THAT(s.message, Catch::Contains("latexmk -pdf report.tex"));
  CHECK(fs::exists(out / "report.tex"));
  CHECK(fs::exists(out / "figures" / "k.csv"));
  CHECK(fs::exists(out / "summary.json"));
  std::ifstream tex(out / "report.tex");
  const std::string t((std::istreambuf_iterator<char>(tex)), std::istreambuf_iterator<char>());
  CHECK(t.find("No TeX here \\& 100 \\% escaped") != std::string::npos);
}

TEST_CASE("A virtual_rths analysis runs every natural frequency it names") {
  const ScratchOutput out("every_fn");
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const StudySummary s = out.Run(R"(
[study]
title = "two natural frequencies"
compile = false
[[servo]]
name = "eq22"
preset = "experimental"
[[analysis]]
kind = "virtual_rths"
id = "vr"
servo = "eq22"
fn_hz = [5, 15]
ratios = [0.05]
compensators = ["none", "lae"]
ground_motion = ")" + gm + R"("
duration_s = 2
)",
                                  nullptr, "/");
  REQUIRE(s.analyses.size() == 1);
  CHECK(s.analyses[0].note == "4 runs");  // 2 natural frequencies x 2 compensators x 1 ratio
  std::ifstream csv(out.path / "figures" / "vr.csv");
  std::string header;
  std::getline(csv, header);
  for (const char* column : {"achieved_mm_none_fn5_p005", "achieved_mm_none_fn15_p005", "achieved_mm_lae_fn15_p005"})
    CHECK_THAT(header, Catch::Contains(column));
}

TEST_CASE("An identification analysis reads a controller export with a preamble through the study's reader keys") {
  // A virtual lab's record written as an MTS controller exports it: a preamble with the rate, a
  // counter and a wall clock, channels in volts (10 mm/V), an event column, no time column.
  const auto servo = model::ServoModel::Preset("experimental");
  identification::VirtualLabOptions lab;
  lab.duration_s = 60.0;
  const auto record = identification::GenerateVirtualLabRecord(servo, {}, lab);
  const ScratchOutput out("identification_export"), in("identification_export_data");
  fs::create_directories(in.path);
  const fs::path data = in.path / "export.txt";
  {
    std::ofstream f(data);
    f << "Header Size:  7\nVersion:  2\nSampling Interval:  0.0009765625\nSampling Rate:  1024\nSample Count:  " << record.size()
      << "\nDevice Serial Number:  0\nSample Number, Date/Time, CHANNEL0, CHANNEL1, Events\n";
    char line[160];
    for (std::size_t k = 0; k < record.size(); ++k) {
      std::snprintf(line, sizeof line, "%10zu,   06/29/2022 04:08:40.903 PM, %.8f, %.8f%s\n", k + 1, record.measured[k] / 10.0,
                    record.command[k] / 10.0, k == 0 ? ", DAQ Start" : "");
      f << line;
    }
  }
  const StudySummary s = out.Run(R"(
[study]
title = "a controller export"
compile = false
[[servo]]
name = "eq22"
preset = "experimental"
[[analysis]]
kind = "identification"
id = "export"
data = ")" + data.string() + R"("
command_column = "CHANNEL1"
measured_column = "#3"
command_scale = 10
measured_scale = 10
fn_hz = [5]
)");
  REQUIRE(s.analyses.size() == 1);
  const std::string tex = ReadText(out.path / "report.tex");
  CHECK_THAT(tex, Catch::Contains(std::to_string(record.size()) + " rows, comma-delimited, 6 preamble lines skipped, command CHANNEL1 (\\#4) x "
                                  "10, measured CHANNEL0 (\\#3) x 10, time = row / 1024 Hz from the preamble"));
  CHECK(tex.find("Warning:") == std::string::npos);
}

namespace {

// A lag with a whole-sample transport delay, the actuator of the lab records below.
struct LagDelayTruth {
  double gain = 1.05;
  double pole_hz = 8.0;
  int delay_samples = 4;
  double sample_rate_hz = 1000.0;
};

// A lab record of `truth` under a held command, written as a plain CSV (time,command,measured).
// The response is the exact ZOH recursion of the lag, y[k] = a y[k-1] + g (1 - a) u[k-1-d] with
// a = exp(-2 pi f_p / fs), not the library's FFT simulation; the command is white noise through two
// first-order low-passes at 20 Hz (RMS 0.15), the sensor noise white (RMS 0.002).
void WriteLagDelayRecord(const fs::path& file, const LagDelayTruth& truth, double seconds, std::uint64_t seed) {
  constexpr double kPi = 3.14159265358979323846;
  const auto n = static_cast<std::size_t>(std::lround(seconds * truth.sample_rate_hz));
  std::mt19937_64 generator(seed);
  std::normal_distribution<double> normal;
  const double b = std::exp(-2.0 * kPi * 20.0 / truth.sample_rate_hz);
  std::vector<double> u(n, 0.0);
  double x = 0.0, power = 0.0;
  for (std::size_t k = 1; k < n; ++k) {
    x = b * x + (1.0 - b) * normal(generator);
    u[k] = b * u[k - 1] + (1.0 - b) * x;
    power += u[k] * u[k];
  }
  for (double& v : u) v *= 0.15 / std::sqrt(power / n);
  const double a = std::exp(-2.0 * kPi * truth.pole_hz / truth.sample_rate_hz);
  const auto d = static_cast<std::size_t>(truth.delay_samples);
  std::vector<double> y(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) y[k] = a * y[k - 1] + truth.gain * (1.0 - a) * (k >= d + 1 ? u[k - 1 - d] : 0.0);
  fs::create_directories(file.parent_path());
  std::ofstream f(file);
  f << "time,command,measured\n";
  char line[96];
  for (std::size_t k = 0; k < n; ++k) {
    std::snprintf(line, sizeof line, "%.6f,%.10g,%.10g\n", k / truth.sample_rate_hz, u[k], y[k] + 0.002 * normal(generator));
    f << line;
  }
}

// The lines of a text file.
std::vector<std::string> Lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

nlohmann::json SummaryJson(const fs::path& out) {
  std::ifstream in(out / "summary.json");
  return nlohmann::json::parse(in);
}

std::string IdentificationStudy(const fs::path& data, const std::string& more) {
  return "[study]\ntitle = \"a lag with a delay\"\ncompile = false\n[[servo]]\nname = \"eq22\"\npreset = \"experimental\"\n"
         "[[analysis]]\nkind = \"identification\"\nid = \"lag\"\ndata = \"" + data.string() + "\"\nfn_hz = [5]\nmodel = \"auto\"\n" + more;
}

}  // namespace

TEST_CASE("An identification analysis with model auto on a lab record tabulates every structure tried and chooses lag-delay") {
  const LagDelayTruth truth;
  const ScratchOutput out("identification_auto"), in("identification_auto_data");
  const fs::path data = in.path / "lag.csv";
  WriteLagDelayRecord(data, truth, 30.0, 11);
  const StudySummary s = out.Run(IdentificationStudy(data, ""));
  REQUIRE(s.analyses.size() == 1);
  CHECK_THAT(s.analyses[0].note, Catch::StartsWith("model lag-delay (frequency domain); diagnosis on the structure none (no effect)"));

  const nlohmann::json model = SummaryJson(out.path)["analyses"][0]["results"]["model"];
  CHECK(model["requested"] == "auto");
  CHECK(model["domain"] == "frequency");
  CHECK(model["structure"] == "lag-delay");
  CHECK(model["stable"] == true);
  const auto ladder = identification::AutoLadder();
  REQUIRE(model["selection"].size() == ladder.size());
  int chosen = 0;
  for (std::size_t i = 0; i < ladder.size(); ++i) {
    const auto& trial = model["selection"][i];
    CHECK(trial["structure"] == ladder[i].Name());
    CHECK(trial["validation_chi2"].is_number());
    if (trial["chosen"] == true) {
      ++chosen;
      CHECK(trial["structure"] == "lag-delay");
    }
  }
  CHECK(chosen == 1);
  // The delay's estimate against the record's true delay, on the fit's own standard deviation: 4
  // sigma leaves a correct estimator a 6e-5 chance of failing.
  constexpr double kSigmas = 4.0;
  bool delay_found = false;
  for (const auto& p : model["parameters"])
    if (p["name"] == "delay_s") {
      delay_found = true;
      const double truth_s = truth.delay_samples / truth.sample_rate_hz;
      CHECK_THAT(p["value"].get<double>(), Catch::Matchers::WithinAbs(truth_s, kSigmas * p["std"].get<double>()));
    }
  CHECK(delay_found);
  CHECK(model["margins"]["nominal"]["ratio"].is_number());

  // data/: the structure table and the chosen parameters.
  const auto structures = Lines(out.path / "data" / "lag_structures.csv");
  REQUIRE(structures.size() == ladder.size() + 1);
  CHECK_THAT(structures[0], Catch::StartsWith("structure,parameter_count,fitted,stable,validation_chi2,validation_rms_db,"
                                              "validation_rms_deg,aic,equally_good,chosen,note"));
  CHECK_THAT(structures[1], Catch::StartsWith("lag-delay,3,1,1,"));
  CHECK_THAT(structures[2], Catch::StartsWith("\"tf:2,0\",3,"));  // a name with a comma is quoted
  const auto parameters = Lines(out.path / "data" / "lag_parameters.csv");
  REQUIRE(parameters.size() == 4);
  CHECK_THAT(parameters[3], Catch::StartsWith("delay_s,"));

  // The report: the table of structures with the choice marked, the parameters and the margins;
  // the FRF figure draws the chosen structure.
  const std::string tex = ReadText(out.path / "report.tex");
  CHECK_THAT(tex, Catch::Contains("validation $\\chi^2$/residual"));
  CHECK_THAT(tex, Catch::Contains("\\textbf{\\texttt{lag-delay}} & 3 &"));
  CHECK_THAT(tex, Catch::Contains("\\texttt{tf:4,2+delay} & 8 &"));
  CHECK_THAT(tex, Catch::Contains("\\textbf{chosen}"));
  CHECK_THAT(tex, Catch::Contains("\\texttt{delay\\char95{}s} &"));
  CHECK_THAT(tex, Catch::Contains("Margins of the chosen structure \\texttt{lag-delay}"));
  CHECK_THAT(tex, Catch::Contains("after (lag-delay)"));
  CHECK_THAT(FirstLine(out.path / "figures" / "lag_frf.csv"), Catch::Contains("structure_db"));
}

TEST_CASE("An identification analysis in the time domain draws the measured against the simulated response") {
  const ScratchOutput out("identification_time"), in("identification_time_data");
  const fs::path data = in.path / "lag.csv";
  WriteLagDelayRecord(data, LagDelayTruth{}, 10.0, 12);
  const StudySummary s = out.Run(IdentificationStudy(data, "domain = \"time\"\n"));
  REQUIRE(s.analyses.size() == 1);
  const nlohmann::json model = SummaryJson(out.path)["analyses"][0]["results"]["model"];
  CHECK(model["domain"] == "time");
  CHECK(model["domain_note"] == "the time domain was asked for");
  CHECK(model["structure"] == "lag-delay");
  CHECK(FirstLine(out.path / "figures" / "lag_time.csv") == "time_s,measured,simulated,error");
  CHECK_FALSE(fs::exists(out.path / "figures" / "lag_frf.csv"));  // no band, no FRF figure
  const std::string tex = ReadText(out.path / "report.tex");
  CHECK_THAT(tex, Catch::Contains("validation NMSE"));
  CHECK_THAT(tex, Catch::Contains("fitted in the time domain (the time domain was asked for)"));
}

TEST_CASE("A user's own actuator gets no paper labels in the report") {
  const ScratchOutput out("user_labels");
  out.Run(R"(
[study]
title = "lab"
compile = false
[[servo]]
name = "lab"
coefficients = [800, 3.5e5, 7.0e7, 6.0e9]    # not one of the paper's actuators
[[analysis]]
kind = "servo_response"
id = "resp"
servo = "lab"
[[analysis]]
kind = "perturbations"
id = "pert"
servo = "lab"
points = 60
weights = ["paper", "envelope"]
[[analysis]]
kind = "margin_curve"
id = "k"
servo = "lab"
fn_hz = [1, 5]
parametric = false
)");
  std::ifstream tex(out.path / "report.tex");
  const std::string t((std::istreambuf_iterator<char>(tex)), std::istreambuf_iterator<char>());
  CHECK(t.find("Eq. 15 W") == std::string::npos);
  CHECK(t.find("of the paper)") == std::string::npos);
  CHECK(t.find("Eq. 14 W") != std::string::npos);
  CHECK(t.find("Interior check") != std::string::npos);
}

TEST_CASE("A plot over two natural frequencies spans them, not 0 to the last") {
  using rths::report::detail::FrequencyAxisRange;
  const auto two = FrequencyAxisRange({5.0, 15.0});
  CHECK(two.first == 4.5);   // 5 % of the 10 Hz span either side
  CHECK(two.second == 15.5);
  const auto one = FrequencyAxisRange({5.0});
  CHECK(one.first == 4.0);
  CHECK(one.second == 6.0);
  std::vector<double> dense;
  for (int i = 1; i <= 20; ++i) dense.push_back(i);
  CHECK(FrequencyAxisRange(dense).first == 0.0);  // a dense grid from near 0 keeps the origin
}

TEST_CASE("A study reports each analysis in order of completion with an estimate of the time left") {
  const ScratchOutput out("progress");
  std::ostringstream progress;
  out.Run(R"(
[study]
title = "progress"
compile = false
[[servo]]
name = "eq12"
preset = "tang2018"
[[analysis]]
kind = "reproduction"
id = "rep"
[[analysis]]
kind = "margin_curve"
id = "k"
fn_hz = [1, 5]
parametric = false
)",
          &progress);
  const std::string p = progress.str();
  // The reproduction runs last but is listed first: the counter follows completion.
  CHECK(p.find("[1/2] k (margin_curve)") != std::string::npos);
  CHECK(p.find("s left") != std::string::npos);
  CHECK(p.find("[2/2] rep (reproduction)") != std::string::npos);
}

TEST_CASE("The reproduction table reads the study's own margin curve and names it, and without one it says so") {
  const ScratchOutput out("reads-curves");
  const StudySummary s = out.Run(R"(
[study]
title = "reads"
compile = false
[[servo]]
name = "eq22"
preset = "experimental"
delay_steps = 18
[[analysis]]
kind = "reproduction"
id = "rep"
[[analysis]]
kind = "margin_curve"
id = "my_fig13"
servo = "eq22"
fn_hz = [5, 15]
weights = ["paper"]
compensators = ["none", "lae"]
parametric = false
)");
  REQUIRE(s.has_reproduction);
  auto row = [&](const std::string& id) {
    for (const auto& r : s.reproduction.rows)
      if (r.claim.id == id) return r;
    FAIL("no row " << id);
    return s.reproduction.rows.front();
  };
  // The analysis' CSV holds the nominal margin at 5 Hz it computed; the row shows that number.
  std::ifstream csv(out.path / "figures" / "my_fig13.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  REQUIRE(header.rfind("fn_hz,nominal_none,", 0) == 0);
  const double nominal_in_csv = std::stod(first.substr(first.find(',') + 1));
  const auto nominal = row("s52_nominal_5hz");
  REQUIRE(nominal.computed);
  constexpr double kCsvDigits = 1e-9;  // the CSV prints the margin with at least ten significant digits
  CHECK_THAT(nominal.ours, Catch::WithinRel(nominal_in_csv, kCsvDigits));
  CHECK_THAT(nominal.reading, Catch::Contains("my_fig13"));
  // IC and PLC are not in the study: the compensated rows say what they need instead of computing it.
  const auto compensated = row("s52_p020_compensated_5hz");
  CHECK_FALSE(compensated.computed);
  CHECK_THAT(compensated.reading, Catch::StartsWith(kNotComputedByStudy) && Catch::Contains("compensator ic"));
  // Nor is Eq. 12: its margin rows are not computed, while its model facts (Eq. 13) are.
  CHECK_FALSE(row("s61_mass_robust_min").computed);
  CHECK(row("eq13_a0_max").computed);
}

TEST_CASE("With progress bars a study draws one over its analyses and one inside a margin curve analysis") {
  const ScratchOutput out("bars");
  std::ostringstream progress;
  StudyRunOptions o;
  o.output_dir = out.path.string();
  o.progress = &progress;
  o.progress_bars = true;
  RunStudy(ParseStudy(R"(
[study]
title = "bars"
compile = false
[[servo]]
name = "eq12"
preset = "tang2018"
[[analysis]]
kind = "margin_curve"
id = "curves"
fn_hz = [1, 5]
weights = ["paper", "envelope"]
parametric = false
[[analysis]]
kind = "software"
id = "sw"
)",
                      "inline.toml"),
           o);
  const std::string p = progress.str();
  INFO(p);
  CHECK(p.find("rths study [") != std::string::npos);        // the bar over the analyses
  CHECK(p.find("  curves [") != std::string::npos);          // the bar inside the margin curve analysis (2 curves)
  CHECK(p.find(" 50 %") != std::string::npos);
  CHECK(p.find("100 %") != std::string::npos);
  CHECK(p.find("rths study: [1/2] curves (margin_curve)") != std::string::npos);  // the step lines stay
  REQUIRE(!p.empty());
  CHECK(p.back() == '\n');
  // Without bars only the step lines are written.
  std::ostringstream lines;
  o.progress = &lines;
  o.progress_bars = false;
  o.force = true;
  RunStudy(ParseStudy("[study]\ncompile = false\n[[analysis]]\nkind = \"software\"\nid = \"sw\"\n", "inline.toml"), o);
  CHECK(lines.str().find('[') == lines.str().find("[1/1]"));
  CHECK(lines.str().find('%') == std::string::npos);
}

TEST_CASE("The min_conservatism analysis draws every weight's conservatism for the three terms from one fit") {
  // An actuator of its own: pole pairs at 25 Hz (damping 0.7) and 60 Hz (0.35), multiplied out.
  fs::path out;
  const StudySummary s = RunInlineWithoutLatex(R"(
[study]
title = "conservatism"
[[servo]]
name = "own"
coefficients = [483.81, 2.2483e5, 3.7766e7, 3.5067e9]
[[analysis]]
kind = "min_conservatism"
id = "cons"
fn_hz = [1, 4, 9, 16]
)",
                                               "min_conservatism", &out);
  REQUIRE(s.analyses.size() == 1);
  CHECK_THAT(s.analyses[0].note, Catch::Contains("; 1 fit run(s), 4 weights;"));
  const fs::path csv = out / "figures" / "cons.csv";
  REQUIRE(fs::exists(csv));
  for (const char* ext : {".gp", ".tex", ".pdf", ".png"}) CHECK(fs::exists(out / "figures" / (std::string("cons") + ext)));
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  std::vector<std::string> names;
  {
    std::stringstream h(header);
    for (std::string c; std::getline(h, c, ',');) names.push_back(c);
  }
  for (const char* term : {"stiffness", "mass", "damping"})
    for (const char* col : {"_conservatism_paper", "_conservatism_envelope", "_conservatism_fitted_1", "_conservatism_fitted_4",
                            "_conservatism_minimum", "_parametric_ratio", "_minimum_ratio"}) {
      INFO(term << col);
      CHECK(std::find(names.begin(), names.end(), std::string(term) + col) != names.end());
    }
  auto column = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
  };
  // The minimum lies above the envelope's floor, below every certified fitted weight's
  // conservatism, and agrees with its own ratio column (the CSV carries 6 significant digits or
  // more: 1e-5 in a conservatism of order 0.1 is well within it).
  constexpr double kCsvPrecision = 1e-5;
  int rows = 0;
  for (std::string line; std::getline(in, line); ++rows) {
    std::vector<double> v;
    std::stringstream l(line);
    for (std::string c; std::getline(l, c, ',');) v.push_back(c.empty() ? NAN : std::stod(c));
    for (const std::string term : {"stiffness", "mass", "damping"}) {
      INFO(term << " row " << rows << ": " << line);
      const double minimum = v[column(term + "_conservatism_minimum")];
      REQUIRE(std::isfinite(minimum));
      CHECK(minimum >= v[column(term + "_conservatism_envelope")] - kCsvPrecision);
      for (int k = 1; k <= 4; ++k) {
        const double fitted = v[column(term + "_conservatism_fitted_" + std::to_string(k))];
        if (std::isfinite(fitted)) CHECK(minimum <= fitted + kCsvPrecision);
      }
      const double parametric = v[column(term + "_parametric_ratio")];
      CHECK_THAT(minimum, Catch::WithinAbs(1.0 - v[column(term + "_minimum_ratio")] / parametric, kCsvPrecision));
    }
  }
  CHECK(rows == 4);
  const std::string t = ReadText(out / "report.tex");
  CHECK(t.find("floor of the disk model") != std::string::npos);
  CHECK(t.find("fitted once for the rig") != std::string::npos);
  CHECK(t.find("Edge Theorem") != std::string::npos);  // the Eq. 1 family: against the exact box margin
  CHECK(t.find("the Eq.~1 family, $\\pm10\\,\\%$ box") != std::string::npos);  // typeset, not escaped
}

TEST_CASE("A compensator_design study writes its table and a margin figure whose optimum is a real margin") {
  const fs::path out = fs::path(RTHS_BINARY_DIR) / "test_output" / ("design-" + std::to_string(::getpid()));
  fs::remove_all(out);
  const Study study = ParseStudy(R"(
[defaults]
delay_steps = 18
[[servo]]
name = "eq22"
preset = "experimental"
[[analysis]]
kind = "compensator_design"
id = "d"
fn_hz = [10]
compensators = ["ic"]
max_tracking_error = 0.5
)",
                                 "inline.toml");
  StudyRunOptions o;
  o.output_dir = out.string();
  o.latexmk = "/nonexistent/latexmk";
  RunStudy(study, o);
  REQUIRE(fs::exists(out / "figures" / "d_parameter.csv"));
  CHECK(fs::exists(out / "figures" / "d_pareto.csv"));  // IC's front here: there is no LAE
  // The optimum drawn: IC with n steps; its robust margin recomputed here from Eq. 18's C(z).
  std::ifstream csv(out / "figures" / "d_parameter.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  CHECK_THAT(header, Catch::Contains("ic_best_steps") && Catch::Contains("ic_best_margin"));
  std::vector<std::string> names, cells;
  for (std::stringstream h(header); std::getline(h, names.emplace_back(), ',');) {}
  for (std::stringstream r(first); std::getline(r, cells.emplace_back(), ',');) {}
  auto cell = [&](const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return std::stod(cells.at(i));
    FAIL("no column " << name);
    return 0.0;
  };
  const double n = cell("ic_best_steps"), margin = cell("ic_best_margin");
  const auto servo = model::ServoModel::Preset("experimental");
  const lti::TransferFunction cz(lti::Polynomial{-n, n + 1}, lti::Polynomial{0.0, 1.0}, 1.0 / 2000.0);  // ((n+1)z - n)/z
  const model::RthsLoop loop({10.0, 0.02}, model::SpecimenTerm::kStiffness, servo, cz.TustinToContinuous());
  const model::ParameterBox box(servo, 0.10);
  const double reference = stability::ComputeRobustMargin(loop, uncertainty::PaperWeight(servo)).ratio;
  // The CSV holds 10 significant digits; the margin itself is the same computation.
  CHECK_THAT(margin, Catch::Matchers::WithinRel(reference, 1e-8));
  std::ifstream tex(out / "report.tex");
  const std::string t((std::istreambuf_iterator<char>(tex)), std::istreambuf_iterator<char>());
  CHECK(t.find("Best design of each compensator") != std::string::npos);
  CHECK(CheckFiguresForPrint(out) >= 2);
}

TEST_CASE("A loop_margins analysis of an MDOF loop writes its table, Nyquist plot and delay figure") {
  fs::path out;
  const StudySummary s = RunInlineWithoutLatex(R"(
[study]
title = "two-storey loop"
[[loop]]
name = "two"
[loop.actuator]
numerator = [3.0e7]
denominator = [1, 480, 1.1e5, 3.0e7]
delay_s = 0.001
[loop.structure]
mass = [[1000, 0], [0, 1000]]
damping = [[2000, -500], [-500, 1000]]
stiffness = [[2.6e6, -1.2e6], [-1.2e6, 1.2e6]]
interface_dof = 1
[loop.specimen]
impedance = "2.0e5"
[[analysis]]
kind = "loop_margins"
id = "two"
loop = "two"
compensators = ["none", "ic"]
)",
                                               "loop_margins", &out);
  REQUIRE(s.analyses.size() == 1);
  CHECK_THAT(s.analyses[0].note, Catch::StartsWith("MDOF 2 DOF"));
  for (const char* stem : {"two_nyquist", "two_delay"})
    for (const char* ext : {".csv", ".png", ".tex"}) CHECK(fs::exists(out / "figures" / (std::string(stem) + ext)));
  const std::string t = ReadText(out / "report.tex");
  CHECK(t.find("specimen scale margin") != std::string::npos);
  // The delay figure's first row (no extra delay) is the specimen scale margin of the table.
  std::ifstream csv(out / "figures" / "two_delay.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  CHECK_THAT(header, Catch::Contains("none_specimen_scale_margin") && Catch::Contains("ic_specimen_scale_margin"));
  fs::remove_all(out);
}

TEST_CASE("The robust_bounds analysis draws the certified band of an SDOF loop with its nominal margin") {
  fs::path out;
  const StudySummary s = RunInlineWithoutLatex(R"(
[study]
title = "robust bounds"
[[loop]]
name = "eq12"
[loop.actuator]
preset = "tang2018"
[loop.structure]
damping_ratio = 0.02
[[analysis]]
kind = "robust_bounds"
id = "band"
loop = "eq12"
fn_hz = [1, 3, 6, 10]
)",
                                               "robust_bounds", &out);
  REQUIRE(s.analyses.size() == 1);
  const fs::path csv = out / "figures" / "band.csv";
  REQUIRE(fs::exists(csv));
  std::ifstream in(csv);
  std::string header, row;
  std::getline(in, header);
  CHECK(header == "fn_hz,none_nominal,none_lower_bound,none_upper_bound");
  // Each row: lower <= upper <= nominal (the nominal plant is one plant of the box).
  int rows = 0;
  while (std::getline(in, row)) {
    std::stringstream r(row);
    std::vector<double> v;
    for (std::string c; std::getline(r, c, ',');) v.push_back(std::stod(c));
    REQUIRE(v.size() == 4);
    CHECK(v[2] <= v[3]);
    CHECK(v[3] <= v[1] * (1.0 + 1e-9));
    ++rows;
  }
  CHECK(rows == 4);
  CHECK(ReadText(out / "report.tex").find("The lower bound is proven for every plant of the box") != std::string::npos);
  // The band is filled between the lower (column 3) and the upper bound (column 4).
  CHECK(ReadText(out / "figures" / "band.gp").find("using 1:3:4 with filledcurves fs transparent solid 0.3") != std::string::npos);
}

TEST_CASE("The robust_bounds analysis of an SDOF loop with samples adds the Monte Carlo of both tests at the certified bound") {
  fs::path out;
  const StudySummary s = RunInlineWithoutLatex(R"(
[study]
title = "robust bounds with Monte Carlo"
[[loop]]
name = "eq12"
[loop.actuator]
preset = "tang2018"
[loop.structure]
damping_ratio = 0.02
[loop.compensator]
sample_rate_hz = 2000
[[analysis]]
kind = "robust_bounds"
id = "band_mc"
loop = "eq12"
fn_hz = [1, 3, 6]
compensators = ["lae"]
samples = 400
seed = 5
)",
                                               "robust_bounds_mc", &out);
  REQUIRE(s.analyses.size() == 1);
  const std::string tex = ReadText(out / "report.tex");
  CHECK(tex.find("sampled data [\\%]") != std::string::npos);
  CHECK(tex.find("400 samples") != std::string::npos);
  CHECK(MonteCarloRows(tex, "tab:band_mc_mc", {"LAE"}) == 3);  // one per table frequency
}

TEST_CASE("A monte_carlo analysis on an SDOF loop tabulates both tests per compensator, natural frequency and ratio") {
  fs::path out;
  const StudySummary s = RunInlineWithoutLatex(R"toml(
[study]
title = "loop Monte Carlo"
[[loop]]
name = "lab"
[loop.parameters]
wn = { nominal = 120.0, sigma = 12.0 }
[loop.actuator]
expression = "wn^2/(s^2 + 1.2*wn*s + wn^2)"
delay_s = 0.0021
[loop.structure]
damping_ratio = 0.02
[loop.compensator]
sample_rate_hz = 1000
[[analysis]]
kind = "monte_carlo"
id = "lab_mc"
loop = "lab"
fn_hz = [2, 4]
ratios = [0.05, 0.2]
compensators = ["none", "lae"]
samples = 300
seed = 9
)toml",
                                               "loop_monte_carlo", &out);
  REQUIRE(s.analyses.size() == 1);
  const std::string tex = ReadText(out / "report.tex");
  CHECK(MonteCarloRows(tex, "tab:lab_mc", {"uncompensated", "LAE"}) == 8);  // 2 compensators x 2 fn x 2 ratios
  CHECK(tex.find("300 samples (seed 9)") != std::string::npos);
}

static void PaperFiguresReadInGreyscale() {
  const PaperRun& run = RunPaperOnce();
  CHECK(CheckFiguresForPrint(run.out) >= 20);
}

TEST_CASE("The loop figures draw each compensator in its own dash and markers, lambda as a symbol and their legends boxed") {
  const ScratchOutput out("loop_figures");
  const std::string toml = R"(
[study]
title = "loop figures"
compile = false
[[loop]]
name = "benchmark case 1"
file = "loops/benchmark_case1.toml"
[[loop]]
name = "benchmark actuator, SDOF"
file = "loops/benchmark_actuator_sdof.toml"
[[analysis]]
kind = "loop_margins"
id = "mdof"
loop = "benchmark case 1"
compensators = ["none", "lae", "ic", "plc"]
[[analysis]]
kind = "robust_bounds"
id = "bounds"
loop = "benchmark case 1"
compensators = ["none", "lae", "ic", "plc"]
box_sigmas = [1.0, 2.0]
[[analysis]]
kind = "virtual_rths"
id = "rths"
loop = "benchmark case 1"
compensators = ["none", "plc"]
ground_motion = ")" + std::string(RTHS_SHARED_DIR) + R"(/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2"
pga = 1.0
duration_s = 1.0
[[analysis]]
kind = "loop_margins"
id = "sdof"
loop = "benchmark actuator, SDOF"
fn_hz = [2, 10]
weights = ["paper", "envelope"]
compensators = ["none", "lae"]
)";
  out.Run(toml, nullptr, std::string(RTHS_SOURCE_DIR) + "/studies");
  CHECK(CheckFiguresForPrint(out.path) == 5);
  // The Nyquist and delay curves of the four compensators (once all drawn as one solid black
  // line) carry markers, in both terminals.
  for (const char* id : {"mdof_nyquist", "mdof_delay"}) {
    INFO(id);
    const auto plots = LegendEntries(ReadText(out.path / "figures" / (std::string(id) + ".gp")));
    REQUIRE(plots.size() == 2);
    for (const auto& plot : plots) {
      int marked = 0;
      for (const auto& e : plot) marked += e.line && e.marker;
      CHECK(marked == 4);
    }
  }
  // The specimen scale lambda: a symbol in LaTeX, the letter in the PNG.
  const std::string delay_tex = ReadText(out.path / "figures" / "mdof_delay.tex");
  CHECK(delay_tex.find("Specimen scale margin $\\lambda$") != std::string::npos);
  CHECK(delay_tex.find("design scale $\\lambda = 1$") != std::string::npos);
  const std::string delay_gp = ReadText(out.path / "figures" / "mdof_delay.gp");
  CHECK(delay_gp.find("title 'design scale λ = 1'", delay_gp.find("set terminal pngcairo")) != std::string::npos);
  CHECK(ReadText(out.path / "figures" / "rths.tex").find("$\\lambda = 1$: unstable") != std::string::npos);
}

TEST_CASE("StyleCompensatorCurve gives the curves of up to five compensators and eight methods each a dash or marker of their own") {
  for (int compensators = 1; compensators <= 5; ++compensators)
    for (int methods = 1; methods <= 8; ++methods) {
      FigureSpec spec;
      spec.data.AddColumn("x", {0.0, 1.0});
      for (int c = 0; c < compensators; ++c)
        for (int m = 0; m < methods; ++m) {
          Series s;
          s.title = fmt::format("compensator {}, method {}", c, m);
          detail::StyleCompensatorCurve(&s, c, compensators, m);
          spec.series.push_back(s);
        }
      const auto styles = LegendStyles(spec);
      REQUIRE(styles.size() == static_cast<std::size_t>(compensators * methods));
      for (std::size_t i = 0; i < styles.size(); ++i)
        for (std::size_t j = i + 1; j < styles.size(); ++j) {
          INFO(compensators << " compensators, " << methods << " methods: " << spec.series[i].title.plain << " and "
                            << spec.series[j].title.plain);
          CHECK(styles[i].point > 0);
          CHECK((styles[i].dash != styles[j].dash || styles[i].point != styles[j].point));
        }
    }
}

TEST_CASE("The evaluation figures tell their bars and curves apart in print and keep their legends boxed") {
  const ScratchOutput out("evaluation_figures");
  const std::string toml = R"(
[study]
title = "evaluation figures"
compile = false
[[loop]]
name = "case 1"
file = "loops/benchmark_case1_sample_controller.toml"
[[loop]]
name = "case 2"
file = "loops/benchmark_case2_sample_controller.toml"
[[controller]]
name = "sample"
[[controller]]
name = "sample + LAE"
compensator = "lae"
[[controller]]
name = "sample + PLC"
compensator = "plc"
[[controller]]
name = "designed"
file = "loops/benchmark_case1_designed_controller.toml"
[[analysis]]
kind = "evaluation"
id = "cases"
loops = ["case 1", "case 2"]
ground_motions = [")" + std::string(RTHS_SHARED_DIR) + R"(/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2"]
ground_motion_scale = 0.4
[[analysis]]
kind = "evaluation"
id = "variants"
loops = ["case 1", "case 2"]
ground_motions = [")" + std::string(RTHS_SHARED_DIR) + R"(/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2"]
ground_motion_scale = 0.4
controllers = ["sample", "sample + LAE", "sample + PLC", "designed"]
)";
  out.Run(toml, nullptr, std::string(RTHS_SOURCE_DIR) + "/studies");
  // Eight figures each: J2-J9, J1, the tracking and its zoom, every run's tracking error and its
  // zoom, the Nyquist plot, the margins.
  CHECK(CheckFiguresForPrint(out.path) == 16);
  // The tracking error: a curve per variant in each case's panel, the legend naming each once.
  {
    const auto plots = LegendEntries(ReadText(out.path / "figures" / "variants_tracking_error.gp"));
    REQUIRE(plots.size() >= 2);
    CHECK(plots.front().size() == 4);
  }
  // The bars of one plot differ in fill; one variant draws a bar per case, several a bar per variant.
  for (const auto& [id, bars] : {std::pair<const char*, std::size_t>{"cases_criteria", 2}, {"variants_criteria", 4}, {"variants_margins", 4}}) {
    INFO(id);
    const auto plots = LegendEntries(ReadText(out.path / "figures" / (std::string(id) + ".gp")));
    REQUIRE(plots.size() >= 2);  // both terminals
    CHECK(plots.front().size() == bars);
    for (const auto& e : plots.front()) CHECK(e.look.rfind("bars ", 0) == 0);
  }
  // J1 and the margins carry their values above the bars; the Nyquist plot is drawn to scale.
  CHECK(ReadText(out.path / "figures" / "variants_delay.gp").find("with labels") != std::string::npos);
  CHECK(ReadText(out.path / "figures" / "variants_nyquist.gp").find("set size ratio -1") != std::string::npos);
  CHECK(ReadText(out.path / "figures" / "variants_criteria.tex").find("$J_{2}$") != std::string::npos);
}

// The paper study runs once for these four checks (one test case, so one process: ctest runs each
// test case in a process of its own, and the study is the suite's longest run).
TEST_CASE("The paper study: its PDF holds every reproduction row with the agreement computed here and every figure its CSV columns and greyscale styles") {
  SECTION("the PDF's text holds every reproduction row") { PaperPdfHoldsEveryReproductionRow(); }
  SECTION("the PDF's agreement column matches agreement computed here from the toolkit") { PaperAgreementMatchesTheToolkit(); }
  SECTION("each figure exists with its CSV's expected columns") { PaperFiguresHaveTheirColumns(); }
  SECTION("every figure tells its curves apart in greyscale by dash or marker and keeps its legend boxed") {
    PaperFiguresReadInGreyscale();
  }
}

TEST_CASE("The servo_response and equations analyses write their numbers to summary.json") {
  // References written here: Eq. 1's response a0 / (s^4 + a3 s^3 + a2 s^2 + a1 s + a0) at the 16
  // corners of the +/-u box enumerated in the test, and the box's bounds as the nominal times 1 -/+ u.
  const ScratchOutput out("servo_results");
  const double u = 0.15;
  const std::array<double, 4> a = {800.0, 3.5e5, 7.0e7, 6.0e9};
  out.Run(fmt::format(R"(
[study]
title = "lab"
compile = false
[[servo]]
name = "lab"
coefficients = [{}, {}, {}, {}]
uncertainty = {}
[[analysis]]
kind = "servo_response"
id = "resp"
servo = "lab"
points = 50
[[analysis]]
kind = "equations"
id = "eq"
servo = "lab"
)",
                      a[0], a[1], a[2], a[3], u));
  std::ifstream in(out.path / "summary.json");
  const auto j = nlohmann::json::parse(in);
  const auto& resp = j["analyses"][0]["results"];
  const auto& eq = j["analyses"][1]["results"];
  auto response = [](const std::array<double, 4>& c, double f_hz) {
    const std::complex<double> s(0.0, 2.0 * 3.141592653589793 * f_hz);
    return c[3] / (s * s * s * s + c[0] * s * s * s + c[1] * s * s + c[2] * s + c[3]);
  };
  REQUIRE(resp["spread"].size() == 5);  // 1, 5, 10, 20 and 50 Hz inside the default 0.1-100 Hz
  CHECK(resp["points"] == 50);
  CHECK(resp["vertices"] == 16);
  for (const auto& row : resp["spread"]) {
    const double f = row["frequency_hz"];
    INFO(f << " Hz");
    double lo = 1e300, hi = 0.0, plo = 1e300, phi = -1e300;
    for (int v = 0; v < 16; ++v) {
      std::array<double, 4> c = a;
      for (int k = 0; k < 4; ++k) c[k] *= (v >> k) & 1 ? 1.0 + u : 1.0 - u;
      const auto h = response(c, f);
      lo = std::min(lo, std::abs(h));
      hi = std::max(hi, std::abs(h));
      const double d = std::arg(h / response(a, f)) * 180.0 / 3.141592653589793;
      plo = std::min(plo, d);
      phi = std::max(phi, d);
    }
    CHECK_THAT(row["nominal_magnitude_db"].get<double>(), Catch::Matchers::WithinAbs(20.0 * std::log10(std::abs(response(a, f))), 1e-9));
    CHECK_THAT(row["vertex_min_magnitude_db"].get<double>(), Catch::Matchers::WithinAbs(20.0 * std::log10(lo), 1e-9));
    CHECK_THAT(row["vertex_max_magnitude_db"].get<double>(), Catch::Matchers::WithinAbs(20.0 * std::log10(hi), 1e-9));
    CHECK_THAT(row["phase_spread_deg"].get<double>(), Catch::Matchers::WithinAbs(phi - plo, 1e-9));
  }
  const char* names[] = {"a3", "a2", "a1", "a0"};
  for (int k = 0; k < 4; ++k) {
    INFO(names[k]);
    CHECK_THAT(eq["box"][names[k]]["lower"].get<double>(), Catch::Matchers::WithinRel(a[k] * (1.0 - u), 1e-12));
    CHECK_THAT(eq["box"][names[k]]["upper"].get<double>(), Catch::Matchers::WithinRel(a[k] * (1.0 + u), 1e-12));
  }
  // Eq. 14: g (s + 1/p) / (s + p).
  const double p = eq["paper_weight"]["pole_rad_s"];
  CHECK(p > 0.0);
  CHECK(eq["paper_weight"]["num"] == nlohmann::json::array({0.85, 0.85 / p}));
  CHECK(eq["paper_weight"]["den"] == nlohmann::json::array({1.0, p}));
  for (const char* term : {"stiffness", "mass", "damping"}) {
    INFO(term);
    CHECK(eq["loop_transfer_functions"][term]["denominator"].size() == 7);  // sixth order (Fig. 4)
  }
  CHECK(resp["loop"] == eq["loop"]);
}

TEST_CASE("An analysis built in code with no weight is refused by name and never given a default") {
  // A study file's `weights = []` is refused by the parser; a study built in code reaches the
  // analysis itself, which names the analysis and the key.
  for (const char* kind : {"monte_carlo", "compensator_design"}) {
    INFO(kind);
    Study study = ParseStudy(fmt::format("[study]\ncompile = false\n[[servo]]\nname = \"s\"\npreset = \"experimental\"\n"
                                         "[[analysis]]\nkind = \"{}\"\nid = \"no_weight\"\nservo = \"s\"\nfn_hz = [5]\n",
                                         kind),
                             "inline.toml");
    study.analyses.at(0).weights.clear();
    const fs::path out = fs::path(RTHS_BINARY_DIR) / "test_output" / ("no_weight-" + std::to_string(::getpid()));
    fs::remove_all(out);
    StudyRunOptions o;
    o.output_dir = out.string();
    CHECK_THROWS_WITH(RunStudy(study, o), Catch::Contains("'no_weight'") && Catch::Contains("weights is empty"));
    fs::remove_all(out);
  }
}
