#pragma once
// Verlet neighbour lists in compressed-row form, built from a CellGrid with cutoff h + skin.
//
// Pair rule (the same for every list, and the seam for MPI ghosts): a pair is listed once when at
// least one member is owned, never when both are ghosts; two owned particles of the same store
// are listed once (j > i). A pass accumulates only into owned members, so a pair that straddles
// a periodic face is evaluated from both owned sides and no reverse communication is needed.
// Wall-wall pairs are never listed: walls are frozen, their mutual density is computed once.
//
// Reproducible mode (neighbors.reproducible): lists are "full" (a same-store pair of two owned
// particles is listed from both sides, and a pass adds only into the source) and "canonical"
// (each row sorted by the target's global id, then position, so that periodic images of one
// particle keep one order). A particle's sums then run over the same neighbours in the same
// order on any rank count, thread count and local store order: results are bitwise the same.
#include <cstdint>
#include <vector>

#include "fracsph/neighbors/cell_grid.hpp"

namespace fracsph {

class ParticleStore;

struct NeighborList {
  std::vector<std::uint32_t> offset{0};  // n_sources + 1
  std::vector<std::uint32_t> index;      // target indices
  /// Every same-store pair is listed from both owned sides; a pass adds into sources only.
  bool full = false;
  /// Rows sorted by (target id, x, y, z); a pass sums a row's pairs within range in that order
  /// and nothing else (pair_pass), whatever else the row holds.
  bool canonical = false;
  std::uint32_t longest_row = 0;  ///< the most pairs of one source (set at the build)
  std::size_t n_sources() const { return offset.size() - 1; }
  std::size_t pairs() const { return index.size(); }
  std::size_t bytes() const { return (offset.capacity() + index.capacity()) * sizeof(std::uint32_t); }
};

/// Half list among one store: sources [0, n_owned), targets all (owned j > i, or ghosts).
void build_half_list(const ParticleStore& s, const CellGrid& grid, double cutoff, NeighborList& out);

/// Full, canonical list among one store: sources [0, n_owned), targets all j != i (owned and
/// ghosts), each row in canonical order (reproducible mode).
void build_full_list(const ParticleStore& s, const CellGrid& grid, double cutoff, NeighborList& out);

/// Sorts each row of `list` by (target id, x, y, z) over the target store, and marks it canonical.
void sort_rows_canonically(NeighborList& list, const ParticleStore& targets);

/// Cross list: sources src[0, n_src), targets in `dst` (binned by `grid`); listed when the source
/// is owned (i < src_owned) or the target is owned (dst_owned[j] != 0).
void build_cross_list(const ParticleStore& src, std::size_t n_src, std::size_t src_owned, const ParticleStore& dst,
                      const std::vector<char>& dst_owned, const CellGrid& grid, double cutoff, NeighborList& out);

}  // namespace fracsph
