// The scene-coordinate oracle through the real localizer path (voxelization, encoder cells,
// pooling, mean handling, solver) with the solvers' real 2 m thresholds: exact with and without
// the z flip for both solvers, still exact at 50 % outliers, and a per-frame-constant prediction
// is never reported as a good pose.
#include "lightloc/localize/localizer.h"

#include "base/error.h"
#include "lightloc/localize/metrics.h"
#include "lightloc/model/lightloc_model.h"
#include "tests/lightloc/localize/synthetic_scan.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace lightloc::localize {
namespace {

using test::GpuTest;
using test::syntheticScan;

class LocalizerOracleTest : public GpuTest {
 protected:
  // A small random-weight model (the oracle reads only its preprocessing settings); the class
  // centres lie within 1.5 m of each other near the test pose, so the class-centre baseline is a
  // few metres off whatever class the random classifier picks.
  std::filesystem::path saveModel(bool flip_z, float coordinate_scale = 1.0f) {
    model::EncoderConfig encoder;
    encoder.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
    encoder.seed = 3;
    model::ModelConfig config = model::ModelConfig::released(encoder, 4);
    config.voxels.flip_z = flip_z;
    config.coordinate_scale = coordinate_scale;
    model::LightLocModel model(context(), config);
    model.mean = kMean;
    model.centres = {{10, -5, 0}, {11, -5, 0}, {10, -4, 0}, {11, -4, 0}};
    const std::filesystem::path file =
        test::makeTempDir() / ("model" + std::to_string(flip_z) + "_" + std::to_string(coordinate_scale) + ".llt");
    model.save(file);
    return file;
  }

  static Eigen::Isometry3d truePose() {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        (Eigen::AngleAxisd(0.65, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    pose.translation() = kMean + Eigen::Vector3d(12.0, -7.0, 1.5);
    return pose;
  }

  inline static const Eigen::Vector3d kMean{431250.5, 5718000.25, 62.0};  // UTM-sized, as real data
};

TEST_F(LocalizerOracleTest, ExactForBothSolversWithAndWithoutTheFlip) {
  const std::vector<Eigen::Vector4f> scan = syntheticScan(21, {0.3f, -0.1f, 0.0f});
  for (const bool flip : {false, true}) {
    for (const float scale : {1.0f, 40.0f}) {
      const std::filesystem::path file = saveModel(flip, scale);
      for (const char* solver : {"sc2pcr", "ransac"}) {
        Localizer localizer(context(), file, makeLocalizerOptions(solver, 5));
        const LocalizationResult r = localizer.localizeOracle(scan, truePose(), {}, 0);
        SCOPED_TRACE(std::string(solver) + (flip ? " flip" : " no flip") + " scale " + std::to_string(scale));
        ASSERT_TRUE(r.ok()) << r.failure;
        const PoseError e = poseError(truePose(), r.sensor_to_world);
        EXPECT_LT(e.position_m, 0.01);
        EXPECT_LT(e.orientation_deg, 0.01);
        EXPECT_EQ(r.inliers, r.correspondences) << "every exact correspondence is an inlier";
        EXPECT_GT(r.correspondences, 100u);
      }
    }
  }
}

TEST_F(LocalizerOracleTest, HalfOutliersStillGiveTheTruePose) {
  const std::vector<Eigen::Vector4f> scan = syntheticScan(22, {0.0f, 0.4f, 0.0f});
  const std::filesystem::path file = saveModel(false);
  for (const char* solver : {"sc2pcr", "ransac"}) {
    Localizer localizer(context(), file, makeLocalizerOptions(solver, 5));
    OracleOptions oracle;
    oracle.outlier_fraction = 0.5;
    oracle.seed = 8;
    const LocalizationResult r = localizer.localizeOracle(scan, truePose(), oracle, 3);
    SCOPED_TRACE(solver);
    ASSERT_TRUE(r.ok()) << r.failure;
    const PoseError e = poseError(truePose(), r.sensor_to_world);
    EXPECT_LT(e.position_m, 0.1);
    EXPECT_LT(e.orientation_deg, 0.5);
    EXPECT_LT(r.inlier_ratio, 0.75) << "half the correspondences are wrong";
  }
}

// What an untrained regressor converges to (one point per frame) must come out as a failure or as
// a pose worse than the classifier's own cluster centre, never as a good pose.
TEST_F(LocalizerOracleTest, AConstantPredictionIsNeverAGoodPose) {
  const std::filesystem::path file = saveModel(false);
  for (const char* solver : {"sc2pcr", "ransac"}) {
    Localizer localizer(context(), file, makeLocalizerOptions(solver, 5));
    OracleOptions oracle;
    oracle.constant = true;
    for (uint64_t seed = 30; seed < 33; ++seed) {
      const LocalizationResult r = localizer.localizeOracle(syntheticScan(seed, {0, 0, 0}), truePose(), oracle, seed);
      const double class_centre_error = (r.class_centre - truePose().translation()).norm();
      SCOPED_TRACE(std::string(solver) + " seed " + std::to_string(seed));
      if (r.ok()) {
        EXPECT_GT(poseError(truePose(), r.sensor_to_world).position_m, class_centre_error);
      } else {
        EXPECT_FALSE(r.failure.empty());
      }
    }
  }
}

TEST_F(LocalizerOracleTest, RefusesBadOracleOptionsAndPoses) {
  Localizer localizer(context(), saveModel(false));
  const std::vector<Eigen::Vector4f> scan = syntheticScan(23, {0, 0, 0});
  OracleOptions bad;
  bad.outlier_fraction = 2.0;
  EXPECT_THROW(localizer.localizeOracle(scan, truePose(), bad, 0), InputError);
  Eigen::Isometry3d nan_pose = truePose();
  nan_pose.translation().x() = std::nan("");
  EXPECT_THROW(localizer.localizeOracle(scan, nan_pose, {}, 0), InputError);
}

}  // namespace
}  // namespace lightloc::localize
