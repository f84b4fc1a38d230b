#include "fracsph/core/engine.hpp"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "fracsph/core/errors.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "fracsph/io/frame_writer.hpp"
#include "fracsph/parallel/halo.hpp"
#include "fracsph/physics/bounce_back_holmes.hpp"
#include "fracsph/physics/density_summation.hpp"
#include "fracsph/physics/pressure_viscosity.hpp"

namespace fracsph {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct ScopedTimer {
  double& sink;
  Clock::time_point t0 = Clock::now();
  explicit ScopedTimer(double& s) : sink(s) {}
  ~ScopedTimer() { sink += seconds_since(t0); }
};

/// Serial walk over the listed pairs of owned fluid sources within `cutoff`, for analyses and
/// checks outside the time step: f(i, j, rx, ry, rz, r2). (Time-step passes use pair_pass.)
template <class F>
void for_each_listed_pair(const NeighborList& list, const ParticleStore& a, const ParticleStore& b,
                          double cutoff, F&& f) {
  const double rc2 = cutoff * cutoff;
  for (std::size_t i = 0; i < a.n_owned(); ++i)
    for (std::uint32_t k = list.offset[i]; k < list.offset[i + 1]; ++k) {
      const std::uint32_t j = list.index[k];
      const double rx = a.x[i] - b.x[j], ry = a.y[i] - b.y[j], rz = a.z[i] - b.z[j];
      const double r2 = rx * rx + ry * ry + rz * rz;
      if (r2 < rc2) f(i, j, rx, ry, rz, r2);
    }
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

Engine::Engine(Case c, const InitialParticles& init, std::shared_ptr<Communicator> comm)
    : case_(std::move(c)), comm_(std::move(comm)) {
  setup(init, nullptr);
  check_initial_spacing();
  check_initial_wall_overlap();
  const auto& ph = case_.physics;
  if (cohesion_ && !quiet_ && comm_->rank() == 0) {
    const auto est = pair_force_estimates();
    std::fprintf(stderr,
                 "fracsph: pair force '%s', s_ff = %.4g N, s_sf = %.4g N, range %.3g h: mean-field scale "
                 "sigma_pair = %.4g N/m, cohesive pressure = %.4g Pa (estimates; measure sigma)\n",
                 ph.pair_force.c_str(), ph.s_ff, ph.s_sf, pf_profile_.range() / ph.h(), est[0], est[1]);
  }

  warn_if_compressible();

  open_writer();
  compute_density();
  compute_forces();
  check_state();
  if (has_output_) {
    if (writer_) writer_->write_walls(walls_);
    write_frame();
  }
  if (case_.output.every_time) next_output_time_ = *case_.output.every_time;
  if (case_.output.every_steps) next_output_step_ = *case_.output.every_steps;
  wall_start_ = last_progress_ = Clock::now();
}

Engine::Engine(Case c, const Checkpoint& cp, std::shared_ptr<Communicator> comm)
    : case_(std::move(c)), comm_(std::move(comm)) {
  // The checkpoint was written right after a list rebuild, in cell order; adding the particles in
  // that order and rebuilding again reproduces the same order, ghosts and lists bitwise. Fields
  // the next step reads before recomputing them (v_est, a) and the output fields are restored,
  // not recomputed: a recomputation would sum in another order than the run that wrote them.
  const RestartState& st = cp.state;
  rebuilds_ = st.rebuilds - 1;   // setup() rebuilds once more, landing on the checkpoint's count
  setup(cp.particles, &st);
  if (n_fluid_total_ != static_cast<std::int64_t>(cp.n_fluid))
    throw CaseError("restart", std::to_string(n_fluid_total_), std::to_string(cp.n_fluid),
                    "checkpoint holds " + std::to_string(cp.n_fluid) + " fluid particles, restored " +
                        std::to_string(n_fluid_total_));
  // Map by id: robust even if the cell sort were not the identity on sorted input.
  std::vector<std::size_t> row_of(fluid_.n_owned());
  {
    std::vector<std::pair<std::uint64_t, std::size_t>> by_id(cp.n_fluid);
    for (std::size_t k = 0; k < cp.n_fluid; ++k) by_id[k] = {cp.particles.id[k], k};
    std::sort(by_id.begin(), by_id.end());
    for (std::size_t i = 0; i < fluid_.n_owned(); ++i) {
      auto it = std::lower_bound(by_id.begin(), by_id.end(), std::make_pair(fluid_.id[i], std::size_t(0)));
      row_of[i] = it->second;
    }
  }
  for (std::size_t i = 0; i < fluid_.n_owned(); ++i) {
    const std::size_t k = row_of[i];
    fluid_.vex[i] = cp.velocity_extrapolated[3 * k];
    fluid_.vey[i] = cp.velocity_extrapolated[3 * k + 1];
    fluid_.vez[i] = cp.velocity_extrapolated[3 * k + 2];
    fluid_.ax[i] = cp.acceleration[3 * k];
    fluid_.ay[i] = cp.acceleration[3 * k + 1];
    fluid_.az[i] = cp.acceleration[3 * k + 2];
    fluid_.rho[i] = cp.particles.density[k];
    fluid_.p[i] = cp.pressure[k];
  }
  forward_kinematics();
  step_ = st.step;
  time_ = st.time;
  dt_ = st.dt;
  dt_limit_ = st.dt_limit;
  next_id_ = st.next_id;
  bounce_backs_ = st.bounce_backs;
  if (st.outflow_particles.size() == 6 && st.outflow_mass.size() == 6)
    for (int f = 0; f < 6; ++f) outflow_.particles[f] = st.outflow_particles[f], outflow_.mass[f] = st.outflow_mass[f];
  next_output_time_ = st.next_output_time;
  next_output_step_ = st.next_output_step;
  open_writer();
  if (writer_) {
    writer_->restore_frames(st.frames_json);
    writer_->write_walls(walls_);
  }
  if (!quiet_ && comm_->rank() == 0)
    std::fprintf(stderr, "fracsph: restarted at step %lld, t = %.6e s, %lld fluid particles on %d rank(s)%s\n",
                 static_cast<long long>(step_), time_, static_cast<long long>(n_fluid_total_), comm_->size(),
                 st.ranks == comm_->size() ? "" : " (re-cut: the checkpoint was written on another rank count)");
  wall_start_ = last_progress_ = Clock::now();
}

void Engine::setup(const InitialParticles& init, const RestartState* restore) {
  // Parameters, particles, walls and the first lists: shared by a fresh start and a restart.
  // Every rank is handed all particles; it keeps every wall (walls are static: no rank ever
  // sends one) and a share of the fluid, which the first list rebuild moves to its owner.
  const auto& ph = case_.physics;
  validate_initial(init, restore != nullptr);
  kernel_ = WendlandC2(ph.h());
  const double floor = ph.pressure_floor.value_or(-std::numeric_limits<double>::infinity());
  eos_fluid_ = EosTait(ph.rho0, ph.c0, ph.gamma, ph.p0, floor);
  // A wall's pressure is never a tension. Its surface layer has a half-empty kernel, so its
  // summed density is ~40 % low and an unclamped Tait EOS gives P ~ -B: the wall would suck
  // fluid into its lattice (measured: a drop on a dry wall drained through all 3 layers in 300
  // steps). Walls push; attraction to walls is the pair force's job (s_sf).
  eos_wall_ = EosTait(ph.wall_rho0(), ph.c0, ph.gamma, ph.p0, std::max(floor, 0.0));
  skin_ = case_.neighbors.skin_over_h * ph.h();
  cutoff_ = ph.h() + skin_;
  cohesion_ = ph.has_pair_force();
  if (cohesion_) {
    pf_profile_ = PairForceProfile::from(ph);
    pf_cutoff_ = pf_profile_.range() + skin_;
    // The agitation watch's speed scale depends on the parameters only: once, here.
    agitation_speed_scale_ = std::sqrt(std::max(pair_force_estimates()[0], 0.0) / (ph.rho0 * ph.dx));
  }
  ghost_cutoff_ = std::max(cutoff_, pf_cutoff_);
  for (int a = 0; a < 3; ++a) {
    // Images of images (x + 2L, ...) are not made: an axis mirrored at both faces must be at
    // least the ghost reach long, or particles near one plane would miss the far plane's images.
    const double len = case_.domain.upper[a] - case_.domain.lower[a];
    if (case_.domain.symmetry_lower[a] && case_.domain.symmetry_upper[a] && len < ghost_cutoff_) {
      std::ostringstream o;
      o << "domain axis " << "xyz"[a] << " is " << len << " m long and mirrored at both faces (domain.symmetry_lower "
        << "and symmetry_upper): it must be at least the ghost reach, " << ghost_cutoff_
        << " m (the longest interaction range + skin), long";
      throw CaseError("domain.upper", std::to_string(len), ">= " + std::to_string(ghost_cutoff_) + " m along the axis",
                      o.str());
    }
  }
  quiet_ = case_.output.quiet;
  lattice_n0_ = lattice_number_density(kernel_, ph.dx);
  phi_inside_ = half_space_number_density(kernel_, ph.dx, -0.5 * ph.dx) / lattice_n0_;

  const int ranks = comm_->size(), me = comm_->rank();
  std::size_t n_fluid_all = 0;
  for (std::size_t i = 0; i < init.size(); ++i) n_fluid_all += init.kind[i] == static_cast<std::uint8_t>(Kind::fluid);
  std::size_t first = 0, last = n_fluid_all;
  const RcbBox box = domain_box(case_.domain);
  if (restore && restore->ranks == ranks && restore->rank_counts.size() == static_cast<std::size_t>(ranks) &&
      !restore->partition.empty()) {
    // Same rank count: each rank takes back its own rows and cuts (a bitwise continuation).
    for (int r = 0; r < me; ++r) first += static_cast<std::size_t>(restore->rank_counts[static_cast<std::size_t>(r)]);
    last = first + static_cast<std::size_t>(restore->rank_counts[static_cast<std::size_t>(me)]);
    partition_ = std::make_unique<RcbPartition>(RcbPartition::deserialize(restore->partition, box));
    force_rebalance_ = false;
  } else {
    // A contiguous share now; the first rebuild cuts the domain over the work and migrates.
    first = n_fluid_all * static_cast<std::size_t>(me) / static_cast<std::size_t>(ranks);
    last = n_fluid_all * static_cast<std::size_t>(me + 1) / static_cast<std::size_t>(ranks);
    partition_ = std::make_unique<RcbPartition>(box);
    force_rebalance_ = ranks > 1;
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
    max_id = std::max(max_id, init.id[i]);
    if (!wall && !(fluid_row >= first && fluid_row < last)) {
      ++fluid_row;
      continue;
    }
    fluid_row += !wall;
    (wall ? walls_ : fluid_).add(pos, vel, init.mass[i], init.density[i], init.id[i],
                                 static_cast<Kind>(init.kind[i]), normal, depth);
  }
  next_id_ = init.size() ? max_id + 1 : 0;
  // A wall's density sums the fluid within h of it, and the wall may be h away from this rank's
  // fluid: on many ranks the ghosts must reach 2h (+ skin), not h, or a wall at a rank boundary
  // would miss fluid on the far side. (One rank needs no more: its walls see all fluid.)
  if (ranks > 1 && walls_.n_owned() > 0 && ph.walls_in_density) ghost_cutoff_ = std::max(ghost_cutoff_, kernel_.h + cutoff_);

  setup_walls();
  const bool first_cut = force_rebalance_;
  rebuild_neighbors();
  if (first_cut) {
    // The first cut could weigh fluid only (which walls are within reach of fluid is known
    // only once the lists exist): cut again now that it is, and rebuild on that.
    force_rebalance_ = true;
    rebuild_neighbors();
  }
}

Engine::~Engine() = default;

void Engine::validate_initial(const InitialParticles& init, bool restart) const {
  const std::size_t n = init.size();
  auto need = [&](const char* name, std::size_t got, std::size_t want) {
    if (got != want)
      throw CaseError(std::string("particles.") + name, std::to_string(got), std::to_string(want),
                      std::string("initial particle array '") + name + "' has " + std::to_string(got) +
                          " entries, expected " + std::to_string(want));
  };
  need("position", init.position.size(), 3 * n);
  need("velocity", init.velocity.size(), 3 * n);
  need("density", init.density.size(), n);
  need("id", init.id.size(), n);
  need("kind", init.kind.size(), n);
  if (!init.normal.empty() || !init.depth.empty()) {
    need("normal", init.normal.size(), 3 * n);
    need("depth", init.depth.size(), n);
  }
  const auto& d = case_.domain;
  auto bad = [&](const char* field, std::size_t i, double v, const char* allowed) {
    std::ostringstream o;
    o.precision(17);
    o << "initial particle " << i << " (id " << init.id[i] << "): " << field << " = " << v << " (allowed: " << allowed << ")";
    throw CaseError(std::string("particles.") + field, std::to_string(v), allowed, o.str());
  };
  std::unordered_set<std::uint64_t> ids;
  ids.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (init.kind[i] > 1) bad("kind", i, init.kind[i], "0 (fluid) or 1 (wall)");
    if (!ids.insert(init.id[i]).second) bad("id", i, static_cast<double>(init.id[i]), "unique ids");
    if (!(std::isfinite(init.mass[i]) && init.mass[i] > 0)) bad("mass", i, init.mass[i], "finite, > 0");
    if (!(std::isfinite(init.density[i]) && init.density[i] > 0)) bad("density", i, init.density[i], "finite, > 0");
    for (int a = 0; a < 3; ++a) {
      const double x = init.position[3 * i + a];
      if (!std::isfinite(x)) bad("position", i, x, "finite");
      if (!std::isfinite(init.velocity[3 * i + a])) bad("velocity", i, init.velocity[3 * i + a], "finite");
      // A checkpoint may hold a particle right on an upper mirror plane (2 U - x rounds to U).
      const bool on_upper_plane = restart && d.symmetry_upper[a] && x == d.upper[a];
      if (x < d.lower[a] || (x >= d.upper[a] && !on_upper_plane)) {
        std::ostringstream o;
        o << "inside the domain [" << d.lower[a] << ", " << d.upper[a] << ") on axis " << a;
        bad("position", i, x, o.str().c_str());
      }
      // A particle on a mirror plane coincides with its own image: its mass would count twice.
      // Only at a fresh start: during a run nothing keeps fluid off a plane (a particle and its
      // image repel in proportion to their distance), so a checkpoint may hold one close to it.
      const double off_plane = 1e-2 * case_.physics.dx;
      if (!restart &&
          ((d.symmetry_lower[a] && x - d.lower[a] < off_plane) || (d.symmetry_upper[a] && d.upper[a] - x < off_plane))) {
        std::ostringstream o;
        o << "at least 0.01 dx from the mirror plane on axis " << a
          << " (domain.symmetry_lower/upper): a particle on the plane coincides with its own image; put the lattice "
             "half a spacing off the plane";
        bad("position", i, x, o.str().c_str());
      }
    }
  }
}

void Engine::setup_walls() {
  // Periodic and mirror images of walls, their cell grid and their mutual (frozen) density: once per run.
  build_image_ghosts(walls_, case_.domain, ghost_cutoff_);
  wall_grid_.build(walls_.x.data(), walls_.y.data(), walls_.z.data(), walls_.size(), cutoff_, case_.domain.lower);
  if (cohesion_)
    wall_pf_grid_.build(walls_.x.data(), walls_.y.data(), walls_.z.data(), walls_.size(), pf_cutoff_,
                        case_.domain.lower);
  const double h = kernel_.h;
  wall_base_density_.assign(walls_.size(), 0.0);
  const auto& order = wall_grid_.order();
#pragma omp parallel for schedule(static)
  for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(walls_.n_owned()); ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    double rho = walls_.m[i] * kernel_.w_at_zero();
    wall_grid_.for_each_neighbor_column(wall_grid_.coords_of(walls_.x[i], walls_.y[i], walls_.z[i]),
                                        [&](CellGrid::Range r) {
      for (std::uint32_t k = r.begin; k < r.end; ++k) {
        const std::uint32_t j = order[k];
        if (j == i) continue;
        const double dx = walls_.x[i] - walls_.x[j], dy = walls_.y[i] - walls_.y[j], dz = walls_.z[i] - walls_.z[j];
        const double rr = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (rr < h) rho += walls_.m[j] * kernel_.w(rr);
      }
    });
    wall_base_density_[i] = rho;
  }
  for (std::size_t g = 0; g < walls_.n_ghost(); ++g)
    wall_base_density_[walls_.n_owned() + g] = wall_base_density_[walls_.ghost_source[g]];
  for (std::size_t i = 0; i < walls_.size(); ++i) {
    walls_.rho[i] = wall_base_density_[i];
    walls_.p[i] = eos_wall_.pressure(walls_.rho[i]);
  }
}

void Engine::rebuild_neighbors() {
  const auto t_start = Clock::now();
  double t_comm = 0.0;
  const int ranks = comm_->size();
  fold_into_domain(fluid_, case_.domain);
  bool rebalanced = false;
  if (ranks > 1) {
    const auto t0 = Clock::now();
    if (force_rebalance_ || imbalance_ > case_.neighbors.rebalance_threshold) {
      rebalance();
      rebalanced = true;
    }
    migrate(fluid_, *partition_, *comm_);
    t_comm += seconds_since(t0);
  }
  const int sort_every = case_.neighbors.sort_every;
  if (sort_every > 0 && rebuilds_ % sort_every == 0 && fluid_.n_owned() > 1) {
    // Cell order keeps neighbours close in memory; the grid's order is that permutation.
    fluid_.clear_ghosts();
    CellGrid g;
    g.build(fluid_.x.data(), fluid_.y.data(), fluid_.z.data(), fluid_.n_owned(), cutoff_, case_.domain.lower);
    fluid_.permute(g.order());
  }
  {
    const auto t0 = Clock::now();
    halo_.build(fluid_, case_.domain, *partition_, ghost_cutoff_, *comm_);
    t_comm += seconds_since(t0);
  }
  fluid_grid_.build(fluid_.x.data(), fluid_.y.data(), fluid_.z.data(), fluid_.size(), cutoff_, case_.domain.lower);
  build_half_list(fluid_, fluid_grid_, cutoff_, ff_list_);
  if (cohesion_) {
    fluid_pf_grid_.build(fluid_.x.data(), fluid_.y.data(), fluid_.z.data(), fluid_.size(), pf_cutoff_,
                         case_.domain.lower);
    build_half_list(fluid_, fluid_pf_grid_, pf_cutoff_, ff_pf_list_);
  }

  // Fluid-wall lists against all walls, then compacted onto the walls they touch.
  NeighborList full, full_pf;
  std::vector<char> wall_owned(walls_.size(), 0);
  std::fill(wall_owned.begin(), wall_owned.begin() + static_cast<std::ptrdiff_t>(walls_.n_owned()), 1);
  build_cross_list(fluid_, fluid_.size(), fluid_.n_owned(), walls_, wall_owned, wall_grid_, cutoff_, full);
  if (cohesion_ && case_.physics.s_sf > 0.0)
    build_cross_list(fluid_, fluid_.n_owned(), fluid_.n_owned(), walls_, wall_owned, wall_pf_grid_, pf_cutoff_,
                     full_pf);
  std::vector<std::int64_t> compact(walls_.size(), -1);
  std::vector<char> used(walls_.size(), 0);
  for (const NeighborList* l : {&full, &full_pf})
    for (std::uint32_t j : l->index) {
      used[j] = 1;
      if (j >= walls_.n_owned()) used[walls_.ghost_source[j - walls_.n_owned()]] = 1;
    }
  active_ = ParticleStore{};
  active_base_density_.clear();
  for (std::size_t j = 0; j < walls_.n_owned(); ++j) {
    if (!used[j]) continue;
    compact[j] = static_cast<std::int64_t>(active_.size());
    active_.add({walls_.x[j], walls_.y[j], walls_.z[j]}, {walls_.vx[j], walls_.vy[j], walls_.vz[j]},
                walls_.m[j], walls_.rho[j], walls_.id[j], Kind::wall, {walls_.nx[j], walls_.ny[j], walls_.nz[j]},
                walls_.depth[j]);
    active_base_density_.push_back(wall_base_density_[j]);
  }
  for (std::size_t j = walls_.n_owned(); j < walls_.size(); ++j) {
    if (!used[j]) continue;
    const std::size_t gidx = j - walls_.n_owned();
    const auto owner = static_cast<std::uint32_t>(compact[walls_.ghost_source[gidx]]);
    compact[j] = static_cast<std::int64_t>(active_.size());
    active_.add_ghost(owner, walls_.ghost_map[gidx]);
    active_.x.back() = walls_.x[j];
    active_.y.back() = walls_.y[j];
    active_.z.back() = walls_.z[j];
    active_base_density_.push_back(wall_base_density_[j]);
  }
  fw_list_.offset = std::move(full.offset);
  fw_list_.index = std::move(full.index);
  for (auto& j : fw_list_.index) j = static_cast<std::uint32_t>(compact[j]);
  fw_pf_list_.offset = std::move(full_pf.offset);
  fw_pf_list_.index = std::move(full_pf.index);
  for (auto& j : fw_pf_list_.index) j = static_cast<std::uint32_t>(compact[j]);

  // The pair force's 1/m (PairForceEvaluator): the stores change only here, with the lists. A
  // scene without cohesion does not need them.
  if (cohesion_) {
    auto inverse = [](const std::vector<double>& m, std::vector<double>& out) {
      out.resize(m.size());
      for (std::size_t k = 0; k < m.size(); ++k) out[k] = 1.0 / m[k];
    };
    inverse(fluid_.m, fluid_inv_mass_);
    inverse(active_.m, active_inv_mass_);
    // One mass for all fluid here (owned and ghosts): the fluid-fluid pass needs no 1/m_j gather.
    // Decided per rank; the two evaluators give the same values, so ranks may differ.
    const bool one_mass = std::all_of(fluid_.m.begin(), fluid_.m.end(), [&](double m) { return m == fluid_.m[0]; });
    fluid_one_inv_mass_ = one_mass && !fluid_inv_mass_.empty() ? fluid_inv_mass_[0] : 0.0;
  }

  x_at_build_.assign(fluid_.x.begin(), fluid_.x.begin() + static_cast<std::ptrdiff_t>(fluid_.n_owned()));
  y_at_build_.assign(fluid_.y.begin(), fluid_.y.begin() + static_cast<std::ptrdiff_t>(fluid_.n_owned()));
  z_at_build_.assign(fluid_.z.begin(), fluid_.z.begin() + static_cast<std::ptrdiff_t>(fluid_.n_owned()));
  ++rebuilds_;

  const auto t0 = Clock::now();
  n_fluid_total_ = comm_->sum(static_cast<std::int64_t>(fluid_.n_owned()));
  if (ranks > 1) {
    const double work = measure_work();
    const double busiest = comm_->max(work), total = comm_->sum(work);
    imbalance_ = total > 0.0 ? busiest / (total / ranks) : 1.0;
  }
  if (rebalanced) {
    imbalance_after_balance_ = imbalance_;
    ++rebalances_;
  }
  t_comm += seconds_since(t0);
  times_.communication += t_comm;
  times_.neighbors += seconds_since(t_start) - t_comm;
}

bool Engine::remove_outflow() {
  const auto& d = case_.domain;
  const std::size_t nf = fluid_.n_owned();
  const std::vector<double>* coord[3] = {&fluid_.x, &fluid_.y, &fluid_.z};
  std::vector<char> leaving(nf, 0);
  std::vector<double> here(12, 0.0);   // per face: particles, then mass
  for (std::size_t i = 0; i < nf; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double c = (*coord[a])[i];
      const int face = d.outflow_lower[a] && c < d.lower[a] ? 2 * a : d.outflow_upper[a] && c >= d.upper[a] ? 2 * a + 1 : -1;
      if (face < 0) continue;
      leaving[i] = 1;
      here[face] += 1.0;
      here[6 + face] += fluid_.m[i];
      break;   // a particle beyond two faces (a corner) is counted at the first
    }
  }
  comm_->sum_in_place(here);
  if (here[0] + here[1] + here[2] + here[3] + here[4] + here[5] == 0.0) return false;
  fluid_.remove_if(leaving);
  for (int f = 0; f < 6; ++f) {
    outflow_.particles[f] += static_cast<std::int64_t>(here[f]);
    outflow_.mass[f] += here[6 + f];
  }
  return true;
}

double Engine::measure_work() {
  // The work of a fluid particle is the pairs it is in: fluid-fluid (both members of an owned
  // pair count it), fluid-wall, and the pair-force lists. Walls are listed from the fluid side
  // and computed by the rank of the fluid near them, so a wall within reach of fluid adds to
  // that fluid's work and an idle wall (in no list) adds nothing.
  const std::size_t nf = fluid_.n_owned();
  work_weight_.assign(nf, 1.0);
  for (const NeighborList* l : {&ff_list_, &ff_pf_list_, &fw_list_, &fw_pf_list_}) {
    const bool same_store = l == &ff_list_ || l == &ff_pf_list_;
    for (std::size_t i = 0; i < std::min(nf, l->n_sources()); ++i) {
      work_weight_[i] += l->offset[i + 1] - l->offset[i];
      if (same_store)
        for (std::uint32_t k = l->offset[i]; k < l->offset[i + 1]; ++k)
          if (l->index[k] < nf) work_weight_[l->index[k]] += 1.0;
    }
  }
  double work = 0.0;
  for (double w : work_weight_) work += w;
  return work;
}

void Engine::rebalance() {
  // This rank's fluid, weighted by its work at the last rebuild (1 each before any lists); the
  // cut is collective.
  std::vector<double> xyz, weight;
  const std::size_t nf = fluid_.n_owned();
  xyz.reserve(3 * nf);
  weight.reserve(nf);
  for (std::size_t i = 0; i < nf; ++i) {
    xyz.insert(xyz.end(), {fluid_.x[i], fluid_.y[i], fluid_.z[i]});
    weight.push_back(work_weight_.size() == nf ? work_weight_[i] : 1.0);
  }
  *partition_ = RcbPartition(xyz, weight, comm_->size(), domain_box(case_.domain), *comm_);
  force_rebalance_ = false;
}

void Engine::forward_kinematics() {
  ScopedTimer timer(times_.communication);
  halo_.forward_kinematics(fluid_, *comm_);
}

void Engine::compute_density() {
  {
  ScopedTimer timer(times_.density);
  const int threads = omp_get_max_threads();
  const std::size_t nf = fluid_.n_owned(), na = active_.n_owned();
  const bool walls_in = case_.physics.walls_in_density;
  for (std::size_t i = 0; i < nf; ++i) fluid_.rho[i] = fluid_.m[i] * kernel_.w_at_zero();
  for (std::size_t k = 0; k < active_.size(); ++k) active_.rho[k] = active_base_density_[k];

  DensitySummation ff{kernel_, fluid_.m.data(), fluid_.m.data()};
  acc_rho_fluid_.reset(nf, threads);
  pair_pass<1>(ff_list_, nf, {fluid_.x.data(), fluid_.y.data(), fluid_.z.data()},
               {fluid_.x.data(), fluid_.y.data(), fluid_.z.data()}, kernel_.h, ff, nf, nf,
               acc_rho_fluid_, acc_rho_fluid_);
  if (walls_in && fw_list_.pairs() > 0) {
    DensitySummation fw{kernel_, fluid_.m.data(), active_.m.data()};
    acc_rho_wall_.reset(na, threads);
    pair_pass<1>(fw_list_, fluid_.size(), {fluid_.x.data(), fluid_.y.data(), fluid_.z.data()},
                 {active_.x.data(), active_.y.data(), active_.z.data()}, kernel_.h, fw, nf, na,
                 acc_rho_fluid_, acc_rho_wall_);
    double* wall_out[1] = {active_.rho.data()};
    acc_rho_wall_.reduce_into(wall_out, na);
  }
  double* fluid_out[1] = {fluid_.rho.data()};
  acc_rho_fluid_.reduce_into(fluid_out, nf);
  for (std::size_t i = 0; i < nf; ++i) fluid_.p[i] = eos_fluid_.pressure(fluid_.rho[i]);
  for (std::size_t k = 0; k < na; ++k) active_.p[k] = eos_wall_.pressure(active_.rho[k]);
  fluid_.update_force_factors();
  active_.update_force_factors();
  active_.forward_density_pressure();
  }
  ScopedTimer comm_timer(times_.communication);
  halo_.forward_density_pressure(fluid_, *comm_);
}

namespace {

struct ViscosityParams {
  double mu, eta2, beta_max;
};

template <bool kP, bool kV, bool kNoSlip>
void force_pass(const NeighborList& list, std::size_t n_sources, const ParticleStore& a,
                const ParticleStore& b, const WendlandC2& kernel, ViscosityParams vp,
                std::size_t j_owned, PairAccumulator<3>& acc_i, PairAccumulator<3>& acc_j) {
  PressureViscosity<kP, kV, kNoSlip> eval{
      kernel,
      {a.vex.data(), a.vey.data(), a.vez.data(), a.inv_rho.data(), a.p_over_rho2.data(), a.m.data()},
      {b.vex.data(), b.vey.data(), b.vez.data(), b.inv_rho.data(), b.p_over_rho2.data(), b.m.data(), b.nx.data(), b.ny.data(),
       b.nz.data(), b.depth.data()},
      vp.mu, vp.mu, vp.eta2, vp.beta_max};
  pair_pass<3>(list, n_sources, {a.x.data(), a.y.data(), a.z.data()}, {b.x.data(), b.y.data(), b.z.data()},
               kernel.h, eval, n_sources, j_owned, acc_i, acc_j);
}

template <bool kNoSlip>
void force_dispatch(bool pressure, bool viscosity, const NeighborList& list, std::size_t n_sources,
                    const ParticleStore& a, const ParticleStore& b, const WendlandC2& kernel,
                    ViscosityParams vp, std::size_t j_owned, PairAccumulator<3>& acc_i,
                    PairAccumulator<3>& acc_j) {
  // A term a scene does not use is not compiled into its loop.
  if (pressure && viscosity)
    force_pass<true, true, kNoSlip>(list, n_sources, a, b, kernel, vp, j_owned, acc_i, acc_j);
  else if (pressure)
    force_pass<true, false, false>(list, n_sources, a, b, kernel, vp, j_owned, acc_i, acc_j);
  else if (viscosity)
    force_pass<false, true, kNoSlip>(list, n_sources, a, b, kernel, vp, j_owned, acc_i, acc_j);
}

}  // namespace

template <class Fn>
void Engine::with_cohesion_evaluator(Fn&& fn) const {
  for_pair_force(pf_profile_, case_.physics.s_ff, fluid_inv_mass_.data(), fluid_inv_mass_.data(), std::forward<Fn>(fn),
                 fluid_one_inv_mass_);
}

void Engine::compute_forces() {
  auto t_forces = Clock::now();
  const int threads = omp_get_max_threads();
  const std::size_t nf = fluid_.n_owned();
  const auto& ph = case_.physics;
  const bool viscous = ph.mu > 0.0;
  const double eta2 = ph.eta2_over_h2 * kernel_.h2;
  acc_force_fluid_.reset(nf, threads);
  acc_force_wall_.reset(0, threads);
  const ViscosityParams vp{ph.mu, eta2, ph.wall_beta_max};
  force_dispatch<false>(true, viscous, ff_list_, nf, fluid_, fluid_, kernel_, vp, nf,
                 acc_force_fluid_, acc_force_fluid_);
  if (fw_list_.pairs() > 0)
    force_dispatch<true>(ph.walls_in_density, viscous, fw_list_, nf, fluid_, active_, kernel_, vp, 0,
                   acc_force_fluid_, acc_force_wall_);
  times_.forces += seconds_since(t_forces);
  if (cohesion_) {
    ScopedTimer cohesion_timer(times_.cohesion);
    const double range = pf_profile_.range();
    const PairPositions fp{fluid_.x.data(), fluid_.y.data(), fluid_.z.data()};
    if (ph.s_ff > 0.0 && ff_pf_list_.pairs() > 0)
      with_cohesion_evaluator([&](const auto& ff) {
        pair_pass<3>(ff_pf_list_, nf, fp, fp, range, ff, nf, nf, acc_force_fluid_, acc_force_fluid_);
      });
    if (ph.s_sf > 0.0 && fw_pf_list_.pairs() > 0)
      for_pair_force(pf_profile_, ph.s_sf, fluid_inv_mass_.data(), active_inv_mass_.data(), [&](const auto& sf) {
        pair_pass<3>(fw_pf_list_, nf, fp, {active_.x.data(), active_.y.data(), active_.z.data()}, range, sf, nf, 0,
                     acc_force_fluid_, acc_force_wall_);
      });
  }
  ScopedTimer timer(times_.forces);
  for (std::size_t i = 0; i < nf; ++i) {
    fluid_.ax[i] = ph.body_force[0];
    fluid_.ay[i] = ph.body_force[1];
    fluid_.az[i] = ph.body_force[2];
  }
  double* out[3] = {fluid_.ax.data(), fluid_.ay.data(), fluid_.az.data()};
  acc_force_fluid_.reduce_into(out, nf);
}

Engine::Virial Engine::virial() const {
  // The force on i from j is m_i times the evaluator's out_i, so the virial uses the same
  // formulas as the time step. An owned-ghost pair is listed from both owned sides: weight 1/2.
  Virial v;
  const std::size_t nf = fluid_.n_owned();
  auto tally = [&](const NeighborList& list, double cutoff, const auto& eval, std::array<double, 3>& out) {
    for_each_listed_pair(list, fluid_, fluid_, cutoff,
                         [&](std::size_t i, std::uint32_t j, double rx, double ry, double rz, double r2) {
      double oi[3], oj[3];
      eval(static_cast<std::uint32_t>(i), j, rx, ry, rz, std::sqrt(r2), oi, oj);
      const double w = (j < nf ? 1.0 : 0.5) * fluid_.m[i];
      out[0] += w * rx * oi[0];
      out[1] += w * ry * oi[1];
      out[2] += w * rz * oi[2];
    });
  };
  tally(ff_list_, kernel_.h, pressure_evaluator(), v.pressure);
  if (cohesion_ && case_.physics.s_ff > 0.0)
    with_cohesion_evaluator([&](const auto& ev) { tally(ff_pf_list_, pf_profile_.range(), ev, v.pair); });
  for (int c = 0; c < 3; ++c) {
    v.pressure[c] = comm_->sum(v.pressure[c]);
    v.pair[c] = comm_->sum(v.pair[c]);
  }
  return v;
}

template <class Eval>
std::vector<double> Engine::per_particle_virial(const NeighborList& list, double cutoff, const Eval& eval) const {
  // Each owned particle's share of the diagonal of sum r_ij F_ij: half of every pair it is in. A
  // pair with a ghost is listed from both owned sides, so each side adds its half once.
  const std::size_t nf = fluid_.n_owned();
  std::vector<double> w(3 * nf, 0.0);
  for_each_listed_pair(list, fluid_, fluid_, cutoff,
                       [&](std::size_t i, std::uint32_t j, double rx, double ry, double rz, double r2) {
    double oi[3], oj[3];
    eval(static_cast<std::uint32_t>(i), j, rx, ry, rz, std::sqrt(r2), oi, oj);
    const double half = 0.5 * fluid_.m[i];   // (1/2) r_a F_a with F = m_i out_i
    const double d[3] = {half * rx * oi[0], half * ry * oi[1], half * rz * oi[2]};
    for (int c = 0; c < 3; ++c) {
      w[3 * i + c] += d[c];
      if (j < nf) w[3 * j + c] += d[c];
    }
  });
  return w;
}

std::vector<double> Engine::pair_virial_per_particle() const {
  if (!cohesion_ || case_.physics.s_ff <= 0.0) return std::vector<double>(3 * fluid_.n_owned(), 0.0);
  std::vector<double> w;
  with_cohesion_evaluator([&](const auto& ev) { w = per_particle_virial(ff_pf_list_, pf_profile_.range(), ev); });
  return w;
}

std::vector<double> Engine::pressure_virial_per_particle() const {
  return per_particle_virial(ff_list_, kernel_.h, pressure_evaluator());
}

PressureViscosity<true, false> Engine::pressure_evaluator() const {
  return {kernel_,
          {fluid_.vex.data(), fluid_.vey.data(), fluid_.vez.data(), fluid_.inv_rho.data(), fluid_.p_over_rho2.data(),
           fluid_.m.data()},
          {fluid_.vex.data(), fluid_.vey.data(), fluid_.vez.data(), fluid_.inv_rho.data(), fluid_.p_over_rho2.data(),
           fluid_.m.data()}};
}


std::array<double, 2> Engine::pair_force_estimates() const {
  // sigma_pair = -(pi/8) n^2 s int_0^R r^4 F(r) dr,  P = (2 pi/3) n^2 s int_0^R r^3 F(r) dr.
  if (!cohesion_) return {0.0, 0.0};
  const double pi = 3.14159265358979323846, dx = case_.physics.dx;
  const double n = 1.0 / (dx * dx * dx), range = pf_profile_.range();
  const int steps = 20000;
  double i4 = 0.0, i3 = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double r = (k + 0.5) * range / steps;
    const double f = pf_profile_.value(r);
    i4 += r * r * r * r * f;
    i3 += r * r * r * f;
  }
  i4 *= range / steps;
  i3 *= range / steps;
  const double s = case_.physics.s_ff;
  return {-(pi / 8.0) * n * n * s * i4, (2.0 * pi / 3.0) * n * n * s * i3};
}

Engine::Compressibility Engine::compressibility() const {
  const auto& ph = case_.physics;
  const double inf = std::numeric_limits<double>::infinity();
  double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf}, v2 = 0.0;
  for (std::size_t i = 0; i < fluid_.n_owned(); ++i) {
    const double p[3] = {fluid_.x[i], fluid_.y[i], fluid_.z[i]};
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]), hi[a] = std::max(hi[a], p[a]);
    v2 = std::max(v2, fluid_.vx[i] * fluid_.vx[i] + fluid_.vy[i] * fluid_.vy[i] + fluid_.vz[i] * fluid_.vz[i]);
  }
  Compressibility c;
  double extent[3];
  const auto& d = case_.domain;
  for (int a = 0; a < 3; ++a) {
    double top = comm_->max(hi[a]), bottom = -comm_->max(-lo[a]);                        // global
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
  v2 = comm_->max(v2);
  if (!(extent[0] >= 0.0) || ph.c0 <= 0.0) return c;                                 // no fluid anywhere
  // A lattice body of n layers spans (n - 1) spacings between centres and n spacings of fluid.
  for (double& e : extent) e += ph.dx;
  const double c2 = ph.c0 * ph.c0;
  const auto& g = ph.body_force;
  const double gnorm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  // The box's extent along the unit body force: exact for an axis-aligned force.
  c.height = gnorm > 0 ? (std::abs(g[0]) * extent[0] + std::abs(g[1]) * extent[1] + std::abs(g[2]) * extent[2]) / gnorm
                       : 0.0;
  c.radius = 0.5 * std::max(extent[0], std::max(extent[1], extent[2]));
  c.sigma = ph.surface_tension_hint > 0 ? ph.surface_tension_hint
                                        : (cohesion_ ? std::max(pair_force_estimates()[0], 0.0) : 0.0);
  c.kinetic = v2 / c2;
  c.hydrostatic = gnorm * c.height / c2;
  c.capillary = c.radius > 0 ? 2.0 * c.sigma / (ph.rho0 * c.radius) / c2 : 0.0;
  return c;
}

std::array<double, 4> Engine::dt_limits() const {
  // physics.md section 5, with h_M = h/2 (the smoothing length of this compact-support kernel).
  const auto& ph = case_.physics;
  const double h_m = 0.5 * kernel_.h;
  double v2 = 0.0, a2 = 0.0;
  for (std::size_t i = 0; i < fluid_.n_owned(); ++i) {
    v2 = std::max(v2, fluid_.vx[i] * fluid_.vx[i] + fluid_.vy[i] * fluid_.vy[i] + fluid_.vz[i] * fluid_.vz[i]);
    a2 = std::max(a2, fluid_.ax[i] * fluid_.ax[i] + fluid_.ay[i] * fluid_.ay[i] + fluid_.az[i] * fluid_.az[i]);
  }
  const double vmax = std::sqrt(comm_->max(v2)), amax = std::sqrt(comm_->max(a2));
  const double inf = std::numeric_limits<double>::infinity();
  const double nu = ph.mu / ph.rho0;
  return {case_.time.cfl * h_m / (ph.c0 + vmax),
          nu > 0 ? case_.time.viscous_factor * h_m * h_m / nu : inf,
          amax > 0 ? 0.25 * std::sqrt(h_m / amax) : inf,
          ph.surface_tension_hint > 0
              ? std::sqrt(ph.rho0 * ph.dx * ph.dx * ph.dx / (2.0 * 3.14159265358979323846 * ph.surface_tension_hint))
              : inf};
}

double Engine::choose_dt() {
  static const char* names[4] = {"acoustic", "viscous", "force", "capillary"};
  if (case_.time.dt) {
    dt_ = *case_.time.dt;
    dt_limit_ = "fixed";
  } else {
    auto lim = dt_limits();
    int best = static_cast<int>(std::min_element(lim.begin(), lim.end()) - lim.begin());
    dt_ = lim[best];
    dt_limit_ = names[best];
    if (case_.time.dt_max && *case_.time.dt_max < dt_) {
      dt_ = *case_.time.dt_max;
      dt_limit_ = "dt_max";
    }
  }
  if (run_t_end_ >= 0 && time_ + dt_ > run_t_end_) {
    dt_ = run_t_end_ - time_;
    dt_limit_ = "end";
  }
  if (!(dt_ >= case_.time.dt_min) && dt_limit_ != "end") {
    GuardReport r{"dt-floor", comm_->rank(), step_, time_, 0, "dt", dt_,
                  "time step below time.dt_min = " + fmt("%.3e", case_.time.dt_min) + " (limited by " + dt_limit_ + ")"};
    throw SimulationError(r);
  }
  return dt_;
}

void Engine::check_collapse() {
  // A warning by default, not a stop: transient close passes (a weakly compressible fluid stirred hard)
  // reach the same fraction as the pairing of a pair force against a stiff EOS (measured: 4 % of
  // a randomly stirred box at c0 = 1 m/s, 1 % of a drop at c0 = 4 m/s), so the distance alone
  // cannot tell them apart. The fraction is kept (collapsed_fraction()) for analyses.
  const double limit = case_.neighbors.collapse_distance_over_dx * case_.physics.dx;
  if (!(limit > 0.0)) return;
  const std::size_t nf = fluid_.n_owned();
  std::vector<char> close(nf, 0);
  for_each_listed_pair(ff_list_, fluid_, fluid_, limit, [&](std::size_t i, std::uint32_t j, double, double, double, double) {
    close[i] = 1;
    if (j < nf) close[j] = 1;
  });
  std::int64_t collapsed = 0;
  std::size_t first = static_cast<std::size_t>(-1);
  for (std::size_t i = 0; i < nf; ++i) {
    collapsed += close[i];
    if (close[i] && first == static_cast<std::size_t>(-1)) first = i;
  }
  const std::int64_t total = comm_->sum(collapsed);
  collapsed_fraction_ = n_fluid_total_ > 0 ? static_cast<double>(total) / static_cast<double>(n_fluid_total_) : 0.0;
  const auto& nb = case_.neighbors;
  act_on_watch(
      collapse_watch_, collapsed_fraction_ > nb.collapse_fraction, nb.collapse_persist_steps, nb.collapse_stop, first,
      [&](std::int64_t held) {
        return GuardReport{"collapse", comm_->rank(), step_, time_, fluid_.id[first], "collapsed_fraction", collapsed_fraction_,
                           fmt("%.2f", 100.0 * collapsed_fraction_) + " % of the fluid has a neighbour closer than " +
                               fmt("%.3g", nb.collapse_distance_over_dx) + " dx (limit " +
                               fmt("%.3g", 100.0 * nb.collapse_fraction) + " %) and has for " + std::to_string(held) +
                               " steps: the particle arrangement collapsed (pairing: the pair force against a stiff "
                               "EOS; lower c0 or the pair-force strength)"};
      },
      [&](std::int64_t held) {
        return fmt("%.2f", 100.0 * collapsed_fraction_) + " % of the fluid has had a neighbour closer than " +
               fmt("%.3g", nb.collapse_distance_over_dx) + " dx for " + std::to_string(held) +
               " steps (pairing? a pair force against a stiff EOS collapses the arrangement: lower c0 or the "
               "pair-force strength; fracsph validate stability)";
      });
}

void Engine::act_on_watch(Watch& w, bool over_now, std::int64_t persist, bool stop, std::size_t index,
                          const std::function<GuardReport(std::int64_t)>& make_report,
                          const std::function<std::string(std::int64_t)>& warning) {
  // over_now is a global verdict (every rank computed it from reduced sums), so every rank
  // takes the same branch and stop_if_any's collective is reached by all.
  if (!over_now) w.since_step = -1;
  else if (w.since_step < 0) w.since_step = step_;
  if (!over_now || step_ - w.since_step < persist) return;
  const std::int64_t held = step_ - w.since_step;
  if (stop) {
    // The lowest rank that names a particle reports it.
    std::unique_ptr<GuardReport> report;
    if (index != static_cast<std::size_t>(-1)) report = std::make_unique<GuardReport>(make_report(held));
    stop_if_any(report.get(), index);
  }
  if (!w.warned) {
    w.warned = true;
    if (!quiet_ && comm_->rank() == 0)
      std::fprintf(stderr, "fracsph: warning at step %lld: %s\n", static_cast<long long>(step_), warning(held).c_str());
  }
}

void Engine::check_agitation() {
  // A drop at rest carries spurious currents of ~1e-2 of the capillary speed of its radius
  // (fracsph validate static-drop), and a flow moves its neighbourhoods together; a boiling
  // arrangement has particles moving against their neighbours at a fair fraction of the capillary
  // speed of one spacing (measured: a drop at rest at c0 = 20 m/s, h = 2.4 dx, RMS 0.13 m/s against
  // u_c ~ 0.4 m/s, for thousands of steps). Shepard mean over the kernel, self included:
  // v~_i = sum_j V_j W_ij v_j / sum_j V_j W_ij, V_j = m_j / rho_j.
  const auto& nb = case_.neighbors;
  // No fluid-fluid pair force (s_ff = 0: adhesion only) leaves no speed scale: nothing to watch.
  if (!cohesion_ || !(nb.agitation_limit > 0.0) || !(agitation_speed_scale_ > 0.0)) return;
  const std::size_t nf = fluid_.n_owned();
  std::vector<double> sw(nf), sx(nf), sy(nf), sz(nf);
  const double w0 = kernel_.w_at_zero();
  for (std::size_t i = 0; i < nf; ++i) {
    const double v = w0 * fluid_.m[i] / fluid_.rho[i];
    sw[i] = v;
    sx[i] = v * fluid_.vx[i];
    sy[i] = v * fluid_.vy[i];
    sz[i] = v * fluid_.vz[i];
  }
  for_each_listed_pair(ff_list_, fluid_, fluid_, kernel_.h, [&](std::size_t i, std::uint32_t j, double, double, double, double r2) {
    const double w = kernel_.w(std::sqrt(r2));
    const double wj = w * fluid_.m[j] / fluid_.rho[j];
    sw[i] += wj;
    sx[i] += wj * fluid_.vx[j];
    sy[i] += wj * fluid_.vy[j];
    sz[i] += wj * fluid_.vz[j];
    if (j < nf) {   // an owned pair is listed once; a ghost's own rank (or image) lists its side
      const double wi = w * fluid_.m[i] / fluid_.rho[i];
      sw[j] += wi;
      sx[j] += wi * fluid_.vx[i];
      sy[j] += wi * fluid_.vy[i];
      sz[j] += wi * fluid_.vz[i];
    }
  });
  double num = 0.0, den = 0.0, worst = -1.0;
  std::size_t worst_i = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const double ux = fluid_.vx[i] - sx[i] / sw[i], uy = fluid_.vy[i] - sy[i] / sw[i], uz = fluid_.vz[i] - sz[i] / sw[i];
    const double u2 = ux * ux + uy * uy + uz * uz;
    num += fluid_.m[i] * u2;
    den += fluid_.m[i];
    if (u2 > worst) {
      worst = u2;
      worst_i = i;
    }
  }
  num = comm_->sum(num);
  den = comm_->sum(den);
  const double u_c = agitation_speed_scale_;
  const double now = den > 0.0 ? std::sqrt(num / den) / u_c : 0.0;
  // An exponential mean over ~200 steps: a boiling drop's u'/u_c wanders by +-0.05 about 0.30
  // from check to check, and a raw limit would restart its persistence count at every dip.
  agitation_ = agitation_ < 0.0 ? now : agitation_ + 0.05 * (now - agitation_);
  // Each rank with fluid names its most agitated particle; the lowest reports.
  act_on_watch(
      agitation_watch_, agitation_ > nb.agitation_limit, nb.agitation_persist_steps, nb.agitation_stop,
      nf > 0 ? worst_i : static_cast<std::size_t>(-1),
      [&](std::int64_t held) {
        return GuardReport{"agitation", comm_->rank(), step_, time_, fluid_.id[worst_i], "velocity_fluctuation",
                           std::sqrt(worst),
                           "the fluid's RMS velocity relative to its neighbours is " + fmt("%.3g", agitation_) +
                               " of the capillary speed of one spacing (" + fmt("%.3g", u_c) + " m/s; limit " +
                               fmt("%.3g", nb.agitation_limit) + ") and has been for " + std::to_string(held) +
                               " steps: the particle arrangement boils (a stiff EOS against the pair force; lower c0 or "
                               "the pair-force strength, or lengthen the kernel)"};
      },
      [&](std::int64_t held) {
        return "the fluid's RMS velocity relative to its neighbours has been " + fmt("%.3g", agitation_) +
               " of the capillary speed of one spacing (limit " + fmt("%.3g", nb.agitation_limit) + ") for " +
               std::to_string(held) +
               " steps (a boiling arrangement? a stiff EOS against the pair force: lower c0 or the pair-force "
               "strength; fracsph validate stability)";
      });
}

void Engine::step() {
  const double dt = choose_dt();
  const std::size_t nf = fluid_.n_owned();
  double max_disp2 = 0.0, max_step2 = 0.0;
  {
    ScopedTimer timer(times_.integration);
    const double half = 0.5 * dt;
    // Drift (physics.md s5): v_est = v + dt a; v += dt/2 a; x += dt v.
#pragma omp parallel for schedule(static) reduction(max : max_disp2, max_step2)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(nf); ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      fluid_.vex[i] = fluid_.vx[i] + dt * fluid_.ax[i];
      fluid_.vey[i] = fluid_.vy[i] + dt * fluid_.ay[i];
      fluid_.vez[i] = fluid_.vz[i] + dt * fluid_.az[i];
      fluid_.vx[i] += half * fluid_.ax[i];
      fluid_.vy[i] += half * fluid_.ay[i];
      fluid_.vz[i] += half * fluid_.az[i];
      fluid_.x[i] += dt * fluid_.vx[i];
      fluid_.y[i] += dt * fluid_.vy[i];
      fluid_.z[i] += dt * fluid_.vz[i];
      max_step2 = std::max(max_step2, dt * dt * (fluid_.vx[i] * fluid_.vx[i] + fluid_.vy[i] * fluid_.vy[i] +
                                                 fluid_.vz[i] * fluid_.vz[i]));
      const double dx = fluid_.x[i] - x_at_build_[i], dy = fluid_.y[i] - y_at_build_[i],
                   dz = fluid_.z[i] - z_at_build_[i];
      max_disp2 = std::max(max_disp2, dx * dx + dy * dy + dz * dz);
    }
  }
  // A particle that jumps half a kernel support in one step has left the regime the model is
  // valid in (the time step is far above its limit): stop rather than continue with garbage.
  const double jump_limit = 0.5 * kernel_.h;
  if (comm_->max(max_step2) > jump_limit * jump_limit) {
    // Every rank is here (the maximum is global); the one holding the particle reports it.
    for (std::size_t i = 0; i < nf; ++i) {
      const double v = std::sqrt(fluid_.vx[i] * fluid_.vx[i] + fluid_.vy[i] * fluid_.vy[i] + fluid_.vz[i] * fluid_.vz[i]);
      if (v * dt > jump_limit) {
        const GuardReport r{"too-fast", comm_->rank(), step_, time_, fluid_.id[i], "velocity", v,
                            "moved " + fmt("%.3g", v * dt / kernel_.h) + " h in one step (limit 0.5 h): dt = " +
                                fmt("%.3e", dt) + " s is too large (" + dt_limit_ + ")"};
        stop_if_any(&r, i);
      }
    }
    stop_if_any(nullptr, 0);
  }
  // NaN displacement compares false: a non-finite position (on any rank) also forces a
  // rebuild, and check_state() then reports it.
  const bool nonfinite = comm_->max(static_cast<std::int64_t>(!std::isfinite(max_disp2))) > 0;
  // Fluid the drift carried beyond an outflow face leaves now; the store is renumbered, so the
  // lists are rebuilt.
  const bool left = case_.domain.has_outflow() && remove_outflow();
  if (nonfinite || left || comm_->max(std::isfinite(max_disp2) ? max_disp2 : 0.0) > 0.25 * skin_ * skin_) {
    check_state();
    rebuild_neighbors();
  } else {
    forward_kinematics();
  }
  apply_bounce_back();
  compute_density();
  compute_forces();
  {
    ScopedTimer timer(times_.integration);
    const double half = 0.5 * dt;
    // The rebuild above may have migrated particles in or out: kick the ones owned now.
    const std::size_t n_now = fluid_.n_owned();
#pragma omp parallel for schedule(static)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n_now); ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      fluid_.vx[i] += half * fluid_.ax[i];
      fluid_.vy[i] += half * fluid_.ay[i];
      fluid_.vz[i] += half * fluid_.az[i];
    }
  }
  time_ += dt;
  ++step_;
  check_state();
  if (step_ % 10 == 0) {
    check_collapse();
    check_agitation();
  }
  maybe_output();
  if (case_.output.checkpoint_every_steps && step_ % *case_.output.checkpoint_every_steps == 0) write_checkpoint();
  progress(false);
}

namespace {
// The signal that asked the run to stop (SIGTERM from a batch system, SIGINT from Ctrl-C), or 0.
// The handler restores the default action, so a second Ctrl-C ends the process at once.
std::atomic<int> g_stop_signal{0};
extern "C" void fracsph_on_stop_signal(int sig) {
  g_stop_signal = sig;
  std::signal(sig, SIG_DFL);
}
}  // namespace

void Engine::validate_walltime(double walltime_s) {
  // The one check of the limit, for both front ends; +infinity is "no limit".
  if (!(walltime_s > 0.0))
    throw CaseError("--walltime", fmt("%g", walltime_s), "> 0 s", "--walltime must be > 0 s");
}

void Engine::stop_on_sigterm_or_walltime(double walltime_s) {
  validate_walltime(walltime_s);
  std::signal(SIGTERM, fracsph_on_stop_signal);
  std::signal(SIGINT, fracsph_on_stop_signal);
  const auto t0 = Clock::now();
  stop_request_ = [this, t0, walltime_s] {
    if (const int sig = g_stop_signal) {
      stop_reason_ = sig == SIGINT ? "SIGINT (Ctrl-C)" : "SIGTERM";
      return true;
    }
    if (std::isfinite(walltime_s) && seconds_since(t0) >= walltime_s) {
      stop_reason_ = "wall-time limit " + fmt("%.6g", walltime_s) + " s reached";
      return true;
    }
    return false;
  };
}

std::string Engine::write_checkpoint() {
  if (case_.output.directory.empty())
    throw CaseError("output.directory", "\"\"", "an output folder",
                    "write_checkpoint needs output.directory: checkpoints go to OUT/checkpoints");
  ScopedTimer timer(times_.output);
  rebuild_neighbors();   // the restart rebuilds from this order: do it here too, so both agree
  // Fluid rows: every rank's particles in rank order (not sorted), so a restart on as many ranks
  // takes each rank's rows back in the order it had them. Walls: every rank holds them all.
  std::vector<std::int64_t> counts;
  const ParticleStore all = gather_owned(fluid_, *comm_, 0, false, &counts);
  std::string path;
  if (comm_->rank() == 0) {
    Checkpoint cp;
    const std::size_t nf = all.n_owned(), nw = walls_.n_owned();
    cp.n_fluid = nf;
    auto& P = cp.particles;
    const std::size_t n = nf + nw;
    P.position.resize(3 * n);
    P.velocity.resize(3 * n);
    P.normal.resize(3 * n);
    P.mass.resize(n);
    P.density.resize(n);
    P.depth.resize(n);
    P.id.resize(n);
    P.kind.resize(n);
    auto put = [&](const ParticleStore& st, std::size_t i, std::size_t row) {
      P.position[3 * row] = st.x[i], P.position[3 * row + 1] = st.y[i], P.position[3 * row + 2] = st.z[i];
      P.velocity[3 * row] = st.vx[i], P.velocity[3 * row + 1] = st.vy[i], P.velocity[3 * row + 2] = st.vz[i];
      P.normal[3 * row] = st.nx[i], P.normal[3 * row + 1] = st.ny[i], P.normal[3 * row + 2] = st.nz[i];
      P.mass[row] = st.m[i];
      P.density[row] = st.rho[i];
      P.depth[row] = st.depth[i];
      P.id[row] = st.id[i];
      P.kind[row] = st.kind[i];
    };
    for (std::size_t i = 0; i < nf; ++i) put(all, i, i);
    for (std::size_t i = 0; i < nw; ++i) put(walls_, i, nf + i);
    cp.velocity_extrapolated.resize(3 * nf);
    cp.acceleration.resize(3 * nf);
    cp.pressure.resize(nf);
    for (std::size_t i = 0; i < nf; ++i) {
      cp.velocity_extrapolated[3 * i] = all.vex[i], cp.velocity_extrapolated[3 * i + 1] = all.vey[i],
      cp.velocity_extrapolated[3 * i + 2] = all.vez[i];
      cp.acceleration[3 * i] = all.ax[i], cp.acceleration[3 * i + 1] = all.ay[i], cp.acceleration[3 * i + 2] = all.az[i];
      cp.pressure[i] = all.p[i];
    }
    RestartState& st = cp.state;
    st.step = step_;
    st.rebuilds = rebuilds_;
    st.bounce_backs = bounce_backs_;
    st.outflow_particles.assign(outflow_.particles.begin(), outflow_.particles.end());
    st.outflow_mass.assign(outflow_.mass.begin(), outflow_.mass.end());
    st.time = time_;
    st.dt = dt_;
    st.dt_limit = dt_limit_;
    st.next_id = next_id_;
    st.next_output_time = next_output_time_;
    st.next_output_step = next_output_step_;
    st.frames_json = writer_ ? writer_->frames_json() : "[]";
    st.ranks = comm_->size();
    st.rank_counts = counts;
    st.partition = partition_->serialize();
    cp.case_json = case_.source.dump();
    char name[64];
    std::snprintf(name, sizeof name, "checkpoint_%012lld.h5", static_cast<long long>(step_));
    const std::string dir = case_.output.directory + "/checkpoints";
    std::filesystem::create_directories(dir);
    path = dir + "/" + name;
    write_checkpoint_file(path, cp);
    prune_checkpoints(dir, static_cast<std::size_t>(case_.output.checkpoint_keep));
  }
  // Every rank returns once the file is complete on disk.
  comm_->broadcast(path, 0);
  return path;
}

void Engine::set_viscosity(double mu) {
  if (!std::isfinite(mu) || mu < 0.0)
    throw CaseError("physics.mu", std::to_string(mu), "[0, inf) Pa s",
                    "set_viscosity: mu = " + std::to_string(mu) + " Pa s must be finite and >= 0");
  case_.physics.mu = mu;
  case_.source["physics"]["mu"] = mu;
}

void Engine::set_fluid_velocity(const double* v, std::size_t n) {
  // Rows are this rank's particles (fluid() order); a bad call on one rank fails on all.
  std::unique_ptr<CaseError> error;
  if (n != fluid_.n_owned())
    error = std::make_unique<CaseError>("velocity", std::to_string(n) + " rows", std::to_string(fluid_.n_owned()) + " rows",
                    "set_fluid_velocity: " + std::to_string(n) + " rows given for " + std::to_string(fluid_.n_owned()) +
                        " fluid particles (on rank " + std::to_string(comm_->rank()) + ")");
  for (std::size_t i = 0; !error && i < 3 * n; ++i)
    if (!std::isfinite(v[i]))
      error = std::make_unique<CaseError>("velocity", std::to_string(v[i]), "finite",
                                          "set_fluid_velocity: row " + std::to_string(i / 3) + " is not finite");
  raise_if_any(error.get());
  for (std::size_t i = 0; i < n; ++i) {
    fluid_.vx[i] = fluid_.vex[i] = v[3 * i];
    fluid_.vy[i] = fluid_.vey[i] = v[3 * i + 1];
    fluid_.vz[i] = fluid_.vez[i] = v[3 * i + 2];
  }
  forward_kinematics();
}

void Engine::wall_proximity(std::vector<double>& ns, std::vector<double>& gx, std::vector<double>& gy,
                            std::vector<double>& gz) {
  const std::size_t nf = fluid_.n_owned();
  const int threads = omp_get_max_threads();
  ns.assign(nf, 0.0);
  gx.assign(nf, 0.0);
  gy.assign(nf, 0.0);
  gz.assign(nf, 0.0);
  if (fw_list_.pairs() == 0) return;
  WallProximity eval{kernel_, active_.m.data(), 1.0 / case_.physics.wall_rho0()};
  acc_proximity_.reset(nf, threads);
  acc_proximity_unused_.reset(0, threads);
  pair_pass<4>(fw_list_, nf, {fluid_.x.data(), fluid_.y.data(), fluid_.z.data()},
               {active_.x.data(), active_.y.data(), active_.z.data()}, kernel_.h, eval, nf, 0, acc_proximity_,
               acc_proximity_unused_);
  double* out[4] = {ns.data(), gx.data(), gy.data(), gz.data()};
  acc_proximity_.reduce_into(out, nf);
}

std::vector<double> Engine::solid_fraction() {
  std::vector<double> ns, gx, gy, gz;
  wall_proximity(ns, gx, gy, gz);
  for (auto& v : ns) v /= lattice_n0_;
  return ns;
}

std::int64_t Engine::apply_bounce_back() {
  const auto& ph = case_.physics;
  if (!ph.bounce_back) return 0;   // (a rank without wall pairs still joins the reductions below)
  ScopedTimer timer(times_.walls);
  std::vector<double> ns, gx, gy, gz;
  wall_proximity(ns, gx, gy, gz);
  const WallProximity proximity{kernel_, active_.m.data(), 1.0 / ph.wall_rho0()};   // the n^s formula
  const std::size_t nf = fluid_.n_owned();
  std::int64_t moved = 0;
  double max_disp2 = 0.0;
  std::unique_ptr<GuardReport> inside;
  std::size_t inside_index = 0;
  for (std::size_t i = 0; i < nf && !inside; ++i) {
    const double phi = ns[i] / lattice_n0_;
    if (!(phi > 0.5)) continue;
    const double g = std::sqrt(gx[i] * gx[i] + gy[i] * gy[i] + gz[i] * gz[i]);
    if (!(g > 0.0)) continue;
    // Outward normal n = -grad c / |grad c|; dd = beta dx (phi_s / 0.5 - 1).
    const double nx = -gx[i] / g, ny = -gy[i] / g, nz = -gz[i] / g;
    const double dd = ph.bounce_back_beta * ph.dx * (phi / 0.5 - 1.0);
    fluid_.x[i] += dd * nx;
    fluid_.y[i] += dd * ny;
    fluid_.z[i] += dd * nz;
    // No velocity into the wall: drop the inward normal component (of v and of v_est).
    auto drop_inward = [&](double& ux, double& uy, double& uz) {
      const double un = ux * nx + uy * ny + uz * nz;
      if (un < 0.0) { ux -= un * nx; uy -= un * ny; uz -= un * nz; }
    };
    if (!ph.bounce_back_keep_velocity) {
      drop_inward(fluid_.vx[i], fluid_.vy[i], fluid_.vz[i]);
      drop_inward(fluid_.vex[i], fluid_.vey[i], fluid_.vez[i]);
    }
    const double dx = fluid_.x[i] - x_at_build_[i], dy = fluid_.y[i] - y_at_build_[i], dz = fluid_.z[i] - z_at_build_[i];
    max_disp2 = std::max(max_disp2, dx * dx + dy * dy + dz * dz);
    ++moved;
    // Still deeper than 0.5 dx behind the wall surface after the move: the bounce-back could not
    // get it out (an impact far faster than the time step allows). Stop instead of going on with
    // fluid inside the wall.
    double ns_after = 0.0;
    for (std::uint32_t k = fw_list_.offset[i]; k < fw_list_.offset[i + 1]; ++k) {
      const std::uint32_t j = fw_list_.index[k];
      const double rx = fluid_.x[i] - active_.x[j], ry = fluid_.y[i] - active_.y[j], rz = fluid_.z[i] - active_.z[j];
      const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
      double out_i[4], out_j[4];
      if (r < kernel_.h) {
        proximity(static_cast<std::uint32_t>(i), j, rx, ry, rz, r, out_i, out_j);
        ns_after += out_i[0];
      }
    }
    const double phi_after = ns_after / lattice_n0_;
    if (phi_after > phi_inside_) {
      inside = std::make_unique<GuardReport>(GuardReport{
          "inside-wall", comm_->rank(), step_, time_, fluid_.id[i], "solid_fraction", phi_after,
          "solid fraction " + fmt("%.3f", phi_after) + " after the bounce-back (" + fmt("%.3f", phi) + " before; " +
              fmt("%.3f", phi_inside_) + " is 0.5 dx behind a flat wall surface)"});
      inside_index = i;
    }
  }
  stop_if_any(inside.get(), inside_index);
  const std::int64_t total = comm_->sum(moved);
  bounce_backs_ += total;
  if (total > 0) {
    // A move can exceed what the Verlet skin covers: rebuild then, else refresh the ghosts.
    if (comm_->max(max_disp2) > 0.25 * skin_ * skin_) rebuild_neighbors();
    else forward_kinematics();
  }
  return total;
}

void Engine::stop_if_any(const GuardReport* mine, std::size_t fluid_index) {
  const int who = comm_->first_rank_with(mine != nullptr);
  if (who < 0) return;
  std::string text;
  if (comm_->rank() == who) {
    GuardReport report = *mine;
    if (fluid_index != static_cast<std::size_t>(-1)) write_guard_dump_for(report, fluid_index);
    text = Json{{"kind", report.kind}, {"rank", report.rank}, {"step", report.step}, {"time", report.time},
                {"particle_id", report.particle_id}, {"field", report.field}, {"value", report.value},
                {"detail", report.detail}}
               .dump();
  }
  comm_->broadcast(text, who);
  const Json j = Json::parse(text);
  throw SimulationError(GuardReport{j["kind"], j["rank"], j["step"], j["time"], j["particle_id"], j["field"],
                                    j["value"], j["detail"]});
}

void Engine::write_guard_dump_for(GuardReport& report, std::size_t fluid_index) {
  // Centre: the particle's position, or where it was at the last list build if that is not finite.
  double c[3] = {fluid_.x[fluid_index], fluid_.y[fluid_index], fluid_.z[fluid_index]};
  if (!(std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2])))
    c[0] = x_at_build_[fluid_index], c[1] = y_at_build_[fluid_index], c[2] = z_at_build_[fluid_index];
  const double reach2 = (kernel_.h + skin_) * (kernel_.h + skin_);
  auto near = [&](const ParticleStore& s, std::vector<std::size_t>& rows) {
    for (std::size_t k = 0; k < s.size(); ++k) {
      const double dx = s.x[k] - c[0], dy = s.y[k] - c[1], dz = s.z[k] - c[2];
      if (dx * dx + dy * dy + dz * dz <= reach2 || (&s == &fluid_ && k == fluid_index)) rows.push_back(k);
    }
  };
  std::vector<std::size_t> fluid_rows, wall_rows;
  near(fluid_, fluid_rows);
  near(active_, wall_rows);
  const auto& o = case_.output;
  const std::string dir = !o.dump_directory.empty() ? o.dump_directory : !o.directory.empty() ? o.directory : std::string(".");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string path = dir + "/fracsph-guard-rank" + std::to_string(report.rank) + "-step" + std::to_string(report.step) +
                           "-id" + std::to_string(report.particle_id) + ".h5";
  try {
    write_guard_dump(path, fluid_, fluid_rows, active_, wall_rows, report, case_.source.dump());
    report.detail += std::string(report.detail.empty() ? "" : "; ") + "dump " + path + " (" +
                     std::to_string(fluid_rows.size()) + " fluid, " + std::to_string(wall_rows.size()) + " wall particles)";
  } catch (const std::exception& e) {
    report.detail += std::string(report.detail.empty() ? "" : "; ") + "no dump: " + e.what();
  }
}

void Engine::raise_if_any(const CaseError* error) const {
  const int who = comm_->first_rank_with(error != nullptr);
  if (who < 0) return;
  std::string text;
  if (comm_->rank() == who)
    text = Json{{"key", error->key()}, {"value", error->value()}, {"allowed", error->allowed()}, {"message", error->what()}}.dump();
  comm_->broadcast(text, who);
  const Json j = Json::parse(text);
  throw CaseError(j["key"].get<std::string>(), j["value"].get<std::string>(), j["allowed"].get<std::string>(),
                  j["message"].get<std::string>());
}

bool Engine::stop_requested() {
  if (!stop_request_) return false;   // set on every rank alike by the front end, or on none
  const bool mine = stop_request_();
  const int who = comm_->first_rank_with(mine);
  if (who < 0) return false;
  // Every rank stops at this step and names the same reason (the lowest requesting rank's).
  std::string reason = comm_->rank() == who ? stop_reason_ : std::string();
  comm_->broadcast(reason, who);
  stop_reason_ = reason;
  return true;
}

void Engine::open_writer() {
  has_output_ = !case_.output.directory.empty();
  if (!has_output_) return;
  std::unique_ptr<CaseError> error;
  if (comm_->rank() == 0) {
    try {
      writer_ = std::make_unique<FrameWriter>(case_);
    } catch (const CaseError& e) {
      error = std::make_unique<CaseError>(e);
    }
  }
  raise_if_any(error.get());
}

ParticleStore Engine::gather_fluid() const { return gather_owned(fluid_, *comm_, 0, true); }

void Engine::check_state() {
  // Stops the run at the first non-finite field or a particle outside a closed domain face
  // (on any rank: the check is collective).
  stop_if_any(first_bad_state().get(), first_bad_index_);
}

std::unique_ptr<GuardReport> Engine::first_bad_state() {
  const std::size_t nf = fluid_.n_owned();
  const auto& d = case_.domain;
  struct FieldRef { const char* name; const std::vector<double>* v; };
  const FieldRef fields[] = {{"position.x", &fluid_.x}, {"position.y", &fluid_.y}, {"position.z", &fluid_.z},
                             {"velocity.x", &fluid_.vx}, {"velocity.y", &fluid_.vy}, {"velocity.z", &fluid_.vz},
                             {"density", &fluid_.rho}, {"pressure", &fluid_.p},
                             {"acceleration.x", &fluid_.ax}, {"acceleration.y", &fluid_.ay}, {"acceleration.z", &fluid_.az}};
  for (const auto& f : fields) {
    const auto& v = *f.v;
    for (std::size_t i = 0; i < nf; ++i) {
      if (!std::isfinite(v[i])) {
        first_bad_index_ = i;
        return std::make_unique<GuardReport>(GuardReport{"nonfinite", comm_->rank(), step_, time_, fluid_.id[i], f.name, v[i], ""});
      }
    }
  }
  const std::vector<double>* coord[3] = {&fluid_.x, &fluid_.y, &fluid_.z};
  static const char* axis_names[3] = {"position.x", "position.y", "position.z"};
  for (int a = 0; a < 3; ++a) {
    if (d.periodic[a]) continue;
    const auto& c = *coord[a];
    // Beyond an outflow face is not an error: the next list rebuild removes the particle. Nor is
    // beyond a mirror plane: the rebuild reflects it back (fold_into_domain), and till then its
    // image inside stands in for it.
    const bool closed_lower = !d.outflow_lower[a] && !d.symmetry_lower[a];
    const bool closed_upper = !d.outflow_upper[a] && !d.symmetry_upper[a];
    for (std::size_t i = 0; i < nf; ++i)
      if ((closed_lower && c[i] < d.lower[a]) || (closed_upper && c[i] >= d.upper[a])) {
        first_bad_index_ = i;
        return std::make_unique<GuardReport>(GuardReport{"left-domain", comm_->rank(), step_, time_, fluid_.id[i],
                                                         axis_names[a], c[i],
                                                         "outside [" + fmt("%.6g", d.lower[a]) + ", " +
                                                             fmt("%.6g", d.upper[a]) + ")"});
      }
  }
  return nullptr;
}

void Engine::warn_if_compressible() const {
  // Kordilla et al. 2016 keep |d rho| / rho <= 0.03. Measured (sessile drops, dx = 0.25 mm,
  // h = 2.4 dx, each c0 calibrated to 0.07 N/m and to 65 deg on the 0.1 mL drop): the 0.005 mL
  // drop, whose estimate here is 3.2 % at c0 = 1.5 m/s, stood 7.3 % below its Young-Laplace
  // height; at c0 = 2.5 (1.2 %), 4.7 % below.
  constexpr double kLimit = 0.03;
  const Compressibility c = compressibility();   // collective: every rank computes it
  if (quiet_ || comm_->rank() != 0 || !(c.worst() > kLimit)) return;
  const char* term = c.worst() == c.capillary ? "surface tension, 2 sigma / (rho0 R)"
                     : c.worst() == c.hydrostatic ? "hydrostatic head, g L" : "flow speed, v^2";
  std::fprintf(stderr,
               "fracsph: warning: c0 = %.3g m/s is soft for this scene: expected |d rho|/rho ~ %.1f %% from the %s "
               "(sigma = %.3g N/m, R = %.3g mm, L = %.3g mm), above the 3 %% of the paper; c0 >= %.3g m/s keeps "
               "it at 3 %% (physics.md s5)\n",
               case_.physics.c0, 100.0 * c.worst(), term, c.sigma, 1e3 * c.radius, 1e3 * c.height,
               case_.physics.c0 * std::sqrt(c.worst() / kLimit));
}

void Engine::check_initial_wall_overlap() {
  // Fluid on the interstitial sites of a wall lattice passes the spacing check (0.87 dx from its
  // nearest wall particles) but sits inside the wall: refuse it by its solid fraction instead.
  std::vector<double> ns, gx, gy, gz;
  wall_proximity(ns, gx, gy, gz);
  std::unique_ptr<CaseError> error;
  for (std::size_t i = 0; i < ns.size() && !error; ++i) {
    const double phi = ns[i] / lattice_n0_;
    if (phi > phi_inside_) {
      std::ostringstream o;
      o.precision(9);
      o << "fluid particle id " << fluid_.id[i] << " at (" << fluid_.x[i] << ", " << fluid_.y[i] << ", " << fluid_.z[i]
        << ") is inside a wall at t = 0: solid fraction " << phi << " > " << phi_inside_
        << " (0.5 dx behind a flat wall surface); particles overlap the wall";
      error = std::make_unique<CaseError>("particles.position", std::to_string(phi),
                                          "solid fraction <= " + std::to_string(phi_inside_), o.str());
    }
  }
  raise_if_any(error.get());
}

void Engine::check_initial_spacing() const {
  // Two particles closer than half a lattice spacing at t = 0 (fluid in a wall, or overlapping
  // blocks) would explode on the first step: refuse the case instead.
  const double limit = 0.5 * case_.physics.dx;
  auto scan = [&](const NeighborList& list, const ParticleStore& b, const char* what) {
    for_each_listed_pair(list, fluid_, b, limit, [&](std::size_t i, std::uint32_t j, double, double, double, double r2) {
      const double r = std::sqrt(r2);
      std::ostringstream o;
      o.precision(9);
      o << "fluid particle id " << fluid_.id[i] << " at (" << fluid_.x[i] << ", " << fluid_.y[i] << ", "
        << fluid_.z[i] << ") is " << r / case_.physics.dx << " dx from " << what << " id " << b.id[j] << " at ("
        << b.x[j] << ", " << b.y[j] << ", " << b.z[j] << "): particles overlap at t = 0 (allowed: spacing >= 0.5 dx)";
      throw CaseError("particles.position", std::to_string(r), ">= 0.5 dx", o.str());
    });
  };
  std::unique_ptr<CaseError> error;
  try {
    scan(ff_list_, fluid_, "fluid particle");
    scan(fw_list_, active_, "wall particle");
  } catch (const CaseError& e) {
    error = std::make_unique<CaseError>(e);
  }
  raise_if_any(error.get());
}

double Engine::mean_neighbours() const {
  const std::size_t nf = fluid_.n_owned();
  std::int64_t count = 0;
  for_each_listed_pair(ff_list_, fluid_, fluid_, kernel_.h,
                       [&](std::size_t, std::uint32_t j, double, double, double, double) { count += j < nf ? 2 : 1; });
  for_each_listed_pair(fw_list_, fluid_, active_, kernel_.h,
                       [&](std::size_t, std::uint32_t, double, double, double, double) { ++count; });
  const std::int64_t pairs = comm_->sum(count), total = comm_->sum(static_cast<std::int64_t>(nf));
  return total > 0 ? static_cast<double>(pairs) / static_cast<double>(total) : 0.0;
}

std::size_t Engine::bytes() const {
  return fluid_.bytes() + walls_.bytes() + active_.bytes() + ff_list_.bytes() + fw_list_.bytes() +
         (x_at_build_.capacity() * 3 + wall_base_density_.capacity() + active_base_density_.capacity()) * sizeof(double);
}

void Engine::write_frame() {
  // One frame for all ranks: gathered on rank 0 and sorted by id, so its layout does not depend
  // on the rank count.
  if (!has_output_) return;
  ScopedTimer timer(times_.output);
  const ParticleStore all = gather_fluid();
  if (writer_) writer_->write_frame(all, time_, step_, dt_, frame_attributes());
}

FrameWriter::Attributes Engine::frame_attributes() const {
  // The digital scale: what has left through the outflow faces by this frame.
  FrameWriter::Attributes a;
  if (!case_.domain.has_outflow()) return a;
  const auto& faces = Outflow::kFaceNames;
  a.emplace_back("outflow_particles", static_cast<double>(outflow_.total_particles()));
  a.emplace_back("outflow_mass_kg", outflow_.total_mass());
  for (int f = 0; f < 6; ++f) {
    const bool open = f % 2 == 0 ? case_.domain.outflow_lower[f / 2] : case_.domain.outflow_upper[f / 2];
    if (open) a.emplace_back(std::string("outflow_mass_kg_") + faces[f], outflow_.mass[f]);
  }
  return a;
}

void Engine::maybe_output() {
  if (!has_output_) return;
  const auto& o = case_.output;
  if (o.every_time && time_ >= next_output_time_ * (1.0 - 1e-12)) {
    write_frame();
    while (next_output_time_ <= time_ * (1.0 + 1e-12)) next_output_time_ += *o.every_time;
  } else if (o.every_steps && step_ >= next_output_step_) {
    write_frame();
    next_output_step_ += *o.every_steps;
  }
}

void Engine::progress(bool force) {
  if (quiet_ || comm_->rank() != 0) return;
  const double since = seconds_since(last_progress_);
  if (!force && since < case_.output.progress_interval_s) return;
  const double elapsed = seconds_since(wall_start_);
  const double steps_done = static_cast<double>(step_ - progress_step0_);
  const double rate = elapsed > 0 ? steps_done * static_cast<double>(n_fluid_total_) / elapsed : 0.0;
  // The ETA is this call's, so the line says where the call ends (a script may make several).
  double eta = -1;
  std::string eta_end;
  if (steps_done > 0 && elapsed > 0) {
    if (run_step_end_ >= 0) {
      eta = (run_step_end_ - step_) * elapsed / steps_done;
      eta_end = fmt("step %.0f", static_cast<double>(run_step_end_));
    } else if (run_t_end_ >= 0 && time_ > 0) {
      eta = (run_t_end_ - time_) / dt_ * elapsed / steps_done;
      eta_end = fmt("t = %.4g s", run_t_end_);
    }
  }
  std::fprintf(stderr, "fracsph: step %lld  t = %.6e s  dt = %.3e s (%s)  fluid = %lld  %.3e particle-steps/s",
               static_cast<long long>(step_), time_, dt_, dt_limit_.c_str(), static_cast<long long>(n_fluid_total_), rate);
  if (case_.domain.has_outflow())
    std::fprintf(stderr, "  outflow = %lld (%.4g kg)", static_cast<long long>(outflow_.total_particles()),
                 outflow_.total_mass());
  if (comm_->size() > 1) std::fprintf(stderr, "  ranks %d, imbalance %.3f", comm_->size(), imbalance_);
  if (eta >= 0) std::fprintf(stderr, "  ETA %.0f s to %s", eta, eta_end.c_str());
  std::fprintf(stderr, "\n");
  last_progress_ = Clock::now();
}

void Engine::run_steps(std::int64_t n) {
  // last_progress_ runs on across calls: a caller that runs in short calls (a callback every
  // few steps) still gets a line per progress interval.
  wall_start_ = Clock::now();
  progress_step0_ = step_;
  run_step_end_ = step_ + n;
  try {
    for (std::int64_t k = 0; k < n; ++k) {
      step();
      if (stop_requested()) { stopped_early_ = true; break; }
    }
  } catch (...) {
    run_step_end_ = -1;
    throw;
  }
  run_step_end_ = -1;
}

void Engine::run_until(double t_end, std::int64_t max_steps) {
  wall_start_ = Clock::now();
  progress_step0_ = step_;
  run_t_end_ = t_end;
  const std::int64_t stop = max_steps >= 0 ? step_ + max_steps : -1;
  try {
    while (time_ < t_end * (1.0 - 1e-14) && (stop < 0 || step_ < stop)) {
      step();
      if (stop_requested()) { stopped_early_ = true; break; }
    }
  } catch (...) {
    run_t_end_ = -1;
    throw;
  }
  run_t_end_ = -1;
}

void Engine::run() {
  // time.steps counts from step 0, so a restarted run stops where the uninterrupted one would.
  if (case_.time.steps) run_steps(std::max<std::int64_t>(0, *case_.time.steps - step_));
  else if (case_.time.t_end) run_until(*case_.time.t_end);
  else
    throw CaseError("time.t_end", "", "time.t_end or time.steps",
                    "the case says neither time.t_end nor time.steps: how long should it run?");
  progress(true);
  finish_output();
}

void Engine::finish_output() {
  if (!has_output_) return;
  const ParticleStore all = gather_fluid();
  if (writer_) writer_->finish(all, time_, step_, dt_, frame_attributes());
}

}  // namespace fracsph
