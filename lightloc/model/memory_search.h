// The scene memory searched on the device, every class at once. The memory is stored augmented,
// [s, -|s|^2 / 2], and the queries as [q, 1], so one GEMM scores every (stored, query) pair with
// s.q - |s|^2/2 = (|q|^2 - |q - s|^2) / 2: the nearest stored row of a class is its highest score,
// which one segment max per class picks (segments = the memory's classes). Classes are searched in
// groups of whole classes of about `group_rows` rows, which bounds the score matrix to
// group_rows x queries floats. On a GPU this is the fast path; on lavapipe it is the JIT-vectorised
// one (measured against the host SceneMemory::lookup in the README's bench figures).
#pragma once

#include "lightloc/model/scene_memory.h"
#include "ops/tensor.h"
#include "runtime/stream.h"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

namespace lightloc::model {

// Per class and query: the nearest stored row of that class and its score.
struct MemoryMatches {
  uint32_t classes = 0;
  uint64_t queries = 0;
  std::vector<int32_t> rows;  // classes x queries: stored row (memory order), -1 for an empty class
  std::vector<float> scores;  // classes x queries: s.q - |s|^2/2 of that row (-inf for an empty class)
};

class MemorySearch {
 public:
  // Uploads `memory` (which the caller may drop afterwards) to `context`'s device.
  explicit MemorySearch(rt::Context& context, const SceneMemory& memory, uint64_t group_rows = 32768);

  // Records and runs (synchronously, on `stream`) the search of `rows` query descriptors
  // (rows x the encoder's channels, row-major; projected here as the memory is) against every
  // class. Error for a channel mismatch.
  MemoryMatches match(rt::Stream& stream, std::span<const float> queries, uint64_t rows) const;

  uint32_t classes() const { return classes_; }

 private:
  struct Group {
    uint32_t first_class = 0, classes = 0;
    uint64_t first_row = 0;
    ops::Tensor memory;   // rows x (channels + 1), augmented
    ops::Tensor offsets;  // I32 1 x (classes + 1), relative to first_row
  };
  rt::Context* context_ = nullptr;
  uint64_t channels_ = 0;  // of the queries (the encoder's)
  uint64_t dims_ = 0;      // of the stored rows
  Eigen::MatrixXf projection_;  // SceneMemory::projection()
  uint32_t classes_ = 0;
  std::vector<Group> groups_;
};

// The world coordinates (queries x 3, mean-centred metres) of class `c`'s matches.
std::vector<float> matchedCoordinates(const SceneMemory& memory, const MemoryMatches& matches, uint32_t c);

// Per class, the mean over queries of its best score: how well that class's memory explains the
// scan's descriptors as a whole (higher is better; -inf for an empty class).
std::vector<double> classMatchScores(const MemoryMatches& matches);

}  // namespace lightloc::model
