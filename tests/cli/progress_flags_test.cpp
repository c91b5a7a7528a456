// Long subcommands draw a progress bar on stderr when it is watched (a terminal, or
// RTHS_PROGRESS=always as here, since the tests' stderr is a file); --quiet silences everything.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <string>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {
// Sets RTHS_PROGRESS=always for the subcommands run while it lives (they inherit the environment).
struct ProgressAlways {
  ProgressAlways() { ::setenv("RTHS_PROGRESS", "always", 1); }
  ~ProgressAlways() { ::unsetenv("RTHS_PROGRESS"); }
};
}  // namespace

TEST_CASE("rths weight shows a bar over its fits and --quiet prints nothing on stderr") {
  const ProgressAlways always;
  const auto shown = RunRths("weight --servo-preset tang2018 --order 2");
  INFO(shown.err);
  REQUIRE(shown.status == 0);
  CHECK(shown.err.find("weight [") != std::string::npos);
  CHECK(shown.err.find("100 %") != std::string::npos);
  CHECK_THAT(shown.err, Catch::EndsWith("\n"));  // the table on stdout starts on a fresh line
  const auto quiet = RunRths("weight --servo-preset tang2018 --order 2 --quiet");
  REQUIRE(quiet.status == 0);
  CHECK(quiet.err.empty());
  // The same fit on stdout (the solve time aside).
  const auto w_line = [](const std::string& out) { return out.substr(out.find("W(s) = "), out.find('\n', out.find("W(s) = ")) - out.find("W(s) = ")); };
  REQUIRE(quiet.out.find("W(s) = ") != std::string::npos);
  CHECK(w_line(quiet.out) == w_line(shown.out));
}

TEST_CASE("rths study shows a bar over its analyses and --quiet prints nothing on stderr") {
  const ProgressAlways always;
  const auto dir = rths::test::ScratchDir("progress-study");
  {
    std::ofstream f(dir / "tiny.toml");
    f << "[study]\ncompile = false\n[[servo]]\nname = \"eq12\"\npreset = \"tang2018\"\n"
         "[[analysis]]\nkind = \"margin_curve\"\nid = \"k\"\nfn_hz = [1, 5]\nparametric = false\n";
  }
  const auto shown = RunRths("study " + (dir / "tiny.toml").string() + " --out " + (dir / "a").string());
  INFO(shown.err);
  REQUIRE(shown.status == 0);
  CHECK(shown.err.find("rths study [") != std::string::npos);
  CHECK(shown.err.find("rths study: [1/1] k (margin_curve)") != std::string::npos);
  const auto quiet = RunRths("study " + (dir / "tiny.toml").string() + " --out " + (dir / "b").string() + " --quiet");
  REQUIRE(quiet.status == 0);
  CHECK(quiet.err.empty());
}

TEST_CASE("rths identify shows a bar over its stages and --quiet prints nothing on stderr") {
  const ProgressAlways always;
  const auto dir = rths::test::ScratchDir("progress-identify");
  const std::string record = (dir / "lab.csv").string();
  REQUIRE(RunRths("virtual-lab --servo-preset experimental --duration 30 --out " + record).status == 0);
  const auto shown = RunRths("identify --data " + record);
  INFO(shown.err);
  REQUIRE(shown.status == 0);
  CHECK(shown.err.find("identify [") != std::string::npos);
  CHECK(shown.err.find("100 %") != std::string::npos);
  const auto quiet = RunRths("identify --data " + record + " --quiet");
  REQUIRE(quiet.status == 0);
  CHECK(quiet.err.empty());
}
