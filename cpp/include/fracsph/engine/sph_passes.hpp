#pragma once
// The SPH passes of the time step (physics.md s1-s3), each one sweep of the pair-loop driver
// (physics/pair_loop.hpp) over the interaction lists:
//   density    rho_i = m_i W(0) + sum_j m_j W_ij (fluid-fluid; fluid-wall unless walls are out of
//              the sum), then the Tait EOS (walls: no tension)
//   forces     pressure + Morris viscosity (fluid-fluid, fluid-wall with no-slip), then the pair
//              force (cohesion s_ff, adhesion s_sf) over its own lists, + body force
//              and, where physics.contact_line_friction > 0, the contact-line friction
//              (physics/contact_line_friction.hpp): grad c_f over fluid-fluid, grad c_w and
//              the wall's velocity over fluid-wall, then a per-particle force at the line
//   proximity  n^s_i and grad c_i from the wall neighbours (bounce-back, solid fraction)
//   shifting   where physics.particle_shifting > 0, the delta+-SPH position shift
//              (physics/particle_shifting.hpp) over fluid-fluid and fluid-wall, before the drift
// The analyses (virial, per-particle stress) use the same evaluators: one formula per force.
#include <utility>
#include <vector>

#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/state.hpp"
#include "fracsph/physics/pair_force_tartakovsky.hpp"
#include "fracsph/physics/pair_loop.hpp"
#include "fracsph/physics/particle_shifting.hpp"
#include "fracsph/physics/pressure_viscosity.hpp"

namespace fracsph {

class SphPasses {
public:
  SphPasses(SimState& s, const InteractionLists& lists) : s_(s), lists_(lists) {}

  /// Density summation and EOS of the owned fluid and the active walls (the ghost refresh of
  /// rho and P is the decomposition's: Decomposition::forward_density_pressure).
  void density();
  /// Accelerations of the owned fluid: pressure, viscosity, pair force, body force.
  void forces();
  /// Adds the contact-line friction to the owned fluid's accelerations; returns its largest rate
  /// k zeta |t| / rho on this rank [1/s] (0 without walls or friction).
  double contact_line_friction();
  /// Moves the owned fluid by its particle shift for a step of dt (the positions the last force
  /// pass saw, so the ghosts are current).
  void shift_particles(double dt);
  /// n^s (kernel sum over wall neighbours) and grad c of every owned fluid particle.
  void wall_proximity(std::vector<double>& ns, std::vector<double>& gx, std::vector<double>& gy,
                      std::vector<double>& gz);

  /// Calls fn(evaluator) with the force pass's fluid-fluid pressure evaluator, the artificial
  /// stress included where it is on (for the virial: one formula per force).
  template <class Fn>
  void with_pressure_evaluator(Fn&& fn) const {
    const ParticleStore& f = s_.fluid;
    const PairSide side{f.vex.data(), f.vey.data(), f.vez.data(), f.inv_rho.data(), f.p_over_rho2.data(), f.m.data()};
    const double eps = s_.physics().artificial_stress;
    if (eps > 0.0)
      fn(PressureViscosity<true, false, false, true>{s_.kernel, side, side, 0.0, 0.0, 0.0, 3.0, eps, s_.inv_w_spacing});
    else
      fn(PressureViscosity<true, false>{s_.kernel, side, side});
  }
  /// Calls fn(evaluator) with the force pass's fluid-fluid pair-force evaluator.
  template <class Fn>
  void with_cohesion_evaluator(Fn&& fn) const {
    for_pair_force(s_.pf_profile, s_.physics().s_ff, lists_.fluid_inv_mass.data(), lists_.fluid_inv_mass.data(),
                   std::forward<Fn>(fn), lists_.fluid_one_inv_mass);
  }

private:
  SimState& s_;
  const InteractionLists& lists_;
  PairAccumulator<1> acc_rho_fluid_, acc_rho_wall_, acc_rho_unused_;
  PairAccumulator<3> acc_force_fluid_, acc_force_wall_;
  PairAccumulator<4> acc_proximity_, acc_proximity_unused_;
  PairAccumulator<3> acc_colour_;
  PairAccumulator<7> acc_wall_line_, acc_wall_line_unused_;
  PairAccumulator<kShiftingSums> acc_shift_, acc_shift_unused_;
  std::vector<double> shift_sums_[kShiftingSums];  ///< the shift's sums of the owned fluid
  std::vector<double> colour_[3];                  ///< grad c_f of the owned fluid (contact-line friction)
  std::vector<double> wall_line_[7];               ///< n^s, grad c_w, sum W v_wall of the owned fluid
};

}  // namespace fracsph
