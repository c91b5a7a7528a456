#include "model/loop_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "lti/check.hpp"
#include "model/loop_file_detail.hpp"
#include "model/toml_table_reader_detail.hpp"

namespace rths::model {

namespace {

using detail::RequireTable;
using detail::TableReader;
using detail::TypeName;

std::string Number17(double x) { return fmt::format("{:.17g}", x); }

// An array whose entries are numbers or formula strings, as formula strings.
std::optional<std::vector<std::string>> FormulaList(TableReader& r, const std::string& key) {
  const toml::node* n = r.Get(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) r.Fail(*n, key, fmt::format("expected an array of numbers or formula strings, got {}", TypeName(n->type())));
  if (a->empty()) r.Fail(*n, key, "must not be empty");
  std::vector<std::string> out;
  for (const auto& e : *a) {
    if (e.is_number()) {
      const double v = *e.value<double>();
      if (!std::isfinite(v)) r.Fail(e, key, "entries must be finite");
      out.push_back(Number17(v));
    } else if (e.is_string()) {
      out.push_back(*e.value<std::string>());
    } else {
      r.Fail(e, key, fmt::format("expected numbers or formula strings, found {} in it", TypeName(e.type())));
    }
  }
  return out;
}

std::vector<double> Numbers(TableReader& r, const std::string& key, const toml::node& n) {
  const toml::array* a = n.as_array();
  if (!a) r.Fail(n, key, fmt::format("expected an array of numbers, got {}", TypeName(n.type())));
  if (a->empty()) r.Fail(n, key, "must not be empty");
  std::vector<double> out;
  for (const auto& e : *a) {
    if (!e.is_number()) r.Fail(e, key, fmt::format("expected an array of numbers, found {} in it", TypeName(e.type())));
    const double v = *e.value<double>();
    if (!std::isfinite(v)) r.Fail(e, key, "entries must be finite");
    out.push_back(v);
  }
  return out;
}

Eigen::MatrixXd Matrix(TableReader& r, const std::string& key, const toml::node& n) {
  const toml::array* rows = n.as_array();
  if (!rows || rows->empty()) r.Fail(n, key, "expected a matrix: an array of rows, each an array of numbers");
  Eigen::MatrixXd m;
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const auto row = Numbers(r, key, (*rows)[i]);
    if (i == 0) m.resize(static_cast<Eigen::Index>(rows->size()), static_cast<Eigen::Index>(row.size()));
    if (static_cast<Eigen::Index>(row.size()) != m.cols())
      r.Fail((*rows)[i], key, fmt::format("row {} has {} entries, row 1 has {}", i + 1, row.size(), m.cols()));
    for (std::size_t j = 0; j < row.size(); ++j) m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = row[j];
  }
  return m;
}

void ReadParameters(const toml::table& t, const std::string& file, LoopDescription* loop) {
  for (auto&& [k, entry] : t) {
    const toml::node& node = entry;  // a structured binding cannot be captured by a lambda in C++17
    const std::string name(k.str());
    LoopParameter p;
    p.name = name;
    const std::string key = "parameters." + name;
    auto fail = [&](const std::string& what) {
      throw std::invalid_argument(fmt::format("{}:{}: key '{}': {}", file, node.source().begin.line, key, what));
    };
    if (name == "s") fail("'s' is the Laplace variable and cannot name a parameter");
    if (node.is_number()) {
      p.nominal = *node.value<double>();
    } else if (const toml::table* pt = node.as_table()) {
      TableReader r(*pt, key, file);
      const auto nominal = r.Number("nominal");
      const auto sigma = r.Number("sigma");
      const auto relative = r.Number("relative");
      const toml::node* range = r.Get("range");
      r.Finish({"nominal", "sigma", "range", "relative"});
      if (!nominal) fail("needs nominal = <number> (or write the parameter as a plain number)");
      p.nominal = *nominal;
      if (sigma) {
        if (!(*sigma > 0.0)) fail(fmt::format("sigma = {:g}: must be > 0", *sigma));
        p.sigma = *sigma;
      }
      if (range && relative) fail("give range or relative, not both");
      if (range) {
        const auto v = Numbers(r, "range", *range);
        if (v.size() != 2) fail(fmt::format("range has {} entries: expected [lower, upper]", v.size()));
        if (!(v[0] < v[1])) fail(fmt::format("range = [{:g}, {:g}]: the lower end must be below the upper", v[0], v[1]));
        if (p.nominal < v[0] || p.nominal > v[1])
          fail(fmt::format("nominal = {:g} is outside its range [{:g}, {:g}]", p.nominal, v[0], v[1]));
        p.lower = v[0];
        p.upper = v[1];
      }
      if (relative) {
        if (!(*relative > 0.0 && *relative < 1.0)) fail(fmt::format("relative = {:g}: must be in (0, 1)", *relative));
        if (p.nominal == 0.0) fail("relative needs a non-zero nominal (give a range instead)");
        const double a = p.nominal * (1.0 - *relative), b = p.nominal * (1.0 + *relative);
        p.lower = std::min(a, b);
        p.upper = std::max(a, b);
      }
    } else {
      fail(fmt::format("expected a number or a table {{nominal, sigma, range, relative}}, got {}", TypeName(node.type())));
    }
    if (!std::isfinite(p.nominal)) fail("nominal must be finite");
    loop->parameters.push_back(p);
  }
}

void ReadActuator(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[actuator]", file);
  const auto preset = r.String("preset");
  const auto coefficients = FormulaList(r, "coefficients");
  const auto numerator = FormulaList(r, "numerator");
  const auto denominator = FormulaList(r, "denominator");
  const auto expression = r.String("expression");
  // delay_s: a number, or a formula in the parameters (an uncertain delay).
  const toml::node* delay_node = r.Get("delay_s");
  std::optional<double> delay;
  if (delay_node) {
    if (delay_node->is_number()) {
      delay = *delay_node->value<double>();
      if (!std::isfinite(*delay)) r.Fail(*delay_node, "delay_s", "must be finite");
    } else if (delay_node->is_string()) {
      loop->actuator.delay_formula = *delay_node->value<std::string>();
    } else {
      r.Fail(*delay_node, "delay_s", fmt::format("expected a number [s] or a formula string in the parameters, got {}", TypeName(delay_node->type())));
    }
  }
  r.Finish({"preset", "coefficients", "numerator", "denominator", "expression", "delay_s"});
  std::vector<std::string> forms;
  if (preset) forms.push_back("preset");
  if (coefficients) forms.push_back("coefficients");
  if (numerator || denominator) forms.push_back("numerator/denominator");
  if (expression) forms.push_back("expression");
  if (forms.size() != 1)
    r.FailTable(forms.empty() ? "needs exactly one of preset, coefficients, numerator + denominator, expression"
                              : "gives " + detail::Join(forms, " and ") + ": exactly one actuator form is allowed");
  auto& a = loop->actuator;
  if (preset) {
    a.form = ActuatorForm::kPreset;
    a.preset = *preset;
    bool known = false;
    for (const auto& n : ServoModel::PresetNames()) known = known || n == *preset;
    if (!known) r.Fail(*t.get("preset"), "preset", fmt::format("'{}' is not a preset (accepted: {})", *preset, detail::Join(ServoModel::PresetNames())));
  } else if (coefficients) {
    if (coefficients->size() != 4)
      r.Fail(*t.get("coefficients"), "coefficients", fmt::format("has {} entries: Eq. 1 takes [a3, a2, a1, a0]", coefficients->size()));
    a.form = ActuatorForm::kCoefficients;
    a.numerator = {(*coefficients)[3]};
    a.denominator = {"1", (*coefficients)[0], (*coefficients)[1], (*coefficients)[2], (*coefficients)[3]};
  } else if (numerator || denominator) {
    if (!numerator || !denominator) r.FailTable("numerator and denominator go together");
    a.form = ActuatorForm::kRational;
    a.numerator = *numerator;
    a.denominator = *denominator;
  } else {
    a.form = ActuatorForm::kExpression;
    a.expression = *expression;
  }
  if (delay) {
    if (!(*delay >= 0.0)) r.Fail(*t.get("delay_s"), "delay_s", fmt::format("{:g} s: must be >= 0", *delay));
    a.delay_s = *delay;
  }
  if (!a.delay_formula.empty()) {
    try {
      a.delay_s = loop->DelayAt();
    } catch (const std::invalid_argument& e) {
      r.Fail(*t.get("delay_s"), "delay_s", e.what());
    }
  }
}

void ReadStructure(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[structure]", file);
  loop->damping_ratio = r.Number("damping_ratio");
  const toml::node* m = r.Get("mass");
  const toml::node* c = r.Get("damping");
  const toml::node* k = r.Get("stiffness");
  const auto dof = r.Integer("interface_dof");
  r.Finish({"damping_ratio", "mass", "damping", "stiffness", "interface_dof"});
  if (!m && !c && !k) {
    if (dof) r.Fail(*t.get("interface_dof"), "interface_dof", "is for MDOF structures (mass, damping, stiffness)");
    return;
  }
  if (!m || !c || !k) r.FailTable("an MDOF structure needs mass, damping and stiffness");
  if (loop->damping_ratio) r.Fail(*t.get("damping_ratio"), "damping_ratio", "is for SDOF loops; an MDOF structure has its damping matrix");
  MdofStructure s;
  s.mass = Matrix(r, "mass", *m);
  s.damping = Matrix(r, "damping", *c);
  s.stiffness = Matrix(r, "stiffness", *k);
  if (!dof) r.FailTable("an MDOF structure needs interface_dof (1-based DOF the actuator drives)");
  if (*dof < 1 || *dof > s.mass.rows())
    r.Fail(*t.get("interface_dof"), "interface_dof", fmt::format("{}: must be in 1..{}", *dof, s.mass.rows()));
  s.interface_dof = static_cast<int>(*dof - 1);
  loop->mdof = s;
}

void ReadSpecimen(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[specimen]", file);
  const auto term = r.String("term");
  const auto impedance = r.String("impedance");
  r.Finish({"term", "impedance"});
  if (term && impedance) r.FailTable("gives term and impedance: term is for SDOF loops, impedance for MDOF loops");
  if (term) {
    try {
      loop->term = ParseSpecimenTerm(*term);
    } catch (const std::invalid_argument&) {
      r.Fail(*t.get("term"), "term", fmt::format("'{}': must be stiffness, mass or damping", *term));
    }
  }
  if (impedance) loop->impedance = *impedance;
}

void ReadCompensator(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[compensator]", file);
  auto& c = loop->compensator;
  const auto kind = r.String("kind");
  const toml::node* num = r.Get("numerator");
  const toml::node* den = r.Get("denominator");
  const auto steps = r.Integer("delay_steps");
  const auto delay_s = r.Number("delay_s");
  const toml::node* delay = r.Get("delay");
  const auto rate = r.Number("sample_rate_hz");
  c.w1 = r.Number("w1");
  c.w2 = r.Number("w2");
  c.beta = r.Number("beta");
  c.gamma = r.Number("gamma");
  r.Finish({"kind", "numerator", "denominator", "delay_steps", "delay_s", "delay", "sample_rate_hz", "w1", "w2", "beta", "gamma"});
  if (kind) {
    static const std::vector<std::string> kinds{"none", "lae", "ic", "plc", "custom"};
    if (std::find(kinds.begin(), kinds.end(), *kind) == kinds.end())
      r.Fail(*t.get("kind"), "kind", fmt::format("'{}': must be one of {}", *kind, detail::Join(kinds)));
    c.kind = *kind;
  }
  if (num) c.numerator_z = Numbers(r, "numerator", *num);
  if (den) c.denominator_z = Numbers(r, "denominator", *den);
  if (c.kind == "custom" && (!num || !den)) r.FailTable("kind = \"custom\" needs numerator and denominator (descending powers of z)");
  if (c.kind != "custom" && (num || den)) r.FailTable("numerator and denominator are for kind = \"custom\"");
  if (c.kind == "custom") {
    bool all_zero = true;
    for (double x : c.denominator_z) all_zero = all_zero && x == 0.0;
    if (all_zero) r.Fail(*den, "denominator", "is zero: a custom C(z) needs a non-zero denominator");
  }
  const int given = (steps ? 1 : 0) + (delay_s ? 1 : 0) + (delay ? 1 : 0);
  if (given > 1) r.FailTable("give one of delay_steps, delay_s and delay = \"auto\"");
  if (steps) {
    if (*steps < 1) r.Fail(*t.get("delay_steps"), "delay_steps", fmt::format("{}: must be >= 1", *steps));
    c.delay_steps = static_cast<int>(*steps);
  }
  if (delay_s) {
    if (!(*delay_s > 0.0)) r.Fail(*t.get("delay_s"), "delay_s", fmt::format("{:g} s: must be > 0", *delay_s));
    c.delay_s = *delay_s;
  }
  if (delay) {
    if (!delay->is_string() || *delay->value<std::string>() != "auto") r.Fail(*delay, "delay", "must be \"auto\" (or give delay_steps / delay_s)");
    c.delay_auto = true;
  }
  if (rate) {
    if (!(*rate > 0.0)) r.Fail(*t.get("sample_rate_hz"), "sample_rate_hz", fmt::format("{:g} Hz: must be > 0", *rate));
    c.sample_rate_hz = *rate;
  }
}

void ReadSampledData(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[sampled_data]", file);
  const auto steps = r.Integer("computation_delay_steps");
  const auto force = r.String("specimen_force");
  r.Finish({"computation_delay_steps", "specimen_force"});
  if (steps) {
    if (*steps < 0 || *steps > 1000)
      r.Fail(*t.get("computation_delay_steps"), "computation_delay_steps", fmt::format("{}: must be in 0..1000", *steps));
    loop->sampled_data.computation_delay_steps = static_cast<int>(*steps);
  }
  if (force) {
    if (*force != "reconstructed" && *force != "measured")
      r.Fail(*t.get("specimen_force"), "specimen_force", fmt::format("'{}': must be \"reconstructed\" or \"measured\"", *force));
    loop->sampled_data.specimen_force = *force;
  }
}

ControllerBlock ReadControllerBlock(TableReader& parent, const toml::node& n, const std::string& key, const std::string& file) {
  const toml::table* t = n.as_table();
  if (!t) parent.Fail(n, key, fmt::format("expected a table such as {{ kind = \"pi\", kp = 2, ki = 95 }}, got {}", TypeName(n.type())));
  TableReader r(*t, "[controller] " + key, file);
  ControllerBlock b;
  const auto kind = r.String("kind");
  const auto kp = r.Number("kp"), ki = r.Number("ki"), kd = r.Number("kd"), tf = r.Number("tf");
  const auto gain = r.Number("gain"), zero = r.Number("zero"), pole = r.Number("pole");
  const toml::node* num = r.Get("numerator");
  const toml::node* den = r.Get("denominator");
  const auto variable = r.String("variable");
  r.Finish({"kind", "kp", "ki", "kd", "tf", "gain", "zero", "pole", "numerator", "denominator", "variable"});
  const std::vector<std::string> kinds = key == "feedback" ? std::vector<std::string>{"pi", "pid", "rational"}
                                                           : std::vector<std::string>{"lead", "rational"};
  const std::string k = kind ? *kind : (num || den ? "rational" : "");
  if (k.empty()) r.FailTable(fmt::format("needs kind ({}) or numerator and denominator", detail::Join(kinds)));
  if (std::find(kinds.begin(), kinds.end(), k) == kinds.end())
    r.Fail(*t->get("kind"), "kind", fmt::format("'{}': must be one of {}", k, detail::Join(kinds)));
  b.kind = k;
  const auto refuse = [&](bool given, const char* name) {
    if (given) r.Fail(*t->get(name), name, fmt::format("is not a key of kind = \"{}\"", k));
  };
  if (k == "pi" || k == "pid") {
    refuse(gain.has_value(), "gain");
    refuse(zero.has_value(), "zero");
    refuse(pole.has_value(), "pole");
    refuse(num != nullptr, "numerator");
    refuse(den != nullptr, "denominator");
    refuse(variable.has_value(), "variable");
    if (k == "pi") {
      refuse(kd.has_value(), "kd");
      refuse(tf.has_value(), "tf");
    }
    if (!kp && !ki && !kd) r.FailTable(fmt::format("kind = \"{}\" needs kp, ki{}", k, k == "pid" ? " or kd" : ""));
    b.kp = kp.value_or(0.0);
    b.ki = ki.value_or(0.0);
    b.kd = kd.value_or(0.0);
    b.tf = tf.value_or(0.0);
    if (b.kd != 0.0 && !(b.tf > 0.0))
      r.FailTable(fmt::format("kd = {:g} needs a derivative filter tf > 0 [s] (kd s/(tf s + 1)); a pure derivative is improper", b.kd));
    if (tf && !(*tf > 0.0)) r.Fail(*t->get("tf"), "tf", fmt::format("{:g} s: must be > 0", *tf));
  } else if (k == "lead") {
    for (const char* name : {"kp", "ki", "kd", "tf", "numerator", "denominator", "variable"}) refuse(t->get(name) != nullptr, name);
    if (!gain || !zero || !pole) r.FailTable("kind = \"lead\" needs gain, zero and pole (gain (s + zero)/(s + pole), rad/s)");
    if (!(*pole > 0.0)) r.Fail(*t->get("pole"), "pole", fmt::format("{:g} rad/s: must be > 0 (a stable lead)", *pole));
    if (*gain == 0.0) r.Fail(*t->get("gain"), "gain", "must not be zero");
    b.gain = *gain;
    b.zero = *zero;
    b.pole = *pole;
  } else {
    for (const char* name : {"kp", "ki", "kd", "tf", "gain", "zero", "pole"}) refuse(t->get(name) != nullptr, name);
    if (!num || !den) r.FailTable("numerator and denominator go together (descending powers of s, or of z with variable = \"z\")");
    b.numerator = Numbers(r, "numerator", *num);
    b.denominator = Numbers(r, "denominator", *den);
    bool all_zero = true;
    for (double x : b.denominator) all_zero = all_zero && x == 0.0;
    if (all_zero) r.Fail(*den, "denominator", "is zero");
    if (variable) {
      if (*variable != "s" && *variable != "z") r.Fail(*t->get("variable"), "variable", fmt::format("'{}': must be \"s\" or \"z\"", *variable));
      b.variable = *variable;
    }
  }
  return b;
}

ControllerDescription ReadControllerKeys(const toml::table& t, const std::string& file, const std::string& where,
                                         const std::vector<std::string>& other_keys) {
  TableReader r(t, where, file);
  ControllerDescription c;
  for (const auto& k : other_keys) r.Get(k);
  const toml::node* feedback = r.Get("feedback");
  const toml::node* feedforward = r.Get("feedforward");
  const auto rate = r.Number("sample_rate_hz");
  const auto scheme = r.String("discretisation");
  std::vector<std::string> accepted = other_keys;
  for (const char* k : {"feedback", "feedforward", "sample_rate_hz", "discretisation"}) accepted.push_back(k);
  r.Finish(accepted);
  if (!feedback && !feedforward) r.FailTable("needs feedback, feedforward or both");
  if (feedback) c.feedback = ReadControllerBlock(r, *feedback, "feedback", file);
  if (feedforward) c.feedforward = ReadControllerBlock(r, *feedforward, "feedforward", file);
  if (scheme) {
    if (*scheme != "tustin" && *scheme != "zoh")
      r.Fail(*t.get("discretisation"), "discretisation", fmt::format("'{}': must be \"tustin\" or \"zoh\"", *scheme));
    c.discretisation = *scheme;
  }
  if (rate) {
    if (!(*rate > 0.0)) r.Fail(*t.get("sample_rate_hz"), "sample_rate_hz", fmt::format("{:g} Hz: must be > 0", *rate));
    c.sample_rate_hz = *rate;
  }
  return c;
}

void ReadController(const toml::table& t, const std::string& file, LoopDescription* loop) {
  loop->controller = ReadControllerKeys(t, file, "[controller]", {});
}

void ReadInstrumentation(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[instrumentation]", file);
  auto& ins = loop->instrumentation;
  ins.present = true;
  const char* positive[] = {"displacement_noise_power", "displacement_noise_rms", "force_noise_power",     "force_noise_rms",
                            "converter_range",          "converter_resolution",   "force_converter_range", "force_converter_resolution",
                            "force_capacity_n"};
  std::optional<double>* fields[] = {&ins.displacement_noise_power, &ins.displacement_noise_rms, &ins.force_noise_power,
                                     &ins.force_noise_rms,          &ins.converter_range,        &ins.converter_resolution,
                                     &ins.force_converter_range,    &ins.force_converter_resolution, &ins.force_capacity_n};
  for (std::size_t i = 0; i < std::size(positive); ++i) {
    *fields[i] = r.Number(positive[i]);
    if (*fields[i] && !(**fields[i] > 0.0)) r.Fail(*t.get(positive[i]), positive[i], fmt::format("{:g}: must be > 0", **fields[i]));
  }
  const auto bits = r.Integer("converter_bits");
  const auto seed = r.Integer("noise_seed");
  r.Finish({"displacement_noise_power", "displacement_noise_rms", "force_noise_power", "force_noise_rms", "converter_range",
            "converter_resolution", "converter_bits", "force_converter_range", "force_converter_resolution", "force_capacity_n",
            "noise_seed"});
  if (ins.displacement_noise_power && ins.displacement_noise_rms)
    r.FailTable("give one of displacement_noise_power and displacement_noise_rms");
  if (ins.force_noise_power && ins.force_noise_rms) r.FailTable("give one of force_noise_power and force_noise_rms");
  if (bits) {
    if (*bits < 1 || *bits > 52) r.Fail(*t.get("converter_bits"), "converter_bits", fmt::format("{}: must be in 1..52", *bits));
    if (ins.converter_resolution) r.FailTable("give one of converter_resolution and converter_bits");
    if (!ins.converter_range) r.FailTable("converter_bits needs converter_range (the resolution is 2 range / 2^bits)");
    ins.converter_bits = static_cast<int>(*bits);
  }
  if (ins.converter_resolution && ins.converter_range && *ins.converter_resolution > *ins.converter_range)
    r.Fail(*t.get("converter_resolution"), "converter_resolution",
           fmt::format("{:g} is coarser than the range +-{:g}", *ins.converter_resolution, *ins.converter_range));
  if (ins.force_converter_resolution && ins.force_converter_range && *ins.force_converter_resolution > *ins.force_converter_range)
    r.Fail(*t.get("force_converter_resolution"), "force_converter_resolution",
           fmt::format("{:g} N is coarser than the range +-{:g} N", *ins.force_converter_resolution, *ins.force_converter_range));
  if (seed) {
    if (*seed < 0) r.Fail(*t.get("noise_seed"), "noise_seed", fmt::format("{}: must be >= 0", *seed));
    ins.noise_seed = static_cast<std::uint64_t>(*seed);
  }
}

void ReadUncertainty(const toml::table& t, const std::string& file, LoopDescription* loop) {
  TableReader r(t, "[uncertainty]", file);
  const auto relative = r.Number("relative");
  const auto sigmas = r.Number("box_sigmas");
  r.Finish({"relative", "box_sigmas"});
  if (relative) {
    if (!(*relative >= 0.0 && *relative < 1.0)) r.Fail(*t.get("relative"), "relative", fmt::format("{:g}: must be in [0, 1)", *relative));
    loop->relative_uncertainty = *relative;
  }
  if (sigmas) {
    if (!(*sigmas > 0.0)) r.Fail(*t.get("box_sigmas"), "box_sigmas", fmt::format("{:g}: must be > 0", *sigmas));
    loop->box_sigmas = *sigmas;
  }
}

}  // namespace

namespace detail {

ControllerDescription ParseControllerKeys(const toml::table& table, const std::string& file, const std::string& where,
                                          const std::vector<std::string>& other_keys) {
  return ReadControllerKeys(table, file, where, other_keys);
}

LoopDescription ParseLoopTable(const toml::table& table, const std::string& file, const std::string& where,
                               const std::vector<std::string>& extra_keys) {
  LoopDescription loop;
  loop.source = file;
  struct Section {
    const char* key;
    void (*read)(const toml::table&, const std::string&, LoopDescription*);
  };
  static const Section kSections[] = {{"parameters", ReadParameters},   {"actuator", ReadActuator},       {"uncertainty", ReadUncertainty},
                                      {"structure", ReadStructure},     {"specimen", ReadSpecimen},       {"compensator", ReadCompensator},
                                      {"controller", ReadController},   {"instrumentation", ReadInstrumentation},
                                      {"sampled_data", ReadSampledData}};
  std::vector<std::string> accepted = extra_keys;
  for (const auto& s : kSections) accepted.push_back(s.key);
  for (auto&& [k, node] : table) {
    const std::string key(k.str());
    if (std::find(accepted.begin(), accepted.end(), key) == accepted.end())
      throw std::invalid_argument(fmt::format("{}:{}: unknown key '{}' in {} (accepted: {})", file, k.source().begin.line, key, where,
                                              Join(accepted)));
  }
  // Parameters first: the other tables' formulas name them.
  for (const auto& s : kSections)
    if (const toml::node* n = table.get(s.key)) s.read(RequireTable(*n, s.key, file), file, &loop);
  if (!table.get("actuator")) throw std::invalid_argument(fmt::format("{}: {} has no [actuator] table", file, where));
  // One rate for the loop: the controller's is the compensator's unless both are given and differ.
  if (loop.controller.present()) {
    const toml::node* compensator = table.get("compensator");
    const bool compensator_rate = compensator && compensator->as_table() && compensator->as_table()->get("sample_rate_hz");
    const bool controller_rate = loop.controller.sample_rate_hz > 0.0;
    if (controller_rate && compensator_rate && loop.controller.sample_rate_hz != loop.compensator.sample_rate_hz)
      throw std::invalid_argument(fmt::format("{}:{}: key 'sample_rate_hz' in [controller]: {:g} Hz differs from [compensator] sample_rate_hz = {:g} Hz: "
                                              "the loop runs at one rate (give it once)",
                                              file, table.get("controller")->source().begin.line, loop.controller.sample_rate_hz,
                                              loop.compensator.sample_rate_hz));
    if (controller_rate) loop.compensator.sample_rate_hz = loop.controller.sample_rate_hz;
    else loop.controller.sample_rate_hz = loop.compensator.sample_rate_hz;
  }
  try {
    loop.Validate();
  } catch (const std::invalid_argument& e) {
    // Validate names the file; add the line of the table the message names, when it has one.
    std::string message = e.what();
    for (const auto& s : kSections) {
      const std::string prefix = file + ": " + s.key;
      if (message.rfind(prefix, 0) == 0)
        if (const toml::node* n = table.get(s.key))
          message = fmt::format("{}:{}: {}", file, n->source().begin.line, message.substr(file.size() + 2));
    }
    throw std::invalid_argument(message);
  }
  return loop;
}

}  // namespace detail

LoopDescription ParseLoopText(const std::string& text, const std::string& source) {
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  return detail::ParseLoopTable(table, source, "the loop file");
}

std::string ReadLoopFileText(const std::string& path) {
  constexpr std::uintmax_t kMaxBytes = 16u << 20;  // a loop file is a page of text
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::invalid_argument("loop file '" + path + "' cannot be read (not a regular file)");
  if (std::filesystem::file_size(path, ec) > kMaxBytes)
    throw std::invalid_argument("loop file '" + path + "' is larger than 16 MiB: not a loop file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("loop file '" + path + "' cannot be read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

LoopDescription ReadLoopFile(const std::string& path) { return ParseLoopText(ReadLoopFileText(path), path); }

namespace {

toml::table ParseForEdit(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
}

// Byte offsets of toml++'s positions in `text`: lines from 1, columns from 1 in code points.
class ByteOffsets {
 public:
  explicit ByteOffsets(const std::string& text) : text_(text), line_start_{0, 0} {
    for (std::size_t i = 0; i < text.size(); ++i)
      if (text[i] == '\n') line_start_.push_back(i + 1);
  }
  std::size_t operator()(const toml::source_position& p) const {
    RTHS_CHECK(p.line >= 1 && p.line < line_start_.size());
    std::size_t at = line_start_[p.line];
    for (toml::source_index c = 1; c < p.column && at < text_.size(); ++c) {
      ++at;
      while (at < text_.size() && (static_cast<unsigned char>(text_[at]) & 0xC0) == 0x80) ++at;  // UTF-8 continuation bytes
    }
    return at;
  }
  std::size_t LineStart(const toml::source_position& p) const { return line_start_[p.line]; }

 private:
  const std::string& text_;
  std::vector<std::size_t> line_start_;
};

struct TextEdit {
  std::size_t at, length;
  std::string text;
};

std::string ApplyEdits(const std::string& text, std::vector<TextEdit> edits) {
  std::stable_sort(edits.begin(), edits.end(), [](const TextEdit& a, const TextEdit& b) { return a.at > b.at; });
  std::string out = text;
  for (const auto& e : edits) out.replace(e.at, e.length, e.text);
  return out;
}

}  // namespace

std::string WithCompensatorDelay(const std::string& text, const std::string& source, double delay_s) {
  const toml::table table = ParseForEdit(text, source);
  const toml::table* c = table["compensator"].as_table();
  if (!c) throw std::invalid_argument(source + ": has no [compensator] table");
  if (!(std::isfinite(delay_s) && delay_s > 0.0)) throw std::invalid_argument(fmt::format("{}: compensator.delay_s = {}: must be > 0", source, delay_s));
  if (c->is_inline()) throw std::invalid_argument(source + ": an inline compensator = { ... } is not rewritten; write it as a [compensator] table");
  const ByteOffsets offset(text);
  std::vector<TextEdit> edits;
  const std::string number = fmt::format("{}", delay_s);  // the shortest text that reads back as this double
  // The other delay keys go (their whole line): the delay is delay_s alone.
  for (const char* key : {"delay_steps", "delay"})
    if (const toml::node* n = c->get(key)) {
      const std::size_t from = offset.LineStart(n->source().begin);
      const std::size_t end = text.find('\n', offset(n->source().end));
      edits.push_back({from, (end == std::string::npos ? text.size() : end + 1) - from, ""});
    }
  if (const toml::node* n = c->get("delay_s")) {
    if (!n->is_number()) throw std::invalid_argument(fmt::format("{}:{}: compensator.delay_s is not a number", source, n->source().begin.line));
    const std::size_t from = offset(n->source().begin), to = offset(n->source().end);
    edits.push_back({from, to - from, number});
  } else {
    const std::size_t header_end = text.find('\n', offset(c->source().begin));
    edits.push_back({header_end == std::string::npos ? text.size() : header_end + 1, 0, fmt::format("delay_s = {}\n", number)});
  }
  return ApplyEdits(text, std::move(edits));
}

std::string WithControllerValues(const std::string& text, const std::string& source, const std::map<std::string, double>& values) {
  const toml::table table = ParseForEdit(text, source);
  const toml::table* controller = table["controller"].as_table();
  if (!controller) throw std::invalid_argument(source + ": has no [controller] table");
  const ByteOffsets offset(text);
  using Edit = TextEdit;
  std::vector<Edit> edits;
  for (const auto& [name, value] : values) {
    const std::size_t dot = name.find('.');
    const std::string block = name.substr(0, dot), key = dot == std::string::npos ? "" : name.substr(dot + 1);
    const toml::table* b = controller->get(block) ? controller->get(block)->as_table() : nullptr;
    if (!b || key.empty()) throw std::invalid_argument(fmt::format("{}: controller.{}: no such block to set {} in", source, block, name));
    if (!std::isfinite(value)) throw std::invalid_argument(fmt::format("{}: controller.{} = {}: must be finite", source, name, value));
    const std::string number = fmt::format("{}", value);  // the shortest text that reads back as this double
    // A coefficient of a rational block: numerator[i] or denominator[i], the array's element i.
    const std::size_t open = key.find('[');
    if (open != std::string::npos) {
      const std::string array = key.substr(0, open);
      const toml::array* elements = b->get(array) ? b->get(array)->as_array() : nullptr;
      std::size_t index = 0;
      try {
        index = static_cast<std::size_t>(std::stoul(key.substr(open + 1)));
      } catch (const std::exception&) {
        throw std::invalid_argument(fmt::format("{}: controller.{}: not an index", source, name));
      }
      if (!elements || key.back() != ']' || index >= elements->size())
        throw std::invalid_argument(fmt::format("{}: controller.{}: no such coefficient (controller.{}.{} has {})", source, name, block, array,
                                                elements ? elements->size() : 0));
      const toml::node& n = *elements->get(index);
      if (!n.is_number()) throw std::invalid_argument(fmt::format("{}:{}: controller.{} is not a number", source, n.source().begin.line, name));
      const std::size_t from = offset(n.source().begin), to = offset(n.source().end);
      edits.push_back({from, to - from, number});
      continue;
    }
    if (const toml::node* n = b->get(key)) {
      if (!n->is_number()) throw std::invalid_argument(fmt::format("{}:{}: controller.{} is not a number", source, n->source().begin.line, name));
      const std::size_t from = offset(n->source().begin), to = offset(n->source().end);
      edits.push_back({from, to - from, number});
    } else if (b->is_inline()) {
      const std::size_t end = text.rfind('}', offset(b->source().end));
      RTHS_CHECK(end != std::string::npos);
      edits.push_back({end, 0, fmt::format(", {} = {}", key, number)});
    } else {
      const std::size_t header_end = text.find('\n', offset(b->source().begin));
      edits.push_back({header_end == std::string::npos ? text.size() : header_end + 1, 0, fmt::format("{} = {}\n", key, number)});
    }
  }
  return ApplyEdits(text, std::move(edits));
}

}  // namespace rths::model
