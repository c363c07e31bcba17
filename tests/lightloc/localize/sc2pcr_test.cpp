// SC2-PCR specifics: the correspondence cap, seed count, small inputs, refinement, config checks.
#include "lightloc/localize/sc2pcr.h"
#include "base/error.h"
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

TEST(Sc2Pcr, ReturnsTheRunnerUpPoseOfASecondConsistentSetOnlyWhenAsked) {
  // 600 correspondences agree on one pose, 400 on a pose turned 180 degrees 15 m away (a
  // symmetric scene): the first wins the vote, the second is the runner-up.
  const Eigen::Isometry3d winner = samplePose({5, 6, 0.5});
  Eigen::Isometry3d second = winner;
  second.prerotate(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));
  second.translation() += Eigen::Vector3d(15, 0, 0);
  const auto a = makeCorrespondences(600, 0.0, 0.02, winner, 21);
  const auto b = makeCorrespondences(400, 0.0, 0.02, second, 22);
  Eigen::Matrix3Xd source(3, 1000), target(3, 1000);
  for (Eigen::Index k = 0; k < 1000; ++k) {  // interleaved, so that the first 2000 hold both
    source.col(k) = k % 5 < 3 ? a.source.col(k / 5 * 3 + k % 5) : b.source.col(k / 5 * 2 + k % 5 - 3);
    target.col(k) = k % 5 < 3 ? a.target.col(k / 5 * 3 + k % 5) : b.target.col(k / 5 * 2 + k % 5 - 3);
  }
  Sc2PcrConfig config;
  const PoseEstimate reference = solveSc2Pcr(source, target, config);
  ASSERT_TRUE(reference.ok) << reference.failure;
  EXPECT_TRUE(reference.alternatives.empty());
  EXPECT_LT((reference.pose.translation() - winner.translation()).norm(), 0.1);

  // The leading eigenvector all but ignores the smaller set, so the default 10 % of seeds all
  // come from the larger one; with every correspondence a seed the smaller set is seeded too.
  config.alternatives = 3;
  config.seed_ratio = 1.0;
  const PoseEstimate estimate = solveSc2Pcr(source, target, config);
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_LT((estimate.pose.translation() - winner.translation()).norm(), 0.1);
  ASSERT_GE(estimate.alternatives.size(), 1u);
  EXPECT_LE(estimate.alternatives.size(), 3u);
  const Eigen::Isometry3d& runner_up = estimate.alternatives.front();
  EXPECT_LT((runner_up.translation() - second.translation()).norm(), 0.1);
  EXPECT_LT(rotationErrorDeg(runner_up, second), 1.0);
  // Every alternative is separated from the pose and from every other alternative.
  for (std::size_t i = 0; i < estimate.alternatives.size(); ++i) {
    const auto apart = [&](const Eigen::Isometry3d& x) {
      return (x.translation() - estimate.alternatives[i].translation()).norm() >= config.alternative_separation_m ||
             rotationErrorDeg(x, estimate.alternatives[i]) >= config.alternative_separation_deg;
    };
    EXPECT_TRUE(apart(estimate.pose)) << i;
    for (std::size_t j = 0; j < i; ++j) EXPECT_TRUE(apart(estimate.alternatives[j])) << i << " " << j;
  }
  // Clean data with one pose has no runner-up worth the name.
  const auto clean = makeCorrespondences(500, 0.0, 0.01, winner, 23);
  EXPECT_TRUE(solveSc2Pcr(clean.source, clean.target, config).alternatives.empty());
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
  config = Sc2PcrConfig{};
  config.alternative_separation_deg = 200.0;
  EXPECT_THROW(solveSc2Pcr(data.source, data.target, config), InputError);
  config = Sc2PcrConfig{};
  config.alternative_separation_m = -1.0;
  EXPECT_THROW(solveSc2Pcr(data.source, data.target, config), InputError);
}

}  // namespace
}  // namespace lightloc::localize
