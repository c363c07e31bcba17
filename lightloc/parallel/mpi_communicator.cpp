// The MPI communicator over MPI_COMM_WORLD (built only when CMake finds MPI). Counts above
// INT_MAX elements are sent in pieces, as MPI counts are int.
#include "lightloc/parallel/communicator.h"

#include "base/error.h"

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstdio>
#include <cstdlib>

namespace lightloc::parallel {

namespace {

constexpr size_t kMaxPiece = size_t{1} << 30;

void check(int status, const char* what) {
  if (status == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(status, text, &length);
  throw Error(std::string("MPI: ") + what + ": " + std::string(text, size_t(length)));
}

template <typename T, typename F>
void inPieces(std::span<T> values, F&& f) {
  for (size_t first = 0; first < values.size(); first += kMaxPiece) {
    const size_t n = std::min(kMaxPiece, values.size() - first);
    f(values.data() + first, static_cast<int>(n));
  }
}

class MpiCommunicator final : public Communicator {
 public:
  MpiCommunicator() {
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      int provided = 0;
      check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
      owns_init_ = true;
    }
    // Errors come back as codes (thrown as Error) instead of ending the job inside MPI.
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &host_), "host split");
    MPI_Comm_rank(host_, &local_rank_);
    MPI_Comm_size(host_, &local_size_);
    char version[MPI_MAX_LIBRARY_VERSION_STRING];
    int length = 0;
    MPI_Get_library_version(version, &length);
    std::string line(version, size_t(length));
    transport_ = "MPI (" + line.substr(0, line.find_first_of(",\n")) + ")";
  }
  ~MpiCommunicator() override {
    MPI_Comm_free(&host_);
    if (owns_init_) MPI_Finalize();
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int localRank() const override { return local_rank_; }
  int localSize() const override { return local_size_; }
  std::string transport() const override { return transport_; }

  void allreduceSum(std::span<float> v) override { reduce(v, MPI_FLOAT); }
  void allreduceSum(std::span<double> v) override { reduce(v, MPI_DOUBLE); }
  void allreduceSum(std::span<int64_t> v) override { reduce(v, MPI_INT64_T); }
  void send(std::span<const float> v, int to) override {
    inPieces(v, [&](const float* p, int n) { check(MPI_Send(p, n, MPI_FLOAT, to, 17, MPI_COMM_WORLD), "MPI_Send"); });
  }
  void receive(std::span<float> v, int from) override {
    inPieces(v, [&](float* p, int n) {
      check(MPI_Recv(p, n, MPI_FLOAT, from, 17, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
    });
  }
  void broadcast(std::span<float> v, int root) override {
    inPieces(v, [&](float* p, int n) { check(MPI_Bcast(p, n, MPI_FLOAT, root, MPI_COMM_WORLD), "MPI_Bcast"); });
  }
  void broadcast(std::span<char> v, int root) override {
    inPieces(v, [&](char* p, int n) { check(MPI_Bcast(p, n, MPI_CHAR, root, MPI_COMM_WORLD), "MPI_Bcast"); });
  }
  void barrier() override { check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }
  [[noreturn]] void abortJob(int code) override {
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
    std::exit(code);
  }

 private:
  template <typename T>
  void reduce(std::span<T> v, MPI_Datatype type) {
    if (size_ == 1) return;
    inPieces(v, [&](T* p, int n) {
      check(MPI_Allreduce(MPI_IN_PLACE, p, n, type, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
    });
  }

  bool owns_init_ = false;
  int rank_ = 0, size_ = 1, local_rank_ = 0, local_size_ = 1;
  MPI_Comm host_ = MPI_COMM_NULL;
  std::string transport_;
};

}  // namespace

std::unique_ptr<Communicator> makeMpiCommunicator() { return std::make_unique<MpiCommunicator>(); }

}  // namespace lightloc::parallel
