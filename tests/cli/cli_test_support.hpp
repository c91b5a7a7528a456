#pragma once
// Runs the rths executable of this build and captures its exit status, stdout and stderr.

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace rths::test {

struct RunResult {
  int status = -1;
  std::string out;
  std::string err;
};

inline std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A fresh, empty scratch folder under the build tree.
inline std::filesystem::path ScratchDir(const std::string& name) {
  const auto dir = std::filesystem::path(RTHS_BINARY_DIR) / "test_scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// Runs `rths <args>` (args already shell-quoted by the caller).
inline RunResult RunRths(const std::string& args) {
  // One folder per process and call: ctest runs test cases of one executable in parallel.
  static int calls = 0;
  const auto dir = ScratchDir("run-" + std::to_string(::getpid()) + "-" + std::to_string(++calls));
  const std::string cmd = std::string(RTHS_BINARY_DIR) + "/src/cli/rths " + args + " >" + (dir / "out").string() + " 2>" +
                          (dir / "err").string() + " </dev/null";
  const int raw = std::system(cmd.c_str());
  RunResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadAll(dir / "out");
  r.err = ReadAll(dir / "err");
  std::filesystem::remove_all(dir);
  return r;
}

}  // namespace rths::test
