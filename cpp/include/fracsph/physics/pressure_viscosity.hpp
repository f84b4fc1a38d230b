#pragma once
// Momentum equation pair terms (paper eq. 2 as corrected in physics.md section 2):
//
//   pressure (Gingold-Monaghan symmetric form):
//     a_i += - m_j (P_i/rho_i^2 + P_j/rho_j^2) dW/dr e_ij
//   viscosity (Morris, Fox & Zhu 1997):
//     a_i += m_j (mu_i + mu_j)/(rho_i rho_j) (1/r)(dW/dr) r^2/(r^2 + eta^2) v_ij,  eta^2 = 0.01 h^2
//
// Both are a symmetric scalar times r_ij or v_ij, so with G = X r_ij + Y v_ij:
//   a_i += m_j G,   a_j -= m_i G     (momentum conserved pair by pair)
// v_ij uses the extrapolated velocities v + dt a of the modified velocity Verlet (physics.md s5).
//
// No-slip at walls (kNoSlip, fluid-wall pairs only): a frozen wall particle j at depth d_j behind
// the wall surface (normal n_j into the fluid) sees fluid particle i at d_i = r_ij . n_j - d_j in
// front of it. Morris et al. (1997, J. Comput. Phys. 136, eq. 31) extrapolate the fluid velocity
// into the wall so that it vanishes at the surface rather than somewhere inside the wall layers:
//   v_ij = beta (v_i - v_j),   beta = min(beta_max, 1 + d_j / d_i)   (physics.wall_beta_max).
// Without it the no-slip plane sits about a particle spacing inside the wall (first order in dx).
// Template flags compile out the terms a scene does not use.
#include <cstdint>

#include "fracsph/kernels/wendland_c2.hpp"

namespace fracsph {

struct PairSide {
  const double* vx;
  const double* vy;
  const double* vz;
  const double* inv_rho;       // 1/rho
  const double* p_over_rho2;   // P/rho^2
  const double* m;
  const double* nx = nullptr;     // wall normal into the fluid (walls only)
  const double* ny = nullptr;
  const double* nz = nullptr;
  const double* depth = nullptr;  // distance behind the wall surface (walls only)
};

template <bool kPressure, bool kViscosity, bool kNoSlip = false>
struct PressureViscosity {
  WendlandC2 kernel;
  PairSide si, sj;
  double mu_i = 0.0, mu_j = 0.0;
  double eta2 = 0.0;
  double beta_max = 3.0;

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r,
                  double* out_i, double* out_j) const {
    const double f = kernel.grad_over_r(r);   // (1/r) dW/dr
    double x = 0.0, y = 0.0;
    if constexpr (kPressure) x = -(si.p_over_rho2[i] + sj.p_over_rho2[j]) * f;
    if constexpr (kViscosity) {
      const double r2 = r * r;
      // (inv_rho_i * inv_rho_j) first: the factor is then bitwise symmetric in i and j.
      y = (mu_i + mu_j) * (si.inv_rho[i] * sj.inv_rho[j]) * f * r2 / (r2 + eta2);
    }
    double gx = x * rx, gy = x * ry, gz = x * rz;
    if constexpr (kViscosity) {
      if constexpr (kNoSlip) {
        const double dj = sj.depth[j];
        const double di = rx * sj.nx[j] + ry * sj.ny[j] + rz * sj.nz[j] - dj;
        // Selects, not branches (pair_loop.hpp): the division is discarded where di is small.
        const double beta_deep = di > dj / (beta_max - 1.0) ? 1.0 + dj / di : beta_max;
        y *= dj > 0.0 ? beta_deep : 1.0;
      }
      gx += y * (si.vx[i] - sj.vx[j]);
      gy += y * (si.vy[i] - sj.vy[j]);
      gz += y * (si.vz[i] - sj.vz[j]);
    }
    const double mj = sj.m[j], mi = si.m[i];
    out_i[0] = mj * gx; out_i[1] = mj * gy; out_i[2] = mj * gz;
    out_j[0] = -mi * gx; out_j[1] = -mi * gy; out_j[2] = -mi * gz;
  }
};

}  // namespace fracsph
