// Rounded-rectangle loop generator.
#include "tests/lightloc/slam/loop_trajectory.h"

#include <cmath>
#include <numbers>

namespace lightloc::test {

std::vector<Eigen::Isometry3d> roundedRectangleLoop(double length, double width, double radius, double step) {
  const double straight_x = length - 2.0 * radius, straight_y = width - 2.0 * radius;
  const double arc = 0.5 * std::numbers::pi * radius;
  const double perimeter = 2.0 * (straight_x + straight_y) + 4.0 * arc;
  // Real datasets sit at UTM-sized coordinates; keep the tests honest about precision.
  const Eigen::Vector3d origin(619000.0, 5736000.0, 100.0);
  std::vector<Eigen::Isometry3d> poses;
  for (double s = 0.0; s < perimeter; s += step) {
    // Walk the sides in order: straight, corner, straight, corner, ...
    Eigen::Vector2d corner_start(radius, 0.0);
    double heading = 0.0, rest = s;
    Eigen::Vector2d p;
    double yaw = 0.0;
    for (int side = 0; side < 4; ++side) {
      const double straight = side % 2 == 0 ? straight_x : straight_y;
      const Eigen::Vector2d dir(std::cos(heading), std::sin(heading));
      if (rest <= straight) {
        p = corner_start + rest * dir;
        yaw = heading;
        break;
      }
      rest -= straight;
      const Eigen::Vector2d arc_start = corner_start + straight * dir;
      const Eigen::Vector2d normal(-dir.y(), dir.x());
      const Eigen::Vector2d centre = arc_start + radius * normal;
      const double angle = std::min(rest, arc) / radius;
      if (rest <= arc || side == 3) {
        p = centre - radius * (std::cos(angle) * normal - std::sin(angle) * dir);
        yaw = heading + angle;
        break;
      }
      rest -= arc;
      heading += 0.5 * std::numbers::pi;
      corner_start = centre - radius * Eigen::Vector2d(-std::sin(heading), std::cos(heading));
    }
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.translation() = origin + Eigen::Vector3d(p.x(), p.y(), 0.0);
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace lightloc::test
