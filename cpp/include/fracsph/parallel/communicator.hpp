#pragma once
// The communicator seam. Every reduction the engine needs goes through here, and every rank
// calls every one of them, even with zero particles. This is the single-rank implementation;
// the MPI one (issue 4) implements the same calls over MPI_Comm.
#include <cstdint>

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
  virtual void barrier() const {}
};

}  // namespace fracsph
