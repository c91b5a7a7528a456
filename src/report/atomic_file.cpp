#include "report/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>
#include <unistd.h>

namespace rths::report {

void WriteFileAtomically(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  // The pid keeps two processes writing the same file from sharing one temporary file.
  const fs::path tmp = target.string() + ".tmp-" + std::to_string(::getpid());
  std::error_code ec;
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::invalid_argument(fmt::format("output file '{}': cannot be written", path));
    out << text;
    out.flush();
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      throw std::invalid_argument(fmt::format("output file '{}': write failed", path));
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw std::invalid_argument(fmt::format("output file '{}': cannot be written ({})", path, ec.message()));
  }
}

}  // namespace rths::report
