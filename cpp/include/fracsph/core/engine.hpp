#pragma once
// The engine: one time loop for every front end (Python module and fracsph-run executable).
//
// Pass order per step (modified velocity Verlet, physics.md section 5):
//   drift      v_est = v + dt a;  v += dt/2 a;  x += dt v            (owned fluid only)
//   neighbours rebuild lists when a particle moved more than skin/2, else forward ghost x, v_est
//   walls      bounce-back: fluid that penetrated a wall is moved back out (physics.md s4)
//   density    rho = self + sum m_j W (fluid-fluid, fluid-wall); EOS; forward rho, P to ghosts
//   forces     pressure + viscosity (fluid-fluid, fluid-wall) + body force
//   kick       v += dt/2 a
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
#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/neighbors/cell_grid.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/parallel/communicator.hpp"
#include "fracsph/parallel/halo.hpp"
#include "fracsph/parallel/rcb.hpp"
#include "fracsph/particles/particle_store.hpp"
#include "fracsph/physics/eos_tait.hpp"
#include "fracsph/physics/pair_force_tartakovsky.hpp"
#include "fracsph/physics/pair_loop.hpp"
#include "fracsph/physics/pressure_viscosity.hpp"

namespace fracsph {

class FrameWriter;
struct Checkpoint;

/// Scalar state of a run beyond its particles: what a restart needs to continue bitwise.
struct RestartState {
  std::int64_t step = 0, rebuilds = 0, bounce_backs = 0, next_output_step = 0;
  double time = 0, dt = 0, next_output_time = 0;
  std::string dt_limit = "none";
  std::uint64_t next_id = 0;
  std::string frames_json = "[]";   ///< frames written so far (the XDMF index continues)
  /// The decomposition: the fluid rows are each rank's particles in rank order (rank_counts),
  /// cut by `partition` (RcbPartition::serialize). A restart on as many ranks takes its own rows
  /// back in the same order (bitwise continuation); on another count it re-cuts.
  std::int64_t ranks = 1;
  std::vector<std::int64_t> rank_counts;
  std::vector<double> partition;
  /// Fluid that left through outflow faces so far (Engine::Outflow, faces x-, x+, y-, y+, z-, z+).
  std::vector<std::int64_t> outflow_particles;
  std::vector<double> outflow_mass;
};

/// Initial particles, as read from the case's HDF5 file or passed from Python.
struct InitialParticles {
  std::vector<double> position;       // 3 N, row-major
  std::vector<double> velocity;       // 3 N
  std::vector<double> mass;           // N
  std::vector<double> density;        // N
  std::vector<std::uint64_t> id;      // N
  std::vector<std::uint8_t> kind;     // N, Kind
  std::vector<double> normal;         // 3 N or empty: wall surface normal into the fluid
  std::vector<double> depth;          // N or empty: wall particle depth behind the surface [m]
  std::size_t size() const { return mass.size(); }
};

struct PhaseTimes {
  double neighbors = 0, density = 0, forces = 0, cohesion = 0, walls = 0, integration = 0, output = 0;
  /// Ghost exchange, ghost refresh, migration and rebalancing (MPI; ~0 on one rank). Not part
  /// of `neighbors`, which is the cell sort and list build alone.
  double communication = 0;
  double total() const { return neighbors + density + forces + cohesion + walls + integration + output + communication; }
};

class Engine {
public:
  Engine(Case c, const InitialParticles& init,
         std::shared_ptr<Communicator> comm = std::make_shared<Communicator>());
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
  /// Writes a restart checkpoint into OUT/checkpoints now and returns its path. Lists are rebuilt
  /// (particles re-sorted) first, in this run and, identically, in a run restarted from it.
  std::string write_checkpoint();
  /// A function asked after every step of run()/run_steps()/run_until(); when it returns true
  /// the loop stops after that step (SIGTERM, a wall-time limit). stopped_early() then says so.
  void set_stop_request(std::function<bool()> f) { stop_request_ = std::move(f); }
  const std::function<bool()>& stop_request() const { return stop_request_; }
  bool stopped_early() const { return stopped_early_; }
  /// The stop request fracsph-run and `fracsph run` use: SIGTERM or SIGINT (from then on), or `walltime_s`
  /// wall-clock seconds from now (+infinity: no limit; not > 0 is a CaseError). stop_reason()
  /// then names what stopped the run.
  void stop_on_sigterm_or_walltime(double walltime_s);
  /// The check stop_on_sigterm_or_walltime makes, for front ends to call before any work.
  static void validate_walltime(double walltime_s);
  const std::string& stop_reason() const { return stop_reason_; }
  /// Writes the last frame (unless the latest is at this step) and the final index.
  void finish_output();

  const Case& config() const { return case_; }
  double time() const { return time_; }
  double dt() const { return dt_; }
  std::int64_t step_count() const { return step_; }
  const std::string& dt_limit() const { return dt_limit_; }
  const ParticleStore& fluid() const { return fluid_; }
  /// Replaces the velocity of every owned fluid particle (store order, n x 3, m/s); the half-step
  /// velocity estimate is set to the same value. For initial conditions and relaxation (settling
  /// a scene by removing its kinetic energy); positions, densities and forces are untouched.
  void set_fluid_velocity(const double* v, std::size_t n);
  /// Changes the dynamic viscosity mu [Pa s] from the next step on (>= 0, finite); the case
  /// description (and so a checkpoint) records the new value. Statics do not depend on mu, but
  /// with contact-angle hysteresis the state an overdamped drop freezes in does: a settling
  /// schedule rings at a low viscosity, then damps (validation/wetting.py, settle_sessile).
  void set_viscosity(double mu);
  const ParticleStore& walls() const { return walls_; }
  std::size_t active_walls() const { return active_.n_owned(); }
  const PhaseTimes& phase_times() const { return times_; }
  void reset_phase_times() { times_ = PhaseTimes{}; }
  std::int64_t list_rebuilds() const { return rebuilds_; }
  /// Fluid particles moved back out of a wall by the bounce-back so far (count of moves).
  std::int64_t bounce_backs() const { return bounce_backs_; }
  /// Fluid that has left through the outflow faces (domain.outflow_lower / outflow_upper) so
  /// far, on all ranks, per face in the order x-, x+, y-, y+, z-, z+: its particle count and
  /// mass [kg]. A particle leaves at the step whose drift carries it across the face (it is
  /// removed at once, and the lists rebuilt). Fluid mass on the ranks plus total_mass() is the
  /// fluid mass at the start.
  struct Outflow {
    static constexpr const char* kFaceNames[6] = {"x-", "x+", "y-", "y+", "z-", "z+"};
    std::array<std::int64_t, 6> particles{0, 0, 0, 0, 0, 0};
    std::array<double, 6> mass{0, 0, 0, 0, 0, 0};
    double total_mass() const { double t = 0; for (double m : mass) t += m; return t; }
    std::int64_t total_particles() const { std::int64_t t = 0; for (auto n : particles) t += n; return t; }
  };
  const Outflow& outflow() const { return outflow_; }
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
  std::size_t pair_force_pairs() const { return ff_pf_list_.pairs() + fw_pf_list_.pairs(); }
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
  /// Current time-step limits (acoustic, viscous, force, capillary) in seconds.
  std::array<double, 4> dt_limits() const;
  void set_quiet(bool q) { quiet_ = q; }
  /// The id the next inserted particle gets (ids are never reused).
  std::uint64_t next_id() const { return next_id_; }

  // Domain decomposition (parallel/rcb.hpp, parallel/halo.hpp). fluid() holds this rank's
  // particles; these figures are the same on every rank (reduced at each list rebuild).
  int ranks() const { return comm_->size(); }
  int rank() const { return comm_->rank(); }
  /// Fluid particles on all ranks.
  std::int64_t fluid_count() const { return n_fluid_total_; }
  /// max / mean work over ranks at the last list rebuild (work: the pairs of this rank's fluid,
  /// fluid-fluid, fluid-wall and pair force: walls within reach of fluid add to it, idle walls
  /// nothing); 1 on one rank.
  double imbalance() const { return imbalance_; }
  /// The imbalance measured right after the last re-cut (1 before any), and the re-cuts so far.
  double imbalance_after_balance() const { return imbalance_after_balance_; }
  std::int64_t rebalances() const { return rebalances_; }
  /// Ghosts this rank received from other ranks at the last list rebuild.
  std::size_t remote_ghosts() const { return halo_.remote_ghosts(); }
  const RcbPartition& partition() const { return *partition_; }
  /// Fraction of the fluid whose nearest neighbour was closer than
  /// neighbors.collapse_distance_over_dx at the last check (every 10 steps; a warning is printed
  /// once, or the run stops, when it stayed above neighbors.collapse_fraction for
  /// neighbors.collapse_persist_steps).
  double collapsed_fraction() const { return collapsed_fraction_; }
  /// u'/u_c of the agitation watch (every 10 steps; scenes with cohesion), an exponential mean
  /// over ~200 steps: the RMS velocity of fluid particles relative to the kernel mean of their
  /// neighbours', over the particle-scale capillary speed sqrt(sigma_pair / (rho0 dx)). 0 before
  /// the first check and without cohesion.
  double agitation() const { return std::max(agitation_, 0.0); }
  /// Every rank's owned fluid, sorted by id, on rank 0 (an empty store elsewhere). Collective.
  ParticleStore gather_fluid() const;

private:
  /// `restore`: the decomposition of a checkpoint (its fluid rows in rank order), or null.
  void setup(const InitialParticles& init, const RestartState* restore);
  /// Re-cuts the domain over the current work (collective).
  void rebalance();
  /// This rank's work from the lists (see engine.cpp), per fluid particle into work_weight_.
  double measure_work();
  std::vector<double> work_weight_;
  /// Ghost refresh of positions and velocities (collective).
  void forward_kinematics();
  /// Whether the stop request asks to stop on any rank (collective when a request is set).
  bool stop_requested();
  /// Throws `*error` on every rank when some rank has one (the lowest rank's). Collective.
  void raise_if_any(const CaseError* error) const;
  /// Creates the frame writer on rank 0 when the case has an output folder (collective: a
  /// folder that cannot be written is a CaseError on every rank).
  void open_writer();
  /// `restart`: the particles come from a checkpoint (states a run makes are allowed).
  void validate_initial(const InitialParticles& init, bool restart) const;
  void setup_walls();
  void rebuild_neighbors();
  /// Removes the owned fluid beyond the outflow faces and adds it to outflow_ (summed over the
  /// ranks); whether any left, on any rank (the step then rebuilds the lists). Collective;
  /// called after the drift, in scenes with outflow faces.
  bool remove_outflow();
  Outflow outflow_;
  void compute_density();
  void compute_forces();
  /// Bounce-back (physics.md s4): returns the number of particles moved.
  std::int64_t apply_bounce_back();
  /// n^s and grad c of every owned fluid particle from its wall neighbours.
  void wall_proximity(std::vector<double>& ns, std::vector<double>& gx, std::vector<double>& gy,
                      std::vector<double>& gz);
  double choose_dt();
  template <class Eval>
  std::vector<double> per_particle_virial(const NeighborList& list, double cutoff, const Eval& eval) const;
  void check_state();
  /// A watch that acts when its quantity stays over a limit: since which step it has been over
  /// (-1: it is not), and whether it has warned.
  struct Watch {
    std::int64_t since_step = -1;
    bool warned = false;
  };
  /// Records this check's verdict in `w`. Once it has been over for `persist` steps: with `stop`,
  /// stops the run (stop_if_any) with make_report(steps over), made on the ranks that name a
  /// fluid particle `index` (npos: none here); else prints warning(steps over) once. Collective.
  void act_on_watch(Watch& w, bool over_now, std::int64_t persist, bool stop, std::size_t index,
                    const std::function<GuardReport(std::int64_t)>& make_report,
                    const std::function<std::string(std::int64_t)>& warning);
  /// The pairing watch (neighbors.collapse_*), every 10 steps: a warning, or a guard. Collective.
  void check_collapse();
  double collapsed_fraction_ = 0.0;
  Watch collapse_watch_;
  /// The agitation watch (neighbors.agitation_*), every 10 steps with cohesion. Collective.
  void check_agitation();
  double agitation_ = -1.0;   ///< exponential mean of u'/u_c over ~200 steps; < 0: no check yet
  double agitation_speed_scale_ = 0.0;   ///< u_c = sqrt(sigma_pair / (rho0 dx)), set with the pair force
  Watch agitation_watch_;
  /// The first non-finite field or escaped particle on this rank (index in first_bad_index_).
  std::unique_ptr<GuardReport> first_bad_state();
  std::size_t first_bad_index_ = 0;
  /// Collective guard: when some rank has a report (the lowest such rank's wins), that rank
  /// writes the guard dump (particle `fluid_index` and everything within h + skin of it; npos:
  /// no dump) and every rank throws the report, its detail naming the dump file.
  void stop_if_any(const GuardReport* report, std::size_t fluid_index);
  /// Writes the dump of stop_if_any on this rank and names it in the report's detail.
  void write_guard_dump_for(GuardReport& report, std::size_t fluid_index);
  void maybe_output();
  /// A frame's outflow attributes (none without outflow faces).
  std::vector<std::pair<std::string, double>> frame_attributes() const;
  void progress(bool force);
  void check_initial_spacing() const;
  void check_initial_wall_overlap();
  /// Rank 0 warns (stderr, unless quiet) when compressibility().worst() exceeds the paper's
  /// |d rho| / rho <= 0.03, naming the term and the c0 that would meet it.
  void warn_if_compressible() const;
  /// The time step's own evaluators, reused by the analyses (one formula for each force).
  PressureViscosity<true, false> pressure_evaluator() const;
  /// Calls fn(evaluator) with the fluid-fluid pair-force evaluator (for_pair_force).
  template <class Fn>
  void with_cohesion_evaluator(Fn&& fn) const;

  Case case_;
  std::shared_ptr<Communicator> comm_;
  WendlandC2 kernel_;
  EosTait eos_fluid_, eos_wall_;
  double cutoff_ = 0, skin_ = 0;
  bool cohesion_ = false;
  PairForceProfile pf_profile_;
  double pf_cutoff_ = 0;       // pair-force range + skin
  double ghost_cutoff_ = 0;    // max of the list cutoffs

  ParticleStore fluid_;      // owned fluid, then its ghosts (periodic and mirror images, other ranks')
  ParticleStore walls_;      // all walls (static), then their periodic and mirror images (built once)
  ParticleStore active_;     // walls within reach of fluid, compact copy, rebuilt with the lists
  std::vector<double> active_base_density_;   // wall-wall density part (frozen) of active walls
  std::vector<double> wall_base_density_;     // same, for every wall in walls_
  std::vector<double> fluid_inv_mass_, active_inv_mass_;   // 1/m of fluid_ and active_, set with the lists
  double fluid_one_inv_mass_ = 0.0;   // 1/m when every fluid particle here has one mass, else 0

  CellGrid fluid_grid_, wall_grid_, fluid_pf_grid_, wall_pf_grid_;
  NeighborList ff_list_, fw_list_, ff_pf_list_, fw_pf_list_;
  std::vector<double> x_at_build_, y_at_build_, z_at_build_;
  PairAccumulator<1> acc_rho_fluid_, acc_rho_wall_;
  PairAccumulator<3> acc_force_fluid_, acc_force_wall_;
  PairAccumulator<4> acc_proximity_, acc_proximity_unused_;
  double lattice_n0_ = 0.0;
  double phi_inside_ = 1.0;   ///< solid fraction 0.5 dx behind a flat wall surface: "inside" (guard)
  std::int64_t bounce_backs_ = 0;

  double time_ = 0, dt_ = 0;
  std::int64_t step_ = 0, rebuilds_ = 0;
  std::string dt_limit_ = "none";
  std::uint64_t next_id_ = 0;
  PhaseTimes times_;
  bool quiet_ = false;

  std::unique_ptr<RcbPartition> partition_;
  Halo halo_;
  bool force_rebalance_ = false;
  double imbalance_ = 1.0, imbalance_after_balance_ = 1.0;
  std::int64_t rebalances_ = 0, n_fluid_total_ = 0;

  bool has_output_ = false;                 ///< output.directory set (frames are gathered then)
  std::unique_ptr<FrameWriter> writer_;     ///< rank 0 only
  double next_output_time_ = 0;
  std::int64_t next_output_step_ = 0;
  std::chrono::steady_clock::time_point wall_start_, last_progress_;
  std::int64_t progress_step0_ = 0;
  double run_t_end_ = -1;
  std::int64_t run_step_end_ = -1;
  std::function<bool()> stop_request_;
  bool stopped_early_ = false;
  std::string stop_reason_;
  std::vector<std::string> checkpoints_written_;
};

}  // namespace fracsph
