#include "report/report_template.hpp"

#include <stdexcept>

#include <catch2/catch.hpp>

using namespace rths::report;

TEST_CASE("FillTemplate replaces every placeholder and rejects one without a value") {
  CHECK(FillTemplate("a %%RTHS:X%% b %%RTHS:Y%%", {{"X", "1"}, {"Y", "2"}}) == "a 1 b 2");
  CHECK_THROWS_WITH(FillTemplate("%%RTHS:Z%%", {}), Catch::Contains("RTHS:Z"));
}

TEST_CASE("The built-in report template has the placeholders the study writer fills") {
  const std::string t = DefaultReportTemplate();
  for (const char* name : {"TITLE", "AUTHOR", "DATE", "STUDY_FILE", "ABSTRACT", "RTHS_VERSION", "BODY"})
    CHECK(t.find(std::string("%%RTHS:") + name + "%%") != std::string::npos);
  CHECK_NOTHROW(FillTemplate(t, {{"TITLE", ""}, {"AUTHOR", ""}, {"DATE", ""}, {"STUDY_FILE", ""}, {"ABSTRACT", ""},
                                 {"RTHS_VERSION", ""}, {"BODY", ""}}));
}
