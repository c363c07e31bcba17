// `lightloc fuse`: SLAM drift correction (paper Sec. 3.2). Odometry (any SLAM's KITTI or TUM
// poses, or the built-in ICP odometry on the scans) is fused by the Kalman filter of Eq. 3-5 with
// the model's predicted (fine) cluster centre and its confidence per frame; writes the fused
// trajectory, metrics, a per-frame CSV and plots, and prints odometry-only next to fused error.
#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/output_files.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/evaluation_report.h"
#include "lightloc/localize/localizer.h"
#include "lightloc/localize/sequence_fusion.h"
#include "lightloc/localize/sequence_localization.h"
#include "lightloc/localize/svg_plot.h"
#include "lightloc/localize/trajectory_output.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/slam/kalman_fusion.h"
#include "lightloc/slam/trajectory_tools.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"
#include "tools/lightloc/sequence_options.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

namespace lightloc::cli {

namespace {

struct FuseArgs {
  SequenceOptions seq;  // --manifest, --split, --sequence, --solver, --seed
  std::string model, odometry, out, drift;
  double gate = 0.0;
  double process_per_metre = 0.05;
  bool position_only = false;           // --measurements pose: do not fuse the localized orientation
  std::string measurements = "centre";  // what the filter fuses: cluster centres (the paper) or poses
};

// "--drift YAW[,SCALE]": heading bias [rad per metre] and relative step-length error.
slam::DriftOptions parseDrift(const std::string& text) {
  slam::DriftOptions d;
  std::istringstream in(text);
  char comma = 0;
  if (!(in >> d.yaw_bias_per_metre) || ((in >> comma) && (comma != ',' || !(in >> d.scale_error))) || !in.eof() ||
      !std::isfinite(d.yaw_bias_per_metre) || !std::isfinite(d.scale_error)) {
    throw InputError("--drift: expected YAW_PER_METRE[,SCALE_ERROR] (e.g. 0.002,0.05), got '" + text + "'");
  }
  return d;
}

// Per-frame table: errors of the odometry and the fused pose, and the measurement used.
void writeFuseCsv(const std::filesystem::path& path, const std::vector<localize::TrajectoryFrame>& frames,
                  const std::vector<double>& odometry_error, const std::vector<double>& fused_error,
                  const std::vector<slam::PositionMeasurement>& measurements, const std::vector<double>& centre_error) {
  std::ostringstream out;
  out << "frame,timestamp,odometry_error_m,fused_error_m,confidence,centre_error_m,measurement\n";
  for (size_t i = 0; i < frames.size(); ++i) {
    out << frames[i].frame << ',' << frames[i].timestamp << ',' << odometry_error[i] << ',' << fused_error[i] << ','
        << measurements[i].confidence << ',' << centre_error[i] << ',' << (measurements[i].valid ? 1 : 0) << '\n';
  }
  writeFileAtomically(path, out.str());
}

// The paper's Fig. 3a: the predicted centre's position error against its confidence.
void writeConfidencePlot(const std::filesystem::path& path, const std::string& name,
                         const std::vector<slam::PositionMeasurement>& measurements,
                         const std::vector<double>& centre_error) {
  localize::PlotSpec plot;
  plot.title = name + ": cluster-centre error against confidence";
  plot.x_label = "confidence c = p1 * p2";
  plot.y_label = "position error of the predicted centre [m]";
  localize::PlotSeries points;
  points.style = localize::SeriesStyle::kScatter;
  for (size_t i = 0; i < measurements.size(); ++i)
    points.points.emplace_back(measurements[i].confidence, centre_error[i]);
  plot.series.push_back(points);
  plot.x_range = Eigen::Vector2d(0.0, 1.0);
  localize::writeSvg(path, plot);
}

// Odometry, fused and ground-truth x-y paths in one figure.
void writePathPlot(const std::filesystem::path& path, const std::string& name,
                   const std::vector<Eigen::Isometry3d>& odometry, const std::vector<Eigen::Isometry3d>& fused,
                   const std::vector<Eigen::Isometry3d>& truth) {
  localize::PlotSpec plot;
  plot.title = name + ": odometry, fused and ground truth";
  plot.x_label = "x [m]";
  plot.y_label = "y [m]";
  plot.equal_aspect = true;
  const Eigen::Vector3d origin = truth.front().translation();
  auto series = [&](const std::string& label, const std::vector<Eigen::Isometry3d>& poses, localize::Rgb color) {
    localize::PlotSeries s;
    s.name = label;
    s.color = color;
    for (const auto& p : poses) s.points.emplace_back((p.translation() - origin).head<2>());
    plot.series.push_back(s);
  };
  series("ground truth", truth, {0, 0, 0});
  series("odometry", odometry, {214, 39, 40});
  series("fused", fused, {31, 119, 180});
  localize::writeSvg(path, plot);
}

int runFuse(const FuseArgs& args) {
  if (!(args.gate >= 0.0 && args.gate <= 1.0)) throw InputError("--gate: must lie in [0, 1]");
  if (args.odometry != "icp" && !std::filesystem::is_regular_file(args.odometry)) {
    throw InputError("--odometry: " + args.odometry + " is neither 'icp' nor an existing pose file");
  }
  std::optional<slam::DriftOptions> drift;
  if (!args.drift.empty()) drift = parseDrift(args.drift);
  const data::Manifest manifest = data::readManifest(args.seq.manifest);
  const std::vector<data::SequenceSpec> specs = localize::selectSequences(manifest, args.seq.split, args.seq.sequence);
  localize::Localizer localizer(rt::ContextOptions::fromEnvironment(), args.model, localizerOptions(args.seq));
  const bool hierarchical = localizer.model().hierarchical();
  std::fprintf(stderr, "fuse: model %s (%s classification) on %s\n", args.model.c_str(),
               hierarchical ? "hierarchical" : "level-1 only", localizer.context().description().name.c_str());
  data::createOutputFolder(args.out, "--out");

  slam::FusionOptions fusion;
  fusion.kalman.min_confidence = args.gate;
  fusion.kalman.process_variance_per_metre = args.process_per_metre;
  localize::EvaluationReport fused_report, odometry_report;
  nlohmann::json summary = nlohmann::json::object();
  std::printf("%-24s %8s %14s %12s %10s %12s\n", "sequence", "frames", "odometry [m]", "fused [m]", "better",
              "corr(e, c)");
  localize::SequenceFusionOptions options;
  options.fusion = fusion;
  options.drift = drift;
  options.measurements =
      args.measurements == "pose" ? localize::FusionMeasurementKind::kPose : localize::FusionMeasurementKind::kCentre;
  options.fuse_orientation = !args.position_only;
  for (const data::SequenceSpec& spec : specs) {
    const localize::SelectedFrames selected = localize::selectFrames(data::openSequence(spec), {});
    std::vector<Eigen::Isometry3d> odometry;
    {
      std::optional<ProgressBar> icp_bar;  // only the built-in ICP takes long enough to show one
      if (args.odometry == "icp") icp_bar.emplace(spec.name + " icp", selected.sequence.size(), "frames");
      const auto start = std::chrono::steady_clock::now();
      odometry = localize::sequenceOdometry(args.odometry, selected, [&](size_t d, size_t) {
        if (icp_bar)
          icp_bar->update(d, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      });
    }
    ProgressBar bar(spec.name + " classify", selected.sequence.size(), "frames");
    const auto start = std::chrono::steady_clock::now();
    const localize::SequenceFusion r =
        localize::fuseSequence(localizer, selected, std::move(odometry), options, [&](size_t d, size_t) {
          bar.update(d, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        });

    std::vector<localize::TrajectoryFrame> fused_frames = r.fusedFrames(), odometry_frames = r.odometryFrames();
    fused_report.addSequence(spec.name, fused_frames, r.truth);
    odometry_report.addSequence(spec.name, odometry_frames, r.truth);
    localize::writeTrajectories(args.out, spec.name, fused_frames);
    localize::writeTrajectories(args.out, spec.name, odometry_frames, ".odometry");
    localize::writeGroundTruthTrajectories(args.out, spec.name, fused_frames, r.truth);
    writeFuseCsv(localize::sequenceOutputPath(args.out, spec.name, ".fuse.csv"), r.frames, r.odometry_error,
                 r.fused_error, r.measurements, r.centre_error);
    writeConfidencePlot(localize::sequenceOutputPath(args.out, spec.name, ".confidence.svg"), spec.name, r.measurements,
                        r.centre_error);
    writePathPlot(localize::sequenceOutputPath(args.out, spec.name, ".fused.svg"), spec.name, r.odometry, r.fused,
                  r.truth);

    const double odo = r.odometry_mean_error_m, fus = r.fused_mean_error_m, corr = r.error_confidence_correlation;
    summary[spec.name] = {
        {"frames", r.frames.size()},
        {"odometry_mean_error_m", odo},
        {"fused_mean_error_m", fus},
        {"improvement", odo > 0 ? 1.0 - fus / odo : 0.0},
        {"measurements_above_gate", r.measurements_above_gate},
        {"centre_error_confidence_correlation", std::isfinite(corr) ? nlohmann::json(corr) : nlohmann::json()}};
    std::printf("%-24s %8zu %14.3f %12.3f %9.1f%% %12.3f\n", spec.name.c_str(), r.frames.size(), odo, fus,
                odo > 0 ? 100.0 * (1.0 - fus / odo) : 0.0, corr);
  }

  nlohmann::json json = {{"manifest", args.seq.manifest},
                         {"split", args.seq.split},
                         {"model", args.model},
                         {"hierarchical", hierarchical},
                         {"odometry", args.odometry},
                         {"drift", args.drift.empty() ? nlohmann::json() : nlohmann::json(args.drift)},
                         {"gate", args.gate},
                         {"sequences", summary},
                         {"fused", fused_report.toJson()},
                         {"odometry_only", odometry_report.toJson()}};
  const std::filesystem::path metrics = std::filesystem::path(args.out) / "metrics.json";
  writeFileAtomically(metrics, json.dump(2) + "\n");
  for (const std::filesystem::path& plot : fused_report.writePlots(args.out))
    std::printf("plot: %s\n", plot.string().c_str());
  std::printf("metrics: %s\n", metrics.string().c_str());
  std::printf(
      "per sequence in %s: <name>.kitti.txt/.tum.txt (fused), .odometry.kitti.txt/.tum.txt, .gt.*, "
      ".fuse.csv, .fused.svg, .confidence.svg\n",
      args.out.c_str());
  return 0;
}

std::function<int()> setupFuse(CLI::App& app) {
  app.description("Correct odometry drift with the model's cluster centres (Kalman filter, paper Sec. 3.2)");
  auto args = std::make_shared<FuseArgs>();
  addSequenceOptions(app, args->seq, false);
  app.add_option("--model", args->model, "Model file (hierarchical: fine centres and c = p1 * p2)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--odometry", args->odometry,
                 "KITTI or TUM pose file of any SLAM / odometry, or 'icp' for the built-in scan-to-map ICP")
      ->required();
  app.add_option("--drift", args->drift,
                 "Add artificial drift to the odometry (demonstrations): YAW_PER_METRE[,SCALE_ERROR], e.g. 0.002,0.05");
  app.add_option("--measurements", args->measurements,
                 "What the filter fuses with the odometry: centre (the classifier's cluster centre and confidence, the "
                 "paper's Sec. 3.2) or pose (the localized position and orientation, confidence = the refinement's "
                 "fitness, else the map overlap for memory models)")
      ->capture_default_str()
      ->check(CLI::IsMember({"centre", "pose"}));
  app.add_flag("--position-only", args->position_only,
               "With --measurements pose: fuse the position only, the orientation follows the odometry (the paper's "
               "filter)");
  app.add_option("--gate", args->gate, "Skip measurements with a confidence below this")->capture_default_str();
  app.add_option("--process-noise", args->process_per_metre, "Process variance per metre of motion [m^2/m]")
      ->capture_default_str();
  app.add_option("--out", args->out, "Output folder")->required();
  return [args] { return runFuse(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("fuse", setupFuse);

}  // namespace lightloc::cli
