// Trajectory and per-frame table writers for `lightloc localize` and `lightloc eval`.
#include "lightloc/localize/trajectory_output.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/pose_io.h"
#include "lightloc/data/text_lines.h"

#include <Eigen/Geometry>

namespace lightloc::localize {

namespace {

const char* kCsvHeader =
    "frame,timestamp,status,tx,ty,tz,qx,qy,qz,qw,inlier_ratio,inliers,correspondences,input_voxels,"
    "predicted_class,confidence,searched_class,true_class,true_class_rank,map_overlap,classes_searched,refined,refine_"
    "fitness,hypotheses_refined,hypothesis_switched,map_searched,map_search_switched,truth_fitness,voxelize_ms,encoder_"
    "ms,heads_ms,solver_ms,total_ms,position_error_m,"
    "orientation_error_deg,failure\n";

// RFC 4180 quoting: failure reasons are free text and may hold commas or quotes.
std::string csvQuoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

void appendNumber(std::string& row, double value) {
  row += ',';
  row += data::formatDouble(value);
}

// 1 for the most probable class: one more than the classes strictly more probable.
std::size_t classRank(const std::vector<float>& score, uint32_t c) {
  std::size_t above = 0;
  for (float p : score) above += p > score[c] ? 1 : 0;
  return above + 1;
}

void appendEmpty(std::string& row, int count) { row.append(static_cast<size_t>(count), ','); }

std::string csvRow(const TrajectoryFrame& f) {
  std::string row = std::to_string(f.frame);
  appendNumber(row, f.timestamp);
  row += ',' + frameStatus(f);
  if (f.sensor_to_world) {
    const Eigen::Vector3d t = f.sensor_to_world->translation();
    Eigen::Quaterniond q(f.sensor_to_world->rotation());
    if (q.w() < 0) q.coeffs() = -q.coeffs();  // the TUM writer's sign, so both files agree
    for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) appendNumber(row, v);
  } else {
    appendEmpty(row, 7);
  }
  if (f.localization) {
    const LocalizationResult& r = *f.localization;
    appendNumber(row, r.inlier_ratio);
    row += ',' + std::to_string(r.inliers) + ',' + std::to_string(r.correspondences) + ',' +
           std::to_string(r.input_voxels) + ',' + std::to_string(r.predicted_class);
    appendNumber(row, r.confidence);
    row += ',' + std::to_string(r.searched_class) + ',';
    if (f.true_class) {
      row += std::to_string(*f.true_class) + ',';
      if (*f.true_class < r.class_probabilities.size())
        row += std::to_string(classRank(r.class_probabilities, *f.true_class));
    } else {
      row += ',';
    }
    row += ',';
    if (r.map_overlap >= 0) row += data::formatDouble(r.map_overlap);
    row += ',';
    if (r.classes_searched > 0) row += std::to_string(r.classes_searched);
    row += std::string(",") + (r.refined ? "1" : "0") + ',';
    if (r.refine_fitness >= 0) row += data::formatDouble(r.refine_fitness);
    row += ',' + std::to_string(r.hypotheses_refined) + ',' + (r.hypothesis_switched ? "1" : "0") + ',' +
           (r.map_searched ? "1" : "0") + ',' + (r.map_search_switched ? "1" : "0") + ',';
    if (r.truth_fitness >= 0) row += data::formatDouble(r.truth_fitness);
    for (double v : {r.times.voxelize_ms, r.times.encoder_ms, r.times.heads_ms, r.times.solver_ms, r.times.total()}) {
      appendNumber(row, v);
    }
  } else {
    appendEmpty(row, 23);
  }
  if (f.error) {
    appendNumber(row, f.error->position_m);
    appendNumber(row, f.error->orientation_deg);
  } else {
    appendEmpty(row, 2);
  }
  row += ',';
  if (f.localization && !f.localization->ok()) row += csvQuoted(f.localization->failure);
  return row + '\n';
}

TrajectoryFiles writePoses(const std::filesystem::path& dir, const std::string& name, const std::string& tag,
                           const std::vector<TrajectoryFrame>& frames,
                           const std::vector<Eigen::Isometry3d>* ground_truth) {
  std::vector<Eigen::Isometry3d> kitti;
  std::vector<data::StampedPose> tum;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].sensor_to_world) continue;
    const Eigen::Isometry3d& pose = ground_truth ? (*ground_truth)[i] : *frames[i].sensor_to_world;
    kitti.push_back(pose);
    tum.push_back({frames[i].timestamp, pose});
  }
  TrajectoryFiles files{sequenceOutputPath(dir, name, tag + ".kitti.txt"),
                        sequenceOutputPath(dir, name, tag + ".tum.txt")};
  data::writeKittiPoses(files.kitti, kitti);
  data::writeTumPoses(files.tum, tum);
  return files;
}

}  // namespace

std::string frameStatus(const TrajectoryFrame& frame) {
  if (frame.localization) return statusName(frame.localization->status);
  return frame.sensor_to_world ? "ok" : "missing";
}

std::filesystem::path sequenceOutputPath(const std::filesystem::path& dir, const std::string& sequence,
                                         const std::string& suffix) {
  const std::filesystem::path name(sequence);
  if (sequence.empty() || name.has_parent_path() || sequence == "." || sequence == "..") {
    throw InputError("sequence name '" + sequence + "' cannot name an output file (it must be a plain file name)");
  }
  return dir / (sequence + suffix);
}

TrajectoryFiles writeTrajectories(const std::filesystem::path& dir, const std::string& name,
                                  const std::vector<TrajectoryFrame>& frames, const std::string& tag) {
  return writePoses(dir, name, tag, frames, nullptr);
}

TrajectoryFiles writeGroundTruthTrajectories(const std::filesystem::path& dir, const std::string& name,
                                             const std::vector<TrajectoryFrame>& frames,
                                             const std::vector<Eigen::Isometry3d>& poses) {
  if (poses.size() != frames.size()) {
    throw Error("writeGroundTruthTrajectories: " + std::to_string(poses.size()) + " poses for " +
                std::to_string(frames.size()) + " frames");
  }
  return writePoses(dir, name, ".gt", frames, &poses);
}

void writeFrameCsv(const std::filesystem::path& path, const std::vector<TrajectoryFrame>& frames) {
  std::string text = kCsvHeader;
  for (const TrajectoryFrame& f : frames) text += csvRow(f);
  writeFileAtomically(path, text);
}

}  // namespace lightloc::localize
