// Engine construction: a fresh start or a restart, the input checks, and the first lists.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "fracsph/core/engine.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "fracsph/parallel/halo.hpp"
#include "fracsph/physics/bounce_back_holmes.hpp"

namespace fracsph {

Engine::Engine(Case c, const InitialParticles& init, std::shared_ptr<Communicator> comm) {
  s_.run_case = std::move(c);
  s_.comm = std::move(comm);
  setup(init, nullptr);
  check_initial_spacing();
  check_initial_wall_overlap();
  const auto& ph = s_.physics();
  if (s_.cohesion && s_.speaks()) {
    const auto est = pair_force_estimates();
    char walls[96] = "";
    if (!s_.uniform_wall_adhesion() || s_.wall_s_sf_min != ph.s_sf)
      std::snprintf(walls, sizeof walls, " (the walls' own: %.4g to %.4g N)", s_.wall_s_sf_min, s_.wall_s_sf_max);
    std::fprintf(stderr,
                 "fracsph: pair force '%s', s_ff = %.4g N, s_sf = %.4g N%s, range %.3g h: mean-field scale "
                 "sigma_pair = %.4g N/m, cohesive pressure = %.4g Pa (estimates; measure sigma)\n",
                 ph.pair_force.c_str(), ph.s_ff, ph.s_sf, walls, s_.pf_profile.range() / ph.h(), est[0], est[1]);
  }
  warn_if_compressible();
  output_.open();
  compute_density();
  sph_.forces();
  guards_.check_state();
  ledger_.start();
  if (output_.has_output()) {
    output_.write_walls();
    output_.write_frame();
  }
  output_.start_schedule();
  output_.reset_clocks();
}

Engine::Engine(Case c, const Checkpoint& cp, std::shared_ptr<Communicator> comm) {
  // The lists are rebuilt with the fluid where it was at the writing run's last rebuild (its
  // rows are each rank's particles in that rebuild's order): the same order, ghosts and lists,
  // bitwise. Then every field of the table marked kCheckpoint is restored, the positions among
  // them, not recomputed: a recomputation would sum in another order than the run that wrote them.
  s_.run_case = std::move(c);
  s_.comm = std::move(comm);
  const RestartState& st = cp.state;
  s_.rebuilds = st.rebuilds - 1;  // setup() rebuilds once more, landing on the checkpoint's count
  setup(cp.particles_at_build(), &st);
  if (s_.n_fluid_total != static_cast<std::int64_t>(cp.n_fluid))
    throw CaseError("restart", std::to_string(s_.n_fluid_total), std::to_string(cp.n_fluid),
                    "checkpoint holds " + std::to_string(cp.n_fluid) + " fluid particles, restored " +
                        std::to_string(s_.n_fluid_total));
  cp.restore_rows(s_.fluid, cp.rows_of(s_.fluid, 0, cp.n_fluid));
  cp.restore_rows(s_.walls, cp.rows_of(s_.walls, cp.n_fluid, cp.size() - cp.n_fluid));
  // The ghosts' copies, and the force factors (1/rho, P/rho^2) of the owned fluid as the last
  // density pass left them: the particle shift reads V_j = m_j / rho_j before this step's density pass.
  s_.fluid.update_force_factors();
  forward_kinematics();
  decomposition_.forward_density_pressure();
  s_.step = st.step;
  s_.time = st.time;
  s_.dt = st.dt;
  s_.dt_limit = st.dt_limit;
  s_.contact_line_rate = st.contact_line_rate;  // every rank: the limit takes the maximum
  s_.next_id = st.next_id;
  bounce_back_.restore_count(st.bounce_backs);
  outflow_faces_.restore(st.outflow_particles, st.outflow_mass);
  inlets_.restore(st.inlet_state);
  watches_.restore(st.watches);
  output_.open();
  output_.restore(st.next_output_time, st.next_output_step, st.frames_json);
  ledger_.restore(st.ledger);  // after the writer exists: it rewrites OUT/scale.csv
  output_.write_walls();
  if (s_.speaks())
    std::fprintf(stderr, "fracsph: restarted at step %lld, t = %.6e s, %lld fluid particles on %d rank(s)%s\n",
                 static_cast<long long>(s_.step), s_.time, static_cast<long long>(s_.n_fluid_total), s_.comm->size(),
                 st.ranks == s_.comm->size() ? "" : " (re-cut: the checkpoint was written on another rank count)");
  output_.reset_clocks();
}

Engine::~Engine() = default;

void Engine::setup(const InitialParticles& init, const RestartState* restore) {
  // Every rank is handed all particles; it keeps every wall (walls are static: no rank ever
  // sends one) and a share of the fluid, which the first list rebuild moves to its owner.
  const auto& ph = s_.physics();
  const auto& domain = s_.domain();
  // Checked here, not where the case file is read: a front end's -o gives the folder afterwards.
  const auto& output = s_.run_case.output;
  if (output.checkpoint_every_steps && output.directory.empty())
    throw CaseError("output.checkpoint_every_steps", std::to_string(*output.checkpoint_every_steps),
                    "an output.directory to write into",
                    "output.checkpoint_every_steps needs output.directory: checkpoints go to OUT/checkpoints");
  validate_initial(init, restore != nullptr);
  s_.kernel = WendlandC2(ph.h());
  const double floor = ph.pressure_floor.value_or(-std::numeric_limits<double>::infinity());
  s_.eos_fluid = EosTait(ph.rho0, ph.c0, ph.gamma, ph.p0, floor);
  // A wall's pressure is never a tension. Its surface layer has a half-empty kernel, so its
  // summed density is ~40 % low and an unclamped Tait EOS gives P ~ -B: the wall would suck
  // fluid into its lattice (measured: a drop on a dry wall drained through all 3 layers in 300
  // steps). Walls push; attraction to walls is the pair force's job (s_sf).
  s_.eos_wall = EosTait(ph.wall_rho0(), ph.c0, ph.gamma, ph.p0, std::max(floor, 0.0));
  s_.skin = s_.run_case.neighbors.skin_over_h * ph.h();
  s_.cutoff = ph.h() + s_.skin;
  // Walls may carry their own s_sf (a coating, e.g. the lab's hydrophobic grill); the pair force
  // is on if the fluid coheres or any wall adheres.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < init.size(); ++i) {
    if (init.kind[i] != static_cast<std::uint8_t>(Kind::wall)) continue;
    const double s = init.s_sf.empty() ? ph.s_sf : init.s_sf[i];
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  if (!(lo <= hi)) lo = hi = ph.s_sf;  // no walls
  s_.wall_s_sf_min = lo;
  s_.wall_s_sf_max = hi;
  if (ph.pair_force == "none" && hi > 0.0 && !init.s_sf.empty()) {
    std::ostringstream o;
    o << "walls carry their own s_sf (up to " << hi << " N) but physics.pair_force is \"none\": there is no pair "
      << "force for it to scale; choose a pair-force profile or leave the walls' s_sf out";
    throw CaseError("particles.s_sf", std::to_string(hi), "0 with physics.pair_force = \"none\"", o.str());
  }
  s_.cohesion = ph.pair_force != "none" && (ph.s_ff > 0.0 || s_.wall_adhesion());
  if (s_.cohesion) {
    s_.pf_profile = PairForceProfile::from(ph);
    s_.pf_cutoff = s_.pf_profile.range() + s_.skin;
    // The agitation watch's speed scale depends on the parameters only: once, here.
    watches_.set_capillary_speed_scale(std::sqrt(std::max(pair_force_estimates()[0], 0.0) / (ph.rho0 * ph.dx)));
  }
  s_.ghost_cutoff = std::max(s_.cutoff, s_.pf_cutoff);
  // A wall's density sums the fluid within h of it, and the wall may be h away from this rank's
  // fluid: on many ranks the ghosts must reach 2h (+ skin), not h, or a wall at a rank boundary
  // would miss fluid on the far side; so must they where walls have periodic or mirror images,
  // each of which sums its own neighbours, up to 2h beyond the domain's face.
  const bool any_walls = std::any_of(init.kind.begin(), init.kind.end(),
                                     [](std::uint8_t k) { return k == static_cast<std::uint8_t>(Kind::wall); });
  bool images = false;
  for (int a = 0; a < 3; ++a)
    images = images || domain.periodic[a] || domain.symmetry_lower[a] || domain.symmetry_upper[a];
  if ((s_.comm->size() > 1 || images) && any_walls && ph.walls_in_density)
    s_.ghost_cutoff = std::max(s_.ghost_cutoff, s_.kernel.h + s_.cutoff);
  for (int a = 0; a < 3; ++a) {
    // Images of images (x + 2L, ...) are not made: an axis mirrored at both faces must be at
    // least the ghost reach long, or particles near one plane would miss the far plane's images.
    const double len = domain.upper[a] - domain.lower[a];
    if (domain.symmetry_lower[a] && domain.symmetry_upper[a] && len < s_.ghost_cutoff) {
      std::ostringstream o;
      o << "domain axis " << "xyz"[a] << " is " << len << " m long and mirrored at both faces (domain.symmetry_lower "
        << "and symmetry_upper): it must be at least the ghost reach, " << s_.ghost_cutoff
        << " m (the longest interaction range + skin), long";
      throw CaseError("domain.upper", std::to_string(len),
                      ">= " + std::to_string(s_.ghost_cutoff) + " m along the axis", o.str());
    }
  }
  s_.quiet = s_.run_case.output.quiet;
  s_.lattice_n0 = lattice_number_density(s_.kernel, ph.dx);
  s_.phi_inside = half_space_number_density(s_.kernel, ph.dx, -0.5 * ph.dx) / s_.lattice_n0;
  s_.inv_w_spacing = 1.0 / s_.kernel.w(ph.dx);

  const int ranks = s_.comm->size(), me = s_.comm->rank();
  std::size_t n_fluid_all = 0;
  for (std::size_t i = 0; i < init.size(); ++i) n_fluid_all += init.kind[i] == static_cast<std::uint8_t>(Kind::fluid);
  std::size_t first = 0, last = n_fluid_all;
  if (restore && restore->ranks == ranks && restore->rank_counts.size() == static_cast<std::size_t>(ranks) &&
      !restore->partition.empty()) {
    // Same rank count: each rank takes back its own rows and cuts (a bitwise continuation).
    for (int r = 0; r < me; ++r) first += static_cast<std::size_t>(restore->rank_counts[static_cast<std::size_t>(r)]);
    last = first + static_cast<std::size_t>(restore->rank_counts[static_cast<std::size_t>(me)]);
    decomposition_.resume(restore->partition);
  } else {
    // A contiguous share now; the first rebuild cuts the domain over the work and migrates.
    first = n_fluid_all * static_cast<std::size_t>(me) / static_cast<std::size_t>(ranks);
    last = n_fluid_all * static_cast<std::size_t>(me + 1) / static_cast<std::size_t>(ranks);
    decomposition_.start_fresh();
  }
  std::uint64_t max_id = 0;
  std::size_t fluid_row = 0;
  for (std::size_t i = 0; i < init.size(); ++i) {
    const std::array<double, 3> pos{init.position[3 * i], init.position[3 * i + 1], init.position[3 * i + 2]};
    const std::array<double, 3> vel{init.velocity[3 * i], init.velocity[3 * i + 1], init.velocity[3 * i + 2]};
    const bool wall = init.kind[i] == static_cast<std::uint8_t>(Kind::wall);
    std::array<double, 3> normal{0, 0, 0};
    double depth = 0.0;
    if (wall && !init.normal.empty()) {
      normal = {init.normal[3 * i], init.normal[3 * i + 1], init.normal[3 * i + 2]};
      depth = init.depth[i];
    }
    const double adhesion = wall ? (init.s_sf.empty() ? ph.s_sf : init.s_sf[i]) : 0.0;
    max_id = std::max(max_id, init.id[i]);
    if (!wall && !(fluid_row >= first && fluid_row < last)) {
      ++fluid_row;
      continue;
    }
    fluid_row += !wall;
    (wall ? s_.walls : s_.fluid)
        .add(pos, vel, init.mass[i], init.density[i], init.id[i], static_cast<Kind>(init.kind[i]), normal, depth,
             adhesion);
  }
  s_.next_id = init.size() ? max_id + 1 : 0;

  lists_.setup_walls();
  inlets_.setup();  // its sites against the domain and the walls
  const bool first_cut = decomposition_.rebalance_requested();
  rebuild_neighbors();
  if (first_cut) {
    // The first cut could weigh fluid only (which walls are within reach of fluid is known
    // only once the lists exist): cut again now that it is, and rebuild on that.
    decomposition_.request_rebalance();
    rebuild_neighbors();
  }
}

}  // namespace fracsph
