#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fracsph/core/engine.hpp"
#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/particles/particle_store.hpp"
#include "fracsph/physics/pair_force_tartakovsky.hpp"
#include "fracsph/physics/pair_loop.hpp"
#include "test_support.hpp"

using namespace fracsph;

TEST_CASE("pair-force profiles: value at 0, sign, range (physics.md section 3)", "[pairforce]") {
  const double h = 1.0;
  auto lit = PairForceProfile::named("literal", h);
  REQUIRE(lit.range() == Approx(2.0));
  REQUIRE(lit.value(0.0) == Approx(0.0).margin(1e-15));
  for (double r = 0.05; r < 2.0; r += 0.05) REQUIRE(lit.value(r) < 0.0);  // attractive everywhere
  REQUIRE(lit.value(2.0) == 0.0);
  REQUIRE(lit.value(2.5) == 0.0);
  auto lc = PairForceProfile::named("literal_core", h);
  REQUIRE(lc.range() == Approx(2.0));
  REQUIRE(lc.value(0.0) == Approx(2.0 - 0.125));  // repulsive core
  REQUIRE(lc.value(1.2) < 0.0);                   // literal attraction beyond h
  REQUIRE(lc.value(1.2) == Approx(lit.value(1.2)));
  auto core = PairForceProfile::named("repulsive_core", h);
  REQUIRE(core.range() == Approx(1.0));
  REQUIRE(core.value(0.0) == Approx(1.0));
  REQUIRE(core.value(0.1) > 0.0);
  REQUIRE(core.value(0.7) < 0.0);
  REQUIRE(core.value(1.0) == 0.0);
  auto att = PairForceProfile::named("attractive_only", h);
  REQUIRE(att.value(0.0) == Approx(0.0).margin(1e-15));
  REQUIRE(att.value(0.3) < 0.0);
  auto cosine = PairForceProfile::named("cosine", h);
  REQUIRE(cosine.value(0.0) == Approx(1.0));
  REQUIRE(cosine.value(0.5) < 0.0);
  REQUIRE(cosine.value(1.0) == 0.0);
  REQUIRE_THROWS(PairForceProfile::named("litteral", h));
  REQUIRE(PairForceProfile::shape(0.0) == 1.0);
  REQUIRE(PairForceProfile::shape(0.5) == Approx(0.25));
  REQUIRE(PairForceProfile::shape(1.0) == 0.0);
}

TEST_CASE("the short core adds C w(r / (a3 h)) inside a3 h and nothing beyond; every evaluator applies it",
          "[pairforce]") {
  const double h = 1e-3;
  const auto lit = PairForceProfile::named("literal", h);
  PairForceProfile cored = lit;
  cored.c = 20.0;
  cored.a3 = 0.175;
  cored = cored.with_scales();
  REQUIRE(!lit.has_core());
  REQUIRE(cored.has_core());
  REQUIRE(cored.range() == Approx(lit.range()));  // the core is shorter than the attraction
  REQUIRE(cored.value(0.0) == Approx(20.0));
  REQUIRE(cored.value(0.5 * 0.175 * h) == Approx(lit.value(0.5 * 0.175 * h) + 20.0 * 0.25));
  for (double r : {0.175 * h, 0.3 * h, 1.5 * h}) REQUIRE(cored.value(r) == lit.value(r));
  // Every kind of evaluator (one mass, two masses, a target's own s) gives F = s value(r).
  const double inv_m[2] = {1.0 / 2e-9, 1.0 / 3e-9}, own_s[2] = {3e-5, 3e-5};
  const double rx = 0.06 * h, ry = -0.02 * h, rz = 0.03 * h, r = std::sqrt(rx * rx + ry * ry + rz * rz);
  for (int kind = 0; kind < 3; ++kind) {
    double ai[3], aj[3];
    const auto call = [&](const auto& f) { f(0, 1, rx, ry, rz, r, ai, aj); };
    if (kind == 0) for_pair_force(cored, 3e-5, inv_m, inv_m, call, inv_m[0]);
    if (kind == 1) for_pair_force(cored, 3e-5, inv_m, inv_m, call);
    if (kind == 2) for_pair_force(cored, 0.0, inv_m, inv_m, call, 0.0, own_s);
    REQUIRE(ai[0] / inv_m[0] == Approx(3e-5 * cored.value(r) * rx / r).epsilon(1e-12));
    REQUIRE(ai[0] > 0.0);  // repulsive: pushes i away from j along r_ij = x_i - x_j
  }
}

TEST_CASE("pair force divides by the receiving mass: exact action-reaction", "[pairforce][momentum]") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.5, 2.0);
  const double eps = std::numeric_limits<double>::epsilon();
  for (const char* name : {"literal", "literal_core", "repulsive_core", "attractive_only", "cosine"}) {
    auto prof = PairForceProfile::named(name, 1e-3);
    for (int t = 0; t < 500; ++t) {
      double m[2] = {1e-9 * pos(rng), 5e-9 * pos(rng)};
      const double inv_m[2] = {1.0 / m[0], 1.0 / m[1]};
      const double rx = u(rng) * 9e-4, ry = u(rng) * 9e-4, rz = u(rng) * 9e-4;
      const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
      double ai[3], aj[3];
      for_pair_force(prof, 3e-5, inv_m, inv_m, [&](const auto& f) { f(0, 1, rx, ry, rz, r, ai, aj); });
      for (int c = 0; c < 3; ++c) {
        const double fi = m[0] * ai[c], fj = m[1] * aj[c];
        REQUIRE(std::abs(fi + fj) <= 4 * eps * std::max(std::abs(fi), std::abs(fj)));
      }
      // Attraction pulls i toward j: a_i . r_ij < 0 where the profile is negative.
      if (prof.value(r) < 0) REQUIRE(ai[0] * rx + ai[1] * ry + ai[2] * rz < 0);
    }
  }
}

TEST_CASE("cohesive periodic box conserves momentum and the estimates match physics.md", "[pairforce][engine]") {
  const double dx = 5e-4;
  auto init = test::jittered_box(8, dx, 0.1, 0.01, 21);
  Json j = test::basic_case(dx, 8 * dx, true);
  j["physics"]["rho0"] = 1000.0;
  j["physics"]["c0"] = 1.5;
  j["physics"]["pair_force"] = "literal";
  j["physics"]["s_ff"] = 3.0e-5;
  Engine e(parse_case(j), init);
  REQUIRE(e.pair_force_pairs() > 8 * e.fluid().n_owned() * 100);  // range 2h: many neighbours
  // physics.md: K_s = 0.0107 for the literal reading, 0.30 N/m at the printed low-res s_ff.
  const auto est = e.pair_force_estimates();
  REQUIRE(est[0] == Approx(0.30).epsilon(0.05));
  REQUIRE(est[1] < 0.0);
  double p0[3] = {0, 0, 0}, scale = 0;
  const auto& f = e.fluid();
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    p0[0] += f.m[i] * f.vx[i];
    p0[1] += f.m[i] * f.vy[i];
    p0[2] += f.m[i] * f.vz[i];
    scale += f.m[i] * std::sqrt(f.vx[i] * f.vx[i] + f.vy[i] * f.vy[i] + f.vz[i] * f.vz[i]);
  }
  e.run_steps(200);
  double p1[3] = {0, 0, 0};
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    p1[0] += f.m[i] * f.vx[i];
    p1[1] += f.m[i] * f.vy[i];
    p1[2] += f.m[i] * f.vz[i];
  }
  for (int c = 0; c < 3; ++c) REQUIRE(std::abs(p1[c] - p0[c]) <= 1e-12 * scale);
}

TEST_CASE("the short core limits the time step to half its period over 2 pi; nothing without it",
          "[pairforce][engine]") {
  const double dx = 5e-4;
  auto init = test::jittered_box(8, dx, 0.1, 0.0, 21);
  Json j = test::basic_case(dx, 8 * dx, true);
  j["physics"]["pair_force"] = "literal";
  j["physics"]["s_ff"] = 3.0e-5;
  Engine plain(parse_case(j), init);
  REQUIRE(std::isinf(plain.dt_limits()[5]));
  j["physics"]["pair_force_core"] = 200.0;
  const Case cored = parse_case(j);
  Engine e(cored, init);
  const double m = e.fluid().m[0], h = cored.physics.h();
  REQUIRE(e.dt_limits()[5] == Approx(0.5 / std::sqrt(4.0 * 200.0 * 3.0e-5 / (0.175 * h * m))).epsilon(1e-12));
  j["physics"]["pair_force_core"] = 800.0;
  Engine stiffer(parse_case(j), init);
  REQUIRE(stiffer.dt_limits()[5] == Approx(0.5 * e.dt_limits()[5]).epsilon(1e-12));
  j["physics"]["pair_force"] = "none";
  REQUIRE_THROWS_AS(parse_case(j), CaseError);
}

TEST_CASE("a scene without cohesion builds no pair-force lists", "[pairforce]") {
  const double dx = 5e-4;
  Engine e(parse_case(test::basic_case(dx, 6 * dx, true)), test::jittered_box(6, dx, 0.0, 0.0, 1));
  REQUIRE(e.pair_force_pairs() == 0);
  Json j = test::basic_case(dx, 6 * dx, true);
  j["physics"]["pair_force"] = "literal";  // a profile with zero strength is no force either
  Engine e2(parse_case(j), test::jittered_box(6, dx, 0.0, 0.0, 1));
  REQUIRE(e2.pair_force_pairs() == 0);
}

TEST_CASE("agitation watch: velocity relative to the neighbours' kernel mean, in capillary speeds",
          "[pairforce][guard]") {
  // A translating box has no agitation; random velocities of RMS speed v_rms read at most
  // v_rms (1 - self weight of the Shepard mean ~ 0.08) over u_c = sqrt(sigma_pair/(rho0 dx)),
  // less after the 10 steps to the first check, in which pressure waves take some of it
  // (measured: 0.72 v_rms).
  const double dx = 5e-4, v_rms = 0.01;
  Json j = test::basic_case(dx, 8 * dx, true);
  j["physics"]["c0"] = 1.5;
  j["physics"]["s_ff"] = 8e-6;
  auto noisy = test::jittered_box(8, dx, 0.0, v_rms, 5);  // uniform +-v_rms per axis: RMS speed v_rms
  Engine e(parse_case(j), noisy);
  const double u_c = std::sqrt(e.pair_force_estimates()[0] / (1000.0 * dx));
  REQUIRE(e.agitation() == 0.0);  // no check yet
  e.run_steps(10);
  REQUIRE(e.agitation() * u_c > 0.6 * v_rms);
  REQUIRE(e.agitation() * u_c < 0.95 * v_rms);

  auto moving = test::jittered_box(8, dx, 0.0, 0.0, 5);
  for (std::size_t i = 0; i < moving.id.size(); ++i) moving.velocity[3 * i] = 0.3;
  Engine t(parse_case(j), moving);
  t.run_steps(10);
  REQUIRE(t.agitation() * u_c < 1e-6 * 0.3);

  j["neighbors"] = {{"agitation_limit", 0.0}};  // off
  Engine off(parse_case(j), test::jittered_box(8, dx, 0.0, v_rms, 5));
  off.run_steps(10);
  REQUIRE(off.agitation() == 0.0);
}

TEST_CASE("pair_pass over a list with skin equals the pair-by-pair sum, coincident particles included",
          "[pairforce][pairloop]") {
  // pair_pass evaluates every listed pair, in range or not, and discards the ones beyond the
  // cutoff by a select (pair_loop.hpp): the skin pairs and a pair at r = 0 must add nothing.
  const double h = 1e-3, skin = 0.3 * h;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleStore s;
  for (std::uint64_t id = 0; id < 400; ++id)
    s.add({u(rng) * 6 * h, u(rng) * 6 * h, u(rng) * 6 * h}, {0, 0, 0}, 1e-9 * (0.5 + u(rng)), 1000.0, id, Kind::fluid);
  s.add({s.x[7], s.y[7], s.z[7]}, {0, 0, 0}, 1e-9, 1000.0, 400, Kind::fluid);  // on top of particle 7
  std::vector<double> inv_m(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) inv_m[k] = 1.0 / s.m[k];
  for (const char* name : {"literal", "literal_core", "repulsive_core", "attractive_only", "cosine"}) {
    const auto prof = PairForceProfile::named(name, h);
    const double range = prof.range();
    CellGrid grid;
    grid.build(s.x.data(), s.y.data(), s.z.data(), s.size(), range + skin, {0, 0, 0});
    NeighborList list;
    build_half_list(s, grid, range + skin, list);
    PairAccumulator<3> acc;
    acc.reset(s.size(), omp_get_max_threads());
    const PairPositions p{s.x.data(), s.y.data(), s.z.data()};
    for_pair_force(prof, 3e-5, inv_m.data(), inv_m.data(), [&](const auto& ev) {
      pair_pass<3>(list, s.size(), p, p, range, ev, s.size(), s.size(), acc, acc);
    });
    std::vector<double> ax(s.size(), 0.0), ay(s.size(), 0.0), az(s.size(), 0.0);
    double* out[3] = {ax.data(), ay.data(), az.data()};
    acc.reduce_into(out, s.size());
    std::vector<double> bx(s.size(), 0.0), by(s.size(), 0.0), bz(s.size(), 0.0);
    double scale = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i)
      for (std::size_t j = i + 1; j < s.size(); ++j) {
        const double rx = s.x[i] - s.x[j], ry = s.y[i] - s.y[j], rz = s.z[i] - s.z[j];
        const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
        if (r >= range || r == 0.0) continue;
        const double f = 3e-5 * prof.value(r) / r;
        bx[i] += f * rx / s.m[i];
        by[i] += f * ry / s.m[i];
        bz[i] += f * rz / s.m[i];
        bx[j] -= f * rx / s.m[j];
        by[j] -= f * ry / s.m[j];
        bz[j] -= f * rz / s.m[j];
        scale = std::max(scale, std::abs(f) * r / s.m[i]);
      }
    INFO(name);
    REQUIRE(scale > 0.0);
    // And the discarding itself: an evaluator that is 1 everywhere counts the pairs in range.
    struct Count {
      void operator()(std::uint32_t, std::uint32_t, double, double, double, double, double* oi, double* oj) const {
        oi[0] = 1.0;
        oj[0] = 1.0;
      }
    };
    PairAccumulator<1> counted;
    counted.reset(s.size(), omp_get_max_threads());
    pair_pass<1>(list, s.size(), p, p, range, Count{}, s.size(), s.size(), counted, counted);
    std::vector<double> n_in(s.size(), 0.0);
    double* n_out[1] = {n_in.data()};
    counted.reduce_into(n_out, s.size());
    std::size_t listed = list.pairs(), in_range = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      for (std::size_t j = i + 1; j < s.size(); ++j) {
        const double rx = s.x[i] - s.x[j], ry = s.y[i] - s.y[j], rz = s.z[i] - s.z[j];
        in_range += rx * rx + ry * ry + rz * rz < range * range ? 1 : 0;
      }
    REQUIRE(listed > in_range + 100);  // the skin holds pairs to discard
    double total = 0.0;
    for (double c : n_in) total += c;
    REQUIRE(total == Approx(2.0 * static_cast<double>(in_range)));
    for (std::size_t i = 0; i < s.size(); ++i) {
      REQUIRE(std::isfinite(ax[i]));
      REQUIRE(std::abs(ax[i] - bx[i]) <= 1e-11 * scale);
      REQUIRE(std::abs(ay[i] - by[i]) <= 1e-11 * scale);
      REQUIRE(std::abs(az[i] - bz[i]) <= 1e-11 * scale);
    }
  }
}

TEST_CASE("the one-mass pair force gives the general evaluator's accelerations to round-off", "[pairforce][pairloop]") {
  // The fluid-fluid pass of a scene of one mass takes 1/m once (no gather of 1/m_j) and sets
  // a_j = -a_i. The same formula, so the same values up to how the compiler contracted the
  // profile's multiply-adds in each loop: bit for bit on an AVX-512 Skylake, 2 of 900 components
  // 2.5e-16 apart (relative) on an AVX2 + FMA EPYC. The engine picks one evaluator for all ranks.
  const double h = 1e-3;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleStore s;
  for (std::uint64_t id = 0; id < 300; ++id)
    s.add({u(rng) * 5 * h, u(rng) * 5 * h, u(rng) * 5 * h}, {0, 0, 0}, 1.3e-9, 1000.0, id, Kind::fluid);
  const std::vector<double> inv_m(s.size(), 1.0 / 1.3e-9);
  const PairPositions p{s.x.data(), s.y.data(), s.z.data()};
  for (const char* name : {"literal_core", "cosine"}) {
    const auto prof = PairForceProfile::named(name, h);
    CellGrid grid;
    grid.build(s.x.data(), s.y.data(), s.z.data(), s.size(), 1.2 * prof.range(), {0, 0, 0});
    NeighborList list;
    build_half_list(s, grid, 1.2 * prof.range(), list);
    auto accelerations = [&](double one_inv_mass) {
      PairAccumulator<3> acc;
      acc.reset(s.size(), omp_get_max_threads());
      for_pair_force(
          prof, 3e-5, inv_m.data(), inv_m.data(),
          [&](const auto& ev) { pair_pass<3>(list, s.size(), p, p, prof.range(), ev, s.size(), s.size(), acc, acc); },
          one_inv_mass);
      std::vector<double> a(3 * s.size(), 0.0);
      double* out[3] = {a.data(), a.data() + s.size(), a.data() + 2 * s.size()};
      acc.reduce_into(out, s.size());
      return a;
    };
    const auto general = accelerations(0.0), one_mass = accelerations(inv_m[0]);
    INFO(name);
    REQUIRE(*std::max_element(general.begin(), general.end()) > 0.0);
    double scale = 0.0, worst = 0.0;
    for (std::size_t k = 0; k < general.size(); ++k) {
      scale = std::max(scale, std::abs(general[k]));
      worst = std::max(worst, std::abs(general[k] - one_mass[k]));
    }
    REQUIRE(worst <= 1e-14 * scale);
  }
}

TEST_CASE("a wall's own s_sf (a coating) scales the pair force of its pairs alone", "[pairforce][pairloop]") {
  // Fluid against walls of two coatings: each pair's force is s_j F(r) / r, with s_j the wall's
  // own strength; a brute-force sum over every pair is the reference, and where every wall has
  // the one s the per-wall evaluator gives the scalar evaluator's accelerations.
  const double h = 1e-3, skin = 0.2e-3;
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleStore fluid, walls;
  for (std::uint64_t id = 0; id < 200; ++id)
    fluid.add({u(rng) * 5 * h, u(rng) * 5 * h, u(rng) * 5 * h}, {0, 0, 0}, 1e-9, 930.0, id, Kind::fluid);
  std::vector<double> coated(300), uniform(300, 4e-5);
  for (std::uint64_t id = 0; id < 300; ++id) {
    walls.add({u(rng) * 5 * h, u(rng) * 5 * h, -u(rng) * 1.5 * h}, {0, 0, 0}, 1e-9, 1000.0, 1000 + id, Kind::wall);
    coated[id] = id % 2 ? 4e-5 : 0.5e-5;  // PMMA-like and grill-like walls, interleaved
  }
  std::vector<double> inv_mf(fluid.size(), 1e9), inv_mw(walls.size(), 1e9);
  const auto prof = PairForceProfile::named("literal_core", h);
  const double range = prof.range();
  CellGrid grid;
  grid.build(walls.x.data(), walls.y.data(), walls.z.data(), walls.size(), range + skin, {0, 0, -2 * h});
  NeighborList list;
  build_cross_list(fluid, fluid.size(), fluid.size(), walls, std::vector<char>(walls.size(), 1), grid, range + skin,
                   list);
  REQUIRE(list.pairs() > 1000);
  auto accelerations = [&](double s, const double* target_s) {
    PairAccumulator<3> acc_f, acc_w;
    acc_f.reset(fluid.size(), omp_get_max_threads());
    acc_w.reset(0, omp_get_max_threads());
    const PairPositions pf{fluid.x.data(), fluid.y.data(), fluid.z.data()};
    const PairPositions pw{walls.x.data(), walls.y.data(), walls.z.data()};
    for_pair_force(
        prof, s, inv_mf.data(), inv_mw.data(),
        [&](const auto& ev) { pair_pass<3>(list, fluid.size(), pf, pw, range, ev, fluid.size(), 0, acc_f, acc_w); },
        0.0, target_s);
    std::vector<double> a(3 * fluid.size(), 0.0);
    double* out[3] = {a.data(), a.data() + fluid.size(), a.data() + 2 * fluid.size()};
    acc_f.reduce_into(out, fluid.size());
    return a;
  };
  const auto scalar = accelerations(4e-5, nullptr);
  const auto per_wall_uniform = accelerations(4e-5, uniform.data());
  const auto per_wall_coated = accelerations(4e-5, coated.data());
  double scale = 0.0, diff_uniform = 0.0, diff_coated = 0.0, coated_changed = 0.0;
  for (std::size_t i = 0; i < fluid.size(); ++i) {
    double ref[3] = {0, 0, 0};
    for (std::size_t j = 0; j < walls.size(); ++j) {
      const double r[3] = {fluid.x[i] - walls.x[j], fluid.y[i] - walls.y[j], fluid.z[i] - walls.z[j]};
      const double d = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
      if (d >= range || d == 0.0) continue;
      for (int c = 0; c < 3; ++c) ref[c] += coated[j] * prof.value(d) / d * r[c] * 1e9;
    }
    for (int c = 0; c < 3; ++c) {
      const std::size_t k = c * fluid.size() + i;
      scale = std::max(scale, std::abs(scalar[k]));
      diff_uniform = std::max(diff_uniform, std::abs(per_wall_uniform[k] - scalar[k]));
      diff_coated = std::max(diff_coated, std::abs(per_wall_coated[k] - ref[c]));
      coated_changed = std::max(coated_changed, std::abs(per_wall_coated[k] - scalar[k]));
    }
  }
  REQUIRE(scale > 0.0);
  CHECK(diff_uniform <= 1e-14 * scale);
  CHECK(diff_coated <= 1e-11 * scale);
  CHECK(coated_changed > 0.1 * scale);  // the coating matters: not the uniform answer
}
