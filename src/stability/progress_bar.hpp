#pragma once
/// @file
/// A one-line progress bar with an estimate of the time left, for long computations (Monte
/// Carlo, Table 1, margin curves). Drawn on stderr only when enabled and stderr is a terminal, so
/// that logs and pipes stay clean; `rths … --quiet` disables it.

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <string>

namespace rths::stability::detail {

/// A one-line progress bar: "label [#####     ]  42 %  3.1 s, about 4.3 s left".
class ProgressBar {
 public:
  /// Draws on `out` when `enabled`, `total` > 0 and (unless `any_stream`) `out` is a terminal.
  ProgressBar(std::string label, std::size_t total, bool enabled, std::FILE* out = stderr, bool any_stream = false);
  /// Clears the line it drew.
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  /// Redraws for `done` of `total` (call from one thread); redraws only when the percentage changes.
  void Update(std::size_t done);
  bool active() const { return active_; }

 private:
  std::string label_;
  std::size_t total_;
  std::FILE* out_;
  bool active_;
  int last_percent_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace rths::stability::detail
