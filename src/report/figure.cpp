#include "report/figure.hpp"

#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <gnuplot-iostream.h>

#include "report/atomic_file.hpp"
#include "report/latex.hpp"

namespace rths::report {

namespace fs = std::filesystem;

std::string Text::Latex() const { return latex.empty() ? EscapeLatex(plain) : latex; }

int FigureData::AddColumn(const std::string& name, std::vector<double> values) {
  column_names.push_back(name);
  columns.push_back(std::move(values));
  return static_cast<int>(columns.size()) - 1;
}

namespace {

/// The shared style cycle: grey level, dash type, point type. Neighbouring indices differ in
/// dash pattern and grey, so curves remain distinguishable when printed in greyscale.
struct Style {
  const char* colour;
  int dash;
  int point;
};
constexpr std::array<Style, 8> kStyles{{{"#000000", 1, 6},
                                        {"#000000", 2, 4},
                                        {"#6e6e6e", 1, 8},
                                        {"#000000", 3, 12},
                                        {"#6e6e6e", 2, 2},
                                        {"#000000", 4, 10},
                                        {"#a0a0a0", 1, 1},
                                        {"#6e6e6e", 5, 14}}};

// Dark blue, orange, purple, light green: alternately dark and light (Rec. 601 luma 0.29, 0.67,
// 0.26, 0.74), so two neighbours never print as one grey.
constexpr std::array<const char*, 4> kBandColours{{"#1f4e9c", "#f0a030", "#6a2c8e", "#8fd18f"}};
// Their lines: the same hues, darker (luma 0.29, 0.41, 0.29, 0.36).
constexpr std::array<const char*, 4> kBandLineColours{{"#1f4e9c", "#a85c00", "#6a2c8e", "#2e7d32"}};

std::string Quote(const std::string& s) {
  // gnuplot single-quoted strings: a quote is written twice.
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string CsvCell(double v) {
  if (!std::isfinite(v)) return "";
  return fmt::format("{:.10g}", v);
}

void CheckSpec(const FigureSpec& spec) {
  if (!std::regex_match(spec.id, std::regex("[A-Za-z0-9_-]+")))
    throw std::invalid_argument("figure id '" + spec.id + "': must match [A-Za-z0-9_-]+");
  const auto& d = spec.data;
  if (d.column_names.size() != d.columns.size() || d.columns.empty())
    throw std::invalid_argument("figure " + spec.id + ": needs at least one named column");
  for (std::size_t c = 0; c < d.columns.size(); ++c)
    if (d.columns[c].size() != d.columns[0].size())
      throw std::invalid_argument(fmt::format("figure {}: column {} has {} rows, column {} has {}", spec.id, d.column_names[c],
                                              d.columns[c].size(), d.column_names[0], d.columns[0].size()));
  for (const auto& s : spec.series) {
    const int n = static_cast<int>(d.columns.size());
    if (s.x_column < 0 || s.x_column >= n || s.y_column < 0 || s.y_column >= n)
      throw std::invalid_argument(fmt::format("figure {}: series '{}' names column {} or {}, the data has {}", spec.id,
                                              s.title.plain, s.x_column, s.y_column, n));
    if (s.draw == Series::Draw::kBand && (s.band_upper_column < 0 || s.band_upper_column >= n))
      throw std::invalid_argument(fmt::format("figure {}: band '{}' names upper column {}, the data has {}", spec.id, s.title.plain,
                                              s.band_upper_column, n));
    if (s.draw == Series::Draw::kBand && !(s.band_opacity > 0.0 && s.band_opacity <= 1.0))
      throw std::invalid_argument(fmt::format("figure {}: band '{}' opacity {:g} must be in (0, 1]", spec.id, s.title.plain, s.band_opacity));
  }
  if (spec.panels < 1) throw std::invalid_argument(fmt::format("figure {}: panels = {} must be >= 1", spec.id, spec.panels));
  if (spec.panels > 1 && static_cast<int>(spec.panel_y.size()) != spec.panels)
    throw std::invalid_argument(fmt::format("figure {}: {} panels need {} panel axes", spec.id, spec.panels, spec.panels));
}

std::string AxisCommands(const Axis& a, const std::string& name, bool latex) {
  std::string out;
  const std::string label = latex ? a.label.Latex() : a.label.plain;
  out += fmt::format("set {}label {}\n", name, Quote(label));
  out += a.log ? fmt::format("set logscale {}\n", name) : fmt::format("unset logscale {}\n", name);
  // Frequencies span decades (powers of ten read best); ratios and probabilities read as numbers.
  if (a.log && name == "x")
    out += latex ? fmt::format("set format {} '$10^{{%L}}$'\n", name) : fmt::format("set format {} '10^{{%L}}'\n", name);
  else
    out += latex ? fmt::format("set format {} '$%g$'\n", name) : fmt::format("set format {} '%g'\n", name);
  out += fmt::format("set {}range [{}:{}]\n", name, a.min ? fmt::format("{:g}", *a.min) : "*",
                     a.max ? fmt::format("{:g}", *a.max) : "*");
  return out;
}

std::string PlotCommand(const FigureSpec& spec, const std::string& csv, bool latex, int panel) {
  std::string cmd = "plot ";
  bool first = true;
  for (const auto& s : spec.series) {
    if (spec.panels > 1 && s.y_axis != panel) continue;
    const Style& st = kStyles[static_cast<std::size_t>(s.style_index) % kStyles.size()];
    const std::string title = latex ? s.title.Latex() : s.title.plain;
    if (s.draw == Series::Draw::kBand) {
      const std::string fill = s.colour.empty() ? BandColour(s.style_index) : s.colour;
      cmd += fmt::format("{}{} using {}:{}:{}{} with filledcurves fs transparent solid {:g} noborder fc rgb '{}' {}", first ? "" : ", \\\n     ",
                         Quote(csv), s.x_column + 1, s.y_column + 1, s.band_upper_column + 1,
                         (spec.panels == 1 && s.y_axis == 2) ? " axes x1y2" : "", s.band_opacity, fill,
                         title.empty() ? "notitle" : "title " + Quote(title));
      first = false;
      continue;
    }
    std::string with;
    switch (s.draw) {
      case Series::Draw::kLines: with = "lines"; break;
      case Series::Draw::kPoints: with = "points"; break;
      case Series::Draw::kLinesPoints: with = "linespoints"; break;
      case Series::Draw::kSteps: with = "steps"; break;
      case Series::Draw::kBand: break;
    }
    std::string style;
    if (s.thin)
      style = fmt::format("lc rgb '#b4b4b4' lw 1 dt 1");
    else
      style = fmt::format("lc rgb '{}' lw {:g} dt {}", s.colour.empty() ? st.colour : s.colour.c_str(), s.line_width,
                          s.dash > 0 ? s.dash : st.dash);
    if (s.draw == Series::Draw::kPoints || s.draw == Series::Draw::kLinesPoints) style += fmt::format(" pt {} ps 0.8", st.point);
    if (s.draw == Series::Draw::kLinesPoints) style += " pi 12";
    const std::string axes = (spec.panels == 1 && s.y_axis == 2) ? " axes x1y2" : "";
    cmd += fmt::format("{}{} using {}:{}{} with {} {} {}", first ? "" : ", \\\n     ", Quote(csv), s.x_column + 1,
                       s.y_column + 1, axes, with, style, title.empty() ? "notitle" : "title " + Quote(title));
    first = false;
  }
  if (first) cmd += "NaN notitle";
  return cmd + "\n";
}

/// The commands that draw the figure on the current terminal.
std::string DrawCommands(const FigureSpec& spec, const std::string& csv, bool latex) {
  std::string out;
  out += "set datafile separator comma\nset datafile columnheaders\n";
  out += "set grid xtics ytics mxtics lc rgb '#dcdcdc' lw 1 dt 1\nset border lw 1\nset tics nomirror out\n";
  out += "set mxtics\nset mytics\n";
  // An "outside" legend is placed at a fixed spot right of a fixed right margin (gnuplot would size
  // it from its own estimate of the LaTeX text, which is too wide).
  const std::string key = spec.legend.rfind("outside", 0) == 0 ? "at screen 0.655, graph 1 left top" : spec.legend;
  out += spec.legend == "off" ? "unset key\n" : fmt::format("set key {} Left reverse box opaque spacing 1.15 samplen 3\n", key);
  // gnuplot sizes an outside legend from its own estimate of the text, which overstates LaTeX's;
  // a fixed right margin keeps the plot wide.
  if (spec.legend.rfind("outside", 0) == 0) out += "set rmargin at screen 0.64\n";
  out += AxisCommands(spec.x, "x", latex);
  if (spec.panels == 1) {
    out += AxisCommands(spec.y, "y", latex);
    bool y2 = false;
    for (const auto& s : spec.series) y2 = y2 || s.y_axis == 2;
    if (y2) out += AxisCommands(spec.y2, "y2", latex) + "set y2tics\nset ytics nomirror\n";
    out += PlotCommand(spec, csv, latex, 1);
    return out;
  }
  out += fmt::format("set multiplot layout {},1\n", spec.panels);
  const std::string xlabel = latex ? spec.x.label.Latex() : spec.x.label.plain;
  for (int p = 1; p <= spec.panels; ++p) {
    out += AxisCommands(spec.panel_y[static_cast<std::size_t>(p - 1)], "y", latex);
    out += p == spec.panels ? fmt::format("set xlabel {}\n", Quote(xlabel)) : "set xlabel ''\n";
    if (static_cast<int>(spec.panel_titles.size()) >= p) {
      const Text& t = spec.panel_titles[static_cast<std::size_t>(p - 1)];
      out += fmt::format("set label 1 {} at graph 0.01, graph 0.9 left front\n", Quote(latex ? t.Latex() : t.plain));
    }
    out += PlotCommand(spec, csv, latex, p);
    out += "unset label 1\n";
    if (p == 1 && spec.legend != "off") out += "unset key\n";
  }
  out += "unset multiplot\n";
  return out;
}

}  // namespace

std::string BandColour(int style_index) {
  return kBandColours[static_cast<std::size_t>(std::max(0, style_index)) % kBandColours.size()];
}

std::string BandLineColour(int style_index) {
  return kBandLineColours[static_cast<std::size_t>(std::max(0, style_index)) % kBandLineColours.size()];
}

void WriteCsv(const std::string& path, const FigureData& data) {
  std::ostringstream out;
  for (std::size_t c = 0; c < data.column_names.size(); ++c) out << (c ? "," : "") << data.column_names[c];
  out << "\n";
  const std::size_t rows = data.columns.empty() ? 0 : data.columns[0].size();
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < data.columns.size(); ++c) out << (c ? "," : "") << CsvCell(data.columns[c].at(r));
    out << "\n";
  }
  WriteFileAtomically(path, out.str());
}

FigureFiles WriteFigure(const FigureSpec& spec, const std::string& dir, const std::string& subdir, const FigureOptions& options) {
  CheckSpec(spec);
  const fs::path root = fs::absolute(dir);
  fs::create_directories(root / subdir);
  FigureFiles files;
  const std::string stem = subdir.empty() ? spec.id : subdir + "/" + spec.id;
  files.csv = stem + ".csv";
  files.script = stem + ".gp";
  WriteCsv((root / files.csv).string(), spec.data);

  std::string script = "# " + spec.id + ": run from the report folder with `gnuplot " + files.script + "`\nreset\n";
  if (options.cairolatex) {
    files.tex = stem + ".tex";
    files.pdf = stem + ".pdf";
    script += fmt::format("set terminal cairolatex pdf input size {:g}cm,{:g}cm font ',11' dashlength 1.2\n", spec.width_cm,
                          spec.height_cm);
    script += "set output " + Quote(files.tex) + "\n";
    script += DrawCommands(spec, files.csv, true);
    script += "set output\nreset\n";
  }
  if (options.png) {
    files.png = stem + ".png";
    script += fmt::format("set terminal pngcairo size {},{} font 'DejaVu Sans,11' dashlength 1.2\n", spec.png_width_px,
                          spec.png_height_px);
    script += "set output " + Quote(files.png) + "\n";
    script += DrawCommands(spec, files.csv, false);
    script += "set output\n";
  }
  WriteFileAtomically(root / files.script, script);

  for (const auto& f : {files.tex, files.pdf, files.png})
    if (!f.empty()) fs::remove(root / f);
  const fs::path log = root / (stem + ".gnuplot.log");
  {
    // A gnuplot that exits early (missing, or failing on the script) closes the pipe: writing to
    // it must fail as an error on the stream, not kill the process with SIGPIPE. The files it did
    // not write are reported below.
    struct IgnoreSigpipe {
      struct sigaction old {};
      IgnoreSigpipe() {
        struct sigaction ignore {};
        ignore.sa_handler = SIG_IGN;
        sigemptyset(&ignore.sa_mask);
        sigaction(SIGPIPE, &ignore, &old);
      }
      ~IgnoreSigpipe() { sigaction(SIGPIPE, &old, nullptr); }
    } ignore_sigpipe;
    Gnuplot gp(options.gnuplot + " 2> " + Quote(log.string()));
    gp << "cd " << Quote(root.string()) << "\n";
    gp << "load " << Quote(files.script) << "\n";
    gp << "exit\n";
    gp.flush();
  }  // the destructor closes the pipe and waits for gnuplot
  std::string errors;
  {
    std::ifstream f(log);
    std::stringstream ss;
    ss << f.rdbuf();
    errors = ss.str();
  }
  for (const auto& f : {files.tex, files.pdf, files.png}) {
    if (f.empty()) continue;
    std::error_code ec;
    const auto size = fs::file_size(root / f, ec);
    if (ec || size == 0)
      throw std::runtime_error("gnuplot did not write " + (root / f).string() + (errors.empty() ? "" : ": " + errors));
  }
  // Warnings (e.g. points dropped on a log axis) are kept in the log; an empty log is removed.
  if (errors.find_first_not_of(" \n\r\t") == std::string::npos) fs::remove(log);
  return files;
}

std::string GnuplotVersion(const std::string& gnuplot) {
  std::string out;
  if (FILE* p = popen((gnuplot + " --version 2>/dev/null").c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

}  // namespace rths::report
