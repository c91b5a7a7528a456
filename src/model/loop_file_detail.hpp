#pragma once
/// @file
/// Parsing a loop description from a TOML table that is part of a larger file (a study's
/// `[[loop]]`). Detail header: exposes toml++.

#include <string>
#include <vector>

#include <toml++/toml.h>

#include "model/loop_description.hpp"

namespace rths::model::detail {

/// The loop-file tables of `table` (parameters, actuator, uncertainty, structure, specimen,
/// compensator, sampled_data). `file` names the file in messages, `where` the enclosing table;
/// keys in `extra_keys` are left to the caller.
LoopDescription ParseLoopTable(const toml::table& table, const std::string& file, const std::string& where,
                               const std::vector<std::string>& extra_keys = {});

}  // namespace rths::model::detail
