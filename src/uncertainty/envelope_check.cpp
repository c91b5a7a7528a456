#include "uncertainty/envelope_check.hpp"
#include "lti/constants.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::uncertainty {

namespace {

using lti::kTwoPi;

std::vector<double> LogGridHz(double lo_hz, double hi_hz, int points_per_decade) {
  const double decades = std::log10(hi_hz / lo_hz);
  const int n = std::max(2, static_cast<int>(std::ceil(decades * points_per_decade)) + 1);
  std::vector<double> f(n);
  for (int i = 0; i < n; ++i) f[i] = lo_hz * std::pow(10.0, decades * i / (n - 1));
  return f;
}

void RequireRange(double lo, double hi, int ppd, const std::string& what) {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo > 0.0 && hi > lo))
    throw std::invalid_argument(fmt::format("{} frequency range [{:g}, {:g}] Hz: must satisfy 0 < low < high", what, lo, hi));
  if (ppd < 2) throw std::invalid_argument(fmt::format("{} points_per_decade = {}: must be >= 2", what, ppd));
}

}  // namespace

void InteriorCheckOptions::Validate() const {
  if (samples < 1) throw std::invalid_argument(fmt::format("InteriorCheckOptions::samples = {} must be >= 1", samples));
  RequireRange(frequency_low_hz, frequency_high_hz, points_per_decade, "InteriorCheckOptions");
  if (!(relative_tolerance >= 0.0))
    throw std::invalid_argument(fmt::format("InteriorCheckOptions::relative_tolerance = {:g} must be >= 0", relative_tolerance));
}

std::vector<double> InteriorCheckOptions::FrequenciesHz() const {
  return LogGridHz(frequency_low_hz, frequency_high_hz, points_per_decade);
}

std::string InteriorCheckSummary::BriefReport() const {
  if (vertices_suffice())
    return fmt::format("vertex envelope not exceeded by {} interior samples (seed {}) at {} frequencies", samples, seed, frequencies);
  return fmt::format("vertex envelope exceeded at {} of {} frequencies by {} interior samples (seed {}); worst {:.4g} % at {:.4g} Hz",
                     exceedances.size(), frequencies, samples, seed, 100.0 * max_relative_excess,
                     max_relative_excess_frequency_hz);
}

std::string InteriorCheckSummary::FullReport() const {
  std::ostringstream out;
  out << BriefReport() << "\n";
  if (!exceedances.empty()) {
    out << fmt::format("{:>12}  {:>12}  {:>12}  {:>10}\n", "f [Hz]", "envelope", "interior", "excess [%]");
    for (const auto& e : exceedances)
      out << fmt::format("{:>12.5g}  {:>12.6g}  {:>12.6g}  {:>10.4f}\n", e.frequency_hz, e.envelope, e.interior,
                         100.0 * e.relative_excess);
  }
  return out.str();
}

}  // namespace rths::uncertainty
