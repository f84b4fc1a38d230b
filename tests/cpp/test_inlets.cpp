// Inlets (engine/inlets.hpp): mass exactness, bad input, restart.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "test_support.hpp"

using namespace fracsph;
namespace fs = std::filesystem;

namespace {

constexpr double kDx = 5e-4;

/// A column, periodic in x and y, open at both ends (outflow faces), with a tube inlet in the
/// middle pointing down and gravity: the fluid enters, falls and leaves, so the mouth stays free.
/// (No tension: a sparse stream under a Tait EOS without floor would clump and slow down.)
Json inlet_case(double flow_rate) {
  Json j = test::basic_case(kDx, 12 * kDx, true);
  j["domain"]["periodic"] = {true, true, false};
  j["domain"]["upper"][2] = 20 * kDx;
  j["domain"]["outflow_lower"] = {false, false, true};
  j["domain"]["outflow_upper"] = {false, false, true};
  j["inlets"] = Json::array({Json{{"kind", "tube"},
                                  {"center", {6 * kDx, 6 * kDx, 10 * kDx}},
                                  {"direction", {0.0, 0.0, -1.0}},
                                  {"inner_diameter", 3 * kDx},
                                  {"flow_rate", flow_rate}}});
  j["physics"]["body_force"] = {0.0, 0.0, -9.81};
  j["physics"]["pressure_floor"] = 0.0;
  return j;
}

InitialParticles nothing() { return InitialParticles{}; }

}  // namespace

TEST_CASE("a tube inlet delivers rho0 Q t to within one particle mass at every step", "[inlet]") {
  // 3.75 mL/min through 5 sites: 500 particles/s, emitted at Q / (5 dx^2) = 0.05 m/s, so a site's
  // layers are one spacing apart. Adaptive dt (acoustic, ~2e-4 s); 1e4 steps.
  const double q = 6.25e-8;
  Engine e(parse_case(inlet_case(q)), nothing());
  const Inlets& in = e.inlets();
  REQUIRE(in.size() == 1);
  REQUIRE(in.sites(0) == 5);
  REQUIRE(in.speed(0) == Approx(q / (5 * kDx * kDx)).epsilon(1e-12));
  const double m = in.particle_mass(), rho0 = 1000.0;
  double worst_gap = 0.0, worst_due_error = 0.0;
  std::int64_t dt_changes = 0;
  double last_dt = -1;
  for (int k = 0; k < 10000; ++k) {
    e.step();
    const InletState& st = in.state(0);
    const double exact = rho0 * q * e.time();
    worst_due_error = std::max(worst_due_error, std::abs(st.due_mass - exact) / exact);
    const double injected = static_cast<double>(st.emitted) * m;
    worst_gap = std::max(worst_gap, std::abs(exact - injected));
    dt_changes += e.dt() != last_dt;
    last_dt = e.dt();
  }
  REQUIRE(in.state(0).blocked_steps == 0);  // the mouth was free at every step
  REQUIRE(dt_changes > 100);                // the time step did adapt
  REQUIRE(worst_due_error < 1e-12);
  REQUIRE(worst_gap <= m);
  REQUIRE(in.state(0).emitted > 500);  // 1.6 s of flow at 500 particles/s
  // What entered is in the scene or has left through the outflow face: nothing lost, nothing twice.
  double in_scene = 0.0;
  for (std::size_t i = 0; i < e.fluid().n_owned(); ++i) in_scene += e.fluid().m[i];
  REQUIRE(in_scene + e.outflow().total_mass() == Approx(in.injected_mass()).epsilon(1e-12));
  REQUIRE(e.next_id() == static_cast<std::uint64_t>(in.state(0).emitted));
}

TEST_CASE("a blocked mouth keeps the mass in the backlog and lets it in when free", "[inlet]") {
  // Emission at a hundredth of Q / (n dx^2), into a scene without gravity: the layers cannot
  // leave fast enough, so the backlog grows beyond one particle.
  Json j = inlet_case(6.25e-8);
  j["inlets"][0]["speed"] = 5e-4;
  j["physics"]["body_force"] = {0.0, 0.0, 0.0};
  Engine e(parse_case(j), nothing());
  e.run_steps(2000);
  const InletState& st = e.inlets().state(0);
  const double m = e.inlets().particle_mass();
  REQUIRE(st.blocked_steps > 0);
  REQUIRE(st.due_mass - static_cast<double>(st.emitted) * m > m);
  REQUIRE(st.due_mass == Approx(1000.0 * 6.25e-8 * e.time()).epsilon(1e-12));
}

TEST_CASE("an inlet's bad input is refused naming the key", "[inlet][case]") {
  auto refused = [](Json j, const std::string& key) {
    INFO(j["inlets"].dump());
    try {
      Engine e(parse_case(j), nothing());
    } catch (const CaseError& err) {
      CHECK(err.key() == key);
      return;
    }
    FAIL("accepted");
  };
  Json j = inlet_case(1e-8);
  j["inlets"][0]["flow_rate"] = 0.0;
  refused(j, "inlets[0].flow_rate");
  j = inlet_case(1e-8);
  j["inlets"][0]["flow_rate"] = -1e-8;
  refused(j, "inlets[0].flow_rate");
  j = inlet_case(1e-8);
  j["inlets"][0]["inner_diameter"] = 1.9 * kDx;
  refused(j, "inlets[0].inner_diameter");
  j = inlet_case(1e-8);
  j["inlets"][0]["direction"] = {0.0, 0.0, 0.0};
  refused(j, "inlets[0].direction");
  j = inlet_case(1e-8);
  j["inlets"][0]["start"] = 2.0;
  j["inlets"][0]["stop"] = 1.0;
  refused(j, "inlets[0].stop");
  j = inlet_case(1e-8);
  j["inlets"][0]["center"] = {6 * kDx, 6 * kDx, 21 * kDx};
  refused(j, "inlets[0].center");  // outside the domain
  j = inlet_case(1e-8);
  j["inlets"][0]["kind"] = "hose";
  refused(j, "inlets[0].kind");
  j = inlet_case(1e-8);
  j["inlets"][0]["speeed"] = 1.0;
  refused(j, "inlets[0].speeed");
  // A mouth inside a wall: a plate through the emission plane.
  j = inlet_case(1e-8);
  j["inlets"][0]["center"] = {6 * kDx, 6 * kDx, -kDx};
  j["domain"]["lower"][2] = -4 * kDx;
  {
    InitialParticles walls;
    test::add_wall_plate(walls, kDx, 12, 12);
    try {
      Engine e(parse_case(j), walls);
      FAIL("a mouth inside a wall was accepted");
    } catch (const CaseError& err) {
      CHECK(err.key() == "inlets[0].center");
      CHECK(std::string(err.what()).find("inside a wall") != std::string::npos);
    }
  }
}

TEST_CASE("a restart with an active inlet continues bitwise", "[inlet][checkpoint]") {
  const auto dir = fs::temp_directory_path() / "fracsph-test-inlet-restart";
  fs::remove_all(dir);
  Json j = inlet_case(6.25e-8);
  j["output"]["directory"] = dir.string();
  j["inlets"][0]["rate_noise"] = 0.2;
  j["inlets"][0]["rate_noise_time"] = 0.01;
  j["inlets"][0]["position_jitter_over_dx"] = 0.1;
  j["inlets"][0]["seed"] = 7;
  Engine a(parse_case(j), nothing());
  a.run_steps(700);
  const std::string path = a.write_checkpoint();
  a.run_steps(700);
  Engine b(parse_case(j), read_checkpoint_file(path));
  b.run_steps(700);
  REQUIRE(b.step_count() == a.step_count());
  REQUIRE(b.time() == a.time());
  REQUIRE(b.next_id() == a.next_id());
  const InletState &sa = a.inlets().state(0), &sb = b.inlets().state(0);
  INFO("t = " << a.time() << " s, blocked steps " << sa.blocked_steps);
  REQUIRE(sa.emitted > 50);
  REQUIRE(sb.due_mass == sa.due_mass);
  REQUIRE(sb.emitted == sa.emitted);
  REQUIRE(sb.draws == sa.draws);
  const auto &fa = a.fluid(), &fb = b.fluid();
  REQUIRE(fa.n_owned() == fb.n_owned());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < fa.n_owned(); ++i)
    differ += fa.id[i] != fb.id[i] || fa.x[i] != fb.x[i] || fa.y[i] != fb.y[i] || fa.z[i] != fb.z[i] ||
              fa.vx[i] != fb.vx[i] || fa.vy[i] != fb.vy[i] || fa.vz[i] != fb.vz[i];
  REQUIRE(differ == 0);
  // The rate noise moved the due mass off the steady rho0 Q t.
  REQUIRE(std::abs(sa.due_mass / (1000.0 * 6.25e-8 * a.time()) - 1.0) > 1e-3);
  fs::remove_all(dir);
}

TEST_CASE("the mass balance closes at every step and the digital scale samples the outflow", "[inlet][scale]") {
  const auto dir = fs::temp_directory_path() / "fracsph-test-scale";
  fs::remove_all(dir);
  Json j = inlet_case(6.25e-8);
  j["output"]["directory"] = dir.string();
  j["output"]["scale_every"] = 0.02;
  j["output"]["scale_resolution_ml"] = 0.001;
  // Fluid at the start too: a block that falls out through the floor with the inlet's stream.
  Engine e(parse_case(j), test::jittered_box(4, kDx, 0.0, 0.0, 3));
  const MassLedger& ledger = e.mass_ledger();
  const double m = e.inlets().particle_mass();
  REQUIRE(ledger.initial_mass() == Approx(64 * 1000.0 * kDx * kDx * kDx).epsilon(1e-12));
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    e.step();
    worst = std::max(worst, std::abs(ledger.balance_error()));
  }
  REQUIRE(e.outflow().total_particles() > 64);  // the block and some of the stream have left
  REQUIRE(worst <= 1e-6 * m);                   // round-off of the sums, far below one particle
  const auto& rows = ledger.rows();
  REQUIRE(rows.size() == static_cast<std::size_t>(std::floor(e.time() / 0.02 * (1 + 1e-12))) + 1);
  for (std::size_t r = 1; r < rows.size(); ++r) {
    REQUIRE(rows[r][0] >= 0.02 * r * (1 - 1e-12));  // sampled at the first step past r every
    REQUIRE(rows[r][1] >= rows[r - 1][1]);          // the scale only gains
    const double exact_ml = rows[r][1] / 1000.0 * 1e6;
    REQUIRE(rows[r][2] <= exact_ml + 1e-9);  // a balance reads down to its resolution
    REQUIRE(rows[r][2] > exact_ml - 0.001 - 1e-9);
    REQUIRE(std::abs(rows[r][5]) <= 1e-6 * m);
  }
  // The CSV holds the same rows (a comment, the header, then one line per row).
  std::ifstream f(dir / "scale.csv");
  std::size_t lines = 0;
  for (std::string line; std::getline(f, line);) ++lines;
  REQUIRE(lines == rows.size() + 2);
  // A restart continues the scale where the checkpoint left it.
  const std::string path = e.write_checkpoint();
  Engine b(parse_case(j), read_checkpoint_file(path));
  REQUIRE(b.mass_ledger().rows().size() == rows.size());
  REQUIRE(b.mass_ledger().initial_mass() == ledger.initial_mass());
  fs::remove_all(dir);
}
