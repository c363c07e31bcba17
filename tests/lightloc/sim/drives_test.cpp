// Two drives over the same street: different paths, parked cars, foliage and traffic, but the
// same static structure.
#include "lightloc/sim/simulation.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <nanoflann.hpp>

#include <map>

namespace lightloc::data::sim {
namespace {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3d>& p;
  size_t kdtree_get_point_count() const { return p.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return p[i][static_cast<int>(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

class SimDrivesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::makeTempDir();
    simulation_ =
        std::make_unique<Simulation>(test::loadTestScene(dir_, test::testSceneJson(dir_)), SimulationOptions{});
  }
  std::filesystem::path dir_;
  std::unique_ptr<Simulation> simulation_;
};

TEST_F(SimDrivesTest, SecondDriveRunsLaterallyOffset) {
  const auto& drives = simulation_->drives();
  ASSERT_EQ(drives.size(), 2u);
  // 60 m at 2 m and 3 m spacing.
  EXPECT_NEAR(static_cast<double>(drives[0].frames.size()), 31.0, 1.0);
  EXPECT_NEAR(static_cast<double>(drives[1].frames.size()), 21.0, 1.0);
  for (const PlannedFrame& frame : drives[1].frames) {
    const PathProjection p = simulation_->layout().reference().project(frame.sensor_to_world.translation().head<2>());
    EXPECT_NEAR(p.lateral, 0.8, 0.05);  // the scene's lateral_offset_m, to the left
    EXPECT_GE(p.s, 80.0 - 1e-6);
    EXPECT_LE(p.s, 140.0 + 1e-6);
  }
  for (size_t i = 1; i < drives[0].frames.size(); ++i) {
    const double step =
        (drives[0].frames[i].sensor_to_world.translation() - drives[0].frames[i - 1].sensor_to_world.translation())
            .norm();
    EXPECT_NEAR(step, 2.0, 0.05);
    EXPECT_GT(drives[0].frames[i].time_s, drives[0].frames[i - 1].time_s);
  }
}

TEST_F(SimDrivesTest, ParkedCarsAndFoliagePartlyChangeBetweenDrives) {
  const World& world = simulation_->world();
  std::map<uint64_t, Eigen::Vector3d> first, second;
  for (const ParkedCar& car : world.parkedCars(0)) first[car.slot_id] = car.ground;
  for (const ParkedCar& car : world.parkedCars(1)) second[car.slot_id] = car.ground;
  size_t same = 0, changed = 0;
  for (const ParkingSlot& slot : world.roadside().slots) {
    const bool in_first = first.count(slot.id), in_second = second.count(slot.id);
    if (in_first && in_second && (first[slot.id] - second[slot.id]).norm() < 1e-9) {
      ++same;
    } else if (in_first || in_second) {
      ++changed;
    }
  }
  EXPECT_GT(same, 3u);
  EXPECT_GT(changed, 3u);

  ASSERT_FALSE(world.roadside().trees.empty());
  const TreeSpec& tree = world.roadside().trees.front();
  const std::vector<LeafCluster> a = world.leaves(tree, 0), b = world.leaves(tree, 1);
  ASSERT_EQ(a.size(), b.size());
  size_t shared = 0;
  for (size_t k = 0; k < a.size(); ++k) shared += (a[k].centre - b[k].centre).norm() < 1e-12;
  // 30 % of the clusters are redrawn per drive (foliage_changed default).
  EXPECT_NEAR(static_cast<double>(shared) / a.size(), 0.7, 0.1);
}

TEST_F(SimDrivesTest, RoadsideObjectsStayOffTheStreet) {
  const StreetLayout& layout = simulation_->layout();
  const RoadsideLayout& roadside = simulation_->world().roadside();
  ASSERT_FALSE(roadside.buildings.empty());
  for (const BuildingSpec& b : roadside.buildings) {
    const Eigen::Vector2d along(std::cos(b.yaw), std::sin(b.yaw)), outward(-along.y(), along.x());
    for (double u : {-0.5, 0.5}) {
      for (double v : {0.0, 1.0}) {
        const Eigen::Vector2d corner = b.front_centre.head<2>() + u * b.width * along + v * b.depth * outward;
        EXPECT_GT(layout.distanceFromCentre(corner), layout.sidewalkEdge());
      }
    }
  }
  for (const PoleSpec& p : roadside.poles) EXPECT_GT(layout.distanceFromCentre(p.base.head<2>()), layout.curbEdge());
  for (const SignSpec& g : roadside.signs) EXPECT_GT(layout.distanceFromCentre(g.base.head<2>()), layout.curbEdge());
  for (const TreeSpec& t : roadside.trees) EXPECT_GT(layout.distanceFromCentre(t.base.head<2>()), layout.curbEdge());
}

// Scans of both drives from nearby poses, mapped to the world: most points of one lie on the
// surfaces seen by the other (static structure), but not all (traffic, parked cars, leaves).
TEST_F(SimDrivesTest, ScansShareStaticStructureButDiffer) {
  const auto& drives = simulation_->drives();
  const size_t frame1 = drives[0].frames.size() / 2;
  size_t frame2 = 0;
  double best = 1e9;
  for (size_t i = 0; i < drives[1].frames.size(); ++i) {
    const double d = std::abs(drives[1].frames[i].station_m - drives[0].frames[frame1].station_m);
    if (d < best) best = d, frame2 = i;
  }
  auto worldPoints = [&](size_t drive, size_t frame) {
    const std::vector<float> scan = DriveScanner(*simulation_, drive).scan(frame);
    const Eigen::Isometry3d pose = drives[drive].frames[frame].sensor_to_world;
    std::vector<Eigen::Vector3d> points;
    for (size_t i = 0; i < scan.size(); i += 4) {
      points.push_back(pose * Eigen::Vector3d(scan[i], scan[i + 1], scan[i + 2]));
    }
    return points;
  };
  const std::vector<Eigen::Vector3d> a = worldPoints(0, frame1), b = worldPoints(1, frame2);

  const PointsAdaptor cloud{a};
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>, PointsAdaptor,
                                                   3, size_t>;
  Tree tree(3, cloud);
  tree.buildIndex();
  // Within 25 m the other drive's rings are dense enough for a shared surface to be < 0.5 m away.
  const Eigen::Vector3d sensor = drives[1].frames[frame2].sensor_to_world.translation();
  size_t near = 0, close_points = 0;
  for (const Eigen::Vector3d& q : b) {
    if ((q - sensor).norm() >= 25.0) continue;
    size_t index;
    double squared;
    tree.knnSearch(q.data(), 1, &index, &squared);
    ++close_points;
    near += squared < 0.5 * 0.5;
  }
  ASSERT_GT(close_points, 1000u);
  const double shared = static_cast<double>(near) / close_points;
  EXPECT_GT(shared, 0.6);
  EXPECT_LT(shared, 0.995);
}

}  // namespace
}  // namespace lightloc::data::sim
