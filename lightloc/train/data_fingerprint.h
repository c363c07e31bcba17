// The identity of the data a training run reads, stored in its checkpoints beside the settings:
// a checkpoint made on frames 0-15 must not resume on frames 1-16, nor on re-exported scans or
// edited poses. Per sequence: its name, frame count, first and last scan file, a hash of every
// frame's timestamp and pose, and a hash of every scan file's path, size and modification time.
#pragma once

#include "lightloc/data/sequence.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace lightloc::train {

// The fingerprint of `sequences` (a JSON array, one object per sequence); stats every scan file.
nlohmann::json dataFingerprint(const std::vector<data::Sequence>& sequences);

// "" when `stored` and `current` name the same data; otherwise a sentence saying what changed
// (a sequence added, removed or renamed, its frames, first/last scan, poses or scan files).
std::string describeDataChange(const nlohmann::json& stored, const nlohmann::json& current);

}  // namespace lightloc::train
