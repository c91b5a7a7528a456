#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_test_support.hpp"

using rths::test::RunRths;

namespace {
const std::string kElCentro = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
std::string Case(int k) { return std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case" + std::to_string(k) + "_sample_controller.toml"; }
const char* const kCriteria[] = {"J1", "J2", "J3", "J4", "J5", "J6", "J7", "J8", "J9"};
}  // namespace

TEST_CASE("rths simulate writes the verdict, peaks and tracking error as JSON and the histories as CSV") {
  const auto dir = rths::test::ScratchDir("simulate_json");
  const auto json = (dir / "s.json").string();
  const auto csv = (dir / "s.csv").string();
  const auto r = RunRths("simulate --servo-preset experimental --term stiffness --fn 5 --ratio 0.14 --ground-motion '" +
                         kElCentro + "' --pga 1.0 --pad 10 --effect transport_delay:delay_s=0.002 --json " + json +
                         " --out " + csv);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(rths::test::ReadAll(json));
  for (const char* key : {"stable", "growth_rate_per_s", "peak_desired", "peak_achieved", "tracking_nrmse", "verdict"})
    CHECK(j.contains(key));
  CHECK(j["stable"] == false);  // Section 5.2 plant at p = 0.14 with an undeclared 2 ms delay
  CHECK(j["growth_rate_per_s"].get<double>() > 0.0);
  CHECK(j["inputs"]["effects"][0] == "transport_delay:delay_s=0.002");
  CHECK(j["inputs"]["pga_m_s2"].get<double>() == Approx(1.0));
  CHECK(j["inputs"]["ratio"] == 0.14);
  CHECK(j["inputs"]["record_points"] == 4000);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  CHECK(header.rfind("time_s,ground_acceleration_m_s2,desired_displacement_m", 0) == 0);
  std::size_t rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  CHECK(rows == j["steps"].get<std::size_t>());
}

TEST_CASE("rths simulate with a compensator reports the delay it used and a stable verdict at p = 0.20") {
  const auto r = RunRths("simulate --servo-preset experimental --fn 5 --ratio 0.2 --ground-motion '" + kElCentro +
                         "' --pga 1 --pad 10 --compensator lae --delay-steps 18 --json -");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["stable"] == true);
  CHECK(j["inputs"]["compensator"] == "lae");
  CHECK(j["inputs"]["delay_steps"] == 18);
}

TEST_CASE("rths simulate refuses bad input with one line, exit status 2 and no output file") {
  const auto dir = rths::test::ScratchDir("simulate_bad");
  const auto bad_at2 = (dir / "bad.at2").string();
  {
    std::ofstream out(bad_at2);
    out << "line 1\nline 2\nline 3\nNPTS=  3, DT= .01000 SEC\n0.1 0.2\n";
  }
  const auto json = (dir / "bad.json").string();
  const std::string base = "simulate --servo-preset experimental --fn 5 --pga 1 ";
  const std::pair<std::string, std::string> cases[] = {
      {"--ratio 0.1 --ground-motion " + (dir / "missing.at2").string(), "cannot be opened"},
      {"--ratio 0.1 --ground-motion " + bad_at2, "NPTS = 3 but 2 values"},
      {"--ratio 1.5 --ground-motion '" + kElCentro + "'", "--ratio = 1.5"},
      {"--ratio -0.1 --ground-motion '" + kElCentro + "'", "[0, 1)"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --sample-rate 100", "highest frequency of interest"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --effect warp:speed=9", "--effect"},
      {"--ratio 0.1 --ground-motion '" + kElCentro + "' --compensator magic", "--compensator"},
      {"--ratio 0.1", "--ground-motion is required"},
  };
  for (const auto& [args, needle] : cases) {
    const auto r = RunRths(base + args + " --json " + json);
    INFO(args << "\n" << r.err);
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains(needle));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(std::filesystem::exists(json));
  }
}

TEST_CASE("rths simulate --loop runs an MDOF loop: stable below and unstable above its sampled-data margin") {
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml";
  const auto m = RunRths("margin --loop " + loop + " --sampled-data --no-parametric --json -");
  REQUIRE(m.status == 0);
  const double margin = nlohmann::json::parse(m.out)["sampled_data"]["specimen_scale_margin"];
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  for (double factor : {0.95, 1.05}) {
    std::ostringstream args;
    args.precision(17);
    args << "simulate --loop " << loop << " --scale " << factor * margin << " --ground-motion " << gm << " --pad 20 --json -";
    const auto r = RunRths(args.str());
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["stable"] == (factor < 1.0));
    CHECK(j["inputs"]["specimen_force"] == "reconstructed");
    CHECK(j.contains("conventions"));
  }
}

TEST_CASE("With the benchmark's sample controller the sampled-data margin and the time-domain virtual RTHS agree within 1 %") {
  // The z-domain loop closes the discrete PI and lead around the ZOH plant with the load cell's
  // force one sample late (polynomials and their w images); the virtual RTHS runs the plant's state
  // recursion under the same controllers sample by sample: two constructions of one loop.
  const std::string loop = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml";
  const auto m = RunRths("margin --loop " + loop + " --sampled-data --no-parametric --json -");
  INFO(m.err);
  REQUIRE(m.status == 0);
  const double margin = nlohmann::json::parse(m.out)["sampled_data"]["specimen_scale_margin"];
  CHECK(margin > 4.0);
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  for (double factor : {0.99, 1.01}) {
    std::ostringstream args;
    args.precision(17);
    args << "simulate --loop " << loop << " --scale " << factor * margin << " --ground-motion " << gm
         << " --ground-motion-scale 0.4 --no-instrumentation --pad 40 --json -";
    const auto r = RunRths(args.str());
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    INFO("scale " << factor << " x " << margin);
    CHECK(j["stable"] == (factor < 1.0));
  }
}

namespace {
// The rows of a histories CSV (the 7 first columns: time, ground acceleration, desired, command,
// achieved, specimen force, reference).
std::vector<std::vector<double>> CsvRows(const std::filesystem::path& file, std::string* header) {
  std::ifstream in(file);
  std::getline(in, *header);
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    std::vector<double> row(7);
    for (double& v : row) s >> v;
    rows.push_back(row);
  }
  return rows;
}
}  // namespace

TEST_CASE("rths simulate: a true actuator's delay given as --effect and the same delay written in the loop file give one run") {
  // The same rig two ways: the model without the delay and a true actuator that has it, or a loop
  // file whose actuator has it. Without a compensator (which would be designed on each model), the
  // two runs drive the same plant: the same histories, verdict and criteria.
  const auto dir = rths::test::ScratchDir("simulate_effect_as_file");
  const auto file = (dir / "delayed.toml").string();
  std::ofstream(file) << "[actuator]\npreset = \"experimental\"\ndelay_s = 0.0023\n[structure]\ndamping_ratio = 0.02\n";
  const std::string common = " --fn 5 --ratio 0.1 --ground-motion '" + kElCentro + "' --pga 1 --pad 5 --json - --out ";
  const auto a = RunRths("simulate --servo-preset experimental --effect transport_delay:delay_s=0.0023" + common + (dir / "effect.csv").string());
  const auto b = RunRths("simulate --loop " + file + common + (dir / "file.csv").string());
  INFO(a.err << b.err);
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(ja["inputs"]["effects"][0] == "transport_delay:delay_s=0.0023");
  CHECK(ja["stable"] == jb["stable"]);
  CHECK(ja["steps"] == jb["steps"]);
  constexpr double kRoundOff = 1e-9;
  const double peak = jb["peak_desired"];
  CHECK_THAT(ja["peak_desired"].get<double>(), Catch::Matchers::WithinAbs(peak, kRoundOff * peak));
  CHECK_THAT(ja["tracking_nrmse"].get<double>(), Catch::Matchers::WithinRel(jb["tracking_nrmse"].get<double>(), 1e-6));
  // J1-J5 (an SDOF structure has no storeys 2 and 3: J6-J9 are null in both).
  for (const char* key : kCriteria) {
    INFO(key);
    if (std::string(key) >= "J6") {
      CHECK(ja["evaluation"][key].is_null());
      CHECK(jb["evaluation"][key].is_null());
      continue;
    }
    REQUIRE(ja["evaluation"][key].is_number());
    CHECK_THAT(ja["evaluation"][key].get<double>(), Catch::Matchers::WithinRel(jb["evaluation"][key].get<double>(), 1e-6));
  }
  std::string ha, hb;
  const auto ra = CsvRows(dir / "effect.csv", &ha), rb = CsvRows(dir / "file.csv", &hb);
  CHECK(ha == hb);
  REQUIRE(ra.size() == rb.size());
  REQUIRE(ra.size() == ja["steps"].get<std::size_t>());
  for (std::size_t k = 0; k < ra.size(); ++k)
    for (int c : {2, 3, 4}) CHECK_THAT(ra[k][c], Catch::Matchers::WithinAbs(rb[k][c], kRoundOff * peak * 10.0));
}

TEST_CASE("rths simulate runs a true actuator's effects on any loop: noise joins the instrumentation and backlash moves the run") {
  const auto dir = rths::test::ScratchDir("simulate_effect_loop");
  const auto named = (dir / "named.toml").string();
  std::ofstream(named) << "[actuator]\nexpression = \"120^2/(s^2 + 1.2*120*s + 120^2)\"\ndelay_s = 0.002\n[structure]\ndamping_ratio = 0.02\n";
  const std::string common = "simulate --loop " + named + " --fn 3 --ratio 0.1 --ground-motion '" + kElCentro + "' --pad 5 --json -";
  const auto plain = RunRths(common);
  const auto noisy = RunRths(common + " --effect noise:rms=1e-5 --noise-seed 4");
  const auto play = RunRths(common + " --effect backlash:width=2e-4");
  INFO(plain.err << noisy.err << play.err);
  REQUIRE(plain.status == 0);
  REQUIRE(noisy.status == 0);
  REQUIRE(play.status == 0);
  const auto jp = nlohmann::json::parse(plain.out), jn = nlohmann::json::parse(noisy.out), jb = nlohmann::json::parse(play.out);
  // The noise is the sensor's: per sample, with the seed given; the loop has no [instrumentation].
  CHECK(jn["instrumentation"]["displacement_noise_std_m"].get<double>() == Approx(1e-5).epsilon(1e-12));
  CHECK(jn["inputs"]["noise_seed"] == 4);
  CHECK(jn["inputs"]["instrumentation"] == false);
  CHECK(jp["inputs"]["noise_seed"].is_null());
  for (const auto* j : {&jp, &jn, &jb})
    for (const char* key : {"J1", "J2", "J3", "J4", "J5"}) CHECK((*j)["evaluation"][key].is_number());
  // Noise and play each change what is tracked; neither run is the plain one.
  CHECK(jn["evaluation"]["J2"].get<double>() != jp["evaluation"]["J2"].get<double>());
  CHECK(jb["evaluation"]["J2"].get<double>() > jp["evaluation"]["J2"].get<double>());
  // Backlash with a measured force is refused, naming why.
  const auto measured = (dir / "measured.toml").string();
  std::ofstream(measured) << "[actuator]\nexpression = \"120^2/(s^2 + 1.2*120*s + 120^2)\"\n[structure]\ndamping_ratio = 0.02\n"
                             "[sampled_data]\nspecimen_force = \"measured\"\n";
  const auto refused = RunRths("simulate --loop " + measured + " --fn 3 --ratio 0.1 --ground-motion '" + kElCentro +
                               "' --pad 5 --effect backlash:width=2e-4 --json -");
  CHECK(refused.status == 2);
  CHECK_THAT(refused.err, Catch::Contains("--effect") && Catch::Contains("measured"));
}

TEST_CASE("rths simulate --loop reports J1-J9, the scale and PGA used, every storey and the force capacity") {
  const auto dir = rths::test::ScratchDir("simulate_benchmark");
  const auto csv = (dir / "h.csv").string();
  const auto r = RunRths("simulate --loop " + Case(1) + " --ground-motion " + kElCentro + " --ground-motion-scale 0.4 --pad 5 --json - --out " + csv);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : kCriteria) CHECK(j["evaluation"][key].is_number());
  CHECK(j["evaluation_samples"] == 163840);  // the record's 40 s at 4096 Hz, not the pad
  CHECK(j["inputs"]["ground_motion_scale"] == 0.4);
  CHECK(j["inputs"]["pga_m_s2"].get<double>() <= 0.4 * j["inputs"]["record_pga_m_s2"].get<double>() * (1.0 + 1e-12));
  CHECK(j["inputs"]["pga_m_s2"].get<double>() > 0.39 * j["inputs"]["record_pga_m_s2"].get<double>());
  CHECK(j["controller"] == true);
  CHECK(j["instrumentation"]["noise_seed"] == 1);
  CHECK(j["force_capacity_n"] == 8900.0);
  CHECK(j["capacity_exceeded"] == false);
  CHECK(j["peak_specimen_force_n"].get<double>() > 0.0);
  CHECK(j["peak_storey_displacement"].size() == 3);
  CHECK(j["peak_reference_storey_displacement"].size() == 3);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  for (const char* column : {"storey_1_m", "storey_2_m", "storey_3_m", "reference_storey_1_m", "reference_storey_3_m", "measured_displacement_m",
                             "target_m", "physical_specimen_force_n"})
    CHECK_THAT(header, Catch::Contains(column));
  // The table prints the criteria as the benchmark does: J1 to 0.1 ms, J2-J9 to 0.01 %.
  const auto t = RunRths("simulate --loop " + Case(1) + " --ground-motion " + kElCentro + " --ground-motion-scale 0.4 --pad 5");
  REQUIRE(t.status == 0);
  std::ostringstream j1, j4;
  j1.setf(std::ios::fixed);
  j1.precision(1);
  j1 << j["evaluation"]["J1"].get<double>();
  j4.setf(std::ios::fixed);
  j4.precision(2);
  j4 << j["evaluation"]["J4"].get<double>();
  CHECK_THAT(t.out, Catch::Contains("J1 tracking delay [ms]") && Catch::Contains(j1.str()) && Catch::Contains(j4.str()));
  CHECK_THAT(t.out, Catch::Contains("scale 0.4, PGA"));
  // Without instrumentation: no noise, other criteria.
  const auto ideal = RunRths("simulate --loop " + Case(1) + " --ground-motion " + kElCentro + " --ground-motion-scale 0.4 --pad 5 --no-instrumentation --json -");
  REQUIRE(ideal.status == 0);
  const auto k = nlohmann::json::parse(ideal.out);
  CHECK(k["instrumentation"].is_null());
  CHECK(k["evaluation"]["J2"] != j["evaluation"]["J2"]);
}

TEST_CASE("rths simulate reads a two-column record in the unit given, the same as the AT2 it was written from") {
  const auto dir = rths::test::ScratchDir("simulate_two_columns");
  // El Centro's first 10 s written as time and m/s^2.
  std::ifstream at2(kElCentro);
  std::string line;
  for (int i = 0; i < 4; ++i) std::getline(at2, line);
  std::ofstream out(dir / "elcentro.txt");
  out.precision(17);
  out << "time_s acceleration_m_s2\n";
  int k = 0;
  for (double g; k < 1000 && at2 >> g; ++k) out << k * 0.01 << " " << g * 9.80665 << "\n";
  out.close();
  std::ofstream at2_short(dir / "elcentro.at2");
  at2_short.precision(17);
  std::ifstream again(kElCentro);
  for (int i = 0; i < 3; ++i) std::getline(again, line), at2_short << line << "\n";
  std::getline(again, line);
  at2_short << "NPTS=  1000, DT= .01000 SEC\n";
  k = 0;
  for (double g; k < 1000 && again >> g; ++k) at2_short << g << "\n";
  at2_short.close();
  const std::string common = "simulate --loop " + Case(1) + " --pad 2 --ground-motion-scale 0.4 --json - --ground-motion ";
  const auto a = RunRths(common + (dir / "elcentro.txt").string() + " --ground-motion-units m/s2");
  const auto b = RunRths(common + (dir / "elcentro.at2").string());
  INFO(a.err << b.err);
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(ja["inputs"]["ground_motion_units"] == "m/s2");
  CHECK(ja["inputs"]["record_points"] == 1000);
  // The same samples (printed to 17 digits): the same run to round-off of the unit conversion.
  for (const char* key : kCriteria) CHECK_THAT(ja["evaluation"][key].get<double>(), Catch::Matchers::WithinRel(jb["evaluation"][key].get<double>(), 1e-9));
}
