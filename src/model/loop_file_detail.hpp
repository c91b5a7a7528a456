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

/// The keys of a `[controller]` table (feedback, feedforward, sample_rate_hz, discretisation)
/// read from `table`, which may hold other keys (`other_keys`, left to the caller; any further key
/// is an error naming `where`). sample_rate_hz stays 0 when not given.
ControllerDescription ParseControllerKeys(const toml::table& table, const std::string& file, const std::string& where,
                                          const std::vector<std::string>& other_keys = {});

}  // namespace rths::model::detail
