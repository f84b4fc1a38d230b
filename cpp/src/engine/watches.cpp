#include "fracsph/engine/watches.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

namespace fracsph {

void Watches::after_step() {
  if (s_.step % s_.run_case.neighbors.watch_every_steps != 0) return;
  check_collapse();
  check_agitation();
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
  for_each_listed_pair(lists_.ff, fluid, fluid, limit, [&](std::size_t i, std::uint32_t j, double, double, double, double) {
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
  collapsed_fraction_ =
      s_.n_fluid_total > 0 ? static_cast<double>(total) / static_cast<double>(s_.n_fluid_total) : 0.0;
  const auto& nb = s_.run_case.neighbors;
  act_on_watch(
      collapse_watch_, collapsed_fraction_ > nb.collapse_fraction, nb.collapse_persist_steps, nb.collapse_stop, first,
      [&](std::int64_t held) {
        return GuardReport{"collapse", s_.rank(), s_.step, s_.time, fluid.id[first], "collapsed_fraction",
                           collapsed_fraction_,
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

void Watches::act_on_watch(Watch& w, bool over_now, std::int64_t persist, bool stop, std::size_t index,
                           const std::function<GuardReport(std::int64_t)>& make_report,
                           const std::function<std::string(std::int64_t)>& warning) {
  // over_now is a global verdict (every rank computed it from reduced sums), so every rank
  // takes the same branch and stop_if_any's collective is reached by all.
  if (!over_now) w.since_step = -1;
  else if (w.since_step < 0) w.since_step = s_.step;
  if (!over_now || s_.step - w.since_step < persist) return;
  const std::int64_t held = s_.step - w.since_step;
  if (stop) {
    // The lowest rank that names a particle reports it.
    std::unique_ptr<GuardReport> report;
    if (index != Guards::kNoParticle) report = std::make_unique<GuardReport>(make_report(held));
    guards_.stop_if_any(report.get(), index);
  }
  if (!w.warned) {
    w.warned = true;
    if (s_.speaks())
      std::fprintf(stderr, "fracsph: warning at step %lld: %s\n", static_cast<long long>(s_.step), warning(held).c_str());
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
    if (j < nf) {   // an owned pair is listed once; a ghost's own rank (or image) lists its side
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
  // Each rank with fluid names its most agitated particle; the lowest reports.
  act_on_watch(
      agitation_watch_, agitation_ > nb.agitation_limit, nb.agitation_persist_steps, nb.agitation_stop,
      nf > 0 ? worst_i : Guards::kNoParticle,
      [&](std::int64_t held) {
        return GuardReport{"agitation", s_.rank(), s_.step, s_.time, fluid.id[worst_i], "velocity_fluctuation",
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

}  // namespace fracsph
