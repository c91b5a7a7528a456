#include "cli/command_common.hpp"

int main(int argc, char** argv) { return rths::cli::RunMain(argc, argv); }
