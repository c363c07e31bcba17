// Entry point of the `lightloc` CLI: builds the sub-commands registered by commands/*.cpp,
// parses the command line and maps errors to exit codes (2 bad input, 3 device, 1 other).
#include "base/error.h"
#include "lightloc/parallel/communicator.h"
#include "tools/lightloc/command.h"

#include <algorithm>
#include <cstdio>
#include <exception>

namespace lightloc::cli {
std::vector<CommandEntry>& commandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}
}  // namespace lightloc::cli

int main(int argc, char** argv) {
  using namespace lightloc;
  CLI::App app{"lightloc: learn to localize a LiDAR in a new scene, on any Vulkan device"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "lightloc 0.1.0");

  auto& registry = cli::commandRegistry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<int()>>> commands;
  for (auto& entry : registry) {
    CLI::App* sub = app.add_subcommand(entry.name);
    commands.emplace_back(sub, entry.setup(*sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every bad command line (unknown option, missing file, value
    // out of range) is bad input: exit 2, like the commands' own input errors.
    return app.exit(e) == 0 ? 0 : 2;
  }
  // In a job of several ranks a failing rank ends them all (the others would wait in a collective).
  auto fail = [](int code) {
    if (parallel::parallelJobActive()) parallel::processCommunicator().abortJob(code);
    return code;
  };
  auto prefix = []() -> std::string {
    if (!parallel::parallelJobActive()) return "lightloc";
    return "lightloc (rank " + std::to_string(parallel::processCommunicator().rank()) + ")";
  };
  try {
    for (auto& [sub, run] : commands) {
      if (sub->parsed()) return run();
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", prefix().c_str(), e.what());
    return fail(2);
  } catch (const DeviceError& e) {
    std::fprintf(stderr, "%s: device error: %s\n", prefix().c_str(), e.what());
    return fail(3);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prefix().c_str(), e.what());
    return fail(1);
  }
  return 1;
}
