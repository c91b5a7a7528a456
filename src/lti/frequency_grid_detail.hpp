#pragma once
// Template implementation of MinimizeOnGrid.

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace rths::lti {

template <class F>
GridMinimum MinimizeOnGrid(const std::vector<double>& grid, F&& f, int candidates) {
  const std::size_t n = grid.size();
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = f(grid[i]);
  // Local minima of the sampled values, smallest first.
  std::vector<std::size_t> minima;
  for (std::size_t i = 0; i < n; ++i) {
    const bool left = i == 0 || v[i] <= v[i - 1];
    const bool right = i + 1 == n || v[i] <= v[i + 1];
    if (left && right && std::isfinite(v[i])) minima.push_back(i);
  }
  std::sort(minima.begin(), minima.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  if (minima.size() > static_cast<std::size_t>(candidates)) minima.resize(static_cast<std::size_t>(candidates));
  GridMinimum best{n > 0 ? grid[0] : 0.0, std::numeric_limits<double>::infinity()};
  for (std::size_t i = 0; i < n; ++i)
    if (v[i] < best.value) best = {grid[i], v[i]};
  const double golden = 0.3819660112501051;
  for (std::size_t i : minima) {
    // Golden section in log frequency between the neighbours.
    double a = std::log(grid[i == 0 ? 0 : i - 1]);
    double b = std::log(grid[i + 1 == n ? n - 1 : i + 1]);
    double x1 = a + golden * (b - a), x2 = b - golden * (b - a);
    double f1 = f(std::exp(x1)), f2 = f(std::exp(x2));
    for (int it = 0; it < 60 && (b - a) > 1e-13; ++it) {
      if (f1 <= f2) {
        b = x2; x2 = x1; f2 = f1; x1 = a + golden * (b - a); f1 = f(std::exp(x1));
      } else {
        a = x1; x1 = x2; f1 = f2; x2 = b - golden * (b - a); f2 = f(std::exp(x2));
      }
    }
    if (f1 < best.value) best = {std::exp(x1), f1};
    if (f2 < best.value) best = {std::exp(x2), f2};
  }
  return best;
}

}  // namespace rths::lti
