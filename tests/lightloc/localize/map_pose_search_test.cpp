// The map search: a pose turned by 180 deg and 12 m off, which ICP alone cannot pull back, is
// found again within centimetres; out of its radius it is not (so the test can fail); empty input
// gives no pose; results repeat exactly; bad options are refused.
#include "lightloc/localize/map_pose_search.h"

#include "base/error.h"
#include "lightloc/model/scene_map.h"
#include "tests/lightloc/localize/structured_scene.h"

#include <gtest/gtest.h>

#include <vector>

namespace lightloc::localize {
namespace {

using namespace testing_scene;

class MapPoseSearchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = structuredScene(0.1);
    map_ = mapOf(scene_);
    refiner_ = std::make_unique<PoseRefiner>(map_.points(), RefineOptions{});
    const std::vector<float> xyz = scanOf(aboveGround(scene_), truth_, 30.0);
    scan_ = PoseRefiner::thin(xyz, xyz.size() / 3, 0.5, 5000);
  }
  Eigen::Matrix3Xd scene_;
  model::SceneMap map_;
  std::unique_ptr<PoseRefiner> refiner_;
  const Eigen::Isometry3d truth_ = pose(3.0, -2.0, 1.5, 30.0);
  Eigen::Matrix3Xd scan_;
  // Turned about a point 6 m from the sensor: 12 m off and the heading reversed.
  const Eigen::Isometry3d turned_ = pose(9.0, -2.0, 0.0, 180.0) * pose(-9.0, 2.0, 0.0, 0.0) * truth_;
};

TEST_F(MapPoseSearchTest, FindsAPoseTurnedByHalfATurnAndTwelveMetresOff) {
  ASSERT_GT((turned_.translation() - truth_.translation()).norm(), 11.0);
  ASSERT_GT(angleDeg(turned_, truth_), 170.0);
  ASSERT_LT(refiner_->refine(scan_, turned_).fitness, 0.6);  // ICP alone does not recover it

  const MapPoseSearch search(map_.points(), *refiner_, MapSearchOptions{});
  const std::vector<Eigen::Isometry3d> hypotheses = {turned_, pose(500.0, 500.0, 40.0, 0.0)};
  const MapSearchResult found = search.search(scan_, hypotheses);
  EXPECT_TRUE(found.refined.accepted);
  EXPECT_GT(found.refined.fitness, 0.9);
  EXPECT_LT((found.refined.pose.translation() - truth_.translation()).norm(), 0.1);
  EXPECT_LT(angleDeg(found.refined.pose, truth_), 0.5);
  // The far hypothesis (40 m higher) adds no candidates: one disc of radius 25 m at 1 m, 72 headings.
  EXPECT_GT(found.candidates_scored, 1900u * 72u);
  EXPECT_LT(found.candidates_scored, 2000u * 72u);
  EXPECT_EQ(found.poses_refined, MapSearchOptions{}.refine_top);
  EXPECT_GT(found.best_score, 0.8);

  // Exactly the same again.
  const MapSearchResult again = search.search(scan_, hypotheses);
  EXPECT_TRUE(again.refined.pose.isApprox(found.refined.pose, 0.0));
  EXPECT_EQ(again.refined.fitness, found.refined.fitness);
}

TEST_F(MapPoseSearchTest, DoesNotFindATruthBeyondItsRadius) {
  MapSearchOptions options;
  options.radius_m = 4.0;
  const MapPoseSearch search(map_.points(), *refiner_, options);
  const std::vector<Eigen::Isometry3d> hypotheses = {turned_};
  const MapSearchResult found = search.search(scan_, hypotheses);
  const bool right = found.refined.accepted && (found.refined.pose.translation() - truth_.translation()).norm() < 1.0;
  EXPECT_FALSE(right) << found.refined.pose.translation().transpose();
}

TEST_F(MapPoseSearchTest, EmptyInputGivesNoPose) {
  const MapPoseSearch search(map_.points(), *refiner_, MapSearchOptions{});
  const MapSearchResult none = search.search(scan_, {});
  EXPECT_FALSE(none.refined.accepted);
  EXPECT_EQ(none.candidates_scored, 0u);
  const std::vector<Eigen::Isometry3d> hypotheses = {turned_};
  EXPECT_FALSE(search.search(scan_.leftCols(2), hypotheses).refined.accepted);
  const MapPoseSearch empty_map(Eigen::Matrix3Xf(3, 0), *refiner_, MapSearchOptions{});
  EXPECT_EQ(empty_map.search(scan_, hypotheses).candidates_scored, 0u);
}

TEST(MapPoseSearch, RefusesBadOptionsAndMaps) {
  const Eigen::Matrix3Xf map = Eigen::Matrix3Xf::Random(3, 10);
  const PoseRefiner refiner(map, RefineOptions{});
  auto refused = [&](auto change) {
    MapSearchOptions o;
    change(o);
    EXPECT_THROW(MapPoseSearch(map, refiner, o), InputError);
  };
  refused([](MapSearchOptions& o) { o.radius_m = 0.0; });
  refused([](MapSearchOptions& o) { o.step_m = -1.0; });
  refused([](MapSearchOptions& o) { o.yaw_step_deg = 0.0; });
  refused([](MapSearchOptions& o) { o.yaw_step_deg = 400.0; });
  refused([](MapSearchOptions& o) { o.cell_m = 0.0; });
  refused([](MapSearchOptions& o) { o.score_points = 2; });
  refused([](MapSearchOptions& o) { o.refine_top = 0; });
  refused([](MapSearchOptions& o) { o.radius_m = 5000.0; });  // occupancy grid beyond max_cells
  refused([](MapSearchOptions& o) { o.step_m = 0.001; });     // too many candidates
  Eigen::Matrix3Xf nan = map;
  nan(1, 4) = std::nanf("");
  EXPECT_THROW(MapPoseSearch(nan, refiner, MapSearchOptions{}), InputError);
}

}  // namespace
}  // namespace lightloc::localize
