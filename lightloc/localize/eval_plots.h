// The three evaluation figures of a localization run, drawn from MetricsAccumulator records.
#pragma once

#include "lightloc/localize/metrics_accumulator.h"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace lightloc::localize {

// Which per-frame error a plot shows.
enum class ErrorKind {
  kPosition,     // metres, 3-D
  kOrientation,  // degrees
};

// x-y trajectory: the ground truth as a line, the predictions as points coloured by position
// error with a colour bar, equal axis scales. Writes `path` atomically.
void writeTrajectoryPlot(const std::filesystem::path& path, const std::vector<FrameRecord>& records,
                         const std::string& title);

// Error against frame index, one line. Writes `path` atomically.
void writeErrorOverFramesPlot(const std::filesystem::path& path, const std::vector<FrameRecord>& records,
                              ErrorKind kind, const std::string& title);

// Empirical CDF of the error (share of frames with error <= x), one curve per sequence.
// Writes `path` atomically.
void writeErrorCdfPlot(const std::filesystem::path& path,
                       const std::map<std::string, std::vector<FrameRecord>>& sequences, ErrorKind kind,
                       const std::string& title);

}  // namespace lightloc::localize
