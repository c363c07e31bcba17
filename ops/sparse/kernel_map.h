// Kernel maps of MinkowskiEngine-style sparse convolutions: a dense nbr[N_out][K] int32 table
// (-1 = no neighbour) built by one hash lookup per (output row, offset) on the device.
#pragma once

#include "ops/sparse/coordinate_map.h"
#include "ops/sparse/pair_list.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

namespace lightloc::ops::sparse {

// Offset k of a kernel of `kernel_size` per axis, in units of the input tensor stride
// (MinkowskiEngine kernel_region): x = k % S, y = (k / S) % S, z = k / S^2, minus S / 2 when S
// is odd (centred), not shifted when S is even.
std::array<int32_t, 3> kernelOffset(int32_t kernel_size, int32_t k);

// A neighbour table with its rows reordered for the kernels: nbr[p] = table[order[p]], rows
// stably sorted by their neighbour mask, so that a tile of consecutive rows skips the same
// kernel offsets (the output of row p is still written to row order[p], once).
struct TiledTable {
  Tensor order;  // rows x 1 int32
  Tensor nbr;    // rows x K int32
  bool defined() const { return order.defined(); }
};

// The kernel map of a convolution from `in` to `out` and, once requested, its transpose.
struct KernelMap {
  std::shared_ptr<const CoordinateMap> in, out;
  int32_t kernel_size = 3;
  int32_t stride = 1;  // 1: out == in; 2: out = in strided by 2
  // out->rows() x K: nbr[o][k] = row of out[o] + offset_k * in->tensorStride() in `in`, or -1.
  Tensor nbr;
  // in->rows() x K for stride != 1 (built on demand by CoordinateManager::transposed): the row of
  // in[i] - offset_k * in->tensorStride() in `out`, or -1. Stride 1 uses nbr with k -> K-1-k.
  Tensor nbr_transposed;
  TiledTable tiled, tiled_transposed;  // the same tables in mask order
  PairList pairs;                      // nbr's pairs by offset (CoordinateManager::pairList)
  bool pairs_tried = false;            // pairList ran (the list stays undefined when too large)
  int32_t volume() const { return kernel_size * kernel_size * kernel_size; }
};

// Records nbr[q][k] = row of query[q] + offset_k * step in `table`'s map, or -1 (q x K int32).
Tensor buildNeighbourTable(rt::Stream& stream, const CoordinateMap& query, const CoordinateMap& table,
                           int32_t kernel_size, int32_t step, const std::string& name);

// Records masks[r] = the bits k with nbr[r][k] >= 0 (a 1 x rows int32 tensor, valid after the submit).
Tensor recordNeighbourMasks(rt::Stream& stream, const Tensor& nbr, const std::string& name);

// Mask-ordered copies are made on the host where the table reads back by memcpy (host-visible
// memory: lavapipe, integrated GPUs; measured faster there than the device permutation) or
// exceeds one storage binding, else on the device from downloaded masks.
bool tilesOnHost(const Tensor& nbr);
// Downloads `nbr` (complete: its stream submitted), sorts its rows by mask (stable, so the order is
// deterministic) and uploads the reordered table with its order.
TiledTable tileOnHost(const Tensor& nbr, const std::string& name);
// Sorts the rows of `nbr` by `masks` (downloaded from recordNeighbourMasks) on the host, uploads
// the order and records the permutation of the table on the device: valid after the next submit.
TiledTable tileByMasks(rt::Stream& stream, const Tensor& nbr, std::span<const int32_t> masks, const std::string& name);

// One kernel map tiled on its own (tileOnHost or tileByMasks after a submit).
TiledTable tileByNeighbourMask(rt::Stream& stream, const Tensor& nbr, const std::string& name);

}  // namespace lightloc::ops::sparse
