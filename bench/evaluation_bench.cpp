// Benchmark: one 60 s virtual RTHS of the RTHS benchmark's case 1 (3-storey numerical substructure,
// fifth-order plant with control-structure interaction, the sample PI + lead tracking controller,
// sensor noise, converters, the load cell's force one sample late) under El Centro scaled by 0.4
// with 20 s of free vibration, at 4096 Hz: 245,760 steps (target < 30 ms); and `rths evaluate` of
// the four cases x 1 record x 50 trials (target < 15 s on 2 cores). Baseline measured in the same
// run: the same loop as a plain per-step loop on Eigen's dynamic vectors and matrices
// (a matrix-vector product and an LU solve per step, as the loop was written before; the noise
// replayed from ours), whose criteria must agree with ours.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "bench_timing.hpp"
#include "cli/command_common.hpp"
#include "model/loop_file.hpp"
#include "simulation/difference_equation.hpp"
#include "simulation/evaluation_criteria.hpp"
#include "simulation/virtual_rths.hpp"
#include "stability/delayed_zero_order_hold.hpp"

using namespace rths;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double Quantise(double v, double range, double q) {
  if (q > 0.0) v = q * std::round(v / q);
  return range > 0.0 ? std::clamp(v, -range, range) : v;
}

// The plain loop: the same discrete physics, written step by step on Eigen's dynamic types.
simulation::EvaluationCriteria PlainLoop(const model::LoopDescription& loop, const simulation::GroundMotion& g, std::size_t record,
                                         const std::vector<double>& noise_x, const std::vector<double>& noise_f,
                                         const std::vector<std::vector<double>>& reference) {
  const double T = g.time_step_s;
  const stability::DelayedZeroOrderHold zoh(loop.PlantAt(), loop.DelayAt(), T);
  Eigen::RowVectorXd cx, cf;
  double dx = 0.0, df = 0.0;
  zoh.Output(zoh.actuator().num(), &cx, &dx);
  const lti::Polynomial z = loop.ImpedanceAt();
  zoh.Output(zoh.actuator().num() * z, &cf, &df);
  const auto& st = *loop.mdof;
  const int i = st.interface_dof;
  Eigen::MatrixXd mn = st.mass, cn = st.damping, kn = st.stiffness;
  mn(i, i) -= z[2];
  cn(i, i) -= z[1];
  kn(i, i) -= z[0];
  const Eigen::PartialPivLU<Eigen::MatrixXd> lead(mn / (T * T) + cn / (2.0 * T));
  const Eigen::VectorXd influence = st.mass * Eigen::VectorXd::Ones(mn.rows());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(mn.rows()), x_prev = x, state = Eigen::VectorXd::Zero(zoh.phi().rows());
  simulation::DifferenceEquation ff(loop.controller.Discrete(loop.controller.feedforward)), fb(loop.controller.Discrete(loop.controller.feedback));
  const auto& ins = loop.instrumentation;
  const double range = *ins.converter_range, q = ins.Resolution();
  const int d = loop.sampled_data.computation_delay_steps;
  std::vector<double> forces(g.size()), u(g.size());
  simulation::EvaluationSignals e;
  e.sample_time_s = T;
  e.storeys.assign(3, {});
  double xd = 0.0;
  for (std::size_t k = 0; k < g.size(); ++k) {
    const double held = k >= 1 ? u[k - 1] : 0.0;
    const double xm = Quantise(cx.dot(state) + dx * held + noise_x[k], range, q);
    forces[k] = cf.dot(state) + df * held + noise_f[k];
    const double f = k >= static_cast<std::size_t>(d) ? forces[k - static_cast<std::size_t>(d)] : 0.0;
    Eigen::VectorXd rhs = -influence * g.acceleration_m_s2[k] - kn * x + mn * (2.0 * x - x_prev) / (T * T) + cn * x_prev / (2.0 * T);
    rhs[i] -= f;
    if (k < record) {
      e.measured.push_back(xm);
      e.target.push_back(xd);
      for (int j = 0; j < 3; ++j) e.storeys[static_cast<std::size_t>(j)].push_back(x[j]);
    }
    Eigen::VectorXd next = lead.solve(rhs);
    x_prev = x;
    x = next;
    u[k] = Quantise(fb.Step(ff.Step(x[i]) - xm), range, q);
    state = zoh.phi() * state + zoh.gamma1() * held + zoh.gamma0() * u[k];
    xd = x[i];
  }
  for (const auto& row : reference) e.reference.emplace_back(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(record));
  return simulation::ComputeEvaluationCriteria(e);
}

}  // namespace

int main() {
  const std::string record = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const std::string loops = std::string(RTHS_SOURCE_DIR) + "/studies/loops/";
  const model::LoopDescription loop = model::ReadLoopFile(loops + "benchmark_case1_sample_controller.toml");
  const simulation::GroundMotion raw = simulation::ReadAt2File(record);
  simulation::GroundMotionOptions go;
  go.scale = 0.4;
  go.sample_rate_hz = loop.compensator.sample_rate_hz;
  go.pad_s = 20.0;
  const simulation::GroundMotion g = simulation::PrepareGroundMotion(raw, go);
  simulation::VirtualRthsOptions o;
  o.record_samples = simulation::RecordSamples(raw, go);
  o.keep_histories = false;
  fmt::print("virtual RTHS: benchmark case 1, sample PI + lead controller, noise and converters, El Centro x 0.4, {} steps at {:g} Hz "
             "({:g} s)\n",
             g.size(), go.sample_rate_hz, g.duration_s());

  // Wall time is that of a shared machine; the CPU time of this single-threaded process is the
  // fairer figure. The first run of an object touches its buffers' pages for the first time
  // (page faults); later runs reuse them.
  constexpr int kRepeats = 15;
  std::vector<double> build_wall, build_cpu, first_wall, first_cpu, run_wall, run_cpu, hist_cpu;
  simulation::VirtualRthsSummary last;
  for (int r = 0; r < kRepeats; ++r) {
    std::optional<simulation::VirtualRths> rths;
    const auto [bw, bc] = bench::Time(1, [&] { rths.emplace(simulation::MakeVirtualRths(loop, std::nullopt, g, o)); });
    build_wall.push_back(bw);
    build_cpu.push_back(bc);
    const auto [fw, fc] = bench::Time(1, [&] { last = rths->Run(1.0); });
    first_wall.push_back(fw);
    first_cpu.push_back(fc);
    const auto [rw, rc] = bench::Time(1, [&] { last = rths->Run(1.0); });
    run_wall.push_back(rw);
    run_cpu.push_back(rc);
  }
  simulation::VirtualRthsOptions oh = o;
  oh.keep_histories = true;
  const simulation::VirtualRths with_histories = simulation::MakeVirtualRths(loop, std::nullopt, g, oh);
  for (int r = 0; r < 5; ++r) hist_cpu.push_back(bench::Time(1, [&] { (void)with_histories.Run(1.0); }).second);
  fmt::print("rths, set-up (reference structure, noise):   CPU {:6.2f} ms, wall {:6.2f} ms\n", 1e3 * Median(build_cpu), 1e3 * Median(build_wall));
  fmt::print("rths, first run of the object:               CPU {:6.2f} ms, wall {:6.2f} ms\n", 1e3 * Median(first_cpu), 1e3 * Median(first_wall));
  fmt::print("rths, a later run (criteria, no histories):  CPU {:6.2f} ms, wall {:6.2f} ms = {:.0f} ns/step   [target < 30 ms]\n",
             1e3 * Median(run_cpu), 1e3 * Median(run_wall), 1e9 * Median(run_cpu) / g.size());
  fmt::print("rths, set-up + first run:                    CPU {:6.2f} ms\n", 1e3 * (Median(build_cpu) + Median(first_cpu)));
  fmt::print("rths, a later run keeping the histories:     CPU {:6.2f} ms\n", 1e3 * Median(hist_cpu));

  // The baseline replays the same noise realisation.
  const std::vector<double>& noise_x = with_histories.displacement_noise();
  const std::vector<double>& noise_f = with_histories.force_noise();
  std::vector<double> plain_wall, plain_cpu;
  simulation::EvaluationCriteria jp;
  for (int r = 0; r < 5; ++r) {
    const auto [pw, pc] = bench::Time(1, [&] { jp = PlainLoop(loop, g, o.record_samples, noise_x, noise_f, with_histories.reference_storeys()); });
    plain_wall.push_back(pw);
    plain_cpu.push_back(pc);
  }
  fmt::print("baseline, plain per-step Eigen loop:         CPU {:6.2f} ms, wall {:6.2f} ms ({:.1f}x a later run, {:.1f}x set-up + first run)\n",
             1e3 * Median(plain_cpu), 1e3 * Median(plain_wall), Median(plain_cpu) / Median(run_cpu),
             Median(plain_cpu) / (Median(build_cpu) + Median(first_cpu)));
  const auto a = last.evaluation.Values(), b = jp.Values();
  fmt::print("criteria rths / baseline:");
  for (int i = 0; i < 9; ++i)
    fmt::print("  J{} {}/{}", i + 1, simulation::FormatCriterion(i + 1, a[static_cast<std::size_t>(i)]),
               simulation::FormatCriterion(i + 1, b[static_cast<std::size_t>(i)]));
  fmt::print("\n");

  // rths evaluate of the four cases x El Centro x 50 trials, as the command line runs it (its table
  // silenced), on 2 threads and on 1; the baseline: 200 plain loops on one thread, from the median
  // above.
  const std::string json = (std::filesystem::temp_directory_path() / ("bench_evaluate_" + std::to_string(::getpid()) + ".json")).string();
  auto evaluate = [&](int threads) {
    std::vector<std::string> args = {"rths", "evaluate"};
    for (int c = 1; c <= 4; ++c) args.insert(args.end(), {"--loop", loops + "benchmark_case" + std::to_string(c) + "_sample_controller.toml"});
    args.insert(args.end(), {"--ground-motion", record, "--ground-motion-scale", "0.4", "--trials", "50", "--threads", std::to_string(threads),
                             "--json", json});
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    std::ostringstream silenced;
    std::streambuf* out = std::cout.rdbuf(silenced.rdbuf());
    const auto t = bench::Time(1, [&] {
      if (cli::RunMain(static_cast<int>(argv.size()), argv.data()) != 0) throw std::runtime_error("rths evaluate failed");
    });
    std::cout.rdbuf(out);
    return t;
  };
  const auto [e2w, e2c] = evaluate(2);
  const auto [e1w, e1c] = evaluate(1);
  std::filesystem::remove(json);
  fmt::print("rths evaluate, 4 cases x 1 record x 50 trials, 2 threads: wall {:6.2f} s (CPU {:.2f} s)   [target < 15 s]\n", e2w, e2c);
  fmt::print("rths evaluate, the same on 1 thread:                      wall {:6.2f} s (CPU {:.2f} s)\n", e1w, e1c);
  fmt::print("baseline, 200 plain per-step loops on one thread:         CPU {:6.2f} s\n", 200 * Median(plain_cpu));
  return 0;
}
