// Terminal-aware progress line.
#include "tools/lightloc/progress_bar.h"

#include <unistd.h>
#include <cstdio>

namespace lightloc::cli {

ProgressBar::ProgressBar(std::string label, size_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), tty_(::isatty(STDERR_FILENO) == 1) {}

void ProgressBar::update(size_t done, double elapsed_s, const std::string& detail) {
  detail_ = detail;
  update(done, elapsed_s);
}

void ProgressBar::update(size_t done, double elapsed_s) {
  const bool finished = done >= total_;
  if (tty_) {
    const auto now = std::chrono::steady_clock::now();
    if (!finished && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    print(done, elapsed_s, finished);
    return;
  }
  const int decile = total_ ? static_cast<int>(10 * done / total_) : 10;
  if (decile == last_decile_ && !finished) return;
  last_decile_ = decile;
  print(done, elapsed_s, true);
}

void ProgressBar::print(size_t done, double elapsed_s, bool newline) {
  constexpr int kWidth = 30;
  const double fraction = total_ ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  const int filled = static_cast<int>(fraction * kWidth);
  // No rate before half a second of work: the first item's time says nothing about the rest.
  const double rate = elapsed_s > 0.5 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double eta = rate > 0.0 && done < total_ ? static_cast<double>(total_ - done) / rate : 0.0;
  std::fprintf(stderr, "%s%-8s [%s%s] %zu/%zu  %.1f %s/s  ETA %4.0f s  %s%s", tty_ ? "\r" : "", label_.c_str(),
               std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(), done, total_, rate,
               unit_.c_str(), eta, detail_.c_str(), newline ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace lightloc::cli
