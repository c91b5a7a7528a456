#pragma once
/// @file
/// A study's output folder, written through a staging folder beside it so that a failed run
/// leaves nothing half-written, and replaced without touching what the user keeps there.

#include <filesystem>
#include <string>
#include <vector>

namespace rths::report {

/// The file in the output folder that records an earlier run and every file it wrote.
inline constexpr const char* kStudySummaryFile = "summary.json";

/// The staging folder `<out>.partial-<pid>` of one run and its installation into `<out>`.
///
/// The constructor refuses (std::invalid_argument naming the folder) an output folder that is
/// not empty and holds no summary.json of an earlier run, unless `force`; it removes the staging
/// folders of interrupted runs into the same output folder (whose process has ended). Install()
/// removes only the files the earlier run listed in its summary.json, then moves the new files
/// in; other files in the folder stay. The destructor removes the staging folder unless installed.
class StagedOutputFolder {
 public:
  StagedOutputFolder(const std::string& output_dir, bool force);
  ~StagedOutputFolder();
  StagedOutputFolder(const StagedOutputFolder&) = delete;
  StagedOutputFolder& operator=(const StagedOutputFolder&) = delete;

  /// The staging folder (absolute), with figures/ and data/ created.
  const std::filesystem::path& staging() const { return staging_; }
  /// Every regular file under the staging folder, relative to it ('/' separated), sorted.
  std::vector<std::string> Files() const;
  /// Replaces the output folder's earlier outputs with the staging folder's files.
  void Install();

 private:
  std::string output_dir_;
  std::filesystem::path target_;
  std::filesystem::path staging_;
  bool installed_ = false;
};

}  // namespace rths::report
