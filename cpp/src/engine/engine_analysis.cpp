// Analyses of the current state (virial, per-particle stress, compressibility, neighbour
// counts, memory), computed with the time step's own evaluators: one formula for each force.
#include <cmath>
#include <cstdio>
#include <limits>

#include "fracsph/core/engine.hpp"

namespace fracsph {

Engine::Virial Engine::virial() const {
  // The force on i from j is m_i times the evaluator's out_i, so the virial uses the same
  // formulas as the time step. An owned-ghost pair is listed from both owned sides: weight 1/2.
  Virial v;
  const std::size_t nf = s_.fluid.n_owned();
  auto tally = [&](const NeighborList& list, double cutoff, const auto& eval, std::array<double, 3>& out) {
    for_each_listed_pair(list, s_.fluid, s_.fluid, cutoff,
                         [&](std::size_t i, std::uint32_t j, double rx, double ry, double rz, double r2) {
                           double oi[3], oj[3];
                           eval(static_cast<std::uint32_t>(i), j, rx, ry, rz, std::sqrt(r2), oi, oj);
                           const double w = (j < nf ? 1.0 : 0.5) * s_.fluid.m[i];
                           out[0] += w * rx * oi[0];
                           out[1] += w * ry * oi[1];
                           out[2] += w * rz * oi[2];
                         });
  };
  sph_.with_pressure_evaluator([&](const auto& ev) { tally(lists_.ff, s_.kernel.h, ev, v.pressure); });
  if (s_.cohesion && s_.physics().s_ff > 0.0)
    sph_.with_cohesion_evaluator([&](const auto& ev) { tally(lists_.ff_pf, s_.pf_profile.range(), ev, v.pair); });
  for (int c = 0; c < 3; ++c) {
    v.pressure[c] = s_.comm->sum(v.pressure[c]);
    v.pair[c] = s_.comm->sum(v.pair[c]);
  }
  return v;
}

template <class Eval>
std::vector<double> Engine::per_particle_virial(const NeighborList& list, double cutoff, const Eval& eval) const {
  // Each owned particle's share of the diagonal of sum r_ij F_ij: half of every pair it is in. A
  // pair with a ghost is listed from both owned sides, so each side adds its half once.
  const std::size_t nf = s_.fluid.n_owned();
  std::vector<double> w(3 * nf, 0.0);
  for_each_listed_pair(list, s_.fluid, s_.fluid, cutoff,
                       [&](std::size_t i, std::uint32_t j, double rx, double ry, double rz, double r2) {
                         double oi[3], oj[3];
                         eval(static_cast<std::uint32_t>(i), j, rx, ry, rz, std::sqrt(r2), oi, oj);
                         const double half = 0.5 * s_.fluid.m[i];  // (1/2) r_a F_a with F = m_i out_i
                         const double d[3] = {half * rx * oi[0], half * ry * oi[1], half * rz * oi[2]};
                         for (int c = 0; c < 3; ++c) {
                           w[3 * i + c] += d[c];
                           if (j < nf) w[3 * j + c] += d[c];
                         }
                       });
  return w;
}

std::vector<double> Engine::pair_virial_per_particle() const {
  if (!s_.cohesion || s_.physics().s_ff <= 0.0) return std::vector<double>(3 * s_.fluid.n_owned(), 0.0);
  std::vector<double> w;
  sph_.with_cohesion_evaluator(
      [&](const auto& ev) { w = per_particle_virial(lists_.ff_pf, s_.pf_profile.range(), ev); });
  return w;
}

std::vector<double> Engine::pressure_virial_per_particle() const {
  std::vector<double> w;
  sph_.with_pressure_evaluator([&](const auto& ev) { w = per_particle_virial(lists_.ff, s_.kernel.h, ev); });
  return w;
}

std::array<double, 2> Engine::pair_force_estimates() const {
  // sigma_pair = -(pi/8) n^2 s int_0^R r^4 F(r) dr,  P = (2 pi/3) n^2 s int_0^R r^3 F(r) dr.
  if (!s_.cohesion) return {0.0, 0.0};
  const double pi = 3.14159265358979323846, dx = s_.physics().dx;
  const double n = 1.0 / (dx * dx * dx), range = s_.pf_profile.range();
  const int steps = 20000;
  double i4 = 0.0, i3 = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double r = (k + 0.5) * range / steps;
    const double f = s_.pf_profile.value(r);
    i4 += r * r * r * r * f;
    i3 += r * r * r * f;
  }
  i4 *= range / steps;
  i3 *= range / steps;
  const double s = s_.physics().s_ff;
  return {-(pi / 8.0) * n * n * s * i4, (2.0 * pi / 3.0) * n * n * s * i3};
}

Engine::Compressibility Engine::compressibility() const {
  const auto& ph = s_.physics();
  const double inf = std::numeric_limits<double>::infinity();
  double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf}, v2 = 0.0;
  for (std::size_t i = 0; i < s_.fluid.n_owned(); ++i) {
    const double p[3] = {s_.fluid.x[i], s_.fluid.y[i], s_.fluid.z[i]};
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]), hi[a] = std::max(hi[a], p[a]);
    v2 = std::max(v2,
                  s_.fluid.vx[i] * s_.fluid.vx[i] + s_.fluid.vy[i] * s_.fluid.vy[i] + s_.fluid.vz[i] * s_.fluid.vz[i]);
  }
  Compressibility c;
  double extent[3];
  const auto& d = s_.domain();
  for (int a = 0; a < 3; ++a) {
    double top = s_.comm->max(hi[a]), bottom = -s_.comm->max(-lo[a]);  // global
    // Across a mirror plane the body goes on in its image: the extent of both together.
    for (int side = 0; side < 2 && top >= bottom; ++side) {
      if (!(side == 0 ? d.symmetry_lower[a] : d.symmetry_upper[a])) continue;
      const double plane = side == 0 ? d.lower[a] : d.upper[a];
      const double image_top = 2.0 * plane - bottom, image_bottom = 2.0 * plane - top;
      top = std::max(top, image_top);
      bottom = std::min(bottom, image_bottom);
    }
    extent[a] = top - bottom;
  }
  v2 = s_.comm->max(v2);
  if (!(extent[0] >= 0.0) || ph.c0 <= 0.0) return c;  // no fluid anywhere
  // A lattice body of n layers spans (n - 1) spacings between centres and n spacings of fluid.
  for (double& e : extent) e += ph.dx;
  const double c2 = ph.c0 * ph.c0;
  const auto& g = ph.body_force;
  const double gnorm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  // The box's extent along the unit body force: exact for an axis-aligned force.
  c.height =
      gnorm > 0 ? (std::abs(g[0]) * extent[0] + std::abs(g[1]) * extent[1] + std::abs(g[2]) * extent[2]) / gnorm : 0.0;
  c.radius = 0.5 * std::max(extent[0], std::max(extent[1], extent[2]));
  c.sigma = ph.surface_tension_hint > 0 ? ph.surface_tension_hint
                                        : (s_.cohesion ? std::max(pair_force_estimates()[0], 0.0) : 0.0);
  c.kinetic = v2 / c2;
  c.hydrostatic = gnorm * c.height / c2;
  c.capillary = c.radius > 0 ? 2.0 * c.sigma / (ph.rho0 * c.radius) / c2 : 0.0;
  return c;
}

void Engine::warn_if_compressible() const {
  // Kordilla et al. 2016 keep |d rho| / rho <= 0.03. Measured (sessile drops, dx = 0.25 mm,
  // h = 2.4 dx, each c0 calibrated to 0.07 N/m and to 65 deg on the 0.1 mL drop): the 0.005 mL
  // drop, whose estimate here is 3.2 % at c0 = 1.5 m/s, stood 7.3 % below its Young-Laplace
  // height; at c0 = 2.5 (1.2 %), 4.7 % below.
  constexpr double kLimit = 0.03;
  const Compressibility c = compressibility();  // collective: every rank computes it
  if (s_.quiet || s_.comm->rank() != 0 || !(c.worst() > kLimit)) return;
  const char* term = c.worst() == c.capillary     ? "surface tension, 2 sigma / (rho0 R)"
                     : c.worst() == c.hydrostatic ? "hydrostatic head, g L"
                                                  : "flow speed, v^2";
  std::fprintf(stderr,
               "fracsph: warning: c0 = %.3g m/s is soft for this scene: expected |d rho|/rho ~ %.1f %% from the %s "
               "(sigma = %.3g N/m, R = %.3g mm, L = %.3g mm), above the 3 %% of the paper; c0 >= %.3g m/s keeps "
               "it at 3 %% (physics.md s5)\n",
               s_.physics().c0, 100.0 * c.worst(), term, c.sigma, 1e3 * c.radius, 1e3 * c.height,
               s_.physics().c0 * std::sqrt(c.worst() / kLimit));
}

std::vector<double> Engine::solid_fraction() {
  std::vector<double> ns, gx, gy, gz;
  sph_.wall_proximity(ns, gx, gy, gz);
  for (auto& v : ns) v /= s_.lattice_n0;
  return ns;
}

double Engine::mean_neighbours() const {
  const std::size_t nf = s_.fluid.n_owned();
  std::int64_t count = 0;
  for_each_listed_pair(lists_.ff, s_.fluid, s_.fluid, s_.kernel.h,
                       [&](std::size_t, std::uint32_t j, double, double, double, double) { count += j < nf ? 2 : 1; });
  for_each_listed_pair(lists_.fw, s_.fluid, s_.active, s_.kernel.h,
                       [&](std::size_t, std::uint32_t, double, double, double, double) { ++count; });
  const std::int64_t pairs = s_.comm->sum(count), total = s_.comm->sum(static_cast<std::int64_t>(nf));
  return total > 0 ? static_cast<double>(pairs) / static_cast<double>(total) : 0.0;
}

std::size_t Engine::bytes() const { return s_.fluid.bytes() + s_.walls.bytes() + s_.active.bytes() + lists_.bytes(); }

}  // namespace fracsph
