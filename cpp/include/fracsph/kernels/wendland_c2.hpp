#pragma once
// Wendland C2 kernel in 3D with compact support h (q = r/h), physics.md section 1:
//   W(r,h)      = 21/(2 pi h^3) (1-q)^4 (1+4q)      q <= 1, else 0
//   dW/dr       = -210/(pi h^4) q (1-q)^3
//   (1/r) dW/dr = -210/(pi h^5) (1-q)^3             (no 1/r singularity)
// The paper prints (1-q)^3 with 168/(16 pi h^3); that does not integrate to one. 21/2 is the
// Wendland C2 normalisation of (1-q)^4(1+4q), and its gradient constant is -210/pi.
#include <algorithm>
#include <cmath>

namespace fracsph {

struct WendlandC2 {
  double h = 0.0;
  double h2 = 0.0;
  double inv_h = 0.0;
  double w_norm = 0.0;     // 21/(2 pi h^3)
  double grad_norm = 0.0;  // -210/(pi h^5), for (1/r) dW/dr

  WendlandC2() = default;
  explicit WendlandC2(double support) : h(support), h2(support * support), inv_h(1.0 / support) {
    const double pi = 3.14159265358979323846;
    w_norm = 21.0 / (2.0 * pi * h * h * h);
    grad_norm = -210.0 / (pi * h * h * h * h * h);
  }

  double w_at_zero() const { return w_norm; }

  /// W(r) for r = |r_ij| (caller ensures r < h or accepts 0 beyond).
  double w(double r) const {
    // max(1 - q, 0) instead of a branch: zero beyond the support, and the pair loops vectorise.
    const double q = r * inv_h;
    const double a = std::max(1.0 - q, 0.0);
    const double a2 = a * a;
    return w_norm * a2 * a2 * (1.0 + 4.0 * q);
  }

  /// (1/r) dW/dr, negative inside the support.
  double grad_over_r(double r) const {
    const double q = r * inv_h;
    const double a = std::max(1.0 - q, 0.0);
    return grad_norm * a * a * a;
  }

  /// dW/dr.
  double dw_dr(double r) const { return grad_over_r(r) * r; }
};

}  // namespace fracsph
