#pragma once
// Particle shifting (docs/physics.md s5b): a small position correction each step that moves
// particles from crowded towards sparse neighbourhoods, against the pairing (clumping) of a
// stiff or tensile fluid, with a free-surface treatment that keeps the surface where it is.
//
// Physics. Shifting is no force: a Lagrangian particle set drifts into anisotropic, clumped
// arrangements where the kernel sums lose accuracy (Xu, Stansby & Laurence 2009, J. Comput.
// Phys. 228; Lind et al. 2012, J. Comput. Phys. 231). A shift along -grad C, C the kernel
// concentration, restores a uniform arrangement. With the diffusion coefficient of Skillen et al.
// (2013, Comput. Methods Appl. Mech. Engrg. 265), D = A h |u_i| dt, and the anti-clumping weight of
// the delta+-SPH (Sun et al. 2017, J. Comput. Phys. 340, eq. 17):
//   delta r_i = -A h |u_i| dt  sum_j V_j [1 + R (W_ij / W(dx))^n] grad_i W_ij,   R = 0.2, n = 4
// A = physics.particle_shifting. The shift is a fraction of the particle's own step |u_i| dt
// (h |sum| ~ 0.1-1 in a disordered fluid): it scales with the motion that disorders the
// particles, vanishes in a fluid at rest, and is the particle's own, so a spray particle thrown at
// Mach 0.3 does not stir the whole fluid (Sun et al.'s global U_max did exactly that on the
// column collapse: the shift there grew the fastest speed from 4 to 13-16 m/s, past Mach 1, in
// 0.02 s). h is the kernel support, twice Skillen et al.'s smoothing length: A is half theirs.
// V_j = m_j / rho_j (walls m_j / rho_w0); wall neighbours count where the walls are in the
// density sum, so no fluid is shifted into a wall.
//
// Free surface. At a surface, grad C points into the fluid: the plain shift would push the
// surface particles out. The matrix B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij (Marrone et al.
// 2010, Comput. Methods Appl. Mech. Engrg. 199) is the identity in a full kernel; each direction
// in which the kernel is cut short has a smaller eigenvalue (about 1/2 across a flat surface).
// B is a second moment of the neighbours, so its eigenvectors keep the surface's orientation when
// the particle's own place is disordered, which grad C (a first moment) does not. On a simple
// cubic lattice under a flat surface B's eigenvalues are (normal; tangential, twice):
//   h = 2.4 dx:   surface layer 0.49; 0.79    next layer 0.97; 0.99    deeper 0.99
//   h = 3.42 dx:  surface layer 0.50; 0.72    next layer 0.79; 0.96    deeper 1.00
// and the next layer's plain shift still points out of the fluid at h = 3.42 dx (the surface's
// deficit reaches it). So, with lambda_0 <= lambda_1 <= lambda_2 and e_k their eigenvectors:
//   lambda_0 < 0.2          an isolated particle or a splash: no shift
//   lambda_0 < 0.85         near a surface: the components along e_0 (the surface's normal) and
//                           along every e_k with lambda_k < 0.65 (a second deficient direction:
//                           an edge, a contact line) are removed (Lind et al. 2012's projection,
//                           with B's normal); the shift along the surface stays
//   lambda_0 >= 0.85        the interior: the whole shift
// A disordered bulk stays interior: for a lattice jittered by up to 0.1 dx per coordinate, the 1st
// percentile of lambda_0 is 0.89 at h = 2.4 dx and 0.96 at 3.42 dx (0.78 and 0.90 at 0.2 dx).
// So the surface keeps its place and its particles only move along it.
//
// Bound. A shift is at most kMaxShiftOverDx dx per step: the fast, disordered particles of a
// collapsing corner (4 m/s in a column without cohesion, fracsph validate dam-break) would
// otherwise move 0.1 dx a step, an apparent speed of a quarter of c0, and the pressure noise that
// makes grew the fastest speed past Mach 1 in 0.02 s; at 0.02 dx the column ran to its end.
//
// Gain. The shift feeds back on itself (shift -> density -> pressure -> velocity -> shift), so A
// has an upper limit that depends on the fluid: the calibrated pair-force water boils (the
// agitation watch) at A = 1 under c0 = 10-20 m/s and holds at A = 0.5, while a column without
// cohesion takes A = 5 (docs/physics.md s5b, with the measurements).
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Dense>

#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/physics/bounce_back_holmes.hpp"
#include "fracsph/physics/colour_gradient.hpp"

namespace fracsph {

/// delta+-SPH anti-clumping weight 1 + R (W_ij / W(dx))^n (Sun et al. 2017).
constexpr double kShiftingClumpR = 0.2;
/// B's eigenvalue thresholds (see above): below the first, no shift; below the second, near a
/// surface; a direction below the third is one the surface cuts (not tangential).
constexpr double kShiftingLambdaIsolated = 0.2, kShiftingLambdaInterior = 0.85, kShiftingLambdaCut = 0.65;
/// The largest shift of one step, in spacings.
constexpr double kMaxShiftOverDx = 0.02;

/// The number of sums one shift needs.
constexpr int kShiftingSums = 9;

/// The sums one shift needs (D = kShiftingSums): [0..2] sum V_j [1 + R (W_ij/W(dx))^n] grad_i W_ij,
/// [3..8] B = sum V_j (x_j - x_i) (x) grad_i W_ij (xx, yy, zz, xy, xz, yz; symmetric, as grad_i W_ij
/// is along x_i - x_j). `grad` is one pair's V_j grad_i W_ij, `d` = x_j - x_i.
inline void shifting_terms(const double grad[3], double clump, const double d[3], double* out) {
  out[0] = clump * grad[0];
  out[1] = clump * grad[1];
  out[2] = clump * grad[2];
  out[3] = d[0] * grad[0];
  out[4] = d[1] * grad[1];
  out[5] = d[2] * grad[2];
  out[6] = d[0] * grad[1];
  out[7] = d[0] * grad[2];
  out[8] = d[1] * grad[2];
}

/// The anti-clumping weight 1 + R (W_ij / W(dx))^4, from w = W_ij.
inline double shifting_clump_weight(double w, double inv_w_spacing) {
  const double q = w * inv_w_spacing, q2 = q * q;
  return 1.0 + kShiftingClumpR * q2 * q2;
}

/// The sums over the fluid-fluid list, from the fluid's colour gradient: i gets V_j grad_i W_ij
/// with d = -r_ij, j the reaction V_i grad_j W_ji with d = r_ij.
struct ShiftingSums {
  FluidColourGradient colour;
  double inv_w_spacing;  // 1 / W(dx)

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    double gi[3], gj[3];
    colour(i, j, rx, ry, rz, r, gi, gj);
    const double clump = shifting_clump_weight(colour.kernel.w(r), inv_w_spacing);
    const double to_j[3] = {-rx, -ry, -rz}, to_i[3] = {rx, ry, rz};
    shifting_terms(gi, clump, to_j, out_i);
    shifting_terms(gj, clump, to_i, out_j);
  }
};

/// The same sums over the fluid-wall list, for fluid i only, from the walls' colour gradient
/// (WallProximity: V_j = m_j / rho_w0).
struct ShiftingWallSums {
  WallProximity proximity;
  double inv_w_spacing;

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    double p_i[4], p_j[4];
    proximity(i, j, rx, ry, rz, r, p_i, p_j);  // [W_ij, V_j grad_i W_ij]
    const double to_j[3] = {-rx, -ry, -rz};
    shifting_terms(p_i + 1, shifting_clump_weight(p_i[0], inv_w_spacing), to_j, out_i);
    for (int c = 0; c < kShiftingSums; ++c) out_j[c] = 0.0;
  }
};

/// Where a particle is, by B's smallest eigenvalue.
enum class ShiftRegion : std::uint8_t { isolated = 0, surface = 1, interior = 2 };

struct ParticleShift {
  double dx = 0, dy = 0, dz = 0;
  double lambda = 0;  ///< B's smallest eigenvalue
  ShiftRegion region = ShiftRegion::isolated;
};

/// One particle's shift from its sums (ShiftingSums + ShiftingWallSums); scale = A h |u_i| dt [m^2],
/// max_shift [m].
inline ParticleShift particle_shift(const double sums[kShiftingSums], double scale, double max_shift) {
  ParticleShift out;
  Eigen::Matrix3d b;
  b << sums[3], sums[6], sums[7], sums[6], sums[4], sums[8], sums[7], sums[8], sums[5];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.compute(b);  // the iterative solver: computeDirect loses the tangential pair's directions
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // ascending
  out.lambda = lambda(0);
  if (!(out.lambda >= kShiftingLambdaIsolated)) return out;
  const Eigen::Vector3d full(-scale * sums[0], -scale * sums[1], -scale * sums[2]);
  Eigen::Vector3d s = full;
  if (out.lambda < kShiftingLambdaInterior) {
    out.region = ShiftRegion::surface;
    s.setZero();
    for (int k = 1; k < 3; ++k)
      if (lambda(k) >= kShiftingLambdaCut) s += full.dot(eig.eigenvectors().col(k)) * eig.eigenvectors().col(k);
  } else {
    out.region = ShiftRegion::interior;
  }
  const double len = s.norm();
  if (len > max_shift) s *= max_shift / len;
  out.dx = s(0);
  out.dy = s(1);
  out.dz = s(2);
  return out;
}

}  // namespace fracsph
