// Drive sampling by distance, so that standstills (traffic lights) do not pile up frames.
// Samples are matched to the reference route pass by pass rather than by the globally nearest
// point: where a route comes back to a place (a loop closing, a figure eight, an out-and-back), a
// sample shifted sideways can lie closer to the other visit than to its own, and a global match
// would jump there, out of the stretch, and cut the drive.
#include "lightloc/sim/drive_plan.h"

#include "base/error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lightloc::data::sim {

namespace {

// A sample farther than this from the reference route is on another street.
constexpr double kMaxOffRouteM = 15.0;
constexpr double kMinFrameGapS = 1e-3;
// How far a pass's station may move back (jitter) or beyond two frame spacings forward between
// consecutive samples; visits of one place are hundreds of metres apart in station.
constexpr double kStationSlackM = 2.0;
// Runs of the drive along the stretch at least this fraction of the longest count as whole passes.
constexpr double kNearlyLongest = 0.9;

Eigen::Isometry3d levelPose(const Eigen::Vector3d& position, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d x = forward.normalized();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitZ().cross(x).normalized();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << x, y, x.cross(y);
  pose.translation() = position;
  return pose;
}

// One sample of the drive matched to one place of the reference.
struct Match {
  double u = 0.0;  // arc length on the drive's path
  PathProjection on_reference;
};

// Consecutive samples of the drive following one pass of the reference.
struct Pass {
  size_t first_sample = 0;
  std::vector<Match> matches;
  size_t endSample() const { return first_sample + matches.size(); }
};

// Every pass of the drive along the reference, in the reference's direction of travel.
std::vector<Pass> tracePasses(const DriveConfig& config, const ArcPath& path, const ArcPath& reference) {
  std::vector<Pass> passes;
  std::vector<size_t> open;  // passes that matched the previous sample
  size_t sample = 0;
  for (double u = 0.0; u <= path.length(); u += config.frame_spacing_m, ++sample) {
    const Eigen::Vector3d p = path.position(u) + config.lateral_offset_m * path.left(u);
    const Eigen::Vector2d heading = path.tangent(u).head<2>();
    std::vector<size_t> next_open;
    for (const PathProjection& candidate : reference.projectAll(p.head<2>(), kMaxOffRouteM)) {
      if (reference.tangent(candidate.s).head<2>().dot(heading) <= 0.0) continue;  // driven the other way
      size_t best = passes.size();
      double best_gap = std::numeric_limits<double>::infinity();
      for (const size_t k : open) {
        if (passes[k].endSample() != sample) continue;  // already took a candidate of this sample
        const double ds = candidate.s - passes[k].matches.back().on_reference.s;
        if (ds < -kStationSlackM || ds > 2.0 * config.frame_spacing_m + kStationSlackM) continue;
        if (std::abs(ds - config.frame_spacing_m) < best_gap)
          best_gap = std::abs(ds - config.frame_spacing_m), best = k;
      }
      if (best == passes.size()) passes.push_back({sample, {}});
      passes[best].matches.push_back({u, candidate});
      next_open.push_back(best);
    }
    open = std::move(next_open);
  }
  return passes;
}

}  // namespace

DrivePlan planDrive(const DriveConfig& config, const ArcPath& path, const StreetLayout& layout, double s_first,
                    double s_last, double sensor_height_m, size_t max_frames, const std::string& where) {
  // Runs of matches inside the stretch. A route that comes back over the whole stretch gives runs
  // as long as the drive's own (its first lap matched to the second, say); of the runs that are
  // nearly the longest, the one whose sideways offset is closest to the drive's own wins.
  struct Run {
    const Match* first;
    size_t length;
    double deviation;  // mean |lateral - lateral_offset_m|
  };
  std::vector<Run> runs;
  const std::vector<Pass> passes = tracePasses(config, path, layout.reference());
  size_t longest = 0;
  for (const Pass& pass : passes) {
    const auto inside = [&](size_t k) {
      const double s = pass.matches[k].on_reference.s;
      return s >= s_first && s <= s_last;
    };
    for (size_t i = 0; i < pass.matches.size(); ++i) {
      if (!inside(i)) continue;
      Run run{&pass.matches[i], 0, 0.0};
      for (; i < pass.matches.size() && inside(i); ++i, ++run.length) {
        run.deviation += std::abs(pass.matches[i].on_reference.lateral - config.lateral_offset_m);
      }
      run.deviation /= static_cast<double>(run.length);
      longest = std::max(longest, run.length);
      runs.push_back(run);
    }
  }
  const Match* run = nullptr;
  size_t run_length = 0;
  double run_deviation = std::numeric_limits<double>::infinity();
  for (const Run& r : runs) {  // in order of the passes' first samples: the earliest of equals wins
    if (static_cast<double>(r.length) < kNearlyLongest * static_cast<double>(longest)) continue;
    if (r.deviation < run_deviation) run = r.first, run_length = r.length, run_deviation = r.deviation;
  }
  if (!run || max_frames == 0) {
    throw InputError(where + ": drive \"" + config.name + "\" (" + config.route.file.string() +
                     ") never passes the stretch " + std::to_string(s_first) + ".." + std::to_string(s_last) +
                     " m of the first drive's route in its direction of travel");
  }
  DrivePlan plan{config, {}};
  for (size_t k = 0; k < std::min(run_length, max_frames); ++k) {
    const Match& match = run[k];
    Eigen::Vector3d p = path.position(match.u) + config.lateral_offset_m * path.left(match.u);
    p.z() = layout.groundHeight(p.head<2>(), match.on_reference) + sensor_height_m;
    PlannedFrame frame;
    frame.sensor_to_world = levelPose(p, path.tangent(match.u));
    frame.time_s = path.time(match.u);
    frame.station_m = match.on_reference.s;
    plan.frames.push_back(frame);
  }
  const double t0 = plan.frames.front().time_s;
  for (size_t i = 0; i < plan.frames.size(); ++i) {
    double t = plan.frames[i].time_s - t0;
    if (i > 0) t = std::max(t, plan.frames[i - 1].time_s + kMinFrameGapS);
    plan.frames[i].time_s = t;
  }
  return plan;
}

}  // namespace lightloc::data::sim
