// `lightloc simulate`: simulates LiDAR drives through a procedural street along real routes and
// writes a KITTI-layout dataset with its manifest (see docs/simulator.md).
#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/simulation.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace lightloc::cli {

namespace {

struct SimulateArgs {
  std::string scene;
  std::string out;
  std::optional<std::string> sensor;
  std::optional<size_t> frames;
  std::optional<int> rate;
  std::optional<uint64_t> seed;
  std::optional<double> start_m, length_m;
  int threads = 2;
};

int runSimulate(const SimulateArgs& args) {
  data::sim::SceneConfig scene = data::sim::loadSceneConfig(args.scene.empty() ? data::sim::defaultScenePath()
                                                                               : std::filesystem::path(args.scene));
  if (args.sensor) scene.sensor.model = *args.sensor;
  if (args.rate) scene.sensor.rate_hz = *args.rate;
  if (args.seed) scene.seed = *args.seed;
  if (args.start_m) scene.stretch.start_m = *args.start_m;
  if (args.length_m) scene.stretch.length_m = *args.length_m;
  data::sim::SimulationOptions options;
  if (args.frames) options.max_frames = *args.frames;
  options.threads = args.threads;

  const data::sim::Simulation simulation(scene, options);
  std::fprintf(stderr, "simulate: scene %s, sensor %s at %d Hz (%zu rays/scan), %zu drives\n", scene.name.c_str(),
               simulation.sensor().name.c_str(), simulation.sensor().rate_hz,
               simulation.sensor().elevations_deg.size() * simulation.sensor().azimuth_steps,
               simulation.drives().size());
  for (size_t i = 0; i < simulation.drives().size(); ++i) {
    const data::sim::DrivePlan& d = simulation.drives()[i];
    std::fprintf(stderr, "simulate: %s (%s): %zu frames, stations %.1f..%.1f m, %.0f %% of the stretch %.1f..%.1f m\n",
                 d.config.name.c_str(), d.config.role.c_str(), d.frames.size(), d.frames.front().station_m,
                 d.frames.back().station_m, 100.0 * simulation.coveredFraction(i), simulation.stretchFirst(),
                 simulation.stretchLast());
  }
  std::unique_ptr<ProgressBar> bar;  // one progress line per drive
  std::string bar_drive;
  auto progress = [&](const data::sim::SurveyProgress& p) {
    if (!bar || bar_drive != p.drive) {
      bar = std::make_unique<ProgressBar>(p.drive, p.frames_total, "frames");
      bar_drive = p.drive;
    }
    bar->update(p.frames_done, p.elapsed_s);
  };
  const data::sim::SurveySummary summary = data::sim::writeKittiDataset(simulation, args.out, progress);
  std::printf("wrote %zu frames (%.0f points/frame) to %s\n", summary.frames,
              summary.frames ? static_cast<double>(summary.points) / summary.frames : 0.0,
              summary.manifest.string().c_str());
  std::printf("%.1f frames/s (%.1f frames/s ray casting only) on %d threads, %.1f s in all\n",
              summary.framesPerSecond(), summary.scan_seconds > 0 ? summary.frames / summary.scan_seconds : 0.0,
              args.threads, summary.total_seconds);
  return 0;
}

std::function<int()> setupSimulate(CLI::App& app) {
  app.description("Simulate LiDAR drives along real routes and write a KITTI-layout dataset with its manifest");
  auto args = std::make_shared<SimulateArgs>();
  app.add_option("--scene", args->scene, "Scene JSON (default: the shipped data/scenes/default.json)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", args->out, "Output folder for the dataset")->required();
  app.add_option("--sensor", args->sensor, "Sensor model (overrides the scene)")
      ->check(CLI::IsMember({"hdl32", "hdl64", "os0-64"}));
  app.add_option("--frames", args->frames, "At most this many frames per drive")->check(CLI::PositiveNumber);
  app.add_option("--rate", args->rate, "Rotation rate in Hz (overrides the scene)")->check(CLI::IsMember({10, 20}));
  app.add_option("--seed", args->seed, "Random seed (overrides the scene)");
  app.add_option("--start-m", args->start_m, "Start of the stretch, metres along the first drive's route")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--length-m", args->length_m, "Length of the stretch in metres")->check(CLI::PositiveNumber);
  app.add_option("--threads", args->threads, "Worker threads for ray casting")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  return [args] { return runSimulate(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("simulate", setupSimulate);

}  // namespace lightloc::cli
