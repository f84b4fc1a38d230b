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
// Artificial stress (kArtificialStress, fluid-fluid pairs; Monaghan 2000, J. Comput. Phys. 159;
// Gray, Monaghan & Swift 2001, Comput. Methods Appl. Mech. Eng. 190): fluid under tension
// (P < 0) is prone to the tensile instability (Swegle et al. 1995): the pressure term attracts
// close pairs and particles clump in pairs. A short-range repulsion on pairs in tension stops it:
//   P_i/rho_i^2 + P_j/rho_j^2  ->  ... + (R_i + R_j) f_ij^4,   f_ij = W(r_ij) / W(dx),
//   R_i = eps max(-P_i, 0) / rho_i^2                       (physics.artificial_stress = eps)
// f^4 is ~1 at the mean spacing and falls fast beyond it, so the term acts on pairs closer than
// the lattice spacing and leaves the mean field (the EOS balance) nearly as it was.
// Template flags compile out the terms a scene does not use.
#include <algorithm>
#include <cstdint>

#include "fracsph/kernels/wendland_c2.hpp"

namespace fracsph {

struct PairSide {
  const double* vx;
  const double* vy;
  const double* vz;
  const double* inv_rho;      // 1/rho
  const double* p_over_rho2;  // P/rho^2
  const double* m;
  const double* nx = nullptr;  // wall normal into the fluid (walls only)
  const double* ny = nullptr;
  const double* nz = nullptr;
  const double* depth = nullptr;  // distance behind the wall surface (walls only)
};

template <bool kPressure, bool kViscosity, bool kNoSlip = false, bool kArtificialStress = false>
struct PressureViscosity {
  WendlandC2 kernel;
  PairSide si, sj;
  double mu_i = 0.0, mu_j = 0.0;
  double eta2 = 0.0;
  double beta_max = 3.0;
  double stress_epsilon = 0.0;  // eps of the artificial stress
  double inv_w_spacing = 0.0;   // 1 / W(dx)

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    const double f = kernel.grad_over_r(r);  // (1/r) dW/dr
    double x = 0.0, y = 0.0;
    if constexpr (kPressure) {
      double p_sum = si.p_over_rho2[i] + sj.p_over_rho2[j];
      if constexpr (kArtificialStress) {
        const double fw = kernel.w(r) * inv_w_spacing, fw2 = fw * fw;
        p_sum += stress_epsilon * (std::max(-si.p_over_rho2[i], 0.0) + std::max(-sj.p_over_rho2[j], 0.0)) * fw2 * fw2;
      }
      x = -p_sum * f;
    }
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
    out_i[0] = mj * gx;
    out_i[1] = mj * gy;
    out_i[2] = mj * gz;
    out_j[0] = -mi * gx;
    out_j[1] = -mi * gy;
    out_j[2] = -mi * gz;
  }
};

}  // namespace fracsph
