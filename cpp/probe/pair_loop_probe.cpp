// The pair-loop probe: how fast this compiler's code for this CPU runs the three pair passes of a
// cohesive step (density summation, pressure + viscosity, the pair force to 2h), through the
// engine's own driver and evaluators (physics/pair_loop.hpp and the headers it runs), on one
// thread.
//
// Why: one set of compiler flags is not the fastest everywhere. On one AVX-512 machine the
// -march=native build ran the tank 2.2 times slower than the portable one, on another 2.3 times
// faster (issue 23). CMake compiles this file once per candidate flag set (cmake/FracsphArch.cmake),
// runs each, and builds the core with the fastest; the bench (fracsph bench tank) runs the
// installed probes of the chosen and the portable flags again, side by side, and says which is
// faster on the machine it runs on.
//
// The scene: a jittered cube of 16^3 particles at spacing dx, h = 2.4 dx (the shipped
// calibration's kernel), the lists of a step (h + skin for SPH, 2h + skin for the pair force),
// built here by brute force (an O(N^2) scan over 4096 particles, once; the engine's cell lists
// are not needed to time the passes). The lattice order is the engine's cell order to the
// extent that matters here: neighbours are close in memory.
//
// Output, one line (rates in whole pair evaluations per second): `probe flags=<name> density=<pairs/s> force=<pairs/s> cohesion=<pairs/s>
// step=<pairs/s> sums=<density>,<force>,<cohesion>`; `step` is the three passes' pairs over their time, the mix of
// a cohesive step. Arguments: [flags name] [seconds per pass, default 0.2]. Exit status 1
// when a rate is not positive or a sum not finite.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <omp.h>

#include "fracsph/kernels/wendland_c2.hpp"
#include "fracsph/neighbors/neighbor_list.hpp"
#include "fracsph/physics/density_summation.hpp"
#include "fracsph/physics/pair_force_tartakovsky.hpp"
#include "fracsph/physics/pair_loop.hpp"
#include "fracsph/physics/pressure_viscosity.hpp"

namespace {

using namespace fracsph;

constexpr int kSide = 16;
constexpr double kDx = 5e-4, kHOverDx = 2.4, kSkinOverH = 0.2;

struct Cloud {
  std::vector<double> x, y, z, vx, vy, vz, m, inv_rho, p_over_rho2;
};

Cloud jittered_cube() {
  Cloud c;
  std::uint64_t state = 12345;  // a fixed LCG: every flag set times the same particles
  auto uniform = [&state]() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0) - 0.5;
  };
  for (int i = 0; i < kSide; ++i)
    for (int j = 0; j < kSide; ++j)
      for (int k = 0; k < kSide; ++k) {
        c.x.push_back((i + 0.2 * uniform()) * kDx);
        c.y.push_back((j + 0.2 * uniform()) * kDx);
        c.z.push_back((k + 0.2 * uniform()) * kDx);
        c.vx.push_back(0.01 * uniform());
        c.vy.push_back(0.01 * uniform());
        c.vz.push_back(0.01 * uniform());
        c.m.push_back(1000.0 * kDx * kDx * kDx);
        c.inv_rho.push_back(1.0 / (1000.0 + uniform()));
        c.p_over_rho2.push_back(1e-3 * uniform());
      }
  return c;
}

/// A half list (j > i) of the pairs closer than `cutoff`, as the engine's build_half_list gives.
NeighborList half_list(const Cloud& c, double cutoff) {
  NeighborList list;
  const std::size_t n = c.x.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double rx = c.x[i] - c.x[j], ry = c.y[i] - c.y[j], rz = c.z[i] - c.z[j];
      if (rx * rx + ry * ry + rz * rz < cutoff * cutoff) list.index.push_back(static_cast<std::uint32_t>(j));
    }
    list.offset.push_back(static_cast<std::uint32_t>(list.index.size()));
    const std::uint32_t row = list.offset[i + 1] - list.offset[i];
    list.longest_row = std::max(list.longest_row, row);
  }
  return list;
}

struct Timing {
  double pairs = 0.0, seconds = 0.0;
  double rate() const { return seconds > 0.0 ? pairs / seconds : 0.0; }
};

/// Runs pass() until `budget` seconds have gone (at least 3 times); its pairs and its time.
template <class Pass>
Timing time_pass(Pass&& pass, std::size_t pairs, double budget) {
  using Clock = std::chrono::steady_clock;
  pass();  // warm the caches and the page tables
  Timing t;
  const auto start = Clock::now();
  int runs = 0;
  do {
    pass();
    ++runs;
    t.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  } while (t.seconds < budget || runs < 3);
  t.pairs = static_cast<double>(pairs) * runs;
  return t;
}

/// One pass of `eval` over `list` (pair_pass, as a step runs it), timed by time_pass; `sum` is
/// the last pass's result summed over particles (|components|).
template <int D, class Eval>
Timing time_evaluator(const NeighborList& list, std::size_t n, PairPositions pos, double cutoff, const Eval& eval,
                      PairAccumulator<D>& acc, double& sum, double budget) {
  return time_pass(
      [&] {
        acc.reset(n, 1);
        pair_pass<D>(list, n, pos, pos, cutoff, eval, n, n, acc, acc);
        const double* b = acc.thread_buffer(0);
        sum = 0.0;
        for (std::size_t k = 0; k < n * D; ++k) sum += std::abs(b[k]);
      },
      list.pairs(), budget);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string flags = argc > 1 ? argv[1] : "unnamed";
  const double budget = argc > 2 ? std::atof(argv[2]) : 0.2;
  omp_set_num_threads(1);
  const Cloud c = jittered_cube();
  const std::size_t n = c.x.size();
  const WendlandC2 kernel(kHOverDx * kDx);
  const PairForceProfile profile = PairForceProfile::named("literal_core", kernel.h);
  const NeighborList sph = half_list(c, kernel.h * (1.0 + kSkinOverH));
  const NeighborList cohesion = half_list(c, profile.range() + kSkinOverH * kernel.h);
  const PairPositions pos{c.x.data(), c.y.data(), c.z.data()};
  // Each pass's last result, summed over particles: read, so that no pass is optimised away, and
  // printed, so that two flag sets can be seen to compute the same sums (to round-off).
  double sums[3] = {};
  PairAccumulator<1> acc1;
  PairAccumulator<3> acc3;
  const DensitySummation density{kernel, c.m.data(), c.m.data()};
  const Timing t_density = time_evaluator(sph, n, pos, kernel.h, density, acc1, sums[0], budget);
  const PairSide side{c.vx.data(), c.vy.data(), c.vz.data(), c.inv_rho.data(), c.p_over_rho2.data(), c.m.data()};
  const PressureViscosity<true, true> force{kernel, side, side, 1e-3, 1e-3, 0.01 * kernel.h2};
  const Timing t_force = time_evaluator(sph, n, pos, kernel.h, force, acc3, sums[1], budget);
  Timing t_cohesion;
  for_pair_force(
      profile, 5e-5, nullptr, nullptr,
      [&](const auto& ev) {
        t_cohesion = time_evaluator(cohesion, n, pos, profile.range(), ev, acc3, sums[2], budget);
      },
      1.0 / c.m[0]);
  // A step runs each pass once: its pairs over the time of one of each.
  const double step_pairs = static_cast<double>(2 * sph.pairs() + cohesion.pairs());
  const double step_seconds = static_cast<double>(sph.pairs()) / t_density.rate() +
                              static_cast<double>(sph.pairs()) / t_force.rate() +
                              static_cast<double>(cohesion.pairs()) / t_cohesion.rate();
  std::printf("probe flags=%s density=%.0f force=%.0f cohesion=%.0f step=%.0f sums=%.17g,%.17g,%.17g\n", flags.c_str(),
              t_density.rate(), t_force.rate(), t_cohesion.rate(), step_pairs / step_seconds, sums[0], sums[1],
              sums[2]);
  // A probe that measured nothing, or computed a non-finite sum, fails (ctest and the bench see it).
  bool ok = t_density.rate() > 0.0 && t_force.rate() > 0.0 && t_cohesion.rate() > 0.0;
  for (double sum : sums) ok = ok && std::isfinite(sum) && sum > 0.0;
  return ok ? 0 : 1;
}
