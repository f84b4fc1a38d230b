#include "fracsph/engine/interaction_lists.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fracsph/parallel/halo.hpp"

namespace fracsph {

void InteractionLists::setup_walls() {
  ParticleStore& walls = s_.walls;
  const auto& domain = s_.domain();
  build_image_ghosts(walls, domain, s_.ghost_cutoff);
  wall_grid_.build(walls.x.data(), walls.y.data(), walls.z.data(), walls.size(), s_.cutoff, domain.lower);
  if (s_.cohesion)
    wall_pf_grid_.build(walls.x.data(), walls.y.data(), walls.z.data(), walls.size(), s_.pf_cutoff, domain.lower);
  const WendlandC2& kernel = s_.kernel;
  const double h = kernel.h;
  wall_base_density_.assign(walls.size(), 0.0);
  const auto& order = wall_grid_.order();
#pragma omp parallel for schedule(static)
  for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(walls.n_owned()); ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    double rho = walls.m[i] * kernel.w_at_zero();
    wall_grid_.for_each_neighbor_column(
        wall_grid_.coords_of(walls.x[i], walls.y[i], walls.z[i]), [&](CellGrid::Range r) {
          for (std::uint32_t k = r.begin; k < r.end; ++k) {
            const std::uint32_t j = order[k];
            if (j == i) continue;
            const double dx = walls.x[i] - walls.x[j], dy = walls.y[i] - walls.y[j], dz = walls.z[i] - walls.z[j];
            const double rr = std::sqrt(dx * dx + dy * dy + dz * dz);
            if (rr < h) rho += walls.m[j] * kernel.w(rr);
          }
        });
    wall_base_density_[i] = rho;
  }
  for (std::size_t g = 0; g < walls.n_ghost(); ++g)
    wall_base_density_[walls.n_owned() + g] = wall_base_density_[walls.ghost_source[g]];
  for (std::size_t i = 0; i < walls.size(); ++i) {
    walls.rho[i] = wall_base_density_[i];
    walls.p[i] = s_.eos_wall.pressure(walls.rho[i]);
  }
}

void InteractionLists::sort_by_cell() {
  ParticleStore& fluid = s_.fluid;
  const int sort_every = s_.run_case.neighbors.sort_every;
  if (!(sort_every > 0 && s_.rebuilds % sort_every == 0 && fluid.n_owned() > 1)) return;
  // Cell order keeps neighbours close in memory; the grid's order is that permutation.
  fluid.clear_ghosts();
  CellGrid g;
  g.build(fluid.x.data(), fluid.y.data(), fluid.z.data(), fluid.n_owned(), s_.cutoff, s_.domain().lower);
  fluid.permute(g.order());
}

void InteractionLists::build() {
  ParticleStore& fluid = s_.fluid;
  const ParticleStore& walls = s_.walls;
  const auto& lower = s_.domain().lower;
  const bool canonical = reproducible();
  // Reproducible mode: each owned particle lists all its neighbours, in canonical order.
  const auto same_store_list = canonical ? build_full_list : build_half_list;
  fluid_grid_.build(fluid.x.data(), fluid.y.data(), fluid.z.data(), fluid.size(), s_.cutoff, lower);
  same_store_list(fluid, fluid_grid_, s_.cutoff, ff);
  if (s_.cohesion) {
    fluid_pf_grid_.build(fluid.x.data(), fluid.y.data(), fluid.z.data(), fluid.size(), s_.pf_cutoff, lower);
    same_store_list(fluid, fluid_pf_grid_, s_.pf_cutoff, ff_pf);
  }

  // Fluid-wall lists from the owned fluid against all walls, then compacted onto the walls they
  // touch. (The walls' density is each wall's own sum over wf, below.)
  NeighborList full, full_pf;
  std::vector<char> wall_owned(walls.size(), 0);
  std::fill(wall_owned.begin(), wall_owned.begin() + static_cast<std::ptrdiff_t>(walls.n_owned()), 1);
  build_cross_list(fluid, fluid.n_owned(), fluid.n_owned(), walls, wall_owned, wall_grid_, s_.cutoff, full);
  if (s_.cohesion && s_.wall_adhesion())
    build_cross_list(fluid, fluid.n_owned(), fluid.n_owned(), walls, wall_owned, wall_pf_grid_, s_.pf_cutoff, full_pf);
  std::vector<std::int64_t> compact(walls.size(), -1);
  std::vector<char> used(walls.size(), 0);
  for (const NeighborList* l : {&full, &full_pf})
    for (std::uint32_t j : l->index) {
      used[j] = 1;
      if (j >= walls.n_owned()) used[walls.ghost_source[j - walls.n_owned()]] = 1;
    }
  ParticleStore& active = s_.active;
  active = ParticleStore{};
  active_base_density.clear();
  for (std::size_t j = 0; j < walls.n_owned(); ++j) {
    if (!used[j]) continue;
    compact[j] = static_cast<std::int64_t>(active.size());
    active.add({walls.x[j], walls.y[j], walls.z[j]}, {walls.vx[j], walls.vy[j], walls.vz[j]}, walls.m[j], walls.rho[j],
               walls.id[j], Kind::wall, {walls.nx[j], walls.ny[j], walls.nz[j]}, walls.depth[j], walls.s_sf[j]);
    active_base_density.push_back(wall_base_density_[j]);
  }
  for (std::size_t j = walls.n_owned(); j < walls.size(); ++j) {
    if (!used[j]) continue;
    const std::size_t gidx = j - walls.n_owned();
    const auto owner = static_cast<std::uint32_t>(compact[walls.ghost_source[gidx]]);
    compact[j] = static_cast<std::int64_t>(active.size());
    active.add_ghost(owner, walls.ghost_map[gidx]);
    active.x.back() = walls.x[j];
    active.y.back() = walls.y[j];
    active.z.back() = walls.z[j];
    active_base_density.push_back(wall_base_density_[j]);
  }
  fw = std::move(full);  // the whole list (offsets, longest row), its targets renumbered onto `active`
  for (auto& j : fw.index) j = static_cast<std::uint32_t>(compact[j]);
  fw_pf = std::move(full_pf);
  for (auto& j : fw_pf.index) j = static_cast<std::uint32_t>(compact[j]);
  // Every active wall, images included, sums the fluid around itself: an image's neighbours may be
  // held by this rank where its original's are not (a rank at a periodic face holds the far
  // face's fluid as images only), so an image cannot take its original's density. The ghosts
  // reach 2h + skin wherever walls have images or there are several ranks (engine_setup.cpp).
  const std::vector<char> no_fluid_owned(fluid.size(), 0);  // unused: every source is owned
  build_cross_list(active, active.size(), active.size(), fluid, no_fluid_owned, fluid_grid_, s_.cutoff, wf);
  if (canonical) {
    sort_rows_canonically(fw, active);
    sort_rows_canonically(fw_pf, active);
    sort_rows_canonically(wf, fluid);
  }

  // The pair force's 1/m (PairForceEvaluator): the stores change only here, with the lists. A
  // scene without cohesion does not need them.
  if (s_.cohesion) {
    auto inverse = [](const std::vector<double>& m, std::vector<double>& out) {
      out.resize(m.size());
      for (std::size_t k = 0; k < m.size(); ++k) out[k] = 1.0 / m[k];
    };
    inverse(fluid.m, fluid_inv_mass);
    inverse(active.m, active_inv_mass);
    // One mass for all fluid on all ranks: the fluid-fluid pass needs no 1/m_j gather. Decided
    // for the whole run, not per rank: the two evaluators agree to round-off only (GCC may fuse
    // their multiply-adds differently), and a run on K ranks must evaluate what one rank does.
    // Ghosts are copies of fluid owned somewhere, so the owned masses decide.
    double lightest = std::numeric_limits<double>::infinity(), heaviest = -lightest;
    for (std::size_t i = 0; i < fluid.n_owned(); ++i) {
      lightest = std::min(lightest, fluid.m[i]);
      heaviest = std::max(heaviest, fluid.m[i]);
    }
    lightest = -s_.comm->max(-lightest);
    heaviest = s_.comm->max(heaviest);
    fluid_one_inv_mass = lightest == heaviest ? 1.0 / heaviest : 0.0;
    fluid_lightest_mass = lightest;  // the short core's time-step limit (TimeStepControl::core_limit)
  }

  const auto owned = static_cast<std::ptrdiff_t>(fluid.n_owned());
  x_at_build.assign(fluid.x.begin(), fluid.x.begin() + owned);
  y_at_build.assign(fluid.y.begin(), fluid.y.begin() + owned);
  z_at_build.assign(fluid.z.begin(), fluid.z.begin() + owned);
  ++s_.rebuilds;
}

std::size_t InteractionLists::bytes() const {
  return ff.bytes() + fw.bytes() + ff_pf.bytes() + fw_pf.bytes() + wf.bytes() +
         (x_at_build.capacity() * 3 + wall_base_density_.capacity() + active_base_density.capacity()) * sizeof(double);
}

}  // namespace fracsph
