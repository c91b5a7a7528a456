#include "identification/measured_data.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rths::identification {
namespace {

std::string Num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::stringstream stream(line);
  while (std::getline(stream, field, ',')) {
    const auto b = field.find_first_not_of(" \t\r\"");
    const auto e = field.find_last_not_of(" \t\r\"");
    fields.push_back(b == std::string::npos ? "" : field.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

}  // namespace

void MeasuredDataOptions::Validate() const {
  if (time_column.empty() || command_column.empty() || measured_column.empty())
    throw std::invalid_argument("MeasuredDataOptions: column names must not be empty");
  if (!(sampling_tolerance > 0.0 && sampling_tolerance < 0.5))
    throw std::invalid_argument("MeasuredDataOptions::sampling_tolerance = " + Num(sampling_tolerance) +
                                " must be in (0, 0.5)");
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
    if (std::abs(step - dt) > options.sampling_tolerance * dt)
      throw std::invalid_argument(source + ": non-uniform sampling at sample " + std::to_string(k) + ": step " +
                                  Num(step) + " s against mean " + Num(dt) + " s (allowed relative deviation " +
                                  Num(options.sampling_tolerance) + ")");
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
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("measured data file '" + path + "' cannot be read");
  std::string line;
  std::size_t line_number = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    header = SplitCsv(line);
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
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const auto fields = SplitCsv(line);
    if (fields.size() < needed)
      throw std::invalid_argument("measured data file '" + path + "' line " + std::to_string(line_number) +
                                  ": " + std::to_string(fields.size()) + " fields, at least " +
                                  std::to_string(needed) + " expected");
    auto parse = [&](std::size_t i) {
      const std::string& f = fields[i];
      char* end = nullptr;
      const double v = std::strtod(f.c_str(), &end);
      if (f.empty() || *end != '\0')
        throw std::invalid_argument("measured data file '" + path + "' line " + std::to_string(line_number) +
                                    ", column '" + header[i] + "': '" + f + "' is not a number");
      return v;
    };
    t.push_back(parse(it));
    c.push_back(parse(ic));
    m.push_back(parse(im));
  }
  return MakeMeasuredData(std::move(t), std::move(c), std::move(m), "measured data file '" + path + "'", options);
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
