#include "fracsph/engine/watches.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace fracsph {

void Watches::after_step() {
  if (s_.step % s_.run_case.neighbors.watch_every_steps != 0) return;
  check_collapse();
  check_agitation();
  check_mach();
}

void Watches::check_collapse() {
  // A warning by default, not a stop: transient close passes (a weakly compressible fluid stirred hard)
  // reach the same fraction as the pairing of a pair force against a stiff EOS (measured: 4 % of
  // a randomly stirred box at c0 = 1 m/s, 1 % of a drop at c0 = 4 m/s), so the distance alone
  // cannot tell them apart. The fraction is kept (collapsed_fraction()) for analyses.
  const ParticleStore& fluid = s_.fluid;
  const double limit = s_.run_case.neighbors.collapse_distance_over_dx * s_.physics().dx;
  if (!(limit > 0.0)) return;
  const std::size_t nf = fluid.n_owned();
  std::vector<char> close(nf, 0);
  for_each_listed_pair(lists_.ff, fluid, fluid, limit,
                       [&](std::size_t i, std::uint32_t j, double, double, double, double) {
                         close[i] = 1;
                         if (j < nf) close[j] = 1;
                       });
  std::int64_t collapsed = 0;
  std::size_t first = Guards::kNoParticle;
  for (std::size_t i = 0; i < nf; ++i) {
    collapsed += close[i];
    if (close[i] && first == Guards::kNoParticle) first = i;
  }
  const std::int64_t total = s_.comm->sum(collapsed);
  collapsed_fraction_ = s_.n_fluid_total > 0 ? static_cast<double>(total) / static_cast<double>(s_.n_fluid_total) : 0.0;
  const auto& nb = s_.run_case.neighbors;
  const bool over = collapsed_fraction_ > nb.collapse_fraction;
  // The description is collective, so it is made on every rank when the watch is about to act.
  collapse_watch_.record(s_.step, over);
  const std::string where = collapse_watch_.due(s_.step, nb.collapse_persist_steps, nb.collapse_stop)
                                ? where_collapsed(close)
                                : std::string();
  const std::string what = fmt("%.2f", 100.0 * collapsed_fraction_) + " % of the fluid (" + where + ")";
  const std::string close_text = " a neighbour closer than " + fmt("%.3g", nb.collapse_distance_over_dx) + " dx";
  act_on_watch(
      collapse_watch_, over, nb.collapse_persist_steps, nb.collapse_stop, first,
      [&](std::int64_t held) {
        return GuardReport{"collapse",
                           s_.rank(),
                           s_.step,
                           s_.time,
                           fluid.id[first],
                           "collapsed_fraction",
                           collapsed_fraction_,
                           what + " has" + close_text + " (limit " + fmt("%.3g", 100.0 * nb.collapse_fraction) +
                               " %) and has for " + std::to_string(held) +
                               " steps: the particle arrangement collapsed. " + pairing_cause()};
      },
      [&](std::int64_t held) {
        return what + " has had" + close_text + " for " + std::to_string(held) + " steps: pairing? " + pairing_cause();
      });
}

std::string Watches::where_collapsed(const std::vector<char>& close) const {
  const ParticleStore& fluid = s_.fluid;
  const WendlandC2& kernel = s_.kernel;
  const std::size_t nf = fluid.n_owned();
  // Kernel number density of fluid and walls about each owned particle, self included; a wall
  // neighbour marks the particle as next to a wall.
  std::vector<double> n(nf, kernel.w_at_zero());
  std::vector<char> by_wall(nf, 0);
  for_each_listed_pair(lists_.ff, fluid, fluid, kernel.h,
                       [&](std::size_t i, std::uint32_t j, double, double, double, double r2) {
                         const double w = kernel.w(std::sqrt(r2));
                         n[i] += w;
                         if (j < nf) n[j] += w;
                       });
  for_each_listed_pair(lists_.fw, fluid, s_.active, kernel.h,
                       [&](std::size_t i, std::uint32_t, double, double, double, double r2) {
                         n[i] += kernel.w(std::sqrt(r2));
                         by_wall[i] = 1;
                       });
  double counts[3] = {0.0, 0.0, 0.0};  // next to a wall, at a free surface, in the bulk
  for (std::size_t i = 0; i < nf; ++i) {
    if (!close[i]) continue;
    counts[by_wall[i] ? 0 : n[i] < 0.75 * s_.lattice_n0 ? 1 : 2] += 1.0;
  }
  for (double& c : counts) c = s_.comm->sum(c);
  const double total = std::max(1.0, counts[0] + counts[1] + counts[2]);
  return fmt("%.0f", counts[0] + counts[1] + counts[2]) + " particles: " + fmt("%.0f", 100.0 * counts[0] / total) +
         " % next to a wall, " + fmt("%.0f", 100.0 * counts[1] / total) + " % at a free surface, " +
         fmt("%.0f", 100.0 * counts[2] / total) + " % in the bulk";
}

std::string Watches::pairing_cause() const {
  const PhysicsParams& ph = s_.physics();
  const std::string eos =
      "Tait EOS with c0 = " + fmt("%.3g", ph.c0) + " m/s, gamma = " + fmt("%.3g", ph.gamma) +
      (ph.pressure_floor ? ", pressure floor " + fmt("%.3g", *ph.pressure_floor) + " Pa"
                         : std::string(", no pressure floor")) +
      (ph.artificial_stress > 0.0 ? ", artificial stress " + fmt("%.3g", ph.artificial_stress) : std::string()) +
      (ph.particle_shifting > 0.0 ? ", particle shifting " + fmt("%.3g", ph.particle_shifting) : std::string());
  if (s_.cohesion)
    return "The scene has a pair force (" + ph.pair_force + ", s_ff = " + fmt("%.3g", ph.s_ff) + " N, s_sf = " +
           (s_.uniform_wall_adhesion() ? fmt("%.3g", s_.wall_s_sf_min)
                                       : fmt("%.3g", s_.wall_s_sf_min) + " to " + fmt("%.3g", s_.wall_s_sf_max)) +
           " N) and a " + eos +
           ": a pair force against a stiff EOS pairs the arrangement; lower physics.c0 or s_ff, or lengthen the "
           "kernel (physics.h_over_dx); fracsph validate stability and pair-force-map map the boundary (particle "
           "shifting is no cure here yet: docs/physics.md s5b).";
  if (!ph.pressure_floor)
    return "The scene has no pair force and a " + eos +
           ": negative EOS pressure pulls particles together (the tensile instability, Swegle et al. 1995: "
           "at a kernel-deficient free surface and wherever the flow expands); physics.pressure_floor = 0 clamps it (a "
           "water-column collapse paired "
           "2 % with it, 17-21 % without), or physics.artificial_stress = 0.2-0.5 repels pairs in tension and keeps "
           "the tension (the same collapse at a / dx = 20: 12 and 10 % paired, 20 % without), or "
           "physics.particle_shifting = 2-5 moves particles away from crowding (7 and 2 % paired there).";
  return "The scene has no pair force and a " + eos +
         ": close passes of a weakly compressible fluid stirred hard; raise physics.c0 (now Ma = " +
         fmt("%.2f", mach_) + ") or refine dx.";
}

double Watches::fastest(std::size_t& index) const {
  const ParticleStore& fluid = s_.fluid;
  double best = -1.0;
  index = Guards::kNoParticle;
  for (std::size_t i = 0; i < fluid.n_owned(); ++i) {
    const double v2 = fluid.vx[i] * fluid.vx[i] + fluid.vy[i] * fluid.vy[i] + fluid.vz[i] * fluid.vz[i];
    if (v2 > best) best = v2, index = i;
  }
  return std::max(best, 0.0);
}

void Watches::check_mach() {
  // The weakly compressible model's density error is ~Ma^2 (Monaghan 1994), so a run whose
  // fastest fluid outruns the c0 the case chose no longer solves what the case promises; the
  // start-up estimate (Engine::warn_if_compressible) cannot see a drop that accelerates later.
  const auto& nb = s_.run_case.neighbors;
  const double c0 = s_.physics().c0;
  if (!(c0 > 0.0)) return;  // measured even with both actions off (mach(), max_mach(), frames)
  std::size_t index = Guards::kNoParticle;
  const double local = fastest(index);
  const double global = s_.comm->max(local);
  mach_ = std::sqrt(global) / c0;
  max_mach_ = std::max(max_mach_, mach_);
  // Only the rank(s) holding the fastest particle name it.
  if (index != Guards::kNoParticle && local < global) index = Guards::kNoParticle;
  const ParticleStore& fluid = s_.fluid;
  const auto where = [&]() {
    return fmt("(%.4g, ", fluid.x[index]) + fmt("%.4g, ", fluid.y[index]) + fmt("%.4g) m", fluid.z[index]);
  };
  const std::string knob =
      "raise physics.c0 (|d rho|/rho ~ Ma^2), or expect the run to leave the weakly compressible "
      "regime";
  if (nb.mach_limit > 0.0)
    act_on_watch(
        mach_limit_watch_, mach_ > nb.mach_limit, nb.mach_persist_steps, true, index,
        [&](std::int64_t held) {
          return GuardReport{"mach",
                             s_.rank(),
                             s_.step,
                             s_.time,
                             fluid.id[index],
                             "mach",
                             mach_,
                             "the fastest fluid particle moves at " + fmt("%.3g", std::sqrt(global)) + " m/s at " +
                                 where() + ", Mach " + fmt("%.3g", mach_) + " against c0 = " + fmt("%.3g", c0) +
                                 " m/s (neighbors.mach_limit " + fmt("%.3g", nb.mach_limit) + "), and has for " +
                                 std::to_string(held) + " steps: " + knob};
        },
        nullptr);
  if (nb.mach_warn > 0.0)
    act_on_watch(
        mach_warn_watch_, mach_ > nb.mach_warn, nb.mach_persist_steps, false, index, nullptr, [&](std::int64_t held) {
          return "the fastest fluid has moved faster than Mach " + fmt("%.3g", nb.mach_warn) + " for " +
                 std::to_string(held) + " steps (now " + fmt("%.3g", std::sqrt(global)) + " m/s, Mach " +
                 fmt("%.3g", mach_) + " against c0 = " + fmt("%.3g", c0) + " m/s; neighbors.mach_warn): " + knob;
        });
}

std::vector<std::pair<std::string, double>> Watches::frame_attributes() const {
  std::size_t index = 0;
  const double c0 = s_.physics().c0;
  const double now = c0 > 0.0 ? std::sqrt(s_.comm->max(fastest(index))) / c0 : 0.0;
  return {{"mach", now}, {"max_mach", std::max(max_mach_, now)}};
}

void Watches::act_on_watch(Watch& w, bool over_now, std::int64_t persist, bool stop, std::size_t index,
                           const std::function<GuardReport(std::int64_t)>& make_report,
                           const std::function<std::string(std::int64_t)>& warning) {
  // over_now is a global verdict (every rank computed it from reduced sums), so every rank
  // takes the same branch and stop_if_any's collective is reached by all.
  w.record(s_.step, over_now);
  if (!w.due(s_.step, persist, stop)) return;
  const std::int64_t held = s_.step - w.since_step;
  if (stop) {
    // The lowest rank that names a particle reports it.
    std::unique_ptr<GuardReport> report;
    if (index != Guards::kNoParticle) report = std::make_unique<GuardReport>(make_report(held));
    guards_.stop_if_any(report.get(), index);
  }
  if (!w.warned) {
    w.warned = true;
    if (s_.speaks() && warning)
      std::fprintf(stderr, "fracsph: warning at step %lld: %s\n", static_cast<long long>(s_.step),
                   warning(held).c_str());
  }
}

void Watches::check_agitation() {
  // A drop at rest carries spurious currents of ~1e-2 of the capillary speed of its radius
  // (fracsph validate static-drop), and a flow moves its neighbourhoods together; a boiling
  // arrangement has particles moving against their neighbours at a fair fraction of the capillary
  // speed of one spacing (measured: a drop at rest at c0 = 20 m/s, h = 2.4 dx, RMS 0.13 m/s against
  // u_c ~ 0.4 m/s, for thousands of steps). Shepard mean over the kernel, self included:
  // v~_i = sum_j V_j W_ij v_j / sum_j V_j W_ij, V_j = m_j / rho_j.
  const auto& nb = s_.run_case.neighbors;
  // No fluid-fluid pair force (s_ff = 0: adhesion only) leaves no speed scale: nothing to watch.
  if (!s_.cohesion || !(nb.agitation_limit > 0.0) || !(agitation_speed_scale_ > 0.0)) return;
  const ParticleStore& fluid = s_.fluid;
  const WendlandC2& kernel = s_.kernel;
  const std::size_t nf = fluid.n_owned();
  std::vector<double> sw(nf), sx(nf), sy(nf), sz(nf);
  const double w0 = kernel.w_at_zero();
  for (std::size_t i = 0; i < nf; ++i) {
    const double v = w0 * fluid.m[i] / fluid.rho[i];
    sw[i] = v;
    sx[i] = v * fluid.vx[i];
    sy[i] = v * fluid.vy[i];
    sz[i] = v * fluid.vz[i];
  }
  for_each_listed_pair(lists_.ff, fluid, fluid, kernel.h,
                       [&](std::size_t i, std::uint32_t j, double, double, double, double r2) {
                         const double w = kernel.w(std::sqrt(r2));
                         const double wj = w * fluid.m[j] / fluid.rho[j];
                         sw[i] += wj;
                         sx[i] += wj * fluid.vx[j];
                         sy[i] += wj * fluid.vy[j];
                         sz[i] += wj * fluid.vz[j];
                         if (j < nf) {  // an owned pair is listed once; a ghost's own rank (or image) lists its side
                           const double wi = w * fluid.m[i] / fluid.rho[i];
                           sw[j] += wi;
                           sx[j] += wi * fluid.vx[i];
                           sy[j] += wi * fluid.vy[i];
                           sz[j] += wi * fluid.vz[i];
                         }
                       });
  double num = 0.0, den = 0.0, worst = -1.0;
  std::size_t worst_i = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const double ux = fluid.vx[i] - sx[i] / sw[i], uy = fluid.vy[i] - sy[i] / sw[i], uz = fluid.vz[i] - sz[i] / sw[i];
    const double u2 = ux * ux + uy * uy + uz * uz;
    num += fluid.m[i] * u2;
    den += fluid.m[i];
    if (u2 > worst) {
      worst = u2;
      worst_i = i;
    }
  }
  num = s_.comm->sum(num);
  den = s_.comm->sum(den);
  const double u_c = agitation_speed_scale_;
  const double now = den > 0.0 ? std::sqrt(num / den) / u_c : 0.0;
  // An exponential mean over ~20 checks (~200 steps at the default period): a boiling drop's u'/u_c wanders by +-0.05 about 0.30
  // from check to check, and a raw limit would restart its persistence count at every dip.
  agitation_ = agitation_ < 0.0 ? now : agitation_ + 0.05 * (now - agitation_);
  // A start that rings is loud but dying; an arrangement that boils stays loud. Measured: a film
  // of the literal-shift water with the short core at c0 = 20 m/s, released from its lattice,
  // stays above the limit for its first 1500 steps while its kinetic energy falls 25-fold by step
  // 5500, and ends with p01 0.63 dx and density variation 0.22 % (physics.md s3c). So the streak
  // counts every check above the limit, but the action waits while the mean is below
  // kAgitationDecayShare of the largest mean of the last persist steps: a ring keeps falling
  // below its recent past; a boil, steady or swinging, comes back up to it.
  constexpr double kAgitationDecayShare = 0.7;
  // A monotonic window: a mean that a later, larger one outlasts can never be the peak again, so
  // only the decreasing run of candidates is kept, and the front is the peak of the last persist
  // steps (exact, and as short as the means fall).
  while (!agitation_window_.empty() && agitation_window_.back().second <= agitation_) agitation_window_.pop_back();
  agitation_window_.emplace_back(s_.step, agitation_);
  while (agitation_window_.front().first < s_.step - nb.agitation_persist_steps) agitation_window_.pop_front();
  const double recent_peak = agitation_window_.front().second;
  const bool loud = agitation_ > nb.agitation_limit;
  agitation_watch_.record(s_.step, loud);
  if (loud && agitation_ < kAgitationDecayShare * recent_peak) return;  // dying: the streak goes on, the action waits
  // Each rank with fluid names its most agitated particle; the lowest reports.
  act_on_watch(
      agitation_watch_, loud, nb.agitation_persist_steps, nb.agitation_stop, nf > 0 ? worst_i : Guards::kNoParticle,
      [&](std::int64_t held) {
        return GuardReport{
            "agitation",
            s_.rank(),
            s_.step,
            s_.time,
            fluid.id[worst_i],
            "velocity_fluctuation",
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

std::vector<double> Watches::serialize() const {
  std::vector<double> v{collapsed_fraction_, agitation_, mach_, max_mach_};
  for (const Watch* w : {&collapse_watch_, &agitation_watch_, &mach_warn_watch_, &mach_limit_watch_})
    v.insert(v.end(), {static_cast<double>(w->since_step), w->warned ? 1.0 : 0.0});
  // Then the agitation watch's recent means, (step, mean) pairs: a resumed ring is judged
  // against the same past as an unbroken one.
  for (const auto& check : agitation_window_) v.insert(v.end(), {static_cast<double>(check.first), check.second});
  return v;
}

void Watches::restore(const std::vector<double>& v) {
  if (v.empty()) return;
  // 12: a checkpoint from before the agitation window (it starts empty); then pairs.
  if (v.size() < 12 || (v.size() - 12) % 2 != 0)
    throw CaseError(
        "restart", std::to_string(v.size()) + " values", "12 + an even count",
        "the checkpoint's watch state has " + std::to_string(v.size()) + " values, expected 12 and (step, mean) pairs");
  collapsed_fraction_ = v[0], agitation_ = v[1], mach_ = v[2], max_mach_ = v[3];
  std::size_t k = 4;
  for (Watch* w : {&collapse_watch_, &agitation_watch_, &mach_warn_watch_, &mach_limit_watch_}) {
    w->since_step = static_cast<std::int64_t>(v[k]);
    w->warned = v[k + 1] != 0.0;
    k += 2;
  }
  agitation_window_.clear();
  for (; k + 1 < v.size(); k += 2) agitation_window_.emplace_back(static_cast<std::int64_t>(v[k]), v[k + 1]);
}

}  // namespace fracsph
