#pragma once
// Tait equation of state (paper eq. 6-7; physics.md section 2):
//   P = B [ (rho/rho0)^gamma - 1 ] + P0,   B = c0^2 rho0 / gamma.
// gamma = 7 takes a multiply-only path: it is evaluated for every particle every step.
#include <algorithm>
#include <cmath>
#include <limits>

namespace fracsph {

struct EosTait {
  double rho0 = 1000.0;
  double c0 = 1.0;
  double gamma = 7.0;
  double p0 = 0.0;
  double b = 0.0;
  double inv_rho0 = 0.0;
  bool gamma_is_7 = true;
  double floor = -std::numeric_limits<double>::infinity();  // pressure clamp (physics.pressure_floor)

  EosTait() = default;
  EosTait(double rho0_, double c0_, double gamma_, double p0_, double floor_ = -std::numeric_limits<double>::infinity())
      : rho0(rho0_),
        c0(c0_),
        gamma(gamma_),
        p0(p0_),
        b(c0_ * c0_ * rho0_ / gamma_),
        inv_rho0(1.0 / rho0_),
        gamma_is_7(gamma_ == 7.0),
        floor(floor_) {}

  double pressure(double rho) const {
    const double x = rho * inv_rho0;
    double xg;
    if (gamma_is_7) {
      const double x2 = x * x;
      xg = x2 * x2 * x2 * x;
    } else {
      xg = std::pow(x, gamma);
    }
    return std::max(b * (xg - 1.0) + p0, floor);
  }

  /// Inverse: the density at which the EOS gives pressure p (used to start fluid in equilibrium).
  double density(double p) const { return rho0 * std::pow((p - p0) / b + 1.0, 1.0 / gamma); }
};

}  // namespace fracsph
