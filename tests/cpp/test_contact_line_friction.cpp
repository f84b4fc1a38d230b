// Contact-line friction (physics/contact_line_friction.hpp): a force -zeta U_n per unit length
// of a contact line moving at U_n over the wall, at the line alone.
#include <catch2/catch.hpp>

#include <cmath>

#include "fracsph/core/engine.hpp"
#include "fracsph/physics/contact_line_friction.hpp"

using namespace fracsph;

namespace {

constexpr double kDx = 1e-3, kRho = 1000.0;
constexpr int kBlock = 16, kLayers = 10, kWidth = 10, kPlateMargin = 7;

// A lattice block (kBlock long in x, kLayers tall, periodic in y over kWidth) on a three-layer
// plate that reaches kPlateMargin spacings beyond it at both ends: two straight contact lines,
// along y, at x = 0 and x = kBlock dx. `film`: the block spans the periodic x too (no line).
InitialParticles block_on_plate(double fluid_vx, double fluid_vy, double wall_vx, bool film) {
  InitialParticles p;
  std::uint64_t id = 0;
  auto put = [&](double x, double y, double z, double vx, double vy, std::uint8_t kind) {
    p.position.insert(p.position.end(), {x, y, z});
    p.velocity.insert(p.velocity.end(), {vx, vy, 0.0});
    p.mass.push_back(kRho * kDx * kDx * kDx);
    p.density.push_back(kRho);
    p.id.push_back(id++);
    p.kind.push_back(kind);
    p.normal.insert(p.normal.end(), {0.0, 0.0, kind ? 1.0 : 0.0});
    p.depth.push_back(kind ? -z : 0.0);
  };
  const int x0 = film ? 0 : -kPlateMargin, x1 = film ? kBlock : kBlock + kPlateMargin;
  for (int j = 0; j < kWidth; ++j) {
    for (int i = x0; i < x1; ++i)
      for (int l = 0; l < 3; ++l) put((i + 0.5) * kDx, (j + 0.5) * kDx, -(l + 0.5) * kDx, wall_vx, 0.0, 1);
    for (int i = 0; i < kBlock; ++i)
      for (int k = 0; k < kLayers; ++k) put((i + 0.5) * kDx, (j + 0.5) * kDx, (k + 0.5) * kDx, fluid_vx, fluid_vy, 0);
  }
  return p;
}

Case block_case(double zeta, bool film, double h_over_dx = 2.4) {
  Json j;
  // No viscosity: the friction is the only velocity-dependent force, so the difference of two
  // runs' accelerations (zeta and 0) is the friction alone.
  j["physics"] = {{"dx", kDx}, {"h_over_dx", h_over_dx},       {"rho0", kRho}, {"c0", 1.0},
                  {"mu", 0.0}, {"contact_line_friction", zeta}};
  const double margin = film ? 0.0 : (kPlateMargin + 1) * kDx;
  j["domain"] = {{"lower", {-margin, 0.0, -4 * kDx}},
                 {"upper", {kBlock * kDx + margin, kWidth * kDx, 2 * kLayers * kDx}},
                 {"periodic", {film, true, false}}};
  j["output"] = {{"quiet", true}};
  return parse_case(j);
}

// Sum over the fluid of m (a_zeta - a_0): the friction's total force [N].
std::array<double, 3> friction_force(double zeta, double fluid_vx, double fluid_vy, double wall_vx, bool film,
                                     double h_over_dx = 2.4) {
  const InitialParticles p = block_on_plate(fluid_vx, fluid_vy, wall_vx, film);
  Engine with(block_case(zeta, film, h_over_dx), p), without(block_case(0.0, film, h_over_dx), p);
  const ParticleStore &a = with.fluid(), &b = without.fluid();
  REQUIRE(a.n_owned() == b.n_owned());
  std::array<double, 3> total{0, 0, 0};
  for (std::size_t i = 0; i < a.n_owned(); ++i) {
    REQUIRE(a.id[i] == b.id[i]);
    total[0] += a.m[i] * (a.ax[i] - b.ax[i]);
    total[1] += a.m[i] * (a.ay[i] - b.ay[i]);
    total[2] += a.m[i] * (a.az[i] - b.az[i]);
  }
  return total;
}

}  // namespace

TEST_CASE("contact-line friction: -zeta U per unit length of a line moving normal to itself", "[walls]") {
  const double zeta = 0.5, u = 0.01;
  const double line_length = 2 * kWidth * kDx;  // two lines across the periodic width
  // The continuum's quarter that the fluid samples (kLineSamplingFactor = 4), on the lattice edge
  // at both shipped kernel widths: 1.00 and 0.88 of zeta U L, as docs/physics.md s4b states.
  const auto [h_over_dx, measured] = GENERATE(table<double, double>({{2.4, 1.00}, {3.42, 0.88}}));
  const auto f = friction_force(zeta, u, 0.0, 0.0, false, h_over_dx);
  INFO("h / dx = " << h_over_dx << ": friction / (zeta U L) = " << f[0] / (-zeta * u * line_length));
  REQUIRE(f[0] == Approx(-measured * zeta * u * line_length).epsilon(0.02));
  REQUIRE(std::abs(f[1]) < 1e-9 * std::abs(f[0]));  // the block is symmetric across y
  // Linear in U and in zeta.
  const auto f2 = friction_force(2 * zeta, 3 * u, 0.0, 0.0, false, h_over_dx);
  REQUIRE(f2[0] == Approx(6 * f[0]).epsilon(1e-9));
}

TEST_CASE("contact-line friction: nothing along the line, on a flat film or against a wall moving with the fluid",
          "[walls]") {
  const double zeta = 0.5, u = 0.01;
  const double scale = zeta * u * 2 * kWidth * kDx;
  const auto along = friction_force(zeta, 0.0, u, 0.0, false);  // the lines slide along themselves
  for (double c : along) REQUIRE(std::abs(c) < 1e-9 * scale);
  const auto film = friction_force(zeta, u, 0.0, 0.0, true);  // a periodic film: no line at all
  for (double c : film) REQUIRE(std::abs(c) < 1e-9 * scale);
  const auto comoving = friction_force(zeta, u, 0.0, u, false);  // the wall moves with the fluid
  for (double c : comoving) REQUIRE(std::abs(c) < 1e-9 * scale);
  // Fluid at rest over a wall moving at -u is the fluid moving at u over a resting wall.
  const auto moving_wall = friction_force(zeta, 0.0, 0.0, -u, false);
  const auto moving_fluid = friction_force(zeta, u, 0.0, 0.0, false);
  REQUIRE(moving_wall[0] == Approx(moving_fluid[0]).epsilon(1e-9));
}

TEST_CASE("contact-line friction limits the time step to a quarter of its decay time", "[walls]") {
  const InitialParticles p = block_on_plate(0.01, 0.0, 0.0, false);
  Engine off(block_case(0.0, false), p), on(block_case(50.0, false), p);
  REQUIRE(std::isinf(off.dt_limits()[4]));
  // The largest rate k zeta |t| / rho is the friction's largest |a| / |u| (all u are along x).
  const ParticleStore &a = on.fluid(), &b = off.fluid();
  double rate = 0.0;
  for (std::size_t i = 0; i < a.n_owned(); ++i) rate = std::max(rate, std::abs(a.ax[i] - b.ax[i]) / 0.01);
  REQUIRE(rate > 0.0);
  REQUIRE(on.dt_limits()[4] == Approx(0.25 / rate).epsilon(1e-9));
}

TEST_CASE("contact-line friction: a negative coefficient is refused by the case reader", "[walls][case]") {
  Json j;
  j["physics"] = {{"dx", kDx}, {"rho0", kRho}, {"c0", 1.0}, {"contact_line_friction", -1.0}};
  j["domain"] = {{"lower", {0.0, 0.0, 0.0}}, {"upper", {0.01, 0.01, 0.01}}};
  REQUIRE_THROWS_WITH(parse_case(j), Catch::Contains("physics.contact_line_friction"));
}
