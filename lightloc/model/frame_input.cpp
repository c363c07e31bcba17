// Frame preprocessing and ground truth: host-side point transforms, device voxelization, encoder,
// and the 8^3 average pooling of the representative points.
#include "lightloc/model/frame_input.h"

#include "base/error.h"
#include "ops/sparse/sparse_pooling.h"

#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <tuple>

namespace lightloc::model {

EncoderInput parseEncoderInput(const std::string& name, const std::string& field) {
  if (name == "xyz") return EncoderInput::kXyz;
  if (name == "occupancy") return EncoderInput::kOccupancy;
  if (name == "height") return EncoderInput::kHeight;
  throw InputError(field + ": '" + name + "' is not an encoder input (xyz, occupancy, height)");
}

std::string encoderInputName(EncoderInput input) {
  switch (input) {
    case EncoderInput::kXyz: return "xyz";
    case EncoderInput::kOccupancy: return "occupancy";
    case EncoderInput::kHeight: return "height";
  }
  return "xyz";
}

Eigen::Isometry3d Augmentation::transform() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(dx, dy, 0.0);
  return t;
}

Augmentation drawAugmentation(const AugmentConfig& config, std::mt19937_64& rng) {
  Augmentation a;
  if (!config.enabled) return a;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // Always draw every number so that one frame's draw never shifts the next frame's.
  const double yaw_gate = unit(rng), yaw = unit(rng);
  const double x_gate = unit(rng), x = unit(rng);
  const double y_gate = unit(rng), y = unit(rng);
  constexpr double kPi = 3.14159265358979323846;
  if (yaw_gate < config.yaw_probability) a.yaw_rad = (2.0 * yaw - 1.0) * config.yaw_deg * kPi / 180.0;
  if (x_gate < config.shift_probability) a.dx = (2.0 * x - 1.0) * config.shift_m;
  if (y_gate < config.shift_probability) a.dy = (2.0 * y - 1.0) * config.shift_m;
  return a;
}

void FrameBatch::add(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d* sensor_to_world,
                     const Eigen::Vector3d& mean, const Augmentation& augmentation, const VoxelConfig& voxels,
                     const std::string& what, double world_scale) {
  if (points.empty()) throw InputError(what + ": the scan has no point");
  const bool with_world = sensor_to_world != nullptr;
  if (!frame_sizes_.empty() && with_world != hasWorld()) {
    throw InputError(what + ": a batch cannot mix frames with and without a pose");
  }
  const Eigen::Isometry3d aug = augmentation.transform();
  lidar_.reserve(lidar_.size() + 3 * points.size());
  if (with_world) world_.reserve(world_.size() + 3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector3d p = points[i].head<3>().cast<double>();
    if (!p.allFinite()) throw InputError(what + ": point " + std::to_string(i) + " is not finite");
    if (voxels.flip_z) p.z() = -p.z();
    // The target is the pose applied to the FLIPPED point, as released (w = R p_flipped + t,
    // reference 3.4): the (LiDAR, world) pairs are then related by the dataset's own pose, which
    // the solver recovers. Unflipped targets would differ by a reflection that no rotation fits.
    if (with_world) {
      const Eigen::Vector3d w = ((*sensor_to_world) * p - mean) / world_scale;
      for (int k = 0; k < 3; ++k) world_.push_back(static_cast<float>(w[k]));
    }
    const Eigen::Vector3d q = aug * p;
    for (int k = 0; k < 3; ++k) lidar_.push_back(static_cast<float>(q[k]));
  }
  frame_sizes_.push_back(points.size());
}

VoxelizedBatch voxelizeBatch(rt::Stream& stream, ops::sparse::CoordinateManager& manager, const FrameBatch& batch,
                             const VoxelConfig& voxels, const ops::sparse::MapPlan& plan) {
  if (batch.frames() == 0) throw Error("voxelizeBatch: the batch has no frame");
  rt::Context& context = manager.context();
  const ops::Tensor points = ops::Tensor::fromHost(context, "frame.points", batch.points(), 3, batch.lidar());
  ops::sparse::Voxelization vox = manager.prepare(stream, points, batch.frameSizes(), voxels.voxel_size, plan);
  VoxelizedBatch out;
  const std::vector<uint64_t>& in_offsets = vox.map->batchOffsets();
  for (size_t f = 0; f + 1 < in_offsets.size(); ++f) out.input_voxels.push_back(in_offsets[f + 1] - in_offsets[f]);
  // Each voxel's representative point, gathered on the device (recorded: valid after the next submit).
  out.lidar = {vox.map, ops::sparse::gatherRowsAt(stream, points, vox.point_rows, "frame.voxel_points")};
  if (voxels.input != EncoderInput::kXyz) {
    const uint64_t n = batch.points();
    std::vector<float> input(3 * n, 0.0f);
    for (uint64_t p = 0; p < n; ++p) {
      input[3 * p] = 1.0f;
      if (voxels.input == EncoderInput::kHeight) input[3 * p + 1] = batch.lidar()[3 * p + 2];
    }
    const ops::Tensor per_point = ops::Tensor::fromHost(context, "frame.point_input", n, 3, input);
    out.encoder_input = ops::sparse::gatherRowsAt(stream, per_point, vox.point_rows, "frame.encoder_input");
  }
  if (batch.hasWorld()) {
    const ops::Tensor world = ops::Tensor::fromHost(context, "frame.world", batch.points(), 3, batch.world());
    out.world = ops::sparse::gatherRowsAt(stream, world, vox.point_rows, "frame.voxel_world");
  }
  return out;
}

EncodedBatch encodeVoxels(rt::Stream& stream, ops::sparse::CoordinateManager& manager, Encoder& encoder,
                          const VoxelizedBatch& voxelized) {
  const ops::sparse::SparseTensor& input = voxelized.lidar;
  const size_t frames = voxelized.input_voxels.size();
  EncodedBatch out;
  out.input_voxels = voxelized.input_voxels;
  if (voxelized.encoder_input.rows() > 0) {
    const ops::sparse::SparseTensor fed{input.map, voxelized.encoder_input};
    out.descriptors = encoder.forward(stream, manager, fed);
  } else {
    out.descriptors = encoder.forward(stream, manager, input);
  }
  const ops::sparse::CoordinateMap& query = *out.descriptors.map;
  // The pooled map holds the same cells as the encoder's (three stride-2 floors compose to one
  // stride-8 floor) but may order them differently, hence the lookup by coordinates.
  // After prepare() the pooled map is the encoder's own (the same object): no lookup needed.
  auto onQuery = [&](const ops::sparse::SparseTensor& pooled) {
    return pooled.map.get() == &query ? pooled.features : ops::sparse::featuresAtCoordinates(stream, pooled, query);
  };
  out.lidar_points = onQuery(ops::sparse::averagePool(stream, manager, input, 8));
  if (voxelized.world.rows() > 0) {
    const ops::sparse::SparseTensor world_in{input.map, voxelized.world};
    out.world_points = onQuery(ops::sparse::averagePool(stream, manager, world_in, 8));
  }
  out.frame_offsets = query.batchOffsets();
  if (out.frame_offsets.size() != frames + 1) {
    // A frame can lose every voxel only if it had no point, which add() refuses; guard anyway.
    throw Error("encodeBatch: " + std::to_string(frames) + " frames gave " +
                std::to_string(out.frame_offsets.empty() ? 0 : out.frame_offsets.size() - 1) + " encoded frames");
  }
  return out;
}

EncodedBatch encodeBatch(rt::Stream& stream, ops::sparse::CoordinateManager& manager, Encoder& encoder,
                         const FrameBatch& batch, const VoxelConfig& voxels) {
  return encodeVoxels(stream, manager, encoder, voxelizeBatch(stream, manager, batch, voxels, encoder.mapPlan()));
}

GroundTruthReference groundTruthReference(std::span<const float> lidar, std::span<const float> world,
                                          float voxel_size) {
  using Key = std::tuple<int32_t, int32_t, int32_t>;
  std::map<Key, bool> seen_voxel;
  std::map<Key, size_t> cell_row;
  std::vector<std::array<double, 6>> sums;
  std::vector<double> counts;
  GroundTruthReference ref;
  const size_t n = lidar.size() / 3;
  for (size_t i = 0; i < n; ++i) {
    int32_t v[3];
    for (int k = 0; k < 3; ++k) v[k] = static_cast<int32_t>(std::floor(lidar[3 * i + k] / voxel_size));
    const Key voxel{v[0], v[1], v[2]};
    if (!seen_voxel.emplace(voxel, true).second) continue;  // not the voxel's first point
    int32_t c[3];
    for (int k = 0; k < 3; ++k) c[k] = static_cast<int32_t>(std::floor(v[k] / 8.0)) * 8;
    const Key cell{c[0], c[1], c[2]};
    auto [it, inserted] = cell_row.emplace(cell, sums.size());
    if (inserted) {
      sums.push_back({});
      counts.push_back(0.0);
      ref.cells.insert(ref.cells.end(), {c[0], c[1], c[2]});
    }
    for (int k = 0; k < 3; ++k) {
      sums[it->second][k] += lidar[3 * i + k];
      sums[it->second][3 + k] += world.empty() ? 0.0 : world[3 * i + k];
    }
    counts[it->second] += 1.0;
  }
  for (size_t r = 0; r < sums.size(); ++r)
    for (int k = 0; k < 6; ++k) ref.values.push_back(sums[r][k] / counts[r]);
  return ref;
}

}  // namespace lightloc::model
