// The synthetic pre-training street and its scans.
#include "tests/lightloc/train/synthetic_backbone_scene.h"

#include <Eigen/Geometry>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

namespace lightloc::train {

namespace {

// World points of a small street: a jittered ground grid and the faces of a few boxes.
std::shared_ptr<const std::vector<Eigen::Vector3f>> syntheticWorld(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.1f, 0.1f), unit(0.0f, 1.0f);
  auto world = std::make_shared<std::vector<Eigen::Vector3f>>();
  for (float x = -24.0f; x <= 24.0f; x += 0.6f)
    for (float y = -12.0f; y <= 12.0f; y += 0.6f) world->emplace_back(x + jitter(rng), y + jitter(rng), 0.0f);
  for (int b = 0; b < 6; ++b) {
    const Eigen::Vector3f centre(-20.0f + 40.0f * unit(rng), (b % 2 ? 1.0f : -1.0f) * (6.0f + 4.0f * unit(rng)), 0.0f);
    const Eigen::Vector3f size(2.0f + 4.0f * unit(rng), 2.0f + 3.0f * unit(rng), 2.0f + 6.0f * unit(rng));
    for (int i = 0; i < 900; ++i) {
      Eigen::Vector3f p(unit(rng), unit(rng), unit(rng));
      p[i % 3] = (i / 3) % 2 ? 1.0f : 0.0f;  // on one of the six faces
      world->push_back(centre + (p - Eigen::Vector3f(0.5f, 0.5f, 0.0f)).cwiseProduct(size));
    }
  }
  return world;
}

}  // namespace

// Each scan: the world points within 20 m in the sensor frame.
BackboneScene syntheticScene(const std::string& name, uint64_t seed, size_t frames) {
  const auto world = syntheticWorld(seed);
  std::vector<data::FrameInfo> infos;
  for (size_t i = 0; i < frames; ++i) {
    data::FrameInfo f;
    f.timestamp = double(i);
    f.sensor_to_world =
        Eigen::Translation3d(-8.0 + 16.0 * double(i) / double(frames - 1), 0.3 * std::sin(double(i)), 1.8) *
        Eigen::AngleAxisd(0.05 * double(i), Eigen::Vector3d::UnitZ());
    f.file = name + "/" + std::to_string(i) + ".bin";
    infos.push_back(f);
  }
  auto loader = [world](const data::FrameInfo& frame) {
    data::PointCloud cloud;
    const Eigen::Isometry3f to_sensor = frame.sensor_to_world.inverse().cast<float>();
    for (const Eigen::Vector3f& w : *world) {
      const Eigen::Vector3f p = to_sensor * w;
      if (p.norm() < 20.0f) data::addPoint(cloud, p.x(), p.y(), p.z(), 0.5f);
    }
    return cloud;
  };
  BackboneScene scene;
  scene.name = name;
  scene.sequences.emplace_back(name, infos, loader);
  scene.mean = trainingMean(scene.sequences);
  return scene;
}

BackboneConfig tinyBackboneConfig(uint32_t epochs, uint32_t steps_per_epoch, uint32_t frames_per_step) {
  BackboneConfig config;
  config.encoder.conv_planes = {4, 8, 8, 16, 8, 8, 16, 16, 16};
  config.encoder.seed = 5;
  config.head_blocks = 1;
  config.frames_per_step = frames_per_step;
  config.voxels_per_frame = 64;
  config.epochs = epochs;
  config.steps_per_epoch = steps_per_epoch;
  config.max_lr = 3e-2;  // tiny widths learn slowly at the default
  config.seed = 9;
  return config;
}

}  // namespace lightloc::train
