// The identification benchmark: a 600 s record at 1024 Hz (614,400 samples, Section 5.1) through the
// whole identification chain -- Welch frequency response, four-pole fit, residuals, the sequential
// diagnosis with every candidate (backlash and friction in the time domain), margins before/after,
// the halves check. The target: the sequential diagnosis of a record with two effects
// (delay + gain) under 3 s on one core, reported beside the single-effect run (max_effects = 1,
// the sequential diagnosis) of the same record and beside the one-effect record.
// Baseline measured in the same run: the Welch H1 estimate alone as a plain GNU Octave script
// (bench/identification_baseline.m, core fft), whose H must agree with ours.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "identification/identify.hpp"
#include "identification/model_structure.hpp"
#include "identification/virtual_lab.hpp"

using namespace rths;
using namespace rths::identification;

namespace {
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

// Median of three runs of Identify: CPU time of the process (the work on one core: Identify is
// single-threaded, and the CPU time does not count the waits of a shared machine) and wall time.
struct Timing {
  double cpu_s, wall_s;
};
template <class Work>
Timing MedianOfThree(const Work& work) {
  std::vector<double> cpu, wall;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    work();
    cpu.push_back(static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    wall.push_back(Seconds(t0));
  }
  std::sort(cpu.begin(), cpu.end());
  std::sort(wall.begin(), wall.end());
  return {cpu[1], wall[1]};
}
Timing MedianSeconds(const MeasuredData& record, const IdentifyOptions& options, IdentificationSummary& s) {
  return MedianOfThree([&] { s = Identify(record, options); });
}

int main() {
  VirtualLabOptions lab;  // the paper's test: 600 s, 1024 Hz, 0-30 Hz, 0.15 mm RMS
  const auto servo = model::ServoModel::Preset("experimental");
  const auto t_gen = std::chrono::steady_clock::now();
  const auto record =
      GenerateVirtualLabRecord(servo, {model::ActuatorEffect::Parse("transport_delay:delay_s=0.004")}, lab);
  const double gen_s = Seconds(t_gen);
  const auto two = GenerateVirtualLabRecord(servo,
                                            {model::ActuatorEffect::Parse("transport_delay:delay_s=0.002"),
                                             model::ActuatorEffect::Parse("gain_error:gain=0.95")},
                                            lab);
  IdentificationSummary s, s_two, s_single;
  const Timing one = MedianSeconds(record, {}, s);
  const Timing two_effects = MedianSeconds(two, {}, s_two);
  IdentifyOptions single;
  single.diagnosis.max_effects = 1;
  const Timing single_run = MedianSeconds(two, single, s_single);
  const auto t1 = std::chrono::steady_clock::now();
  const auto estimate = EstimateFrequencyResponse(record.command, record.measured, record.sample_rate_hz);
  const double welch_s = Seconds(t1);
  fmt::print("record: {} samples ({} s at {} Hz), generated in {:.3f} s\n", record.size(), lab.duration_s,
             lab.sample_rate_hz, gen_s);
  fmt::print("sequential diagnosis, all candidates (friction and backlash included), delay 2 ms + gain 0.95: "
             "median CPU {:.3f} s of 3 (wall {:.3f} s); target < 3 s on one core -> {}\n",
             two_effects.cpu_s, two_effects.wall_s, two_effects.cpu_s < 3.0 ? "PASS" : "FAIL");
  fmt::print("  result: {}\n", s_two.BriefReport());
  fmt::print("single-effect run (max_effects = 1) of the same record: median CPU {:.3f} s (wall {:.3f} s)\n",
             single_run.cpu_s, single_run.wall_s);
  fmt::print("  result: {}\n", s_single.BriefReport());
  fmt::print("one-effect record (delay 4 ms): median CPU {:.3f} s (wall {:.3f} s)\n", one.cpu_s,
             one.wall_s);
  fmt::print("  of which Welch H1 ({}): {:.3f} s\n", estimate.message, welch_s);
  fmt::print("  result: {}\n", s.BriefReport());

  // Model structures: `auto` on the same 600 s record (the ladder, held-out validation, the margins
  // of the choice, and the diagnosis when four-pole is chosen) beside the four-pole run above; and
  // the time-domain fit of the record's first 60 s.
  {
    IdentifyOptions automatic;
    automatic.model = "auto";
    IdentificationSummary sa;
    const Timing t_auto = MedianSeconds(record, automatic, sa);
    fmt::print("--model auto on the 600 s record (delay 4 ms): median CPU {:.3f} s (wall {:.3f} s); target < 5 s on "
               "one core -> {}; four-pole run of the same record above: {:.3f} s\n",
               t_auto.cpu_s, t_auto.wall_s, t_auto.cpu_s < 5.0 ? "PASS" : "FAIL", one.cpu_s);
    if (sa.structure && sa.structure->chosen >= 0)
      fmt::print("  chosen: {} ({}); diagnosis {}\n", sa.structure->model.structure.Name(), sa.structure->message,
                 sa.diagnosis_run             ? sa.diagnosis.Name()
                 : sa.structure_diagnosis_run ? sa.diagnosis.Name() + " (on the chosen structure)"
                                              : std::string("not run"));
    const std::size_t n60 = static_cast<std::size_t>(60.0 * record.sample_rate_hz);
    const MeasuredData first = MakeMeasuredData(std::vector<double>(record.time_s.begin(), record.time_s.begin() + n60),
                                                std::vector<double>(record.command.begin(), record.command.begin() + n60),
                                                std::vector<double>(record.measured.begin(), record.measured.begin() + n60),
                                                "first 60 s");
    for (const char* m : {"tf:2,0+delay", "auto"}) {
      // The fit (the time-domain selection over the structures asked for, as Identify runs it),
      // then the whole of `identify --domain time`: the fit, the margins and the diagnosis on the
      // chosen structure.
      IdentifyOptions time;
      time.model = m;
      time.domain = "time";
      const std::vector<ModelStructure> ladder =
          std::string(m) == "auto" ? AutoLadder() : std::vector<ModelStructure>{ParseModelStructure(m)};
      TimeStructureOptions to;
      to.intersample = time.fit.intersample;
      to.transient_samples = std::min(time.diagnosis.transient_samples, static_cast<int>(first.size() / 8));
      to.correlation_lags = time.correlation_lags;
      double lo = 0.0, hi = 0.0;
      const Timing t_fit = MedianOfThree([&] { SelectStructureTime(first, ladder, to, lo, hi); });
      IdentificationSummary st;
      const Timing t_time = MedianSeconds(first, time, st);
      fmt::print("time-domain fit ({}) of a 60 s record at {} Hz: median CPU {:.3f} s (wall {:.3f} s); target < 2 s -> {}\n",
                 m, record.sample_rate_hz, t_fit.cpu_s, t_fit.wall_s, t_fit.cpu_s < 2.0 ? "PASS" : "FAIL");
      fmt::print("  identify --domain time --model {} (the fit, the margins, the diagnosis): median CPU {:.3f} s (wall {:.3f} s)\n",
                 m, t_time.cpu_s, t_time.wall_s);
      if (st.structure && st.structure->chosen >= 0)
        fmt::print("  chosen: {}, NRMSE {:.4f}; diagnosis {} ({:.3f} s)\n", st.structure->model.structure.Name(),
                   st.after.time_nrmse, st.structure_diagnosis_run ? st.diagnosis.Name() : std::string("not run"),
                   st.diagnosis.seconds);
    }
  }

  // Baseline: the same Welch estimate in Octave.
  const std::string csv = "bench_identification_record.csv";
  {
    std::ofstream out(csv);
    out << FormatMeasuredData(record);
  }
  const std::string script = std::string(RTHS_SOURCE_DIR) + "/bench/identification_baseline.m";
  const std::string cmd = "octave-cli -q " + script + " " + csv + " 2>/dev/null";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) {
    fmt::print("baseline: octave-cli not available\n");
    return 0;
  }
  char line[256];
  double octave_s = -1.0, worst = 0.0;
  int compared = 0;
  while (fgets(line, sizeof line, pipe)) {
    std::istringstream in(line);
    std::string tag;
    in >> tag;
    if (tag == "seconds") in >> octave_s;
    if (tag == "H") {
      int bin;
      double re, im;
      in >> bin >> re >> im;
      const std::complex<double> theirs(re, im), ours = estimate.response[bin - 1];
      worst = std::max(worst, std::abs(ours - theirs) / std::abs(theirs));
      ++compared;
    }
  }
  pclose(pipe);
  std::remove(csv.c_str());
  if (octave_s < 0.0) {
    fmt::print("baseline: octave-cli did not run\n");
    return 0;
  }
  fmt::print("baseline: Octave Welch H1 alone {:.3f} s (ours {:.3f} s, {:.1f}x); H agrees at {} bins within {:.2e} relative\n",
             octave_s, welch_s, octave_s / welch_s, compared, worst);
  return 0;
}
