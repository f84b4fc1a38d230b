// Domain decomposition tests, run by ctest under mpirun at 1, 2, 3 and 4 ranks (oversubscribed).
// Each test reduces its verdict over ranks (verdict() below) before asserting, so every rank
// passes or fails it together and the next test's collectives still match.
#include <catch2/catch.hpp>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "fracsph/core/engine.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/parallel/halo.hpp"
#include "test_support.hpp"

using namespace fracsph;
namespace fs = std::filesystem;

namespace {

std::shared_ptr<Communicator> world() { return communicator_from_fortran(MPI_Comm_c2f(MPI_COMM_WORLD)); }

/// Rank 0's value of a figure computed there, on every rank.
double from_root(const Communicator& comm, double v) {
  std::vector<double> b{v};
  comm.broadcast(b, 0);
  return b[0];
}

/// A folder every rank agrees on, emptied by rank 0.
std::string shared_dir(const Communicator& comm, const char* name) {
  const auto d = fs::temp_directory_path() / ("fracsph-mpi-" + std::to_string(comm.size()) + "-" + name);
  if (comm.rank() == 0) {
    fs::remove_all(d);
    fs::create_directories(d);
  }
  comm.barrier();
  return d.string();
}

double kinetic_energy(const ParticleStore& s) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.n_owned(); ++i)
    e += 0.5 * s.m[i] * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i]);
  return e;
}

struct Deviation {
  double position_dx = 0.0, kinetic_rel = 0.0;
  bool same_ids = true, bitwise = true;
};

/// Compares two stores sorted by id (rank 0's gathered runs).
Deviation compare(const ParticleStore& a, const ParticleStore& b, double dx) {
  Deviation d;
  if (a.n_owned() != b.n_owned()) {
    d.same_ids = d.bitwise = false;
    return d;
  }
  for (std::size_t i = 0; i < a.n_owned(); ++i) {
    d.same_ids = d.same_ids && a.id[i] == b.id[i];
    const double e = std::max({std::abs(a.x[i] - b.x[i]), std::abs(a.y[i] - b.y[i]), std::abs(a.z[i] - b.z[i])});
    d.position_dx = std::max(d.position_dx, e / dx);
    d.bitwise = d.bitwise && a.x[i] == b.x[i] && a.y[i] == b.y[i] && a.z[i] == b.z[i] && a.vx[i] == b.vx[i] &&
                a.vy[i] == b.vy[i] && a.vz[i] == b.vz[i] && a.rho[i] == b.rho[i] && a.p[i] == b.p[i];
  }
  const double ka = kinetic_energy(a), kb = kinetic_energy(b);
  d.kinetic_rel = ka > 0 ? std::abs(ka - kb) / ka : std::abs(kb);
  return d;
}

/// A decomposed run against the one-rank run of the same engine, on every rank: rank 0 gathers
/// both and compares them, and every rank gets the verdict.
Deviation against_one_rank(const Engine& par, const Engine& ser, const Communicator& comm, double dx) {
  const ParticleStore a = par.gather_fluid();
  const ParticleStore b = gather_owned(ser.fluid(), Communicator{}, 0, true);
  Deviation dev;
  if (comm.rank() == 0) dev = compare(a, b, dx);
  dev.position_dx = from_root(comm, dev.position_dx);
  dev.kinetic_rel = from_root(comm, dev.kinetic_rel);
  dev.same_ids = from_root(comm, dev.same_ids ? 1.0 : 0.0) == 1.0;
  dev.bitwise = from_root(comm, dev.bitwise ? 1.0 : 0.0) == 1.0;
  return dev;
}

}  // namespace

TEST_CASE("decomposed neighbour sets match brute force, and no particle is lost or doubled", "[mpi]") {
  auto comm = world();
  const double dx = 1e-3, cutoff = 1.2 * 3.42 * dx;
  const int n = 11;
  DomainParams d;
  d.upper = {n * dx, n * dx, n * dx};
  d.periodic = {true, true, false};
  // Every rank makes the same cloud; each starts with a contiguous share of it.
  InitialParticles full = test::jittered_box(n, dx, 0.45, 0.0, 11);
  const std::size_t N = full.size();
  for (std::size_t i = 0; i < N; ++i) full.mass[i] = (1.0 + static_cast<double>(i % 7)) / 1024.0;  // exact sums
  ParticleStore s;
  const auto P = static_cast<std::size_t>(comm->size()), me = static_cast<std::size_t>(comm->rank());
  std::vector<double> xyz, w;
  for (std::size_t i = N * me / P; i < N * (me + 1) / P; ++i) {
    s.add({full.position[3 * i], full.position[3 * i + 1], full.position[3 * i + 2]}, {0, 0, 0}, full.mass[i], 1000.0,
          full.id[i], Kind::fluid);
    xyz.insert(xyz.end(), {full.position[3 * i], full.position[3 * i + 1], full.position[3 * i + 2]});
    w.push_back(1.0);
  }
  const RcbPartition part(xyz, w, comm->size(), domain_box(d), *comm);
  migrate(s, part, *comm);
  Halo halo;
  halo.build(s, d, part, cutoff, *comm);
  CellGrid grid;
  grid.build(s.x.data(), s.y.data(), s.z.data(), s.size(), cutoff, d.lower);
  NeighborList list;
  build_half_list(s, grid, cutoff, list);

  std::vector<std::set<std::uint64_t>> found(s.n_owned());
  const double rc2 = cutoff * cutoff;
  for (std::size_t i = 0; i < s.n_owned(); ++i)
    for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
      const std::uint32_t j = list.index[k];
      const double rx = s.x[i] - s.x[j], ry = s.y[i] - s.y[j], rz = s.z[i] - s.z[j];
      if (rx * rx + ry * ry + rz * rz >= rc2) continue;
      found[i].insert(s.id[j]);
      if (j < s.n_owned()) found[j].insert(s.id[i]);
    }
  std::int64_t mismatches = 0, wrong_owner = 0;
  for (std::size_t i = 0; i < s.n_owned(); ++i) {
    wrong_owner += part.locate({s.x[i], s.y[i], s.z[i]}) != comm->rank();
    std::set<std::uint64_t> expect;
    for (std::size_t k = 0; k < N; ++k) {
      if (full.id[k] == s.id[i]) continue;
      double r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        double r = (a == 0 ? s.x[i] : a == 1 ? s.y[i] : s.z[i]) - full.position[3 * k + a];
        if (d.periodic[a]) r -= std::round(r / (n * dx)) * (n * dx);  // minimum image (box > 2 cutoff)
        r2 += r * r;
      }
      if (r2 < rc2) expect.insert(full.id[k]);
    }
    std::vector<std::uint64_t> diff;
    std::set_symmetric_difference(found[i].begin(), found[i].end(), expect.begin(), expect.end(),
                                  std::back_inserter(diff));
    mismatches += static_cast<std::int64_t>(diff.size());
  }
  double mass = 0.0, mass_ref = 0.0;
  for (std::size_t i = 0; i < s.n_owned(); ++i) mass += s.m[i];
  for (std::size_t i = 0; i < N; ++i) mass_ref += full.mass[i];
  const ParticleStore all = gather_owned(s, *comm, 0, true);
  bool ids_once = true;
  if (comm->rank() == 0) {
    ids_once = all.n_owned() == N;
    for (std::size_t i = 0; ids_once && i < N; ++i) ids_once = all.id[i] == i;
  }
  INFO("ranks " << comm->size() << ", remote ghosts here " << halo.remote_ghosts());
  REQUIRE(comm->sum(mismatches) == 0);
  REQUIRE(comm->sum(wrong_owner) == 0);
  REQUIRE(comm->sum(static_cast<std::int64_t>(s.n_owned())) == static_cast<std::int64_t>(N));
  REQUIRE(comm->sum(mass) == mass_ref);
  REQUIRE(from_root(*comm, ids_once ? 1.0 : 0.0) == 1.0);
  if (comm->size() > 1) REQUIRE(comm->sum(static_cast<std::int64_t>(halo.remote_ghosts())) > 0);
}

namespace {

// The cohesive, wetting block (test::scene_case) for 100 steps on all ranks against one rank,
// with `physics` keys over the scene's.
void matches_one_rank_after_100_steps(const Json& physics) {
  auto comm = world();
  const double dx = 5e-4;
  const int n = 8;
  Json j = test::scene_case("", dx, n);
  j["output"].erase("directory");
  j["neighbors"]["rebalance_threshold"] = 1.0;  // re-cut at every list rebuild: exercise it
  for (const auto& [key, value] : physics.items()) j["physics"][key] = value;
  const InitialParticles init = test::scene_particles(dx, n, 0.2);
  Engine par(parse_case(j), init, comm);
  par.run_steps(100);
  Engine ser(parse_case(j), init);  // every rank runs the one-rank reference itself
  ser.run_steps(100);
  const Deviation dev = against_one_rank(par, ser, *comm, dx);
  const double pos = dev.position_dx, ke = dev.kinetic_rel, same = dev.same_ids ? 1.0 : 0.0;
  INFO("ranks " << comm->size() << ": position deviation " << pos << " dx, kinetic energy " << ke << " relative, "
                << par.rebalances() << " re-cuts, " << par.list_rebuilds() << " rebuilds");
  REQUIRE(same == 1.0);
  REQUIRE(pos <= 1e-10);
  REQUIRE(ke <= 1e-10);
  REQUIRE(par.list_rebuilds() > 2);  // particles moved: migration and ghosts were rebuilt
  if (comm->size() > 1) REQUIRE(par.rebalances() >= 2);
}

}  // namespace

TEST_CASE("100 steps on many ranks match the one-rank run to 1e-10 dx", "[mpi]") {
  matches_one_rank_after_100_steps(Json::object());
}

TEST_CASE("with particle shifting, 100 steps on many ranks match the one-rank run to 1e-10 dx", "[mpi][shifting]") {
  // The shift reads ghost positions (other ranks' and images'): the same sums on every rank.
  matches_one_rank_after_100_steps({{"particle_shifting", 0.5}});
}

TEST_CASE("momentum is conserved across ranks in a periodic box", "[mpi]") {
  auto comm = world();
  const double dx = 1e-3;
  const InitialParticles init = test::jittered_box(8, dx, 0.1, 0.05, 3);
  Engine e(parse_case(test::basic_case(dx, 8 * dx, true)), init, comm);
  auto momentum = [&](double& scale) {
    std::vector<double> p{0, 0, 0, 0};
    const auto& f = e.fluid();
    for (std::size_t i = 0; i < f.n_owned(); ++i) {
      p[0] += f.m[i] * f.vx[i], p[1] += f.m[i] * f.vy[i], p[2] += f.m[i] * f.vz[i];
      p[3] += f.m[i] * std::sqrt(f.vx[i] * f.vx[i] + f.vy[i] * f.vy[i] + f.vz[i] * f.vz[i]);
    }
    comm->sum_in_place(p);
    scale = p[3];
    return p;
  };
  double scale0 = 0, scale1 = 0;
  const auto p0 = momentum(scale0);
  e.run_steps(300);
  const auto p1 = momentum(scale1);
  for (int c = 0; c < 3; ++c) REQUIRE(std::abs(p1[c] - p0[c]) <= 1e-12 * scale0);
  REQUIRE(e.fluid_count() == 512);
}

TEST_CASE("a restart on the same ranks continues bitwise", "[mpi][checkpoint]") {
  auto comm = world();
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = shared_dir(*comm, "restart");
  const Json j = test::scene_case(out, dx, n);
  const InitialParticles init = test::scene_particles(dx, n, 0.2);
  Engine a(parse_case(j), init, comm);
  a.run_steps(60);
  const std::string path = a.write_checkpoint();
  a.run_steps(60);
  Engine b(parse_case(j), read_checkpoint_file(path), comm);
  b.run_steps(60);
  // Bitwise on every rank, in the rank's own order: the same particles, the same sums.
  const auto& fa = a.fluid();
  const auto& fb = b.fluid();
  std::int64_t differ = fa.n_owned() != fb.n_owned();
  for (std::size_t i = 0; !differ && i < fa.n_owned(); ++i)
    differ += fa.id[i] != fb.id[i] || fa.x[i] != fb.x[i] || fa.y[i] != fb.y[i] || fa.z[i] != fb.z[i] ||
              fa.vx[i] != fb.vx[i] || fa.vy[i] != fb.vy[i] || fa.vz[i] != fb.vz[i] || fa.rho[i] != fb.rho[i] ||
              fa.p[i] != fb.p[i];
  REQUIRE(comm->sum(differ) == 0);
  REQUIRE(b.time() == a.time());
  REQUIRE(b.list_rebuilds() == a.list_rebuilds());
  REQUIRE(b.rebalances() <= a.rebalances());
}

TEST_CASE("a restart on another rank count continues within 1e-10 dx", "[mpi][checkpoint]") {
  // The first ranks - 1 ranks (1 when alone) write the checkpoint; all ranks continue from it:
  // at 3 ranks this is the "from 2 onto 3".
  auto comm = world();
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = shared_dir(*comm, "recut");
  const Json j = test::scene_case(out, dx, n);
  const InitialParticles init = test::scene_particles(dx, n, 0.2);
  const int writers = std::max(1, comm->size() - 1);
  MPI_Comm sub;
  MPI_Comm_split(MPI_COMM_WORLD, comm->rank() < writers ? 0 : MPI_UNDEFINED, comm->rank(), &sub);
  std::string path;
  ParticleStore reference;
  std::int64_t writer_ranks = 0;
  std::string failure;
  if (sub != MPI_COMM_NULL) {
    // A failure here must not skip the world collectives below (the other ranks wait in them).
    try {
      Engine a(parse_case(j), init, communicator_from_fortran(MPI_Comm_c2f(sub)));
      a.run_steps(60);
      path = a.write_checkpoint();
      a.run_steps(60);
      reference = a.gather_fluid();  // on world rank 0, which is the sub-communicator's rank 0
      writer_ranks = a.ranks();
    } catch (const std::exception& e) { failure = e.what(); }
    MPI_Comm_free(&sub);
  }
  INFO(failure);
  REQUIRE(comm->sum(static_cast<std::int64_t>(!failure.empty())) == 0);
  comm->broadcast(path, 0);
  Engine b(parse_case(j), read_checkpoint_file(path), comm);
  REQUIRE(b.step_count() == 60);
  b.run_steps(60);
  const ParticleStore got = b.gather_fluid();
  Deviation dev;
  if (comm->rank() == 0) dev = compare(reference, got, dx);
  const double pos = from_root(*comm, dev.position_dx), ke = from_root(*comm, dev.kinetic_rel);
  INFO("checkpoint on " << comm->max(writer_ranks) << " rank(s), continued on " << comm->size() << ": " << pos
                        << " dx, kinetic energy " << ke);
  REQUIRE(from_root(*comm, dev.same_ids ? 1.0 : 0.0) == 1.0);
  REQUIRE(pos <= 1e-10);
  REQUIRE(ke <= 1e-10);
}

TEST_CASE("fluid leaving through an outflow face is counted once on many ranks, as on one", "[mpi][outflow]") {
  // A cohesive block falling off the side of its plate: x+ is an outflow face.
  auto comm = world();
  const double dx = 5e-4;
  const int n = 8;
  Json j = test::sliding_off_case("", dx, n);
  j["output"].erase("directory");
  const InitialParticles init = test::scene_particles(dx, n, 0.0);
  Engine par(parse_case(j), init, comm);
  Engine ser(parse_case(j), init);
  for (int k = 0; k < 6; ++k) {
    par.run_steps(50);
    ser.run_steps(50);
    INFO("ranks " << comm->size() << ", step " << par.step_count() << ": out " << par.outflow().total_particles()
                  << " against " << ser.outflow().total_particles() << " on one rank");
    REQUIRE(par.outflow().particles == ser.outflow().particles);
    REQUIRE(par.outflow().mass[1] == Approx(ser.outflow().mass[1]).epsilon(1e-12));
    REQUIRE(par.fluid_count() + par.outflow().total_particles() == static_cast<std::int64_t>(n * n * n));
    REQUIRE(comm->sum(static_cast<std::int64_t>(par.fluid().n_owned())) == par.fluid_count());
  }
  REQUIRE(ser.outflow().particles[1] > 0);
  REQUIRE(ser.fluid_count() > 0);
}

TEST_CASE("a run that starts with no fluid at all runs on every rank without hanging", "[mpi]") {
  auto comm = world();
  const double dx = 5e-4;
  Json j = test::scene_case("", dx, 8);
  j["output"].erase("directory");
  Engine e(parse_case(j), test::scene_particles(dx, 8, 0.0, false), comm);
  e.run_steps(20);
  REQUIRE(e.fluid_count() == 0);
  REQUIRE(e.step_count() == 20);
  REQUIRE(comm->sum(static_cast<std::int64_t>(e.fluid().n_owned())) == 0);
}

TEST_CASE("right after balancing, the work imbalance is <= 1.05 (block on a large plate)", "[mpi][rcb]") {
  // A fluid block in one corner of a plate four times its footprint: most walls are idle and
  // carry no work, so equal boxes would be far off; the RCB cuts weigh work only.
  auto comm = world();
  const double dx = 5e-4;
  const int n = 10, plate = 20;
  Json j = test::scene_case("", dx, plate);
  j["output"].erase("directory");
  j["domain"]["periodic"] = {false, false, false};
  j["physics"]["body_force"] = {2.0, 0.0, -9.81};  // it slides along x
  InitialParticles p = test::jittered_box(n, dx, 0.05, 0.0, 5);
  for (std::size_t i = 0; i < p.size(); ++i) p.position[3 * i] += 2 * dx, p.position[3 * i + 1] += 2 * dx;
  test::add_wall_plate(p, dx, plate, plate);
  Engine e(parse_case(j), p, comm);
  INFO("ranks " << comm->size() << ": imbalance after the first cut " << e.imbalance_after_balance());
  REQUIRE(e.imbalance_after_balance() <= 1.05);
  e.run_steps(100);
  INFO("after 100 steps: imbalance " << e.imbalance() << ", " << e.rebalances() << " re-cuts, last "
                                     << e.imbalance_after_balance());
  REQUIRE(e.imbalance_after_balance() <= 1.05);
}

TEST_CASE("inlets let in the same particles, with the same ids, on many ranks as on one", "[mpi][inlet]") {
  // A tube (with jitter and rate noise) and an area source over a cohesive block on its plate.
  auto comm = world();
  const double dx = 5e-4;
  const int n = 8;
  Json j = test::scene_case("", dx, n);
  j["output"].erase("directory");
  j["inlets"] = Json::array({Json{{"kind", "tube"},
                                  {"center", {4 * dx, 4 * dx, 14 * dx}},
                                  {"direction", {0.0, 0.0, -1.0}},
                                  {"inner_diameter", 3 * dx},
                                  {"flow_rate", 6.25e-8},
                                  {"seed", 5},
                                  {"rate_noise", 0.3},
                                  {"rate_noise_time", 0.005},
                                  {"position_jitter_over_dx", 0.2}},
                             Json{{"kind", "area"},
                                  {"center", {4 * dx, 4 * dx, 20 * dx}},
                                  {"direction", {0.0, 0.0, -1.0}},
                                  {"edge1", {6 * dx, 0.0, 0.0}},
                                  {"edge2", {0.0, 6 * dx, 0.0}},
                                  {"flow_rate", 6e-8},
                                  {"seed", 9}}});
  // Particles emitted onto the cohesive block splash off it faster than c0 = 1.5 m/s (Mach 1.18
  // at step 190, measured): a test of ids, not of the weakly compressible regime.
  j["neighbors"]["mach_limit"] = 0.0;
  const InitialParticles init = test::scene_particles(dx, n, 0.0);
  Engine par(parse_case(j), init, comm);
  Engine ser(parse_case(j), init);
  par.run_steps(400);
  ser.run_steps(400);
  const Deviation dev = against_one_rank(par, ser, *comm, dx);
  const double pos = dev.position_dx, same = dev.same_ids ? 1.0 : 0.0;
  INFO("ranks " << comm->size() << ": " << par.inlets().state(0).emitted << " + " << par.inlets().state(1).emitted
                << " particles in, position deviation " << pos << " dx");
  for (std::size_t k = 0; k < 2; ++k) {
    REQUIRE(par.inlets().state(k).emitted == ser.inlets().state(k).emitted);
    REQUIRE(par.inlets().state(k).draws == ser.inlets().state(k).draws);
    REQUIRE(par.inlets().state(k).emitted > 5);
  }
  REQUIRE(par.next_id() == ser.next_id());
  REQUIRE(same == 1.0);
  // Round-off of the other summation order, grown by the falling particles' impacts on the block:
  // 1.0e-9 dx on 2 ranks after 400 steps (a decision about a site is exact; its outcome matches).
  REQUIRE(pos <= 1e-7);
  REQUIRE(par.fluid_count() ==
          static_cast<std::int64_t>(n * n * n) + par.inlets().state(0).emitted + par.inlets().state(1).emitted);
}
