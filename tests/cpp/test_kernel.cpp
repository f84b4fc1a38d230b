#include <catch2/catch.hpp>

#include <cmath>

#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/physics/eos_tait.hpp"

using fracsph::WendlandC2;

TEST_CASE("Wendland C2 integrates to one", "[kernel]") {
  for (double h : {1.0, 3.42e-4, 7.0}) {
    WendlandC2 k(h);
    // 4 pi int_0^h r^2 W dr by composite Simpson with 20000 intervals.
    const int n = 20000;
    const double dr = h / n;
    double s = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double r = i * dr;
      const double f = r * r * k.w(r);
      s += (i == 0 || i == n) ? f : (i % 2 ? 4 * f : 2 * f);
    }
    s *= dr / 3.0 * 4.0 * 3.14159265358979323846;
    REQUIRE(std::abs(s - 1.0) < 1e-6);
  }
}

TEST_CASE("Wendland C2 gradient matches the derivative of W", "[kernel]") {
  WendlandC2 k(2.0);
  for (double r : {0.05, 0.3, 0.9, 1.4, 1.95}) {
    const double e = 1e-6;
    const double fd = (k.w(r + e) - k.w(r - e)) / (2 * e);
    REQUIRE(k.dw_dr(r) == Approx(fd).epsilon(1e-7));
    REQUIRE(k.grad_over_r(r) * r == Approx(k.dw_dr(r)));
  }
  REQUIRE(k.w(2.0) == 0.0);
  REQUIRE(k.w(2.5) == 0.0);
  REQUIRE(k.grad_over_r(2.0) == 0.0);
  REQUIRE(k.w_at_zero() == Approx(21.0 / (2 * 3.14159265358979323846 * 8.0)));
  // (1/r) dW/dr stays finite at r -> 0: no 1/r singularity in the viscous term.
  REQUIRE(std::isfinite(k.grad_over_r(0.0)));
}

TEST_CASE("Tait EOS and its inverse", "[eos]") {
  fracsph::EosTait eos(1000.0, 10.0, 7.0, 50.0);
  REQUIRE(eos.pressure(1000.0) == Approx(50.0));
  REQUIRE(eos.pressure(1010.0) == Approx(10.0 * 10.0 * 1000.0 / 7.0 * (std::pow(1.01, 7) - 1) + 50.0));
  REQUIRE(eos.density(eos.pressure(1023.0)) == Approx(1023.0));
  fracsph::EosTait g3(1000.0, 10.0, 3.0, 0.0);
  REQUIRE(g3.pressure(1100.0) == Approx(100.0 * 1000.0 / 3.0 * (std::pow(1.1, 3) - 1)));
}
