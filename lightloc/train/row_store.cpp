// Chunked device row storage: appends by buffer copies, gathers through one GatherIndex per chunk.
#include "lightloc/train/row_store.h"

#include "base/error.h"
#include "runtime/context.h"

#include <algorithm>

namespace lightloc::train {

RowStore::RowStore(rt::Context& context, std::string name, uint64_t cols, uint64_t rows_per_chunk)
    : context_(context), name_(std::move(name)), cols_(cols), rows_per_chunk_(rows_per_chunk) {
  if (cols == 0) throw Error("row store '" + name_ + "': zero columns");
  const uint64_t row_bytes = (cols + 3) / 4 * 16;
  const uint64_t limit = std::max<uint64_t>(1, context.limits().max_storage_buffer_range / row_bytes);
  rows_per_chunk_ = rows_per_chunk == 0 ? limit : std::min(rows_per_chunk, limit);
}

uint64_t RowStore::append(rt::Stream& stream, const ops::Tensor& rows) {
  if (rows.cols() != cols_) {
    throw Error("row store '" + name_ + "': appending '" + rows.name() + "' with " + std::to_string(rows.cols()) +
                " columns to a store of " + std::to_string(cols_));
  }
  const uint64_t n = rows.rows();
  if (n > rows_per_chunk_) {
    throw Error("row store '" + name_ + "': " + std::to_string(n) + " rows do not fit one chunk of " +
                std::to_string(rows_per_chunk_));
  }
  if (n == 0) return rows_;
  // Skip the rest of the current chunk when the block would straddle it.
  uint64_t first = rows_;
  if (first % rows_per_chunk_ + n > rows_per_chunk_) first = (first / rows_per_chunk_ + 1) * rows_per_chunk_;
  const uint32_t chunk = chunkOf(first);
  while (chunks_.size() <= chunk) {
    chunks_.emplace_back(context_, name_ + ".chunk" + std::to_string(chunks_.size()), rows_per_chunk_, cols_);
  }
  stream.copy(rows.rowView(0, n), chunks_[chunk].rowView(first % rows_per_chunk_, n));
  rows_ = first + n;
  return first;
}

RowGather RowStore::plan(std::span<const uint64_t> rows) const {
  RowGather g;
  g.rows = rows.size();
  size_t begin = 0;
  while (begin < rows.size()) {
    const uint32_t chunk = chunkOf(rows[begin]);
    size_t end = begin;
    std::vector<int32_t> local;
    while (end < rows.size() && chunkOf(rows[end]) == chunk) {
      if (rows[end] >= rows_)
        throw Error("row store '" + name_ + "': row " + std::to_string(rows[end]) + " of " + std::to_string(rows_));
      local.push_back(static_cast<int32_t>(rows[end] % rows_per_chunk_));
      ++end;
    }
    if (end < rows.size() && chunkOf(rows[end]) < chunk) {
      throw Error("row store '" + name_ + "': gathered rows must be ordered by chunk");
    }
    RowGather::Part part;
    part.chunk = chunk;
    part.first_out = begin;
    part.index = std::make_shared<ops::GatherIndex>(
        ops::GatherIndex::build(context_, name_ + ".gather", local, rows_per_chunk_));
    g.parts.push_back(std::move(part));
    begin = end;
  }
  return g;
}

void RowStore::gather(rt::Stream& stream, const RowGather& plan, ops::Tensor& out) const {
  if (out.rows() != plan.rows || out.cols() != cols_) {
    throw Error("row store '" + name_ + "': gather output '" + out.name() + "' has the wrong shape");
  }
  for (const RowGather::Part& part : plan.parts) {
    ops::Tensor slice = out.rowSlice(part.first_out, part.index->size());
    ops::gatherRows(stream, chunks_.at(part.chunk), *part.index, slice);
  }
}

std::vector<float> RowStore::download() const {
  std::vector<float> out;
  out.reserve(rows_ * cols_);
  for (size_t c = 0; c < chunks_.size(); ++c) {
    const uint64_t first = c * rows_per_chunk_;
    const uint64_t count = std::min(rows_per_chunk_, rows_ - first);
    const std::vector<float> all = chunks_[c].download();
    out.insert(out.end(), all.begin(), all.begin() + static_cast<std::ptrdiff_t>(count * cols_));
  }
  return out;
}

}  // namespace lightloc::train
