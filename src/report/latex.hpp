#pragma once
/// @file
/// Small LaTeX helpers: escaping of user text and number formatting.

#include <string>
#include <vector>

namespace rths::report {

/// Escapes text for LaTeX's text mode: the ten special characters (`\ { } $ & # ^ _ % ~`) and
/// `<`, `>`, `|` become commands that print them; control characters are dropped. Use it on
/// every user-supplied string (titles, captions, legend entries) before it reaches a `.tex` file.
std::string EscapeLatex(const std::string& text);
/// EscapeLatex's text that may break after each underscore, for identifiers in narrow columns
/// (fig10_stiffness_compensated_eq15, max_tracking_error).
std::string BreakableLatex(const std::string& text);

/// A number for a table: fixed with `digits` decimals, or `--` when not finite.
std::string FormatFixed(double value, int digits);
/// A number in scientific notation for LaTeX math, e.g. `5.659 \cdot 10^{9}` (3 significant
/// decimals by default); plain fixed notation when the exponent is between -2 and 3.
std::string FormatScientificLatex(double value, int decimals = 3);

/// A booktabs table: header cells and rows of cells, already LaTeX (escape user text first).
struct LatexTable {
  std::string caption;     ///< already LaTeX
  std::string label;       ///< \label key, empty for none
  std::string column_spec; ///< e.g. "lrrl"; defaults to one "l" per header cell
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  bool long_table = false;  ///< longtable (breaks across pages) instead of a floating table
  std::string font_size = "\\small";  ///< size command applied to the table body
};
/// The LaTeX of the table (table + tabular, or longtable).
std::string ToLatex(const LatexTable& table);

}  // namespace rths::report
