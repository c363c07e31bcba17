// The ranks of a data-parallel job and the collectives the trainers need: sums of host-staged
// gradients (MPI_Allreduce), a fixed-order chain for bit-reproducible sums, broadcasts. One
// process without mpirun is a job of size 1 whose collectives are no-ops, so every trainer has
// one code path. MPI is optional at build time (LIGHTLOC_HAVE_MPI); docs/scale-out.md.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

namespace lightloc::parallel {

class Communicator {
 public:
  virtual ~Communicator() = default;
  // This process's rank in [0, size()) and the job's size.
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Rank among the job's processes on this host, and their count (device choice per host).
  virtual int localRank() const = 0;
  virtual int localSize() const = 0;
  // "single process" or the MPI library's version line.
  virtual std::string transport() const = 0;

  // In place: every rank's values become the element-wise sum over ranks (same on every rank).
  virtual void allreduceSum(std::span<float> values) = 0;
  virtual void allreduceSum(std::span<double> values) = 0;
  virtual void allreduceSum(std::span<int64_t> values) = 0;
  // Blocking point-to-point transfers of floats (the fixed-order chain of orderedSum).
  virtual void send(std::span<const float> values, int to) = 0;
  virtual void receive(std::span<float> values, int from) = 0;
  // In place: every rank's values become rank `root`'s.
  virtual void broadcast(std::span<float> values, int root) = 0;
  virtual void broadcast(std::span<char> bytes, int root) = 0;
  virtual void barrier() = 0;
  // Ends every rank of the job with `code` (a rank that fails must not leave others waiting).
  [[noreturn]] virtual void abortJob(int code) = 0;

  bool isRoot() const { return rank() == 0; }
};

// The single-process job: size 1, collectives leave the values as they are.
std::unique_ptr<Communicator> makeLocalCommunicator();

// True when this process was started by mpirun/mpiexec (Open MPI, MPICH or a PMI launcher).
bool launchedByMpi();

// The process-wide job, created on first use: MPI's world when launched by mpirun and built with
// MPI (MPI_Finalize at exit), else the single process. InputError when launched by mpirun in a
// build without MPI (each rank would silently train alone).
Communicator& processCommunicator();
// Whether processCommunicator() was created and spans more than one rank (main() then ends the
// whole job on an error instead of returning).
bool parallelJobActive();

}  // namespace lightloc::parallel
