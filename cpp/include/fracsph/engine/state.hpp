#pragma once
// The shared state of a run, after HOOMD-blue's system definition: the case, the particle
// stores, the clock and the model's derived constants. Every operation of the engine (lists,
// decomposition, SPH passes, boundaries, integrator, watches, guards, output) reads and writes
// this one object and owns only its own bookkeeping; Engine (core/engine.hpp) holds the state
// and the operations and says in which order they act.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "fracsph/core/case.hpp"
#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/parallel/communicator.hpp"
#include "fracsph/particles/particle_store.hpp"
#include "fracsph/physics/eos_tait.hpp"
#include "fracsph/physics/pair_force_tartakovsky.hpp"

namespace fracsph {

/// Wall-clock seconds spent in each part of the step (fracsph bench reports them).
struct PhaseTimes {
  double neighbors = 0, density = 0, forces = 0, cohesion = 0, walls = 0, integration = 0, output = 0;
  /// Emission, its spacing check and the driven bores (engine/inlets); the mass ledger's scale.
  double inlets = 0, ledger = 0;
  /// The particle shift (physics.particle_shifting): its sums and moves.
  double shifting = 0;
  /// Ghost exchange, ghost refresh, migration and rebalancing (MPI; ~0 on one rank). Not part
  /// of `neighbors`, which is the cell sort and list build alone.
  double communication = 0;
  double total() const {
    return neighbors + density + forces + cohesion + walls + integration + output + communication + inlets + ledger +
           shifting;
  }
};

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Adds the seconds of its scope to a phase time.
struct ScopedTimer {
  double& sink;
  Clock::time_point t0 = Clock::now();
  explicit ScopedTimer(double& s) : sink(s) {}
  ~ScopedTimer() { sink += seconds_since(t0); }
};

/// printf-style formatting of one number, for messages.
inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

struct SimState {
  Case run_case;                       ///< the validated case (physics, domain, time, ...)
  std::shared_ptr<Communicator> comm;  ///< one rank, or MPI

  // The model, derived from the case once (setup).
  WendlandC2 kernel;
  EosTait eos_fluid, eos_wall;
  double skin = 0, cutoff = 0;                  ///< Verlet skin and the SPH lists' cutoff h + skin
  bool cohesion = false;                        ///< a pair force is present (s_ff or some wall's s_sf > 0)
  double wall_s_sf_min = 0, wall_s_sf_max = 0;  ///< the walls' least and largest s_sf [N] (physics.s_sf: no walls)
  /// Some wall adheres (physics.s_sf, or a wall's own).
  bool wall_adhesion() const { return wall_s_sf_max > 0.0; }
  /// Every wall has one s_sf, wall_s_sf_min: the one-strength loop (else each its own: coatings).
  bool uniform_wall_adhesion() const { return wall_s_sf_min == wall_s_sf_max; }
  PairForceProfile pf_profile;
  double pf_cutoff = 0;      ///< pair-force range + skin
  double ghost_cutoff = 0;   ///< the longest list cutoff (2h + skin with walls on many ranks)
  double lattice_n0 = 0;     ///< kernel number density of a full cubic lattice of dx
  double phi_inside = 1;     ///< solid fraction 0.5 dx behind a flat wall surface ("inside")
  double inv_w_spacing = 0;  ///< 1 / W(dx), the artificial stress's scale

  // The particles.
  ParticleStore fluid;   ///< owned fluid, then its ghosts (periodic and mirror images, other ranks')
  ParticleStore walls;   ///< all walls (static), then their periodic and mirror images (built once)
  ParticleStore active;  ///< walls within reach of fluid, compact copy, rebuilt with the lists

  // The clock and counters.
  double time = 0, dt = 0;
  std::int64_t step = 0, rebuilds = 0;
  std::string dt_limit = "none";   ///< which limit chose the last dt
  double contact_line_rate = 0;    ///< this rank's largest contact-line friction rate [1/s] (last force pass)
  std::uint64_t next_id = 0;       ///< ids are never reused
  std::int64_t n_fluid_total = 0;  ///< fluid on all ranks (reduced at each list rebuild)
  /// The store changed (fluid entered or left) and the lists were not yet rebuilt: only inside a
  /// step, or after a step that stopped part-way (a guard). A checkpoint is refused then.
  bool lists_stale = false;
  /// Where the current run call ends (progress ETA; the last step lands on run_t_end). -1: none.
  double run_t_end = -1;
  std::int64_t run_step_end = -1;

  PhaseTimes times;
  bool quiet = false;

  const PhysicsParams& physics() const { return run_case.physics; }
  const DomainParams& domain() const { return run_case.domain; }
  int rank() const { return comm->rank(); }
  /// Rank 0 speaks for the run (unless quiet).
  bool speaks() const { return !quiet && comm->rank() == 0; }
};

}  // namespace fracsph
