// Benchmark: an order-2 weight fit with certification (target < 0.5 s) and orders 1-4
// together (target < 3 s), on one core, for Eq. 12 and Eq. 22. Baseline measured in the same run:
// the "trial and error" the paper describes, automated as an exhaustive search of an order-1
// weight k (s + z)/(s + p) over a log grid of (z, p), each with the least covering gain k on the
// fit's constraint grid (so it covers on that grid but is not certified between its points).
// MATLAB's ucover is the reference the issue names; it is not available here.

#include <chrono>
#include <cmath>
#include <ctime>
#include <iostream>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "uncertainty/weight_fit.hpp"

using namespace rths;

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr int kRepeats = 5;  // each figure is the minimum over this many runs (load on a shared machine)

struct Timing {
  double wall_s = std::numeric_limits<double>::infinity();
  double cpu_s = std::numeric_limits<double>::infinity();
};

template <class F>
Timing Time(F&& f) {
  Timing t;
  for (int k = 0; k < kRepeats; ++k) {
    const auto w0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f();
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    t.wall_s = std::min(t.wall_s, wall);
    t.cpu_s = std::min(t.cpu_s, cpu);
  }
  return t;
}

std::vector<double> LogGrid(double lo_hz, double hi_hz, int ppd) {
  const double decades = std::log10(hi_hz / lo_hz);
  const int n = static_cast<int>(std::ceil(decades * ppd)) + 1;
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = kTwoPi * lo_hz * std::pow(10.0, decades * i / (n - 1));
  return w;
}

struct GridSearchResult {
  double mean_gap_db = 0.0;
  double z = 0.0, p = 0.0, k = 0.0;
};

GridSearchResult GridSearchOrder1(const model::ParameterBox& box, int per_axis) {
  const uncertainty::WeightFitOptions o;
  const auto band = LogGrid(o.band_low_hz, o.band_high_hz, o.band_points_per_decade);
  const auto cons = LogGrid(o.coverage_low_hz, o.coverage_high_hz, o.constraint_points_per_decade);
  std::vector<double> band_log_r, cons_log_r;
  for (double w : band) band_log_r.push_back(std::log(uncertainty::VertexEnvelope(box, w).value));
  for (double w : cons) cons_log_r.push_back(std::log(uncertainty::VertexEnvelope(box, w).value));
  GridSearchResult best;
  double best_f = std::numeric_limits<double>::infinity();
  const double lo = std::log(kTwoPi * 1e-4), hi = std::log(kTwoPi * 1e5);
  for (int i = 0; i < per_axis; ++i)
    for (int j = 0; j < per_axis; ++j) {
      std::vector<double> x{0.0, lo + (hi - lo) * i / (per_axis - 1), lo + (hi - lo) * j / (per_axis - 1)};
      double g = -std::numeric_limits<double>::infinity();
      for (std::size_t c = 0; c < cons.size(); ++c) g = std::max(g, cons_log_r[c] - uncertainty::detail::LogMagnitude(x, cons[c]));
      x[0] = g;
      double f = 0.0;
      for (std::size_t b = 0; b < band.size(); ++b) f += uncertainty::detail::LogMagnitude(x, band[b]) - band_log_r[b];
      f /= static_cast<double>(band.size());
      if (f < best_f) {
        best_f = f;
        best = {f * 20.0 / std::log(10.0), std::exp(x[1]), std::exp(x[2]), std::exp(x[0])};
      }
    }
  return best;
}

}  // namespace

int main() {
  std::cout << "weight fit benchmark: min of " << kRepeats << " runs, one thread\n";
  for (const std::string preset : {"tang2018", "experimental"}) {
    const model::ParameterBox box(model::ServoModel::Preset(preset), 0.10);
    uncertainty::WeightFitSummary order2;
    const Timing t2 = Time([&] {
      uncertainty::WeightFitOptions o;
      o.order = 2;
      order2 = uncertainty::FitWeight(box, o);
    });
    const Timing t2chain = Time([&] { (void)uncertainty::FitWeights(box, {1, 2}); });
    std::vector<uncertainty::WeightFitSummary> all;
    const Timing t14 = Time([&] { all = uncertainty::FitWeights(box, {1, 2, 3, 4}); });  // chained
    GridSearchResult grid;
    const Timing tg = Time([&] { grid = GridSearchOrder1(box, 120); });
    const auto paper = uncertainty::EvaluateWeight(uncertainty::PaperWeight(box.nominal()), box, 0.1, 100.0, 1e-3, 1e4);
    std::cout << fmt::format("\n{}: paper weight (Eq. 14) mean gap {:.3f} dB, max r/|W| {:.4f}\n", preset, paper.mean_gap_db,
                             paper.max_coverage_ratio);
    std::cout << fmt::format("  order-2 fit + certification: {:.3f} s wall, {:.3f} s CPU (target < 0.5 s); {}\n", t2.wall_s,
                             t2.cpu_s, order2.BriefReport());
    std::cout << fmt::format("  order 2 as `rths weight --order 2` runs it (orders 1, 2 chained): {:.3f} s wall, {:.3f} s CPU\n",
                             t2chain.wall_s, t2chain.cpu_s);
    std::cout << fmt::format("  orders 1-4 together:         {:.3f} s wall, {:.3f} s CPU (target < 3 s)\n", t14.wall_s, t14.cpu_s);
    for (const auto& s : all) std::cout << "    " << s.BriefReport() << "\n";
    std::cout << fmt::format("  baseline: order-1 exhaustive grid search 120x120 (z, p): {:.3f} s wall, {:.3f} s CPU, "
                             "mean gap {:.3f} dB (k = {:.4g}, z = {:.4g}, p = {:.4g} rad/s), not certified between grid points\n",
                             tg.wall_s, tg.cpu_s, grid.mean_gap_db, grid.k, grid.z, grid.p);
  }
  return 0;
}
