// The options shared by the commands that run a model over a manifest's sequences (localize,
// eval, fuse), declared once so that their names, defaults and checks never drift apart.
#pragma once

#include "lightloc/localize/localizer.h"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace lightloc::cli {

struct SequenceOptions {
  std::string manifest;
  std::string split = "test";
  std::optional<std::string> sequence;
  std::optional<std::string> frames;  // inclusive a:b, only where the command takes --frames
  std::string solver = "sc2pcr";
  uint64_t seed = 0;
  localize::MemoryPoseOptions memory;  // scene-memory models: classes searched, pose choice, fallback
  bool no_refine = false;              // keep the solver's pose (no scene-map refinement)
  localize::RefineOptions refine;      // the scene-map refinement and its hypothesis check
  bool no_map_search = false;          // no map search when the check finds no pose on the map
  localize::MapSearchOptions map_search;
};

// Adds --manifest (required), --split, --sequence, --solver, --seed and, when `with_frames`,
// --frames to `app`, bound to `options` (which must outlive the app's parse).
void addSequenceOptions(CLI::App& app, SequenceOptions& options, bool with_frames);

// The localizer options these settings ask for (solver, seed, memory classes).
localize::LocalizerOptions localizerOptions(const SequenceOptions& options);

}  // namespace lightloc::cli
