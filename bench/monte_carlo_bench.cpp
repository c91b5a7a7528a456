// bench_monte_carlo: the batch stability kernel, a Monte Carlo run and the whole of Table 1,
// against the targets (kernel > 20 M checks/s per core; Table 1 < 0.5 s on 2 cores), with
// one row of Table 1 timed in the same run by GNU Octave's control package (tf, feedback,
// isstable; bench/table1_row_octave.m) for the per-check ratio.
//
// Usage: bench_monte_carlo [--octave-samples N] [--no-octave]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <omp.h>
#include <time.h>

#include "model/rths_loop.hpp"
#include "stability/batch_stability.hpp"
#include "stability/margins.hpp"
#include "stability/monte_carlo.hpp"
#include "stability/table1.hpp"
#include "uncertainty/weight.hpp"

namespace {

using namespace rths;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// CPU time of the calling thread [s]: the machine is shared, so wall time under load understates
// what one core does; per-core rates are checks per CPU-second of the thread that ran them.
double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

template <class F>
double BestCpu(int repeats, F&& f, double (*clock)()) {
  double best = 1e300;
  for (int i = 0; i < repeats; ++i) {
    const double t = clock();
    f();
    best = std::min(best, clock() - t);
  }
  return best;
}

template <class F>
double Best(int repeats, F&& f) {
  double best = 1e300;
  for (int i = 0; i < repeats; ++i) {
    const auto t = Clock::now();
    f();
    best = std::min(best, Seconds(t));
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int octave_samples = 200;
  bool octave = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--no-octave")) octave = false;
    else if (!std::strcmp(argv[i], "--octave-samples") && i + 1 < argc) octave_samples = std::atoi(argv[++i]);
  }
  const model::ServoModel servo = model::ServoModel::Preset("tang2018");
  const model::ParameterBox box(servo, 0.10);
  const uncertainty::Weight envelope = uncertainty::VertexEnvelopeWeight(box);
  std::printf("bench_monte_carlo: Eq. 12 servo, stiffness, xi = 0.02, +/-10 %% uniform box; %d OpenMP threads available\n\n",
              omp_get_max_threads());

  // 1. The kernel alone, one thread, on pre-drawn samples (10 Hz row of Table 1).
  const model::RthsLoop loop(model::Structure{10.0, 0.02}, model::SpecimenTerm::kStiffness, servo);
  const double p_kn = stability::ComputeNominalMargin(loop.Affine()).ratio;
  const double p_ku = stability::ComputeRobustMargin(loop, envelope).ratio;
  const std::size_t n = 1u << 22;
  std::vector<double> m[4];
  for (auto& v : m) v.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto s = stability::SampleMultipliers(stability::SamplingDistribution::kUniform, 0.1, 1, 0, i);
    for (int k = 0; k < 4; ++k) m[k][i] = s[k];
  }
  std::printf("1. batch kernel alone (degree-6 polynomial built from the sample + scaled Routh), 1 thread, %zu samples\n", n);
  double kernel_rate_stable = 0.0;
  for (const auto& [name, ratio] : std::vector<std::pair<const char*, double>>{
           {"p_ku (all stable: full Routh array)", p_ku}, {"mid-way", 0.5 * (p_ku + p_kn)}, {"p_kn (about half unstable)", p_kn}}) {
    const stability::BatchCharacteristic kernel(loop, ratio);
    std::size_t unstable = 0;
    auto run = [&] { unstable = kernel.CountUnstable(m[0].data(), m[1].data(), m[2].data(), m[3].data(), n); };
    const double wall = Best(3, run);
    const double cpu = BestCpu(3, run, ThreadCpuSeconds);
    const double rate = static_cast<double>(n) / cpu;
    if (ratio == p_ku) kernel_rate_stable = rate;
    std::printf("   ratio %.5f %-38s %6.1f M checks/s per core (%.1f ns/check CPU; wall %.1f M/s), unstable %zu\n", ratio, name,
                rate / 1e6, 1e9 / rate, 1e-6 * n / wall, unstable);
  }
  std::printf("   target: > 20 M checks/s per core -> %s (worst case, all stable: %.1f M/s)\n\n",
              kernel_rate_stable > 20e6 ? "met" : "NOT met", kernel_rate_stable / 1e6);

  // 2. RunEq1MonteCarlo with sampling, 1 and 2 threads.
  std::printf("2. RunEq1MonteCarlo (counter-based sampling + kernel), 1,000,000 samples at p_kn\n");
  for (int threads : {1, 2}) {
    stability::Eq1MonteCarloOptions o;
    o.samples = 1000000;
    o.threads = threads;
    o.progress = false;
    o.find_worst_sample = false;
    stability::Eq1MonteCarloSummary s;
    const double t = Best(3, [&] { s = stability::RunEq1MonteCarlo(loop, box, p_kn, o); });
    std::printf("   %d thread(s): %.4f s, %.1f M samples/s, unstable fraction %.5f\n", threads, t, 1e-6 * o.samples / t,
                s.unstable_fraction);
  }
  std::printf("\n");

  // 3. Table 1 whole.
  std::printf("3. Table 1 whole: 20 rows x 5 cells x 10,000 samples, with p_kn (exact crossing) and p_ku (envelope weight)\n");
  stability::Table1Options t1;
  t1.monte_carlo.progress = false;
  t1.monte_carlo.find_worst_sample = false;
  t1.validate_parametric = false;
  stability::Table1Summary table;
  auto run_table = [&] { table = stability::ComputeTable1(box, envelope, std::nullopt, "none", t1); };
  const double t_table = Best(3, run_table);
  std::printf("   best of 3: %.4f s wall (margins %.4f s, cells %.4f s), %zu checks, %d threads; mean |ours - paper| %.3f pp\n", t_table,
              table.margins_time_s, table.monte_carlo_time_s, table.checks, table.threads, table.mean_absolute_difference_pp);
  const double cpu_table = BestCpu(3, run_table, ProcessCpuSeconds);
  std::printf("   CPU time of all threads: %.4f s (= %.4f s wall on 2 idle cores at perfect balance)\n", cpu_table, 0.5 * cpu_table);
  std::printf("   target: < 0.5 s on 2 cores -> %s\n", t_table < 0.5 ? "met" : "NOT met");
  t1.validate_parametric = true;
  const double t_full = Best(1, [&] { table = stability::ComputeTable1(box, envelope, std::nullopt, "none", t1); });
  std::printf("   with the exact parametric margin and its validation (20 more cells + Edge Theorem): %.4f s\n\n", t_full);

  // 4. Octave baseline: the 10 Hz row.
  if (octave) {
    const auto& row = table.rows[9];
    std::string ratios;
    for (double r : row.ratios) ratios += fmt::format("{}{:.9g}", ratios.empty() ? "" : " ", r);
    const std::string cmd = fmt::format(
        "cd '{}/bench' && octave-cli -q --no-window-system --eval \"table1_row_octave([{:.10g} {:.10g} {:.10g} {:.10g}], {}, 0.02, [{}], {}, 1)\" 2>/dev/null",
        RTHS_SOURCE_DIR, servo.a3(), servo.a2(), servo.a1(), servo.a0(), row.fn_hz, ratios, octave_samples);
    std::printf("4. GNU Octave control package, one row of Table 1 (fn = %g Hz), %d samples per cell\n", row.fn_hz, octave_samples);
    FILE* pipe = popen(cmd.c_str(), "r");
    char buffer[512];
    std::string output;
    while (pipe && std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
    if (pipe) pclose(pipe);
    int checks = 0;
    double seconds = 0.0;
    char unstable[256] = {0};
    const auto at = output.find("octave checks=");
    if (at != std::string::npos && std::sscanf(output.c_str() + at, "octave checks=%d seconds=%lf unstable=%255s", &checks, &seconds, unstable) == 3 &&
        checks > 0) {
      // Ours, same row, one thread, with sampling: the five cells of 10,000 samples.
      stability::Eq1MonteCarloOptions o;
      o.threads = 1;
      o.progress = false;
      o.find_worst_sample = false;
      std::string ours;
      const double t_ours = BestCpu(3, [&] {
        ours.clear();
        for (int c = 0; c < stability::kTable1Columns; ++c) {
          o.case_index = static_cast<std::uint64_t>(c);
          ours += fmt::format("{}{:.2f}", c ? "," : "", 100.0 * stability::RunEq1MonteCarlo(loop, box, row.ratios[c], o).unstable_fraction);
        }
      }, ThreadCpuSeconds);
      const double per_check_octave = seconds / checks, per_check_ours = t_ours / (5.0 * o.samples);
      std::printf("   octave: %d checks in %.3f s CPU = %.3f ms/check; unstable counts per cell %s (of %d)\n", checks, seconds,
                  1e3 * per_check_octave, unstable, octave_samples);
      std::printf("   ours (1 thread CPU time, sampling + kernel): %.1f ns/check; unstable %% per cell %s\n", 1e9 * per_check_ours, ours.c_str());
      std::printf("   per-check ratio octave / ours: %.3g (single thread each); kernel alone: %.3g\n", per_check_octave / per_check_ours,
                  per_check_octave * kernel_rate_stable);
      std::printf("   octave would need %.0f s for the whole table (1,000,000 checks); ours %.3f s\n", per_check_octave * 1e6, t_table);
    } else {
      std::printf("   octave baseline not available (octave-cli with the control package not found or failed): %s\n", output.c_str());
    }
  }
  return 0;
}
