#pragma once
// Small helpers for the C++ tests: a case document and lattice particle sets.
#include <random>
#include <string>

#include "fracsph/core/case.hpp"
#include "fracsph/core/engine.hpp"

namespace fracsph::test {

inline Json basic_case(double dx, double length, bool periodic, double mu = 1e-3) {
  Json j;
  j["physics"] = {{"dx", dx}, {"rho0", 1000.0}, {"c0", 1.0}, {"mu", mu}};
  j["domain"] = {
      {"lower", {0.0, 0.0, 0.0}}, {"upper", {length, length, length}}, {"periodic", {periodic, periodic, periodic}}};
  j["time"] = {{"cfl", 0.25}};
  j["output"] = {{"quiet", true}};
  return j;
}

/// A periodic box filled with a jittered lattice of fluid with random velocities.
inline InitialParticles jittered_box(int n, double dx, double jitter, double vscale, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  InitialParticles p;
  std::uint64_t id = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        p.position.push_back((i + 0.5 + jitter * u(rng)) * dx);
        p.position.push_back((j + 0.5 + jitter * u(rng)) * dx);
        p.position.push_back((k + 0.5 + jitter * u(rng)) * dx);
        for (int c = 0; c < 3; ++c) p.velocity.push_back(vscale * u(rng));
        p.mass.push_back(1000.0 * dx * dx * dx);
        p.density.push_back(1000.0);
        p.id.push_back(id++);
        p.kind.push_back(0);
      }
  return p;
}

// A cohesive, wetting block over a 3-layer wall under gravity: every restored path is used
// (fluid-fluid and fluid-wall lists, pair force, bounce-back, active walls, periodic ghosts).
inline Json scene_case(const std::string& out, double dx, int n) {
  Json j = basic_case(dx, n * dx, true);
  j["domain"]["lower"] = {0.0, 0.0, -4 * dx};
  j["domain"]["upper"] = {n * dx, n * dx, 3.0 * n * dx};
  j["domain"]["periodic"] = {true, true, false};
  j["physics"]["body_force"] = {0.0, 0.0, -9.81};
  j["physics"]["c0"] = 1.5;
  j["physics"]["s_ff"] = 8e-6;
  j["physics"]["s_sf"] = 4e-6;
  j["output"]["directory"] = out;
  return j;
}

/// scene_case with the block sliding off its plate through an outflow face at x+ (periodic in y;
/// room behind the block, whose back spreads).
inline Json sliding_off_case(const std::string& out, double dx, int n) {
  Json j = scene_case(out, dx, n);
  j["domain"]["periodic"] = {false, true, false};
  j["domain"]["lower"][0] = -2.0 * dx;
  j["domain"]["upper"][0] = (n + 0.5) * dx;
  j["domain"]["outflow_upper"] = {true, false, false};
  j["physics"]["body_force"] = {2.0, 0.0, -9.81};
  return j;
}

/// Appends a 3-layer wall plate of nx x ny lattice columns under z = 0 (ids continue).
inline void add_wall_plate(InitialParticles& p, double dx, int nx, int ny) {
  std::uint64_t id = p.id.size();
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int l = 0; l < 3; ++l) {
        p.position.insert(p.position.end(), {(i + 0.5) * dx, (j + 0.5) * dx, -(l + 0.5) * dx});
        p.velocity.insert(p.velocity.end(), {0.0, 0.0, 0.0});
        p.mass.push_back(1000.0 * dx * dx * dx);
        p.density.push_back(1000.0);
        p.id.push_back(id++);
        p.kind.push_back(1);
      }
}

inline InitialParticles scene_particles(double dx, int n, double vscale = 0.01, bool with_fluid = true) {
  InitialParticles p = with_fluid ? jittered_box(n, dx, 0.05, vscale, 7) : InitialParticles{};
  add_wall_plate(p, dx, n, n);
  return p;
}

}  // namespace fracsph::test
