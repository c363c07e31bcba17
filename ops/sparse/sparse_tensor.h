// A sparse tensor: a coordinate map (shared, owned by the CoordinateManager that built it) and
// one feature row per coordinate (rows x channels fp32 Tensor, row i belongs to map row i).
#pragma once

#include "ops/sparse/coordinate_map.h"
#include "ops/tensor/tensor.h"

#include <memory>

namespace lightloc::ops::sparse {

struct SparseTensor {
  std::shared_ptr<const CoordinateMap> map;
  Tensor features;

  uint64_t rows() const { return map ? map->rows() : 0; }
  uint64_t channels() const { return features.cols(); }
  int32_t tensorStride() const { return map ? map->tensorStride() : 0; }
};

}  // namespace lightloc::ops::sparse
