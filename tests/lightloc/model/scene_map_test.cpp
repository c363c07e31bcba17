// The scene map: one centroid per cell whatever the insertion order, non-finite and out-of-range
// points skipped, and the model-file form (round trip, maps absent from older files, refusals).
#include "lightloc/model/scene_map.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace lightloc::model {
namespace {

TEST(SceneMap, OneCentroidPerCellInKeyOrderWhateverTheInsertionOrder) {
  Eigen::Matrix3Xd points(3, 5);
  points.col(0) = Eigen::Vector3d(0.1, 0.1, 0.1);
  points.col(1) = Eigen::Vector3d(0.3, 0.3, 0.3);   // same 0.5 m cell as col 0
  points.col(2) = Eigen::Vector3d(-0.2, 2.2, 0.4);  // a negative cell
  points.col(3) = Eigen::Vector3d(std::nan(""), 0, 0);
  points.col(4) = Eigen::Vector3d(1e9, 0, 0);  // beyond the grid's range
  SceneMapBuilder a(0.5);
  a.add(points);
  EXPECT_EQ(a.cells(), 2u);
  EXPECT_EQ(a.skipped(), 2u);
  SceneMapBuilder b(0.5);
  b.add(points.rightCols(3));
  b.add(points.leftCols(2));
  const SceneMap ma = a.finish(), mb = b.finish();
  ASSERT_EQ(ma.size(), 2u);
  EXPECT_EQ(ma.points(), mb.points());
  EXPECT_DOUBLE_EQ(ma.voxel(), 0.5);
  bool found_mean = false;
  for (Eigen::Index i = 0; i < 2; ++i) {
    found_mean = found_mean || (ma.points().col(i) - Eigen::Vector3f(0.2f, 0.2f, 0.2f)).norm() < 1e-6f;
  }
  EXPECT_TRUE(found_mean);
  EXPECT_THROW(SceneMapBuilder(0.0), InputError);
  EXPECT_THROW(SceneMapBuilder(std::numeric_limits<double>::infinity()), InputError);
}

TEST(SceneMap, RoundTripsThroughTheModelFileAndRefusesInconsistentMaps) {
  // Zero first: GCC 12 at -O1 does not see the comma initializer fill the matrix it copies below.
  Eigen::Matrix3Xf p = Eigen::Matrix3Xf::Zero(3, 3);
  p << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  const SceneMap map(p, 0.25);
  ops::TensorFile file;
  map.appendTo(file);
  const SceneMap back = SceneMap::read(file, "model.llt");
  EXPECT_EQ(back.points(), p);
  EXPECT_DOUBLE_EQ(back.voxel(), 0.25);

  ops::TensorFile none;
  SceneMap().appendTo(none);
  EXPECT_TRUE(none.tensors.empty());
  EXPECT_TRUE(SceneMap::read(none, "old.llt").empty());  // models made before maps

  ops::TensorFile bad = file;
  bad.metadata["map"]["points"] = 4;
  EXPECT_THROW(SceneMap::read(bad, "model.llt"), InputError);
  bad = file;
  bad.metadata.erase("map");
  EXPECT_THROW(SceneMap::read(bad, "model.llt"), InputError);  // a tensor without its metadata
  bad = file;
  bad.metadata["map"]["voxel_m"] = -1.0;
  EXPECT_THROW(SceneMap::read(bad, "model.llt"), InputError);
  bad = file;
  bad.metadata["map"]["points"] = "three";
  EXPECT_THROW(SceneMap::read(bad, "model.llt"), InputError);
  Eigen::Matrix3Xf nan = p;
  nan(1, 1) = std::nanf("");
  ops::TensorFile nan_file;
  nan_file.tensors.push_back(
      ops::makeNamedTensor("map.points", {3, 3}, std::vector<float>(nan.data(), nan.data() + 9)));
  nan_file.metadata["map"] = {{"points", 3}, {"voxel_m", 0.25}};
  try {
    SceneMap::read(nan_file, "model.llt");
    FAIL() << "a NaN map point was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model.llt"), std::string::npos);
  }
  EXPECT_THROW(SceneMap(nan, 0.25), InputError);
}

}  // namespace
}  // namespace lightloc::model
