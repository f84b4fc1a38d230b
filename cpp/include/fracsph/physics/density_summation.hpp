#pragma once
// Density by kernel summation, rho_i = sum_j m_j W(r_ij, h), self term included (paper eq. 5;
// physics.md section 2). The self term and the frozen wall-wall part are added outside the pair
// pass; the pass adds m_j W to i and m_i W to j.
#include "fracsph/kernels/wendland_c2.hpp"

namespace fracsph {

struct DensitySummation {
  WendlandC2 kernel;
  const double* m_i;
  const double* m_j;
  double weight_i = 1.0;  // 0 when the targets must not enter the sources' density
  double weight_j = 1.0;

  void operator()(std::uint32_t i, std::uint32_t j, double, double, double, double r, double* out_i,
                  double* out_j) const {
    const double w = kernel.w(r);
    out_i[0] = weight_i * m_j[j] * w;
    out_j[0] = weight_j * m_i[i] * w;
  }
};

}  // namespace fracsph
