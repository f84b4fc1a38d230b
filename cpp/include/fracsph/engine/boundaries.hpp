#pragma once
// Boundaries that act on the fluid between the drift and the density pass:
//   BounceBack    fluid that penetrated a wall is moved back out along the colour gradient
//                 (physics.md s4, after Holmes et al. 2011 as used by Kordilla et al. 2016)
//   OutflowFaces  fluid carried beyond an outflow face (domain.outflow_lower / outflow_upper)
//                 leaves the scene; its count and mass are kept per face (the digital scale)
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fracsph/engine/guards.hpp"
#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/sph_passes.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

class BounceBack {
public:
  BounceBack(SimState& s, const InteractionLists& lists, SphPasses& sph, const Guards& guards)
      : s_(s), lists_(lists), sph_(sph), guards_(guards) {}

  struct Result {
    std::int64_t moved = 0;    ///< particles moved, on all ranks
    bool beyond_skin = false;  ///< a move took a particle beyond what the Verlet skin covers
  };
  /// Moves the owned fluid that is inside a wall (solid fraction > 0.5) back out; stops the run
  /// (guard "inside-wall") when one is still 0.5 dx deep after its move. Collective. The caller
  /// refreshes the ghosts, or rebuilds the lists when beyond_skin.
  Result apply();
  /// Moves so far (on all ranks), and the restored count of a restart.
  std::int64_t count() const { return count_; }
  void restore_count(std::int64_t n) { count_ = n; }

private:
  SimState& s_;
  const InteractionLists& lists_;
  SphPasses& sph_;
  const Guards& guards_;
  std::int64_t count_ = 0;
};

/// Fluid that has left through the outflow faces, on all ranks, per face in the order x-, x+,
/// y-, y+, z-, z+: its particle count and mass [kg].
struct OutflowTotals {
  static constexpr const char* kFaceNames[6] = {"x-", "x+", "y-", "y+", "z-", "z+"};
  std::array<std::int64_t, 6> particles{0, 0, 0, 0, 0, 0};
  std::array<double, 6> mass{0, 0, 0, 0, 0, 0};
  double total_mass() const {
    double t = 0;
    for (double m : mass) t += m;
    return t;
  }
  std::int64_t total_particles() const {
    std::int64_t t = 0;
    for (auto n : particles) t += n;
    return t;
  }
};

class OutflowFaces {
public:
  explicit OutflowFaces(SimState& s) : s_(s) {}

  /// Removes the owned fluid beyond the outflow faces and adds it to the totals (summed over
  /// the ranks, in one reduction); whether any left on any rank (the store was renumbered: the
  /// lists must be rebuilt). Collective; for scenes with outflow faces.
  bool remove_beyond();
  const OutflowTotals& totals() const { return totals_; }
  /// A checkpoint's totals (6 entries each; other sizes: a checkpoint from before outflow faces).
  void restore(const std::vector<std::int64_t>& particles, const std::vector<double>& mass);
  /// A frame's outflow attributes (none without outflow faces).
  std::vector<std::pair<std::string, double>> frame_attributes() const;

private:
  SimState& s_;
  OutflowTotals totals_;
};

}  // namespace fracsph
