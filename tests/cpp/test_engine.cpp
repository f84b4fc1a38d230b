#include <catch2/catch.hpp>

#include <cmath>

#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "test_support.hpp"

using namespace fracsph;

namespace {

std::array<double, 3> momentum(const ParticleStore& s, double& scale) {
  std::array<double, 3> p{0, 0, 0};
  scale = 0;
  for (std::size_t i = 0; i < s.n_owned(); ++i) {
    p[0] += s.m[i] * s.vx[i];
    p[1] += s.m[i] * s.vy[i];
    p[2] += s.m[i] * s.vz[i];
    scale += s.m[i] * std::sqrt(s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i]);
  }
  return p;
}

}  // namespace

TEST_CASE("density of a uniform periodic lattice is uniform and close to rho0", "[engine][density]") {
  const double dx = 1e-3;
  const int n = 10;
  auto init = test::jittered_box(n, dx, 0.0, 0.0, 1);
  Engine e(parse_case(test::basic_case(dx, n * dx, true)), init);
  const auto& f = e.fluid();
  double lo = 1e300, hi = -1e300;
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    lo = std::min(lo, f.rho[i]);
    hi = std::max(hi, f.rho[i]);
  }
  REQUIRE((hi - lo) / hi < 1e-12);
  REQUIRE(std::abs(lo / 1000.0 - 1.0) < 5e-3);
  // About 4/3 pi 3.42^3 = 167 neighbours within h (as LAMMPS counts them).
  REQUIRE(e.mean_neighbours() == Approx(166.0).margin(6.0));
}

TEST_CASE("momentum is conserved in a periodic box: drift <= 1e-12 relative over 1000 steps", "[engine][momentum]") {
  const double dx = 1e-3;
  auto init = test::jittered_box(8, dx, 0.1, 0.05, 3);
  Engine e(parse_case(test::basic_case(dx, 8 * dx, true)), init);
  double scale0 = 0, scale1 = 0;
  const auto p0 = momentum(e.fluid(), scale0);
  const std::size_t n0 = e.fluid().n_owned();
  e.run_steps(1000);
  const auto p1 = momentum(e.fluid(), scale1);
  REQUIRE(e.list_rebuilds() > 2);  // particles moved and the lists were rebuilt
  for (int c = 0; c < 3; ++c) REQUIRE(std::abs(p1[c] - p0[c]) <= 1e-12 * scale0);
  REQUIRE(e.fluid().n_owned() == n0);
}

TEST_CASE("the same run twice is bitwise identical", "[engine][determinism]") {
  const double dx = 1e-3;
  auto init = test::jittered_box(7, dx, 0.2, 0.05, 5);
  auto c = parse_case(test::basic_case(dx, 7 * dx, true));
  Engine a(c, init), b(c, init);
  a.run_steps(200);
  b.run_steps(200);
  REQUIRE(a.fluid().x == b.fluid().x);
  REQUIRE(a.fluid().vy == b.fluid().vy);
  REQUIRE(a.fluid().rho == b.fluid().rho);
  REQUIRE(a.time() == b.time());
}

TEST_CASE("NaN in the initial particles is refused before step 0", "[engine][case]") {
  const double dx = 1e-3;
  auto init = test::jittered_box(6, dx, 0.0, 0.0, 1);
  init.velocity[4] = std::nan("");
  REQUIRE_THROWS_AS(Engine(parse_case(test::basic_case(dx, 6 * dx, true)), init), CaseError);
}

TEST_CASE("a time step far above the stability limit stops with a FRACSPH-ERROR report", "[engine][guard]") {
  const double dx = 1e-3;
  auto init = test::jittered_box(6, dx, 0.2, 0.5, 9);
  Json j = test::basic_case(dx, 6 * dx, true);
  j["time"]["dt"] = 5e-2;  // 100x the acoustic limit
  Engine e(parse_case(j), init);
  try {
    e.run_steps(100000);
    FAIL("expected SimulationError");
  } catch (const SimulationError& err) {
    REQUIRE(std::string(err.what()).rfind("FRACSPH-ERROR kind=", 0) == 0);
    REQUIRE(!err.report().field.empty());
  }
}

TEST_CASE("a particle leaving a closed domain face stops the run", "[engine][guard]") {
  const double dx = 1e-3;
  InitialParticles p = test::jittered_box(4, dx, 0.0, 0.0, 1);
  Json j = test::basic_case(dx, 4 * dx, false);
  j["physics"]["body_force"] = {0.0, 0.0, -1000.0};
  Engine e(parse_case(j), p);
  try {
    e.run_steps(100000);
    FAIL("expected SimulationError");
  } catch (const SimulationError& err) {
    REQUIRE(err.report().kind == "left-domain");
    REQUIRE(std::string(err.what()).find("FRACSPH-ERROR kind=left-domain") == 0);
    REQUIRE(err.report().field == "position.z");
  }
}

TEST_CASE("fluid crossing an outflow face leaves the run, counted at that face; mass is conserved",
          "[engine][outflow]") {
  // The falling block of the closed-face test above, with the floor an outflow face: every
  // particle leaves through z-, none through another face, and fluid + outflow stays the start.
  const double dx = 1e-3;
  InitialParticles p = test::jittered_box(4, dx, 0.0, 0.0, 1);
  Json j = test::basic_case(dx, 4 * dx, false);
  j["physics"]["body_force"] = {0.0, 0.0, -1000.0};
  j["domain"]["outflow_lower"] = {false, false, true};
  Engine e(parse_case(j), p);
  double m0 = 0;
  for (double m : p.mass) m0 += m;
  const std::int64_t n0 = static_cast<std::int64_t>(p.size());
  std::int64_t out_before = 0, checks = 0, partial = 0;
  while (e.fluid_count() > 0 && checks < 10000) {
    e.run_steps(5);
    ++checks;
    const auto& o = e.outflow();
    double mass_in = 0;
    for (std::size_t i = 0; i < e.fluid().n_owned(); ++i) mass_in += e.fluid().m[i];
    REQUIRE(e.fluid_count() + o.total_particles() == n0);
    REQUIRE(static_cast<std::int64_t>(e.fluid().n_owned()) == e.fluid_count());
    REQUIRE(mass_in + o.total_mass() == Approx(m0).epsilon(1e-12));
    REQUIRE(o.total_particles() >= out_before);
    partial += o.total_particles() > 0 && e.fluid_count() > 0;
    out_before = o.total_particles();
  }
  const auto& o = e.outflow();
  REQUIRE(e.fluid_count() == 0);
  REQUIRE(partial > 0);  // seen part-way: some out, some still in
  REQUIRE(o.particles[4] == n0);
  REQUIRE(o.mass[4] == Approx(m0).epsilon(1e-12));
  for (int f : {0, 1, 2, 3, 5}) REQUIRE(o.particles[f] == 0);
  const std::int64_t steps = e.step_count();
  e.run_steps(10);  // an emptied domain goes on
  REQUIRE(e.step_count() == steps + 10);
}

TEST_CASE("overlapping particles at t = 0 are refused", "[engine][case]") {
  const double dx = 1e-3;
  InitialParticles p = test::jittered_box(4, dx, 0.0, 0.0, 1);
  p.position[0] = p.position[3] + 0.2 * dx;  // particle 0 lands 0.2 dx from particle 1
  p.position[1] = p.position[4];
  p.position[2] = p.position[5];
  REQUIRE_THROWS_AS(Engine(parse_case(test::basic_case(dx, 4 * dx, true)), p), CaseError);
}

TEST_CASE("the Mach watch measures max |v| / c0, warns, and its guard stops a run that outruns c0", "[engine][watch]") {
  // A periodic block in uniform translation: the physics does not see the speed, the watch does.
  const double dx = 1e-3;
  const auto moving = [&](double speed) {
    InitialParticles p = test::jittered_box(6, dx, 0.0, 0.0, 1);
    for (std::size_t i = 0; i < p.size(); ++i) p.velocity[3 * i] = speed;
    return p;
  };
  Json j = test::basic_case(dx, 6 * dx, true);  // c0 = 1 m/s
  {
    Engine slow(parse_case(j), moving(0.5));
    REQUIRE(slow.mach() == 0.0);  // no check yet
    slow.run_steps(100);
    REQUIRE(slow.mach() == Approx(0.5).epsilon(1e-9));
    REQUIRE(slow.max_mach() == Approx(0.5).epsilon(1e-9));
  }
  Engine fast(parse_case(j), moving(1.5));
  try {
    fast.run_steps(1000);
    FAIL("expected SimulationError");
  } catch (const SimulationError& err) {
    REQUIRE(err.report().kind == "mach");
    REQUIRE(err.report().value == Approx(1.5).epsilon(1e-9));
    // It acts once Ma has been over the limit for mach_persist_steps (50), checked every 10 steps.
    REQUIRE(err.report().step == 60);
    REQUIRE(std::string(err.what()).find("raise physics.c0") != std::string::npos);
  }
  j["neighbors"]["mach_limit"] = 0.0;  // the guard off: the run goes on
  Engine unguarded(parse_case(j), moving(1.5));
  unguarded.run_steps(200);
  REQUIRE(unguarded.max_mach() == Approx(1.5).epsilon(1e-9));
  Json bad = test::basic_case(dx, 6 * dx, true);
  bad["neighbors"]["mach_warn"] = 0.8;
  bad["neighbors"]["mach_limit"] = 0.5;
  REQUIRE_THROWS_AS(parse_case(bad), CaseError);
}

TEST_CASE("the watches look at the fluid every neighbors.watch_every_steps steps", "[engine][watch]") {
  // The agitation watch's mean is 0 until its first check and > 0 after it (a jittered, stirred
  // cohesive block always has velocity relative to its neighbours).
  const double dx = 5e-4;
  const int n = 6;
  for (const std::int64_t every : {std::int64_t(7), std::int64_t(10)}) {
    Json j = test::scene_case("", dx, n);
    j["output"].erase("directory");
    j["neighbors"]["watch_every_steps"] = every;
    Engine e(parse_case(j), test::scene_particles(dx, n, 0.05));
    e.run_steps(every - 1);
    INFO("watch_every_steps = " << every);
    REQUIRE(e.agitation() == 0.0);
    e.run_steps(1);
    REQUIRE(e.agitation() > 0.0);
  }
  Json bad = test::scene_case("", dx, n);
  bad["neighbors"]["watch_every_steps"] = 0;
  REQUIRE_THROWS_AS(parse_case(bad), CaseError);
}
