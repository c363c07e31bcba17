// Pose refinement against a scene map: a pose half a metre and a few degrees off is pulled to
// the true one on a structured scene (ground, two walls, boxes), a pose in empty space is not
// accepted and stays as given, the scan thinning keeps one point per cell, and bad options are
// refused.
#include "lightloc/localize/pose_refinement.h"

#include "base/error.h"
#include "lightloc/model/scene_map.h"
#include "tests/lightloc/localize/structured_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace lightloc::localize {
namespace {

using namespace testing_scene;

class PoseRefinementTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = structuredScene(0.1);
    map_ = mapOf(scene_);
  }
  Eigen::Matrix3Xd scene_;
  model::SceneMap map_;
};

TEST_F(PoseRefinementTest, PullsAPoseHalfAMetreAndAFewDegreesOffOntoTheTruth) {
  const PoseRefiner refiner(map_.points(), RefineOptions{});
  const Eigen::Isometry3d truth = pose(1.0, 2.0, 1.5, 30.0);
  const std::vector<float> xyz = scanOf(scene_, truth, 25.0);
  const Eigen::Matrix3Xd scan = PoseRefiner::thin(xyz, xyz.size() / 3, 0.5, 5000);
  ASSERT_GT(scan.cols(), 1000);
  for (const Eigen::Isometry3d& offset : {pose(0.6, -0.4, 0.2, 3.0, 1.0), pose(-0.5, 0.5, -0.1, -4.0, -1.5)}) {
    const Eigen::Isometry3d initial = truth * offset;
    ASSERT_GT((initial.translation() - truth.translation()).norm(), 0.5);
    const RefinedPose r = refiner.refine(scan, initial);
    EXPECT_TRUE(r.accepted);
    EXPECT_GT(r.fitness, 0.9);
    EXPECT_LT((r.pose.translation() - truth.translation()).norm(), 0.05);
    EXPECT_LT(angleDeg(r.pose, truth), 0.3);
    EXPECT_LT(r.rmse_m, 0.15);
  }
}

TEST_F(PoseRefinementTest, APoseInEmptySpaceIsNotAcceptedAndStaysAsGiven) {
  const PoseRefiner refiner(map_.points(), RefineOptions{});
  const Eigen::Isometry3d truth = pose(1.0, 2.0, 1.5, 30.0);
  const std::vector<float> xyz = scanOf(scene_, truth, 25.0);
  const Eigen::Matrix3Xd scan = PoseRefiner::thin(xyz, xyz.size() / 3, 0.5, 5000);
  const Eigen::Isometry3d far = pose(500.0, -300.0, 40.0, 10.0);
  const RefinedPose r = refiner.refine(scan, far);
  EXPECT_FALSE(r.accepted);
  EXPECT_LT(r.fitness, 0.3);
  EXPECT_TRUE(r.pose.isApprox(far));
  // Too few points to fit: nothing happens either.
  const RefinedPose tiny = refiner.refine(scan.leftCols(2), truth);
  EXPECT_FALSE(tiny.accepted);
}

TEST_F(PoseRefinementTest, TheHypothesisCheckKeepsTheRunnerUpThatLiesOnTheMap) {
  const Eigen::Isometry3d truth = pose(1.0, 2.0, 1.5, 30.0);
  const std::vector<float> xyz = scanOf(aboveGround(scene_), truth, 25.0);
  const Eigen::Matrix3Xd scan = PoseRefiner::thin(xyz, xyz.size() / 3, 0.5, 5000);
  // The solver's pose is turned 90 degrees; the runners-up: one in empty space, one near the truth.
  const Eigen::Isometry3d turned = pose(1.0, 2.0, 1.5, 120.0);
  const std::vector<Eigen::Isometry3d> runners_up = {pose(500.0, -300.0, 40.0, 10.0),
                                                     truth * pose(0.4, -0.3, 0.1, 2.0)};
  RefineOptions options;
  options.verify_below_fitness = 0.95;
  ASSERT_LT(PoseRefiner(map_.points(), options).refine(scan, turned).fitness, 0.95);
  const VerifiedPose checked = PoseRefiner(map_.points(), options).refineBest(scan, turned, runners_up);
  EXPECT_EQ(checked.runner_up, 1);
  EXPECT_EQ(checked.poses_refined, 3u);
  EXPECT_TRUE(checked.refined.accepted);
  // Walls without a ground pin the height and tilt less tightly than the scans above.
  EXPECT_LT((checked.refined.pose.translation() - truth.translation()).norm(), 0.2);
  EXPECT_LT(angleDeg(checked.refined.pose, truth), 1.5);

  // Off, or capped before the good runner-up: the solver's pose stands.
  RefineOptions no_check;
  no_check.verify_below_fitness = 0.0;
  const VerifiedPose off = PoseRefiner(map_.points(), no_check).refineBest(scan, turned, runners_up);
  EXPECT_EQ(off.runner_up, -1);
  EXPECT_EQ(off.poses_refined, 1u);
  EXPECT_GT(angleDeg(off.refined.pose, truth), 45.0);
  options.hypotheses = 2;
  const VerifiedPose capped = PoseRefiner(map_.points(), options).refineBest(scan, turned, runners_up);
  EXPECT_EQ(capped.runner_up, -1);  // the empty-space pose is refused, not taken
  EXPECT_EQ(capped.poses_refined, 2u);

  // A first pose that lies on the map well enough ends the check.
  options = {};
  options.verify_below_fitness = 0.5;
  const VerifiedPose good = PoseRefiner(map_.points(), options).refineBest(scan, truth, runners_up);
  EXPECT_EQ(good.runner_up, -1);
  EXPECT_EQ(good.poses_refined, 1u);
  EXPECT_GT(good.refined.fitness, 0.9);
}

TEST(PoseRefiner, ThinningKeepsTheFirstPointOfEachCellThenStrides) {
  const std::vector<float> xyz = {0.1f, 0.1f, 0.1f, 0.2f, 0.2f, 0.2f, 1.1f, 0.0f, 0.0f, -0.1f, 0.0f, 0.0f};
  const Eigen::Matrix3Xd all = PoseRefiner::thin(xyz, 4, 0.5, 100);
  ASSERT_EQ(all.cols(), 3);
  EXPECT_TRUE(all.col(0).isApprox(Eigen::Vector3d(0.1, 0.1, 0.1), 1e-6));
  EXPECT_TRUE(all.col(2).isApprox(Eigen::Vector3d(-0.1, 0.0, 0.0), 1e-6));
  EXPECT_EQ(PoseRefiner::thin(xyz, 4, 0.5, 2).cols(), 2);
  EXPECT_EQ(PoseRefiner::thin(xyz, 0, 0.5, 2).cols(), 0);
  EXPECT_THROW(PoseRefiner::thin(xyz, 5, 0.5, 2), Error);
}

TEST(PoseRefiner, RefusesBadOptionsAndMaps) {
  const Eigen::Matrix3Xf map = Eigen::Matrix3Xf::Random(3, 10);
  RefineOptions o;
  o.iterations = 0;
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  o = {};
  o.end_distance_m = 2.0;  // beyond the start distance
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  o = {};
  o.min_fitness = 1.5;
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  o = {};
  o.scan_voxel_m = 0.0;
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  o = {};
  o.verify_below_fitness = -0.1;
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  o = {};
  o.hypotheses = 0;
  EXPECT_THROW(PoseRefiner(map, o), InputError);
  Eigen::Matrix3Xf nan = map;
  nan(0, 3) = std::nanf("");
  EXPECT_THROW(PoseRefiner(nan, RefineOptions{}), InputError);
}

}  // namespace
}  // namespace lightloc::localize
