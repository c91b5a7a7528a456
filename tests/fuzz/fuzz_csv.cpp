// Fuzz target: the measured-data CSV reader. Any input either gives equal-length, finite,
// uniformly sampled columns, or throws std::invalid_argument.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

#include "identification/measured_data.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/rths-fuzz-csv-" + std::to_string(::getpid()) + ".csv";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const auto d = rths::identification::ReadMeasuredData(path);
    if (d.command.size() != d.measured.size() || d.time_s.size() != d.command.size()) std::abort();
    for (std::size_t i = 0; i < d.size(); ++i)
      if (!std::isfinite(d.command[i]) || !std::isfinite(d.measured[i]) || !std::isfinite(d.time_s[i])) std::abort();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
