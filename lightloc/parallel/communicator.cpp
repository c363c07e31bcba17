// The single-process communicator and the process-wide job (MPI when launched by mpirun).
#include "lightloc/parallel/communicator.h"

#include "base/env.h"
#include "base/error.h"

#include <cstdlib>

namespace lightloc::parallel {

#ifdef LIGHTLOC_HAVE_MPI
// mpi_communicator.cpp: MPI_Init and the world communicator.
std::unique_ptr<Communicator> makeMpiCommunicator();
#endif

namespace {

class LocalCommunicator final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  int localRank() const override { return 0; }
  int localSize() const override { return 1; }
  std::string transport() const override { return "single process"; }
  void allreduceSum(std::span<float>) override {}
  void allreduceSum(std::span<double>) override {}
  void allreduceSum(std::span<int64_t>) override {}
  void send(std::span<const float>, int to) override {
    throw Error("communicator: send to rank " + std::to_string(to) + " in a single-process job");
  }
  void receive(std::span<float>, int from) override {
    throw Error("communicator: receive from rank " + std::to_string(from) + " in a single-process job");
  }
  void broadcast(std::span<float>, int) override {}
  void broadcast(std::span<char>, int) override {}
  void barrier() override {}
  [[noreturn]] void abortJob(int code) override { std::exit(code); }
};

std::unique_ptr<Communicator>& processSlot() {
  static std::unique_ptr<Communicator> slot;
  return slot;
}

}  // namespace

std::unique_ptr<Communicator> makeLocalCommunicator() { return std::make_unique<LocalCommunicator>(); }

bool launchedByMpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"}) {
    if (getEnv(name)) return true;
  }
  return false;
}

Communicator& processCommunicator() {
  std::unique_ptr<Communicator>& slot = processSlot();
  if (!slot) {
    if (launchedByMpi()) {
#ifdef LIGHTLOC_HAVE_MPI
      slot = makeMpiCommunicator();
#else
      throw InputError(
          "started by mpirun, but this lightloc was built without MPI: install libopenmpi-dev "
          "(scripts/install-deps.sh does) and rebuild, or run without mpirun");
#endif
    } else {
      slot = makeLocalCommunicator();
    }
  }
  return *slot;
}

bool parallelJobActive() { return processSlot() && processSlot()->size() > 1; }

}  // namespace lightloc::parallel
