#include "report/output_folder.hpp"

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <iterator>
#include <set>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <unistd.h>

namespace rths::report {

namespace fs = std::filesystem;

namespace {

// The files LaTeX and latexmk leave beside report.tex: an earlier run without a file list wrote these.
constexpr const char* kLatexByproducts[] = {"report.aux", "report.log", "report.out", "report.toc",
                                            "report.fls", "report.fdb_latexmk", "latexmk.log"};

bool ProcessAlive(long pid) { return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM); }

// A relative path inside the folder: no absolute path, no "..".
bool Inside(const fs::path& p) {
  if (p.empty() || p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

// What the earlier run in `dir` wrote, from its summary.json: the "written_files" list, or for a
// summary without one, the files its analyses, report and LaTeX run produce.
std::vector<fs::path> EarlierOutputs(const fs::path& dir) {
  std::ifstream in(dir / kStudySummaryFile);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return {kStudySummaryFile};  // unreadable: only the summary itself is known to be ours
  }
  std::vector<fs::path> out{kStudySummaryFile};
  auto add = [&](const nlohmann::json& v) {
    if (v.is_string() && !v.get<std::string>().empty()) out.emplace_back(v.get<std::string>());
  };
  if (j.contains("written_files") && j["written_files"].is_array()) {
    for (const auto& f : j["written_files"]) add(f);
  } else {
    if (j.contains("tex_file")) add(j["tex_file"]);
    if (j.contains("pdf_file")) add(j["pdf_file"]);
    for (const char* f : kLatexByproducts) out.emplace_back(f);
    if (j.contains("analyses") && j["analyses"].is_array())
      for (const auto& a : j["analyses"])
        if (a.contains("files") && a["files"].is_array())
          for (const auto& f : a["files"]) add(f);
  }
  out.erase(std::remove_if(out.begin(), out.end(), [](const fs::path& p) { return !Inside(p); }), out.end());
  return out;
}

void RemoveStaleStaging(const fs::path& target) {
  std::error_code ec;
  const fs::path parent = target.parent_path();
  const std::string prefix = target.filename().string() + ".partial-";
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.empty() || digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    if (ProcessAlive(std::stol(digits))) continue;  // another run into the same folder is still going
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

}  // namespace

StagedOutputFolder::StagedOutputFolder(const std::string& output_dir, bool force) : output_dir_(output_dir) {
  target_ = fs::absolute(output_dir).lexically_normal();
  if (target_.filename().empty()) target_ = target_.parent_path();
  std::error_code ec;
  if (fs::exists(target_, ec)) {
    if (!fs::is_directory(target_, ec))
      throw std::invalid_argument(fmt::format("output folder '{}': exists and is not a folder", output_dir));
    const bool empty = fs::is_empty(target_, ec);
    if (!empty && !fs::exists(target_ / kStudySummaryFile) && !force)
      throw std::invalid_argument(fmt::format("output folder '{}': not empty and holds no {} of an earlier study run; "
                                              "give an empty or new folder, or --force to write into it",
                                              output_dir, kStudySummaryFile));
  }
  staging_ = target_.string() + ".partial-" + std::to_string(::getpid());
  RemoveStaleStaging(target_);
  fs::remove_all(staging_, ec);
  ec.clear();
  fs::create_directories(staging_ / "figures", ec);
  if (!ec) fs::create_directories(staging_ / "data", ec);
  if (ec) {
    std::error_code ignored;
    fs::remove_all(staging_, ignored);
    throw std::invalid_argument(fmt::format("output folder '{}': cannot be written ({})", output_dir, ec.message()));
  }
}

StagedOutputFolder::~StagedOutputFolder() {
  std::error_code ec;
  if (!installed_) fs::remove_all(staging_, ec);
}

std::vector<std::string> StagedOutputFolder::Files() const {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(staging_))
    if (e.is_regular_file()) out.push_back(e.path().lexically_relative(staging_).generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

void StagedOutputFolder::Install() {
  std::error_code ec;
  if (!fs::exists(target_, ec)) {
    fs::create_directories(target_.parent_path(), ec);
    fs::rename(staging_, target_, ec);
    if (ec) throw std::invalid_argument(fmt::format("output folder '{}': cannot be written ({})", output_dir_, ec.message()));
    installed_ = true;
    return;
  }
  // Remove what the earlier run wrote, and nothing else; then move the new files in.
  std::set<fs::path> folders;
  if (fs::exists(target_ / kStudySummaryFile))
    for (const auto& p : EarlierOutputs(target_)) {
      std::error_code rm;
      if (fs::is_regular_file(fs::symlink_status(target_ / p, rm))) fs::remove(target_ / p, rm);
      for (fs::path d = p.parent_path(); !d.empty(); d = d.parent_path()) folders.insert(d);
    }
  for (const auto& rel : Files()) {
    const fs::path to = target_ / rel;
    fs::create_directories(to.parent_path(), ec);
    if (!ec) fs::rename(staging_ / rel, to, ec);
    if (ec) throw std::invalid_argument(fmt::format("output folder '{}': cannot write {} ({})", output_dir_, rel, ec.message()));
  }
  // Folders the earlier run made and that are now empty go too (deepest first).
  for (auto it = folders.rbegin(); it != folders.rend(); ++it) {
    std::error_code rm;
    if (fs::is_directory(target_ / *it, rm) && fs::is_empty(target_ / *it, rm)) fs::remove(target_ / *it, rm);
  }
  fs::remove_all(staging_, ec);
  installed_ = true;
}

}  // namespace rths::report
