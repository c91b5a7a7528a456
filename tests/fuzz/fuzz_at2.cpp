// Fuzz target: the PEER AT2 reader. Any input either gives a record of finite samples with a
// positive time step, or throws std::invalid_argument.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "simulation/ground_motion.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const auto g = rths::simulation::ParseAt2(in, "fuzz.at2");
    if (!(g.time_step_s > 0.0) || g.size() == 0) std::abort();
    for (double a : g.acceleration_m_s2)
      if (!std::isfinite(a)) std::abort();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
