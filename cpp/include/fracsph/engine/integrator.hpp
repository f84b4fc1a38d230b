#pragma once
// Time integration: the modified velocity Verlet of Kordilla et al. 2016 (physics.md s5) and the
// choice of its step.
//   drift  v_est = v + dt a;  v += dt/2 a;  x += dt v      (owned fluid; v_est enters viscosity)
//   kick   v += dt/2 a                                    (after the forces at the new positions)
//   dt     the least of the acoustic CFL, viscous, force, capillary, contact-line and core limits (h_M = h/2), or a
//          fixed time.dt, capped by time.dt_max, shortened to land on the run's end
#include <array>
#include <cstdint>

#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

class VelocityVerlet {
public:
  VelocityVerlet(SimState& s, const InteractionLists& lists) : s_(s), lists_(lists) {}

  /// What a drift did, on this rank: the largest squared move of the step and the largest
  /// squared displacement since the last list build (NaN if a position is not finite).
  struct Drift {
    double max_step2 = 0.0, max_displacement2 = 0.0;
  };
  Drift drift(double dt);
  void kick(double dt);

private:
  SimState& s_;
  const InteractionLists& lists_;
};

class TimeStepControl {
public:
  TimeStepControl(SimState& s, const InteractionLists& lists) : s_(s), lists_(lists) {}
  /// The acoustic, viscous, force, capillary, contact-line and short-core limits [s] now.
  /// Collective.
  std::array<double, 6> limits() const;
  /// Sets SimState::dt and dt_limit for the next step; stops the run (guard "dt-floor") below
  /// time.dt_min. Collective.
  double choose();

private:
  /// 0.25 / the largest contact-line friction rate (inf without friction). Collective.
  double contact_line_limit() const;
  /// 0.5 / omega of two particles held in the pair force's short core (inf without one).
  double core_limit() const;
  SimState& s_;
  const InteractionLists& lists_;
};

}  // namespace fracsph
