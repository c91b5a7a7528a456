#include "identification/grey_box.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "identification/least_squares_detail.hpp"
#include "identification/residual_analysis.hpp"
#include "identification/time_domain_detail.hpp"
#include "lti/constants.hpp"

namespace rths::identification {
namespace {

constexpr double kZ95 = 1.959963984540054;
constexpr double kThetaLimit = 30.0;

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

struct Mapping {
  std::vector<std::string> names;
  std::vector<double> nominal;
  std::vector<bool> log;
  model::ParameterValues ValuesOf(const Eigen::VectorXd& t) const {
    model::ParameterValues v;
    for (std::size_t i = 0; i < names.size(); ++i)
      v[names[i]] = log[i] ? nominal[i] * std::exp(t(i)) : nominal[i] + t(i) * std::max(std::abs(nominal[i]), 1.0);
    return v;
  }
};

// G(jw) e^{-jw tau} through the band's hold, sampled: exactly under a zero-order hold
// (detail::StepInvariant, when g is proper with simple poles), else with the hold's first aliases
// folded back (SampledOnBand). Holds references to g and band.
class HeldResponse {
 public:
  HeldResponse(const lti::TransferFunction& g, double delay, const FitBand& band) : g_(g), delay_(delay), band_(band) {
    if (band.intersample == InterSample::kZeroOrderHold && band.sample_time_s > 0.0)
      exact_ = detail::StepInvariantOf(g, delay, band.sample_time_s);
  }
  std::complex<double> operator()(double w) const {
    if (exact_) return exact_->At(w, band_.sample_time_s);
    return SampledOnBand(band_, [&](double a) { return g_(std::complex<double>(0.0, a)) * std::polar(1.0, -a * delay_); }, w);
  }

 private:
  const lti::TransferFunction& g_;
  double delay_;
  const FitBand& band_;
  std::optional<detail::StepInvariant> exact_;
};

// y: the command of `transform` through the actuator g with its delay, held (HeldResponse).
void FilterHeld(detail::CommandTransform& transform, const lti::TransferFunction& g, double delay, const FitBand& hold,
                std::vector<double>& y) {
  const HeldResponse h(g, delay, hold);
  transform.Filter([&](std::size_t b) { return h(transform.BinOmega(b)); }, y);
}

// The names checked against the loop's parameters (each once, each a parameter) and mapped.
Mapping MappingOf(const model::LoopDescription& loop, const std::vector<std::string>& names) {
  if (names.empty()) throw std::invalid_argument("--fit: name at least one parameter of the loop file");
  if (loop.is_mdof()) throw std::invalid_argument("--fit: the grey box fits an SDOF loop file's actuator");
  std::set<std::string> seen;
  Mapping map;
  const model::ParameterValues nominal = loop.NominalValues();
  for (const auto& n : names) {
    if (!seen.insert(n).second) throw std::invalid_argument("--fit: '" + n + "' is named twice");
    const auto it = nominal.find(n);
    if (it == nominal.end()) {
      std::string known;
      for (const auto& [k, v] : nominal) known += (known.empty() ? "" : ", ") + k;
      throw std::invalid_argument("--fit: '" + n + "' is not a parameter of " + loop.source + " (its parameters: " + known + ")");
    }
    map.names.push_back(n);
    map.nominal.push_back(it->second);
    map.log.push_back(it->second > 0.0);
  }
  return map;
}

// Each named parameter must move the actuator (or its delay) at one of the frequencies `omegas`.
void CheckEachMoves(const model::LoopDescription& loop, const Mapping& map, const FitBand& hold,
                    const std::vector<double>& omegas) {
  const lti::TransferFunction g0 = loop.ActuatorAt();
  const double d0 = loop.DelayAt();
  for (std::size_t i = 0; i < map.names.size(); ++i) {
    Eigen::VectorXd t = Eigen::VectorXd::Zero(static_cast<int>(map.names.size()));
    t(static_cast<int>(i)) = 0.1;
    const auto v = map.ValuesOf(t);
    const lti::TransferFunction gv = loop.ActuatorAt(v);
    const double dv = loop.DelayAt(v);
    bool moves = false;
    const HeldResponse h0(g0, d0, hold), hv(gv, dv, hold);
    for (std::size_t k = 0; k < omegas.size() && !moves; ++k) {
      const std::complex<double> a = h0(omegas[k]);
      moves = std::abs(a - hv(omegas[k])) > 1e-12 * std::abs(a);
    }
    if (!moves)
      throw std::invalid_argument("--fit: the actuator of " + loop.source + " does not depend on '" + map.names[i] + "'");
  }
}

// The actuator and its delay at raw parameters t; false for t outside the physical range or where
// the loop's actuator is not proper or its delay not a delay (the fits' residuals are then infinite).
bool ActuatorOf(const model::LoopDescription& loop, const Mapping& map, const Eigen::VectorXd& t, lti::TransferFunction& g,
                double& delay) {
  if (!t.allFinite() || t.cwiseAbs().maxCoeff() > kThetaLimit) return false;
  try {
    const auto v = map.ValuesOf(t);
    g = loop.ActuatorAt(v);
    delay = loop.DelayAt(v);
  } catch (const std::invalid_argument&) {
    return false;
  }
  return true;
}

// The starts: every parameter at its nominal, at half and at twice it.
std::vector<Eigen::VectorXd> StartsOf(const Mapping& map) {
  const int p = static_cast<int>(map.names.size());
  std::vector<Eigen::VectorXd> starts;
  for (double start : {0.0, std::log(0.5), std::log(2.0)}) {
    Eigen::VectorXd t = Eigen::VectorXd::Zero(p);
    for (int i = 0; i < p; ++i) t(i) = map.log[i] ? start : (std::exp(start) - 1.0);
    starts.push_back(t);
  }
  return starts;
}

// The fitted values, their intervals (from `cov` of theta), the actuator there and its stability.
void Describe(const model::LoopDescription& loop, const Mapping& map, const detail::LmResult& best, const Eigen::MatrixXd& cov,
              GreyBoxFit& out) {
  out.fitted = true;
  out.iterations = best.iterations;
  out.chi_square = best.chi2;
  out.values = map.ValuesOf(best.theta);
  for (std::size_t i = 0; i < map.names.size(); ++i) {
    const int ii = static_cast<int>(i);
    StructureParameter q;
    q.name = map.names[i];
    q.value = out.values.at(map.names[i]);
    const double sd = std::sqrt(std::max(0.0, cov(ii, ii)));
    if (map.log[i]) {
      q.std = q.value * sd;
      q.lower_95 = map.nominal[i] * std::exp(best.theta(ii) - kZ95 * sd);
      q.upper_95 = map.nominal[i] * std::exp(best.theta(ii) + kZ95 * sd);
    } else {
      const double unit = std::max(std::abs(map.nominal[i]), 1.0);
      q.std = sd * unit;
      q.lower_95 = q.value - kZ95 * q.std;
      q.upper_95 = q.value + kZ95 * q.std;
    }
    out.parameters.push_back(q);
  }
  out.actuator = loop.ActuatorAt(out.values);
  out.delay_s = loop.DelayAt(out.values);
  out.stable = true;
  for (const auto& pole : out.actuator.Poles()) out.stable = out.stable && pole.real() < 0.0;
}

}  // namespace

GreyBoxFit FitLoopParameters(const FitBand& band, const model::LoopDescription& loop, const std::vector<std::string>& names,
                             const FrequencyFitOptions& options) {
  const Mapping map = MappingOf(loop, names);
  CheckEachMoves(loop, map, band, band.omega_rad_s);
  GreyBoxFit out;
  out.names = names;
  const int p = static_cast<int>(names.size());
  const int residuals = static_cast<int>(2 * band.size());
  if (residuals <= p) {
    out.message = "the band holds too few bins for " + std::to_string(p) + " parameters";
    return out;
  }
  const auto f = [&](const Eigen::VectorXd& t) {
    Eigen::VectorXd r(residuals);
    lti::TransferFunction g;
    double delay = 0.0;
    if (!ActuatorOf(loop, map, t, g, delay)) {
      r.setConstant(std::numeric_limits<double>::infinity());
      return r;
    }
    const HeldResponse held(g, delay, band);
    for (std::size_t i = 0; i < band.size(); ++i) {
      const std::complex<double> e = (band.response[i] - held(band.omega_rad_s[i])) /
                                     (band.relative_std_error[i] * std::abs(band.response[i]));
      r(2 * i) = e.real();
      r(2 * i + 1) = e.imag();
    }
    return r;
  };
  const detail::LmResult best = detail::BestOfStarts(f, StartsOf(map), options.max_iterations, options.relative_tolerance);
  if (!std::isfinite(best.chi2)) {
    out.message = "no start reached a finite optimum";
    return out;
  }
  out.scale = best.chi2 / (residuals - p);
  const Eigen::MatrixXd cov = best.jtj.completeOrthogonalDecomposition().pseudoInverse() * (band.bin_correlation_factor * out.scale);
  Describe(loop, map, best, cov, out);
  std::vector<std::complex<double>> model;
  const HeldResponse held(out.actuator, out.delay_s, band);
  for (double w : band.omega_rad_s) model.push_back(held(w));
  const FrfResiduals res = ComputeFrfResiduals(band, model);
  out.fit_rms_db = res.rms_db;
  out.fit_rms_deg = res.rms_deg;
  out.message = "grey box: " + std::to_string(p) + " parameters of " + loop.source + " fitted to " +
                std::to_string(band.size()) + " bins in " + std::to_string(best.iterations) + " iterations, chi^2/dof " +
                Num(out.scale);
  return out;
}

GreyBoxFit FitLoopParametersTime(const MeasuredData& data, const model::LoopDescription& loop,
                                 const std::vector<std::string>& names, const TimeStructureOptions& options,
                                 double& band_min_hz, double& band_max_hz) {
  const Mapping map = MappingOf(loop, names);
  GreyBoxFit out;
  out.names = names;
  out.domain = "time";
  const int p = static_cast<int>(names.size());
  const std::size_t n = data.size();
  const std::size_t from = std::min<std::size_t>(static_cast<std::size_t>(std::max(0, options.transient_samples)), n / 4);
  FitBand hold;  // the hold (no bins)
  hold.sample_time_s = 1.0 / data.sample_rate_hz;
  hold.intersample = options.intersample;
  detail::CommandTransform command(data.command, data.sample_rate_hz);
  detail::CommandBand(command, options.band_fraction, band_min_hz, band_max_hz);
  if (!(band_max_hz > 0.0)) throw std::invalid_argument("the command has no energy: it is constant over the record");
  std::vector<double> omegas;  // the check that each parameter moves the actuator, over the excited band
  for (int k = 0; k <= 64; ++k)
    omegas.push_back(2.0 * lti::kPi * std::max(band_min_hz, 1e-3 * band_max_hz) *
                     std::pow(band_max_hz / std::max(band_min_hz, 1e-3 * band_max_hz), k / 64.0));
  CheckEachMoves(loop, map, hold, omegas);
  if (n < from + 4 * static_cast<std::size_t>(p) + 16) {
    out.message = "the record is too short for a time-domain fit";
    return out;
  }
  // The model on a command transform: the loop's actuator at theta, sampled with the hold.
  const detail::OutputErrorModelFactory model = [&](detail::CommandTransform& transform) -> detail::OutputErrorModel {
    return [&transform, &map, &loop, &hold](const Eigen::VectorXd& t, std::vector<double>& y) {
      lti::TransferFunction g;
      double delay = 0.0;
      if (!ActuatorOf(loop, map, t, g, delay)) return false;
      FilterHeld(transform, g, delay, hold, y);
      return true;
    };
  };
  // Three starts (the nominal values, all at half and at twice them), each screened on the first
  // max(8192, 8 transient) samples (with a third of the structures' ten starts, a stretch twice
  // theirs costs less), the best refined on all.
  const detail::OutputErrorFit fit = detail::FitOutputError(data.command, data.measured, command, from,
                                                            std::max<std::size_t>(8192, 8 * from), model, StartsOf(map),
                                                            options.max_iterations, options.correlation_lags);
  if (!fit.fitted) {
    out.message = fit.failure;
    return out;
  }
  const detail::LmResult& best = fit.best;
  const double inflation = fit.inflation;
  const int count = static_cast<int>(n - from);
  out.scale = best.chi2 / (count - p - 2);  // two more: the offset and the drift
  const Eigen::MatrixXd cov = best.jtj.completeOrthogonalDecomposition().pseudoInverse() * (out.scale * inflation);
  Describe(loop, map, best, cov, out);
  out.time_nrmse = std::sqrt(best.chi2 / count);
  out.message = "grey box in the time domain: " + std::to_string(p) + " parameters of " + loop.source +
                " fitted by output error to " + std::to_string(count) + " samples in " + std::to_string(best.iterations) +
                " iterations, NRMSE " + Num(out.time_nrmse) + " (correlation inflation " + Num(inflation) + ")";
  return out;
}

std::complex<double> GreyBoxSampledResponse(const GreyBoxFit& fit, const FitBand& band, double omega) {
  return HeldResponse(fit.actuator, fit.delay_s, band)(omega);
}

std::vector<double> SimulateGreyBox(const GreyBoxFit& fit, const FitBand& hold, const std::vector<double>& command,
                                    double sample_rate_hz) {
  detail::CommandTransform transform(command, sample_rate_hz);
  FitBand h = hold;
  h.sample_time_s = 1.0 / sample_rate_hz;
  std::vector<double> y;
  FilterHeld(transform, fit.actuator, fit.delay_s, h, y);
  return y;
}

namespace {

// TOML text of a parsed document, written here rather than by toml++'s formatter: toml++ 3.3
// converts the log10 of a float below 1 in an array to an unsigned integer when it decides
// whether the array fits on a line (undefined behaviour, which UBSan reports for a range such as
// [0.0005, 0.0015]).
std::string TomlKey(const std::string& k) {
  const bool bare = !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (bare) return k;
  std::string q = "\"";
  for (char c : k) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return q + "\"";
}

std::string TomlString(const std::string& v) {
  std::string q = "\"";
  for (char c : v) {
    switch (c) {
      case '"': q += "\\\""; break;
      case '\\': q += "\\\\"; break;
      case '\n': q += "\\n"; break;
      case '\t': q += "\\t"; break;
      case '\r': q += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          q += b;
        } else {
          q += c;
        }
    }
  }
  return q + "\"";
}

std::string TomlValue(const toml::node& n) {
  if (const auto* v = n.as_string()) return TomlString(v->get());
  if (const auto* v = n.as_integer()) return std::to_string(v->get());
  if (const auto* v = n.as_boolean()) return v->get() ? "true" : "false";
  if (const auto* v = n.as_floating_point()) {
    const double x = v->get();
    if (std::isnan(x)) return "nan";
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", x);
    std::string text = b;
    if (text.find_first_of(".e") == std::string::npos) text += ".0";
    return text;
  }
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + TomlValue(*a->get(i));
    return out + "]";
  }
  if (const auto* t = n.as_table()) {
    std::string out = "{ ";
    bool first = true;
    for (const auto& [k, v] : *t) {
      out += (first ? "" : ", ") + TomlKey(std::string(k.str())) + " = " + TomlValue(v);
      first = false;
    }
    return out + (first ? "}" : " }");
  }
  throw std::invalid_argument("the loop file holds a date or time value, which the grey box does not write back");
}

bool IsArrayOfTables(const toml::node& n) {
  const auto* a = n.as_array();
  return a != nullptr && !a->empty() && std::all_of(a->begin(), a->end(), [](const toml::node& e) { return e.is_table(); });
}

void WriteToml(std::ostringstream& out, const toml::table& t, const std::string& path) {
  for (const auto& [k, v] : t) {
    const auto* sub = v.as_table();
    if ((sub != nullptr && !sub->is_inline()) || IsArrayOfTables(v)) continue;  // written below, as sections
    out << TomlKey(std::string(k.str())) << " = " << TomlValue(v) << "\n";
  }
  for (const auto& [k, v] : t) {
    const std::string name = (path.empty() ? "" : path + ".") + TomlKey(std::string(k.str()));
    if (const auto* sub = v.as_table(); sub != nullptr && !sub->is_inline()) {
      out << "\n[" << name << "]\n";
      WriteToml(out, *sub, name);
    } else if (IsArrayOfTables(v)) {
      for (const auto& e : *v.as_array()) {
        out << "\n[[" << name << "]]\n";
        WriteToml(out, *e.as_table(), name);
      }
    }
  }
}

}  // namespace

std::string FormatGreyBoxLoopFile(const std::string& loop_text, const GreyBoxFit& fit, const std::string& record_source,
                                  const std::string& loop_source) {
  toml::table t;
  try {
    t = toml::parse(loop_text, loop_source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(loop_source + ": " + std::string(e.description()));
  }
  toml::table* params = t["parameters"].as_table();
  if (params == nullptr) throw std::invalid_argument(loop_source + ": no [parameters] table");
  for (const auto& p : fit.parameters) {
    toml::table entry;
    entry.is_inline(true);
    entry.insert("nominal", p.value);
    if (std::isfinite(p.lower_95) && std::isfinite(p.upper_95) && p.lower_95 < p.value && p.value < p.upper_95 &&
        Num(p.lower_95) != Num(p.value) && Num(p.value) != Num(p.upper_95))
      entry.insert("range", toml::array{std::stod(Num(p.lower_95)), std::stod(Num(p.upper_95))});
    params->insert_or_assign(p.name, entry);
  }
  std::ostringstream out;
  out << "# Loop file written by `rths identify --model loop` from " << record_source << ": the parameters\n# ";
  for (std::size_t i = 0; i < fit.names.size(); ++i) out << (i ? ", " : "") << fit.names[i];
  out << " of " << loop_source << " fitted to the record\n# (each with its 95 % interval as range); the rest as in "
      << loop_source << ".\n\n";
  WriteToml(out, t, "");
  return out.str();
}

}  // namespace rths::identification
