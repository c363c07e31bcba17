// The embeddable Localizer on a small random-weight model: repeatable results within and across
// instances, the pose equal to the solver's on (LiDAR points, predictions + mean), refused input,
// frames too small to localize, concurrent data loading, and the sequence runner and its files.
#include "lightloc/localize/localizer.h"

#include "base/error.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/sequence_localization.h"
#include "lightloc/localize/trajectory_output.h"
#include "lightloc/model/lightloc_model.h"
#include "ops/sparse/coordinate_manager.h"
#include "tests/lightloc/localize/synthetic_scan.h"
#include "tests/support/gpu_test.h"
#include "tests/support/host_device.h"
#include "tests/support/test_paths.h"

#include <gmock/gmock.h>

#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace lightloc::localize {
namespace {

using test::GpuTest;
using test::syntheticScan;
using ::testing::HasSubstr;

class LocalizerTest : public GpuTest {
 protected:
  void SetUp() override {
    GpuTest::SetUp();
    model::EncoderConfig encoder;
    encoder.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
    encoder.seed = 3;
    model::ModelConfig config = model::ModelConfig::released(encoder, 4);
    config.classifier.seed = 5;
    config.regressor.seed = 7;
    model::LightLocModel model(context(), config);
    model.mean = Eigen::Vector3d(431250.5, 5718000.25, 62.0);  // UTM-sized, as real data
    model.centres = {{-20, 0, 0}, {0, 15, 0}, {25, 0, 1}, {0, -30, 2}};
    model_file_ = test::makeTempDir() / "model.llt";
    model.save(model_file_);
  }

  // Options whose solver accepts any correspondences, so that the ok path runs on random weights:
  // plumbing checks only. Accuracy is checked with the real 2 m threshold by the oracle tests
  // (localizer_oracle_test.cpp).
  static LocalizerOptions permissiveRansac() {
    LocalizerOptions options = makeLocalizerOptions("ransac", 11);
    options.solver.ransac.inlier_threshold = 1e4;
    options.solver.ransac.edge_length_similarity = 0.0;
    options.solver.ransac.min_inliers = 3;
    options.solver.ransac.max_iterations = 50;
    options.min_correspondences = 3;
    return options;
  }

  std::filesystem::path model_file_;
};

void expectSameResult(const LocalizationResult& a, const LocalizationResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.failure, b.failure);
  EXPECT_EQ(a.sensor_to_world.matrix(), b.sensor_to_world.matrix());
  EXPECT_EQ(a.inlier_ratio, b.inlier_ratio);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.correspondences, b.correspondences);
  EXPECT_EQ(a.input_voxels, b.input_voxels);
  EXPECT_EQ(a.predicted_class, b.predicted_class);
  EXPECT_EQ(a.confidence, b.confidence);
  EXPECT_EQ(a.class_centre, b.class_centre);
}

TEST_F(LocalizerTest, RepeatedCallsAndInstancesGiveIdenticalResults) {
  Localizer first(context(), model_file_);
  const std::vector<Eigen::Vector4f> scan = syntheticScan(1, {0.3f, -0.2f, 0.0f});
  const LocalizationResult a = first.localize(scan);
  EXPECT_GE(a.correspondences, 10u);
  EXPECT_GT(a.input_voxels, a.correspondences);
  EXPECT_TRUE(a.sensor_to_world.matrix().allFinite());
  EXPECT_GT(a.confidence, 0.0);
  EXPECT_LE(a.confidence, 1.0);
  EXPECT_LT(a.predicted_class, 4u);
  EXPECT_GT(a.times.encoder_ms, 0.0);
  EXPECT_GT(a.times.heads_ms, 0.0);
  EXPECT_EQ(a.ok(), a.failure.empty());
  // Two submits build every map the encoder needs, one runs the encoder and the heads.
  EXPECT_LE(a.submits, 4u);
  // Another scan in between must not leak into the next result (reused stream and model).
  first.localize(syntheticScan(2, {1.0f, 2.0f, 0.0f}));
  expectSameResult(first.localize(scan), a);
  // A second instance with its own Vulkan context.
  rt::ContextOptions own = context().options();
  Localizer second(own, model_file_);
  expectSameResult(second.localize(scan), a);
}

// The embedding path end to end: a host creates its instance and device as a renderer would,
// enabling what LightLoc-VK documents (README, "A program that already renders with Vulkan");
// LightLoc-VK adopts it and localizes a scan exactly as on its own device, and the host's
// validation layer stays silent.
TEST_F(LocalizerTest, LocalizesAScanOnAnAdoptedDevice) {
  rt::HostEnabledFeatures enable;
  enable.shader_int64 = true;
  enable.buffer_int64_atomics = true;
  enable.subgroup_size_control = true;
  enable.compute_full_subgroups = true;
  test::HostDevice host(VK_API_VERSION_1_3, enable);
  const std::vector<Eigen::Vector4f> scan = syntheticScan(1, {0.3f, -0.2f, 0.0f});
  const LocalizationResult own = Localizer(context(), model_file_).localize(scan);
  {
    rt::ContextOptions options = context().options();
    options.pipeline_cache = "off";
    auto adopted = rt::Context::adopt(host.external(), options);
    Localizer on_host(*adopted, model_file_);
    const LocalizationResult r = on_host.localize(scan);
    EXPECT_GE(r.correspondences, 10u);
    expectSameResult(r, own);
  }
  EXPECT_EQ(vkDeviceWaitIdle(host.device()), VK_SUCCESS);
  EXPECT_EQ(host.validationMessages(), 0u);
}

TEST_F(LocalizerTest, PoseIsTheSolverPoseOnPredictionsPlusMean) {
  const LocalizerOptions options = permissiveRansac();
  Localizer localizer(context(), model_file_, options);
  const std::vector<Eigen::Vector4f> scan = syntheticScan(4, {0.0f, 0.0f, 0.5f});
  const LocalizationResult result = localizer.localize(scan);
  ASSERT_TRUE(result.ok()) << result.failure;

  // The same pipeline by hand on a separately loaded copy of the model.
  std::unique_ptr<model::LightLocModel> m = model::LightLocModel::load(context(), model_file_);
  rt::Stream s(context());
  ops::sparse::CoordinateManager manager(context());
  model::FrameBatch batch;
  batch.add(scan, nullptr, m->mean, {}, m->config().voxels, "scan");
  const model::EncodedBatch encoded = model::encodeBatch(s, manager, m->encoder(), batch, m->config().voxels);
  s.submitAndWait();
  const model::Prediction prediction = model::predict(s, *m, encoded);
  s.submitAndWait();
  const std::vector<float> lidar = encoded.lidar_points.download();
  const std::vector<float> coordinates = prediction.coordinates.download();
  const size_t n = lidar.size() / 3;
  ASSERT_EQ(result.correspondences, n);
  Eigen::Matrix3Xd source(3, n), target(3, n);
  for (size_t r = 0; r < n; ++r) {
    for (int k = 0; k < 3; ++k) {
      source(k, r) = lidar[3 * r + k];
      target(k, r) = coordinates[3 * r + k] + m->mean[k];
    }
  }
  const PoseEstimate expected = solvePose(source, target, options.solver);
  ASSERT_TRUE(expected.ok);
  EXPECT_LT((result.sensor_to_world.translation() - expected.pose.translation()).norm(), 1e-5);
  EXPECT_LT((result.sensor_to_world.linear() - expected.pose.linear()).norm(),
            1e-7);  // centroids of UTM-sized targets lose ~1e-10 m
  // The translation really is in the world frame: near the mean, not near the origin.
  EXPECT_GT(result.sensor_to_world.translation().norm(), 1e6);
  EXPECT_EQ(result.inliers, expected.inliers);

  const auto [cls, confidence] = model::classConfidence(prediction.logits.download(), 1, m->classes()).at(0);
  EXPECT_EQ(result.predicted_class, cls);
  EXPECT_DOUBLE_EQ(result.confidence, confidence);
  EXPECT_EQ(result.class_centre, m->centres[cls] + m->mean);
}

TEST_F(LocalizerTest, RefusesBadInputAndBadOptions) {
  Localizer localizer(context(), model_file_);
  EXPECT_THAT([&] { localizer.localize({}); },
              testing::ThrowsMessage<InputError>(HasSubstr("localize: points: the scan has no point")));
  std::vector<Eigen::Vector4f> scan = syntheticScan(5, Eigen::Vector3f::Zero(), 20);
  scan[3].y() = std::nanf("");
  EXPECT_THAT([&] { localizer.localize(scan); },
              testing::ThrowsMessage<InputError>(HasSubstr("localize: points: point 3 is not finite")));
  // The localizer still works after refusing input.
  EXPECT_GT(localizer.localize(syntheticScan(5, Eigen::Vector3f::Zero())).correspondences, 0u);

  const std::filesystem::path missing = model_file_.parent_path() / "missing.llt";
  EXPECT_THAT([&] { Localizer(context(), missing); }, testing::ThrowsMessage<InputError>(HasSubstr("missing.llt")));
  LocalizerOptions bad;
  bad.min_correspondences = 2;
  EXPECT_THAT([&] { Localizer(context(), model_file_, bad); },
              testing::ThrowsMessage<InputError>(HasSubstr("min_correspondences")));
  bad = {};
  bad.solver.sc2pcr.inlier_threshold = -1.0;
  EXPECT_THROW(Localizer(context(), model_file_, bad), InputError);
  EXPECT_THAT([] { makeLocalizerOptions("icp", 0); }, testing::ThrowsMessage<InputError>(HasSubstr("--solver")));
}

TEST_F(LocalizerTest, TinyScanFailsWithReasonInsteadOfAPose) {
  Localizer localizer(context(), model_file_, permissiveRansac());
  // Every point inside one 2 m stride-8 cell: a single correspondence.
  std::vector<Eigen::Vector4f> scan;
  for (int i = 0; i < 20; ++i) scan.emplace_back(0.1f + 0.05f * i, 0.3f, 0.2f, 1.0f);
  const LocalizationResult r = localizer.localize(scan);
  EXPECT_EQ(r.status, LocalizationStatus::kTooFewCorrespondences);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.correspondences, 1u);
  EXPECT_THAT(r.failure, HasSubstr("fewer than the 3 required"));
  EXPECT_EQ(statusName(r.status), "too_few_correspondences");
}

TEST_F(LocalizerTest, LocalizesWhileAnotherThreadLoadsData) {
  Localizer localizer(context(), model_file_);
  const std::vector<Eigen::Vector4f> scan = syntheticScan(6, {0.5f, 0.5f, 0.0f});
  const LocalizationResult reference = localizer.localize(scan);
  const std::filesystem::path dir = test::makeTempDir();
  std::vector<LocalizationResult> results(4);
  size_t loaded_points = 0;
  std::thread loader([&] {
    for (int i = 0; i < 40; ++i) {
      model::FrameBatch batch;
      const std::vector<Eigen::Vector4f> other = syntheticScan(100 + i, Eigen::Vector3f::Zero(), 500);
      batch.add(other, nullptr, Eigen::Vector3d::Zero(), {}, localizer.model().config().voxels, "loader");
      const std::filesystem::path file = dir / ("poses" + std::to_string(i) + ".txt");
      data::writeKittiPoses(file, {Eigen::Isometry3d::Identity()});
      loaded_points += batch.points() * data::readKittiPoses(file).size();
    }
  });
  std::thread second_caller([&] { results[3] = localizer.localize(scan); });
  for (int i = 0; i < 3; ++i) results[i] = localizer.localize(scan);
  loader.join();
  second_caller.join();
  EXPECT_EQ(loaded_points, 40u * 500u);
  for (const LocalizationResult& r : results) expectSameResult(r, reference);
}

TEST_F(LocalizerTest, SequenceRunnerWritesEveryFrameAndScoresFiles) {
  Localizer localizer(context(), model_file_, permissiveRansac());
  std::vector<data::FrameInfo> infos;
  const double stamps[] = {10.0, 10.1, 10.2, 10.3};
  for (int i = 0; i < 4; ++i) {
    data::FrameInfo info;
    info.timestamp = stamps[i];
    info.sensor_to_world.translation() = Eigen::Vector3d(i, 0, 0);
    info.file = "frame" + std::to_string(i);
    infos.push_back(info);
  }
  // Frame 2 is a tiny scan that cannot be localized.
  const data::Sequence sequence("drive", infos, [](const data::FrameInfo& f) {
    data::PointCloud cloud;
    if (f.file == "frame2") {
      cloud.points.assign(5, Eigen::Vector4f(0.1f, 0.1f, 0.1f, 0.0f));
    } else {
      cloud.points = syntheticScan(static_cast<uint64_t>(f.timestamp * 10), {0, 0, 0});
    }
    return cloud;
  });
  const SelectedFrames selected = selectFrames(sequence, parseFrameRange("1:3", "--frames"));
  ASSERT_EQ(selected.sequence.size(), 3u);
  std::vector<size_t> progress;
  const std::vector<TrajectoryFrame> frames =
      localizeSequence(localizer, selected, [&](size_t done, size_t total) { progress.push_back(done * 10 + total); });
  EXPECT_EQ(progress, (std::vector<size_t>{13, 23, 33}));
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].frame, 1u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 10.1);
  EXPECT_TRUE(frames[0].sensor_to_world.has_value());
  EXPECT_FALSE(frames[1].sensor_to_world.has_value());
  EXPECT_EQ(frameStatus(frames[1]), "too_few_correspondences");

  const std::filesystem::path dir = test::makeTempDir();
  const TrajectoryFiles files = writeTrajectories(dir, "drive", frames);
  EXPECT_EQ(data::readKittiPoses(files.kitti).size(), 2u);  // the failed frame is left out
  const std::vector<data::StampedPose> tum = data::readTumPoses(files.tum);
  ASSERT_EQ(tum.size(), 2u);
  EXPECT_DOUBLE_EQ(tum[1].timestamp, 10.3);
  EXPECT_LT((tum[1].pose.translation() - frames[2].sensor_to_world->translation()).norm(), 1e-9);
  // The eval columns: the true class and its rank among the classifier's probabilities.
  std::vector<TrajectoryFrame> ranked = frames;
  ranked[0].localization->class_probabilities = {0.2f, 0.5f, 0.3f};
  ranked[0].localization->predicted_class = 1;
  ranked[0].localization->confidence = 0.5;
  ranked[0].localization->searched_class = 2;
  ranked[0].true_class = 0;
  // The map columns: search ran and switched, the fitness at the true pose.
  ranked[0].localization->hypotheses_refined = 16;
  ranked[0].localization->map_searched = true;
  ranked[0].localization->map_search_switched = true;
  ranked[0].localization->truth_fitness = 0.625;
  writeFrameCsv(dir / "drive.frames.csv", ranked);
  std::ifstream csv(dir / "drive.frames.csv");
  std::stringstream text;
  text << csv.rdbuf();
  EXPECT_THAT(text.str(), HasSubstr("\n2,10.2,too_few_correspondences,"));
  EXPECT_THAT(
      text.str(),
      HasSubstr("predicted_class,confidence,searched_class,true_class,true_class_rank,map_overlap,classes_searched,"));
  EXPECT_THAT(text.str(), HasSubstr(",1,0.5,2,0,3,,,"));  // class 0 is the third most probable
  EXPECT_THAT(text.str(), HasSubstr("hypothesis_switched,map_searched,map_search_switched,truth_fitness,voxelize_ms"));
  EXPECT_THAT(text.str(), HasSubstr(",16,0,1,1,0.625,"));
  // This model has no scene map: no refinement, so no fitness at the true pose either.
  EXPECT_EQ(frames[0].localization->truth_fitness, -1.0);
  // Each localized scan reports what it cost in queue submits (at least the encoder's and heads').
  EXPECT_GE(frames[0].localization->submits, 2u);
  EXPECT_EQ(localizer.truthFitness(syntheticScan(1, {0, 0, 0}), Eigen::Isometry3d::Identity()), -1.0);
  EXPECT_THAT(text.str(), HasSubstr("\"1 correspondences (stride-8 voxels), fewer than the 3 required\"\n"));

  // Scoring files: the TUM file matches by timestamp (frame 2 missing), a KITTI file must cover every frame.
  const std::vector<TrajectoryFrame> scored = readTrajectoryForSequence(files.tum, selected);
  ASSERT_EQ(scored.size(), 3u);
  EXPECT_FALSE(scored[1].sensor_to_world.has_value());
  EXPECT_EQ(frameStatus(scored[1]), "missing");
  EXPECT_TRUE(scored[2].sensor_to_world->isApprox(*frames[2].sensor_to_world, 1e-12));
  EXPECT_THAT([&] { readTrajectoryForSequence(files.kitti, selected); },
              testing::ThrowsMessage<InputError>(HasSubstr("2 KITTI poses for the 3 frames of sequence 'drive'")));
  EXPECT_THAT([] { parseFrameRange("5:2", "--frames"); }, testing::ThrowsMessage<InputError>(HasSubstr("--frames")));
  EXPECT_THAT([] { parseFrameRange("a:2", "--frames"); }, testing::ThrowsMessage<InputError>(HasSubstr("'a:2'")));
  EXPECT_THROW(sequenceOutputPath(dir, "../up", ".csv"), InputError);
}

}  // namespace
}  // namespace lightloc::localize
