#pragma once
// Ghosts ("borders"), their per-step refresh ("forward") and migration ("exchange"), in LAMMPS
// terms, for one rank or many. One rule makes the periodic images, the mirror images and the
// copies other ranks need: every owned particle, and each of its images (periodic shifts, and
// reflections in the mirror planes of domain.symmetry_lower/upper, and their combinations at
// corners) that lands within `cutoff` of the domain, is copied to every rank whose RCB box lies
// within `cutoff` of it; a copy to this rank itself is a local ghost (only images), a copy to
// another rank a remote ghost. On one rank the partition has one box and the rule reduces to
// the images alone.
//
// No reverse communication is needed: a pair is evaluated from every owned side (see
// neighbor_list.hpp), so each rank accumulates only into the particles it owns.
#include <array>
#include <cstdint>
#include <vector>

#include "fracsph/core/case.hpp"
#include "fracsph/parallel/communicator.hpp"
#include "fracsph/parallel/rcb.hpp"
#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

/// The RCB domain box of a case.
RcbBox domain_box(const DomainParams& domain);

class Halo {
public:
  /// Replaces the ghosts of `s` by the images and copies described above. Collective.
  void build(ParticleStore& s, const DomainParams& domain, const RcbPartition& partition, double cutoff,
             const Communicator& comm);
  /// Owner -> ghost refresh of every field with `flag` (ParticleStore::kForwardKinematics after
  /// the drift, kForwardDensity after the density pass): local ghosts through their maps, remote
  /// ones by message. Collective.
  void forward(ParticleStore& s, const Communicator& comm, unsigned flag) const;
  /// Ghosts received from other ranks at the last build.
  std::size_t remote_ghosts() const { return remote_; }
  /// Particles sent to other ranks per forward (copies, summed over destinations).
  std::size_t sent_copies() const;

private:
  std::vector<std::vector<std::uint32_t>> send_index_;  // per destination rank: owned indices
  std::vector<std::vector<ImageMap>> send_map_;         // per destination rank: one per entry
  std::vector<std::size_t> recv_begin_, recv_count_;    // per source rank: ghost rows
  std::size_t remote_ = 0;
};

/// Periodic and mirror images only (one box, this rank alone): walls, which every rank holds whole.
void build_image_ghosts(ParticleStore& s, const DomainParams& domain, double cutoff);
/// Maps owned positions back into the box along periodic axes, and reflects owned particles
/// beyond a mirror plane back through it (position and every vector field, as an image is).
void fold_into_domain(ParticleStore& s, const DomainParams& domain);
/// Sends every owned particle to the rank whose box holds it (clears ghosts first; the kept
/// particles keep their order, arrivals follow in rank order). Collective; returns the number
/// of particles that left this rank.
std::size_t migrate(ParticleStore& s, const RcbPartition& partition, const Communicator& comm);
/// The owned particles of every rank, on `root` (an empty store elsewhere), in rank order, or
/// sorted by id with `by_id` (the order of output frames, the same on any rank count).
/// `counts` (when given) receives each rank's count on root. Collective.
ParticleStore gather_owned(const ParticleStore& s, const Communicator& comm, int root, bool by_id,
                           std::vector<std::int64_t>* counts = nullptr);

}  // namespace fracsph
