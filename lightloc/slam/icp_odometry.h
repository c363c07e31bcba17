// Built-in LiDAR odometry: scan-to-map ICP on a voxel-hashed local map in the manner of KISS-ICP
// (Vizzo et al., RA-L 2023). It supplies the "process system" of the SCG Kalman fusion when no
// external SLAM (the paper used LOAM) is available.
#pragma once

#include "lightloc/slam/icp_registration.h"
#include "lightloc/slam/voxel_hash_map.h"

#include <Eigen/Geometry>

#include <vector>

namespace lightloc::slam {

struct IcpConfig {
  double max_range = 100.0;  // Points farther than this from the sensor are dropped [m]; also the map radius.
  double min_range = 0.0;    // Points nearer than this (the vehicle itself) are dropped [m].
  double voxel_size = 1.0;   // Map voxel [m]; KISS-ICP uses max_range / 100.
  int max_points_per_voxel = 20;
  double initial_threshold = 2.0;  // Correspondence threshold [m] until the motion model has samples.
  double min_motion = 0.1;         // Model deviations below this [m] do not update the threshold.
  // The second frame has no velocity to predict from: a sensor already moving several metres per
  // frame (a fast vehicle, sparse frames) starts outside ICP's reach and the constant-velocity
  // model then keeps predicting no motion (measured: the default scene's test drive, 4 m per frame,
  // stayed within 2 m of its start for 200 frames). So that frame is registered from offsets of up
  // to initial_search_m along the sensor's x and y axes, every initial_search_step_m, and the
  // offset whose registration lays most of the scan onto the map wins (0 = no search).
  double initial_search_m = 8.0;
  double initial_search_step_m = 2.0;
  IcpSolverOptions solver;
};

// Adaptive correspondence threshold of KISS-ICP: the running RMS of the constant-velocity model's
// error, where a rotation counts as the displacement it causes at max_range.
class AdaptiveThreshold {
 public:
  AdaptiveThreshold(double initial_threshold, double min_motion, double max_range);
  // Current sigma [m]: the initial threshold until a deviation has been recorded.
  double sigma() const;
  // Records how far the registered pose ended up from the prediction (prediction^-1 * result).
  void update(const Eigen::Isometry3d& model_deviation);

 private:
  double initial_threshold_, min_motion_, max_range_;
  double sum_squared_error_ = 0.0;
  int samples_ = 0;
};

// Owns the local map and the estimated trajectory; poses are sensor-to-world with frame 0 at the origin.
class IcpOdometry {
 public:
  // Throws InputError for non-positive ranges, voxel size, thresholds or iteration counts.
  explicit IcpOdometry(const IcpConfig& config);

  // Registers the next scan (sensor frame; non-finite points, which drivers emit for missing
  // returns, are skipped) and returns its pose. Throws InputError when no point is in range.
  Eigen::Isometry3d registerFrame(const std::vector<Eigen::Vector3f>& points_in_sensor_frame);

  // One pose per registered frame.
  const std::vector<Eigen::Isometry3d>& poses() const { return poses_; }
  // The local map around the latest pose (world frame), e.g. to save or inspect it.
  const VoxelHashMap& localMap() const { return map_; }
  // The validated configuration.
  const IcpConfig& config() const { return config_; }

 private:
  IcpConfig config_;
  VoxelHashMap map_;
  // The second frame's registration, searched over initial offsets (IcpConfig::initial_search_m);
  // sets `guess` to the offset start the winner came from.
  Eigen::Isometry3d registerSecondFrame(const std::vector<Eigen::Vector3d>& source, const Eigen::Isometry3d& last,
                                        double sigma, Eigen::Isometry3d& guess) const;

  AdaptiveThreshold threshold_;
  std::vector<Eigen::Isometry3d> poses_;
};

}  // namespace lightloc::slam
