// A growable table of feature rows on the device that may exceed one storage binding (128 MiB on
// lavapipe): rows live in chunk tensors that each fit a binding. Training keeps its feature buffers
// here (SCG: one pooled feature per augmented frame; SCR: the cached per-voxel descriptors and their
// target coordinates) and gathers random batches out of them.
#pragma once

#include "ops/gather.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lightloc::train {

// Where one gathered batch comes from: per chunk, the output rows it fills and their sources.
struct RowGather {
  struct Part {
    uint32_t chunk = 0;
    uint64_t first_out = 0;                   // first output row of this part
    std::shared_ptr<ops::GatherIndex> index;  // rows inside the chunk
  };
  std::vector<Part> parts;
  uint64_t rows = 0;
};

class RowStore {
 public:
  // An empty store of `cols`-wide rows in chunks of at most `rows_per_chunk` rows (0 = as many as
  // one binding of the device holds). `name` names the chunk tensors in errors.
  RowStore(rt::Context& context, std::string name, uint64_t cols, uint64_t rows_per_chunk = 0);

  uint64_t rows() const { return rows_; }
  uint64_t cols() const { return cols_; }
  uint64_t rowsPerChunk() const { return rows_per_chunk_; }
  size_t chunks() const { return chunks_.size(); }
  // Chunk holding global row `row`.
  uint32_t chunkOf(uint64_t row) const { return static_cast<uint32_t>(row / rows_per_chunk_); }

  // Records copying all rows of `rows` (n x cols) to the end of the store and returns the global
  // index of the first one. The n rows never straddle two chunks (a chunk is left partly empty
  // instead), so a frame's rows can be gathered from one chunk. Error when n > rowsPerChunk().
  uint64_t append(rt::Stream& stream, const ops::Tensor& rows);

  // Plans gathering global rows `rows` (each < rows()), which must be ordered by chunk
  // (non-decreasing chunkOf); output row i is rows[i]. Uploads the indices.
  RowGather plan(std::span<const uint64_t> rows) const;
  // Records out (plan.rows x cols) = the planned rows.
  void gather(rt::Stream& stream, const RowGather& plan, ops::Tensor& out) const;

  // Chunk tensor `index` (rowsPerChunk() rows; rows past rows() are zero).
  const ops::Tensor& chunk(size_t index) const { return chunks_.at(index); }
  // Downloads the whole store (rows x cols, unpadded) for checkpoints and tests.
  std::vector<float> download() const;

 private:
  rt::Context& context_;
  std::string name_;
  uint64_t cols_;
  uint64_t rows_per_chunk_;
  uint64_t rows_ = 0;
  std::vector<ops::Tensor> chunks_;
};

}  // namespace lightloc::train
