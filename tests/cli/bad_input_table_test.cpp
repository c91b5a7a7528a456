// The bad-input table of every subcommand: each malformed input gives exit status 2, one line on
// stderr that names the input, and no output file.
#include <catch2/catch.hpp>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "cli_test_support.hpp"

namespace fs = std::filesystem;
using rths::test::RunRths;

namespace {

struct Case {
  std::string args;    // everything after `rths`
  std::string needle;  // what the one line on stderr must name
};

void Write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::string Binary(std::size_t n, unsigned seed) {
  std::mt19937 gen(seed);
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(gen() & 0xff);
  return s;
}

// A MATLAB v4 file holding one double scalar x (header: type 0 = little-endian double, 1 x 1, real,
// name length 2).
std::string MatV4() {
  std::string s;
  auto i32 = [&](std::int32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  i32(0), i32(1), i32(1), i32(0), i32(2);
  s += std::string("x\0", 2);
  const double x = 1.0;
  s.append(reinterpret_cast<const char*>(&x), 8);
  return s;
}

// A MATLAB v5 file holding one double scalar x: the 128-byte header, then one miMATRIX element
// (array flags, dimensions 1 x 1, name, real part).
std::string MatV5WithOneScalar() {
  std::string s = "MATLAB 5.0 MAT-file, written by the bad-input table";
  s.resize(116, ' ');
  s.append(8, '\0');  // subsystem data offset
  const std::uint16_t version = 0x0100;
  s.append(reinterpret_cast<const char*>(&version), 2);
  s += "IM";
  auto u32 = [&](std::uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  u32(14), u32(64);              // miMATRIX, 64 bytes
  u32(6), u32(8), u32(6), u32(0);  // miUINT32 flags: mxDOUBLE_CLASS
  u32(5), u32(8), u32(1), u32(1);  // miINT32 dimensions 1 x 1
  u32(1), u32(1), s += std::string("x\0\0\0\0\0\0\0", 8);  // miINT8 name "x", padded
  u32(9), u32(8);                // miDOUBLE, 8 bytes
  const double x = 1.0;
  s.append(reinterpret_cast<const char*>(&x), 8);
  return s;
}

// Makes the malformed files of the table in `dir`.
void MakeFiles(const fs::path& dir) {
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_dt002.at2";
  std::ifstream in(gm, std::ios::binary);
  std::string at2((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Write(dir / "empty.at2", "");
  Write(dir / "truncated.at2", at2.substr(0, 600));
  Write(dir / "binary.at2", Binary(4096, 1));
  Write(dir / "huge.at2", "h\nh\nh\nNPTS=  3, DT= .01 SEC\n" + std::string(8 << 20, '7'));
  Write(dir / "nan.at2", "h\nh\nh\nNPTS=  3, DT= .01 SEC\n0.1 nan 0.2\n");
  Write(dir / "zero_dt.at2", "h\nh\nh\nNPTS=  3, DT= .00 SEC\n0.1 0.3 0.2\n");
  Write(dir / "huge_npts.at2", "h\nh\nh\nNPTS= 99999999999999999999999, DT= .01 SEC\n0.1\n");  // found by fuzz_at2
  std::string csv = "time,command,measured\n";
  for (int i = 0; i < 5000; ++i) csv += std::to_string(i / 1024.0) + "," + (i == 77 ? "nan" : std::to_string(std::sin(i * 0.1))) + ",0.5\n";
  Write(dir / "nan.csv", csv);
  std::string inf = "time,command,measured\n";
  for (int i = 0; i < 5000; ++i) inf += std::to_string(i / 1024.0) + ",1," + (i == 900 ? "inf" : "0.5") + "\n";
  Write(dir / "inf.csv", inf);
  std::string jitter = "time,command,measured\n";
  for (int i = 0; i < 5000; ++i) jitter += std::to_string(i / 1024.0 + (i == 2000 ? 0.0004 : 0.0)) + ",1,0.5\n";
  Write(dir / "nonuniform.csv", jitter);
  std::string backwards = "time,command,measured\n";
  for (int i = 0; i < 5000; ++i) backwards += std::to_string((i == 3000 ? 2000 : i) / 1024.0) + ",1,0.5\n";
  Write(dir / "nonmonotonic.csv", backwards);
  Write(dir / "missing.csv", "time,command\n0,1\n0.001,2\n");
  Write(dir / "empty.csv", "");
  // Loop files (the loop-file schema of README.md).
  const std::string sdof = "[structure]\ndamping_ratio = 0.02\n";
  Write(dir / "loop_unknown_param.toml", "[actuator]\nexpression = \"k/(s+k2)\"\n[parameters]\nk = 1\n" + sdof);
  Write(dir / "loop_non_rational.toml", "[actuator]\nexpression = \"exp(-s)/(s+1)\"\n" + sdof);
  // GiNaC would spend minutes on the exact value of this number (found by fuzzing the study loader).
  Write(dir / "loop_huge_number.toml", "[actuator]\nexpression = \"1e999999999/(s+1e999999999)\"\n" + sdof);
  // A gain of 1e300: the margins' squared polynomials would overflow (and a release and a sanitizer
  // build then disagreed on the answer).
  Write(dir / "loop_huge_gain.toml", "[actuator]\nexpression = \"1e300/(s^3 + 600*s^2 + 9e4*s + 2e7)\"\ndelay_s = 0.0015\n" + sdof);
  // A loop gain of 1e50: |A| passes |B| near 1e17 rad/s, and the delay sweep would need ~4e14 points.
  Write(dir / "loop_long_sweep.toml", "[actuator]\nexpression = \"1e50/(s+1)\"\ndelay_s = 0.0015\n" + sdof);
  Write(dir / "loop_improper.toml", "[actuator]\nnumerator = [1, 0, 0]\ndenominator = [1, 1]\n" + sdof);
  // An actuator multiplied by zero (found by fuzz_study: its empty numerator was read out of bounds).
  Write(dir / "loop_zero_gain.toml", "[actuator]\nexpression = \"2e7/(s^3 + 600*s^2 + 9e4*s + 2e7)*0e999\"\ndelay_s = 0.0015\n" + sdof);
  Write(dir / "loop_zero_numerator.toml", "[actuator]\nnumerator = [0]\ndenominator = [1, 1]\n" + sdof);
  Write(dir / "loop_two_forms.toml", "[actuator]\npreset = \"tang2018\"\nexpression = \"1/(s+1)\"\n" + sdof);
  Write(dir / "loop_asymmetric.toml",
        "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[1, 0.5], [0, 1]]\ndamping = [[1, 0], [0, 1]]\n"
        "stiffness = [[10, 0], [0, 10]]\ninterface_dof = 1\n[specimen]\nimpedance = \"1\"\n");
  Write(dir / "loop_dof.toml",
        "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[10, 0], [0, 10]]\ndamping = [[1, 0], [0, 1]]\n"
        "stiffness = [[1000, 0], [0, 1000]]\ninterface_dof = 3\n[specimen]\nimpedance = \"1\"\n");
  Write(dir / "loop_cubic.toml",
        "[actuator]\npreset = \"tang2018\"\n[structure]\nmass = [[10, 0], [0, 10]]\ndamping = [[1, 0], [0, 1]]\n"
        "stiffness = [[1000, 0], [0, 1000]]\ninterface_dof = 1\n[specimen]\nimpedance = \"s^3\"\n");
  Write(dir / "loop_zero_den.toml",
        "[actuator]\npreset = \"tang2018\"\n" + sdof + "[compensator]\nkind = \"custom\"\nnumerator = [1]\ndenominator = [0, 0]\n");
  // Parameter laws of the robust bounds and the loop Monte Carlo.
  const std::string act = "[actuator]\nexpression = \"k*1e4/(s^2 + 100*s + k*1e4)\"\n" + sdof;
  Write(dir / "loop_sigma.toml", "[parameters]\nk = { nominal = 1.0, sigma = -0.1 }\n" + act);
  Write(dir / "loop_range.toml", "[parameters]\nk = { nominal = 1.0, range = [2.0, 0.5] }\n" + act);
  Write(dir / "loop_outside.toml", "[parameters]\nk = { nominal = 3.0, range = [0.5, 2.0] }\n" + act);
  Write(dir / "loop_box_sigmas.toml", "[parameters]\nk = { nominal = 1.0, sigma = 0.1 }\n[uncertainty]\nbox_sigmas = 0\n" + act);
  Write(dir / "loop_named.toml", "[parameters]\nk = { nominal = 1.0, sigma = 0.1 }\n" + act);
  Write(dir / "loop_fixed.toml", "[actuator]\nnumerator = [9e6]\ndenominator = [1, 450, 1.2e5, 9e6]\n" + sdof);
  Write(dir / "loop_ok.toml", "[actuator]\npreset = \"tang2018\"\ndelay_s = 0.001\n" + sdof);
  // A relative-degree-1 actuator cannot give a mass specimen's measured force (impulses).
  Write(dir / "loop_measured_rd1.toml", "[actuator]\nnumerator = [30, 1.2e4, 9e6]\ndenominator = [1, 450, 1.2e5, 9e6]\n" + sdof +
                                            "[specimen]\nterm = \"mass\"\n[sampled_data]\nspecimen_force = \"measured\"\n");
  Write(dir / "loop_measured_named.toml", "[parameters]\ng = { nominal = 1.0, range = [0.9, 1.1] }\n[actuator]\n"
                                             "numerator = [\"30*g\", \"1.2e4*g\", \"9e6*g\"]\ndenominator = [1, 450, 1.2e5, 9e6]\n" + sdof +
                                             "[specimen]\nterm = \"mass\"\n[sampled_data]\nspecimen_force = \"measured\"\n");
  // Tracking controllers of the controller design: the benchmark's case 1 at another rate, and an
  // SDOF loop with a controller (the benchmark's plant without delay).
  std::ifstream case1_in(std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml", std::ios::binary);
  std::string case1((std::istreambuf_iterator<char>(case1_in)), std::istreambuf_iterator<char>());
  const std::string rate = "sample_rate_hz = 4096";
  Write(dir / "loop_controller_2048.toml", case1.replace(case1.find(rate), rate.size(), "sample_rate_hz = 2048"));
  Write(dir / "loop_sdof_controller.toml",
        "[parameters]\nk = { nominal = 1.0, sigma = 0.1 }\n[actuator]\nexpression = \"k*4e5/(s^2 + 900*s + k*4e5)\"\n" + sdof +
            "[controller]\nsample_rate_hz = 4096\nfeedback = { kind = \"pi\", kp = 1, ki = 50 }\n");
  Write(dir / "not_a_folder", "a file\n");
  // MDOF loops of the evaluate rows: one with nothing uncertain.
  Write(dir / "loop_mdof_fixed.toml",
        "[actuator]\nexpression = \"1e4/(s^2 + 140*s + 1e4)\"\n[structure]\nmass = [[10, 0], [0, 10]]\ndamping = [[1, 0], [0, 1]]\n"
        "stiffness = [[1000, -500], [-500, 1000]]\ninterface_dof = 1\n[specimen]\nimpedance = \"100\"\n");
  // The [instrumentation] table's bad inputs.
  const std::string mdof = "[actuator]\nexpression = \"1e4/(s^2 + 140*s + 1e4)\"\n[structure]\nmass = [[10, 0], [0, 10]]\n"
                           "damping = [[1, 0], [0, 1]]\nstiffness = [[1000, -500], [-500, 1000]]\ninterface_dof = 1\n[specimen]\n"
                           "impedance = \"100\"\n[instrumentation]\n";
  Write(dir / "ins_bits.toml", mdof + "converter_bits = 18\n");
  Write(dir / "ins_force_resolution.toml", mdof + "force_converter_range = 100\nforce_converter_resolution = 200\n");
  Write(dir / "ins_power.toml", mdof + "displacement_noise_power = -1e-14\n");
  Write(dir / "ins_both.toml", mdof + "force_noise_power = 1e-3\nforce_noise_rms = 1\n");
  Write(dir / "ins_typo.toml", mdof + "converter_rang = 3.8\n");
  Write(dir / "ins_seed.toml", mdof + "noise_seed = -3\n");
  Write(dir / "ins_bits_range.toml", mdof + "converter_range = 3.8\nconverter_bits = 60\n");
  // Two-column records.
  Write(dir / "record.txt", "0 0.1\n0.01 0.2\n0.02 -0.3\n0.03 0.1\n");
  Write(dir / "record_jitter.txt", "0 0.1\n0.01 0.2\n0.025 -0.3\n0.03 0.1\n");
  Write(dir / "binary.csv", Binary(4096, 2));
  std::string quiet = "time,command,measured\n";
  for (int i = 0; i < 8192; ++i) quiet += std::to_string(i / 1024.0) + ",0,0\n";
  Write(dir / "no_energy.csv", quiet);
  Write(dir / "two_delimiters.csv", "time,command;measured\n0,1;2\n");
  Write(dir / "no_rate.csv", "Operator: me\ncommand,measured\n0,1\n1,2\n2,3\n3,4\n");
  Write(dir / "no_column_row.csv", "Sampling Rate: 100\n0,1\n1,2\n2,3\n3,4\n");
  Write(dir / "v4.mat", MatV4());
  Write(dir / "no_variables.mat", MatV5WithOneScalar());
  Write(dir / "typo.toml", "[study]\ntitle = \"t\"\n\n[[servo]]\nname = \"s\"\npreset = \"tang2018\"\nuncertanty = 0.1\n");
  Write(dir / "wrong_type.toml", "[study]\ntitle = 3\n");
  Write(dir / "binary.toml", Binary(4096, 3));
  Write(dir / "bad_intersample.toml", "[[servo]]\nname = \"s\"\npreset = \"tang2018\"\n[[analysis]]\nkind = \"identification\"\n"
                                         "intersample = \"linear\"\n");
  Write(dir / "mc_loop_weights.toml", "[[loop]]\nname = \"lab\"\n[loop.parameters]\nk = { nominal = 1.0, sigma = 0.1 }\n[loop.actuator]\n"
                                       "expression = \"k*1e4/(s^2 + 100*s + k*1e4)\"\n[[analysis]]\nkind = \"monte_carlo\"\nid = \"mc\"\n"
                                       "loop = \"lab\"\nfn_hz = [2]\nratios = [0.1]\nweights = [\"paper\"]\n");
  Write(dir / "empty_analyses.toml", "[study]\ntitle = \"t\"\n[[servo]]\nname = \"s\"\npreset = \"nonsense\"\n");
  Write(dir / "empty_weights.toml", "[study]\ntitle = \"t\"\n[[servo]]\nname = \"s\"\npreset = \"tang2018\"\n[[analysis]]\n"
                                    "kind = \"margin_curve\"\nid = \"m\"\ntitle = \"m\"\nservo = \"s\"\nfn_hz = [5]\nweights = []\n");
}

}  // namespace

TEST_CASE("Every subcommand refuses malformed input with exit status 2, one line and no output file") {
  const fs::path dir = rths::test::ScratchDir("bad_input_table");
  MakeFiles(dir);
  const std::string d = dir.string() + "/";
  const std::string gm = std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_peer_I-ELC180.at2";
  const std::string sim = "simulate --servo-preset experimental --term stiffness --fn 5 --ratio 0.1 ";
  const std::string c1 = std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml";
  const std::vector<Case> cases = {
      // compensator
      {"compensator --kind custom --servo-preset experimental", "--kind custom"},
      {"compensator --kind lae --loop " + d + "loop_unknown_param.toml --servo-preset experimental", "give one description"},
      // margin --loop
      {"margin --loop " + d + "loop_unknown_param.toml", "actuator.expression"},
      {"margin --loop " + d + "loop_non_rational.toml", "not a rational function"},
      {"margin --loop " + d + "loop_huge_number.toml", "more than 10000 digits"},
      {"margin --loop " + d + "loop_huge_gain.toml", "a coefficient of magnitude 1e+300"},
      {"margin --loop " + d + "loop_long_sweep.toml", "frequency sweep would need"},
      {"margin --loop " + d + "loop_improper.toml", "improper"},
      {"margin --loop " + d + "loop_zero_gain.toml", "identically zero"},
      {"margin --loop " + d + "loop_zero_numerator.toml", "identically zero"},
      {"margin --loop " + d + "loop_two_forms.toml", "preset and expression"},
      {"margin --loop " + d + "loop_asymmetric.toml", "structure.mass"},
      {"margin --loop " + d + "loop_dof.toml", "interface_dof"},
      {"margin --loop " + d + "loop_cubic.toml", "specimen.impedance"},
      {"margin --loop " + d + "loop_zero_den.toml", "denominator"},
      {"margin --loop " + d + "missing_loop.toml", "cannot be read"},
      {"margin --loop " + d + "binary.toml", "binary.toml"},
      {"margin --loop " + d + "loop_ok.toml --servo-preset tang2018", "--loop"},
      {"margin --loop " + d + "loop_fixed.toml --fn 5 --weight fitted:2", "fitted:2 is fitted to the true envelope"},
      {"weight --loop " + d + "loop_ok.toml --servo-preset tang2018", "--loop"},
      {"conservatism --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml --fn 5", "MDOF"},
      {"design --loop " + d + "loop_ok.toml --servo-preset tang2018 --fn 5 --compensator ic", "--loop"},
      {"design --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1.toml --fn 5 --compensator ic", "SDOF"},
      {"weight --loop " + d + "loop_improper.toml", "improper"},
      {"margin --loop " + d + "loop_measured_rd1.toml --sampled-data --fn 2", "specimen_force"},
      {"margin --loop " + d + "loop_ok.toml --sampled-data --integrator euler", "--integrator"},
      // simulate --loop
      {"simulate --loop " + d + "loop_ok.toml --ratio 0.1 --ground-motion " + gm, "--fn"},
      {"simulate --loop " + d + "loop_ok.toml --fn 2 --ground-motion " + gm, "--ratio"},
      {"simulate --loop " + d + "loop_ok.toml --fn 2 --ratio 0.1 --scale 2 --ground-motion " + gm, "--scale"},
      {"simulate --loop " + d + "loop_ok.toml --servo-preset tang2018 --fn 2 --ratio 0.1 --ground-motion " + gm, "--loop"},
      {"simulate --loop " + d + "loop_dof.toml --scale 1 --ground-motion " + gm, "interface_dof"},
      {"simulate --loop " + d + "loop_measured_rd1.toml --fn 2 --ratio 0.1 --ground-motion " + gm, "specimen_force"},
      {"simulate --loop " + d + "missing_loop.toml --fn 2 --ratio 0.1 --ground-motion " + gm, "cannot be read"},
      {"margin --loop " + d + "loop_sigma.toml --fn 5", "'parameters.k': sigma"},
      {"margin --loop " + d + "loop_range.toml --fn 5", "'parameters.k': range"},
      {"margin --loop " + d + "loop_outside.toml --fn 5", "'parameters.k': nominal"},
      {"margin --loop " + d + "loop_box_sigmas.toml --fn 5", "'box_sigmas' in [uncertainty]"},
      {"margin --loop " + d + "loop_fixed.toml --fn 5 --weight box-envelope", "box-envelope needs uncertain parameters"},
      // montecarlo --loop
      {"montecarlo --loop " + d + "loop_sigma.toml --fn 5 --ratio 0.1", "'parameters.k': sigma"},
      {"montecarlo --loop " + d + "loop_range.toml --fn 5 --ratio 0.1", "'parameters.k': range"},
      {"montecarlo --loop " + d + "loop_outside.toml --fn 5 --ratio 0.1", "'parameters.k': nominal"},
      {"montecarlo --loop " + d + "loop_box_sigmas.toml --fn 5 --ratio 0.1", "'box_sigmas' in [uncertainty]"},
      {"montecarlo --loop " + d + "loop_ok.toml --fn 5", "--ratio"},
      {"montecarlo --loop " + d + "loop_ok.toml --fn 5 --ratio 2", "--ratio"},
      {"montecarlo --loop " + d + "loop_ok.toml --ratio 0.1", "--fn"},
      {"montecarlo --loop " + d + "loop_ok.toml --fn 5 --ratio 0.1 --servo-preset tang2018", "--loop"},
      {"montecarlo --loop " + d + "missing_loop.toml --fn 5 --ratio 0.1", "cannot be read"},
      {"montecarlo --loop " + d + "loop_named.toml --fn 5 --ratio 0.1 --compensator foo", "--compensator = 'foo'"},
      {"montecarlo --loop " + d + "loop_measured_named.toml --fn 2 --ratio 0.1", "specimen_force"},
      // simulate: ground-motion flags and the loop file's [instrumentation]
      {sim + "--ground-motion " + gm + " --ground-motion-scale -1", "--ground-motion-scale"},
      {sim + "--ground-motion " + gm + " --ground-motion-scale 0.4 --pga 1", "--ground-motion-scale and --pga"},
      {sim + "--ground-motion " + gm + " --ground-motion-units ft/s2", "--ground-motion-units = 'ft/s2'"},
      {sim + "--ground-motion " + d + "record.txt", "--ground-motion-units"},
      {sim + "--ground-motion " + d + "record_jitter.txt --ground-motion-units g", "uniformly spaced"},
      {sim + "--ground-motion " + d + "absent.txt --ground-motion-units g", "absent.txt"},
      {"simulate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --noise-seed 4", "--noise-seed"},
      {"simulate --loop " + d + "ins_bits.toml --ground-motion " + gm, "converter_bits"},
      {"simulate --loop " + d + "ins_force_resolution.toml --ground-motion " + gm, "force_converter_resolution"},
      {"simulate --loop " + d + "ins_power.toml --ground-motion " + gm, "displacement_noise_power"},
      {"simulate --loop " + d + "ins_both.toml --ground-motion " + gm, "force_noise_power and force_noise_rms"},
      {"simulate --loop " + d + "ins_typo.toml --ground-motion " + gm, "converter_rang"},
      {"simulate --loop " + d + "ins_seed.toml --ground-motion " + gm, "noise_seed"},
      {"simulate --loop " + d + "ins_bits_range.toml --ground-motion " + gm, "converter_bits"},
      // evaluate
      {"evaluate --ground-motion " + gm, "--loop is required"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml", "--ground-motion is required"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --trials 0", "--trials = 0"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --trials x", "--trials"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --trials 3", "--trials"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --threads -1", "--threads"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --pad -1", "--pad"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --ground-motion-scale 0", "--ground-motion-scale"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --ground-motion-scale 0.4 --pga 2", "--pga"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --ground-motion-units G", "--ground-motion-units"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + d + "record.txt", "--ground-motion-units"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + d + "missing.at2", "missing.at2"},
      {"evaluate --loop " + d + "loop_mdof_fixed.toml --ground-motion " + gm + " --noise-seed 2 --no-instrumentation", "--noise-seed"},
      {"evaluate --loop " + d + "loop_ok.toml --ground-motion " + gm, "--loop"},
      {"evaluate --loop " + d + "missing_loop.toml --ground-motion " + gm, "cannot be read"},
      {"evaluate --loop " + d + "ins_power.toml --ground-motion " + gm, "displacement_noise_power"},
      // compensator
      {"compensator --kind lae --delay-steps 0", "--delay-steps"},
      {"compensator --kind lae --delay-steps x", "--delay-steps"},
      {"compensator --kind magic --delay-steps 24", "--kind"},
      {"compensator --kind lae --delay-steps 24 --sample-rate -5", "--sample-rate"},
      {"compensator --kind lae --delay-steps 24 --sample-rate nan", "--sample-rate"},
      {"compensator --kind lae --delay -1", "--delay"},
      {"compensator --kind lae --delay-steps 24 --beta 0.7", "beta"},
      {"compensator --kind lae --delay-steps 24 --gamma 0.2", "gamma"},
      {"compensator --kind plc --delay-steps 24 --w1 0.1 --w2 5", "unstable"},
      {"compensator --kind lae", "--delay"},
      // design
      {"design --servo-preset experimental --compensator lae --fn 10 --max-pole-radius 1", "--max-pole-radius"},
      {"design --servo-preset experimental --compensator plc --fn 10 --max-pole-radius 1.5", "--max-pole-radius"},
      {"design --servo-preset experimental --compensator lae --fn 10 --max-hf-gain 0.5", "--max-hf-gain"},
      {"design --servo-preset experimental --compensator lae --fn 10 --max-tracking-error 0", "--max-tracking-error"},
      {"design --servo-preset experimental --compensator lae --fn 10 --max-tracking-error -1", "--max-tracking-error"},
      {"design --servo-preset experimental --compensator lae --fn 10 --free delta", "--free"},
      {"design --servo-preset experimental --compensator plc --fn 10 --free beta", "--free"},
      {"design --servo-preset experimental --compensator none --fn 10", "--compensator"},
      {"design --servo-preset experimental --compensator lae --fn 10 --objective fastest", "--objective"},
      {"design --servo-preset experimental --compensator lae --fn 10 --tracking-band-hz 5000", "--tracking-band-hz"},
      {"design --servo-preset experimental --compensator lae --fn 0", "--fn"},
      {"design --servo-preset experimental --compensator ic --fn 10 --max-hf-gain 2.5", "--max-hf-gain"},
      // design of a tracking controller (loops with a [controller], no --compensator)
      {"design --loop " + d + "loop_ok.toml --tune feedback.kp", "--tune"},
      {"design --loop " + c1 + " --loop " + d + "loop_ok.toml", "--loop"},
      {"design --loop " + c1 + " --tune feedback.kx", "--tune"},
      {"design --loop " + c1 + " --tune feedback.kd", "--tune"},
      {"design --loop " + c1 + " --loop " + d + "loop_controller_2048.toml", "--loop"},
      {"design --loop " + c1 + " --loop " + d + "loop_sdof_controller.toml", "--loop"},
      {"design --loop " + d + "loop_sdof_controller.toml", "--fn"},
      {"design --loop " + c1 + " --fn 5", "--fn"},
      {"design --loop " + c1 + " --tune feedback.kp --range feedback.kp=3:1", "--range"},
      {"design --loop " + c1 + " --range feedback.kp=abc:2", "--range"},
      {"design --loop " + c1 + " --range feedback.kp", "--range"},
      {"design --loop " + c1 + " --range feedforward.pole=1000:9000", "--range"},
      {"design --loop " + c1 + " --min-phase-margin 200", "--min-phase-margin"},
      {"design --loop " + c1 + " --max-evaluations 0", "--max-evaluations"},
      {"design --loop " + c1 + " --max-tracking-error 0", "--max-tracking-error"},
      {"design --loop " + c1 + " --tracking-band-hz 3000", "--tracking-band-hz"},
      {"design --loop " + c1 + " --max-pole-radius 0.5", "--max-pole-radius"},
      {"design --loop " + c1 + " --objective nominal", "--objective"},
      {"design --loop " + c1 + " --write-loop " + d + "not_a_folder", "--write-loop"},
      {"design --loop " + c1 + " --loop " + c1 + " --write-loop " + d + "designed", "--write-loop"},
      {"design --loop " + c1 + " --tune feedback.kp --max-tracking-error 1e-4 --max-evaluations 2", "--max-tracking-error"},
      {"design --servo-preset tang2018 --compensator lae --fn 5 --tune feedback.kp", "--tune"},
      {"design --loop " + d + "loop_ok.toml --loop " + d + "loop_ok.toml --compensator lae --fn 5", "--loop"},
      // margin
      {"margin --servo-preset tang2018 --fn 0.1:20:20000", "limit of 10000"},
      {"margin --servo-preset tang2018 --fnn 5", "did you mean --fn"},
      // weight
      {"weight --servo-preset tang2018 --order 5", "--order"},
      {"weight --servo-preset tang2018 --order 0", "--order"},
      {"weight --servo-preset tang2018 --band 100:0.1", "--band"},
      {"weight --servo-preset tang2018 --band 1:1", "--band"},
      {"weight --servo-preset tang2018 --uncertainty 1", "--uncertainty"},
      {"weight --servo 1,1,10,100", "right half-plane"},
      // every command that takes any loop names all three ways to give one
      {"weight --order 2", "--loop FILE, --servo"},
      {"conservatism --fn 5", "--loop FILE, --servo"},
      {"margin --fn 5", "--loop FILE, --servo"},
      // conservatism
      {"conservatism --servo-preset tang2018 --fn 5 --orders 0", "--orders"},
      {"conservatism --servo-preset tang2018 --fn 5 --orders 5", "--orders"},
      {"conservatism --servo-preset tang2018 --fn 5 --orders 1-5", "--orders"},
      {"conservatism --servo-preset tang2018 --fn 5 --orders 4-1", "--orders"},
      {"conservatism --servo-preset tang2018 --fn 5 --band 1:1", "--band"},
      {"conservatism --servo-preset tang2018 --fn 5 --band 100:0.1", "--band"},
      {"conservatism --servo-preset tang2018 --fn 5 --band 0.1:1e6", "--band"},
      {"conservatism --servo-preset tang2018 --fn 5 --fit-band narrow", "--fit-band"},
      {"conservatism --servo-preset tang2018 --fn 5 --term torsion", "--term"},
      {"conservatism --servo-preset tang2018 --fn 0", "--fn"},
      {"conservatism --servo-preset tang2018", "--fn"},
      {"conservatism --servo-preset tang2018 --fn 5 --compensator magic", "--compensator"},
      {"conservatism --servo-preset tang2018 --fn 5 --uncertainty 1", "--uncertainty"},
      // montecarlo
      {"montecarlo --servo-preset tang2018 --fn 5 --ratio 1.5", "--ratio"},
      {"montecarlo --servo-preset tang2018 --fn 5 --ratio abc", "--ratio"},
      {"montecarlo --servo-preset tang2018 --fn 5 --ratio 0.1 --samples 0", "--samples"},
      {"montecarlo --servo-preset tang2018 --fn 5 --ratio 0.1 --distribution weird", "distribution"},
      {"montecarlo --servo-preset tang2018 --fn -5 --ratio 0.1", "--fn"},
      {"montecarlo --servo-preset tang2018 --fn 5 --ratio 0.1 --term shear", "--term"},
      {"montecarlo --table1 --servo-preset tang2018 --weight fitted:9", "fitted"},
      // simulate
      {sim + "--ground-motion " + d + "empty.at2", "empty.at2"},
      {sim + "--ground-motion " + d + "truncated.at2", "truncated.at2"},
      {sim + "--ground-motion " + d + "binary.at2", "binary.at2"},
      {sim + "--ground-motion " + d + "huge.at2", "huge.at2"},
      {sim + "--ground-motion " + d + "nan.at2", "nan.at2"},
      {sim + "--ground-motion " + d + "zero_dt.at2", "zero_dt.at2"},
      {sim + "--ground-motion " + d + "huge_npts.at2", "NPTS"},
      {sim + "--ground-motion " + d + "missing.at2", "missing.at2"},
      {"simulate --servo-preset experimental --term stiffness --fn 5 --ratio 1.2 --ground-motion " + gm, "--ratio"},
      {"simulate --servo-preset experimental --term stiffness --fn 0 --ratio 0.1 --ground-motion " + gm, "fn"},
      {"simulate --servo-preset experimental --term stiffness --fn 5 --ratio 1 --ground-motion " + gm, "--ratio"},
      {sim + "--ground-motion " + gm + " --sample-rate 10", "sample rate"},
      {sim + "--ground-motion " + gm + " --pga -1", "pga"},
      {sim + "--ground-motion " + gm + " --effect warp:x=1", "--effect"},
      {sim + "--ground-motion " + gm + " --effect transport_delay:delay_s=-1", "delay_s"},
      {sim + "--ground-motion " + gm + " --scheme euler", "--scheme"},
      {"simulate --servo-preset experimental --fn 1500 --ratio 0.1 --ground-motion " + gm, "twice the natural frequency"},
      // identify
      {"identify --data " + d + "nan.csv", "nan.csv"},
      {"identify --data " + d + "inf.csv", "inf.csv"},
      {"identify --data " + d + "nonuniform.csv", "nonuniform.csv"},
      {"identify --data " + d + "nonmonotonic.csv", "nonmonotonic.csv"},
      {"identify --data " + d + "missing.csv", "measured"},
      {"identify --data " + d + "empty.csv", "empty.csv"},
      {"identify --data " + d + "binary.csv", "binary.csv"},
      {"identify --data " + d + "no_energy.csv", "no_energy.csv"},
      {"identify --data " + d + "absent.csv", "absent.csv"},
      {"identify --data " + d + "two_delimiters.csv", "two delimiters"},
      {"identify --data " + d + "v4.mat", "v4"},
      {"identify --data " + d + "no_variables.mat", "variable 'time' is missing"},
      {"identify --data " + d + "no_energy.csv --intersample linear", "--intersample"},
      {"identify --data " + d + "no_rate.csv", "--sample-rate"},
      {"identify --data " + d + "no_column_row.csv", "no row before the data (line 2) holds the columns 'command' and 'measured'"},
      {"identify --data " + d + "no_column_row.csv --command-column '#1' --measured-column '#9'", "#9 is beyond the columns"},
      {"identify --data " + d + "no_column_row.csv --command-column '#0' --measured-column '#2'", "'#0' is not a 1-based index"},
      {"identify --data " + d + "no_energy.csv --command-scale 0", "--command-scale = 0"},
      {"identify --data " + d + "no_energy.csv --measured-scale inf", "--measured-scale = inf"},
      {"identify --data " + d + "no_energy.csv --sample-rate 0", "--sample-rate = 0"},
      {"identify --data " + d + "no_energy.csv --sample-rate -5", "--sample-rate = -5"},
      {"identify --data " + d + "no_energy.csv --time-column time --sample-rate 1024", "both set the time"},
      {"identify --data " + d + "no_energy.csv --force-scale 2", "--force-scale needs --force-column"},
      {"identify --data " + d + "v4.mat --command-column '#2'", "is an index"},
      // bode
      {"bode --freq 1,10", "--loop"},
      {"bode --loop " + d + "loop_ok.toml", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq ''", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq 1,-5", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq 0,1", "must be > 0"},
      {"bode --loop " + d + "loop_ok.toml --freq 1,nan", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq 1,inf", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq 1,,2", "--freq"},
      {"bode --loop " + d + "loop_ok.toml --freq 10:1:5", "STOP must be greater than START"},
      {"bode --loop " + d + "loop_ok.toml --freq 1,1e300", "double precision"},
      {"bode --loop " + d + "missing_loop.toml --freq 1", "cannot be read"},
      {"bode --loop " + d + "binary.toml --freq 1", "binary.toml"},
      {"bode --loop " + d + "loop_improper.toml --freq 1", "improper"},
      {"bode --loop " + d + "loop_unknown_param.toml --freq 1", "actuator.expression"},
      // virtual-lab
      {"virtual-lab --servo-preset tang2018 --duration -1", "--duration"},
      {"virtual-lab --servo-preset tang2018 --effect gain_error:gain=abc", "--effect"},
      {"virtual-lab --servo-preset tang2018 --sample-rate 0", "--sample-rate"},
      // study
      {"study " + d + "typo.toml", "uncertanty"},
      {"study " + d + "wrong_type.toml", "title"},
      {"study " + d + "binary.toml", "binary.toml"},
      {"study " + d + "empty_analyses.toml", "nonsense"},
      {"study " + d + "empty_weights.toml", "weights"},
      {"study " + d + "bad_intersample.toml", "intersample"},
      {"study " + d + "mc_loop_weights.toml", "weights"},
      {"study " + d + "absent.toml", "absent.toml"},
  };
  for (const auto& c : cases) {
    const fs::path out = dir / "out.json";
    const fs::path csv = dir / "out.csv";
    std::string args = c.args + " --json " + out.string();
    if (c.args.rfind("virtual-lab", 0) == 0) args = c.args + " --out " + csv.string();
    if (c.args.rfind("study", 0) == 0) args = c.args + " --out " + (dir / "study_out").string() + " --json " + out.string();
    INFO(args);
    const auto r = RunRths(args);
    INFO("stderr: " << r.err);
    CHECK(r.status == 2);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_THAT(r.err, Catch::Contains(c.needle));
    CHECK(r.err.find("Options::") == std::string::npos);  // no internal type names
    CHECK_FALSE(fs::exists(out));
    CHECK_FALSE(fs::exists(csv));
    CHECK_FALSE(fs::exists(dir / "study_out"));
  }
}

TEST_CASE("A study whose output folder cannot be written fails with exit status 2 and leaves nothing") {
  const fs::path dir = rths::test::ScratchDir("study_unwritable");
  const auto r = RunRths("study " + std::string(RTHS_SOURCE_DIR) + "/studies/closed_loop.toml --out /proc/rths-cannot-write-here --quiet");
  CHECK(r.status == 2);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK_THAT(r.err, Catch::Contains("/proc/rths-cannot-write-here"));
}

TEST_CASE("The same inputs give byte-identical JSON across runs and thread counts") {
  const fs::path dir = rths::test::ScratchDir("determinism");
  const std::vector<std::string> commands = {
      "margin --servo-preset tang2018 --term all --fn 1,7 --weight envelope",
      "montecarlo --servo-preset tang2018 --fn 5 --ratio nominal --samples 3000 --seed 11",
      "compensator --kind plc --delay-steps 24",
      "weight --servo-preset experimental --order 1",
      "conservatism --servo-preset tang2018 --term stiffness --fn 1,5 --orders 1-2",
      "design --loop " + std::string(RTHS_SOURCE_DIR) + "/studies/loops/benchmark_case1_sample_controller.toml --tune feedback.kp,feedforward.zero "
      "--max-evaluations 6",
  };
  int k = 0;
  for (const auto& c : commands) {
    std::string first;
    for (int threads : {1, 2, 4}) {
      const fs::path out = dir / ("out" + std::to_string(k++) + ".json");
      const std::string t = c.rfind("montecarlo", 0) == 0 ? " --threads " + std::to_string(threads) : "";
      const auto r = RunRths("--reproducible " + c + t + " --json " + out.string());
      REQUIRE(r.status == 0);
      const std::string text = rths::test::ReadAll(out);
      REQUIRE_FALSE(text.empty());
      CHECK(text.find("_time_s") == std::string::npos);
      CHECK(text.find("\"threads\"") == std::string::npos);
      if (first.empty()) first = text;
      INFO(c << " threads " << threads);
      CHECK(text == first);
    }
  }
}

TEST_CASE("rths study refuses a non-empty output folder without an earlier run, keeps the user's file, and --force writes beside it") {
  const fs::path dir = rths::test::ScratchDir("study_nonempty");
  Write(dir / "tiny.toml",
        "[study]\ntitle = \"t\"\ncompile = false\n[[servo]]\nname = \"s\"\npreset = \"tang2018\"\n"
        "[[analysis]]\nkind = \"software\"\nid = \"sw\"\ntitle = \"Software\"\n");
  const fs::path out = dir / "papers";
  fs::create_directories(out);
  Write(out / "thesis.tex", "mine");
  auto r = RunRths("study " + (dir / "tiny.toml").string() + " --out " + out.string() + " --quiet");
  CHECK(r.status == 2);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK_THAT(r.err, Catch::Contains("papers") && Catch::Contains("--force"));
  CHECK(rths::test::ReadAll(out / "thesis.tex") == "mine");
  CHECK_FALSE(fs::exists(out / "report.tex"));
  r = RunRths("study " + (dir / "tiny.toml").string() + " --out " + out.string() + " --quiet --force");
  INFO(r.err);
  CHECK(r.status == 0);
  CHECK(rths::test::ReadAll(out / "thesis.tex") == "mine");
  CHECK(fs::exists(out / "report.tex"));
  // Now the folder holds an earlier run: a second run needs no --force and still keeps thesis.tex.
  r = RunRths("study " + (dir / "tiny.toml").string() + " --out " + out.string() + " --quiet");
  CHECK(r.status == 0);
  CHECK(rths::test::ReadAll(out / "thesis.tex") == "mine");
}
