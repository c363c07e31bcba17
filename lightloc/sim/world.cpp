// Drive-to-drive changes are drawn with keys that include the drive number only for the part that
// changes: a slot that is not "moved" and a leaf that is not "changed" use the same key in every
// drive, so they come out identical, while the rest is redrawn per drive.
#include "lightloc/sim/world.h"

#include "lightloc/sim/counter_rng.h"
#include "lightloc/sim/street_mesh.h"

#include <cmath>

namespace lightloc::data::sim {

namespace {

constexpr uint64_t kSharedKey = ~0ull;  // the "drive" of the parts every drive shares
constexpr int kLeafPlacementTries = 8;

}  // namespace

World::World(const StreetLayout& layout, const DensityConfig& density, const ChangeConfig& changes, double s_begin,
             double s_end, uint64_t seed)
    : layout_(layout),
      density_(density),
      changes_(changes),
      seed_(seed),
      roadside_(planRoadside(layout, density, s_begin, s_end, seed)) {
  buildStreetMesh(layout, s_begin, s_end, shared_);
  for (const BuildingSpec& b : roadside_.buildings) addBuilding(b, shared_);
  for (const PoleSpec& p : roadside_.poles) addStreetLight(p, shared_);
  for (const SignSpec& s : roadside_.signs) addSign(s, shared_);
  for (const TreeSpec& t : roadside_.trees) addTrunk(t, shared_);
}

std::vector<ParkedCar> World::parkedCars(int drive) const {
  std::vector<ParkedCar> cars;
  for (const ParkingSlot& slot : roadside_.slots) {
    const CounterRng changed(seed_, RngStream::kDriveLayout, {slot.id});
    const bool redrawn = drive > 0 && changed.chance(0, changes_.parked_cars_moved);
    const CounterRng r(seed_, RngStream::kDriveLayout, {slot.id, redrawn ? static_cast<uint64_t>(drive) : kSharedKey});
    if (!r.chance(0, density_.parked_car_occupancy)) continue;
    ParkedCar car;
    car.slot_id = slot.id;
    car.shape = carShapeFor(r.unit(1), r.unit(2));
    const double s = slot.s + r.uniform(3, -0.5, 0.5) * (slot.length - car.shape.length);
    const double d = layout_.lanesEdge() + 0.5 * layout_.config().parking_width_m + r.uniform(4, -0.2, 0.1);
    car.ground = layout_.at(s, layout_.lateralOf(slot.side, d), 0.0);
    car.ground.z() = layout_.groundHeight(car.ground.head<2>());
    const Eigen::Vector3d t = layout_.reference().tangent(s);
    car.yaw = std::atan2(t.y(), t.x()) + (slot.side == Side::kLeft ? M_PI : 0.0) + r.uniform(5, -0.05, 0.05);
    cars.push_back(car);
  }
  return cars;
}

std::vector<LeafCluster> World::leaves(const TreeSpec& tree, int drive) const {
  const Eigen::Vector3d& radii = tree.canopy_radii;
  const double volume = 4.0 / 3.0 * M_PI * radii.x() * radii.y() * radii.z();
  const auto count = static_cast<uint64_t>(std::lround(volume * density_.leaf_clusters_per_m3));
  const Eigen::Vector3d centre = tree.base + Eigen::Vector3d(0, 0, tree.trunk_height + 0.7 * radii.z());
  const CounterRng changed(seed_, RngStream::kFoliage, {tree.id});
  std::vector<LeafCluster> leaves;
  for (uint64_t k = 0; k < count; ++k) {
    const bool redrawn = changed.chance(k, changes_.foliage_changed);
    const CounterRng r(seed_, RngStream::kFoliage, {tree.id, k, redrawn ? static_cast<uint64_t>(drive) : kSharedKey});
    for (int attempt = 0; attempt < kLeafPlacementTries; ++attempt) {
      const Eigen::Vector3d u(r.uniform(3 * attempt, -1, 1), r.uniform(3 * attempt + 1, -1, 1),
                              r.uniform(3 * attempt + 2, -1, 1));
      if (u.squaredNorm() > 1.0) continue;  // rejection sampling of the unit ball
      leaves.push_back({centre + u.cwiseProduct(radii), r.uniform(100, 0, 2 * M_PI), r.uniform(101, 0, M_PI),
                        r.uniform(102, 0.3, 0.6)});
      break;
    }
  }
  return leaves;
}

TriangleMesh World::staticMesh(int drive) const {
  TriangleMesh mesh = shared_;
  for (const ParkedCar& car : parkedCars(drive)) addCar(car.ground, car.yaw, car.shape, SurfaceKind::kParkedCar, mesh);
  const Surface leaf{SurfaceKind::kFoliage, 0.35f};
  for (const TreeSpec& tree : roadside_.trees) {
    for (const LeafCluster& c : leaves(tree, drive)) {
      const Eigen::Matrix3d rotation =
          (Eigen::AngleAxisd(c.yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(c.tilt, Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      mesh.addTetrahedron(c.centre, rotation, c.size, leaf);
    }
  }
  return mesh;
}

}  // namespace lightloc::data::sim
