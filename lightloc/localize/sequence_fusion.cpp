// The localize-and-fuse pipeline of `lightloc fuse`, moved out of the command so that tests call
// the code the command runs.
#include "lightloc/localize/sequence_fusion.h"

#include "base/error.h"
#include "lightloc/slam/icp_odometry.h"

#include <cmath>

namespace lightloc::localize {

namespace {

// Pearson correlation of two equally long series (NaN when either is constant or empty).
double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// `frames` with poses[i] as each frame's pose.
std::vector<TrajectoryFrame> withPoses(std::vector<TrajectoryFrame> frames,
                                       const std::vector<Eigen::Isometry3d>& poses) {
  for (size_t i = 0; i < frames.size(); ++i) frames[i].sensor_to_world = poses[i];
  return frames;
}

}  // namespace

std::vector<TrajectoryFrame> SequenceFusion::fusedFrames() const { return withPoses(frames, fused); }
std::vector<TrajectoryFrame> SequenceFusion::odometryFrames() const { return withPoses(frames, odometry); }

slam::PositionMeasurement fusionMeasurement(const TrajectoryFrame& frame, FusionMeasurementKind kind) {
  slam::PositionMeasurement m;
  // Nothing to fuse when the localizer did not run or could not read the scan.
  if (!frame.localization || frame.localization->status == LocalizationStatus::kUnreadable) return m;
  const LocalizationResult& r = *frame.localization;
  if (kind == FusionMeasurementKind::kPose) {
    m.centre = r.sensor_to_world.translation();
    // The refinement's fitness where it ran: it separates right from wrong poses best (every
    // right BALM pose refines to 0.77 or more, docs/localization.md); else the map overlap.
    m.confidence = r.refine_fitness >= 0 ? r.refine_fitness : r.map_overlap >= 0 ? r.map_overlap : r.confidence;
    m.valid = r.ok();
    if (m.valid) m.orientation = Eigen::Quaterniond(r.sensor_to_world.rotation());
  } else {
    // The classifier's output exists even when the pose solver failed.
    m.centre = r.hierarchical ? r.fine_centre : r.class_centre;
    m.confidence = r.hierarchical ? r.hierarchical_confidence : r.confidence;
    m.valid = true;
  }
  return m;
}

SequenceFusion fuseLocalizedSequence(const std::string& name, std::vector<TrajectoryFrame> frames,
                                     std::vector<Eigen::Isometry3d> truth, std::vector<Eigen::Isometry3d> odometry,
                                     const SequenceFusionOptions& options) {
  if (frames.empty()) throw InputError(name + ": no frame to fuse");
  if (odometry.size() != frames.size() || truth.size() != frames.size()) {
    throw InputError(name + ": " + std::to_string(odometry.size()) + " odometry poses and " +
                     std::to_string(truth.size()) + " ground-truth poses for " + std::to_string(frames.size()) +
                     " frames (one each per frame)");
  }
  SequenceFusion out;
  // Odometry starts at the ground-truth pose of frame 0, as the paper's filter starts from a known pose.
  const Eigen::Isometry3d anchor = truth.front() * odometry.front().inverse();
  for (Eigen::Isometry3d& p : odometry) p = anchor * p;
  if (options.drift) odometry = slam::addDrift(odometry, *options.drift);

  out.measurements.resize(frames.size());
  out.centre_error.resize(frames.size());
  std::vector<double> confidence;
  for (size_t i = 0; i < frames.size(); ++i) {
    out.measurements[i] = fusionMeasurement(frames[i], options.measurements);
    if (!options.fuse_orientation) out.measurements[i].orientation.reset();
    out.centre_error[i] = (out.measurements[i].centre - truth[i].translation()).norm();
    confidence.push_back(out.measurements[i].confidence);
    out.measurements_above_gate += out.measurements[i].confidence >= options.fusion.kalman.min_confidence ? 1 : 0;
  }
  out.fused = slam::fuseTrajectory(odometry, out.measurements, options.fusion);
  out.odometry_error = slam::positionErrors(odometry, truth);
  out.fused_error = slam::positionErrors(out.fused, truth);
  out.odometry_mean_error_m = slam::meanPositionError(odometry, truth);
  out.fused_mean_error_m = slam::meanPositionError(out.fused, truth);
  out.error_confidence_correlation = correlation(out.centre_error, confidence);
  out.frames = std::move(frames);
  out.truth = std::move(truth);
  out.odometry = std::move(odometry);
  return out;
}

SequenceFusion fuseSequence(Localizer& localizer, const SelectedFrames& selected,
                            std::vector<Eigen::Isometry3d> odometry, const SequenceFusionOptions& options,
                            const FrameProgress& progress) {
  std::vector<Eigen::Isometry3d> truth;
  for (const data::FrameInfo& info : selected.sequence.frames()) truth.push_back(info.sensor_to_world);
  return fuseLocalizedSequence(selected.sequence.name(), localizeSequence(localizer, selected, progress),
                               std::move(truth), std::move(odometry), options);
}

std::vector<Eigen::Isometry3d> sequenceOdometry(const std::string& source, const SelectedFrames& selected,
                                                const FrameProgress& progress) {
  std::vector<Eigen::Isometry3d> poses;
  if (source == "icp") {
    slam::IcpOdometry icp{slam::IcpConfig{}};
    for (size_t i = 0; i < selected.sequence.size(); ++i) {
      const data::PointCloud cloud = selected.sequence.loadPoints(i);
      std::vector<Eigen::Vector3f> xyz;
      xyz.reserve(cloud.points.size());
      for (const Eigen::Vector4f& p : cloud.points) xyz.push_back(p.head<3>());
      poses.push_back(icp.registerFrame(xyz));
      if (progress) progress(i + 1, selected.sequence.size());
    }
    return poses;
  }
  for (const TrajectoryFrame& f : readTrajectoryForSequence(source, selected)) {
    if (!f.sensor_to_world) {
      throw InputError("odometry " + source + " has no pose for frame " + std::to_string(f.frame) + " of " +
                       selected.sequence.name() + " (odometry must cover every frame)");
    }
    poses.push_back(*f.sensor_to_world);
  }
  return poses;
}

}  // namespace lightloc::localize
