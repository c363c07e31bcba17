// What LightLoc feeds its encoder, frame by frame (released-code reference 1.1, 1.6, 3.8): points
// in the LiDAR frame (optionally z-negated), their world coordinates centred on the training mean
// (computed BEFORE augmentation, so targets never move), a training-only yaw/shift augmentation of
// the LiDAR side, voxelization keeping the first point per voxel, and after the encoder the 8x8x8
// average pool of the representative points giving, per stride-8 voxel, the LiDAR-side point of the
// correspondence and its target world coordinate.
#pragma once

#include "lightloc/model/encoder.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_tensor.h"
#include "ops/tensor/tensor.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace lightloc::model {

// What the encoder is fed per stride-1 voxel (3 channels). The released encoder reads the kept
// point's LiDAR-frame xyz; a frozen RANDOM encoder turns absolute xyz into features that change
// wherever the sensor stands, so the same wall gives other descriptors from another frame
// (docs/training.md, "Is the information there?"). The other inputs are translation-invariant in
// x-y, so a cell's descriptor describes its neighbourhood's shape wherever it is seen from.
enum class EncoderInput {
  kXyz,        // "xyz": (x, y, z) in metres, as released (needed by imported released weights)
  kOccupancy,  // "occupancy": (1, 0, 0): which voxels are occupied, nothing else
  kHeight,     // "height": (1, z, 0): occupancy and the height above the sensor, metres
};

// "xyz", "occupancy", "height"; InputError naming `field` otherwise.
EncoderInput parseEncoderInput(const std::string& name, const std::string& field);
std::string encoderInputName(EncoderInput input);

// Voxelization of a frame: 0.25 m (Oxford-like data) or 0.30 m (NCLT-like data).
struct VoxelConfig {
  float voxel_size = 0.25f;
  // The released code negates z ("for z-axis up") because Oxford/NCLT LiDAR frames are z-down;
  // z-up data (KITTI, the simulator, BALM) needs no flip, hence the default.
  bool flip_z = false;
  EncoderInput input = EncoderInput::kXyz;
};

// The training augmentation of the released code (3.8): yaw with probability 0.5 uniform in
// +-10 degrees, x and y shifts each with probability 0.5 uniform in +-1 m; nothing else.
struct AugmentConfig {
  bool enabled = true;
  double yaw_deg = 10.0;
  double yaw_probability = 0.5;
  double shift_m = 1.0;
  double shift_probability = 0.5;
};

// One drawn augmentation: p <- Rz(yaw) p + (dx, dy, 0), on the LiDAR side only.
struct Augmentation {
  double yaw_rad = 0.0;
  double dx = 0.0;
  double dy = 0.0;
  Eigen::Isometry3d transform() const;
};

// Draws one augmentation from `rng` (identity when disabled).
Augmentation drawAugmentation(const AugmentConfig& config, std::mt19937_64& rng);

// A batch of frames on the host, ready to voxelize: frame after frame, LiDAR-side xyz (after the
// z flip and augmentation) and, when poses are known, the mean-centred world xyz of every point.
class FrameBatch {
 public:
  // Appends a frame's points (x, y, z, intensity; intensity ignored). `sensor_to_world` is null at
  // test time; otherwise world = (pose * p - mean) / world_scale for the un-augmented point (the
  // model's coordinate scale, 1 = metres as released). InputError naming
  // `what` for an empty frame, a non-finite point, or a batch mixing frames with and without poses.
  void add(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d* sensor_to_world,
           const Eigen::Vector3d& mean, const Augmentation& augmentation, const VoxelConfig& voxels,
           const std::string& what, double world_scale = 1.0);
  size_t frames() const { return frame_sizes_.size(); }
  uint64_t points() const { return lidar_.size() / 3; }
  bool hasWorld() const { return !world_.empty(); }
  const std::vector<float>& lidar() const { return lidar_; }
  const std::vector<float>& world() const { return world_; }
  const std::vector<uint64_t>& frameSizes() const { return frame_sizes_; }

 private:
  std::vector<float> lidar_;
  std::vector<float> world_;
  std::vector<uint64_t> frame_sizes_;
};

// A batch after the encoder. Rows are the stride-8 voxels, grouped frame after frame.
struct EncodedBatch {
  ops::sparse::SparseTensor descriptors;  // stride 8, encoder.outChannels() features
  ops::Tensor lidar_points;               // rows x 3: 8^3 mean of the representative LiDAR points
  ops::Tensor world_points;               // rows x 3: same mean of their centred world points (training)
  std::vector<uint64_t> frame_offsets;    // frames + 1 row offsets into the rows above
  std::vector<uint64_t> input_voxels;     // stride-1 voxels per frame (for logs and timings)
};

// A batch after voxelization: the stride-1 voxels, each carrying its representative (first)
// point. Split from the encoder so that callers can time the two stages apart.
struct VoxelizedBatch {
  ops::sparse::SparseTensor lidar;     // stride 1, features = representative LiDAR xyz
  ops::Tensor encoder_input;           // voxels x 3: what the encoder reads (VoxelConfig::input); empty = xyz
  ops::Tensor world;                   // voxels x 3: their centred world xyz (training; empty otherwise)
  std::vector<uint64_t> input_voxels;  // stride-1 voxels per frame
};

// Uploads and voxelizes `batch` through `manager` (fresh per batch: its caches grow) and builds
// every map of `plan` with it (Encoder::mapPlan(): then the encoder builds nothing); submits the
// stream twice, so the voxel counts are known on return. The voxel features are gathered on the
// device by commands recorded on `stream`: valid after its next submit.
VoxelizedBatch voxelizeBatch(rt::Stream& stream, ops::sparse::CoordinateManager& manager, const FrameBatch& batch,
                             const VoxelConfig& voxels, const ops::sparse::MapPlan& plan = {});

// Records the encoder and the ground-truth pooling on voxelized frames (`manager` as for
// voxelizeBatch); the features are valid after the caller submits `stream`.
EncodedBatch encodeVoxels(rt::Stream& stream, ops::sparse::CoordinateManager& manager, Encoder& encoder,
                          const VoxelizedBatch& voxelized);

// voxelizeBatch then encodeVoxels: records voxelization, the encoder and the ground-truth pooling
// for `batch` and returns the result; `manager` (fresh per batch: its caches grow) owns the maps
// and submits the stream while building them. The features are valid after the caller submits `stream`.
EncodedBatch encodeBatch(rt::Stream& stream, ops::sparse::CoordinateManager& manager, Encoder& encoder,
                         const FrameBatch& batch, const VoxelConfig& voxels);

// CPU reference of the ground truth for one frame (tests): for each stride-8 cell of the stride-1
// voxels (first point per voxel), the mean of the representative points' 6 values (lidar, world),
// in order of first occurrence of the cell. Returns rows x 6 and the cell coordinates (rows x 3).
struct GroundTruthReference {
  std::vector<double> values;  // rows x 6
  std::vector<int32_t> cells;  // rows x 3, multiples of 8
};
GroundTruthReference groundTruthReference(std::span<const float> lidar, std::span<const float> world, float voxel_size);

}  // namespace lightloc::model
