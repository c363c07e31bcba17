// Pooling and lookups on sparse tensors (MinkowskiEngine semantics): average pooling with
// kernel == stride (LightLoc's ground-truth construction), global average / max pooling per
// batch element, and features at the coordinates of another map. All deterministic.
#pragma once

#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_tensor.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <string>

namespace lightloc::ops::sparse {

// Average pooling with kernel = stride = `factor` (>= 2): output map = strided(in, factor) (built
// and cached by `manager`, which submits on first use); each output row is the mean of the input
// rows in its cell [o, o + factor * s_in) per axis (one vote per occupied input cell).
SparseTensor averagePool(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in, int32_t factor);

enum class GlobalPoolMode { Average, Max };

// batches x C: the mean (or max) of each batch element's rows; empty elements give zeros. Needs
// rows grouped by batch (the builders keep that order); throws Error otherwise.
Tensor globalPool(rt::Stream& stream, const SparseTensor& in, GlobalPoolMode mode);

// query.rows() x C: row q holds the features of `source` at query's coordinate q, zeros where
// source has no such coordinate (MinkowskiEngine features_at_coordinates).
Tensor featuresAtCoordinates(rt::Stream& stream, const SparseTensor& source, const CoordinateMap& query);

// index.rows() x source.cols(): row r holds source row index[r] (index: rows x 1 int32), zeros
// where the index is negative or beyond the source.
Tensor gatherRowsAt(rt::Stream& stream, const Tensor& source, const Tensor& index, const std::string& name);

// query.rows() x 1 int32: the row of each query coordinate in `table`, or -1.
Tensor rowsAtCoordinates(rt::Stream& stream, const CoordinateMap& table, const CoordinateMap& query);

}  // namespace lightloc::ops::sparse
