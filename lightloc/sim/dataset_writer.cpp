// Dataset output through the data layer's writers (pose files, manifest, atomic file writes), so
// that what the simulator writes is exactly what lightloc::data reads back.
#include "lightloc/sim/dataset_writer.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/pose_io.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <set>
#include <string_view>

namespace lightloc::data::sim {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string scanName(size_t frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06zu.bin", frame);
  return name;
}

std::string timesText(const std::vector<PlannedFrame>& frames) {
  std::string text;
  char line[64];
  for (const PlannedFrame& f : frames) {
    std::snprintf(line, sizeof(line), "%.6f\n", f.time_s);
    text += line;
  }
  return text;
}

// Scans left over from an earlier, longer run would be read as extra frames.
void removeStaleScans(const std::filesystem::path& velodyne, size_t frames) {
  std::set<std::string> written;
  for (size_t i = 0; i < frames; ++i) written.insert(scanName(i));
  for (const auto& entry : std::filesystem::directory_iterator(velodyne)) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() == ".bin" && !written.count(name)) std::filesystem::remove(entry.path());
  }
}

nlohmann::json provenance(const Simulation& simulation, const SurveySummary& summary) {
  const SceneConfig& scene = simulation.scene();
  const SensorModel& sensor = simulation.sensor();
  nlohmann::json drives = nlohmann::json::array();
  for (size_t i = 0; i < simulation.drives().size(); ++i) {
    const DrivePlan& d = simulation.drives()[i];
    drives.push_back({{"name", d.config.name},
                      {"role", d.config.role},
                      {"route", d.config.route.file.string()},
                      {"frames", d.frames.size()},
                      {"stations_m", {d.frames.front().station_m, d.frames.back().station_m}},
                      {"stretch_covered", simulation.coveredFraction(i)},
                      {"frame_spacing_m", d.config.frame_spacing_m},
                      {"lateral_offset_m", d.config.lateral_offset_m}});
  }
  return {{"scene", scene.file.string()},
          {"name", scene.name},
          {"seed", scene.seed},
          {"stretch", {{"start_m", scene.stretch.start_m}, {"length_m", scene.stretch.length_m}}},
          {"sensor",
           {{"model", sensor.name},
            {"rate_hz", sensor.rate_hz},
            {"beams", sensor.elevations_deg.size()},
            {"azimuth_steps", sensor.azimuth_steps},
            {"range_max_m", sensor.range_max_m},
            {"range_noise_m", sensor.range_noise_m},
            {"dropout", sensor.dropout},
            {"height_m", scene.sensor.height_m}}},
          {"world_origin", {simulation.origin().x(), simulation.origin().y(), simulation.origin().z()}},
          {"drives", drives},
          {"warnings", simulation.warnings()},
          {"points", summary.points}};
}

}  // namespace

SurveySummary writeKittiDataset(const Simulation& simulation, const std::filesystem::path& out,
                                const ProgressCallback& progress) {
  const Clock::time_point start = Clock::now();
  SurveySummary summary;
  size_t total = 0;
  for (const DrivePlan& d : simulation.drives()) total += d.frames.size();

  Manifest manifest;
  manifest.name = simulation.scene().name;
  manifest.sensor = simulation.sensor().name;
  manifest.voxel_size = 0.25;
  double loop_seconds = 0.0;
  for (size_t drive = 0; drive < simulation.drives().size(); ++drive) {
    const DrivePlan& plan = simulation.drives()[drive];
    const std::filesystem::path folder = std::filesystem::absolute(out) / plan.config.name;
    const std::filesystem::path velodyne = folder / "velodyne";
    std::error_code error;
    std::filesystem::create_directories(velodyne, error);
    if (error) throw InputError(velodyne.string() + ": cannot create the output folder: " + error.message());

    const DriveScanner scanner(simulation, drive);
    const Clock::time_point loop_start = Clock::now();
    std::vector<Eigen::Isometry3d> poses;
    for (size_t frame = 0; frame < plan.frames.size(); ++frame) {
      const Clock::time_point scan_start = Clock::now();
      const std::vector<float> points = scanner.scan(frame);
      summary.scan_seconds += secondsSince(scan_start);
      writeFileAtomically(velodyne / scanName(frame), std::string_view(reinterpret_cast<const char*>(points.data()),
                                                                       points.size() * sizeof(float)));
      poses.push_back(simulation.routeFramePose(drive, frame));
      summary.points += points.size() / 4;
      ++summary.frames;
      if (progress) progress({plan.config.name, summary.frames, total, secondsSince(start)});
    }
    loop_seconds += secondsSince(loop_start);
    removeStaleScans(velodyne, plan.frames.size());
    writeKittiPoses(folder / "poses.txt", poses);
    writeFileAtomically(folder / "times.txt", timesText(plan.frames));

    SequenceSpec spec;
    spec.name = plan.config.name;
    spec.path = folder;
    spec.format = "kitti";
    spec.options = {{"pose_frame", "sensor"}};
    (plan.config.role == "train" ? manifest.train : manifest.test).push_back(spec);
  }
  summary.loop_seconds = loop_seconds;
  summary.manifest = std::filesystem::absolute(out) / "manifest.json";
  writeManifest(manifest, summary.manifest);
  summary.total_seconds = secondsSince(start);
  writeFileAtomically(std::filesystem::absolute(out) / "simulation.json",
                      provenance(simulation, summary).dump(2) + "\n");
  return summary;
}

}  // namespace lightloc::data::sim
