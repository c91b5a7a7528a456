#pragma once
/// @file
/// Frequency grids that resolve lightly damped resonances.

#include <complex>
#include <vector>

#include "lti/constants.hpp"

namespace rths::lti {

/// A resonance to resolve: centre [rad/s], damping ratio, and how far either side (as a factor
/// on the centre) the dense band reaches.
struct Resonance {
  double omega_rad_s = 1.0;  // centre of the dense band [rad/s]
  double damping_ratio = 0.02;  // sets the spacing: a mode's half-power band is 2*zeta*omega wide
  double band_low_factor = 0.5;  // dense band starts at omega * band_low_factor
  double band_high_factor = 2.0;  // dense band ends at omega * band_high_factor
};

/// Options of MakeFrequencyGrid.
struct FrequencyGridOptions {
  double omega_min_rad_s = 1e-3 * kTwoPi;  // lower end [rad/s]
  double omega_max_rad_s = 1e4 * kTwoPi;   // upper end [rad/s]
  int points_per_decade = 200;  // base logarithmic density
  /// Points per half-power bandwidth inside each dense band: the relative spacing there is
  /// 2*zeta / points_per_half_power_band, so a mode of damping zeta is sampled at least this
  /// many times between its half-power frequencies.
  int points_per_half_power_band = 16;
  /// Caps the size of one dense band (very small damping ratios).
  int max_points_per_band = 200000;
  /// Throws std::invalid_argument naming the field when a value is out of range.
  void Validate() const;
};

/// Sorted, strictly increasing angular frequencies [rad/s]: a logarithmic base grid with a
/// dense logarithmic band around each resonance.
std::vector<double> MakeFrequencyGrid(const std::vector<Resonance>& resonances,
                                      const FrequencyGridOptions& options = {});

/// Appends, for each root (a pole or zero of a response), 25 points a quarter of its width apart
/// (the width |Re r|, at least 1e-6 |r|) centred on its frequency (|Im r|, or |r| for a real root),
/// those inside (omega_lo, omega_hi): where the response turns fastest. The grid is left unsorted.
void AppendAroundRoots(const std::vector<std::complex<double>>& roots, double omega_lo, double omega_hi, std::vector<double>* grid);

/// The largest relative gap (w[i+1]/w[i] - 1) of a grid inside [omega_lo, omega_hi].
double MaxRelativeSpacing(const std::vector<double>& grid, double omega_lo, double omega_hi);

/// Minimises a scalar function of frequency: the smallest grid values, each refined by
/// golden-section search between its grid neighbours. Returns {argmin omega, min value}.
struct GridMinimum {
  double omega_rad_s = 0.0;
  double value = 0.0;
};
template <class F>
GridMinimum MinimizeOnGrid(const std::vector<double>& grid, F&& f, int candidates = 4);

}  // namespace rths::lti

#include "lti/frequency_grid_detail.hpp"
