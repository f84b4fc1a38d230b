#pragma once
// Interaction lists: the cell grids and Verlet lists of a run, and the walls they reach.
//
// Each list has its own cutoff (h + skin for SPH, the pair-force range + skin for cohesion) and
// its own cell grid. Walls are frozen: their images, cell grid and mutual (wall-wall) density
// are made once (setup_walls). At every list build the walls within reach of fluid are copied
// into a compact "active" store (SimState::active); only they are touched during steps.
#include <array>
#include <cstdint>
#include <vector>

#include "fracsph/engine/state.hpp"
#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"

namespace fracsph {

class InteractionLists {
public:
  explicit InteractionLists(SimState& s) : s_(s) {}

  /// Periodic and mirror images of the walls, their cell grids and their frozen wall-wall
  /// density (and EOS pressure): once per run, after the walls are in SimState::walls.
  void setup_walls();
  /// Re-sorts the owned fluid in cell order (every neighbors.sort_every builds): neighbours
  /// close in memory. Ghosts are dropped; call before the halo is built.
  void sort_by_cell();
  /// Builds grids and lists over the owned fluid and its ghosts, compacts the walls within
  /// reach into SimState::active, records positions at build (for the skin test) and counts the
  /// build in SimState::rebuilds. Reproducible mode: full, canonical fluid-fluid lists, and
  /// canonical fluid-wall and wall-fluid rows.
  void build();

  NeighborList ff, fw, ff_pf, fw_pf;  ///< fluid-fluid and fluid-wall: SPH (h) and pair force
  /// Active walls (all, images included) to fluid (owned and ghosts) within h + skin: each wall
  /// sums its density over its own row (canonical in reproducible mode).
  NeighborList wf;
  bool reproducible() const { return s_.run_case.neighbors.reproducible; }
  std::vector<double> x_at_build, y_at_build, z_at_build;
  std::vector<double> active_base_density;              ///< wall-wall density part (frozen) of active walls
  std::vector<double> fluid_inv_mass, active_inv_mass;  ///< 1/m of fluid and active, set with the lists
  double fluid_one_inv_mass = 0.0;                      ///< 1/m when all fluid on all ranks has one mass, else 0
  double fluid_lightest_mass = 0.0;                     ///< the least fluid mass on all ranks (with cohesion)

  std::size_t bytes() const;

  /// Calls f(j) for every fluid particle j (owned and ghosts: indices into SimState::fluid) whose
  /// position at the last build lies in the cells around p (cell size: h + skin). Every particle
  /// within h + skin/2 of p now is among them.
  template <class F>
  void for_fluid_near(const std::array<double, 3>& p, F&& f) const {
    for_near(fluid_grid_, p, f);
  }
  /// The same over the walls (SimState::walls, with their images).
  template <class F>
  void for_walls_near(const std::array<double, 3>& p, F&& f) const {
    for_near(wall_grid_, p, f);
  }

private:
  template <class F>
  static void for_near(const CellGrid& grid, const std::array<double, 3>& p, F& f) {
    const auto& order = grid.order();
    grid.for_each_neighbor_column(grid.coords_of(p[0], p[1], p[2]), [&](CellGrid::Range r) {
      for (std::uint32_t k = r.begin; k < r.end; ++k) f(order[k]);
    });
  }

  SimState& s_;
  CellGrid fluid_grid_, wall_grid_, fluid_pf_grid_, wall_pf_grid_;
  std::vector<double> wall_base_density_;  ///< wall-wall density of every wall in SimState::walls
};

/// Serial walk over the listed pairs of owned sources of `a` within `cutoff`, for analyses and
/// checks outside the time step: f(i, j, rx, ry, rz, r2). (Time-step passes use pair_pass.) A
/// full list is walked as a half list (a pair of two owned particles once, j > i), so a caller
/// that adds into an owned j as well sees each pair once in either mode.
template <class F>
void for_each_listed_pair(const NeighborList& list, const ParticleStore& a, const ParticleStore& b, double cutoff,
                          F&& f) {
  const double rc2 = cutoff * cutoff;
  for (std::size_t i = 0; i < a.n_owned(); ++i)
    for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
      const std::uint32_t j = list.index[k];
      if (list.full && j < a.n_owned() && j < i) continue;
      const double rx = a.x[i] - b.x[j], ry = a.y[i] - b.y[j], rz = a.z[i] - b.z[j];
      const double r2 = rx * rx + ry * ry + rz * rz;
      if (r2 < rc2) f(i, j, rx, ry, rz, r2);
    }
}

}  // namespace fracsph
