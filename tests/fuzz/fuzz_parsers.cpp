// Fuzz target: the command line's number, list, range and band parsers and the servo parser. Any input
// must either parse to finite values or throw std::invalid_argument; nothing else.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "cli/command_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const double v = rths::cli::ParseNumber(text, "--x");
    if (!std::isfinite(v)) std::abort();
  } catch (const std::invalid_argument&) {
  }
  try {
    for (double v : rths::cli::ParseList(text, "--fn"))
      if (!std::isfinite(v)) std::abort();
  } catch (const std::invalid_argument&) {
  }
  try {
    const auto [lo, hi] = rths::cli::ParseBand(text);
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo > 0.0 && hi > lo)) std::abort();  // a band is 0 < LOW < HIGH
  } catch (const std::invalid_argument&) {
  }
  try {
    const auto servo = rths::cli::ParseServo(text, "");
    if (!servo.IsStable()) std::abort();  // ParseServo must refuse unstable models
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
