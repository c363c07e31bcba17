// Device search of the scene memory: a GEMM of scores, then a segment max, per class (see the header).
#include "lightloc/model/memory_search.h"

#include "base/error.h"
#include "ops/gemm.h"
#include "ops/segment_pool.h"

#include <limits>

namespace lightloc::model {

MemorySearch::MemorySearch(rt::Context& context, const SceneMemory& memory)
    : context_(&context),
      channels_(memory.channels()),
      dims_(memory.dims()),
      projection_(memory.projection()),
      classes_(memory.classes()) {
  const Eigen::MatrixXf& d = memory.descriptors();
  const uint64_t width = dims_ + 1;
  for (uint32_t c = 0; c < classes_; ++c) {
    const uint64_t first = memory.classOffset(c), rows = memory.classOffset(c + 1) - first;
    first_row_.push_back(first);
    memory_.emplace_back();
    segments_.emplace_back();
    if (rows == 0) continue;
    std::vector<float> augmented(rows * width);
    for (uint64_t r = 0; r < rows; ++r) {
      const auto column = d.col(static_cast<Eigen::Index>(first + r));
      for (uint64_t k = 0; k < dims_; ++k) augmented[r * width + k] = column(static_cast<Eigen::Index>(k));
      augmented[r * width + dims_] = -0.5f * column.squaredNorm();
    }
    memory_.back() = ops::Tensor::fromHost(context, "memory_search.memory", rows, width, augmented);
    segments_.back() = ops::Tensor(context, "memory_search.segment", 1, 2, ops::DType::I32);
    segments_.back().uploadInts(std::vector<int32_t>{0, static_cast<int32_t>(rows)});
  }
}

MemoryMatches MemorySearch::match(rt::Stream& stream, std::span<const float> queries, uint64_t rows,
                                  std::span<const uint32_t> classes) const {
  if (queries.size() != rows * channels_) {
    throw Error("memory search: " + std::to_string(queries.size()) + " query values for " + std::to_string(rows) +
                " rows of " + std::to_string(channels_) + " channels");
  }
  for (const uint32_t c : classes) {
    if (c >= classes_) throw Error("memory search: class " + std::to_string(c) + " of " + std::to_string(classes_));
  }
  MemoryMatches m;
  m.classes = classes_;
  m.queries = rows;
  m.rows.assign(classes_ * rows, -1);
  m.scores.assign(classes_ * rows, -std::numeric_limits<float>::infinity());
  if (rows == 0) return m;
  // Queries go up transposed, (dims + 1) x rows, for the NN kernel.
  const uint64_t width = dims_ + 1;
  std::vector<float> augmented(width * rows);
  const std::vector<float> projected = projectDescriptors(projection_, channels_, queries, rows);  // rows x dims
  for (uint64_t k = 0; k < dims_; ++k)
    for (uint64_t r = 0; r < rows; ++r) augmented[k * rows + r] = projected[r * dims_ + k];
  for (uint64_t r = 0; r < rows; ++r) augmented[dims_ * rows + r] = 1.0f;
  const ops::Tensor query = ops::Tensor::fromHost(*context_, "memory_search.queries", width, rows, augmented);
  // One class at a time bounds the scratch to one class's rows x queries scores.
  for (const uint32_t c : classes) {
    if (!memory_[c].defined()) continue;  // an empty class: its -1 / -inf stay
    ops::Tensor scores(*context_, "memory_search.scores", memory_[c].rows(), rows);
    ops::Tensor best(*context_, "memory_search.best", 1, rows);
    ops::Tensor argmax(*context_, "memory_search.argmax", 1, rows, ops::DType::I32);
    ops::gemm(stream, ops::Transpose::NN, memory_[c], query, scores);
    ops::segmentPool(stream, ops::SegmentReduce::Max, scores, segments_[c], best, &argmax);
    stream.submitAndWait();
    const std::vector<float> b = best.download();
    const std::vector<int32_t> a = argmax.downloadInts();
    for (uint64_t q = 0; q < rows; ++q) {
      m.rows[c * rows + q] = static_cast<int32_t>(first_row_[c]) + a[q];
      m.scores[c * rows + q] = b[q];
    }
  }
  return m;
}

std::vector<float> matchedCoordinates(const SceneMemory& memory, const MemoryMatches& matches, uint32_t c) {
  if (c >= matches.classes)
    throw Error("memory search: class " + std::to_string(c) + " of " + std::to_string(matches.classes));
  std::vector<float> out(3 * matches.queries, std::numeric_limits<float>::quiet_NaN());
  for (uint64_t q = 0; q < matches.queries; ++q) {
    const int32_t row = matches.rows[c * matches.queries + q];
    if (row < 0) continue;
    const Eigen::Vector3f p = memory.coordinate(static_cast<uint64_t>(row));
    for (int k = 0; k < 3; ++k) out[3 * q + static_cast<uint64_t>(k)] = p(k);
  }
  return out;
}

}  // namespace lightloc::model
