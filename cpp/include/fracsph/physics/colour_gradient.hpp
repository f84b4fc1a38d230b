#pragma once
// The fluid's colour gradient grad c_f = sum_{j fluid} V_j grad_i W_ij, V_j = m_j / rho_j: where
// the fluid's kernel is cut short (a free surface, a contact line) and, on a disordered set,
// towards crowding. The contact-line friction (its line delta) and the particle shift (its
// direction) both sum it; the walls' counterpart is WallProximity (bounce_back_holmes.hpp).
#include <cstdint>

#include "fracsph/kernels/wendland_c2.hpp"

namespace fracsph {

/// grad c_f over the fluid-fluid list: i gets V_j grad_i W_ij, j gets V_i grad_j W_ji (D = 3).
struct FluidColourGradient {
  WendlandC2 kernel;
  const double* m;
  const double* inv_rho;

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    const double g = kernel.grad_over_r(r);  // (1/r) dW/dr; grad_i W_ij = g r_ij, grad_j W_ji = -g r_ij
    const double vi = m[i] * inv_rho[i] * g, vj = m[j] * inv_rho[j] * g;
    out_i[0] = vj * rx;
    out_i[1] = vj * ry;
    out_i[2] = vj * rz;
    out_j[0] = -vi * rx;
    out_j[1] = -vi * ry;
    out_j[2] = -vi * rz;
  }
};

}  // namespace fracsph
