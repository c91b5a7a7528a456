#include "report/latex.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace rths::report {

std::string BreakableLatex(const std::string& text) {
  std::string out;
  for (char c : EscapeLatex(text)) {
    out += c;
    if (c == '_') out += "\\allowbreak{}";
  }
  return out;
}

std::string EscapeLatex(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (unsigned char c : text) {
    switch (c) {
      case '\\': out += "\\textbackslash{}"; break;
      case '{': out += "\\{"; break;
      case '}': out += "\\}"; break;
      case '$': out += "\\$"; break;
      case '&': out += "\\&"; break;
      case '#': out += "\\#"; break;
      case '^': out += "\\textasciicircum{}"; break;
      case '_': out += "\\_"; break;
      case '%': out += "\\%"; break;
      case '~': out += "\\textasciitilde{}"; break;
      case '<': out += "\\textless{}"; break;
      case '>': out += "\\textgreater{}"; break;
      case '|': out += "\\textbar{}"; break;
      case '\n': out += ' '; break;
      default:
        if (c < 0x20 || c == 0x7f) break;  // control characters have no place in a document
        out += static_cast<char>(c);
    }
  }
  return out;
}

std::string FormatFixed(double value, int digits) {
  if (!std::isfinite(value)) return "--";
  return fmt::format("{:.{}f}", value, digits);
}

std::string FormatScientificLatex(double value, int decimals) {
  if (!std::isfinite(value)) return "--";
  if (value == 0.0) return "0";
  const int exponent = static_cast<int>(std::floor(std::log10(std::fabs(value))));
  if (exponent >= -2 && exponent <= 3) return fmt::format("{:.{}g}", value, std::max(decimals + 1, exponent + 2));
  const double mantissa = value / std::pow(10.0, exponent);
  return fmt::format("{:.{}f} \\cdot 10^{{{}}}", mantissa, decimals, exponent);
}

std::string ToLatex(const LatexTable& t) {
  std::string spec = t.column_spec;
  if (spec.empty()) spec.assign(t.header.size(), 'l');
  auto row = [](const std::vector<std::string>& cells) {
    std::string r;
    for (std::size_t i = 0; i < cells.size(); ++i) r += (i ? " & " : "") + cells[i];
    return r + " \\\\\n";
  };
  std::string out;
  if (t.long_table) {
    out += "{" + t.font_size + "\n\\begin{longtable}{" + spec + "}\n";
    if (!t.caption.empty()) out += "\\caption{" + t.caption + "}" + (t.label.empty() ? "" : "\\label{" + t.label + "}") + "\\\\\n";
    out += "\\toprule\n" + row(t.header) + "\\midrule\n\\endfirsthead\n";
    out += "\\toprule\n" + row(t.header) + "\\midrule\n\\endhead\n\\bottomrule\n\\endfoot\n";
    for (const auto& r : t.rows) out += row(r);
    out += "\\end{longtable}\n}\n";
    return out;
  }
  out += "\\begin{table}[htbp]\n\\centering\n" + t.font_size + "\n";
  if (!t.caption.empty()) out += "\\caption{" + t.caption + "}" + (t.label.empty() ? "" : "\\label{" + t.label + "}") + "\n";
  out += "\\begin{tabular}{" + spec + "}\n\\toprule\n" + row(t.header) + "\\midrule\n";
  for (const auto& r : t.rows) out += row(r);
  out += "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return out;
}

}  // namespace rths::report
