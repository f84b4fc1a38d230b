#pragma once
// Inlets: fluid entering the scene (case key "inlets"; the lab's tube and sponge, Kordilla et
// al. 2016 Fig. 1). An operation of the engine, acting after the drift:
//
//   due mass      D(t) = rho0 Q int_start^min(t, stop) f(tau) dtau, f = 1 (steady) or
//                 max(0, 1 + rate_noise g(tau)), g a seeded, piecewise-linear Gaussian noise of
//                 correlation time rate_noise_time;
//   emission      while D - n_emitted m >= m (m = rho0 dx^3, the fluid's particle mass), a particle
//                 enters at a free site: no fluid (area sources: no wall either) closer than
//                 min_spacing_over_dx dx, its periodic and mirror images included. A blocked
//                 source keeps its backlog D - n m and reports it; nothing is lost or made twice;
//   sites         tube: a square lattice of spacing dx across the bore, within d/2 - dx/2 of the
//                 axis (a spacing from the tube's wall surface), tried in a fixed cyclic order,
//                 each moved by an optional seeded in-plane jitter; area: points drawn at random
//                 on the parallelogram center + (u - 1/2) edge1 + (v - 1/2) edge2;
//   velocity      `speed` along `direction`; by default Q over the sites' cross-section (n dx^2
//                 for a tube of n sites), so that emitted layers are one spacing apart;
//   drive         tube: fluid in the bore, from the disc to drive_length ahead of it, moves at
//                 that speed (v = u d, a = 0: plug flow, as a syringe pump pushes it), so the
//                 sites clear at the rate the flow needs whatever hangs at the mouth.
//
// Every decision is global (distances are reduced over ranks, random numbers are counter-based
// functions of the seed), so the same case gives the same particles, with the same ids, on any
// rank and thread count; the state (due mass, emitted count, next site, draws) is checkpointed.
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fracsph/engine/decomposition.hpp"
#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

/// What one inlet has done so far (the same on every rank).
struct InletState {
  double due_mass = 0.0;           ///< D [kg]: the mass the source should have delivered by now
  std::int64_t emitted = 0;        ///< particles that entered
  std::int64_t next_site = 0;      ///< tube: the site tried first at the next emission
  std::int64_t draws = 0;          ///< random positions drawn so far (area) or jitters used (tube)
  std::int64_t blocked_steps = 0;  ///< steps at which a particle was due but no site was free
};

class Inlets {
public:
  Inlets(SimState& s, const InteractionLists& lists, const Decomposition& decomposition)
      : s_(s), lists_(lists), decomposition_(decomposition) {}

  /// Builds the emission sites from the case and checks them against the domain and the walls
  /// (a CaseError naming the inlet's key). After the walls and their images are set up.
  void setup();
  bool empty() const { return params_.empty(); }
  std::size_t size() const { return params_.size(); }

  /// Adds the mass due over the step that ends at `t_new` and lets in what can enter. Whether any
  /// particle entered (on any rank: the lists must be rebuilt). Collective. Uses the lists of the
  /// last build, so call it before anything renumbers the store (outflow).
  bool emit(double t_new);
  /// Sets v = u d and a = 0 for the owned fluid in the tubes' driven bores (after the forces,
  /// before the kick).
  void drive();

  const InletState& state(std::size_t k) const { return state_[k]; }
  const InletParams& params(std::size_t k) const { return params_[k]; }
  /// The mass of one emitted particle [kg] and the emission speed of inlet k [m/s].
  double particle_mass() const { return particle_mass_; }
  double speed(std::size_t k) const { return speed_[k]; }
  std::size_t sites(std::size_t k) const { return sites_[k].size(); }
  /// Mass that entered and mass waiting, over all inlets [kg].
  double injected_mass() const;
  double backlog_mass() const;

  /// The state as flat vectors (checkpoint), and its restoration (sizes must match).
  std::vector<double> serialize() const;
  void restore(const std::vector<double>& v);
  /// A frame's inlet attributes (none without inlets).
  std::vector<std::pair<std::string, double>> frame_attributes() const;

private:
  /// The flow-rate factor f(t) of inlet k (1 without rate noise).
  double rate_factor(std::size_t k, double t) const;
  /// Candidate positions for inlet k when `wanted` particles are due (advances nothing).
  std::vector<std::array<double, 3>> candidates(std::size_t k, std::int64_t wanted) const;
  /// min over the owned fluid (and, with walls, the walls) of the squared distance to p and to
  /// p's periodic and mirror images, up to reach^2 (this rank's particles).
  double nearest2(const std::array<double, 3>& p, double reach, bool walls) const;

  SimState& s_;
  const InteractionLists& lists_;
  const Decomposition& decomposition_;
  std::vector<InletParams> params_;
  std::vector<std::vector<std::array<double, 3>>> sites_;  ///< tube sites, in trial order
  std::vector<std::array<double, 3>> e1_, e2_;             ///< in-plane unit vectors per inlet
  std::vector<double> speed_;
  std::vector<InletState> state_;
  double particle_mass_ = 0.0;
};

}  // namespace fracsph
