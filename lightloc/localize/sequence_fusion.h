// Drift correction of one sequence (paper Sec. 3.2) as a library call: localize every frame, turn
// each result into a position measurement (the classifier's cluster centre, or the localized
// position), anchor the odometry at frame 0's ground truth, optionally drift it (demonstrations),
// fuse the two with the Kalman filter and measure both against the ground truth. It lives in
// localize/ because it needs the Localizer and the filter: slam/ is a leaf that depends on Eigen
// only, so localize/ may use it (docs/architecture.md), never the reverse.
#pragma once

#include "lightloc/localize/localizer.h"
#include "lightloc/localize/sequence_localization.h"
#include "lightloc/localize/trajectory_output.h"
#include "lightloc/slam/kalman_fusion.h"
#include "lightloc/slam/trajectory_tools.h"

#include <Eigen/Geometry>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::localize {

// What the filter fuses with the odometry.
enum class FusionMeasurementKind {
  kCentre,  // the (fine) cluster centre and the classifier's confidence: the paper's Sec. 3.2
  kPose     // the localized pose (position and orientation); confidence = the refinement's fitness,
            // else the map overlap (memory models), else the classifier's
};

struct SequenceFusionOptions {
  slam::FusionOptions fusion;
  FusionMeasurementKind measurements = FusionMeasurementKind::kCentre;
  std::optional<slam::DriftOptions> drift;  // added to the anchored odometry when set
  // kPose: also fuse the localized orientation (false: position only, the orientation follows
  // the odometry as in the paper's filter).
  bool fuse_orientation = true;
};

// Everything the fusion of one sequence gives, one entry per frame in each vector.
struct SequenceFusion {
  std::vector<TrajectoryFrame> frames;      // the localizer's frames
  std::vector<Eigen::Isometry3d> truth;     // ground truth of the sequence
  std::vector<Eigen::Isometry3d> odometry;  // anchored at truth[0], drift added
  std::vector<Eigen::Isometry3d> fused;
  std::vector<slam::PositionMeasurement> measurements;
  std::vector<double> centre_error, odometry_error, fused_error;  // metres, against truth
  double odometry_mean_error_m = 0.0, fused_mean_error_m = 0.0;
  std::size_t measurements_above_gate = 0;    // confidence >= the filter's min_confidence
  double error_confidence_correlation = 0.0;  // Pearson r of centre_error and confidence; NaN if undefined

  // `frames` with the fused (or the odometry) poses, for the trajectory writers and reports.
  std::vector<TrajectoryFrame> fusedFrames() const;
  std::vector<TrajectoryFrame> odometryFrames() const;
};

// The measurement of one frame: invalid when the localizer did not run on it or could not read its
// scan, and for kPose when it found no pose.
slam::PositionMeasurement fusionMeasurement(const TrajectoryFrame& frame, FusionMeasurementKind kind);

// The fusion of frames already localized; `odometry` has one pose per frame (InputError naming
// `name` otherwise), in its own frame: it is anchored at truth[0] here.
SequenceFusion fuseLocalizedSequence(const std::string& name, std::vector<TrajectoryFrame> frames,
                                     std::vector<Eigen::Isometry3d> truth, std::vector<Eigen::Isometry3d> odometry,
                                     const SequenceFusionOptions& options);

// Localizes every frame of `selected` (localizeSequence), then fuseLocalizedSequence with the
// sequence's ground truth.
SequenceFusion fuseSequence(Localizer& localizer, const SelectedFrames& selected,
                            std::vector<Eigen::Isometry3d> odometry, const SequenceFusionOptions& options,
                            const FrameProgress& progress = {});

// Odometry of every frame of `selected`: "icp" runs the built-in ICP odometry on the scans,
// anything else is read as a KITTI or TUM pose file (InputError naming it for a missing frame).
std::vector<Eigen::Isometry3d> sequenceOdometry(const std::string& source, const SelectedFrames& selected,
                                                const FrameProgress& progress = {});

}  // namespace lightloc::localize
