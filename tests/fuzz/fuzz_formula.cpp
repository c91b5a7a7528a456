// Fuzz target: a formula as a loop file gives it (actuator, delay_s, impedance). Any input either
// becomes a transfer function that evaluates, or throws std::invalid_argument; nothing else, and
// never slowly (GiNaC evaluates numbers exactly and expands powers: symbolic::CheckFormulaCost
// bounds both before it reads the formula).
#include <cstdint>
#include <stdexcept>
#include <string>

#include "symbolic/symbolic_transfer_function.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rths::symbolic::SymbolicTransferFunction g(text, "s", {"k", "zeta", "beta", "tau"});
    (void)g.Evaluate({{"k", 2.0e7}, {"zeta", 0.5}, {"beta", 3.0}, {"tau", 0.002}});
    (void)g.ParameterDegrees();
    (void)g.Latex();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
