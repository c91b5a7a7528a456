#include "identification/measured_data.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include <catch2/catch.hpp>
#include <matio.h>

using namespace rths::identification;

namespace {
std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = std::string(RTHS_BINARY_DIR) + "/" + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST_CASE("A CSV record is read with its sample rate, and columns can be renamed") {
  const auto path = WriteTemp("md_ok.csv", "t,u,y,extra\n0,1,2,9\n0.001,2,3,9\n0.002,3,4,9\n0.003,4,5,9\n0.004,5,6,9\n");
  MeasuredDataOptions o;
  o.time_column = "t";
  o.command_column = "u";
  o.measured_column = "y";
  const auto d = ReadMeasuredData(path, o);
  CHECK(d.size() == 5);
  CHECK_THAT(d.sample_rate_hz, Catch::Matchers::WithinRel(1000.0, 1e-12));
  CHECK(d.measured[4] == 6.0);
  CHECK_THROWS_WITH(ReadMeasuredData(path), Catch::Contains("column 'time' is missing"));
}

TEST_CASE("Bad records are refused with a message naming the problem") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(MakeMeasuredData({0, 1, 2, 4, 5}, {0, 0, 0, 0, 0}, {0, 0, 0, 0, 0}), Catch::Contains("non-uniform"));
  CHECK_THROWS_WITH(MakeMeasuredData({0, 1, 1, 2, 3}, {0, 0, 0, 0, 0}, {0, 0, 0, 0, 0}),
                    Catch::Contains("not strictly increasing"));
  CHECK_THROWS_WITH(MakeMeasuredData({0, 1, 2, 3, 4}, {0, nan, 0, 0, 0}, {0, 0, 0, 0, 0}), Catch::Contains("not finite"));
  CHECK_THROWS_WITH(MakeMeasuredData({0, 1, 2, 3, 4}, {0, 0, 0, 0}, {0, 0, 0, 0, 0}), Catch::Contains("different lengths"));
  CHECK_THROWS_WITH(ReadMeasuredData(WriteTemp("md_bad.csv", "time,command,measured\n0,1,2\n0.1,x,2\n")),
                    Catch::Contains("is not a number"));
  CHECK_THROWS_WITH(ReadMeasuredData(WriteTemp("md_inf.csv", "time,command,measured\n0,1,2\n0.1,inf,2\n0.2,1,1\n0.3,1,1\n")),
                    Catch::Contains("not finite"));
  CHECK_THROWS_WITH(ReadMeasuredData(WriteTemp("md_short.csv", "time,command,measured\n0,1,2\n0.1,1\n")),
                    Catch::Contains("fields"));
  CHECK_THROWS_AS(ReadMeasuredData(std::string(RTHS_BINARY_DIR) + "/no_such_file.csv"), std::invalid_argument);
}

TEST_CASE("FormatMeasuredData round-trips through the reader") {
  const auto d = MakeMeasuredData({0, 0.5, 1, 1.5}, {1, 2, 3, 4}, {4, 3, 2, 1});
  const auto back = ReadMeasuredData(WriteTemp("md_rt.csv", FormatMeasuredData(d)));
  CHECK(back.command == d.command);
  CHECK(back.measured == d.measured);
}

TEST_CASE("Time stamps rounded to their printed precision are uniform, not refused") {
  // 2048 Hz written to 1 us: steps of 488 and 489 us against a mean of 488.28 us (0.15 % apart,
  // beyond the 0.1 % tolerance, within one unit of the last printed decimal).
  std::string text = "time,command,measured\n";
  char line[96];
  for (int k = 0; k < 4096; ++k) {
    std::snprintf(line, sizeof line, "%.6f,%.6f,%.6f\n", k / 2048.0, std::sin(0.01 * k), std::cos(0.01 * k));
    text += line;
  }
  const auto d = ReadMeasuredData(WriteTemp("md_rounded.csv", text));
  // The rate from the mean step: the rounding of the last stamp moves it by < 1 us over 2 s.
  CHECK_THAT(d.sample_rate_hz, Catch::Matchers::WithinRel(2048.0, 1e-6));
  // Without the printed precision the same steps are non-uniform.
  CHECK_THROWS_WITH(MakeMeasuredData(d.time_s, d.command, d.measured), Catch::Contains("non-uniform"));
}

TEST_CASE("Semicolon- and tab-delimited files are read and a header with two delimiters is refused") {
  const auto semi = ReadMeasuredData(WriteTemp("md_semi.csv", "time;command;measured\n0;1,5;2\n0,25;2;3,25\n0,5;3;4\n0,75;4;5\n"));
  CHECK(semi.command[0] == 1.5);
  CHECK(semi.measured[1] == 3.25);
  CHECK_THAT(semi.sample_rate_hz, Catch::Matchers::WithinRel(4.0, 1e-12));
  const auto tab = ReadMeasuredData(WriteTemp("md_tab.tsv", "time\tcommand\tmeasured\n0\t1\t2\n1\t2\t3\n2\t3\t4\n3\t4\t5\n"));
  CHECK(tab.measured[3] == 5.0);
  CHECK_THROWS_WITH(ReadMeasuredData(WriteTemp("md_two.csv", "time,command;measured\n0,1;2\n")),
                    Catch::Contains("two delimiters (comma and semicolon)"));
  CHECK_THROWS_WITH(ReadMeasuredData(WriteTemp("md_mixed.csv", "time;command;measured\n0,1,2\n")),
                    Catch::Contains("semicolon-delimited"));
}

namespace {
// Writes a .mat file of the given version with the named double vectors.
std::string WriteMat(const std::string& name, mat_ft version,
                     const std::vector<std::pair<std::string, std::vector<double>>>& variables) {
  const std::string path = std::string(RTHS_BINARY_DIR) + "/" + name;
  std::remove(path.c_str());
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  REQUIRE(mat != nullptr);
  for (const auto& [var, values] : variables) {
    std::vector<double> copy = values;
    size_t dims[2] = {copy.size(), 1};
    matvar_t* v = Mat_VarCreate(var.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, copy.data(), 0);
    Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
  }
  Mat_Close(mat);
  return path;
}
}  // namespace

TEST_CASE("MATLAB .mat records (v5 and v7.3) are read by variable name while v4 files and missing variables are refused") {
  const std::vector<double> t = {0, 0.01, 0.02, 0.03, 0.04}, u = {1, 2, 3, 4, 5}, y = {5, 4, 3, 2, 1};
  MeasuredDataOptions o;
  o.time_column = "t_s";
  o.command_column = "xc";
  o.measured_column = "xm";
  for (mat_ft version : {MAT_FT_MAT5, MAT_FT_MAT73}) {
    const auto path = WriteMat(version == MAT_FT_MAT5 ? "md_v5.mat" : "md_v73.mat", version,
                               {{"t_s", t}, {"xc", u}, {"xm", y}, {"notes", {1.0}}});
    const auto d = ReadMeasuredData(path, o);
    CHECK(d.command == u);
    CHECK(d.measured == y);
    CHECK_THAT(d.sample_rate_hz, Catch::Matchers::WithinRel(100.0, 1e-12));
    CHECK_THROWS_WITH(ReadMeasuredData(path), Catch::Contains("variable 'time' is missing; the file holds: "));
    CHECK_THROWS_WITH(ReadMeasuredData(path), Catch::Contains("xm"));
  }
  const auto v4 = WriteMat("md_v4.mat", MAT_FT_MAT4, {{"t_s", t}, {"xc", u}, {"xm", y}});
  CHECK_THROWS_WITH(ReadMeasuredData(v4, o), Catch::Contains("v4"));
}

TEST_CASE("Offsets and drifts are removed by least-squares lines and reported") {
  std::vector<double> t, u, y;
  for (int k = 0; k < 2000; ++k) {
    t.push_back(0.01 * k);
    u.push_back(std::sin(0.3 * k) + 0.5);
    y.push_back(std::cos(0.3 * k) + 2.0 - 0.1 * t.back());
  }
  const auto d = RemoveOffsetAndDrift(MakeMeasuredData(t, u, y));
  // The lines fitted to a sinusoid plus a line recover the line up to the sinusoid's own
  // projection on it, of order 2 / (N w) = 3e-3 for N = 2000 samples at w = 0.3 rad per sample.
  constexpr double kLineTolerance = 0.01;
  CHECK_THAT(d.measured_offset, Catch::Matchers::WithinAbs(2.0, kLineTolerance));
  CHECK_THAT(d.measured_drift_per_s, Catch::Matchers::WithinAbs(-0.1, kLineTolerance));
  CHECK_THAT(d.command_offset, Catch::Matchers::WithinAbs(0.5, kLineTolerance));
  CHECK_THAT(d.command_drift_per_s, Catch::Matchers::WithinAbs(0.0, kLineTolerance));
  CHECK_THAT(d.message, Catch::Contains("offset"));
}
