#pragma once
/// @file
/// The LaTeX template of the report (reports/template/report.tex, compiled into the library).

#include <map>
#include <string>

namespace rths::report {

/// The text of reports/template/report.tex as it was when the library was built.
const char* DefaultReportTemplate();

/// Replaces each `%%RTHS:NAME%%` placeholder of `templ` by `values[NAME]`. Throws
/// std::invalid_argument naming a placeholder that has no value, so a template and the writer
/// cannot drift apart silently.
std::string FillTemplate(const std::string& templ, const std::map<std::string, std::string>& values);

}  // namespace rths::report
