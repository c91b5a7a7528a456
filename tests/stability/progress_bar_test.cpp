#include "stability/progress_bar.hpp"

#include <cstdio>
#include <string>

#include <catch2/catch.hpp>

using rths::stability::detail::ProgressBar;

namespace {
std::string Contents(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  for (int c; (c = std::fgetc(f)) != EOF;) s.push_back(static_cast<char>(c));
  return s;
}
}  // namespace

TEST_CASE("The progress bar shows the percentage and an estimate of the time left, and clears its line") {
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  {
    ProgressBar bar("margin", 4, /*enabled=*/true, f, /*any_stream=*/true);
    REQUIRE(bar.active());
    bar.Update(1);
    bar.Update(1);  // the same percentage: not redrawn
    bar.Update(4);
  }
  const std::string s = Contents(f);
  CHECK(s.find("margin [") != std::string::npos);
  CHECK(s.find(" 25 %") != std::string::npos);
  CHECK(s.find("left") != std::string::npos);  // an estimate while work remains
  CHECK(s.find("100 %") != std::string::npos);
  CHECK(s.rfind("\r\033[K") == s.size() - 4);  // the line is cleared at the end
  std::fclose(f);
}

TEST_CASE("A disabled progress bar, or one on a stream that is not a terminal, writes nothing") {
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  {
    ProgressBar quiet("x", 10, /*enabled=*/false, f, /*any_stream=*/true);
    quiet.Update(5);
    ProgressBar not_a_terminal("x", 10, /*enabled=*/true, f);
    CHECK_FALSE(not_a_terminal.active());
    not_a_terminal.Update(5);
  }
  CHECK(Contents(f).empty());
  std::fclose(f);
}
