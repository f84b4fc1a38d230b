#pragma once
// The engine: one time loop for every front end (Python module and fracsph-run executable).
//
// It is made of operations that share one state (engine/state.hpp), after HOOMD-blue's
// integrator / updater / analyzer / writer and LAMMPS's fix / compute:
//   InteractionLists  cell grids, Verlet lists, active walls       (engine/interaction_lists)
//   Decomposition     RCB ownership, ghosts, migration, re-cuts    (engine/decomposition)
//   SphPasses         density + EOS, forces, wall proximity        (engine/sph_passes)
//   BounceBack, OutflowFaces                                       (engine/boundaries)
//   Inlets            tube and area sources of fluid               (engine/inlets)
//   MassLedger        mass balance and the digital scale           (engine/mass_ledger)
//   VelocityVerlet, TimeStepControl                                (engine/integrator)
//   Watches (pairing, agitation, Mach), Guards (collective stops)  (engine/watches, guards)
//   OutputSchedule    frames and the progress line                 (engine/output_schedule)
// Engine::step (src/engine/engine.cpp) states the pass order once, as physics.md s5 does.
// Walls are frozen: their wall-wall density is computed once, and only walls within reach of
// fluid (the "active" walls, refreshed at each list rebuild) are touched during a step.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fracsph/core/case.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/engine/boundaries.hpp"
#include "fracsph/engine/decomposition.hpp"
#include "fracsph/engine/guards.hpp"
#include "fracsph/engine/inlets.hpp"
#include "fracsph/engine/integrator.hpp"
#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/mass_ledger.hpp"
#include "fracsph/engine/output_schedule.hpp"
#include "fracsph/engine/sph_passes.hpp"
#include "fracsph/engine/state.hpp"
#include "fracsph/engine/watches.hpp"
#include "fracsph/parallel/communicator.hpp"
#include "fracsph/parallel/rcb.hpp"
#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

class FrameWriter;
struct Checkpoint;

/// Scalar state of a run beyond its particles: what a restart needs to continue bitwise.
struct RestartState {
  std::int64_t step = 0, rebuilds = 0, bounce_backs = 0, next_output_step = 0;
  double time = 0, dt = 0, next_output_time = 0;
  std::string dt_limit = "none";
  /// The largest contact-line friction rate over all ranks at the last force pass [1/s]: the
  /// next step's "contact-line" limit (a restart restores the forces, it does not recompute them).
  double contact_line_rate = 0;
  std::uint64_t next_id = 0;
  std::string frames_json = "[]";  ///< frames written so far (the XDMF index continues)
  /// The decomposition: the fluid rows are each rank's particles in rank order (rank_counts),
  /// cut by `partition` (RcbPartition::serialize). A restart on as many ranks takes its own rows
  /// back in the same order (bitwise continuation); on another count it re-cuts.
  std::int64_t ranks = 1;
  std::vector<std::int64_t> rank_counts;
  std::vector<double> partition;
  /// Fluid that left through outflow faces so far (Engine::Outflow, faces x-, x+, y-, y+, z-, z+).
  std::vector<std::int64_t> outflow_particles;
  std::vector<double> outflow_mass;
  /// The inlets' state (Inlets::serialize: due mass, emitted, next site, draws, blocked steps).
  std::vector<double> inlet_state;
  /// The mass ledger (MassLedger::serialize: M(0), the next scale row's time, the rows).
  std::vector<double> ledger;
  /// The watches (Watches::serialize: their values and since when each has been over its limit).
  std::vector<double> watches;
};

/// Initial particles, as read from the case's HDF5 file or passed from Python.
struct InitialParticles {
  std::vector<double> position;    // 3 N, row-major
  std::vector<double> velocity;    // 3 N
  std::vector<double> mass;        // N
  std::vector<double> density;     // N
  std::vector<std::uint64_t> id;   // N
  std::vector<std::uint8_t> kind;  // N, Kind
  std::vector<double> normal;      // 3 N or empty: wall surface normal into the fluid
  std::vector<double> depth;       // N or empty: wall particle depth behind the surface [m]
  std::vector<double> s_sf;        // N or empty: a wall particle's own solid-fluid pair-force
                                   // strength [N] (a coating); empty: every wall has physics.s_sf
  std::size_t size() const { return mass.size(); }
};

class Engine {
public:
  Engine(Case c, const InitialParticles& init, std::shared_ptr<Communicator> comm = std::make_shared<Communicator>());
  /// Continues a run from a checkpoint (io/checkpoint.hpp) with case `c` (the checkpoint's case,
  /// or the same physics with another end time or output folder). Restores every field instead
  /// of recomputing it, so the run continues bitwise as if never stopped (same thread count).
  Engine(Case c, const Checkpoint& cp, std::shared_ptr<Communicator> comm = std::make_shared<Communicator>());
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  /// Advances one step.
  void step();
  /// Advances n steps (output and progress as configured).
  void run_steps(std::int64_t n);
  /// Advances until time >= t_end (the last step is shortened to land on t_end), or until
  /// max_steps steps were taken when max_steps >= 0.
  void run_until(double t_end, std::int64_t max_steps = -1);
  /// Runs the case's time control (time.t_end or time.steps).
  void run();
  /// Writes an output frame now (no-op without an output directory).
  void write_frame();
  /// Writes a restart checkpoint into OUT/checkpoints now and returns its path. It changes
  /// nothing in the run: no list is rebuilt (io/checkpoint.hpp says how the restart does it).
  std::string write_checkpoint();
  /// A stop request: asked after every step of run()/run_steps()/run_until(); a non-empty answer
  /// (why: "SIGTERM", a wall-time limit) stops the loop after that step, on every rank at once
  /// (the lowest asking rank's reason). stopped_early() and stop_reason() then say so. The front
  /// ends' request is app/run_case.hpp's.
  using StopRequest = std::function<std::string()>;
  void set_stop_request(StopRequest f) { stop_request_ = std::move(f); }
  const StopRequest& stop_request() const { return stop_request_; }
  bool stopped_early() const { return stopped_early_; }
  /// A wall-time limit must be > 0 s (+infinity: none): CaseError otherwise. Front ends call it
  /// before any work.
  static void validate_walltime(double walltime_s);
  /// The one check that a case says how long to run (time.t_end or time.steps), for run() and
  /// for the front ends before anything is written.
  static void validate_duration(const TimeParams& time);
  const std::string& stop_reason() const { return stop_reason_; }
  /// Writes the last frame (unless the latest is at this step) and the final index.
  void finish_output();

  const Case& config() const { return s_.run_case; }
  double time() const { return s_.time; }
  double dt() const { return s_.dt; }
  std::int64_t step_count() const { return s_.step; }
  const std::string& dt_limit() const { return s_.dt_limit; }
  const ParticleStore& fluid() const { return s_.fluid; }
  /// Replaces the velocity of every owned fluid particle (store order, n x 3, m/s); the half-step
  /// velocity estimate is set to the same value. For initial conditions and relaxation (settling
  /// a scene by removing its kinetic energy); positions, densities and forces are untouched.
  void set_fluid_velocity(const double* v, std::size_t n);
  /// Changes the dynamic viscosity mu [Pa s] from the next step on (>= 0, finite); the case
  /// description (and so a checkpoint) records the new value. Statics do not depend on mu, but
  /// with contact-angle hysteresis the state an overdamped drop freezes in does: a settling
  /// schedule rings at a low viscosity, then damps (validation/wetting.py, settle_sessile).
  void set_viscosity(double mu);
  const ParticleStore& walls() const { return s_.walls; }
  std::size_t active_walls() const { return s_.active.n_owned(); }
  const PhaseTimes& phase_times() const { return s_.times; }
  void reset_phase_times() { s_.times = PhaseTimes{}; }
  std::int64_t list_rebuilds() const { return s_.rebuilds; }
  /// Fluid particles moved back out of a wall by the bounce-back so far (count of moves).
  std::int64_t bounce_backs() const { return bounce_back_.count(); }
  /// Fluid that has left through the outflow faces (domain.outflow_lower / outflow_upper) so
  /// far, on all ranks, per face in the order x-, x+, y-, y+, z-, z+: its particle count and
  /// mass [kg]. A particle leaves at the step whose drift carries it across the face (it is
  /// removed at once, and the lists rebuilt). Fluid mass on the ranks plus total_mass() is the
  /// fluid mass at the start.
  using Outflow = OutflowTotals;
  const Outflow& outflow() const { return outflow_faces_.totals(); }
  /// The inlets (case key "inlets"): their parameters, emission speeds and state, the same on
  /// every rank. Injected mass plus backlog is the due mass rho0 Q (t - start) of each.
  const Inlets& inlets() const { return inlets_; }
  /// The mass balance (M(0) + injected = in the scene + out) and the digital scale's rows.
  const MassLedger& mass_ledger() const { return ledger_; }
  /// Solid fraction phi_s = n^s / n_0 of every owned fluid particle at the current positions.
  std::vector<double> solid_fraction();
  /// Mean number of neighbours within h per owned fluid particle (fluid and wall), LAMMPS style.
  double mean_neighbours() const;
  /// Bytes held by particle stores, lists and grids.
  std::size_t bytes() const;
  /// Mean-field (Fowler) estimates for the fluid pair force at the nominal number density
  /// n = 1/dx^3 (physics.md s3): {sigma_pair [N/m], cohesive virial pressure [Pa]}. A scale for
  /// the measured values, not a prediction of them (the pressure forces take their share).
  std::array<double, 2> pair_force_estimates() const;
  /// Virial sums over fluid-fluid pairs, sum r_ij,a F_ij,a for a = x, y, z [J], split into the
  /// SPH pressure force (the SPH pressure's own share of the stress) and the pair force. A pair
  /// straddling a periodic face counts once. Divide by 3V for a pressure; the Kirkwood-Buff
  /// tension of a film normal to z is (W_zz - (W_xx + W_yy)/2) / (2 A) with A the film area.
  struct Virial {
    std::array<double, 3> pressure{0, 0, 0}, pair{0, 0, 0};
  };
  Virial virial() const;
  /// Per owned fluid particle, its share of the pair-force virial's diagonal,
  /// (1/2) sum_j r_ij,a F_ij,a for a = x, y, z [J], three values per particle (xx, yy, zz).
  /// (rho_i / m_i) times a third of their sum is the pair force's contribution to the local
  /// pressure, so P_i + (rho_i / (3 m_i)) tr w_i is the mechanical pressure at i (physics.md s6,
  /// Laplace test); (rho_i / m_i) w_i,zz alone is the normal stress on a horizontal plane, which a
  /// column at rest balances against its weight whatever its deviatoric stress.
  std::vector<double> pair_virial_per_particle() const;
  /// The same for the SPH pressure force between fluid particles: (rho_i / 3 m_i) times its trace
  /// is the particle's mechanical pressure from that force (about P_i in a full kernel).
  std::vector<double> pressure_virial_per_particle() const;
  /// Pairs in the pair-force lists (0 without a pair force).
  std::size_t pair_force_pairs() const { return lists_.ff_pf.pairs() + lists_.fw_pf.pairs(); }
  /// The density variation a weakly compressible fluid of this c0 is expected to show in this
  /// scene (physics.md s5, after Monaghan 1994 and Morris, Fox & Zhu 1997): |d rho| / rho ~
  /// max(v^2, g L, 2 sigma / (rho0 R)) / c0^2, each term over c0^2. From the owned fluid as it is
  /// now, taken as one body: v its fastest particle, L its extent along the body force, R half
  /// its largest extent (the radius of a drop), sigma the surface_tension_hint, else the pair
  /// force's mean-field estimate (0 without a pair force). The paper asks for <= 0.03.
  /// Collective under MPI. Zero terms without fluid.
  struct Compressibility {
    double kinetic = 0, hydrostatic = 0, capillary = 0;  ///< v^2, g L and 2 sigma / (rho0 R), over c0^2
    double sigma = 0, radius = 0, height = 0;            ///< the sigma [N/m], R [m] and L [m] used
    double worst() const { return std::max(kinetic, std::max(hydrostatic, capillary)); }
  };
  Compressibility compressibility() const;
  /// Current time-step limits (acoustic, viscous, force, capillary, contact-line) in seconds.
  std::array<double, 6> dt_limits() const;
  void set_quiet(bool q) { s_.quiet = q; }
  /// The id the next inserted particle gets (ids are never reused).
  std::uint64_t next_id() const { return s_.next_id; }

  // Domain decomposition (parallel/rcb.hpp, parallel/halo.hpp). fluid() holds this rank's
  // particles; these figures are the same on every rank (reduced at each list rebuild).
  int ranks() const { return s_.comm->size(); }
  int rank() const { return s_.comm->rank(); }
  /// Fluid particles on all ranks.
  std::int64_t fluid_count() const { return s_.n_fluid_total; }
  /// max / mean work over ranks at the last list rebuild (work: the pairs of this rank's fluid,
  /// fluid-fluid, fluid-wall and pair force: walls within reach of fluid add to it, idle walls
  /// nothing); 1 on one rank.
  double imbalance() const { return decomposition_.imbalance(); }
  /// The imbalance measured right after the last re-cut (1 before any), and the re-cuts so far.
  double imbalance_after_balance() const { return decomposition_.imbalance_after_balance(); }
  std::int64_t rebalances() const { return decomposition_.rebalances(); }
  /// Ghosts this rank received from other ranks at the last list rebuild.
  std::size_t remote_ghosts() const { return decomposition_.remote_ghosts(); }
  const RcbPartition& partition() const { return decomposition_.partition(); }
  /// Fraction of the fluid whose nearest neighbour was closer than
  /// neighbors.collapse_distance_over_dx at the last check (every neighbors.watch_every_steps steps; a warning is printed
  /// once, or the run stops, when it stayed above neighbors.collapse_fraction for
  /// neighbors.collapse_persist_steps).
  double collapsed_fraction() const { return watches_.collapsed_fraction(); }
  /// u'/u_c of the agitation watch (every neighbors.watch_every_steps steps; scenes with cohesion), an exponential mean
  /// over ~20 checks (~200 steps at the default period): the RMS velocity of fluid particles relative to the kernel mean of their
  /// neighbours', over the particle-scale capillary speed sqrt(sigma_pair / (rho0 dx)). 0 before
  /// the first check and without cohesion.
  double agitation() const { return watches_.agitation(); }
  /// max |v| / c0 over the fluid at the latest watch check (every neighbors.watch_every_steps
  /// steps), and the largest since this engine started.
  double mach() const { return watches_.mach(); }
  double max_mach() const { return watches_.max_mach(); }
  /// Every rank's owned fluid, sorted by id, on rank 0 (an empty store elsewhere). Collective.
  ParticleStore gather_fluid() const;

private:
  /// Parameters, particles, walls and the first lists: shared by a fresh start and a restart.
  /// `restore`: the decomposition of a checkpoint (its fluid rows in rank order), or null.
  void setup(const InitialParticles& init, const RestartState* restore);
  /// `restart`: the particles come from a checkpoint (states a run makes are allowed).
  void validate_initial(const InitialParticles& init, bool restart) const;
  /// Fold, migrate (and re-cut), sort, ghosts, lists, balance: the list rebuild. Collective.
  void rebuild_neighbors();
  /// Ghost refresh of positions and velocities. Collective.
  void forward_kinematics() { decomposition_.forward_kinematics(); }
  /// The density pass and the ghost refresh of its results. Collective.
  void compute_density();
  /// A particle that moved more than half a kernel support in the last drift stops the run
  /// (guard "too-fast"). Collective.
  void check_step_length(double max_step2);
  /// Whether the stop request asks to stop on any rank (collective when a request is set).
  bool stop_requested();
  void check_initial_spacing() const;
  void check_initial_wall_overlap();
  /// Rank 0 warns (stderr, unless quiet) when compressibility().worst() exceeds the paper's
  /// |d rho| / rho <= 0.03, naming the term and the c0 that would meet it.
  void warn_if_compressible() const;
  template <class Eval>
  std::vector<double> per_particle_virial(const NeighborList& list, double cutoff, const Eval& eval) const;

  // The shared state, then the operations on it (constructed in this order, each with
  // references to the state and to the operations it uses).
  SimState s_;
  InteractionLists lists_{s_};
  Decomposition decomposition_{s_};
  Inlets inlets_{s_, lists_, decomposition_};
  SphPasses sph_{s_, lists_};
  Guards guards_{s_, lists_};
  BounceBack bounce_back_{s_, lists_, sph_, guards_};
  OutflowFaces outflow_faces_{s_};
  VelocityVerlet integrator_{s_, lists_};
  TimeStepControl dt_control_{s_, lists_};
  Watches watches_{s_, lists_, guards_};
  MassLedger ledger_{s_, outflow_faces_, inlets_};
  OutputSchedule output_{s_, outflow_faces_, inlets_, ledger_, decomposition_, guards_, watches_};

  // Run control: the front end's stop request and what it said.
  StopRequest stop_request_;
  bool stopped_early_ = false;
  std::string stop_reason_;
};

}  // namespace fracsph
