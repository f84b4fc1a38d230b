// The MPI communicator (FRACSPH_WITH_MPI) and the factories of both implementations.
#include "fracsph/parallel/communicator.hpp"

#include <cstring>
#include <stdexcept>

#include "fracsph/core/errors.hpp"

#ifdef FRACSPH_HAVE_MPI
#include <mpi.h>
#endif

namespace fracsph {

#ifdef FRACSPH_HAVE_MPI
namespace {

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI call failed: ") + what);
}

class MpiCommunicator final : public Communicator {
public:
  explicit MpiCommunicator(MPI_Comm c) {
    // A private duplicate: fracsph's messages never match a user's on the same communicator.
    check(MPI_Comm_dup(c, &comm_), "MPI_Comm_dup");
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  ~MpiCommunicator() override {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Comm_free(&comm_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  double max(double v) const override { return reduce(v, MPI_MAX); }
  double min(double v) const override { return reduce(v, MPI_MIN); }
  double sum(double v) const override { return reduce(v, MPI_SUM); }
  std::int64_t sum(std::int64_t v) const override { return reduce_int(v, MPI_SUM); }
  std::int64_t max(std::int64_t v) const override { return reduce_int(v, MPI_MAX); }
  void sum_in_place(std::vector<double>& v) const override {
    check(MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_SUM, comm_),
          "MPI_Allreduce");
  }
  void max_in_place(std::vector<double>& v) const override {
    check(MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_MAX, comm_),
          "MPI_Allreduce");
  }
  void barrier() const override { MPI_Barrier(comm_); }

  void exchange(const std::vector<std::vector<double>>& send, std::vector<std::vector<double>>& recv,
                bool sizes_known) const override {
    const auto n = static_cast<std::size_t>(size_);
    if (send.size() != n) throw std::logic_error("MpiCommunicator::exchange: one send buffer per rank");
    std::vector<int> scount(n), rcount(n), sdisp(n), rdisp(n);
    for (std::size_t r = 0; r < n; ++r) scount[r] = static_cast<int>(send[r].size());
    if (sizes_known) {
      if (recv.size() != n) throw std::logic_error("MpiCommunicator::exchange: sizes_known needs n buffers");
      for (std::size_t r = 0; r < n; ++r) rcount[r] = static_cast<int>(recv[r].size());
    } else {
      check(MPI_Alltoall(scount.data(), 1, MPI_INT, rcount.data(), 1, MPI_INT, comm_), "MPI_Alltoall");
    }
    std::size_t stotal = 0, rtotal = 0;
    for (std::size_t r = 0; r < n; ++r) {
      sdisp[r] = static_cast<int>(stotal);
      rdisp[r] = static_cast<int>(rtotal);
      stotal += static_cast<std::size_t>(scount[r]);
      rtotal += static_cast<std::size_t>(rcount[r]);
    }
    std::vector<double> sbuf(stotal), rbuf(rtotal);
    for (std::size_t r = 0; r < n; ++r)
      if (!send[r].empty()) std::memcpy(sbuf.data() + sdisp[r], send[r].data(), send[r].size() * sizeof(double));
    check(MPI_Alltoallv(sbuf.data(), scount.data(), sdisp.data(), MPI_DOUBLE, rbuf.data(), rcount.data(), rdisp.data(),
                        MPI_DOUBLE, comm_),
          "MPI_Alltoallv");
    recv.resize(n);
    for (std::size_t r = 0; r < n; ++r) recv[r].assign(rbuf.begin() + rdisp[r], rbuf.begin() + rdisp[r] + rcount[r]);
  }

  std::vector<double> gather(const std::vector<double>& local, int root,
                             std::vector<std::int64_t>& counts) const override {
    int mine = static_cast<int>(local.size());
    std::vector<int> c(static_cast<std::size_t>(size_)), disp(static_cast<std::size_t>(size_));
    check(MPI_Gather(&mine, 1, MPI_INT, c.data(), 1, MPI_INT, root, comm_), "MPI_Gather");
    std::size_t total = 0;
    for (std::size_t r = 0; r < c.size(); ++r) {
      disp[r] = static_cast<int>(total);
      total += static_cast<std::size_t>(c[r]);
    }
    std::vector<double> out(rank_ == root ? total : 0);
    check(MPI_Gatherv(local.data(), mine, MPI_DOUBLE, out.data(), c.data(), disp.data(), MPI_DOUBLE, root, comm_),
          "MPI_Gatherv");
    counts.assign(c.begin(), c.end());
    if (rank_ != root) counts.clear();
    return out;
  }

  void broadcast(std::vector<double>& v, int root) const override {
    std::int64_t n = static_cast<std::int64_t>(v.size());
    check(MPI_Bcast(&n, 1, MPI_INT64_T, root, comm_), "MPI_Bcast");
    v.resize(static_cast<std::size_t>(n));
    check(MPI_Bcast(v.data(), static_cast<int>(n), MPI_DOUBLE, root, comm_), "MPI_Bcast");
  }
  void broadcast(std::string& s, int root) const override {
    std::int64_t n = static_cast<std::int64_t>(s.size());
    check(MPI_Bcast(&n, 1, MPI_INT64_T, root, comm_), "MPI_Bcast");
    s.resize(static_cast<std::size_t>(n));
    check(MPI_Bcast(s.data(), static_cast<int>(n), MPI_CHAR, root, comm_), "MPI_Bcast");
  }

private:
  double reduce(double v, MPI_Op op) const {
    double out = 0;
    check(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, op, comm_), "MPI_Allreduce");
    return out;
  }
  std::int64_t reduce_int(std::int64_t v, MPI_Op op) const {
    std::int64_t out = 0;
    check(MPI_Allreduce(&v, &out, 1, MPI_INT64_T, op, comm_), "MPI_Allreduce");
    return out;
  }
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, size_ = 1;
};

}  // namespace

std::shared_ptr<Communicator> world_communicator() {
  int initialized = 0, finalized = 0;
  MPI_Initialized(&initialized);
  MPI_Finalized(&finalized);
  if (!initialized || finalized) return std::make_shared<Communicator>();
  return std::make_shared<MpiCommunicator>(MPI_COMM_WORLD);
}

std::shared_ptr<Communicator> communicator_from_fortran(long fortran_handle) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) throw CaseError("comm", "an MPI communicator", "MPI initialised", "MPI is not initialised");
  return std::make_shared<MpiCommunicator>(MPI_Comm_f2c(static_cast<MPI_Fint>(fortran_handle)));
}

bool built_with_mpi() { return true; }

#else

std::shared_ptr<Communicator> world_communicator() { return std::make_shared<Communicator>(); }

std::shared_ptr<Communicator> communicator_from_fortran(long) {
  throw CaseError("comm", "an MPI communicator", "a build with FRACSPH_WITH_MPI=ON",
                  "this fracsph was built without MPI (FRACSPH_WITH_MPI=OFF): it runs on one rank only");
}

bool built_with_mpi() { return false; }

#endif

}  // namespace fracsph
