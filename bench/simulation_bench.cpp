// Benchmark: a virtual RTHS of the 40 s El Centro record at 2000 Hz (80,000 steps)
// with a compensator (target: under 20 ms), and a sweep of 100 ratios (target: under 1 s on the
// 2 cores, OpenMP; here uncompensated, with 10 s of free vibration, so the boundary can be compared
// with the exact sampled-data margin). The engine is simulation::VirtualRths, the one every command
// runs, on the Eq. 22 servo. Baselines measured in the same run: the sweep on one thread, and the
// same discrete loop as a plain GNU Octave loop (bench/simulation_baseline.m), whose peaks must
// agree with ours.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <omp.h>

#include "compensation/compensator.hpp"
#include "model/servo_model.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/sampled_data_scale_margin.hpp"

using namespace rths;

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main() {
  const std::string record = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  simulation::GroundMotionOptions go;
  go.target_pga_m_s2 = 1.0;
  go.sample_rate_hz = 2000.0;
  go.pad_s = 0.0;  // exactly the 40 s record: 80,000 steps
  const auto excitation = simulation::PrepareGroundMotion(simulation::ReadAt2File(record), go);
  const auto servo = model::ServoModel::Preset("experimental");
  const model::Structure structure{5.0, 0.02};
  const model::SpecimenTerm term = model::SpecimenTerm::kStiffness;
  compensation::CompensatorOptions lae;
  lae.kind = compensation::CompensatorKind::kLae;
  lae.delay_steps = 18;
  lae.sample_rate_hz = 2000.0;
  const compensation::Compensator compensator = compensation::MakeCompensator(lae);
  simulation::VirtualRthsOptions o;
  o.sample_rate_hz = 2000.0;
  o.verdict.settle_s = 0.0;  // no padding: the verdict looks at the end of the record
  const double ratio = 0.10;
  const simulation::VirtualRths rths(servo.TransferFunction(), 0.0, structure, term, compensator.discrete(), excitation, o);
  simulation::VirtualRthsOptions o_quiet = o;
  o_quiet.keep_histories = false;
  const simulation::VirtualRths quiet(servo.TransferFunction(), 0.0, structure, term, compensator.discrete(), excitation, o_quiet);
  fmt::print("virtual RTHS: Eq. 22, fn 5 Hz, stiffness p = {:g}, LAE 18 steps, El Centro at 1 m/s^2, {} steps at 2000 Hz\n",
             ratio, excitation.size());

  constexpr int kRepeats = 21;
  std::vector<double> with_histories, without;
  simulation::VirtualRthsSummary last;
  for (int r = 0; r < kRepeats; ++r) {
    last = rths.Run(ratio);
    with_histories.push_back(last.elapsed_s);
    without.push_back(quiet.Run(ratio).elapsed_s);
  }
  fmt::print("rths, one run (histories kept):     median {:.2f} ms (min {:.2f} ms) = {:.0f} ns/step   [target < 20 ms]\n",
             1e3 * Median(with_histories), 1e3 * *std::min_element(with_histories.begin(), with_histories.end()),
             1e9 * Median(with_histories) / excitation.size());
  fmt::print("rths, one run (no histories):       median {:.2f} ms\n", 1e3 * Median(without));

  // The sweep: the record with 10 s of free vibration (100,000 steps a run), so that each verdict is
  // made on a genuine tail; the first unstable ratio is compared with the exact sampled-data margin.
  go.pad_s = 10.0;
  simulation::VirtualRthsOptions o_sweep;
  o_sweep.sample_rate_hz = 2000.0;
  o_sweep.keep_histories = false;
  // Uncompensated: the margin lies inside [0, 0.3].
  const simulation::VirtualRths sweep(servo.TransferFunction(), 0.0, structure, term, std::nullopt,
                                      simulation::PrepareGroundMotion(simulation::ReadAt2File(record), go), o_sweep);
  std::vector<double> ratios(100);
  for (int i = 0; i < 100; ++i) ratios[i] = 0.3 * i / 99.0;
  auto run_sweep = [&] {
    std::vector<char> stable(ratios.size());
#pragma omp parallel for schedule(dynamic)
    for (int i = 0; i < static_cast<int>(ratios.size()); ++i) stable[i] = sweep.Run(ratios[i]).stable;
    return stable;
  };
  std::vector<double> sweep_times, serial_times;
  double first_unstable = -1.0;
  for (int r = 0; r < 5; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    const auto stable = run_sweep();
    sweep_times.push_back(Seconds(t0));
    first_unstable = -1.0;
    for (std::size_t i = 0; i < stable.size() && first_unstable < 0; ++i)
      if (!stable[i]) first_unstable = ratios[i];
  }
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  for (int r = 0; r < 3; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    run_sweep();
    serial_times.push_back(Seconds(t0));
  }
  omp_set_num_threads(threads);
  const auto margin = stability::ComputeSampledDataScaleMargin(stability::BuildSdofSampledDataLoop(servo.TransferFunction(), 0.0, structure, term, std::nullopt));
  fmt::print("rths, sweep of 100 ratios in [0, 0.3] (100,000 steps each), {} threads: median {:.3f} s   [target < 1 s]\n",
             threads, Median(sweep_times));
  fmt::print("  first unstable ratio of the sweep {:.4f}; exact sampled-data margin {:.4f} (grid step {:.4f})\n",
             first_unstable, margin.ratio, 0.3 / 99.0);
  fmt::print("baseline, the same sweep on 1 thread: median {:.3f} s\n", Median(serial_times));

  // Baseline 2: GNU Octave running the same discrete loop.
  const std::string tmp = "/tmp/rths_simulation_bench_record.txt";
  {
    std::ofstream out(tmp);
    for (double a : excitation.acceleration_m_s2) out << fmt::format("{:.17g}\n", a);
  }
  std::string num, den;
  const auto& tf = compensator.discrete();
  const int n = tf.den().degree();
  for (int i = 0; i <= n; ++i) {
    num += fmt::format("{}{:.17g}", i ? "," : "", tf.num()[n - i] / tf.den().leading());
    den += fmt::format("{}{:.17g}", i ? "," : "", tf.den()[n - i] / tf.den().leading());
  }
  const std::string script = std::string(RTHS_SOURCE_DIR) + "/bench/simulation_baseline.m";
  const std::string cmd = fmt::format("RTHS_RECORD={} RTHS_RATIO={} RTHS_FN=5 RTHS_COMP_NUM='{}' RTHS_COMP_DEN='{}' "
                                      "octave-cli --no-gui -q {} 2>/dev/null",
                                      tmp, ratio, num, den, script);
  FILE* pipe = popen(cmd.c_str(), "r");
  double oct_seconds = -1, oct_peak_d = -1, oct_peak_m = -1;
  if (pipe) {
    char line[256];
    while (fgets(line, sizeof line, pipe)) {
      std::sscanf(line, "seconds %lf", &oct_seconds);
      std::sscanf(line, "peak_desired %lf", &oct_peak_d);
      std::sscanf(line, "peak_achieved %lf", &oct_peak_m);
    }
    pclose(pipe);
  }
  std::remove(tmp.c_str());
  if (oct_seconds <= 0) {
    fmt::print("baseline: octave-cli with the control package is not available (RTHS_WITH_OCTAVE=1 scripts/install-deps installs it)\n");
    return 0;
  }
  fmt::print("baseline, Octave loop: {:.3f} s ({:.0f}x slower); peak desired {:.9g} (rths {:.9g}), peak achieved {:.9g} (rths {:.9g})\n",
             oct_seconds, oct_seconds / Median(with_histories), oct_peak_d, last.peak_desired, oct_peak_m, last.peak_achieved);
  return 0;
}
