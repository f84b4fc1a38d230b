#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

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
      vx[k] = u(rng); vy[k] = u(rng); vz[k] = u(rng);
      rho[k] = 1000.0 * pos(rng);
      p[k] = 1.0e3 * u(rng);
      m[k] = 1.0e-9 * pos(rng);   // unequal masses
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
  double vx[2] = {1.0, 0.0}, vy[2] = {0, 0}, vz[2] = {0, 0}, inv_rho[2] = {1e-3, 1e-3},
         p_over_rho2[2] = {1e-4, 1e-4}, m[2] = {1, 1};
  PairSide side{vx, vy, vz, inv_rho, p_over_rho2, m};
  PressureViscosity<true, false> pressure{kernel, side, side};
  double oi[3], oj[3];
  pressure(0, 1, 0.5, 0.0, 0.0, 0.5, oi, oj);   // i to the right of j
  REQUIRE(oi[0] > 0.0);
  REQUIRE(oj[0] < 0.0);
  PressureViscosity<false, true> visc{kernel, side, side, 1e-3, 1e-3, 0.0025};
  visc(0, 1, 0.0, 0.5, 0.0, 0.5, oi, oj);        // i moves +x faster than j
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
