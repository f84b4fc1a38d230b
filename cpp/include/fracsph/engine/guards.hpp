#pragma once
// Guards: the collective ways a run stops. A guard that fires on one rank stops every rank
// with the same report (SimulationError, a FRACSPH-ERROR line), after the rank that saw it has
// written a dump of the particle and its neighbourhood; a bad input seen on one rank is the
// same CaseError on every rank.
#include <cstddef>
#include <memory>

#include "fracsph/core/errors.hpp"
#include "fracsph/engine/interaction_lists.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

class Guards {
public:
  static constexpr std::size_t kNoParticle = static_cast<std::size_t>(-1);

  Guards(SimState& s, const InteractionLists& lists) : s_(s), lists_(lists) {}

  /// When some rank has a report (the lowest such rank's wins), that rank writes the guard dump
  /// (owned fluid particle `fluid_index` and everything within h + skin of it; kNoParticle: no
  /// dump) and every rank throws the report, its detail naming the dump file. Collective.
  void stop_if_any(const GuardReport* report, std::size_t fluid_index) const;
  /// Throws `*error` on every rank when some rank has one (the lowest rank's). Collective.
  void raise_if_any(const CaseError* error) const;
  /// Stops the run at the first non-finite field or a particle beyond a closed domain face, on
  /// any rank. Collective.
  void check_state() const;

private:
  /// The first non-finite field or escaped particle on this rank, and its index.
  std::unique_ptr<GuardReport> first_bad_state(std::size_t& index) const;
  /// Writes the dump of stop_if_any on this rank and names it in the report's detail.
  void write_guard_dump_for(GuardReport& report, std::size_t fluid_index) const;

  SimState& s_;
  const InteractionLists& lists_;
};

}  // namespace fracsph
