// Sub-command registration for the `lightloc` CLI. Each tools/lightloc/commands/<name>_command.cpp
// registers itself with LIGHTLOC_COMMAND, so adding a command never touches main.cpp.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace lightloc::cli {

// Adds a sub-command to `app` and returns the callback that runs it (returning the exit code).
using CommandSetup = std::function<std::function<int()>(CLI::App& app)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

// The registry of all sub-commands, filled by static initializers before main() runs.
std::vector<CommandEntry>& commandRegistry();

// Helper whose constructor registers a command; use through LIGHTLOC_COMMAND.
struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandSetup setup) {
    commandRegistry().push_back({std::move(name), std::move(setup)});
  }
};

}  // namespace lightloc::cli

#define LIGHTLOC_COMMAND_CONCAT2(a, b) a##b
#define LIGHTLOC_COMMAND_CONCAT(a, b) LIGHTLOC_COMMAND_CONCAT2(a, b)
// Registers `setup_fn` (a CommandSetup) under `name`.
#define LIGHTLOC_COMMAND(name, setup_fn) \
  static ::lightloc::cli::CommandRegistrar LIGHTLOC_COMMAND_CONCAT(lightloc_command_, __LINE__)(name, setup_fn)
