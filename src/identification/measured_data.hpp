#pragma once
/// @file
/// A laboratory record: time, command and measured displacement, read from a delimited text file
/// (comma, semicolon or tab) or a MATLAB .mat file (v5 or v7.3, through matio), and validated.

#include <string>
#include <vector>

namespace rths::identification {

/// Which columns (or .mat variables) hold the record, and how strictly the sampling is checked.
struct MeasuredDataOptions {
  std::string time_column = "time";          // header name (.mat: variable name) of the time column [s]
  std::string command_column = "command";    // header name of the commanded displacement
  std::string measured_column = "measured";  // header name of the measured displacement (same unit)
  /// Largest allowed |dt_k - dt| / dt, dt the mean step, beyond the time stamps' printed precision.
  double sampling_tolerance = 1e-3;
  /// Printed precision of the time stamps [s] (one unit of their last decimal): a step may differ
  /// from the mean by this much more, since two rounded stamps differ by up to one unit (a 2048 Hz
  /// record written to 1 us has steps of 488 and 489 us). ReadMeasuredData sets it from the file.
  double time_resolution_s = 0.0;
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

/// Reads a record. A file ending in `.mat` is a MATLAB file: v5 or v7.3 (v4 is refused, naming
/// it), the columns are the variables named by the options (real numeric vectors of equal length;
/// a missing one is refused with the list of variables the file holds). Any other file is text
/// with a header row; the delimiter is the one the header uses (comma, semicolon or tab; a header
/// with two of them is refused, naming both); with a semicolon or tab delimiter a decimal comma is
/// read as a decimal point; extra columns are ignored. Throws std::invalid_argument for an
/// unreadable file, a missing column (listing the header), a row with too few fields (naming the
/// line and the delimiter) or an unparsable number (naming the line), and everything
/// MakeMeasuredData checks. The time stamps' printed precision is taken from their decimals.
MeasuredData ReadMeasuredData(const std::string& path, const MeasuredDataOptions& options = {});

/// A record with the offset and linear drift of the command and of the measurement removed (least
/// squares lines); `message` says what was removed.
struct DetrendedData {
  MeasuredData data;
  double command_offset = 0.0, command_drift_per_s = 0.0;
  double measured_offset = 0.0, measured_drift_per_s = 0.0;
  std::string message;
};
/// Removes the least-squares line (offset + drift) of the command and of the measurement.
DetrendedData RemoveOffsetAndDrift(const MeasuredData& data);

/// The CSV text of a record (`time,command,measured` header, %.10g).
std::string FormatMeasuredData(const MeasuredData& data);

}  // namespace rths::identification
