#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fracsph/core/engine.hpp"
#include "fracsph/physics/density_summation.hpp"
#include "fracsph/physics/pressure_viscosity.hpp"

using namespace fracsph;

TEST_CASE("pressure and viscosity pair terms are antisymmetric: |m_i a_ij + m_j a_ji| <= 4 eps scale",
          "[pair][momentum]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.5, 2.0);
  const double h = 1.0e-3;
  WendlandC2 kernel(h);
  const double eps = std::numeric_limits<double>::epsilon();
  for (int trial = 0; trial < 2000; ++trial) {
    double vx[2], vy[2], vz[2], rho[2], p[2], m[2];
    for (int k = 0; k < 2; ++k) {
      vx[k] = u(rng);
      vy[k] = u(rng);
      vz[k] = u(rng);
      rho[k] = 1000.0 * pos(rng);
      p[k] = 1.0e3 * u(rng);
      m[k] = 1.0e-9 * pos(rng);  // unequal masses
    }
    double inv_rho[2] = {1.0 / rho[0], 1.0 / rho[1]};
    double p_over_rho2[2] = {p[0] * inv_rho[0] * inv_rho[0], p[1] * inv_rho[1] * inv_rho[1]};
    PairSide side{vx, vy, vz, inv_rho, p_over_rho2, m};
    PressureViscosity<true, true> eval{kernel, side, side, 1e-3 * pos(rng), 0.0, 0.0025 * h * h};
    eval.mu_j = eval.mu_i;
    double rx = u(rng) * h * 0.55, ry = u(rng) * h * 0.55, rz = u(rng) * h * 0.55;
    const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
    double a_ij[3], unused[3], a_ji[3];
    eval(0, 1, rx, ry, rz, r, a_ij, unused);
    eval(1, 0, -rx, -ry, -rz, r, a_ji, unused);
    for (int c = 0; c < 3; ++c) {
      const double fi = m[0] * a_ij[c], fj = m[1] * a_ji[c];
      const double scale = std::max(std::abs(fi), std::abs(fj));
      INFO("fi " << fi << " fj " << fj << " r/h " << r / h);
      REQUIRE(std::abs(fi + fj) <= 4 * eps * scale);
    }
  }
}

TEST_CASE("pressure pushes a close pair apart and viscosity damps their relative velocity", "[pair]") {
  const double h = 1.0;
  WendlandC2 kernel(h);
  double vx[2] = {1.0, 0.0}, vy[2] = {0, 0}, vz[2] = {0, 0}, inv_rho[2] = {1e-3, 1e-3}, p_over_rho2[2] = {1e-4, 1e-4},
         m[2] = {1, 1};
  PairSide side{vx, vy, vz, inv_rho, p_over_rho2, m};
  PressureViscosity<true, false> pressure{kernel, side, side};
  double oi[3], oj[3];
  pressure(0, 1, 0.5, 0.0, 0.0, 0.5, oi, oj);  // i to the right of j
  REQUIRE(oi[0] > 0.0);
  REQUIRE(oj[0] < 0.0);
  PressureViscosity<false, true> visc{kernel, side, side, 1e-3, 1e-3, 0.0025};
  visc(0, 1, 0.0, 0.5, 0.0, 0.5, oi, oj);  // i moves +x faster than j
  REQUIRE(oi[0] < 0.0);
  REQUIRE(oj[0] > 0.0);
  // Beyond the support nothing acts.
  REQUIRE(kernel.grad_over_r(1.0) == 0.0);
}

TEST_CASE("no-slip extrapolation strengthens the wall's viscous drag, capped at beta_max", "[pair][wall]") {
  WendlandC2 kernel(1.0);
  double fvx[1] = {1.0}, fvy[1] = {0}, fvz[1] = {0}, frho[1] = {1e-3}, fp[1] = {0}, fm[1] = {1};
  double wvx[1] = {0.0}, wvy[1] = {0}, wvz[1] = {0}, wrho[1] = {1e-3}, wp[1] = {0}, wm[1] = {1};
  double nx[1] = {0}, ny[1] = {1}, nz[1] = {0}, depth[1] = {0.1};
  PairSide fluid{fvx, fvy, fvz, frho, fp, fm};
  PairSide wall{wvx, wvy, wvz, wrho, wp, wm, nx, ny, nz, depth};
  PressureViscosity<false, true, false> plain{kernel, fluid, wall, 1e-3, 1e-3, 0.0};
  PressureViscosity<false, true, true> noslip{kernel, fluid, wall, 1e-3, 1e-3, 0.0, 3.0};
  double a[3], b[3], unused[3];
  // Fluid 0.2 in front of the surface, wall particle 0.1 behind it: beta = 1 + 0.1/0.2 = 1.5.
  plain(0, 0, 0.0, 0.3, 0.0, 0.3, a, unused);
  noslip(0, 0, 0.0, 0.3, 0.0, 0.3, b, unused);
  REQUIRE(b[0] == Approx(1.5 * a[0]));
  // Fluid at the surface: capped at beta_max.
  plain(0, 0, 0.0, 0.1, 0.0, 0.1, a, unused);
  noslip(0, 0, 0.0, 0.1, 0.0, 0.1, b, unused);
  REQUIRE(b[0] == Approx(3.0 * a[0]));
}

TEST_CASE("density summation adds m_j W to i and m_i W to j", "[pair][density]") {
  WendlandC2 kernel(2.0);
  double m[2] = {1.0, 3.0};
  DensitySummation d{kernel, m, m};
  double oi[1], oj[1];
  d(0, 1, 0.5, 0, 0, 0.5, oi, oj);
  REQUIRE(oi[0] == Approx(3.0 * kernel.w(0.5)));
  REQUIRE(oj[0] == Approx(1.0 * kernel.w(0.5)));
}

namespace {

// Two fluid particles alone in a box, `r` apart along x (summation density far below rho0: both
// in tension), or a compressed pair (rho0 set below their density: both compressed).
fracsph::Engine lone_pair(double r, double rho0, double eps) {
  using namespace fracsph;
  const double dx = 1e-3;
  Json j;
  j["physics"] = {{"dx", dx}, {"h_over_dx", 2.4}, {"rho0", rho0}, {"c0", 5.0}, {"mu", 0.0}, {"artificial_stress", eps}};
  j["domain"] = {{"lower", {-0.01, -0.01, -0.01}}, {"upper", {0.01, 0.01, 0.01}}};
  j["output"] = {{"quiet", true}};
  InitialParticles p;
  for (int k = 0; k < 2; ++k) {
    p.position.insert(p.position.end(), {k * r, 0.0, 0.0});
    p.velocity.insert(p.velocity.end(), {0.0, 0.0, 0.0});
    p.mass.push_back(1000.0 * dx * dx * dx);
    p.density.push_back(1000.0);
    p.id.push_back(static_cast<std::uint64_t>(k));
    p.kind.push_back(0);
  }
  return Engine(parse_case(j), p);
}

}  // namespace

TEST_CASE("artificial stress: pairs in tension get eps (|P_i| + |P_j|)/rho^2 (W/W(dx))^4 more repulsion", "[pair]") {
  using namespace fracsph;
  const double dx = 1e-3, r = 0.6 * dx;
  Engine off = lone_pair(r, 1000.0, 0.0), on = lone_pair(r, 1000.0, 0.2);
  const ParticleStore &a = off.fluid(), &b = on.fluid();
  REQUIRE(a.p[0] < 0.0);  // a lone pair is far below rho0: in tension
  const WendlandC2 k(2.4 * dx);
  const double fw = k.w(r) / k.w(dx);
  const double extra = 0.2 * 2.0 * (-a.p[0]) / (a.rho[0] * a.rho[0]) * std::pow(fw, 4);
  // Particle 0 sits at x = 0, particle 1 at x = r: r_01 = -r, and the repulsion pushes 0 to -x.
  const double expected = a.m[1] * (-extra * k.grad_over_r(r)) * (-r);
  REQUIRE(b.ax[0] - a.ax[0] == Approx(expected).epsilon(1e-9));
  REQUIRE(b.ax[0] - a.ax[0] < 0.0);
  REQUIRE(b.ax[1] - a.ax[1] == Approx(-expected).epsilon(1e-9));  // momentum conserved
  // The virial carries the term (one formula per force): sum r_ij F_ij along x.
  REQUIRE(on.virial().pressure[0] - off.virial().pressure[0] == Approx(a.m[0] * (-r) * expected).epsilon(1e-9));
}

TEST_CASE("artificial stress leaves compressed pairs bit for bit alone", "[pair]") {
  using namespace fracsph;
  const double dx = 1e-3;
  Engine off = lone_pair(0.6 * dx, 100.0, 0.0), on = lone_pair(0.6 * dx, 100.0, 0.2);
  REQUIRE(off.fluid().p[0] > 0.0);
  REQUIRE(on.fluid().ax[0] == off.fluid().ax[0]);
  REQUIRE(on.fluid().ax[1] == off.fluid().ax[1]);
}
