// A closed planar drive (rounded rectangle) for the fusion and drift tests.
#pragma once

#include <Eigen/Geometry>

#include <vector>

namespace lightloc::test {

// Poses every `step` metres around a rounded rectangle of `length` x `width` metres with corner
// radius `radius`, heading along the path, starting at an offset UTM-like origin.
std::vector<Eigen::Isometry3d> roundedRectangleLoop(double length, double width, double radius, double step);

}  // namespace lightloc::test
