// RANSAC specifics: adaptive stopping, the iteration cap, local optimisation, config checks.
#include "lightloc/localize/ransac.h"
#include "base/error.h"
#include "tests/lightloc/localize/correspondence_fixture.h"

#include <gtest/gtest.h>

namespace lightloc::localize {
namespace {

using test::makeCorrespondences;
using test::rotationErrorDeg;
using test::samplePose;

TEST(Ransac, StopsEarlyOnceConfident) {
  const auto clean = makeCorrespondences(500, 0.0, 0.01, samplePose({1, 1, 1}), 21);
  const PoseEstimate estimate = solveRansac(clean.source, clean.target);
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_LE(estimate.hypotheses, 5u);  // all inliers: the first good sample settles it
  EXPECT_EQ(estimate.inliers, 500u);

  // 30 % inliers: log(0.001) / log(1 - 0.3^3) ~ 253 samples, far below the 100,000 cap.
  const auto noisy = makeCorrespondences(1000, 0.7, 0.02, samplePose({1, 1, 1}), 22);
  const PoseEstimate adaptive = solveRansac(noisy.source, noisy.target);
  ASSERT_TRUE(adaptive.ok) << adaptive.failure;
  EXPECT_LT(adaptive.hypotheses, 1000u);
  EXPECT_GT(adaptive.hypotheses, 100u);
}

TEST(Ransac, RespectsTheIterationCap) {
  const auto data = makeCorrespondences(400, 0.95, 0.02, samplePose({1, 1, 1}), 23);
  RansacConfig config;
  config.max_iterations = 7;
  const PoseEstimate estimate = solveRansac(data.source, data.target, config);
  EXPECT_LE(estimate.hypotheses, 7u);
}

TEST(Ransac, LocalOptimisationFitsAllInliers) {
  const auto data = makeCorrespondences(1000, 0.7, 0.05, samplePose({-3, 8, 2}), 24);
  RansacConfig config;
  config.edge_length_similarity = 0.0;  // also exercises the unfiltered path
  const PoseEstimate estimate = solveRansac(data.source, data.target, config);
  ASSERT_TRUE(estimate.ok) << estimate.failure;
  EXPECT_LT((estimate.pose.translation() - data.pose.translation()).norm(), 0.015);
  EXPECT_LT(rotationErrorDeg(estimate.pose, data.pose), 0.05);
}

TEST(Ransac, DifferentSeedsBothSucceed) {
  const auto data = makeCorrespondences(600, 0.6, 0.02, samplePose({2, 0, 0}), 25);
  RansacConfig config;
  config.seed = 1;
  const PoseEstimate a = solveRansac(data.source, data.target, config);
  config.seed = 2;
  const PoseEstimate b = solveRansac(data.source, data.target, config);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_LT((a.pose.translation() - b.pose.translation()).norm(), 0.05);
}

TEST(Ransac, RejectsOutOfRangeConfig) {
  const auto data = makeCorrespondences(10, 0.0, 0.0, samplePose({0, 0, 0}), 26);
  RansacConfig config;
  config.confidence = 1.0;
  try {
    solveRansac(data.source, data.target, config);
    FAIL() << "confidence 1 accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("RansacConfig.confidence"), std::string::npos) << error.what();
  }
  config = RansacConfig{};
  config.max_iterations = 0;
  EXPECT_THROW(solveRansac(data.source, data.target, config), InputError);
  config = RansacConfig{};
  config.min_inliers = 2;
  EXPECT_THROW(solveRansac(data.source, data.target, config), InputError);
}

}  // namespace
}  // namespace lightloc::localize
