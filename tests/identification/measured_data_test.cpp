#include "identification/measured_data.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include <catch2/catch.hpp>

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
