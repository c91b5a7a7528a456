#include "report/figure.hpp"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <catch2/catch.hpp>

using namespace rths::report;
namespace fs = std::filesystem;

namespace {

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::path(RTHS_BINARY_DIR) / "test_output" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string FirstLine(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  return line;
}

/// Width and height from a PNG's IHDR chunk (big-endian, bytes 16-23).
std::pair<std::uint32_t, std::uint32_t> PngSize(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  unsigned char h[24] = {};
  f.read(reinterpret_cast<char*>(h), 24);
  REQUIRE(f.gcount() == 24);
  REQUIRE(h[1] == 'P');
  REQUIRE(h[2] == 'N');
  REQUIRE(h[3] == 'G');
  auto be = [&](int o) { return (std::uint32_t(h[o]) << 24) | (std::uint32_t(h[o + 1]) << 16) | (std::uint32_t(h[o + 2]) << 8) | h[o + 3]; };
  return {be(16), be(20)};
}

FigureSpec Sine() {
  FigureSpec spec;
  spec.id = "sine";
  spec.x.label = Text("Time t [s]", "Time $t$ [s]");
  spec.y.label = "Displacement [mm]";
  std::vector<double> t, y, z;
  for (int i = 0; i < 50; ++i) {
    t.push_back(0.1 * i);
    y.push_back(std::sin(0.1 * i));
    z.push_back(i == 10 ? NAN : std::cos(0.1 * i));
  }
  const int tc = spec.data.AddColumn("time_s", t);
  const int yc = spec.data.AddColumn("sin_mm", y);
  const int zc = spec.data.AddColumn("cos_mm", z);
  Series a;
  a.x_column = tc;
  a.y_column = yc;
  a.title = "sin (50 % & more)";
  Series b = a;
  b.y_column = zc;
  b.title = "cos";
  b.style_index = 1;
  spec.series = {a, b};
  spec.png_width_px = 640;
  spec.png_height_px = 400;
  return spec;
}

}  // namespace

TEST_CASE("A figure is written as CSV, gnuplot script, cairolatex pair and a PNG of the requested size") {
  const fs::path dir = TempDir("figure");
  const FigureFiles f = WriteFigure(Sine(), dir.string());
  for (const auto& p : {f.csv, f.script, f.tex, f.pdf, f.png}) {
    INFO(p);
    REQUIRE(fs::exists(dir / p));
    CHECK(fs::file_size(dir / p) > 0);
  }
  CHECK(FirstLine(dir / f.csv) == "time_s,sin_mm,cos_mm");
  const auto [w, h] = PngSize(dir / f.png);
  CHECK(w == 640);
  CHECK(h == 400);
  // The legend text reaches the cairolatex .tex escaped for LaTeX.
  std::ifstream tex(dir / f.tex);
  const std::string text((std::istreambuf_iterator<char>(tex)), std::istreambuf_iterator<char>());
  CHECK(text.find("sin (50 \\% \\& more)") != std::string::npos);
}

TEST_CASE("A missing value is an empty CSV cell") {
  const fs::path dir = TempDir("csv");
  FigureData d;
  d.AddColumn("a", {1.0, NAN});
  d.AddColumn("b", {2.5, 3.0});
  WriteCsv((dir / "x.csv").string(), d);
  std::ifstream f(dir / "x.csv");
  std::stringstream ss;
  ss << f.rdbuf();
  CHECK(ss.str() == "a,b\n1,2.5\n,3\n");
}

TEST_CASE("An inconsistent figure is rejected before gnuplot runs") {
  const fs::path dir = TempDir("bad");
  FigureSpec s = Sine();
  s.data.columns[1].pop_back();
  CHECK_THROWS_AS(WriteFigure(s, dir.string()), std::invalid_argument);
  s = Sine();
  s.series[0].y_column = 7;
  CHECK_THROWS_AS(WriteFigure(s, dir.string()), std::invalid_argument);
  s = Sine();
  s.id = "../escape";
  CHECK_THROWS_AS(WriteFigure(s, dir.string()), std::invalid_argument);
}

TEST_CASE("A gnuplot that cannot run is an error naming the file it did not write") {
  const fs::path dir = TempDir("nognuplot");
  FigureOptions o;
  o.gnuplot = "/nonexistent/gnuplot";
  CHECK_THROWS_WITH(WriteFigure(Sine(), dir.string(), "figures", o), Catch::Contains("did not write"));
}

TEST_CASE("A band is filled semi-transparent between its two columns, and a band without an upper column is rejected") {
  const fs::path dir = TempDir("band");
  FigureSpec spec = Sine();
  spec.id = "band";
  Series band;
  band.x_column = 0;
  band.y_column = 1;
  band.band_upper_column = 2;
  band.draw = Series::Draw::kBand;
  band.style_index = 1;
  band.title = "between sin and cos";
  spec.series = {band, spec.series[0]};
  const FigureFiles f = WriteFigure(spec, dir.string());
  std::ifstream gp(dir / f.script);
  const std::string script((std::istreambuf_iterator<char>(gp)), std::istreambuf_iterator<char>());
  CHECK(script.find("using 1:2:3 with filledcurves fs transparent solid 0.3 noborder fc rgb '" + BandColour(1) + "'") != std::string::npos);
  CHECK(fs::file_size(dir / f.png) > 0);
  // Neighbouring band colours differ in lightness (Rec. 601 luma) by at least a fifth of the range,
  // so two bands stay apart in greyscale.
  auto luma = [](const std::string& hex) {
    const int r = std::stoi(hex.substr(1, 2), nullptr, 16), g = std::stoi(hex.substr(3, 2), nullptr, 16), b = std::stoi(hex.substr(5, 2), nullptr, 16);
    return (0.299 * r + 0.587 * g + 0.114 * b) / 255.0;
  };
  for (int i = 0; i < 4; ++i) CHECK(std::abs(luma(BandColour(i)) - luma(BandColour(i + 1))) >= 0.2);
  spec.series[0].band_upper_column = -1;
  CHECK_THROWS_AS(WriteFigure(spec, dir.string()), std::invalid_argument);
  spec.series[0].band_upper_column = 2;
  spec.series[0].band_opacity = 0.0;
  CHECK_THROWS_AS(WriteFigure(spec, dir.string()), std::invalid_argument);
}
