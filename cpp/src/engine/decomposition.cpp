#include "fracsph/engine/decomposition.hpp"

#include <algorithm>

namespace fracsph {

void Decomposition::start_fresh() {
  partition_ = std::make_unique<RcbPartition>(domain_box(s_.domain()));
  force_rebalance_ = s_.comm->size() > 1;
}

void Decomposition::resume(const std::vector<double>& serialized_partition) {
  partition_ = std::make_unique<RcbPartition>(RcbPartition::deserialize(serialized_partition, domain_box(s_.domain())));
  force_rebalance_ = false;
}

bool Decomposition::migrate() {
  if (s_.comm->size() <= 1) return false;
  ScopedTimer timer(s_.times.communication);
  bool recut = false;
  if (force_rebalance_ || imbalance_ > s_.run_case.neighbors.rebalance_threshold) {
    rebalance();
    recut = true;
  }
  fracsph::migrate(s_.fluid, *partition_, *s_.comm);
  return recut;
}

void Decomposition::build_ghosts() {
  ScopedTimer timer(s_.times.communication);
  halo_.build(s_.fluid, s_.domain(), *partition_, s_.ghost_cutoff, *s_.comm);
}

void Decomposition::measure_balance(std::initializer_list<const NeighborList*> same_store,
                                    std::initializer_list<const NeighborList*> cross_store, bool recut) {
  ScopedTimer timer(s_.times.communication);
  const int ranks = s_.comm->size();
  s_.n_fluid_total = s_.comm->sum(static_cast<std::int64_t>(s_.fluid.n_owned()));
  if (ranks > 1) {
    const double work = measure_work(same_store, cross_store);
    const double busiest = s_.comm->max(work), total = s_.comm->sum(work);
    imbalance_ = total > 0.0 ? busiest / (total / ranks) : 1.0;
  }
  if (recut) {
    imbalance_after_balance_ = imbalance_;
    ++rebalances_;
  }
}

double Decomposition::measure_work(std::initializer_list<const NeighborList*> same_store,
                                   std::initializer_list<const NeighborList*> cross_store) {
  // The work of a fluid particle is the pairs it is in: fluid-fluid (both members of an owned
  // pair count it), fluid-wall, and the pair-force lists. Walls are listed from the fluid side
  // and computed by the rank of the fluid near them, so a wall within reach of fluid adds to
  // that fluid's work and an idle wall (in no list) adds nothing.
  const std::size_t nf = s_.fluid.n_owned();
  work_weight_.assign(nf, 1.0);
  auto tally = [&](const NeighborList* l, bool same) {
    for (std::size_t i = 0; i < std::min(nf, l->n_sources()); ++i) {
      work_weight_[i] += l->offset[i + 1] - l->offset[i];
      if (same && !l->full)  // a full list holds the pair in both members' rows already
        for (std::uint32_t k = l->offset[i]; k < l->offset[i + 1]; ++k)
          if (l->index[k] < nf) work_weight_[l->index[k]] += 1.0;
    }
  };
  for (const NeighborList* l : same_store) tally(l, true);
  for (const NeighborList* l : cross_store) tally(l, false);
  double work = 0.0;
  for (double w : work_weight_) work += w;
  return work;
}

void Decomposition::rebalance() {
  // This rank's fluid, weighted by its work at the last rebuild (1 each before any lists); the
  // cut is collective.
  const ParticleStore& fluid = s_.fluid;
  std::vector<double> xyz, weight;
  const std::size_t nf = fluid.n_owned();
  xyz.reserve(3 * nf);
  weight.reserve(nf);
  for (std::size_t i = 0; i < nf; ++i) {
    xyz.insert(xyz.end(), {fluid.x[i], fluid.y[i], fluid.z[i]});
    weight.push_back(work_weight_.size() == nf ? work_weight_[i] : 1.0);
  }
  *partition_ = RcbPartition(xyz, weight, s_.comm->size(), domain_box(s_.domain()), *s_.comm);
  force_rebalance_ = false;
}

void Decomposition::forward_kinematics() {
  ScopedTimer timer(s_.times.communication);
  halo_.forward(s_.fluid, *s_.comm, ParticleStore::kForwardKinematics);
}

void Decomposition::forward_density_pressure() {
  ScopedTimer timer(s_.times.communication);
  halo_.forward(s_.fluid, *s_.comm, ParticleStore::kForwardDensity);
}

}  // namespace fracsph
