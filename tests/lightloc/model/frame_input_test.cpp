// Frame preprocessing: ground-truth 8^3 pooling against a CPU reference (per frame, in a batch),
// mean centring and the coordinate scale, z flip, augmentation draws, and refused input.
#include "lightloc/model/frame_input.h"

#include "base/error.h"
#include "runtime/stream.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

namespace lightloc::model {
namespace {

using test::GpuTest;

// A scan of `n` points in a 30 x 30 x 6 m box (many points share voxels and cells).
std::vector<Eigen::Vector4f> randomScan(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> xy(-15.0f, 15.0f), z(-3.0f, 3.0f);
  std::vector<Eigen::Vector4f> points(n);
  for (auto& p : points) p = Eigen::Vector4f(xy(rng), xy(rng), z(rng), 0.5f);
  return points;
}

Eigen::Isometry3d pose(double yaw, const Eigen::Vector3d& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = t;
  return p;
}

EncoderConfig tinyEncoder() {
  EncoderConfig c;
  c.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
  return c;
}

class FrameInputTest : public GpuTest {};

TEST_F(FrameInputTest, GroundTruthMatchesTheCpuPoolingPerFrame) {
  Encoder encoder(context(), tinyEncoder());
  VoxelConfig voxels;
  const Eigen::Vector3d mean(1000.0, -2000.0, 30.0);
  FrameBatch batch;
  std::vector<std::vector<Eigen::Vector4f>> scans = {randomScan(3001, 1), randomScan(1, 2), randomScan(777, 3)};
  std::vector<Eigen::Isometry3d> poses = {pose(0.3, {1010, -1990, 31}), pose(-1.0, {990, -2005, 29}),
                                          pose(2.0, {1000, -2000, 30})};
  for (size_t f = 0; f < scans.size(); ++f) batch.add(scans[f], &poses[f], mean, {}, voxels, "scan");
  rt::Stream s = stream();
  ops::sparse::CoordinateManager manager(context());
  const EncodedBatch out = encodeBatch(s, manager, encoder, batch, voxels);
  s.submitAndWait();
  ASSERT_EQ(out.frame_offsets.size(), 4u);
  const std::vector<float> lidar = out.lidar_points.download(), world = out.world_points.download();
  const std::vector<int32_t> coords = out.descriptors.map->hostCoordinates();
  uint64_t first_point = 0;
  for (size_t f = 0; f < scans.size(); ++f) {
    const auto n = static_cast<std::ptrdiff_t>(3 * scans[f].size());
    const std::span<const float> l(batch.lidar().data() + 3 * first_point, n);
    const std::span<const float> w(batch.world().data() + 3 * first_point, n);
    first_point += scans[f].size();
    const GroundTruthReference ref = groundTruthReference(l, w, voxels.voxel_size);
    const uint64_t lo = out.frame_offsets[f], hi = out.frame_offsets[f + 1];
    ASSERT_EQ(hi - lo, ref.cells.size() / 3) << "frame " << f;
    std::map<std::tuple<int, int, int>, size_t> ref_row;
    for (size_t r = 0; r < ref.cells.size() / 3; ++r)
      ref_row[{ref.cells[3 * r], ref.cells[3 * r + 1], ref.cells[3 * r + 2]}] = r;
    for (uint64_t row = lo; row < hi; ++row) {
      ASSERT_EQ(coords[4 * row], static_cast<int32_t>(f));
      const auto it = ref_row.find({coords[4 * row + 1], coords[4 * row + 2], coords[4 * row + 3]});
      ASSERT_NE(it, ref_row.end()) << "encoder cell missing from the reference";
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(lidar[3 * row + k], ref.values[6 * it->second + k], 1e-4);
        EXPECT_NEAR(world[3 * row + k], ref.values[6 * it->second + 3 + k], 1e-3);
      }
    }
  }
}

// The target is the pose applied to the z-flipped, un-augmented point (released w = R p_flipped + t):
// with the flip the (LiDAR, world) pairs must still be related by a rotation (det +1), which the
// unflipped target (a reflection) is not.
TEST_F(FrameInputTest, WorldPointsAreCentredScaledFlippedAndIgnoreAugmentation) {
  const std::vector<Eigen::Vector4f> scan = {{1, 2, 3, 0}, {-4, 5, -6, 0}, {7, -1, 2, 0}, {0.5, 3, -1, 0}};
  const Eigen::Isometry3d p = pose(0.5, {100, 200, 10});
  const Eigen::Vector3d mean(90, 190, 5);
  Augmentation aug;
  aug.yaw_rad = 0.1;
  aug.dx = 0.7;
  for (const bool flip : {false, true}) {
    VoxelConfig voxels;
    voxels.flip_z = flip;
    FrameBatch batch;
    batch.add(scan, &p, mean, aug, voxels, "scan", 4.0);
    FrameBatch plain;  // no augmentation: LiDAR side and target must be related by exactly `p`
    plain.add(scan, &p, mean, {}, voxels, "scan", 4.0);
    for (size_t i = 0; i < scan.size(); ++i) {
      Eigen::Vector3d q = scan[i].head<3>().cast<double>();
      if (flip) q.z() = -q.z();
      const Eigen::Vector3d w = (p * q - mean) / 4.0;
      const Eigen::Vector3d augmented = aug.transform() * q;
      Eigen::Vector3d unaugmented;
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(batch.world()[3 * i + k], w[k], 1e-5) << "flip " << flip;
        EXPECT_NEAR(batch.lidar()[3 * i + k], augmented[k], 1e-5) << "flip " << flip;
        unaugmented[k] = plain.lidar()[3 * i + k];
      }
      const Eigen::Vector3d target(plain.world()[3 * i], plain.world()[3 * i + 1], plain.world()[3 * i + 2]);
      EXPECT_LT(((p * unaugmented - mean) / 4.0 - target).norm(), 1e-5) << "flip " << flip << " point " << i;
    }
  }
}

TEST_F(FrameInputTest, AugmentationFollowsTheReleasedDistribution) {
  AugmentConfig config;
  std::mt19937_64 rng(5);
  int rotated = 0, shifted_x = 0;
  constexpr int kDraws = 4000;
  for (int i = 0; i < kDraws; ++i) {
    const Augmentation a = drawAugmentation(config, rng);
    EXPECT_LE(std::abs(a.yaw_rad), 10.0 * M_PI / 180.0 + 1e-12);
    EXPECT_LE(std::abs(a.dx), 1.0);
    EXPECT_LE(std::abs(a.dy), 1.0);
    rotated += a.yaw_rad != 0.0;
    shifted_x += a.dx != 0.0;
  }
  EXPECT_NEAR(rotated / double(kDraws), 0.5, 0.05);
  EXPECT_NEAR(shifted_x / double(kDraws), 0.5, 0.05);
  std::mt19937_64 a(9), b(9);
  EXPECT_EQ(drawAugmentation(config, a).yaw_rad, drawAugmentation(config, b).yaw_rad);
  config.enabled = false;
  const Augmentation none = drawAugmentation(config, rng);
  EXPECT_EQ(none.yaw_rad, 0.0);
  EXPECT_EQ(none.dx, 0.0);
}

TEST_F(FrameInputTest, RefusesEmptyScansNaNPointsAndMixedBatches) {
  FrameBatch batch;
  const Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  EXPECT_THROW(batch.add({}, &p, Eigen::Vector3d::Zero(), {}, {}, "empty.bin"), InputError);
  std::vector<Eigen::Vector4f> bad = {{1, 2, 3, 0}, {NAN, 0, 0, 0}};
  try {
    batch.add(bad, &p, Eigen::Vector3d::Zero(), {}, {}, "bad.bin");
    FAIL() << "a NaN point was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.bin: point 1"), std::string::npos) << e.what();
  }
  FrameBatch mixed;
  mixed.add(randomScan(10, 1), &p, Eigen::Vector3d::Zero(), {}, {}, "a");
  EXPECT_THROW(mixed.add(randomScan(10, 2), nullptr, Eigen::Vector3d::Zero(), {}, {}, "b"), InputError);
}

}  // namespace
}  // namespace lightloc::model

namespace lightloc::model {
namespace {

// The descriptors of the cells of a scan, keyed by cell coordinates relative to `shift_cells`.
std::map<std::tuple<int, int, int>, std::vector<float>> descriptorsByCell(rt::Context& context, Encoder& encoder,
                                                                          const std::vector<Eigen::Vector4f>& scan,
                                                                          const VoxelConfig& voxels,
                                                                          const Eigen::Vector3i& shift_cells) {
  rt::Stream stream(context);
  ops::sparse::CoordinateManager manager(context);
  FrameBatch batch;
  batch.add(scan, nullptr, Eigen::Vector3d::Zero(), {}, voxels, "scan");
  const EncodedBatch encoded = encodeBatch(stream, manager, encoder, batch, voxels);
  stream.submitAndWait();
  const std::vector<int32_t> coords = encoded.descriptors.map->coordinates().downloadInts();
  const std::vector<float> features = encoded.descriptors.features.download();
  const uint64_t c = encoder.outChannels();
  std::map<std::tuple<int, int, int>, std::vector<float>> out;
  for (uint64_t r = 0; r < encoded.descriptors.rows(); ++r) {
    out[{coords[4 * r + 1] - 8 * shift_cells.x(), coords[4 * r + 2] - 8 * shift_cells.y(),
         coords[4 * r + 3] - 8 * shift_cells.z()}] = {features.begin() + long(r * c),
                                                      features.begin() + long((r + 1) * c)};
  }
  return out;
}

// Occupancy and height inputs make a cell's descriptor independent of where the scan lies in x-y
// (a shift by whole cells gives the same descriptors); the released xyz input does not.
TEST_F(FrameInputTest, OccupancyAndHeightInputsAreTranslationInvariantInXY) {
  EncoderConfig config = tinyEncoder();
  config.init = EncoderInit::kHeNormal;
  config.seed = 4;
  Encoder encoder(context(), config);
  const std::vector<Eigen::Vector4f> scan = randomScan(3000, 12);
  std::vector<Eigen::Vector4f> shifted = scan;
  const Eigen::Vector3i cells(2, -3, 0);  // 2 m cells at 0.25 m voxels
  for (auto& p : shifted) p.head<3>() += 2.0f * cells.cast<float>();
  for (const EncoderInput input : {EncoderInput::kXyz, EncoderInput::kOccupancy, EncoderInput::kHeight}) {
    VoxelConfig voxels;
    voxels.input = input;
    const auto a = descriptorsByCell(context(), encoder, scan, voxels, Eigen::Vector3i::Zero());
    const auto b = descriptorsByCell(context(), encoder, shifted, voxels, cells);
    ASSERT_EQ(a.size(), b.size());
    double largest = 0.0, difference = 0.0;
    for (const auto& [cell, d] : a) {
      const auto it = b.find(cell);
      ASSERT_NE(it, b.end());
      for (size_t k = 0; k < d.size(); ++k) {
        largest = std::max(largest, double(std::abs(d[k])));
        difference = std::max(difference, double(std::abs(d[k] - it->second[k])));
      }
    }
    SCOPED_TRACE(encoderInputName(input));
    ASSERT_GT(largest, 0.0);
    if (input == EncoderInput::kXyz) {
      EXPECT_GT(difference, 0.05 * largest);
    } else {
      EXPECT_LT(difference, 1e-4 * largest);
    }
  }
  EXPECT_EQ(parseEncoderInput("height", "--encoder-input"), EncoderInput::kHeight);
  EXPECT_THROW(parseEncoderInput("rgb", "--encoder-input"), InputError);
}

}  // namespace
}  // namespace lightloc::model
