#include "report/latex.hpp"

#include <catch2/catch.hpp>

using namespace rths::report;

TEST_CASE("EscapeLatex turns every special character into a command that prints it") {
  CHECK(EscapeLatex("50% of k_1 & c #2 {x} $y$ ~ ^ \\") ==
        "50\\% of k\\_1 \\& c \\#2 \\{x\\} \\$y\\$ \\textasciitilde{} \\textasciicircum{} \\textbackslash{}");
  CHECK(EscapeLatex("a<b>c|d") == "a\\textless{}b\\textgreater{}c\\textbar{}d");
}

TEST_CASE("EscapeLatex drops control characters and keeps UTF-8 text") {
  CHECK(EscapeLatex(std::string("a\x01" "b\nc")) == "ab c");
  CHECK(EscapeLatex("ξ = 0.02") == "ξ = 0.02");
}

TEST_CASE("FormatScientificLatex writes a mantissa and a power of ten outside 1e-2 to 1e4") {
  CHECK(FormatScientificLatex(5.659e9) == "5.659 \\cdot 10^{9}");
  CHECK(FormatScientificLatex(3.844e-3) == "3.844 \\cdot 10^{-3}");
  CHECK(FormatScientificLatex(714.5, 1) == "714.5");
  CHECK(FormatScientificLatex(0.0) == "0");
}

TEST_CASE("A LaTeX table has its header, rows and booktabs rules") {
  LatexTable t;
  t.caption = "c";
  t.header = {"a", "b"};
  t.rows = {{"1", "2"}};
  const std::string s = ToLatex(t);
  CHECK(s.find("\\begin{tabular}{ll}") != std::string::npos);
  CHECK(s.find("a & b \\\\") != std::string::npos);
  CHECK(s.find("1 & 2 \\\\") != std::string::npos);
  CHECK(s.find("\\bottomrule") != std::string::npos);
  t.long_table = true;
  CHECK(ToLatex(t).find("\\begin{longtable}") != std::string::npos);
}
