// The sparse convolution benchmark (lightloc-bench sparse): LightLoc's encoder layers on a
// voxelized LiDAR frame, per layer ms and GFLOP/s forward and backward, and an export of the
// coordinates' kernel maps for the PyTorch CPU peer tools/sparse_conv_torch.py.
#pragma once

#include "ops/sparse/sparse_conv.h"

#include <string>

namespace lightloc::bench {

struct SparseBenchOptions {
  std::string scan;                                    // KITTI .bin (float32 x, y, z, intensity); "" = synthetic frame
  float voxel_size = 0.25f;                            // metres (LightLoc Oxford)
  double min_seconds = 0.5;                            // timing budget per layer and direction
  std::string export_path = "sparse_conv_layers.bin";  // kernel maps for the PyTorch peer; "" = none
  bool backward = true;                                // time the backward pass too
  bool maps_only = false;                              // stop after the voxelization and map-building figures
  std::string kernels = "both";  // convolution kernel families timed side by side: both, subgroup, tiled
  // Over map rows or pair lists (ops/sparse/sparse_conv.h); Auto: what the layers choose.
  ops::sparse::SparseConvAlgorithm algorithm = ops::sparse::SparseConvAlgorithm::Auto;
};

// Runs the benchmark and prints the table; returns 1 when a device result fails its spot check.
int runSparseConvBench(const SparseBenchOptions& options);

}  // namespace lightloc::bench
