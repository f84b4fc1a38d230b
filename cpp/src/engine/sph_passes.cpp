#include "fracsph/engine/sph_passes.hpp"

#include "fracsph/physics/bounce_back_holmes.hpp"
#include "fracsph/physics/contact_line_friction.hpp"
#include "fracsph/physics/density_summation.hpp"
#include "fracsph/physics/particle_shifting.hpp"

namespace fracsph {

void SphPasses::density() {
  ScopedTimer timer(s_.times.density);
  ParticleStore &fluid = s_.fluid, &active = s_.active;
  const WendlandC2& kernel = s_.kernel;
  const int threads = omp_get_max_threads();
  const std::size_t nf = fluid.n_owned();
  const bool walls_in = s_.physics().walls_in_density;
  for (std::size_t i = 0; i < nf; ++i) fluid.rho[i] = fluid.m[i] * kernel.w_at_zero();
  for (std::size_t k = 0; k < active.size(); ++k) active.rho[k] = lists_.active_base_density[k];

  DensitySummation ff{kernel, fluid.m.data(), fluid.m.data()};
  acc_rho_fluid_.reset(nf, threads);
  pair_pass<1>(lists_.ff, nf, {fluid.x.data(), fluid.y.data(), fluid.z.data()},
               {fluid.x.data(), fluid.y.data(), fluid.z.data()}, kernel.h, ff, nf, nf, acc_rho_fluid_, acc_rho_fluid_);
  // The fluid sums its fluid-wall row; every active wall, images included (no forward from the
  // original: interaction_lists.cpp), its own row of the wall-fluid list.
  if (walls_in && lists_.fw.pairs() > 0) {
    const PairPositions fp{fluid.x.data(), fluid.y.data(), fluid.z.data()};
    const PairPositions ap{active.x.data(), active.y.data(), active.z.data()};
    acc_rho_unused_.reset(0, threads);
    pair_pass<1>(lists_.fw, nf, fp, ap, kernel.h, DensitySummation{kernel, fluid.m.data(), active.m.data()}, nf, 0,
                 acc_rho_fluid_, acc_rho_unused_);
    acc_rho_wall_.reset(active.size(), threads);
    pair_pass<1>(lists_.wf, active.size(), ap, fp, kernel.h, DensitySummation{kernel, active.m.data(), fluid.m.data()},
                 active.size(), 0, acc_rho_wall_, acc_rho_unused_);
    double* wall_out[1] = {active.rho.data()};
    acc_rho_wall_.reduce_into(wall_out, active.size());
  }
  double* fluid_out[1] = {fluid.rho.data()};
  acc_rho_fluid_.reduce_into(fluid_out, nf);
  for (std::size_t i = 0; i < nf; ++i) fluid.p[i] = s_.eos_fluid.pressure(fluid.rho[i]);
  for (std::size_t k = 0; k < active.size(); ++k) active.p[k] = s_.eos_wall.pressure(active.rho[k]);
  fluid.update_force_factors();
  active.update_force_factors(true);
}

namespace {

struct PairTermParams {
  double mu_i, mu_j, eta2, beta_max;                 // the pair's two viscosities: (mu_i + mu_j) in the Morris term
  double stress_epsilon = 0.0, inv_w_spacing = 0.0;  // the artificial stress (fluid-fluid only)
};

template <bool kP, bool kV, bool kNoSlip, bool kAS>
void force_pass(const NeighborList& list, std::size_t n_sources, const ParticleStore& a, const ParticleStore& b,
                const WendlandC2& kernel, PairTermParams tp, std::size_t j_owned, PairAccumulator<3>& acc_i,
                PairAccumulator<3>& acc_j) {
  PressureViscosity<kP, kV, kNoSlip, kAS> eval{
      kernel,
      {a.vex.data(), a.vey.data(), a.vez.data(), a.inv_rho.data(), a.p_over_rho2.data(), a.m.data()},
      {b.vex.data(), b.vey.data(), b.vez.data(), b.inv_rho.data(), b.p_over_rho2.data(), b.m.data(), b.nx.data(),
       b.ny.data(), b.nz.data(), b.depth.data()},
      tp.mu_i,
      tp.mu_j,
      tp.eta2,
      tp.beta_max,
      tp.stress_epsilon,
      tp.inv_w_spacing};
  pair_pass<3>(list, n_sources, {a.x.data(), a.y.data(), a.z.data()}, {b.x.data(), b.y.data(), b.z.data()}, kernel.h,
               eval, n_sources, j_owned, acc_i, acc_j);
}

template <bool kNoSlip, bool kAS = false>
void force_dispatch(bool pressure, bool viscosity, const NeighborList& list, std::size_t n_sources,
                    const ParticleStore& a, const ParticleStore& b, const WendlandC2& kernel, PairTermParams tp,
                    std::size_t j_owned, PairAccumulator<3>& acc_i, PairAccumulator<3>& acc_j) {
  // A term a scene does not use is not compiled into its loop.
  if (pressure && viscosity)
    force_pass<true, true, kNoSlip, kAS>(list, n_sources, a, b, kernel, tp, j_owned, acc_i, acc_j);
  else if (pressure)
    force_pass<true, false, false, kAS>(list, n_sources, a, b, kernel, tp, j_owned, acc_i, acc_j);
  else if (viscosity)
    force_pass<false, true, kNoSlip, false>(list, n_sources, a, b, kernel, tp, j_owned, acc_i, acc_j);
}

}  // namespace

void SphPasses::forces() {
  auto t_forces = Clock::now();
  ParticleStore &fluid = s_.fluid, &active = s_.active;
  const WendlandC2& kernel = s_.kernel;
  const int threads = omp_get_max_threads();
  const std::size_t nf = fluid.n_owned();
  const auto& ph = s_.physics();
  const double eta2 = ph.eta2_over_h2 * kernel.h2;
  acc_force_fluid_.reset(nf, threads);
  acc_force_wall_.reset(0, threads);
  const PairTermParams tp_ff{ph.mu, ph.mu, eta2, ph.wall_beta_max, ph.artificial_stress, s_.inv_w_spacing};
  const PairTermParams tp_fw{ph.mu, ph.fluid_wall_viscosity_sum() - ph.mu, eta2, ph.wall_beta_max};
  if (ph.artificial_stress > 0.0)
    force_dispatch<false, true>(true, ph.mu > 0.0, lists_.ff, nf, fluid, fluid, kernel, tp_ff, nf, acc_force_fluid_,
                                acc_force_fluid_);
  else
    force_dispatch<false>(true, ph.mu > 0.0, lists_.ff, nf, fluid, fluid, kernel, tp_ff, nf, acc_force_fluid_,
                          acc_force_fluid_);
  if (lists_.fw.pairs() > 0)
    force_dispatch<true>(ph.walls_in_density, ph.fluid_wall_viscosity_sum() > 0.0, lists_.fw, nf, fluid, active, kernel,
                         tp_fw, 0, acc_force_fluid_, acc_force_wall_);
  s_.times.forces += seconds_since(t_forces);
  if (s_.cohesion) {
    ScopedTimer cohesion_timer(s_.times.cohesion);
    const double range = s_.pf_profile.range();
    const PairPositions fp{fluid.x.data(), fluid.y.data(), fluid.z.data()};
    if (ph.s_ff > 0.0 && lists_.ff_pf.pairs() > 0)
      with_cohesion_evaluator([&](const auto& ff) {
        pair_pass<3>(lists_.ff_pf, nf, fp, fp, range, ff, nf, nf, acc_force_fluid_, acc_force_fluid_);
      });
    if (s_.wall_adhesion() && lists_.fw_pf.pairs() > 0) {
      // One s_sf for every wall, or each wall's own (coated walls): a gather per pair.
      const double* wall_s_sf = s_.uniform_wall_adhesion() ? nullptr : active.s_sf.data();
      for_pair_force(
          s_.pf_profile, s_.wall_s_sf_min, lists_.fluid_inv_mass.data(), lists_.active_inv_mass.data(),
          [&](const auto& sf) {
            pair_pass<3>(lists_.fw_pf, nf, fp, {active.x.data(), active.y.data(), active.z.data()}, range, sf, nf, 0,
                         acc_force_fluid_, acc_force_wall_);
          },
          0.0, wall_s_sf);
    }
  }
  {
    ScopedTimer timer(s_.times.forces);
    for (std::size_t i = 0; i < nf; ++i) {
      fluid.ax[i] = ph.body_force[0];
      fluid.ay[i] = ph.body_force[1];
      fluid.az[i] = ph.body_force[2];
    }
    double* out[3] = {fluid.ax.data(), fluid.ay.data(), fluid.az.data()};
    acc_force_fluid_.reduce_into(out, nf);
  }
  s_.contact_line_rate = ph.contact_line_friction > 0.0 ? contact_line_friction() : 0.0;
}

double SphPasses::contact_line_friction() {
  ScopedTimer timer(s_.times.walls);
  ParticleStore& fluid = s_.fluid;
  const ParticleStore& active = s_.active;
  const std::size_t nf = fluid.n_owned();
  if (lists_.fw.pairs() == 0 || nf == 0) return 0.0;
  const int threads = omp_get_max_threads();
  const PairPositions fp{fluid.x.data(), fluid.y.data(), fluid.z.data()};
  // grad c_f (the ghosts' rho is current: the density pass forwarded it).
  acc_colour_.reset(nf, threads);
  pair_pass<3>(lists_.ff, nf, fp, fp, s_.kernel.h, FluidColourGradient{s_.kernel, fluid.m.data(), fluid.inv_rho.data()},
               nf, nf, acc_colour_, acc_colour_);
  acc_colour_.sum_into(colour_, nf);
  // n^s, grad c_w and the kernel-weighted wall velocity.
  acc_wall_line_.reset(nf, threads);
  acc_wall_line_unused_.reset(0, threads);
  const WallColourAndVelocity eval{{s_.kernel, active.m.data(), 1.0 / s_.physics().wall_rho0()},
                                   active.vx.data(),
                                   active.vy.data(),
                                   active.vz.data()};
  pair_pass<7>(lists_.fw, nf, fp, {active.x.data(), active.y.data(), active.z.data()}, s_.kernel.h, eval, nf, 0,
               acc_wall_line_, acc_wall_line_unused_);
  acc_wall_line_.sum_into(wall_line_, nf);
  const double zeta = s_.physics().contact_line_friction;
  double max_rate = 0.0;
  const auto& wl = wall_line_;
  for (std::size_t i = 0; i < nf; ++i) {
    const double sw = wl[0][i];
    if (!(sw > 0.0)) continue;  // no wall within h
    const double gf[3] = {colour_[0][i], colour_[1][i], colour_[2][i]}, gw[3] = {wl[1][i], wl[2][i], wl[3][i]};
    // The estimated velocity at the new time, as the viscous term uses (modified Verlet).
    const double v[3] = {fluid.vex[i] - wl[4][i] / sw, fluid.vey[i] - wl[5][i] / sw, fluid.vez[i] - wl[6][i] / sw};
    const ContactLineFrictionResult f = fracsph::contact_line_friction(zeta, gf, gw, v, fluid.rho[i]);
    fluid.ax[i] += f.ax;
    fluid.ay[i] += f.ay;
    fluid.az[i] += f.az;
    max_rate = std::max(max_rate, f.rate);
  }
  return max_rate;
}

void SphPasses::shift_particles(double dt) {
  ScopedTimer timer(s_.times.shifting);
  ParticleStore& fluid = s_.fluid;
  const ParticleStore& active = s_.active;
  const std::size_t nf = fluid.n_owned();
  const auto& ph = s_.physics();
  if (nf == 0) return;
  const int threads = omp_get_max_threads();
  const PairPositions fp{fluid.x.data(), fluid.y.data(), fluid.z.data()};
  acc_shift_.reset(nf, threads);
  pair_pass<kShiftingSums>(lists_.ff, nf, fp, fp, s_.kernel.h,
                           ShiftingSums{{s_.kernel, fluid.m.data(), fluid.inv_rho.data()}, s_.inv_w_spacing}, nf, nf,
                           acc_shift_, acc_shift_);
  if (ph.walls_in_density && lists_.fw.pairs() > 0) {
    acc_shift_unused_.reset(0, threads);
    pair_pass<kShiftingSums>(lists_.fw, nf, fp, {active.x.data(), active.y.data(), active.z.data()}, s_.kernel.h,
                             ShiftingWallSums{{s_.kernel, active.m.data(), 1.0 / ph.wall_rho0()}, s_.inv_w_spacing}, nf,
                             0, acc_shift_, acc_shift_unused_);
  }
  acc_shift_.sum_into(shift_sums_, nf);
  // Every sum is taken before any particle moves, so each shift sees the same positions.
  const double scale = ph.particle_shifting * s_.kernel.h * dt, max_shift = kMaxShiftOverDx * ph.dx;
#pragma omp parallel for schedule(static)
  for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(nf); ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    double sums[kShiftingSums];
    for (int c = 0; c < kShiftingSums; ++c) sums[c] = shift_sums_[c][i];
    const double speed = std::sqrt(fluid.vx[i] * fluid.vx[i] + fluid.vy[i] * fluid.vy[i] + fluid.vz[i] * fluid.vz[i]);
    const ParticleShift d = particle_shift(sums, scale * speed, max_shift);
    fluid.x[i] += d.dx;
    fluid.y[i] += d.dy;
    fluid.z[i] += d.dz;
  }
}

void SphPasses::wall_proximity(std::vector<double>& ns, std::vector<double>& gx, std::vector<double>& gy,
                               std::vector<double>& gz) {
  const ParticleStore &fluid = s_.fluid, &active = s_.active;
  const std::size_t nf = fluid.n_owned();
  const int threads = omp_get_max_threads();
  ns.assign(nf, 0.0);
  gx.assign(nf, 0.0);
  gy.assign(nf, 0.0);
  gz.assign(nf, 0.0);
  if (lists_.fw.pairs() == 0) return;
  WallProximity eval{s_.kernel, active.m.data(), 1.0 / s_.physics().wall_rho0()};
  acc_proximity_.reset(nf, threads);
  acc_proximity_unused_.reset(0, threads);
  pair_pass<4>(lists_.fw, nf, {fluid.x.data(), fluid.y.data(), fluid.z.data()},
               {active.x.data(), active.y.data(), active.z.data()}, s_.kernel.h, eval, nf, 0, acc_proximity_,
               acc_proximity_unused_);
  double* out[4] = {ns.data(), gx.data(), gy.data(), gz.data()};
  acc_proximity_.reduce_into(out, nf);
}

}  // namespace fracsph
