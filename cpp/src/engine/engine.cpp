// Engine::step: the pass order of one time step, and the list rebuild it calls.
#include "fracsph/core/engine.hpp"

#include <cmath>

#include "fracsph/parallel/halo.hpp"

namespace fracsph {

void Engine::step() {
  // Modified velocity Verlet (physics.md s5, Kordilla et al. 2016 eq. 9-11).
  const double dt = dt_control_.choose();
  // The particle shift (docs/physics.md s5b) of the positions the last forces saw: the lists and
  // ghosts are those of the last pass, and the drift's displacement check sees the shift.
  if (s_.physics().particle_shifting > 0.0) sph_.shift_particles(dt);
  const VelocityVerlet::Drift drift = integrator_.drift(dt);  // v_est, v += dt/2 a, x += dt v
  check_step_length(drift.max_step2);
  // Fluid enters at the inlets now (before anything renumbers the store: the emission's spacing
  // check uses the lists of the last build); the new particles need the lists rebuilt.
  const bool entered = inlets_.emit(s_.time + dt);
  // A non-finite displacement compares false: a NaN position (on any rank) also forces a
  // rebuild, and the state check before it reports the particle.
  const double moved2 = drift.max_displacement2;
  const bool nonfinite = s_.comm->max(static_cast<std::int64_t>(!std::isfinite(moved2))) > 0;
  // Fluid the drift carried beyond an outflow face leaves now; the store is renumbered, so the
  // lists are rebuilt.
  const bool left = s_.domain().has_outflow() && outflow_faces_.remove_beyond();
  s_.lists_stale = entered || left;
  if (nonfinite || left || entered || s_.comm->max(std::isfinite(moved2) ? moved2 : 0.0) > 0.25 * s_.skin * s_.skin) {
    guards_.check_state();
    rebuild_neighbors();
  } else {
    forward_kinematics();
  }
  const BounceBack::Result bounced = bounce_back_.apply();  // fluid inside a wall moves out
  if (bounced.moved > 0) {
    if (bounced.beyond_skin)
      rebuild_neighbors();
    else
      forward_kinematics();
  }
  compute_density();     // rho, P (and ghosts')
  sph_.forces();         // a at the new positions
  inlets_.drive();       // plug flow in the tubes
  integrator_.kick(dt);  // v += dt/2 a
  s_.time += dt;
  ++s_.step;
  guards_.check_state();
  watches_.after_step();
  ledger_.after_step();
  output_.after_step();
  const auto& checkpoint_every = s_.run_case.output.checkpoint_every_steps;
  if (checkpoint_every && s_.step % *checkpoint_every == 0) write_checkpoint();
  output_.progress(false);
}

void Engine::rebuild_neighbors() {
  const auto t_start = Clock::now();
  const double communication_before = s_.times.communication;
  fold_into_domain(s_.fluid, s_.domain());      // periodic wrap, reflection through mirror planes
  const bool recut = decomposition_.migrate();  // re-cut if out of balance; send fluid to its owner
  lists_.sort_by_cell();
  decomposition_.build_ghosts();
  lists_.build();
  decomposition_.measure_balance({&lists_.ff, &lists_.ff_pf}, {&lists_.fw, &lists_.fw_pf}, recut);
  s_.lists_stale = false;
  s_.times.neighbors += seconds_since(t_start) - (s_.times.communication - communication_before);
}

void Engine::compute_density() {
  sph_.density();
  decomposition_.forward_density_pressure();
}

void Engine::check_step_length(double max_step2) {
  // A particle that jumps half a kernel support in one step has left the regime the model is
  // valid in (the time step is far above its limit): stop rather than continue with garbage.
  const double jump_limit = 0.5 * s_.kernel.h;
  if (!(s_.comm->max(max_step2) > jump_limit * jump_limit)) return;
  // Every rank is here (the maximum is global); the one holding the particle reports it.
  const ParticleStore& f = s_.fluid;
  const double dt = s_.dt;
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    const double v = std::sqrt(f.vx[i] * f.vx[i] + f.vy[i] * f.vy[i] + f.vz[i] * f.vz[i]);
    if (v * dt > jump_limit) {
      const GuardReport r{"too-fast",
                          s_.rank(),
                          s_.step,
                          s_.time,
                          f.id[i],
                          "velocity",
                          v,
                          "moved " + fmt("%.3g", v * dt / s_.kernel.h) + " h in one step (limit 0.5 h): dt = " +
                              fmt("%.3e", dt) + " s is too large (" + s_.dt_limit + ")"};
      guards_.stop_if_any(&r, i);
    }
  }
  guards_.stop_if_any(nullptr, 0);
}

void Engine::set_viscosity(double mu) {
  if (!std::isfinite(mu) || mu < 0.0)
    throw CaseError("physics.mu", std::to_string(mu), "[0, inf) Pa s",
                    "set_viscosity: mu = " + std::to_string(mu) + " Pa s must be finite and >= 0");
  s_.run_case.physics.mu = mu;
  s_.run_case.source["physics"]["mu"] = mu;
}

void Engine::set_fluid_velocity(const double* v, std::size_t n) {
  // Rows are this rank's particles (fluid() order); a bad call on one rank fails on all.
  ParticleStore& f = s_.fluid;
  std::unique_ptr<CaseError> error;
  if (n != f.n_owned())
    error = std::make_unique<CaseError>("velocity", std::to_string(n) + " rows", std::to_string(f.n_owned()) + " rows",
                                        "set_fluid_velocity: " + std::to_string(n) + " rows given for " +
                                            std::to_string(f.n_owned()) + " fluid particles (on rank " +
                                            std::to_string(s_.rank()) + ")");
  for (std::size_t i = 0; !error && i < 3 * n; ++i)
    if (!std::isfinite(v[i]))
      error = std::make_unique<CaseError>("velocity", std::to_string(v[i]), "finite",
                                          "set_fluid_velocity: row " + std::to_string(i / 3) + " is not finite");
  guards_.raise_if_any(error.get());
  for (std::size_t i = 0; i < n; ++i) {
    f.vx[i] = f.vex[i] = v[3 * i];
    f.vy[i] = f.vey[i] = v[3 * i + 1];
    f.vz[i] = f.vez[i] = v[3 * i + 2];
  }
  forward_kinematics();
}

ParticleStore Engine::gather_fluid() const { return gather_owned(s_.fluid, *s_.comm, 0, true); }

void Engine::write_frame() { output_.write_frame(); }

void Engine::finish_output() { output_.finish(); }

std::array<double, 6> Engine::dt_limits() const { return dt_control_.limits(); }

}  // namespace fracsph
