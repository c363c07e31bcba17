// Joining the job and choosing each rank's device.
#include "tools/lightloc/rank_job.h"

#include "lightloc/parallel/rank_device.h"
#include "runtime/device_info.h"

#include <cstdio>

namespace lightloc::cli {

RankJob openRankJob(const char* command) {
  RankJob job;
  job.comm = &parallel::processCommunicator();
  job.root = job.comm->isRoot();
  rt::ContextOptions options = rt::ContextOptions::fromEnvironment();
  if (job.comm->size() > 1) {
    options.device = parallel::rankDeviceSelector(options.device, job.comm->localRank(), job.comm->localSize(),
                                                  parallel::usableDevices(rt::listDevices()));
  }
  job.context = rt::Context::create(options);
  if (job.comm->size() > 1) {
    std::fprintf(stderr, "%s: rank %d of %d (local %d of %d) on %s; %s\n", command, job.comm->rank(), job.comm->size(),
                 job.comm->localRank(), job.comm->localSize(), job.context->description().name.c_str(),
                 job.comm->transport().c_str());
  }
  return job;
}

}  // namespace lightloc::cli
