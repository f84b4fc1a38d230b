#pragma once
// The communicator seam. Every collective the engine needs goes through here, and every rank
// calls every one of them in the same order, even with zero particles (a rank without fluid
// still reduces, exchanges empty buffers and joins the gathers), so no rank waits for a call
// another rank skipped. This base class is the single-rank implementation (each collective is
// the identity); MpiCommunicator (mpi_communicator.hpp, built with FRACSPH_WITH_MPI) implements
// the same calls over an MPI_Comm.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fracsph {

class Communicator {
public:
  virtual ~Communicator() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  virtual double max(double v) const { return v; }
  virtual double min(double v) const { return v; }
  virtual double sum(double v) const { return v; }
  virtual std::int64_t sum(std::int64_t v) const { return v; }
  virtual std::int64_t max(std::int64_t v) const { return v; }
  /// Element-wise sum over ranks, in place (every rank gets the same result).
  virtual void sum_in_place(std::vector<double>& v) const {}
  /// Element-wise maximum over ranks, in place.
  virtual void max_in_place(std::vector<double>& v) const {}
  virtual void barrier() const {}
  /// Personalised all-to-all: send[r] goes to rank r; recv[r] is what rank r sent here. With
  /// `sizes_known`, recv[r] is already sized to what r sends (a fixed ghost plan: no size round).
  virtual void exchange(const std::vector<std::vector<double>>& send, std::vector<std::vector<double>>& recv,
                        bool sizes_known = false) const {
    recv.resize(1);
    recv[0] = send[0];
  }
  /// Concatenation of every rank's `local`, in rank order, on `root` (empty elsewhere); `counts`
  /// receives each rank's length on root.
  virtual std::vector<double> gather(const std::vector<double>& local, int root,
                                     std::vector<std::int64_t>& counts) const {
    counts.assign(1, static_cast<std::int64_t>(local.size()));
    return local;
  }
  /// Root's value on every rank.
  virtual void broadcast(std::vector<double>& v, int root) const {}
  virtual void broadcast(std::string& s, int root) const {}
  /// Lowest rank for which `flag` is true, or -1 when it is false everywhere.
  int first_rank_with(bool flag) const {
    const std::int64_t none = size();
    const std::int64_t mine = flag ? rank() : none;
    const std::int64_t lowest = -max(static_cast<std::int64_t>(-mine));
    return lowest == none ? -1 : static_cast<int>(lowest);
  }
};

/// The communicator of MPI_COMM_WORLD when fracsph was built with MPI and MPI is initialised
/// with more than one rank; the single-rank one otherwise.
std::shared_ptr<Communicator> world_communicator();
/// A communicator over the MPI communicator whose Fortran handle is `fortran_handle` (mpi4py:
/// comm.py2f()). CaseError when fracsph was built without MPI.
std::shared_ptr<Communicator> communicator_from_fortran(long fortran_handle);
/// Whether this build has MPI (FRACSPH_WITH_MPI).
bool built_with_mpi();

}  // namespace fracsph
