#include "stability/table1.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "lti/parallel_errors.hpp"

namespace rths::stability {

namespace {

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

const std::array<std::string, kTable1Columns>& Table1ColumnNames() {
  static const std::array<std::string, kTable1Columns> kNames{"p_ku", "q1", "q2", "q3", "p_kn"};
  return kNames;
}

void Table1Options::Validate() const {
  if (natural_frequencies_hz.empty()) throw std::invalid_argument("Table1Options::natural_frequencies_hz is empty");
  for (double fn : natural_frequencies_hz)
    if (!(fn > 0.0 && std::isfinite(fn)))
      throw std::invalid_argument(fmt::format("Table1Options::natural_frequencies_hz contains {:g}: must be > 0", fn));
  if (!(damping_ratio > 0.0 && damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("Table1Options::damping_ratio = {:g} must be in (0, 1)", damping_ratio));
  if (!(parametric_relative_offset > 0.0 && parametric_relative_offset < 1.0))
    throw std::invalid_argument(
        fmt::format("Table1Options::parametric_relative_offset = {:g} must be in (0, 1)", parametric_relative_offset));
  monte_carlo.Validate();
  robust.Validate();
  parametric.Validate();
}

Table1Summary ComputeTable1(const model::ParameterBox& box, const uncertainty::Weight& weight,
                            const std::optional<lti::TransferFunction>& compensator, const std::string& compensator_name,
                            const Table1Options& options) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  Table1Summary out;
  out.weight = weight.name();
  out.compensator = compensator_name;
  out.servo = box.nominal().coefficients();
  out.relative_half_width = box.relative_half_width();
  out.damping_ratio = options.damping_ratio;
  out.samples_per_cell = options.monte_carlo.samples;
  out.seed = options.monte_carlo.seed;
  out.distribution = options.monte_carlo.distribution;
  const int threads = options.monte_carlo.threads > 0 ? options.monte_carlo.threads : omp_get_max_threads();
  out.threads = threads;
  const int n_rows = static_cast<int>(options.natural_frequencies_hz.size());
  std::vector<model::RthsLoop> loops;
  for (double fn : options.natural_frequencies_hz)
    loops.emplace_back(model::Structure{fn, options.damping_ratio}, options.term, box.nominal(), compensator);
  out.rows.resize(static_cast<std::size_t>(n_rows));

  // The margins that define the ratios.
  auto t = std::chrono::steady_clock::now();
  lti::ParallelErrors margin_errors;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
  for (int r = 0; r < n_rows; ++r)
    margin_errors.Run([&] {
      Table1Row& row = out.rows[r];
      row.fn_hz = options.natural_frequencies_hz[r];
      row.nominal = ComputeNominalMargin(loops[r].Affine());
      row.robust = ComputeRobustMargin(loops[r], weight, options.robust);
      const double ku = row.robust.ratio, kn = row.nominal.ratio;
      for (int c = 0; c < kTable1Columns; ++c) row.ratios[c] = ku + 0.25 * c * (kn - ku);
    });
  margin_errors.Rethrow();
  out.margins_time_s = Seconds(t);

  // The cells: one Monte Carlo run each, in parallel over cells (each run on one thread).
  t = std::chrono::steady_clock::now();
  Eq1MonteCarloOptions cell_options = options.monte_carlo;
  cell_options.threads = 1;
  cell_options.progress = false;
  const int n_cells = n_rows * kTable1Columns;
  detail::ProgressBar bar("table1", static_cast<std::size_t>(n_cells), options.monte_carlo.progress);
  int cells_done = 0;
  lti::ParallelErrors cell_errors;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
  for (int i = 0; i < n_cells; ++i)
    cell_errors.Run([&] {
      const int r = i / kTable1Columns, c = i % kTable1Columns;
      Eq1MonteCarloOptions o = cell_options;
      o.case_index = static_cast<std::uint64_t>(i);
      out.rows[r].cells[c] = RunEq1MonteCarlo(loops[r], box, out.rows[r].ratios[c], o);
      int finished = 0;
#pragma omp atomic capture
      finished = ++cells_done;
      if (omp_get_thread_num() == 0) bar.Update(static_cast<std::size_t>(finished));
    });
  cell_errors.Rethrow();
  bar.Update(static_cast<std::size_t>(n_cells));
  out.monte_carlo_time_s = Seconds(t);
  out.checks = static_cast<std::size_t>(n_cells) * options.monte_carlo.samples;

  // The same validation at the exact parametric margin.
  if (options.validate_parametric) {
    t = std::chrono::steady_clock::now();
    lti::ParallelErrors parametric_errors;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (int r = 0; r < n_rows; ++r)
      parametric_errors.Run([&] {
        Table1Row& row = out.rows[r];
        row.parametric = ComputeParametricMargin(loops[r], box, options.parametric);
        const double below = row.parametric->ratio * (1.0 - options.parametric_relative_offset);
        Eq1MonteCarloOptions o = cell_options;
        o.case_index = static_cast<std::uint64_t>(n_cells + r);
        row.parametric_check = RunEq1MonteCarlo(loops[r], box, below, o);
        row.family_stable_below_exact = IsFamilyStable(loops[r], box, below);
      });
    parametric_errors.Rethrow();
    out.parametric_time_s = Seconds(t);
    out.checks += static_cast<std::size_t>(n_rows) * options.monte_carlo.samples;
    out.parametric_all_stable = true;
    for (const auto& row : out.rows)
      if (row.parametric_check->unstable != 0 || !*row.family_stable_below_exact) out.parametric_all_stable = false;
  }

  // The comparison with the paper.
  double sum = 0.0;
  out.robust_column_all_stable = true;
  for (auto& row : out.rows) {
    for (int c = 0; c < kTable1Columns; ++c) row.unstable_percent[c] = 100.0 * row.cells[c].unstable_fraction;
    if (row.cells[0].unstable != 0) out.robust_column_all_stable = false;
    // Natural frequencies match when they are the same number up to rounding of their input.
    constexpr double kSameFrequencyHz = 1e-9;
    const auto ref = std::find_if(options.reference.begin(), options.reference.end(),
                                  [&](const Table1ReferenceRow& x) { return std::abs(x.fn_hz - row.fn_hz) <= kSameFrequencyHz; });
    if (ref == options.reference.end()) continue;
    row.paper_percent = ref->unstable_percent;
    row.difference_pp.emplace();
    for (int c = 0; c < kTable1Columns; ++c) {
      const double d = row.unstable_percent[c] - (*row.paper_percent)[c];
      (*row.difference_pp)[c] = d;
      sum += std::abs(d);
      out.max_absolute_difference_pp = std::max(out.max_absolute_difference_pp, std::abs(d));
      ++out.compared_cells;
    }
  }
  out.mean_absolute_difference_pp = out.compared_cells > 0 ? sum / out.compared_cells : 0.0;
  out.total_time_s = Seconds(start);
  return out;
}

std::string Table1Summary::BriefReport() const {
  std::string s = fmt::format("Table 1 ({} weight, compensator {}): {} rows x {} samples, seed {}", weight, compensator, rows.size(),
                              samples_per_cell, seed);
  if (compared_cells > 0)
    s += fmt::format("; mean |ours - reference| = {:.3f} pp over {} cells (max {:.2f})", mean_absolute_difference_pp, compared_cells,
                     max_absolute_difference_pp);
  s += fmt::format("; p_ku column {}", robust_column_all_stable ? "0 % everywhere" : "has unstable samples");
  if (parametric_all_stable) s += fmt::format("; p_exact check {}", *parametric_all_stable ? "all stable" : "FAILED");
  s += fmt::format("; {} checks in {:.3f} s", checks, total_time_s);
  return s;
}

std::string Table1Summary::FullReport() const {
  std::string s = "Table 1: unstable probability (%) with ±" + fmt::format("{:g}", 100.0 * relative_half_width) +
                  " % servo uncertainty, " + std::to_string(samples_per_cell) + " " + to_string(distribution) +
                  " samples per cell, seed " + std::to_string(seed) + "\n";
  s += "p_ku from the '" + weight + "' weight; " +
       (compared_cells > 0 ? std::string("each cell: ours / reference [difference, percentage points]\n")
                           : std::string("each cell: ours (no reference table for this set-up)\n"));
  s += fmt::format("{:>5} {:>8} {:>8} |", "fn_Hz", "p_ku", "p_kn");
  for (const auto& name : Table1ColumnNames()) s += fmt::format(" {:>22}", name);
  s += parametric_all_stable ? fmt::format(" | {:>8} {:>9}", "p_exact", "unst@-δ") : "";
  s += "\n";
  for (const auto& row : rows) {
    s += fmt::format("{:>5g} {:>8.5f} {:>8.5f} |", row.fn_hz, row.robust.ratio, row.nominal.ratio);
    for (int c = 0; c < kTable1Columns; ++c) {
      if (row.paper_percent)
        s += fmt::format(" {:>6.2f} / {:>5.2f} [{:+6.2f}]", row.unstable_percent[c], (*row.paper_percent)[c],
                         (*row.difference_pp)[c]);
      else
        s += fmt::format(" {:>22.2f}", row.unstable_percent[c]);
    }
    if (row.parametric)
      s += fmt::format(" | {:>8.5f} {:>9}", row.parametric->ratio, row.parametric_check ? row.parametric_check->unstable : 0);
    s += "\n";
  }
  s += BriefReport() + "\n";
  s += fmt::format("timing: margins {:.3f} s, Monte Carlo cells {:.3f} s, parametric validation {:.3f} s, {} thread(s)\n",
                   margins_time_s, monte_carlo_time_s, parametric_time_s, threads);
  return s;
}

std::string Table1Summary::Csv() const {
  std::string s = "fn_hz,p_kn,p_ku";
  for (const auto& name : Table1ColumnNames()) s += ",ratio_" + name;
  for (const auto& name : Table1ColumnNames()) s += ",unstable_pct_" + name;
  for (const auto& name : Table1ColumnNames()) s += ",paper_pct_" + name;
  for (const auto& name : Table1ColumnNames()) s += ",difference_pp_" + name;
  s += ",p_exact,unstable_below_p_exact,family_stable_below_p_exact,samples,seed\n";
  for (const auto& row : rows) {
    s += fmt::format("{:g},{:.9g},{:.9g}", row.fn_hz, row.nominal.ratio, row.robust.ratio);
    for (double v : row.ratios) s += fmt::format(",{:.9g}", v);
    for (double v : row.unstable_percent) s += fmt::format(",{:.4f}", v);
    for (int c = 0; c < kTable1Columns; ++c) s += row.paper_percent ? fmt::format(",{:.2f}", (*row.paper_percent)[c]) : ",";
    for (int c = 0; c < kTable1Columns; ++c) s += row.difference_pp ? fmt::format(",{:.4f}", (*row.difference_pp)[c]) : ",";
    if (row.parametric)
      s += fmt::format(",{:.9g},{},{}", row.parametric->ratio, row.parametric_check->unstable,
                       *row.family_stable_below_exact ? "true" : "false");
    else
      s += ",,,";
    s += fmt::format(",{},{}\n", samples_per_cell, seed);
  }
  return s;
}

}  // namespace rths::stability
