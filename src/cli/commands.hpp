#pragma once
/// @file
/// The list of `rths` subcommands. Each is defined in its own <name>_command.cpp.

#include <vector>

#include "cli/command_common.hpp"

namespace rths::cli {

Command MarginCommand();  // margin_command.cpp

/// Every subcommand, in the order `rths --help` lists them.
std::vector<Command> AllCommands();

}  // namespace rths::cli
