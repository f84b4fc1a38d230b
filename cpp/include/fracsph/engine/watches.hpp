#pragma once
// Watches: quantities checked every neighbors.watch_every_steps steps that warn once, or stop
// the run (a guard), when they stay over a limit for a number of steps.
//   pairing    the fraction of the fluid with a neighbour closer than collapse_distance_over_dx
//   agitation  u'/u_c, the RMS velocity of fluid relative to the kernel mean of its neighbours
//              over the capillary speed of one spacing (scenes with cohesion)
//   Mach       max |v| / c0 over the fluid: a warning above neighbors.mach_warn, a guard above
//              neighbors.mach_limit
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "fracsph/engine/guards.hpp"
#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

class Watches {
public:
  Watches(SimState& s, const InteractionLists& lists, const Guards& guards) : s_(s), lists_(lists), guards_(guards) {}

  /// u_c = sqrt(sigma_pair / (rho0 dx)), from the pair force's mean-field sigma (0: no watch).
  void set_capillary_speed_scale(double u_c) { agitation_speed_scale_ = u_c; }
  /// The watches due at this step (every neighbors.watch_every_steps). Collective.
  void after_step();
  /// The pairing watch now. Collective.
  void check_collapse();
  /// The agitation watch now (scenes with cohesion). Collective.
  void check_agitation();
  /// The Mach watch and guard now. Collective.
  void check_mach();

  double collapsed_fraction() const { return collapsed_fraction_; }
  /// The exponential mean of u'/u_c; 0 before the first check.
  double agitation() const { return agitation_ > 0.0 ? agitation_ : 0.0; }
  /// max |v| / c0 over the fluid at the latest check, and the largest since this engine started
  /// (a restart continues it: it is in the checkpoint); 0 before the first check.
  double mach() const { return mach_; }
  double max_mach() const { return max_mach_; }
  /// Frame attributes: mach (now, computed for the frame) and max_mach. Collective.
  std::vector<std::pair<std::string, double>> frame_attributes() const;
  /// The watches' state for a checkpoint (the same on every rank: each value is collective), so a
  /// restarted run warns and stops where the uninterrupted one does.
  std::vector<double> serialize() const;
  /// Takes back serialize()'s state; an empty vector (a checkpoint from before the watches were
  /// saved) leaves them fresh.
  void restore(const std::vector<double>& v);

private:
  /// A watch that acts when its quantity stays over a limit: since which step it has been over
  /// (-1: it is not), and whether it has warned.
  struct Watch {
    std::int64_t since_step = -1;
    bool warned = false;
    /// Records this check's verdict: since when the quantity has been over (idempotent within a
    /// step, so a caller may record before act_on_watch does).
    void record(std::int64_t step, bool over_now) {
      if (!over_now)
        since_step = -1;
      else if (since_step < 0)
        since_step = step;
    }
    /// Whether, as recorded, the watch acts at `step`: over for `persist` steps, and a stop or a
    /// warning not yet given (a caller makes a collective description of the state beforehand).
    bool due(std::int64_t step, std::int64_t persist, bool stop) const {
      return since_step >= 0 && step - since_step >= persist && (stop || !warned);
    }
  };
  /// Where the collapsed fluid is: percentages next to a wall, at a free surface (its kernel
  /// number density under 3/4 of a full lattice's) and in the bulk. Collective.
  std::string where_collapsed(const std::vector<char>& close) const;
  /// What the scene's model is (pair force or none, the EOS and its floor) and the knob that
  /// answers pairing in it.
  std::string pairing_cause() const;
  /// The fastest owned fluid particle's squared speed and index (kNoParticle: no fluid).
  double fastest(std::size_t& index) const;
  /// Records this check's verdict in `w`. Once it has been over for `persist` steps: with `stop`,
  /// stops the run with make_report(steps over), made on the ranks that name a fluid particle
  /// `index` (Guards::kNoParticle: none here); else prints warning(steps over) once. Collective.
  void act_on_watch(Watch& w, bool over_now, std::int64_t persist, bool stop, std::size_t index,
                    const std::function<GuardReport(std::int64_t)>& make_report,
                    const std::function<std::string(std::int64_t)>& warning);

  SimState& s_;
  const InteractionLists& lists_;
  const Guards& guards_;
  double collapsed_fraction_ = 0.0;
  Watch collapse_watch_;
  double agitation_ = -1.0;             ///< exponential mean of u'/u_c over ~20 checks; < 0: no check yet
  double agitation_speed_scale_ = 0.0;  ///< u_c
  /// (step, mean) of the agitation checks of the last agitation_persist_steps that may still be
  /// their peak (each larger than every later one): the front is the recent peak a dying ring is
  /// told by.
  std::deque<std::pair<std::int64_t, double>> agitation_window_;
  Watch agitation_watch_;
  double mach_ = 0.0, max_mach_ = 0.0;
  Watch mach_warn_watch_, mach_limit_watch_;
};

}  // namespace fracsph
