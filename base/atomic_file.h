// The one crash-safe file writer of the tree: every file LightLoc-VK writes (models, checkpoints,
// logs, manifests, trajectories, plots, pipeline caches) goes through it, so a crash or a full disk
// never leaves a half-written file under the final name.
#pragma once

#include <filesystem>
#include <string_view>

namespace lightloc {

// Writes `bytes` to "<file>.tmp<pid>" (one temporary per process, the pattern
// data::removeStaleTemporaries cleans up), flushes and fsyncs it, renames it over `file` and fsyncs
// the folder, so the new name survives a power loss too. InputError naming the file on any failure
// (cannot create, write or disk full, rename); the temporary is removed then.
void writeFileAtomically(const std::filesystem::path& file, std::string_view bytes);

}  // namespace lightloc
