#include "identification/measured_data.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <matio.h>

namespace rths::identification {
namespace {

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::vector<std::string> Split(const std::string& line, char delimiter) {
  std::vector<std::string> fields;
  std::string field;
  std::stringstream stream(line);
  while (std::getline(stream, field, delimiter)) {
    const auto b = field.find_first_not_of(" \t\r\"");
    const auto e = field.find_last_not_of(" \t\r\"");
    fields.push_back(b == std::string::npos ? "" : field.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == delimiter) fields.push_back("");
  return fields;
}

std::string DelimiterName(char d) { return d == ',' ? "comma" : d == ';' ? "semicolon" : "tab"; }

// The header's delimiter: the one of comma, semicolon and tab it uses (comma when none).
char HeaderDelimiter(const std::string& header, const std::string& path) {
  std::vector<char> used;
  for (char d : {',', ';', '\t'})
    if (header.find(d) != std::string::npos) used.push_back(d);
  if (used.size() > 1)
    throw std::invalid_argument("measured data file '" + path + "': the header row uses two delimiters (" +
                                DelimiterName(used[0]) + " and " + DelimiterName(used[1]) +
                                "); use one of comma, semicolon or tab");
  return used.empty() ? ',' : used.front();
}

// Decimals of a plain decimal number ("0.000488" -> 6); -1 for exponent notation.
int Decimals(const std::string& text) {
  if (text.find_first_of("eE") != std::string::npos) return -1;
  const auto dot = text.find_first_of(".,");
  return dot == std::string::npos ? 0 : static_cast<int>(text.size() - dot - 1);
}

MeasuredData ReadMat(const std::string& path, const MeasuredDataOptions& options) {
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (mat == nullptr)
    throw std::invalid_argument("measured data file '" + path +
                                "' cannot be read as a MATLAB .mat file (v5 or v7.3 expected)");
  struct Closer {
    mat_t* m;
    ~Closer() { Mat_Close(m); }
  } closer{mat};
  if (Mat_GetVersion(mat) == MAT_FT_MAT4)
    throw std::invalid_argument("measured data file '" + path +
                                "' is a MATLAB v4 .mat file; save it as v5 (-v6/-v7) or v7.3 (-v7.3)");
  auto list = [&] {
    std::string names;
    size_t n = 0;
    char* const* dir = Mat_GetDir(mat, &n);
    for (size_t i = 0; dir != nullptr && i < n; ++i)
      if (dir[i] != nullptr) names += (names.empty() ? "" : ", ") + std::string(dir[i]);
    return names.empty() ? std::string("none") : names;
  };
  auto read = [&](const std::string& name) {
    matvar_t* var = Mat_VarRead(mat, name.c_str());
    if (var == nullptr)
      throw std::invalid_argument("measured data file '" + path + "': variable '" + name +
                                  "' is missing; the file holds: " + list());
    struct Freer {
      matvar_t* v;
      ~Freer() { Mat_VarFree(v); }
    } freer{var};
    const bool vector = var->rank == 2 && (var->dims[0] == 1 || var->dims[1] == 1);
    if (var->isComplex || !vector || var->data == nullptr ||
        (var->class_type != MAT_C_DOUBLE && var->class_type != MAT_C_SINGLE))
      throw std::invalid_argument("measured data file '" + path + "': variable '" + name +
                                  "' must be a real double or single vector");
    const std::size_t n = var->dims[0] * var->dims[1];
    std::vector<double> v(n);
    for (std::size_t k = 0; k < n; ++k)
      v[k] = var->class_type == MAT_C_DOUBLE ? static_cast<const double*>(var->data)[k]
                                             : static_cast<const float*>(var->data)[k];
    return v;
  };
  auto t = read(options.time_column);
  auto c = read(options.command_column);
  auto m = read(options.measured_column);
  return MakeMeasuredData(std::move(t), std::move(c), std::move(m), "measured data file '" + path + "'", options);
}

}  // namespace

void MeasuredDataOptions::Validate() const {
  if (time_column.empty() || command_column.empty() || measured_column.empty())
    throw std::invalid_argument("MeasuredDataOptions: column names must not be empty");
  if (!(sampling_tolerance > 0.0 && sampling_tolerance < 0.5))
    throw std::invalid_argument("MeasuredDataOptions::sampling_tolerance = " + Num(sampling_tolerance) +
                                " must be in (0, 0.5)");
  if (!(time_resolution_s >= 0.0 && std::isfinite(time_resolution_s)))
    throw std::invalid_argument("MeasuredDataOptions::time_resolution_s = " + Num(time_resolution_s) +
                                " must be finite and >= 0");
}

MeasuredData MakeMeasuredData(std::vector<double> time_s, std::vector<double> command,
                              std::vector<double> measured, const std::string& source,
                              const MeasuredDataOptions& options) {
  options.Validate();
  if (time_s.size() != command.size() || time_s.size() != measured.size())
    throw std::invalid_argument(source + ": columns have different lengths (time " + std::to_string(time_s.size()) +
                                ", command " + std::to_string(command.size()) + ", measured " +
                                std::to_string(measured.size()) + ")");
  const std::size_t n = time_s.size();
  if (n < 4) throw std::invalid_argument(source + ": " + std::to_string(n) + " samples; at least 4 are needed");
  auto check_finite = [&](const std::vector<double>& v, const std::string& name) {
    for (std::size_t k = 0; k < n; ++k)
      if (!std::isfinite(v[k]))
        throw std::invalid_argument(source + ": " + name + "[" + std::to_string(k) + "] = " + Num(v[k]) +
                                    " is not finite");
  };
  check_finite(time_s, options.time_column);
  check_finite(command, options.command_column);
  check_finite(measured, options.measured_column);
  const double dt = (time_s.back() - time_s.front()) / static_cast<double>(n - 1);
  for (std::size_t k = 1; k < n; ++k)
    if (!(time_s[k] - time_s[k - 1] > 0.0))
      throw std::invalid_argument(source + ": time is not strictly increasing at sample " + std::to_string(k) +
                                  " (" + Num(time_s[k - 1]) + " then " + Num(time_s[k]) + ")");
  for (std::size_t k = 1; k < n; ++k) {
    const double step = time_s[k] - time_s[k - 1];
    if (std::abs(step - dt) > options.sampling_tolerance * dt + options.time_resolution_s)
      throw std::invalid_argument(source + ": non-uniform sampling at sample " + std::to_string(k) + ": step " +
                                  Num(step) + " s against mean " + Num(dt) + " s (allowed relative deviation " +
                                  Num(options.sampling_tolerance) + " beyond the time stamps' precision " +
                                  Num(options.time_resolution_s) + " s)");
  }
  MeasuredData data;
  data.time_s = std::move(time_s);
  data.command = std::move(command);
  data.measured = std::move(measured);
  data.sample_rate_hz = 1.0 / dt;
  data.source = source;
  return data;
}

MeasuredData ReadMeasuredData(const std::string& path, const MeasuredDataOptions& options) {
  options.Validate();
  if (path.size() > 4) {
    std::string ext = path.substr(path.size() - 4);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
    if (ext == ".mat") return ReadMat(path, options);
  }
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("measured data file '" + path + "' cannot be read");
  std::string line;
  std::size_t line_number = 0;
  std::vector<std::string> header;
  char delimiter = ',';
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    delimiter = HeaderDelimiter(line, path);
    header = Split(line, delimiter);
    break;
  }
  if (header.empty()) throw std::invalid_argument("measured data file '" + path + "' has no header row");
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    std::string list;
    for (const auto& h : header) list += (list.empty() ? "" : ", ") + h;
    throw std::invalid_argument("measured data file '" + path + "': column '" + name +
                                "' is missing; the header has: " + list);
  };
  const std::size_t it = column(options.time_column), ic = column(options.command_column),
                    im = column(options.measured_column);
  const std::size_t needed = std::max(it, std::max(ic, im)) + 1;
  std::vector<double> t, c, m;
  int time_decimals = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const auto fields = Split(line, delimiter);
    if (fields.size() < needed)
      throw std::invalid_argument("measured data file '" + path + "' line " + std::to_string(line_number) +
                                  ": " + std::to_string(fields.size()) + " fields (" + DelimiterName(delimiter) +
                                  "-delimited, as the header), at least " + std::to_string(needed) + " expected");
    auto parse = [&](std::size_t i) {
      std::string f = fields[i];
      // A semicolon- or tab-delimited file may write a decimal comma.
      if (delimiter != ',') std::replace(f.begin(), f.end(), ',', '.');
      char* end = nullptr;
      const double v = std::strtod(f.c_str(), &end);
      if (f.empty() || *end != '\0')
        throw std::invalid_argument("measured data file '" + path + "' line " + std::to_string(line_number) +
                                    ", column '" + header[i] + "': '" + f + "' is not a number");
      return v;
    };
    t.push_back(parse(it));
    const int decimals = Decimals(fields[it]);
    if (decimals < 0 || time_decimals < 0) time_decimals = -1;
    else time_decimals = std::max(time_decimals, decimals);
    c.push_back(parse(ic));
    m.push_back(parse(im));
  }
  MeasuredDataOptions with_precision = options;
  if (time_decimals > 0 && options.time_resolution_s == 0.0)
    with_precision.time_resolution_s = std::pow(10.0, -time_decimals);
  return MakeMeasuredData(std::move(t), std::move(c), std::move(m), "measured data file '" + path + "'",
                          with_precision);
}

DetrendedData RemoveOffsetAndDrift(const MeasuredData& data) {
  DetrendedData out;
  out.data = data;
  const std::size_t n = data.size();
  double mt = 0.0;
  for (double t : data.time_s) mt += t;
  mt /= n;
  double stt = 0.0;
  for (double t : data.time_s) stt += (t - mt) * (t - mt);
  auto line = [&](std::vector<double>& v, double& offset, double& drift) {
    double mv = 0.0, stv = 0.0;
    for (double x : v) mv += x;
    mv /= n;
    for (std::size_t k = 0; k < n; ++k) stv += (data.time_s[k] - mt) * (v[k] - mv);
    drift = stt > 0.0 ? stv / stt : 0.0;
    offset = mv - drift * mt;  // the line's value at t = 0
    for (std::size_t k = 0; k < n; ++k) v[k] -= offset + drift * data.time_s[k];
  };
  line(out.data.command, out.command_offset, out.command_drift_per_s);
  line(out.data.measured, out.measured_offset, out.measured_drift_per_s);
  out.message = "removed before the fit (least-squares lines): measurement offset " + Num(out.measured_offset) +
                " and drift " + Num(out.measured_drift_per_s) + " /s, command offset " + Num(out.command_offset) +
                " and drift " + Num(out.command_drift_per_s) + " /s";
  return out;
}

std::string FormatMeasuredData(const MeasuredData& data) {
  std::string out = "time,command,measured\n";
  out.reserve(out.size() + data.size() * 48);
  char b[128];
  for (std::size_t k = 0; k < data.size(); ++k) {
    std::snprintf(b, sizeof b, "%.10g,%.10g,%.10g\n", data.time_s[k], data.command[k], data.measured[k]);
    out += b;
  }
  return out;
}

}  // namespace rths::identification
