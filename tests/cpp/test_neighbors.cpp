#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/parallel/halo.hpp"
#include "fracsph/particles/particle_store.hpp"

using namespace fracsph;

namespace {

using Relation = std::set<std::pair<std::uint64_t, std::uint64_t>>;  // (id_i sees id_j)

// Brute force over all periodic images, with the same arithmetic as a ghost (x_j + shift).
Relation brute_force(const ParticleStore& s, const DomainParams& d, double rc) {
  Relation out;
  const auto len = d.length();
  for (std::size_t i = 0; i < s.n_owned(); ++i)
    for (std::size_t j = 0; j < s.n_owned(); ++j)
      for (int kx = -1; kx <= 1; ++kx)
        for (int ky = -1; ky <= 1; ++ky)
          for (int kz = -1; kz <= 1; ++kz) {
            if ((kx && !d.periodic[0]) || (ky && !d.periodic[1]) || (kz && !d.periodic[2])) continue;
            if (i == j && !kx && !ky && !kz) continue;
            const double jx = kx ? s.x[j] + kx * len[0] : s.x[j];
            const double jy = ky ? s.y[j] + ky * len[1] : s.y[j];
            const double jz = kz ? s.z[j] + kz * len[2] : s.z[j];
            const double dx = s.x[i] - jx, dy = s.y[i] - jy, dz = s.z[i] - jz;
            if (dx * dx + dy * dy + dz * dz < rc * rc) out.insert({s.id[i], s.id[j]});
          }
  return out;
}

Relation from_half_list(const ParticleStore& s, const NeighborList& list) {
  Relation out;
  for (std::size_t i = 0; i < list.n_sources(); ++i)
    for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
      const std::uint32_t j = list.index[k];
      out.insert({s.id[i], s.id[j]});
      if (j < s.n_owned()) out.insert({s.id[j], s.id[i]});
    }
  return out;
}

std::size_t mismatches(const Relation& a, const Relation& b) {
  std::size_t m = 0;
  for (const auto& p : a) m += b.count(p) ? 0 : 1;
  for (const auto& p : b) m += a.count(p) ? 0 : 1;
  return m;
}

}  // namespace

TEST_CASE("cell-list half list matches brute force, with periodic wraps and particles on cell faces", "[neighbors]") {
  const double rc = 1.0;
  for (int periodic_mask : {0, 1, 5, 7}) {
    DomainParams d;
    d.lower = {0, 0, 0};
    d.upper = {4.0, 3.0, 5.0};
    for (int a = 0; a < 3; ++a) d.periodic[a] = (periodic_mask >> a) & 1;
    ParticleStore s;
    std::mt19937_64 rng(42 + periodic_mask);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::uint64_t id = 0;
    // Random particles, then particles exactly on cell faces and on the domain faces.
    for (int n = 0; n < 300; ++n) s.add({u(rng) * 4.0, u(rng) * 3.0, u(rng) * 5.0}, {0, 0, 0}, 1, 1, id++, Kind::fluid);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 3; ++j) s.add({1.0 * i, 1.0 * j, 2.0}, {0, 0, 0}, 1, 1, id++, Kind::fluid);
    // Pairs at the cutoff plus and minus one ulp.
    s.add({1.5, 1.5, 3.5}, {0, 0, 0}, 1, 1, id++, Kind::fluid);
    s.add({1.5 + std::nextafter(rc, 2.0), 1.5, 3.5}, {0, 0, 0}, 1, 1, id++, Kind::fluid);
    s.add({1.5, 1.5 + std::nextafter(rc, 0.0), 3.5}, {0, 0, 0}, 1, 1, id++, Kind::fluid);
    build_image_ghosts(s, d, rc);
    CellGrid grid;
    grid.build(s.x.data(), s.y.data(), s.z.data(), s.size(), rc, d.lower);
    NeighborList list;
    build_half_list(s, grid, rc, list);
    const auto expect = brute_force(s, d, rc);
    const auto got = from_half_list(s, list);
    INFO("periodic mask " << periodic_mask);
    REQUIRE(expect.size() > 1000);
    REQUIRE(mismatches(expect, got) == 0);
    // No pair of two ghosts, and owned pairs listed once.
    std::set<std::pair<std::uint32_t, std::uint32_t>> owned_pairs;
    for (std::size_t i = 0; i < list.n_sources(); ++i)
      for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
        const std::uint32_t j = list.index[k];
        if (j < s.n_owned())
          REQUIRE(owned_pairs.insert({std::min<std::uint32_t>(i, j), std::max<std::uint32_t>(i, j)}).second);
      }
  }
}

TEST_CASE("reproducible mode: a full canonical list gives every particle the same rows whatever the store order",
          "[neighbors]") {
  // The rows as (id, x, y, z) sequences, per source id: what a pass sums, in its order.
  using Row = std::vector<std::array<double, 4>>;
  auto rows_by_id = [](const ParticleStore& s, const NeighborList& list) {
    std::map<std::uint64_t, Row> out;
    for (std::size_t i = 0; i < list.n_sources(); ++i) {
      Row& row = out[s.id[i]];
      for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
        const std::uint32_t j = list.index[k];
        row.push_back({static_cast<double>(s.id[j]), s.x[j], s.y[j], s.z[j]});
      }
    }
    return out;
  };
  DomainParams d;
  d.lower = {0, 0, 0};
  d.upper = {4.0, 3.0, 1.5};  // z shorter than 2 cutoffs: a row holds two images of one particle
  d.periodic = {true, false, true};
  const double rc = 1.0;
  auto make = [&](unsigned shuffle_seed) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<std::array<double, 3>> pts(250);
    for (auto& p : pts) p = {u(rng) * 4.0, u(rng) * 3.0, u(rng) * 1.5};
    std::vector<std::uint64_t> order(pts.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::shuffle(order.begin(), order.end(), std::mt19937_64(shuffle_seed));
    ParticleStore s;
    for (std::uint64_t id : order) s.add(pts[id], {0, 0, 0}, 1, 1, id, Kind::fluid);
    build_image_ghosts(s, d, rc);
    return s;
  };
  const ParticleStore a = make(1), b = make(2);
  CellGrid ga, gb;
  ga.build(a.x.data(), a.y.data(), a.z.data(), a.size(), rc, d.lower);
  gb.build(b.x.data(), b.y.data(), b.z.data(), b.size(), rc, d.lower);
  NeighborList la, lb, half;
  build_full_list(a, ga, rc, la);
  build_full_list(b, gb, rc, lb);
  build_half_list(a, ga, rc, half);
  REQUIRE(la.full);
  REQUIRE(la.canonical);
  REQUIRE_FALSE(half.full);
  // Twice the half list's owned pairs, once its ghost pairs: the same relation, seen from both sides.
  std::size_t owned_pairs = 0, ghost_pairs = 0;
  for (std::uint32_t j : half.index) (j < a.n_owned() ? owned_pairs : ghost_pairs) += 1;
  REQUIRE(la.pairs() == 2 * owned_pairs + ghost_pairs);
  const auto ra = rows_by_id(a, la), rb = rows_by_id(b, lb);
  REQUIRE(ra.size() == 250);
  REQUIRE(ra == rb);  // bitwise: ids, image positions and their order
  bool two_images = false;
  for (const auto& [id, row] : ra)
    for (std::size_t k = 1; k < row.size(); ++k) {
      REQUIRE(row[k - 1][0] <= row[k][0]);
      two_images = two_images || row[k - 1][0] == row[k][0];
    }
  REQUIRE(two_images);  // the tie-break by position was exercised
}

TEST_CASE("a periodic box shorter than the cutoff gets several images", "[neighbors]") {
  DomainParams d;
  d.lower = {0, 0, 0};
  d.upper = {0.6, 5.0, 5.0};
  d.periodic = {true, false, false};
  ParticleStore s;
  s.add({0.3, 2.5, 2.5}, {0, 0, 0}, 1, 1, 0, Kind::fluid);
  build_image_ghosts(s, d, 1.0);
  // Images at x = 0.3 + k 0.6 within [-1, 1.6): k = -2, -1, 1, 2.
  REQUIRE(s.n_ghost() == 4);
  CellGrid grid;
  grid.build(s.x.data(), s.y.data(), s.z.data(), s.size(), 1.0, d.lower);
  NeighborList list;
  build_half_list(s, grid, 1.0, list);
  REQUIRE(list.pairs() == 2);  // images at distance 0.6 (k = +-1); 1.2 is beyond the cutoff
}

TEST_CASE("mirror planes: images reflect position and every vector field; corners get both reflections",
          "[neighbors][symmetry]") {
  DomainParams d;
  d.lower = {0, 0, 0};
  d.upper = {4.0, 4.0, 4.0};
  d.symmetry_lower = {true, true, false};
  d.symmetry_upper = {true, false, false};
  ParticleStore s;
  s.add({0.3, 0.2, 2.0}, {1.0, 2.0, 3.0}, 1, 1, 7, Kind::wall, {0.6, 0.0, 0.8}, 0.25);
  s.add({2.0, 2.0, 2.0}, {1.0, 1.0, 1.0}, 1, 1, 8, Kind::fluid);   // beyond the cutoff of every plane
  s.add({3.6, 2.0, 2.0}, {-1.0, 0.0, 0.0}, 1, 1, 9, Kind::fluid);  // near the upper x plane only
  build_image_ghosts(s, d, 1.0);
  // Particle 7: images in x = 0, in y = 0, and in both (the corner); particle 9: in x = 4.
  REQUIRE(s.n_ghost() == 4);
  std::set<std::array<double, 3>> at;
  for (std::size_t g = s.n_owned(); g < s.size(); ++g) {
    at.insert({s.x[g], s.y[g], s.z[g]});
    const double sx = s.id[g] == 9 ? -1.0 : (s.x[g] < 0 ? -1.0 : 1.0), sy = s.y[g] < 0 ? -1.0 : 1.0;
    const std::size_t src = s.id[g] == 7 ? 0 : 2;
    REQUIRE(s.ghost_source[g - s.n_owned()] == src);
    REQUIRE(s.vx[g] == sx * s.vx[src]);
    REQUIRE(s.vy[g] == sy * s.vy[src]);
    REQUIRE(s.vz[g] == s.vz[src]);
    REQUIRE(s.nx[g] == sx * s.nx[src]);
    REQUIRE(s.nz[g] == s.nz[src]);
    REQUIRE(s.depth[g] == s.depth[src]);
  }
  REQUIRE(at ==
          std::set<std::array<double, 3>>{{-0.3, 0.2, 2.0}, {0.3, -0.2, 2.0}, {-0.3, -0.2, 2.0}, {4.4, 2.0, 2.0}});
  // Forward refreshes an image through its map.
  s.x[0] = 0.5;
  s.vx[0] = -2.0;
  s.forward(ParticleStore::kForwardKinematics);
  for (std::size_t g = s.n_owned(); g < s.size(); ++g)
    if (s.id[g] == 7 && s.x[g] < 0) {
      REQUIRE(s.x[g] == -0.5);
      REQUIRE(s.vx[g] == 2.0);
    }
  // A particle beyond a mirror plane is reflected back, its vector fields with it.
  s.clear_ghosts();
  s.x[1] = -0.1;
  s.vx[1] = -3.0;
  s.ax[1] = -4.0;
  s.x[2] = 4.2;
  fold_into_domain(s, d);
  REQUIRE(s.x[1] == Approx(0.1));
  REQUIRE(s.vx[1] == 3.0);
  REQUIRE(s.ax[1] == 4.0);
  REQUIRE(s.vy[1] == 1.0);
  REQUIRE(s.x[2] == Approx(3.8));
  REQUIRE(s.vx[2] == 1.0);
}

TEST_CASE("cross list lists a pair when either side is owned", "[neighbors]") {
  DomainParams d;
  d.lower = {0, 0, 0};
  d.upper = {3.0, 3.0, 3.0};
  d.periodic = {true, false, false};
  ParticleStore fluid, walls;
  fluid.add({0.1, 1.0, 1.0}, {0, 0, 0}, 1, 1, 0, Kind::fluid);
  walls.add({2.9, 1.0, 1.5}, {0, 0, 0}, 1, 1, 1, Kind::wall);
  walls.add({1.5, 1.0, 1.0}, {0, 0, 0}, 1, 1, 2, Kind::wall);
  build_image_ghosts(fluid, d, 1.0);
  build_image_ghosts(walls, d, 1.0);
  CellGrid grid;
  grid.build(walls.x.data(), walls.y.data(), walls.z.data(), walls.size(), 1.0, d.lower);
  std::vector<char> owned(walls.size(), 0);
  owned[0] = owned[1] = 1;
  NeighborList list;
  build_cross_list(fluid, fluid.size(), fluid.n_owned(), walls, owned, grid, 1.0, list);
  // owned fluid 0 sees the ghost of wall 1 (across x = 0); the fluid ghost near x = 3 sees wall 1.
  REQUIRE(list.pairs() == 2);
}

TEST_CASE("particle store: add, remove, permute keep every field together", "[store]") {
  ParticleStore s;
  for (int i = 0; i < 5; ++i)
    s.add({1.0 * i, 2.0 * i, 3.0 * i}, {0.1 * i, 0, 0}, 1.0 + i, 1000.0 + i, 100 + i, Kind::fluid);
  s.permute({4, 3, 2, 1, 0});
  REQUIRE(s.id[0] == 104);
  REQUIRE(s.x[0] == 4.0);
  REQUIRE(s.m[0] == 5.0);
  REQUIRE(s.vx[4] == 0.0);
  std::vector<char> remove{0, 1, 0, 1, 0};
  s.remove_if(remove);
  REQUIRE(s.n_owned() == 3);
  REQUIRE(s.id == std::vector<std::uint64_t>{104, 102, 100});
  REQUIRE(s.rho == std::vector<double>{1004.0, 1002.0, 1000.0});
  REQUIRE(s.z[1] == 6.0);
  // A ghost copies its source and keeps the shift; forward refreshes it.
  s.add_ghost(0, ImageMap::shifted({10.0, 0.0, 0.0}));
  REQUIRE(s.n_ghost() == 1);
  REQUIRE(s.x[3] == 14.0);
  s.x[0] = 5.0;
  s.forward(ParticleStore::kForwardKinematics);
  REQUIRE(s.x[3] == 15.0);
  REQUIRE(s.id[3] == 104);
  s.clear_ghosts();
  REQUIRE(s.size() == 3);
}
