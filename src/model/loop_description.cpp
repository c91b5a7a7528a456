#include "model/loop_description.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <regex>
#include <stdexcept>

#include <fmt/format.h>

#include "lti/stability_tests.hpp"
#include "symbolic/symbolic_transfer_function.hpp"

namespace rths::model {

namespace {

std::string Join(const std::vector<std::string>& descending, const std::string& x) {
  std::string out;
  const int n = static_cast<int>(descending.size()) - 1;
  for (int i = 0; i <= n; ++i) {
    if (!out.empty()) out += " + ";
    out += "(" + descending[static_cast<std::size_t>(i)] + ")*" + x + "^" + std::to_string(n - i);
  }
  return out.empty() ? "0" : out;
}

std::vector<std::string> Names(const std::vector<LoopParameter>& parameters) {
  std::vector<std::string> out;
  for (const auto& p : parameters) out.push_back(p.name);
  return out;
}

std::string Number(double x) { return fmt::format("{:.17g}", x); }

symbolic::ParameterValues Complete(const LoopDescription& loop, const ParameterValues& values) {
  symbolic::ParameterValues v;
  for (const auto& p : loop.parameters) {
    const auto it = values.find(p.name);
    v[p.name] = it != values.end() ? it->second : p.nominal;
  }
  for (const auto& [name, value] : values)
    if (!v.count(name)) throw std::invalid_argument(fmt::format("{}: parameter '{}' is not declared in [parameters]", loop.source, name));
  return v;
}

std::string ActuatorKey(const ActuatorDescription& a) {
  switch (a.form) {
    case ActuatorForm::kPreset: return "actuator.preset";
    case ActuatorForm::kCoefficients: return "actuator.coefficients";
    case ActuatorForm::kRational: return "actuator.numerator/denominator";
    case ActuatorForm::kExpression: return "actuator.expression";
  }
  return "actuator";
}

// A transport delay above this is not an actuator's (they are milliseconds); it would also make the
// delay sweep's grid, and the sampled-data loop, as long as the delay.
constexpr double kMaxDelayS = 1.0;

symbolic::SymbolicTransferFunction ActuatorSymbolic(const LoopDescription& loop) {
  const auto names = Names(loop.parameters);
  const auto& a = loop.actuator;
  // Every formula is checked for its cost by symbolic::CheckFormulaCost as it is parsed; the
  // callers add the file and the key to the message.
  switch (a.form) {
    case ActuatorForm::kPreset: {
      const ServoModel servo = ServoModel::Preset(a.preset);
      const auto& c = servo.coefficients();
      return symbolic::SymbolicTransferFunction(Number(c[3]), Join({"1", Number(c[0]), Number(c[1]), Number(c[2]), Number(c[3])}, "s"),
                                                "s", names);
    }
    case ActuatorForm::kCoefficients:
    case ActuatorForm::kRational:
      return symbolic::SymbolicTransferFunction(Join(a.numerator, "s"), Join(a.denominator, "s"), "s", names);
    case ActuatorForm::kExpression:
      return symbolic::SymbolicTransferFunction(a.expression, "s", names);
  }
  throw std::logic_error("unknown actuator form");
}


bool IsSymmetric(const Eigen::MatrixXd& m) {
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  return (m - m.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale;
}

bool IsPositiveDefinite(const Eigen::MatrixXd& m) {
  Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (m + m.transpose()));
  return llt.info() == Eigen::Success;
}

std::string Where(const LoopDescription& loop, const char* block) { return fmt::format("{}: controller.{}", loop.source, block); }

lti::TransferFunction BlockContinuous(const ControllerBlock& b, double sample_rate_hz) {
  using lti::Polynomial;
  if (b.kind == "pi") return lti::TransferFunction(Polynomial{b.ki, b.kp}, Polynomial{0.0, 1.0});
  if (b.kind == "pid") {
    // kp + ki/s + kd s/(tf s + 1) = [kp s (tf s + 1) + ki (tf s + 1) + kd s^2] / (s (tf s + 1))
    const Polynomial filter{1.0, b.tf};
    return lti::TransferFunction(Polynomial{0.0, b.kp} * filter + filter * b.ki + Polynomial{0.0, 0.0, b.kd}, Polynomial{0.0, 1.0} * filter);
  }
  if (b.kind == "lead") return lti::TransferFunction(Polynomial{b.gain * b.zero, b.gain}, Polynomial{b.pole, 1.0});
  const lti::TransferFunction r(Polynomial::FromDescending(b.numerator), Polynomial::FromDescending(b.denominator),
                                b.variable == "z" ? 1.0 / sample_rate_hz : 0.0);
  return r.is_discrete() ? r.TustinToContinuous() : r;
}

void ValidateController(const LoopDescription& loop, const lti::TransferFunction& plant) {
  const ControllerDescription& c = loop.controller;
  if (!(std::isfinite(c.sample_rate_hz) && c.sample_rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("{}: controller.sample_rate_hz = {:g}: must be > 0", loop.source, c.sample_rate_hz));
  if (c.discretisation != "tustin" && c.discretisation != "zoh")
    throw std::invalid_argument(fmt::format("{}: controller.discretisation = '{}': must be \"tustin\" or \"zoh\"", loop.source, c.discretisation));
  for (const auto& [name, block] : {std::pair<const char*, const std::optional<ControllerBlock>*>{"feedback", &c.feedback},
                                    {"feedforward", &c.feedforward}}) {
    if (!*block) continue;
    const lti::TransferFunction k = BlockContinuous(**block, c.sample_rate_hz);
    if (k.num().degree() > k.den().degree())
      throw std::invalid_argument(fmt::format("{}: is improper (numerator degree {} > denominator degree {}): a controller must be proper",
                                              Where(loop, name), k.num().degree(), k.den().degree()));
    if (k.num().is_zero()) throw std::invalid_argument(fmt::format("{}: is zero", Where(loop, name)));
  }
  if (c.feedback && (loop.actuator.delay_s != 0.0 || !loop.actuator.delay_formula.empty()))
    throw std::invalid_argument(fmt::format("{}: feedback around an actuator with a transport delay (actuator.delay_s) is not a rational function "
                                            "times a delay, which the margins need; give the plant without delay (a lag of its own) or use "
                                            "only a feedforward",
                                            Where(loop, "feedback")));
  // The benchmark's rule: a controller whose closed tracking loop with the nominal plant is unstable is refused.
  const lti::TransferFunction t = c.ClosedTrackingLoop(plant);
  if (!lti::IsHurwitz(t.den()))
    throw std::invalid_argument(fmt::format("{}: the closed tracking loop C_fb G / (1 + C_fb G) with the nominal plant is not stable "
                                            "(continuous controllers)",
                                            Where(loop, c.feedback ? "feedback" : "feedforward")));
  if (c.feedforward && !lti::IsSchur(c.Discrete(c.feedforward).den()))
    throw std::invalid_argument(fmt::format("{}: the discrete feedforward C_ff(z) at {:g} Hz is not stable", Where(loop, "feedforward"), c.sample_rate_hz));
  if (c.feedback) (void)c.Discrete(c.feedback);  // a discretisation that fails names the block here
}

}  // namespace

lti::TransferFunction ControllerDescription::Continuous(const std::optional<ControllerBlock>& block) const {
  if (!block) return lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0});
  return BlockContinuous(*block, sample_rate_hz);
}

lti::TransferFunction ControllerDescription::Discrete(const std::optional<ControllerBlock>& block) const {
  const double T = 1.0 / sample_rate_hz;
  if (!block) return lti::TransferFunction(lti::Polynomial{1.0}, lti::Polynomial{1.0}, T);
  if (block->kind == "rational" && block->variable == "z")
    return lti::TransferFunction(lti::Polynomial::FromDescending(block->numerator), lti::Polynomial::FromDescending(block->denominator), T)
        .Normalized();
  const lti::TransferFunction k = BlockContinuous(*block, sample_rate_hz);
  return discretisation == "zoh" ? k.ZeroOrderHoldToDiscrete(T) : k.TustinToDiscrete(T);
}

lti::TransferFunction ControllerDescription::ClosedTrackingLoop(const lti::TransferFunction& plant) const {
  const bool discrete = plant.is_discrete();
  const lti::TransferFunction fb = discrete ? Discrete(feedback) : Continuous(feedback);
  const lti::TransferFunction ff = discrete ? Discrete(feedforward) : Continuous(feedforward);
  if (!feedback) return lti::TransferFunction(ff.num() * plant.num(), ff.den() * plant.den(), plant.sample_time_s());
  return lti::TransferFunction(ff.num() * fb.num() * plant.num(), ff.den() * (fb.den() * plant.den() + fb.num() * plant.num()),
                               plant.sample_time_s());
}

double InstrumentationDescription::DisplacementNoiseStd(double sample_time_s) const {
  if (displacement_noise_power) return std::sqrt(*displacement_noise_power / sample_time_s);
  return displacement_noise_rms.value_or(0.0);
}

double InstrumentationDescription::ForceNoiseStd(double sample_time_s) const {
  if (force_noise_power) return std::sqrt(*force_noise_power / sample_time_s);
  return force_noise_rms.value_or(0.0);
}

double InstrumentationDescription::Resolution() const {
  if (converter_resolution) return *converter_resolution;
  if (converter_bits && converter_range) return 2.0 * *converter_range / std::ldexp(1.0, *converter_bits);
  return 0.0;
}

MdofStructure MdofStructure::WithoutSpecimen(const lti::Polynomial& impedance) const {
  MdofStructure n = *this;
  const int i = interface_dof;
  n.mass(i, i) -= impedance[2];
  n.damping(i, i) -= impedance[1];
  n.stiffness(i, i) -= impedance[0];
  return n;
}

bool LoopParameter::IsUncertain() const { return std::isfinite(sigma) || (std::isfinite(lower) && std::isfinite(upper)); }

std::pair<double, double> LoopParameter::Box(double box_sigmas) const {
  if (std::isfinite(lower) && std::isfinite(upper)) return {lower, upper};
  if (std::isfinite(sigma)) return {nominal - box_sigmas * sigma, nominal + box_sigmas * sigma};
  return {nominal, nominal};
}

std::string to_string(ActuatorForm form) {
  switch (form) {
    case ActuatorForm::kPreset: return "preset";
    case ActuatorForm::kCoefficients: return "coefficients";
    case ActuatorForm::kRational: return "numerator/denominator";
    case ActuatorForm::kExpression: return "expression";
  }
  return "?";
}

ParameterValues LoopDescription::NominalValues() const {
  ParameterValues v;
  for (const auto& p : parameters) v[p.name] = p.nominal;
  return v;
}

std::vector<std::string> LoopDescription::UncertainParameters() const {
  std::vector<std::string> out;
  for (const auto& p : parameters)
    if (p.IsUncertain()) out.push_back(p.name);
  return out;
}

lti::TransferFunction LoopDescription::ActuatorAt(const ParameterValues& values) const {
  const lti::TransferFunction g = PlantAt(values);
  if (!controller.present()) return g;
  return controller.ClosedTrackingLoop(g).Normalized();
}

lti::TransferFunction LoopDescription::PlantAt(const ParameterValues& values) const {
  const auto v = Complete(*this, values);
  lti::TransferFunction g;
  try {
    g = ActuatorSymbolic(*this).Evaluate(v);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: {}: {}", source, ActuatorKey(actuator), e.what()));
  }
  // A zero numerator (the formula times 0) is no actuator, and a zero denominator no transfer
  // function: both are refused before anything divides by or scales them.
  if (g.num().is_zero())
    throw std::invalid_argument(fmt::format("{}: {}: the actuator is identically zero (its numerator vanishes)", source, ActuatorKey(actuator)));
  if (g.den().is_zero())
    throw std::invalid_argument(fmt::format("{}: {}: the actuator's denominator vanishes", source, ActuatorKey(actuator)));
  constexpr int kMaxOrder = 60;
  if (g.den().degree() > kMaxOrder)
    throw std::invalid_argument(fmt::format("{}: {}: an actuator of order {}: at most {}", source, ActuatorKey(actuator), g.den().degree(), kMaxOrder));
  if (g.num().degree() > g.den().degree())
    throw std::invalid_argument(fmt::format("{}: {}: the actuator is improper (numerator degree {} > denominator degree {}); "
                                            "a physical actuator's response must be proper",
                                            source, ActuatorKey(actuator), g.num().degree(), g.den().degree()));
  for (double c : g.num().ascending())
    if (!std::isfinite(c)) throw std::invalid_argument(fmt::format("{}: {}: a coefficient is not finite", source, ActuatorKey(actuator)));
  for (double c : g.den().ascending())
    if (!std::isfinite(c)) throw std::invalid_argument(fmt::format("{}: {}: a coefficient is not finite", source, ActuatorKey(actuator)));
  const double lead = g.den().leading();
  const lti::TransferFunction monic(g.num() * (1.0 / lead), g.den() * (1.0 / lead));
  // The margins square the loop's polynomials (|A(jw)|^2, Hurwitz products): coefficients beyond
  // this overflow double precision there, and the answers would be built on infinities.
  constexpr double kMaxCoefficient = 1e100;
  const double largest = std::max(monic.num().ascending().cwiseAbs().maxCoeff(), monic.den().ascending().cwiseAbs().maxCoeff());
  if (largest > kMaxCoefficient)
    throw std::invalid_argument(fmt::format("{}: {}: a coefficient of magnitude {:.3g} (denominator made monic): at most {:.0e}, since the "
                                            "margins square the loop's polynomials; write the model in other units or check the coefficients",
                                            source, ActuatorKey(actuator), largest, kMaxCoefficient));
  return monic;
}

double LoopDescription::DelayAt(const ParameterValues& values) const {
  if (actuator.delay_formula.empty()) return actuator.delay_s;
  const auto v = Complete(*this, values);
  lti::TransferFunction d;
  try {
    d = symbolic::SymbolicTransferFunction(actuator.delay_formula, "s", Names(parameters)).Evaluate(v);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: actuator.delay_s: {}", source, e.what()));
  }
  if (d.num().degree() > 0 || d.den().degree() != 0)
    throw std::invalid_argument(fmt::format("{}: actuator.delay_s = '{}': must not depend on s", source, actuator.delay_formula));
  const double tau = d.num()[0] / d.den()[0];
  if (!(std::isfinite(tau) && tau >= 0.0 && tau <= kMaxDelayS))
    throw std::invalid_argument(fmt::format("{}: actuator.delay_s = '{}' = {:g} s: must be finite and >= 0", source, actuator.delay_formula, tau));
  return tau;
}

lti::Polynomial LoopDescription::ImpedanceAt(const ParameterValues& values) const {
  if (impedance.empty()) throw std::invalid_argument(fmt::format("{}: specimen.impedance is missing (MDOF loops need it)", source));
  const auto v = Complete(*this, values);
  lti::TransferFunction z;
  try {
    z = symbolic::SymbolicTransferFunction(impedance, "s", Names(parameters)).Evaluate(v);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: specimen.impedance: {}", source, e.what()));
  }
  if (z.den().degree() != 0)
    throw std::invalid_argument(fmt::format("{}: specimen.impedance = '{}': must be a polynomial in s (m s^2 + c s + k)", source, impedance));
  const lti::Polynomial p = z.num() * (1.0 / z.den()[0]);
  if (p.degree() > 2)
    throw std::invalid_argument(fmt::format("{}: specimen.impedance = '{}' has degree {} in s: must be <= 2 (m s^2 + c s + k)", source,
                                            impedance, p.degree()));
  return p;
}

namespace {
constexpr std::array<const char*, 4> kCoefficientNames{"a3", "a2", "a1", "a0"};
bool HasCoefficientBox(const LoopDescription& loop) {
  return loop.UncertainParameters().empty() && loop.relative_uncertainty > 0.0 &&
         (loop.actuator.form == ActuatorForm::kPreset || loop.actuator.form == ActuatorForm::kCoefficients);
}
}  // namespace

lti::TransferFunction LoopDescription::ActuatorPolynomialsAt(const ParameterValues& values) const {
  const lti::TransferFunction g = PlantPolynomialsAt(values);
  return controller.present() ? controller.ClosedTrackingLoop(g) : g;
}

lti::TransferFunction LoopDescription::PlantPolynomialsAt(const ParameterValues& values) const {
  bool coefficients = false;
  for (const char* name : kCoefficientNames) coefficients = coefficients || values.count(name) > 0;
  if (!coefficients || !HasCoefficientBox(*this)) {
    const auto v = Complete(*this, values);
    try {
      return ActuatorSymbolic(*this).Evaluate(v);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("{}: {}: {}", source, ActuatorKey(actuator), e.what()));
    }
  }
  const lti::TransferFunction g = PlantAt();
  std::vector<double> asc(static_cast<std::size_t>(g.den().degree() + 1));
  for (int k = 0; k <= g.den().degree(); ++k) asc[static_cast<std::size_t>(k)] = g.den()[k];
  double num_factor = 1.0;
  for (int k = 0; k < 4; ++k) {
    const auto it = values.find(kCoefficientNames[static_cast<std::size_t>(k)]);
    if (it == values.end()) continue;
    const std::size_t power = static_cast<std::size_t>(3 - k);
    if (power == 0) num_factor = it->second / asc[0];
    asc[power] = it->second;
  }
  // Eq. 1's numerator is a0 itself: take the value as given (a0 * (a0' / a0) is not a0' in floating
  // point, and the same box written with named parameters must give the same polynomials).
  const auto a0 = values.find("a0");
  if (a0 != values.end() && g.num().degree() == 0 && g.num()[0] == g.den()[0])
    return lti::TransferFunction(lti::Polynomial::FromAscending({a0->second}), lti::Polynomial::FromAscending(asc));
  return lti::TransferFunction(g.num() * num_factor, lti::Polynomial::FromAscending(asc));
}

namespace {

// The box's parameters in name order, whichever way the loop was written: the Eq. 13 box of a
// preset and the same box as named parameters a0..a3 are then one box, and everything that walks
// the box in order (a branch and bound's subdivisions, the corners) walks it the same way.
UncertaintyBox InNameOrder(UncertaintyBox box) {
  std::vector<std::size_t> order(box.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&box](std::size_t i, std::size_t j) { return box.names[i] < box.names[j]; });
  UncertaintyBox out;
  out.coefficient_box = box.coefficient_box;
  for (std::size_t i : order) {
    out.names.push_back(box.names[i]);
    out.lower.push_back(box.lower[i]);
    out.upper.push_back(box.upper[i]);
    out.nominal.push_back(box.nominal[i]);
    out.degrees.push_back(box.degrees[i]);
  }
  return out;
}

}  // namespace

UncertaintyBox LoopDescription::Box() const {
  UncertaintyBox box;
  const auto uncertain = UncertainParameters();
  if (!uncertain.empty()) {
    std::map<std::string, int> degrees = ActuatorSymbolic(*this).ParameterDegrees();
    if (is_mdof())
      for (const auto& [name, d] : symbolic::SymbolicTransferFunction(impedance, "s", Names(parameters)).ParameterDegrees())
        degrees[name] = std::max(degrees[name], d);
    // A delay formula in the parameters: the robust bounds represent the delay as a polynomial of
    // these degrees too (and check it; a formula that is not one withdraws the certificate).
    if (!actuator.delay_formula.empty())
      for (const auto& [name, d] : symbolic::SymbolicTransferFunction(actuator.delay_formula, "s", Names(parameters)).ParameterDegrees())
        degrees[name] = std::max(degrees[name], d);
    for (const auto& p : parameters) {
      if (!p.IsUncertain()) continue;
      const auto [lo, hi] = p.Box(box_sigmas);
      box.names.push_back(p.name);
      box.lower.push_back(lo);
      box.upper.push_back(hi);
      box.nominal.push_back(p.nominal);
      box.degrees.push_back(degrees.count(p.name) ? degrees.at(p.name) : 0);
    }
    return InNameOrder(std::move(box));
  }
  if (!HasCoefficientBox(*this)) return box;
  const lti::TransferFunction g = PlantAt();
  box.coefficient_box = true;
  for (int k = 0; k < 4; ++k) {
    const double a = g.den()[3 - k];
    box.names.push_back(kCoefficientNames[static_cast<std::size_t>(k)]);
    box.lower.push_back(a * (1.0 - relative_uncertainty));
    box.upper.push_back(a * (1.0 + relative_uncertainty));
    box.nominal.push_back(a);
    box.degrees.push_back(1);
  }
  return InNameOrder(std::move(box));
}

std::vector<LoopVertex> LoopDescription::Vertices() const {
  constexpr std::size_t kMaxUncertain = 12;
  std::vector<LoopVertex> out;
  const auto uncertain = UncertainParameters();
  if (!uncertain.empty()) {
    if (uncertain.size() > kMaxUncertain)
      throw std::invalid_argument(fmt::format("{}: {} uncertain parameters: the vertex analysis takes at most {}", source, uncertain.size(),
                                              kMaxUncertain));
    std::map<std::string, std::pair<double, double>> boxes;
    for (const auto& p : parameters)
      if (p.IsUncertain()) boxes[p.name] = p.Box(box_sigmas);
    for (std::size_t mask = 0; mask < (std::size_t{1} << uncertain.size()); ++mask) {
      LoopVertex v;
      v.parameters = NominalValues();
      for (std::size_t k = 0; k < uncertain.size(); ++k) {
        const auto& b = boxes.at(uncertain[k]);
        v.parameters[uncertain[k]] = (mask >> k) & 1U ? b.second : b.first;
      }
      v.plant = PlantAt(v.parameters);
      v.actuator = controller.present() ? controller.ClosedTrackingLoop(v.plant).Normalized() : v.plant;
      v.delay_s = DelayAt(v.parameters);
      if (is_mdof()) v.impedance = ImpedanceAt(v.parameters);
      out.push_back(v);
    }
    return out;
  }
  if (actuator.form != ActuatorForm::kPreset && actuator.form != ActuatorForm::kCoefficients) return out;
  if (relative_uncertainty == 0.0) return out;
  // Eq. 13: each of a3..a0 within (1 +/- relative) x nominal: ParameterBox's 16 vertices.
  const lti::TransferFunction g = PlantAt();
  const lti::Polynomial& d = g.den();
  const ParameterBox box(ServoModel(d[3], d[2], d[1], d[0], source + ": actuator"), relative_uncertainty);
  const lti::Polynomial z = is_mdof() ? ImpedanceAt() : lti::Polynomial();
  for (const ServoModel& m : box.Vertices()) {
    LoopVertex v;
    v.parameters = {{"a3", m.a3()}, {"a2", m.a2()}, {"a1", m.a1()}, {"a0", m.a0()}};
    v.plant = m.TransferFunction();
    v.actuator = controller.present() ? controller.ClosedTrackingLoop(v.plant).Normalized() : v.plant;
    v.delay_s = actuator.delay_s;
    v.impedance = z;
    out.push_back(v);
  }
  return out;
}

LoopDescription LoopDescription::FromServo(const ServoModel& servo, double relative_uncertainty, const std::string& preset) {
  LoopDescription loop;
  loop.source = preset.empty() ? "--servo" : "--servo-preset " + preset;
  if (!preset.empty()) {
    loop.actuator.form = ActuatorForm::kPreset;
    loop.actuator.preset = preset;
  } else {
    const auto& c = servo.coefficients();
    loop.actuator.form = ActuatorForm::kCoefficients;
    loop.actuator.numerator = {Number(c[3])};
    loop.actuator.denominator = {"1", Number(c[0]), Number(c[1]), Number(c[2]), Number(c[3])};
  }
  loop.relative_uncertainty = relative_uncertainty;
  return loop;
}

void LoopDescription::Validate() const {
  for (const auto& p : parameters) {
    const std::string key = "parameters." + p.name;
    if (p.name == "s") throw std::invalid_argument(fmt::format("{}: {}: 's' is the Laplace variable and cannot name a parameter", source, key));
    if (!std::isfinite(p.nominal)) throw std::invalid_argument(fmt::format("{}: {}.nominal = {:g}: must be finite", source, key, p.nominal));
    if (!std::isnan(p.sigma) && !(std::isfinite(p.sigma) && p.sigma > 0.0))
      throw std::invalid_argument(fmt::format("{}: {}.sigma = {:g}: must be finite and > 0", source, key, p.sigma));
    if (std::isfinite(p.lower) || std::isfinite(p.upper)) {
      if (!(p.lower < p.upper))
        throw std::invalid_argument(fmt::format("{}: {}.range = [{:g}, {:g}]: the lower end must be below the upper", source, key, p.lower, p.upper));
      if (p.nominal < p.lower || p.nominal > p.upper)
        throw std::invalid_argument(
            fmt::format("{}: {}.nominal = {:g} is outside its range [{:g}, {:g}]", source, key, p.nominal, p.lower, p.upper));
    }
  }
  if (!(std::isfinite(relative_uncertainty) && relative_uncertainty >= 0.0 && relative_uncertainty < 1.0))
    throw std::invalid_argument(fmt::format("{}: uncertainty.relative = {:g}: must be in [0, 1)", source, relative_uncertainty));
  if (!(std::isfinite(box_sigmas) && box_sigmas > 0.0))
    throw std::invalid_argument(fmt::format("{}: uncertainty.box_sigmas = {:g}: must be finite and > 0", source, box_sigmas));
  for (const auto& p : parameters) {
    if (!p.IsUncertain()) continue;
    const std::regex word("(^|[^A-Za-z0-9_])" + p.name + "($|[^A-Za-z0-9_])");
    bool used = std::regex_search(actuator.expression, word) || std::regex_search(actuator.delay_formula, word) ||
                std::regex_search(impedance, word);
    for (const auto& f : actuator.numerator) used = used || std::regex_search(f, word);
    for (const auto& f : actuator.denominator) used = used || std::regex_search(f, word);
    if (!used)
      throw std::invalid_argument(fmt::format("{}: parameters.{} is uncertain but no block uses it (actuator, delay_s, impedance): its "
                                              "range or sigma would not enter any margin",
                                              source, p.name));
  }
  if (!(std::isfinite(actuator.delay_s) && actuator.delay_s >= 0.0 && actuator.delay_s <= kMaxDelayS))
    throw std::invalid_argument(fmt::format("{}: actuator.delay_s = {:g} s: must be in [0, {:g}] s (an actuator's transport delay)", source,
                                            actuator.delay_s, kMaxDelayS));
  const lti::TransferFunction g = PlantAt();
  if (!g.IsStable())
    throw std::invalid_argument(fmt::format("{}: {}: the actuator has a pole in the closed right half-plane at nominal values; "
                                            "the stability analysis assumes a stable actuator",
                                            source, ActuatorKey(actuator)));
  if (g.num().is_zero()) throw std::invalid_argument(fmt::format("{}: {}: the actuator's numerator is zero", source, ActuatorKey(actuator)));
  if (controller.present()) ValidateController(*this, g);
  if (damping_ratio && !(std::isfinite(*damping_ratio) && *damping_ratio > 0.0 && *damping_ratio < 1.0))
    throw std::invalid_argument(fmt::format("{}: structure.damping_ratio = {:g}: must be in (0, 1)", source, *damping_ratio));
  if (mdof) {
    const auto& m = *mdof;
    const Eigen::Index n = m.mass.rows();
    for (const auto& [key, mat] : {std::pair<const char*, const Eigen::MatrixXd*>{"mass", &m.mass}, {"damping", &m.damping}, {"stiffness", &m.stiffness}}) {
      if (mat->rows() != n || mat->cols() != n || n == 0)
        throw std::invalid_argument(fmt::format("{}: structure.{} is {}x{}: all three matrices must be square and of one size ({}x{})", source,
                                                key, mat->rows(), mat->cols(), n, n));
      if (!mat->allFinite()) throw std::invalid_argument(fmt::format("{}: structure.{} has a non-finite entry", source, key));
      if (!IsSymmetric(*mat)) throw std::invalid_argument(fmt::format("{}: structure.{} is not symmetric", source, key));
    }
    if (!IsPositiveDefinite(m.mass)) throw std::invalid_argument(fmt::format("{}: structure.mass is not positive definite", source));
    if (m.interface_dof < 0 || m.interface_dof >= n)
      throw std::invalid_argument(fmt::format("{}: structure.interface_dof = {}: must be in 1..{}", source, m.interface_dof + 1, n));
    const lti::Polynomial z = ImpedanceAt();
    const int i = m.interface_dof;
    const MdofStructure numerical = m.WithoutSpecimen(z);
    const Eigen::MatrixXd &mn = numerical.mass, &kn = numerical.stiffness;
    if (!IsPositiveDefinite(mn))
      throw std::invalid_argument(fmt::format("{}: structure.mass minus the specimen's mass {:g} at DOF {} is not positive definite: "
                                              "the numerical substructure must keep a positive mass",
                                              source, z[2], i + 1));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ek(0.5 * (kn + kn.transpose()));
    if (ek.eigenvalues().minCoeff() < -1e-9 * std::max(1.0, kn.cwiseAbs().maxCoeff()))
      throw std::invalid_argument(fmt::format("{}: structure.stiffness minus the specimen's stiffness {:g} at DOF {} is indefinite: "
                                              "the numerical substructure must not be unstable by itself",
                                              source, z[0], i + 1));
    if (term) throw std::invalid_argument(fmt::format("{}: specimen.term is for SDOF loops; an MDOF loop takes specimen.impedance", source));
  } else if (!impedance.empty()) {
    throw std::invalid_argument(fmt::format("{}: specimen.impedance is for MDOF loops (structure.mass/damping/stiffness); an SDOF loop takes "
                                            "specimen.term",
                                            source));
  }
}

}  // namespace rths::model
