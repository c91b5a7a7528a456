#include "stability/progress_bar.hpp"

#include <algorithm>

#include <unistd.h>

namespace rths::stability::detail {

ProgressBar::ProgressBar(std::string label, std::size_t total, bool enabled, std::FILE* out, bool any_stream)
    : label_(std::move(label)),
      total_(total),
      out_(out),
      active_(enabled && total > 0 && out != nullptr && (any_stream || isatty(fileno(out)) != 0)),
      start_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() {
  if (active_ && last_percent_ >= 0) {
    std::fprintf(out_, "\r\033[K");
    std::fflush(out_);
  }
}

void ProgressBar::Update(std::size_t done) {
  if (!active_) return;
  const double fraction = static_cast<double>(std::min(done, total_)) / static_cast<double>(total_);
  const int percent = static_cast<int>(100.0 * fraction);
  if (percent == last_percent_) return;
  last_percent_ = percent;
  constexpr int kWidth = 30;
  const int filled = percent * kWidth / 100;
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // The estimate assumes the remaining work goes at the average pace so far.
  std::string eta;
  if (fraction > 0.0 && fraction < 1.0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, ", about %.1f s left", elapsed_s * (1.0 - fraction) / fraction);
    eta = buf;
  }
  std::fprintf(out_, "\r\033[K%s [%.*s%*s] %3d %%  %.1f s%s", label_.c_str(), filled, "##############################",
               kWidth - filled, "", percent, elapsed_s, eta.c_str());
  std::fflush(out_);
}

}  // namespace rths::stability::detail
