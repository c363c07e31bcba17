// Device search of the scene memory: GEMM scores, then a segment max per class (see the header).
#include "lightloc/model/memory_search.h"

#include "ops/gemm.h"
#include "ops/segment_pool.h"
#include "runtime/error.h"

#include <limits>

namespace lightloc::model {

MemorySearch::MemorySearch(rt::Context& context, const SceneMemory& memory, uint64_t group_rows)
    : context_(&context),
      channels_(memory.channels()),
      dims_(memory.dims()),
      projection_(memory.projection()),
      classes_(memory.classes()) {
  if (group_rows == 0) throw Error("memory search: group_rows must be positive");
  const Eigen::MatrixXf& d = memory.descriptors();
  const uint64_t width = dims_ + 1;
  uint32_t c = 0;
  while (c < classes_) {
    Group g;
    g.first_class = c;
    g.first_row = memory.classOffset(c);
    // Whole classes until the group would pass group_rows (a larger class is a group of its own).
    uint32_t end = c + 1;
    while (end < classes_ && memory.classOffset(end + 1) - g.first_row <= group_rows) ++end;
    g.classes = end - c;
    const uint64_t rows = memory.classOffset(end) - g.first_row;
    std::vector<int32_t> offsets;
    for (uint32_t k = c; k <= end; ++k) offsets.push_back(static_cast<int32_t>(memory.classOffset(k) - g.first_row));
    if (rows > 0) {
      std::vector<float> augmented(rows * width);
      for (uint64_t r = 0; r < rows; ++r) {
        const auto column = d.col(static_cast<Eigen::Index>(g.first_row + r));
        for (uint64_t k = 0; k < dims_; ++k) augmented[r * width + k] = column(static_cast<Eigen::Index>(k));
        augmented[r * width + dims_] = -0.5f * column.squaredNorm();
      }
      g.memory = ops::Tensor::fromHost(context, "memory_search.memory", rows, width, augmented);
    }
    g.offsets = ops::Tensor(context, "memory_search.offsets", 1, offsets.size(), ops::DType::I32);
    g.offsets.uploadInts(offsets);
    groups_.push_back(std::move(g));
    c = end;
  }
}

MemoryMatches MemorySearch::match(rt::Stream& stream, std::span<const float> queries, uint64_t rows) const {
  if (queries.size() != rows * channels_) {
    throw Error("memory search: " + std::to_string(queries.size()) + " query values for " + std::to_string(rows) +
                " rows of " + std::to_string(channels_) + " channels");
  }
  MemoryMatches m;
  m.classes = classes_;
  m.queries = rows;
  m.rows.assign(classes_ * rows, -1);
  m.scores.assign(classes_ * rows, -std::numeric_limits<float>::infinity());
  if (rows == 0) return m;
  // Queries go up transposed, (dims + 1) x rows: the NN kernel is the fast one on CPU devices
  // (measured on lavapipe: 11 GFLOP/s NT against about twice that NN at these shapes).
  const uint64_t width = dims_ + 1;
  std::vector<float> augmented(width * rows);
  if (projection_.size() > 0) {
    const Eigen::Map<const Eigen::MatrixXf> q(queries.data(), static_cast<Eigen::Index>(channels_),
                                              static_cast<Eigen::Index>(rows));
    const Eigen::MatrixXf projected = projection_.transpose() * q;  // dims x rows
    for (uint64_t k = 0; k < dims_; ++k)
      for (uint64_t r = 0; r < rows; ++r) augmented[k * rows + r] = projected(Eigen::Index(k), Eigen::Index(r));
  } else {
    for (uint64_t k = 0; k < dims_; ++k)
      for (uint64_t r = 0; r < rows; ++r) augmented[k * rows + r] = queries[r * channels_ + k];
  }
  for (uint64_t r = 0; r < rows; ++r) augmented[dims_ * rows + r] = 1.0f;
  const ops::Tensor query = ops::Tensor::fromHost(*context_, "memory_search.queries", width, rows, augmented);
  for (const Group& g : groups_) {
    if (!g.memory.defined()) continue;  // only empty classes: their -1 / -inf stay
    ops::Tensor scores(*context_, "memory_search.scores", g.memory.rows(), rows);
    ops::Tensor best(*context_, "memory_search.best", g.classes, rows);
    ops::Tensor argmax(*context_, "memory_search.argmax", g.classes, rows, ops::DType::I32);
    ops::gemm(stream, ops::Transpose::NN, g.memory, query, scores);
    ops::segmentPool(stream, ops::SegmentReduce::Max, scores, g.offsets, best, &argmax);
    stream.submitAndWait();
    const std::vector<float> b = best.download();
    const std::vector<int32_t> a = argmax.downloadInts();
    for (uint32_t k = 0; k < g.classes; ++k) {
      for (uint64_t q = 0; q < rows; ++q) {
        const int32_t row = a[k * rows + q];
        if (row < 0) continue;  // an empty class
        const uint64_t at = (g.first_class + k) * rows + q;
        m.rows[at] = static_cast<int32_t>(g.first_row) + row;
        m.scores[at] = b[k * rows + q];
      }
    }
  }
  return m;
}

std::vector<float> matchedCoordinates(const SceneMemory& memory, const MemoryMatches& matches, uint32_t c) {
  if (c >= matches.classes) throw Error("memory search: class " + std::to_string(c) + " of " + std::to_string(matches.classes));
  std::vector<float> out(3 * matches.queries, std::numeric_limits<float>::quiet_NaN());
  for (uint64_t q = 0; q < matches.queries; ++q) {
    const int32_t row = matches.rows[c * matches.queries + q];
    if (row < 0) continue;
    const Eigen::Vector3f p = memory.coordinate(static_cast<uint64_t>(row));
    for (int k = 0; k < 3; ++k) out[3 * q + static_cast<uint64_t>(k)] = p(k);
  }
  return out;
}

std::vector<double> classMatchScores(const MemoryMatches& matches) {
  std::vector<double> out(matches.classes, -std::numeric_limits<double>::infinity());
  if (matches.queries == 0) return out;
  for (uint32_t c = 0; c < matches.classes; ++c) {
    double sum = 0.0;
    for (uint64_t q = 0; q < matches.queries; ++q) sum += matches.scores[c * matches.queries + q];
    out[c] = sum / double(matches.queries);
  }
  return out;
}

}  // namespace lightloc::model
