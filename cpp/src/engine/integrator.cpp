#include "fracsph/engine/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fracsph/core/errors.hpp"

namespace fracsph {

VelocityVerlet::Drift VelocityVerlet::drift(double dt) {
  ScopedTimer timer(s_.times.integration);
  ParticleStore& f = s_.fluid;
  const std::size_t nf = f.n_owned();
  const double half = 0.5 * dt;
  const double *x0 = lists_.x_at_build.data(), *y0 = lists_.y_at_build.data(), *z0 = lists_.z_at_build.data();
  double max_disp2 = 0.0, max_step2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_disp2, max_step2)
  for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(nf); ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    f.vex[i] = f.vx[i] + dt * f.ax[i];
    f.vey[i] = f.vy[i] + dt * f.ay[i];
    f.vez[i] = f.vz[i] + dt * f.az[i];
    f.vx[i] += half * f.ax[i];
    f.vy[i] += half * f.ay[i];
    f.vz[i] += half * f.az[i];
    f.x[i] += dt * f.vx[i];
    f.y[i] += dt * f.vy[i];
    f.z[i] += dt * f.vz[i];
    max_step2 = std::max(max_step2, dt * dt * (f.vx[i] * f.vx[i] + f.vy[i] * f.vy[i] + f.vz[i] * f.vz[i]));
    const double dx = f.x[i] - x0[i], dy = f.y[i] - y0[i], dz = f.z[i] - z0[i];
    max_disp2 = std::max(max_disp2, dx * dx + dy * dy + dz * dz);
  }
  return {max_step2, max_disp2};
}

void VelocityVerlet::kick(double dt) {
  ScopedTimer timer(s_.times.integration);
  ParticleStore& f = s_.fluid;
  const double half = 0.5 * dt;
  // A list build during the step may have migrated particles in or out: kick the ones owned now.
  const std::size_t n_now = f.n_owned();
#pragma omp parallel for schedule(static)
  for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n_now); ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    f.vx[i] += half * f.ax[i];
    f.vy[i] += half * f.ay[i];
    f.vz[i] += half * f.az[i];
  }
}

std::array<double, 6> TimeStepControl::limits() const {
  // physics.md section 5, with h_M = h/2 (the smoothing length of this compact-support kernel).
  const auto& ph = s_.physics();
  const auto& tc = s_.run_case.time;
  const ParticleStore& f = s_.fluid;
  const double h_m = 0.5 * s_.kernel.h;
  double v2 = 0.0, a2 = 0.0;
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    v2 = std::max(v2, f.vx[i] * f.vx[i] + f.vy[i] * f.vy[i] + f.vz[i] * f.vz[i]);
    a2 = std::max(a2, f.ax[i] * f.ax[i] + f.ay[i] * f.ay[i] + f.az[i] * f.az[i]);
  }
  const double vmax = std::sqrt(s_.comm->max(v2)), amax = std::sqrt(s_.comm->max(a2));
  const double inf = std::numeric_limits<double>::infinity();
  // Near a wall the Morris term carries (mu + wall_viscosity) / 2 in place of mu.
  const double nu = std::max(ph.mu, 0.5 * ph.fluid_wall_viscosity_sum()) / ph.rho0;
  return {tc.cfl * h_m / (ph.c0 + vmax),
          nu > 0 ? tc.viscous_factor * h_m * h_m / nu : inf,
          amax > 0 ? 0.25 * std::sqrt(h_m / amax) : inf,
          ph.surface_tension_hint > 0
              ? std::sqrt(ph.rho0 * ph.dx * ph.dx * ph.dx / (2.0 * 3.14159265358979323846 * ph.surface_tension_hint))
              : inf,
          contact_line_limit(),
          core_limit()};
}

double TimeStepControl::core_limit() const {
  // The short core C w(r / (a3 h)) is steepest at r = a3 h / 3, slope 2 C s / (a3 h) (physics.md
  // s3c): a pair inside it oscillates at omega^2 = 2 k / m, k = 2 C s / (a3 h). Velocity Verlet
  // is stable below omega dt = 2 and accurate to a few % below 0.5. The limit holds always (not
  // only while a pair is inside), since the pairs the core is for are the ones pressure pushes in.
  const PairForceProfile& pf = s_.pf_profile;
  if (!s_.cohesion || !pf.has_core()) return std::numeric_limits<double>::infinity();
  // The lightest fluid mass on all ranks changes only where the lists are rebuilt (insertions).
  const double s_max = std::max(s_.physics().s_ff, s_.wall_s_sf_max), m_min = lists_.fluid_lightest_mass;
  if (!(s_max > 0.0) || !(m_min > 0.0) || !std::isfinite(m_min)) return std::numeric_limits<double>::infinity();
  const double omega = std::sqrt(4.0 * pf.c * s_max / (pf.a3 * pf.h * m_min));
  return 0.5 / omega;
}

double TimeStepControl::contact_line_limit() const {
  // The friction is a decay at rate k zeta |t| / rho (physics/contact_line_friction.hpp): an
  // explicit step is accurate to a few % while dt times the rate stays under 1/4.
  if (!(s_.physics().contact_line_friction > 0.0)) return std::numeric_limits<double>::infinity();
  const double rate = s_.comm->max(s_.contact_line_rate);
  return rate > 0.0 ? 0.25 / rate : std::numeric_limits<double>::infinity();
}

double TimeStepControl::choose() {
  static const char* names[6] = {"acoustic", "viscous", "force", "capillary", "contact-line", "core"};
  const auto& tc = s_.run_case.time;
  if (tc.dt) {
    s_.dt = *tc.dt;
    s_.dt_limit = "fixed";
  } else {
    auto lim = limits();
    int best = static_cast<int>(std::min_element(lim.begin(), lim.end()) - lim.begin());
    s_.dt = lim[best];
    s_.dt_limit = names[best];
    if (tc.dt_max && *tc.dt_max < s_.dt) {
      s_.dt = *tc.dt_max;
      s_.dt_limit = "dt_max";
    }
  }
  if (s_.run_t_end >= 0 && s_.time + s_.dt > s_.run_t_end) {
    s_.dt = s_.run_t_end - s_.time;
    s_.dt_limit = "end";
  }
  if (!(s_.dt >= tc.dt_min) && s_.dt_limit != "end") {
    GuardReport r{
        "dt-floor", s_.rank(),
        s_.step,    s_.time,
        0,          "dt",
        s_.dt,      "time step below time.dt_min = " + fmt("%.3e", tc.dt_min) + " (limited by " + s_.dt_limit + ")"};
    throw SimulationError(r);
  }
  return s_.dt;
}

}  // namespace fracsph
