// Fuzz target: the study loader (TOML). Any input either loads or throws std::invalid_argument
// (unknown keys, wrong types, malformed TOML); nothing else.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "report/study.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)rths::report::ParseStudy(std::string(reinterpret_cast<const char*>(data), size), "fuzz.toml", ".");
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
