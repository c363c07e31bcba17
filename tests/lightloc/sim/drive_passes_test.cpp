// Drives over routes that jitter, stand still or come back to a place (a loop closing on itself,
// a figure eight, an out-and-back): a drive shifted sideways must still follow the stretch whole,
// every frame standing where its own pass puts it.
#include "lightloc/sim/drive_plan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace lightloc::data::sim {
namespace {

// Poses about `step` apart along `curve(t)` for t in [0, 1], timed at 10 m/s.
using Curve = std::function<Eigen::Vector2d(double t)>;

std::vector<RoutePoint> sampleCurve(const Curve& curve, double length_m, double step_m = 1.0) {
  std::vector<RoutePoint> points;
  const int n = static_cast<int>(std::ceil(length_m / step_m));
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    points.push_back({Eigen::Vector3d(curve(t).x(), curve(t).y(), 1.9), t * length_m / 10.0});
  }
  return points;
}

// Straight, a 120 deg bend of 25 m radius, straight: 60 + 52 + 80 m.
Eigen::Vector2d bentRoad(double s) {
  const double r = 25.0, arc = r * 2.0 * M_PI / 3.0;
  if (s <= 60.0) return {s, 0.0};
  if (s <= 60.0 + arc) {
    const double a = (s - 60.0) / r;
    return {60.0 + r * std::sin(a), r * (1.0 - std::cos(a))};
  }
  const double a = 2.0 * M_PI / 3.0;
  const Eigen::Vector2d end(60.0 + r * std::sin(a), r * (1.0 - std::cos(a)));
  return end + (s - 60.0 - arc) * Eigen::Vector2d(std::cos(a), std::sin(a));
}

struct Drives {
  std::vector<RoutePoint> route;
  double s_first, s_last;
};

// Both drives of a scene over one route: the first on it, the second shifted `offset` to the left.
void expectBothDrivesFollowTheStretch(const Drives& scene, double offset) {
  const ArcPath path(scene.route);
  const StreetLayout layout(path, 1.9, StreetConfig{}, 1);
  for (const double lateral : {0.0, offset}) {
    DriveConfig config;
    config.name = lateral == 0.0 ? "drive1" : "drive2";
    config.frame_spacing_m = lateral == 0.0 ? 2.0 : 3.0;
    config.lateral_offset_m = lateral;
    const DrivePlan plan = planDrive(config, path, layout, scene.s_first, scene.s_last, 1.9, 100000, "scene");
    SCOPED_TRACE(config.name + " at " + std::to_string(lateral) + " m on the stretch from " +
                 std::to_string(scene.s_first) + " m");
    const double expected = (scene.s_last - scene.s_first) / config.frame_spacing_m;
    EXPECT_GE(static_cast<double>(plan.frames.size()), expected - 1.0);
    EXPECT_LE(static_cast<double>(plan.frames.size()), expected + 2.0);
    for (size_t i = 0; i < plan.frames.size(); ++i) {
      const PlannedFrame& f = plan.frames[i];
      ASSERT_GE(f.station_m, scene.s_first) << "frame " << i;
      ASSERT_LE(f.station_m, scene.s_last) << "frame " << i;
      if (i > 0) {
        ASSERT_GT(f.station_m, plan.frames[i - 1].station_m) << "frame " << i;
      }
      // Where its own pass puts it, looking along the route: not on another visit of the place.
      const Eigen::Vector3d on_route = path.position(f.station_m) + lateral * path.left(f.station_m);
      ASSERT_LT((f.sensor_to_world.translation() - on_route).head<2>().norm(), 0.1) << "frame " << i;
      ASSERT_GT(f.sensor_to_world.linear().col(0).dot(path.tangent(f.station_m)), 0.95) << "frame " << i;
    }
  }
}

class DrivePassesTest : public ::testing::TestWithParam<double> {};

TEST_P(DrivePassesTest, JitteryRoute) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.04, 0.04);
  Drives scene{{}, 20.0, 170.0};
  // 1 m apart, and a 10 m crawl at 0.1 m per pose where the jitter is as large as the motion.
  for (double s = 0.0; s <= 192.0; s += (s >= 100.0 && s < 110.0) ? 0.1 : 1.0) {
    const Eigen::Vector2d p = bentRoad(s) + Eigen::Vector2d(jitter(rng), jitter(rng));
    scene.route.push_back({Eigen::Vector3d(p.x(), p.y(), 1.9), scene.route.size() * 0.1});
  }
  expectBothDrivesFollowTheStretch(scene, GetParam());
}

TEST_P(DrivePassesTest, StandstillsRepeatPositions) {
  Drives scene{{}, 20.0, 170.0};
  for (double s = 0.0; s <= 192.0; s += 1.0) {
    const int repeats = (s == 50.0 || s == 120.0) ? 300 : 1;  // 30 s at two traffic lights
    for (int k = 0; k < repeats; ++k) {
      scene.route.push_back({Eigen::Vector3d(bentRoad(s).x(), bentRoad(s).y(), 1.9), scene.route.size() * 0.1});
    }
  }
  expectBothDrivesFollowTheStretch(scene, GetParam());
}

// A lap of 40 m radius and most of a second one 0.25 m further in, as a loop closing on itself
// does with positioning drift (KITTI 00 comes back over its start this way).
TEST_P(DrivePassesTest, LoopClosingOnItself) {
  const double r = 40.0, lap = 2.0 * M_PI * r;
  const Curve loop = [&](double t) {
    const double a = t * 1.8 * 2.0 * M_PI;
    const double radius = r - 0.25 * std::clamp(a / (2.0 * M_PI) - 0.5, 0.0, 0.5) * 2.0;
    return Eigen::Vector2d(radius * std::sin(a), r - radius * std::cos(a));
  };
  expectBothDrivesFollowTheStretch({sampleCurve(loop, 1.8 * lap), 5.0, 0.9 * lap}, GetParam());
  expectBothDrivesFollowTheStretch({sampleCurve(loop, 1.8 * lap), 1.05 * lap, 1.7 * lap}, GetParam());
}

// In from the west, a left loop and a right loop of 30 m radius through the same point, out to the
// east: the crossing is passed three times, always heading east.
TEST_P(DrivePassesTest, FigureEight) {
  const double r = 30.0, loop = 2.0 * M_PI * r, length = 60.0 + 2.0 * loop + 60.0;
  const Curve eight = [&](double t) -> Eigen::Vector2d {
    const double s = t * length;
    if (s <= 60.0) return {s - 60.0, 0.0};
    if (s <= 60.0 + loop) {
      const double a = (s - 60.0) / r;
      return {r * std::sin(a), r * (1.0 - std::cos(a))};
    }
    if (s <= 60.0 + 2.0 * loop) {
      const double a = (s - 60.0 - loop) / r;
      return {r * std::sin(a), -r * (1.0 - std::cos(a))};
    }
    return {s - 60.0 - 2.0 * loop, 0.0};
  };
  expectBothDrivesFollowTheStretch({sampleCurve(eight, length), 40.0, 60.0 + 2.0 * loop + 20.0}, GetParam());
  expectBothDrivesFollowTheStretch({sampleCurve(eight, length), 70.0, 60.0 + loop + 20.0}, GetParam());
}

// 200 m east, a U-turn, and back 3 m to the north: the way back lies next to the way out.
TEST_P(DrivePassesTest, OutAndBack) {
  const double turn = M_PI * 1.5, length = 400.0 + turn;
  const Curve there_and_back = [&](double t) -> Eigen::Vector2d {
    const double s = t * length;
    if (s <= 200.0) return {s, 0.0};
    if (s <= 200.0 + turn) {
      const double a = (s - 200.0) / 1.5;
      return {200.0 + 1.5 * std::sin(a), 1.5 * (1.0 - std::cos(a))};
    }
    return {200.0 - (s - 200.0 - turn), 3.0};
  };
  expectBothDrivesFollowTheStretch({sampleCurve(there_and_back, length, 0.5), 20.0, 180.0}, GetParam());
  expectBothDrivesFollowTheStretch({sampleCurve(there_and_back, length, 0.5), 225.0, 380.0}, GetParam());
}

// Offsets of both signs, from the default scene's 0.3 m to as wide as the way back is away.
INSTANTIATE_TEST_SUITE_P(LateralOffsets, DrivePassesTest, ::testing::Values(0.3, -0.4, 2.0, -2.0),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return std::string(info.param < 0 ? "Right" : "Left") +
                                  std::to_string(static_cast<int>(std::lround(std::abs(info.param) * 10))) + "dm";
                         });

}  // namespace
}  // namespace lightloc::data::sim
