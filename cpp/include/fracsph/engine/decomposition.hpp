#pragma once
// Domain decomposition as an operation of the engine: who owns which fluid (a recursive
// coordinate bisection over work, parallel/rcb.hpp), the ghosts (parallel/halo.hpp), migration
// at list builds, re-cuts when the work is out of balance, and the ghost refresh of every step.
// On one rank every collective is the identity and the partition has one box.
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <vector>

#include "fracsph/engine/state.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/parallel/halo.hpp"
#include "fracsph/parallel/rcb.hpp"

namespace fracsph {

class Decomposition {
public:
  explicit Decomposition(SimState& s) : s_(s) {}

  /// A fresh start: one box; on many ranks the first list build cuts over the work.
  void start_fresh();
  /// A restart on as many ranks: the checkpoint's cuts (RcbPartition::serialize), no re-cut.
  void resume(const std::vector<double>& serialized_partition);
  /// Asks the next list build to re-cut (the second cut of a fresh start, once walls count).
  void request_rebalance() { force_rebalance_ = true; }
  bool rebalance_requested() const { return force_rebalance_; }

  /// At a list build, after the fold into the domain: re-cuts if asked to or out of balance,
  /// then sends every owned fluid particle to its owner. Whether it re-cut. Collective.
  bool migrate();
  /// Replaces the fluid ghosts (periodic and mirror images, other ranks' particles). Collective.
  void build_ghosts();
  /// After the lists are built: the fluid count on all ranks and, on many ranks, the imbalance
  /// of the work in `lists` (measure_work). `recut`: migrate() re-cut. Collective.
  void measure_balance(std::initializer_list<const NeighborList*> same_store,
                       std::initializer_list<const NeighborList*> cross_store, bool recut);
  /// Ghost refresh of positions and velocities (after the drift or a move). Collective.
  void forward_kinematics();
  /// Ghost refresh of density, pressure and force factors (after the density pass). Collective.
  void forward_density_pressure();

  double imbalance() const { return imbalance_; }
  double imbalance_after_balance() const { return imbalance_after_balance_; }
  std::int64_t rebalances() const { return rebalances_; }
  std::size_t remote_ghosts() const { return halo_.remote_ghosts(); }
  const RcbPartition& partition() const { return *partition_; }

private:
  /// Re-cuts the domain over the work of the last build (1 per particle before any). Collective.
  void rebalance();
  /// This rank's work per fluid particle (into work_weight_) and in all: 1 + the entries of
  /// its lists, a same-store pair counted for both owned members.
  double measure_work(std::initializer_list<const NeighborList*> same_store,
                      std::initializer_list<const NeighborList*> cross_store);

  SimState& s_;
  std::unique_ptr<RcbPartition> partition_;
  Halo halo_;
  std::vector<double> work_weight_;
  bool force_rebalance_ = false;
  double imbalance_ = 1.0, imbalance_after_balance_ = 1.0;
  std::int64_t rebalances_ = 0;
};

}  // namespace fracsph
