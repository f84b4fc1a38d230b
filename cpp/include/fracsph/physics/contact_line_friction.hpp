#pragma once
// Contact-line friction (docs/physics.md s4b): the dissipation of a moving contact line that the
// resolution cannot carry, as a force on the fluid at the line alone.
//
// Physics. A contact line moving at speed U_n normal to itself over a solid dissipates
// zeta U_n^2 per unit length: the friction of the molecular-kinetic theory (Blake & Haynes 1969;
// Blake 2006, J. Colloid Interface Sci. 299), also the wall relaxation of diffuse-interface models
// (Yue & Feng 2011, Phys. Fluids 23; Carlson, Do-Quang & Amberg 2009). At dx = 0.1-0.5 mm the
// viscous wedge that holds a real water drop to centimetres per second (Cox-Voinov, a logarithm
// ln(L / l_micro) ~ 10-15 of lengths far below dx) is not resolved, and the pair-force wall is
// smooth, so the drop slides almost freely (fracsph validate sliding-drop). zeta [Pa s] stands
// for both, a per-length force  f = -zeta U_n.
//
// Discretisation. The line is where the free surface meets the wall. With the colour functions
// of the fluid, c_f = sum_{j fluid} V_j W_ij, and of the wall, c_w = sum_{j wall} V_j W_ij, the
// product |grad c_f x grad c_w| is a line delta (1/m^2): for two crossing interfaces its integral
// over a cross-section of the line is one, whatever the angle between them, and on a flat film or
// in the bulk next to a wall (grad c_f parallel to grad c_w, or zero) it vanishes. Next to the wall
// grad c_f carries the wall's own jump, -grad c_w, which drops out of the cross product, so the
// fluid's colour is enough. The force on fluid particle i is
//   F_i = -k zeta V_i |grad c_f x grad c_w|_i u_i,   V_i = m_i / rho_i,
// with u_i the velocity (v_est of the modified Verlet, relative to the kernel mean of the walls'
// velocity) in the wall's plane and normal to the line
// t = grad c_f x grad c_w: u = v - (v.n) n - (v.t^) t^, n = grad c_w / |grad c_w|. A line moving
// along itself (a drop's flanks) feels nothing, as in the molecular-kinetic picture.
// Only fluid particles sample the delta, and they see the fluid side of each interface only (half
// of each smoothed jump), so the sum over a line's particles is a quarter of the continuum's one:
// k = kLineSamplingFactor = 4 restores it. On a lattice block's edge on a three-layer wall
// (tests/cpp/test_contact_line_friction.cpp) the force per unit length is then 1.00 zeta U_n at
// h = 2.4 dx and 0.88 at h = 3.42 dx; a disordered liquid, or one standing off the wall, samples
// the line differently, so zeta is a calibrated coefficient, not a measured material constant.
//
// Stability. The force is linear in u with rate k zeta |t| / rho_i; the time step keeps
// dt <= 0.25 / max rate ("contact-line" limit, engine/integrator.cpp).
#include <cmath>
#include <cstdint>

#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/physics/bounce_back_holmes.hpp"
#include "fracsph/physics/colour_gradient.hpp"

namespace fracsph {

/// The fluid samples a quarter of the line delta (see above).
constexpr double kLineSamplingFactor = 4.0;

/// Over the fluid-wall list, for fluid i: the bounce-back's [n^s = sum W_ij, grad c_w]
/// (WallProximity) and sum W_ij v_j, the kernel-weighted wall velocity the line's speed is
/// measured against (D = 7).
struct WallColourAndVelocity {
  WallProximity proximity;
  const double* wall_vx;
  const double* wall_vy;
  const double* wall_vz;

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    proximity(i, j, rx, ry, rz, r, out_i, out_j);  // out_i[0] = W_ij
    out_i[4] = out_i[0] * wall_vx[j];
    out_i[5] = out_i[0] * wall_vy[j];
    out_i[6] = out_i[0] * wall_vz[j];
    out_j[4] = out_j[5] = out_j[6] = 0.0;
  }
};

/// The friction's acceleration on one particle and its rate k zeta |t| / rho [1/s].
struct ContactLineFrictionResult {
  double ax = 0, ay = 0, az = 0, rate = 0;
};

/// gf = grad c_f, gw = grad c_w at the particle, v its velocity relative to the wall, rho its density.
inline ContactLineFrictionResult contact_line_friction(double zeta, const double gf[3], const double gw[3],
                                                       const double v[3], double rho) {
  ContactLineFrictionResult out;
  const double tx = gf[1] * gw[2] - gf[2] * gw[1], ty = gf[2] * gw[0] - gf[0] * gw[2],
               tz = gf[0] * gw[1] - gf[1] * gw[0];
  const double t = std::sqrt(tx * tx + ty * ty + tz * tz);
  const double w = std::sqrt(gw[0] * gw[0] + gw[1] * gw[1] + gw[2] * gw[2]);
  if (!(t > 0.0) || !(w > 0.0)) return out;
  const double nx = gw[0] / w, ny = gw[1] / w, nz = gw[2] / w;
  const double ex = tx / t, ey = ty / t, ez = tz / t;  // along the line (t is normal to n)
  const double vn = v[0] * nx + v[1] * ny + v[2] * nz, ve = v[0] * ex + v[1] * ey + v[2] * ez;
  const double ux = v[0] - vn * nx - ve * ex, uy = v[1] - vn * ny - ve * ey, uz = v[2] - vn * nz - ve * ez;
  out.rate = kLineSamplingFactor * zeta * t / rho;
  out.ax = -out.rate * ux;
  out.ay = -out.rate * uy;
  out.az = -out.rate * uz;
  return out;
}

}  // namespace fracsph
