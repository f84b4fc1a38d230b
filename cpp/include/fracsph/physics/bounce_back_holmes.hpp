#pragma once
// Wall bounce-back after Holmes, Williams & Tilke (2011), as corrected in physics.md section 4.
//
// For a fluid particle i, from its wall neighbours j (colour c = 1 on solid, 0 on fluid):
//   n_i^s  = sum_{j solid} W_ij                                  (solid number density)
//   grad c = sum_{j solid} (m_j / rho_j) grad_i W_ij             (c_i = 0 for fluid)
//   phi_s  = n_i^s / n_0,   n_0 = number density of the full lattice (W(0) + lattice sum)
// Dividing by n_0 rather than by the particle's own n_i = n^s + n^f avoids false triggers where
// little fluid is around (a contact line, a lone droplet): there n^f is small and n^s/n_i would
// look like penetration. The printed criterion "phi < 0.5" is inverted: a particle has penetrated
// when phi_s > 0.5. It is then moved along the outward normal n = -grad c / |grad c| by
//   dd = beta dx (phi_s / 0.5 - 1),  beta = 2,
// and its velocity component into the wall (v . n < 0) is removed.
//
// The evaluator below gathers [n^s, grad c] over the fluid-wall list (D = 4); the engine applies
// the move.
#include <cstdint>

#include "fracsph/kernels/wendland_c2.hpp"

namespace fracsph {

struct WallProximity {
  WendlandC2 kernel;
  const double* wall_mass;
  double inv_wall_rho0 = 0.0;

  void operator()(std::uint32_t, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    const double vf = wall_mass[j] * inv_wall_rho0 * kernel.grad_over_r(r);  // V_j (1/r) dW/dr
    out_i[0] = kernel.w(r);
    out_i[1] = vf * rx;
    out_i[2] = vf * ry;
    out_i[3] = vf * rz;
    out_j[0] = out_j[1] = out_j[2] = out_j[3] = 0.0;
  }
};

/// Number density of a full simple cubic lattice of spacing dx seen by one of its sites.
inline double lattice_number_density(const WendlandC2& kernel, double dx) {
  const int reach = static_cast<int>(kernel.h / dx) + 1;
  double n = 0.0;
  for (int a = -reach; a <= reach; ++a)
    for (int b = -reach; b <= reach; ++b)
      for (int c = -reach; c <= reach; ++c) n += kernel.w(dx * std::sqrt(double(a * a + b * b + c * c)));
  return n;
}

/// Number density that a half-space simple cubic wall lattice (spacing dx, surface dx/2 above its
/// first layer, as deep as the kernel reaches) gives at height z above its surface, averaged over
/// a 4 x 4 grid of lateral offsets within one lattice cell. z = -dx/2 is half a spacing inside.
inline double half_space_number_density(const WendlandC2& kernel, double dx, double z) {
  const int reach = static_cast<int>(kernel.h / dx) + 2;
  double total = 0.0;
  for (int ox = 0; ox < 4; ++ox)
    for (int oy = 0; oy < 4; ++oy) {
      const double px = (ox + 0.5) * 0.25 * dx, py = (oy + 0.5) * 0.25 * dx;
      for (int a = -reach; a <= reach; ++a)
        for (int b = -reach; b <= reach; ++b)
          for (int layer = 0; layer <= reach; ++layer) {
            const double wx = a * dx - px, wy = b * dx - py, wz = -(layer + 0.5) * dx - z;
            total += kernel.w(std::sqrt(wx * wx + wy * wy + wz * wz));
          }
    }
  return total / 16.0;
}

}  // namespace fracsph
