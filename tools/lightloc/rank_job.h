// The training commands' view of a data-parallel job: this process's rank, its own Vulkan device
// (chosen per local rank, docs/scale-out.md) and whether it is the rank that prints and writes.
#pragma once

#include "lightloc/parallel/communicator.h"
#include "runtime/context.h"

#include <memory>

namespace lightloc::cli {

struct RankJob {
  parallel::Communicator* comm = nullptr;  // the process-wide job (not owned)
  std::unique_ptr<rt::Context> context;    // this rank's device
  bool root = true;                        // rank 0: the one that logs, checkpoints and writes outputs
};

// Joins the job (MPI_COMM_WORLD under mpirun, else this process alone), creates this rank's
// context on its device and, in a job of several ranks, prints one line per rank naming it.
RankJob openRankJob(const char* command);

}  // namespace lightloc::cli
