#include <algorithm>
#include <cmath>
#include <tuple>
#include <omp.h>

#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

std::array<std::int64_t, 3> CellGrid::coords_of(double px, double py, double pz) const {
  return {static_cast<std::int64_t>(std::floor((px - origin_[0]) * inv_cell_)),
          static_cast<std::int64_t>(std::floor((py - origin_[1]) * inv_cell_)),
          static_cast<std::int64_t>(std::floor((pz - origin_[2]) * inv_cell_))};
}

std::uint64_t CellGrid::key_of(double px, double py, double pz) const {
  auto c = coords_of(px, py, pz);
  return pack(c[0], c[1], c[2]);
}

void CellGrid::build(const double* x, const double* y, const double* z, std::size_t n, double cell,
                     const std::array<double, 3>& origin) {
  cell_ = cell;
  inv_cell_ = 1.0 / cell;
  origin_ = origin;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> kv(n);
  for (std::size_t i = 0; i < n; ++i) kv[i] = {key_of(x[i], y[i], z[i]), static_cast<std::uint32_t>(i)};
  std::sort(kv.begin(), kv.end());
  order_.resize(n);
  keys_.clear();
  start_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    order_[i] = kv[i].second;
    if (i == 0 || kv[i].first != kv[i - 1].first) {
      keys_.push_back(kv[i].first);
      start_.push_back(static_cast<std::uint32_t>(i));
    }
  }
  start_.push_back(static_cast<std::uint32_t>(n));
}

namespace {

// Builds per-source candidate lists in parallel (static schedule: deterministic), then packs them.
// kHalf: sources and targets are one store and the rule is "ghost, or owned with j > i". Every
// index <= i is owned, and indices ascend within a cell, so a binary search per cell skips the
// owned j <= i without loading them: half the candidates of a half list are never touched.
template <bool kHalf, class Accept>
void build_list(std::size_t n_src, const double* sx, const double* sy, const double* sz, const ParticleStore& dst,
                const CellGrid& grid, double cutoff, Accept accept, NeighborList& out) {
  const double rc2 = cutoff * cutoff;
  const int nthreads = omp_get_max_threads();
  // Free the previous list first: keeping it alive while building doubles the peak memory.
  out.index = std::vector<std::uint32_t>();
  out.full = out.canonical = false;
  std::vector<std::vector<std::uint32_t>> local(nthreads);
  std::vector<std::uint32_t> count(n_src, 0);
  const auto& order = grid.order();
  const double* tx = dst.x.data();
  const double* ty = dst.y.data();
  const double* tz = dst.z.data();
  // Reserve the thread buffers from a 1-in-64 sample of the rows: growing them by doubling
  // would leave up to half their capacity unused and copy the list on every growth.
  std::size_t sampled = 0;
  for (std::size_t i = 0; i < n_src; i += 64) {
    const double xi = sx[i], yi = sy[i], zi = sz[i];
    grid.for_each_neighbor_column(grid.coords_of(xi, yi, zi), [&](CellGrid::Range r) {
      for (std::uint32_t k = r.begin; k < r.end; ++k) {
        const std::uint32_t j = order[k];
        const double dx = xi - tx[j], dy = yi - ty[j], dz = zi - tz[j];
        sampled += (dx * dx + dy * dy + dz * dz < rc2 && accept(static_cast<std::uint32_t>(i), j)) ? 1 : 0;
      }
    });
  }
  const std::size_t estimate = static_cast<std::size_t>(1.05 * 64.0 * static_cast<double>(sampled)) + 1024;
#pragma omp parallel num_threads(nthreads)
  {
    auto& buf = local[omp_get_thread_num()];
    buf.reserve(omp_get_thread_num() == 0 ? estimate : estimate / static_cast<std::size_t>(nthreads) + 1024);
    CellGrid::Range columns[27];
    int n_columns = 0;
    std::uint64_t cached_key = ~std::uint64_t(0);
#pragma omp for schedule(static)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n_src); ++ii) {
      const auto i = static_cast<std::uint32_t>(ii);
      const double xi = sx[i], yi = sy[i], zi = sz[i];
      const std::size_t before = buf.size();
      // Sources come in cell order, so consecutive ones usually share their 9 columns.
      const auto c = grid.coords_of(xi, yi, zi);
      const std::uint64_t key = CellGrid::pack(c[0], c[1], c[2]);
      if (key != cached_key) {
        n_columns = 0;
        if constexpr (kHalf)
          grid.for_each_neighbor_cell(c, [&](CellGrid::Range r) { columns[n_columns++] = r; });
        else
          grid.for_each_neighbor_column(c, [&](CellGrid::Range r) { columns[n_columns++] = r; });
        cached_key = key;
      }
      for (int col = 0; col < n_columns; ++col) {
        std::uint32_t k = columns[col].begin;
        if constexpr (kHalf)
          k = static_cast<std::uint32_t>(std::upper_bound(order.begin() + k, order.begin() + columns[col].end, i) -
                                         order.begin());
        for (; k < columns[col].end; ++k) {
          const std::uint32_t j = order[k];
          const double dx = xi - tx[j], dy = yi - ty[j], dz = zi - tz[j];
          if ((kHalf || accept(i, j)) && dx * dx + dy * dy + dz * dz < rc2) buf.push_back(j);
        }
      }
      // The row stays in the order its cells gave it (each cell's members ascending): sorting it
      // cost 0.5 s per rebuild of the 2 mL puddle (128 725 fluid, 2h pair-force list), 42 % of
      // the neighbour phase, and the passes over the lists ran no faster sorted (cohesion 3.99
      // against 3.97 s over 30 steps): the gathers are vectorised and each cell run is local.
      count[i] = static_cast<std::uint32_t>(buf.size() - before);
    }
  }
  out.offset.assign(n_src + 1, 0);
  out.longest_row = 0;
  for (std::size_t i = 0; i < n_src; ++i) {
    out.offset[i + 1] = out.offset[i] + count[i];
    out.longest_row = std::max(out.longest_row, count[i]);
  }
  // A static schedule hands thread t the t-th contiguous block of sources, so the thread buffers
  // concatenated in thread order are the list: move the first, append the others and free each.
  out.index = std::move(local[0]);
  out.index.reserve(out.offset[n_src]);
  for (int t = 1; t < nthreads; ++t) {
    out.index.insert(out.index.end(), local[t].begin(), local[t].end());
    local[t] = std::vector<std::uint32_t>();
  }
}

}  // namespace

void build_half_list(const ParticleStore& s, const CellGrid& grid, double cutoff, NeighborList& out) {
  const std::size_t n_owned = s.n_owned();
  build_list<true>(
      n_owned, s.x.data(), s.y.data(), s.z.data(), s, grid, cutoff,
      [n_owned](std::uint32_t i, std::uint32_t j) { return j >= n_owned || j > i; }, out);
}

void build_full_list(const ParticleStore& s, const CellGrid& grid, double cutoff, NeighborList& out) {
  build_list<false>(
      s.n_owned(), s.x.data(), s.y.data(), s.z.data(), s, grid, cutoff,
      [](std::uint32_t i, std::uint32_t j) { return j != i; }, out);
  sort_rows_canonically(out, s);
  out.full = true;
}

void sort_rows_canonically(NeighborList& list, const ParticleStore& t) {
  // Ids are unique per store except among periodic and mirror images of one particle, whose
  // positions differ: (id, x, y, z) orders every row alike on every rank. Positions are those
  // of the build, the same on every rank (an image is x + shift, computed one way). A particle
  // exactly on a mirror plane shares its position with its image, which has the velocity
  // mirrored: the velocity breaks that tie.
  const auto key = [&t](std::uint32_t a) {
    return std::make_tuple(t.id[a], t.x[a], t.y[a], t.z[a], t.vx[a], t.vy[a], t.vz[a]);
  };
  const auto before = [&key](std::uint32_t a, std::uint32_t b) { return key(a) < key(b); };
  const auto rows = static_cast<std::int64_t>(list.n_sources());
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < rows; ++i)
    std::sort(list.index.begin() + list.offset[static_cast<std::size_t>(i)],
              list.index.begin() + list.offset[static_cast<std::size_t>(i) + 1], before);
  list.canonical = true;
}

void build_cross_list(const ParticleStore& src, std::size_t n_src, std::size_t src_owned, const ParticleStore& dst,
                      const std::vector<char>& dst_owned, const CellGrid& grid, double cutoff, NeighborList& out) {
  build_list<false>(
      n_src, src.x.data(), src.y.data(), src.z.data(), dst, grid, cutoff,
      [&](std::uint32_t i, std::uint32_t j) { return i < src_owned || dst_owned[j]; }, out);
}

}  // namespace fracsph
