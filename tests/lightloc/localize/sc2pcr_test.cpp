// SC2-PCR specifics: the correspondence cap, seed count, small inputs, refinement, config checks.
#include "lightloc/localize/sc2pcr.h"
#include "runtime/error.h"
#include "tests/lightloc/localize/correspondence_fixture.h"

#include <gtest/gtest.h>

namespace lightloc::localize {
namespace {

using test::makeCorrespondences;
using test::rotationErrorDeg;
using test::samplePose;

TEST(Sc2Pcr, DefaultsAreTheReferenceMatcherSettings) {
  const Sc2PcrConfig config;
  EXPECT_EQ(config.inlier_threshold, 2.0);
  EXPECT_EQ(config.compatibility_threshold, 2.0);
  EXPECT_EQ(config.power_iterations, 10);
  EXPECT_EQ(config.seed_ratio, 0.1);
  EXPECT_EQ(config.nms_radius, 0.1);
  EXPECT_EQ(config.max_correspondences, 2000u);
  EXPECT_EQ(config.subset, CorrespondenceSubset::kFirst);
  EXPECT_EQ(config.k1, 40);
  EXPECT_EQ(config.k2, 20);
  EXPECT_EQ(config.refinement_iterations, 0);
}

TEST(Sc2Pcr, BuildsTheGraphOnTheFirstCorrespondencesOnlyUnlessRandomIsAsked) {
  // The first 2000 columns are pure outliers, the last 1000 are clean: the reference's
  // first-2000 rule never sees an inlier, a random 2000-subset sees about 667 of them.
  const Eigen::Isometry3d pose = samplePose({5, 6, 0.5});
  const auto outliers = makeCorrespondences(2000, 1.0, 0.0, pose, 11);
  const auto inliers = makeCorrespondences(1000, 0.0, 0.02, pose, 12);
  Eigen::Matrix3Xd source(3, 3000), target(3, 3000);
  source << outliers.source, inliers.source;
  target << outliers.target, inliers.target;

  Sc2PcrConfig config;
  const PoseEstimate first = solveSc2Pcr(source, target, config);
  EXPECT_EQ(first.hypotheses, 200u);  // int(2000 * 0.1), as in the reference
  EXPECT_LT(first.inlier_ratio, 0.05);

  config.subset = CorrespondenceSubset::kRandom;
  config.seed = 7;
  const PoseEstimate random = solveSc2Pcr(source, target, config);
  ASSERT_TRUE(random.ok) << random.failure;
  EXPECT_LT(rotationErrorDeg(random.pose, pose), 1.0);
  EXPECT_LT((random.pose.translation() - pose.translation()).norm(), 0.1);
  EXPECT_GE(random.inliers, 1000u);  // counted over all 3000, not the subset
  EXPECT_EQ(random.total, 3000u);
}

TEST(Sc2Pcr, HandlesFewerCorrespondencesThanTheConsensusSize) {
  const auto data = makeCorrespondences(25, 0.0, 0.0, samplePose({1, 2, 3}), 13);
  const PoseEstimate estimate = solveSc2Pcr(data.source, data.target);
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_EQ(estimate.hypotheses, 2u);  // int(25 * 0.1)
  EXPECT_LT(rotationErrorDeg(estimate.pose, data.pose), 1e-6);
  EXPECT_LT((estimate.pose.translation() - data.pose.translation()).norm(), 1e-6);
  EXPECT_EQ(estimate.inliers, 25u);
}

TEST(Sc2Pcr, OptionalRefinementUsesAllInliers) {
  const auto data = makeCorrespondences(1000, 0.7, 0.05, samplePose({-3, 8, 2}), 14);
  Sc2PcrConfig config;
  config.refinement_iterations = 20;
  const PoseEstimate estimate = solveSc2Pcr(data.source, data.target, config);
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  // 300 inliers with 5 cm noise: a fit on all of them is good to a few millimetres.
  EXPECT_LT((estimate.pose.translation() - data.pose.translation()).norm(), 0.015);
  EXPECT_LT(rotationErrorDeg(estimate.pose, data.pose), 0.05);
}

TEST(Sc2Pcr, RejectsOutOfRangeConfig) {
  const auto data = makeCorrespondences(10, 0.0, 0.0, samplePose({0, 0, 0}), 15);
  Sc2PcrConfig config;
  config.k2 = 50;
  try {
    solveSc2Pcr(data.source, data.target, config);
    FAIL() << "k2 > k1 accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("Sc2PcrConfig.k2"), std::string::npos) << error.what();
  }
  config = Sc2PcrConfig{};
  config.inlier_threshold = -1.0;
  EXPECT_THROW(solveSc2Pcr(data.source, data.target, config), InputError);
  config = Sc2PcrConfig{};
  config.seed_ratio = 0.0;
  EXPECT_THROW(solveSc2Pcr(data.source, data.target, config), InputError);
}

}  // namespace
}  // namespace lightloc::localize
