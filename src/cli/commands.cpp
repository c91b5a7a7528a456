#include "cli/commands.hpp"

namespace rths::cli {

std::vector<Command> AllCommands() {
  return {
      MarginCommand(),
  };
}

}  // namespace rths::cli
