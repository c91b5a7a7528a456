#pragma once
/// @file
/// The one file writer of the toolkit's outputs (figures, CSV, LaTeX, JSON; the CLI's --json and
/// --out files): through a temporary file and a rename, so that a failure leaves no partial file.

#include <string>

namespace rths::report {

/// Writes `text` to `path` through `path.tmp-<pid>` and a rename. Throws std::invalid_argument
/// naming the path when it cannot be written (paths come from the user); the temporary file is
/// removed on failure.
void WriteFileAtomically(const std::string& path, const std::string& text);

}  // namespace rths::report
