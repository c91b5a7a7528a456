#pragma once
/// @file
/// Reading loop files (TOML): the schema is documented in README.md ("The loop file").

#include <map>
#include <string>

#include "model/loop_description.hpp"

namespace rths::model {

/// Reads and validates a loop file. Throws std::invalid_argument naming the file, the line and
/// the key for every error (unknown key, wrong type, a value out of range, a formula that does not
/// parse or names an unknown parameter, inconsistent blocks).
LoopDescription ReadLoopFile(const std::string& path);
/// The text of a loop file, with ReadLoopFile's checks (a regular file, at most 16 MiB, readable);
/// ReadLoopFile is ParseLoopText of it.
std::string ReadLoopFileText(const std::string& path);
/// The same from TOML text; `source` names it in messages.
LoopDescription ParseLoopText(const std::string& text, const std::string& source);

/// The loop file's text with numbers of its `[controller]` blocks replaced: `values` maps
/// "feedback.kp", "feedforward.zero" and the like (block, then key; a rational block's coefficient
/// as "feedback.numerator[i]", the array's element i) to the new value, written as the
/// shortest text that reads back exactly. Everything else, comments included, stays
/// as written; a key the block lacks is added to it. Throws std::invalid_argument naming
/// `source` when the text does not parse, has no such block, or the key holds no number.
std::string WithControllerValues(const std::string& text, const std::string& source, const std::map<std::string, double>& values);
/// The loop file's text with its `[compensator]` designed at `delay_s` [s]: its delay_s set (or
/// added under the table's header) and its delay_steps and delay = "auto" lines removed; the rest,
/// comments included, as written. Throws std::invalid_argument naming `source` when the text does
/// not parse, has no [compensator] table (or an inline one), or delay_s is not > 0.
std::string WithCompensatorDelay(const std::string& text, const std::string& source, double delay_s);

}  // namespace rths::model
