// `rths identify --model STRUCTURE`: the identified structure's loop file gives, through
// `rths margin --loop`, the margins identify reports; the time-domain fit of a step record. The
// records come from a closed form written here: the exact zero-order-hold discretisation of a
// first-order lag with a whole-sample delay, y[k] = a y[k-1] + g (1 - a) u[k-1-d], a = e^{-p T}.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"
#include "../identification/rational_records.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Lag {
  double gain = 1.0, pole_hz = 7.0;
  int delay_samples = 4;
};

std::string WriteRecord(const std::string& name, const std::vector<double>& u, const Lag& lag, double fs, double noise,
                        std::uint64_t seed) {
  const double a = std::exp(-2 * kPi * lag.pole_hz / fs);
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> normal(0.0, noise);
  const auto dir = rths::test::ScratchDir("identify_structure_" + name);
  const std::string path = (dir / (name + ".csv")).string();
  std::ofstream out(path);
  out << "time,command,measured\n";
  double y = 0.0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    out << k / fs << "," << u[k] << "," << y + normal(gen) << "\n";
    const double held = k >= static_cast<std::size_t>(lag.delay_samples) ? u[k - lag.delay_samples] : 0.0;
    y = a * y + lag.gain * (1.0 - a) * held;
  }
  return path;
}

nlohmann::json Json(const std::string& args) {
  const auto r = rths::test::RunRths(args + " --json -");
  INFO(args << "\n" << r.err);
  REQUIRE(r.status == 0);
  return nlohmann::json::parse(r.out);
}

}  // namespace

TEST_CASE("identify lag-delay: the written loop file gives the reported margins through margin --loop", "[cli][identify]") {
  // Broadband noise low-passed to about 20 Hz, 40 s at 1 kHz.
  const double fs = 1000.0;
  std::mt19937_64 gen(11);
  std::normal_distribution<double> normal;
  std::vector<double> u(40000);
  double v = 0.0;
  const double b = std::exp(-2 * kPi * 20.0 / fs);
  for (double& x : u) x = v = b * v + (1 - b) * normal(gen) * 8.0;
  const Lag lag{1.0, 7.0, 4};
  const std::string record = WriteRecord("broadband", u, lag, fs, 0.002, 12);
  const std::string loop = (rths::test::ScratchDir("identify_structure_loop") / "lag.toml").string();
  const auto id = Json("identify --quiet --data " + record + " --model lag-delay --fn 5 --write-loop " + loop);
  const auto& m = id["model"];
  CHECK(m["structure"] == "lag-delay");
  CHECK(m["stable"] == true);
  CHECK(m["domain"] == "frequency");
  double pole = 0, delay = 0;
  for (const auto& p : m["parameters"]) {
    if (p["name"] == "pole_hz") pole = p["value"];
    if (p["name"] == "delay_s") delay = p["value"];
  }
  CHECK(pole == Approx(7.0).epsilon(0.02));
  // The hold is modelled apart (its half sample of lag): the delay is the whole-sample one.
  CHECK(delay == Approx(0.004).margin(0.0002));
  REQUIRE(m["margins"].is_object());
  const auto mg = Json("margin --loop " + loop + " --fn 5");
  const auto& point = mg["curves"][0]["points"][0];
  CHECK(point["nominal"]["ratio"].get<double>() == Approx(m["margins"]["nominal"]["ratio"].get<double>()).epsilon(1e-12));
  CHECK(point["robust"]["ratio"].get<double>() == Approx(m["margins"]["robust"]["ratio"].get<double>()).epsilon(1e-12));
  CHECK(point["robust_parametric"]["lower_bound"] == m["margins"]["robust_parametric"]["lower_bound"]);
  CHECK(id["margins"]["after"]["nominal"].get<double>() == Approx(point["nominal"]["ratio"].get<double>()).epsilon(1e-12));
  // The diagnosis ran on the structure: both nonlinear candidates tried, none significant.
  const auto& dj = id["diagnosis"];
  CHECK(dj["run"] == true);
  CHECK(dj["model"] == "lag-delay");
  // This record's recursion is the exact ZOH discretisation (every alias), and so is the model's
  // sampled response: the chi^2 test passes (with the first aliases only, its z was about 61).
  CHECK(dj["effect"] == "none");
  CHECK(dj["explained"] == true);
  CHECK(dj["unexplained_by"].is_null());
  CHECK(dj["chi_square_z"].get<double>() < 3.0);
  CHECK(dj["nonlinearity_statistic"].get<double>() < dj["nonlinearity_threshold"].get<double>());
  REQUIRE(dj["candidates"].size() == 2);
  for (const auto& c : dj["candidates"]) CHECK(c["significant"] == false);
  // The same rig spelled as numerator/denominator with a numeric delay (from the file's comments
  // and the fitted delay) gives the same nominal margin and the same keys.
  const std::string text = rths::test::ReadAll(loop);
  const auto line_of = [&](const std::string& key) {
    const auto at = text.find("# " + key);
    REQUIRE(at != std::string::npos);
    return text.substr(text.find('[', at), text.find(']', at) - text.find('[', at) + 1);
  };
  const std::string spelled = (rths::test::ScratchDir("identify_structure_nd") / "nd.toml").string();
  {
    std::ofstream out(spelled);
    out.precision(17);
    out << "[actuator]\nnumerator = " << line_of("numerator") << "\ndenominator = " << line_of("denominator")
        << "\ndelay_s = " << delay << "\n[structure]\ndamping_ratio = 0.02\n[specimen]\nterm = \"stiffness\"\n";
  }
  const auto nd = Json("margin --loop " + spelled + " --fn 5");
  const auto& nd_point = nd["curves"][0]["points"][0];
  CHECK(nd_point["nominal"]["ratio"].get<double>() == Approx(point["nominal"]["ratio"].get<double>()).epsilon(1e-6));
  for (const auto& [key, value] : point.items()) CHECK(nd_point.contains(key));
}

TEST_CASE("identify --domain time: a step record is identified by an output-error fit", "[cli][identify]") {
  // Steps every 2 s at 200 Hz for 20 s: a handful of excited bins.
  const double fs = 200.0;
  std::vector<double> u(4000);
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = ((k / 400) % 2 == 0) ? 1.0 : -1.0;
  const Lag lag{0.95, 3.0, 2};
  const std::string record = WriteRecord("steps", u, lag, fs, 0.003, 21);
  const auto id = Json("identify --quiet --data " + record + " --model lag-delay --domain time --fn 2");
  const auto& m = id["model"];
  CHECK(m["domain"] == "time");
  CHECK(m["stable"] == true);
  for (const auto& p : m["parameters"]) {
    INFO(p.dump());
    if (p["name"] == "gain") CHECK(p["value"].get<double>() == Approx(0.95).epsilon(0.02));
    if (p["name"] == "pole_hz") CHECK(p["value"].get<double>() == Approx(3.0).epsilon(0.05));
    if (p["name"] == "delay_s") CHECK(p["value"].get<double>() == Approx(2.0 / fs).margin(0.2 / fs));
  }
  // The diagnosis ran on the chosen structure in the time domain and found no nonlinear effect
  // in a linear record.
  CHECK(id["diagnosis"]["run"] == true);
  CHECK(id["diagnosis"]["model"] == "lag-delay");
  CHECK(id["diagnosis"]["effect"] != "backlash");
  CHECK(id["diagnosis"]["effect"] != "friction");
}

TEST_CASE("identify refuses a bad --model and --domain", "[cli][identify]") {
  const auto r = rths::test::RunRths("identify --data x.csv --model tf:2");
  CHECK(r.status == 2);
  CHECK_THAT(r.err, Catch::Contains("accepted: auto, four-pole, lag-delay"));
  const auto d = rths::test::RunRths("identify --data x.csv --domain fourier");
  CHECK(d.status == 2);
  CHECK_THAT(d.err, Catch::Contains("--domain"));
}

TEST_CASE("identify on the shipped real MTS record read raw: a stable model within 0.15 dB and 1 deg and the loop file's margin", "[cli][identify]") {
  const std::string record = std::string(RTHS_SHARED_DIR) + "/data/lab_records/mts_press_mr_damper_1A.txt";
  const std::string loop = (rths::test::ScratchDir("identify_structure_mts") / "mts.toml").string();
  const auto id = Json("identify --quiet --data " + record +
                       " --command-column CHANNEL2 --measured-column CHANNEL0 --command-scale 10 --measured-scale 10"
                       " --force-column CHANNEL1 --fn 5 --write-loop " + loop);
  const auto& m = id["model"];
  CHECK(m["stable"] == true);
  // Against the record's own H1 estimate over its excited band.
  CHECK(m["fit_rms_db"].get<double>() < 0.15);
  CHECK(m["fit_rms_deg"].get<double>() < 1.0);
  CHECK(id["error_after"]["frf_rms_db"].get<double>() < 0.15);
  CHECK(id["error_after"]["frf_rms_deg"].get<double>() < 1.0);
  REQUIRE(m["margins"].is_object());
  const auto mg = Json("margin --loop " + loop + " --fn 5");
  const auto& point = mg["curves"][0]["points"][0];
  CHECK(point["nominal"]["ratio"].get<double>() == Approx(m["margins"]["nominal"]["ratio"].get<double>()).epsilon(1e-12));
  CHECK(point["robust_parametric"]["lower_bound"] == m["margins"]["robust_parametric"]["lower_bound"]);
  CHECK(point["robust_parametric"]["certified"] == m["margins"]["robust_parametric"]["certified"]);
}

TEST_CASE("identify --model loop: the grey-box loop file gives the reported margins through margin --loop", "[cli][identify]") {
  // The benchmark's plant with a3, beta1, beta2 away from the file's nominal values.
  const auto plant = [](std::complex<double> s) {
    const double gain = 1.0261, a1b0 = 2.1283e13, a2 = 4.2297e6, a3 = 4.4, beta1 = 430, beta2 = 1.03e5, me = 29.13,
                 ce = 114.6, ke = 1.19e6, tau = 0.001;
    return gain * a1b0 / ((s * s + beta1 * s + beta2) * ((s + a3) * (me * s * s + ce * s + ke) + a2 * s) + a1b0) *
           std::exp(-s * tau);
  };
  // Broadband noise (the frequency domain) and a bang-bang positioning record, 1 Hz square wave,
  // 6 s (too few excited bins: the time domain).
  const auto broadband = rths::test::Record(plant, 5, 20.0, 4096.0, 40.0, 0.0005);
  const auto bang_bang = rths::test::RecordOf(plant, rths::test::BangBang(6.0, 4096.0, 1.0, 0.01), 4096.0, 2e-6, 6);
  for (const auto& [name, r, domain] : std::vector<std::tuple<std::string, rths::identification::MeasuredData, std::string>>{
           {"broadband", broadband, "frequency"}, {"bang_bang", bang_bang, "time"}}) {
    INFO(name);
    const auto dir = rths::test::ScratchDir("identify_grey_box_" + name);
    const std::string record = (dir / "bench.csv").string(), loop = (dir / "fitted.toml").string();
    {
      std::ofstream out(record);
      out.precision(12);
      out << "time,command,measured\n";
      for (std::size_t k = 0; k < r.size(); ++k) out << r.time_s[k] << "," << r.command[k] << "," << r.measured[k] << "\n";
    }
    const std::string source = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_actuator_sdof.toml";
    const auto id = Json("identify --quiet --data " + record + " --model loop --loop " + source +
                         " --fit a3,beta1,beta2 --fn 3 --write-loop " + loop);
    const auto& m = id["model"];
    CHECK(m["structure"] == "loop");
    CHECK(m["domain"] == domain);
    CHECK(m["time_nrmse"].is_number() == (domain == "time"));
    CHECK(m["stable"] == true);
    REQUIRE(m["parameters"].size() == 3);
    CHECK(m["parameters"][1]["value"].get<double>() == Approx(430).epsilon(0.01));
    REQUIRE(m["margins"].is_object());
    const auto mg = Json("margin --loop " + loop + " --fn 3 --term stiffness");
    const auto& point = mg["curves"][0]["points"][0];
    CHECK(point["nominal"]["ratio"].get<double>() == Approx(m["margins"]["nominal"]["ratio"].get<double>()).epsilon(1e-12));
    CHECK(point["robust_parametric"]["lower_bound"] == m["margins"]["robust_parametric"]["lower_bound"]);
  }
}
