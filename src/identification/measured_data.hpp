#pragma once
/// @file
/// A laboratory record: time, command and measured displacement, read from CSV and validated.

#include <string>
#include <vector>

namespace rths::identification {

/// Which CSV columns hold the record, and how strictly the sampling is checked.
struct MeasuredDataOptions {
  std::string time_column = "time";          // header name of the time column [s]
  std::string command_column = "command";    // header name of the commanded displacement
  std::string measured_column = "measured";  // header name of the measured displacement (same unit)
  /// Largest allowed |dt_k - dt| / dt, dt the mean step: uniform sampling within printing round-off.
  double sampling_tolerance = 1e-3;
  void Validate() const;
};

/// A uniformly sampled record.
struct MeasuredData {
  std::vector<double> time_s;
  std::vector<double> command;
  std::vector<double> measured;
  double sample_rate_hz = 0.0;  ///< 1 / mean time step [Hz]
  std::string source;           ///< where it came from (file name), for messages

  std::size_t size() const { return command.size(); }
  double duration_s() const { return size() / sample_rate_hz; }
};

/// Builds a record from vectors and validates it: equal lengths, at least 4 samples, finite values,
/// strictly increasing and uniform time. Throws std::invalid_argument naming `source`, the sample
/// index and the offending value.
MeasuredData MakeMeasuredData(std::vector<double> time_s, std::vector<double> command,
                              std::vector<double> measured, const std::string& source = "record",
                              const MeasuredDataOptions& options = {});

/// Reads a CSV file with a header row (comma separated; extra columns ignored). Throws
/// std::invalid_argument for an unreadable file, a missing column (listing the header), a row with
/// too few fields or an unparsable number (naming the line), and everything MakeMeasuredData checks.
MeasuredData ReadMeasuredData(const std::string& path, const MeasuredDataOptions& options = {});

/// The CSV text of a record (`time,command,measured` header, %.10g).
std::string FormatMeasuredData(const MeasuredData& data);

}  // namespace rths::identification
