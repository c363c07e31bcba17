// The scene memory searched on the device. Each class's memory is stored augmented,
// [s, -|s|^2 / 2], and the queries as [q, 1], so one GEMM per class scores every (stored, query)
// pair with s.q - |s|^2/2 = (|q|^2 - |q - s|^2) / 2: the nearest stored row is the highest score,
// which one segment max picks. The fast path on a GPU; on lavapipe the host search
// (SceneMemory::lookup) is faster at these skinny shapes (docs/training.md, "The scene memory").
#pragma once

#include "lightloc/model/scene_memory.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

namespace lightloc::model {

// Per searched class and query: the nearest stored row of that class and its score.
struct MemoryMatches {
  uint32_t classes = 0;
  uint64_t queries = 0;
  std::vector<int32_t> rows;  // classes x queries: stored row (memory order); -1: empty or not searched
  std::vector<float> scores;  // classes x queries: s.q - |s|^2/2 of that row; -inf: empty or not searched
};

class MemorySearch {
 public:
  // Uploads `memory` (which the caller may drop afterwards) to `context`'s device.
  MemorySearch(rt::Context& context, const SceneMemory& memory);

  // Records and runs (synchronously, on `stream`) the search of `rows` query descriptors (rows x
  // the encoder's channels, row-major; projected here as the memory is) in the memories of
  // `classes`. Error for a channel mismatch or a class the memory does not have.
  MemoryMatches match(rt::Stream& stream, std::span<const float> queries, uint64_t rows,
                      std::span<const uint32_t> classes) const;

  uint32_t classes() const { return classes_; }

 private:
  rt::Context* context_ = nullptr;
  uint64_t channels_ = 0;       // of the queries (the encoder's)
  uint64_t dims_ = 0;           // of the stored rows
  Eigen::MatrixXf projection_;  // SceneMemory::projection()
  uint32_t classes_ = 0;
  std::vector<uint64_t> first_row_;    // per class: its first stored row
  std::vector<ops::Tensor> memory_;    // per class: rows x (dims + 1), augmented; undefined if empty
  std::vector<ops::Tensor> segments_;  // per class: I32 {0, rows}, the one segment of its scores
};

// The world coordinates (queries x 3, mean-centred metres) of class `c`'s matches (NaN where
// the class was not searched or is empty).
std::vector<float> matchedCoordinates(const SceneMemory& memory, const MemoryMatches& matches, uint32_t c);

}  // namespace lightloc::model
