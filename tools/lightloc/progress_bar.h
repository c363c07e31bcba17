// A progress line on stderr for long CLI work: bar, count, rate and time left. On a terminal it
// redraws one line at most 10 times a second; otherwise (logs, CI) it prints a line per 10 %.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace lightloc::cli {

class ProgressBar {
 public:
  // `label` prefixes the line; `unit` names what is counted ("frames").
  ProgressBar(std::string label, size_t total, std::string unit);
  // Reports that `done` of the total are finished after `elapsed_s` seconds of work.
  void update(size_t done, double elapsed_s);
  // Same, with `detail` (e.g. "loss 0.83") appended to the line.
  void update(size_t done, double elapsed_s, const std::string& detail);

 private:
  std::string detail_;
  void print(size_t done, double elapsed_s, bool newline);

  std::string label_, unit_;
  size_t total_;
  bool tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace lightloc::cli
