#pragma once
// Periodic ghosts ("borders" in LAMMPS terms) and wrapping ("exchange" on one rank).
// For each periodic axis, every particle (owned, and ghosts made along earlier axes, so edges
// and corners are covered) gets an image at each shift k L, |k| <= ceil(cutoff / L), that lands
// within `cutoff` of the box. A box shorter than the cutoff therefore still works.
#include <array>

#include "fracsph/core/case.hpp"

namespace fracsph {

class ParticleStore;

/// Appends periodic ghost images of all particles in `s` (clears old ghosts first).
void build_periodic_ghosts(ParticleStore& s, const DomainParams& domain, double cutoff);
/// Maps owned positions back into the box along periodic axes.
void wrap_periodic(ParticleStore& s, const DomainParams& domain);

}  // namespace fracsph
