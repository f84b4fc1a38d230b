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
  j["domain"] = {{"lower", {0.0, 0.0, 0.0}}, {"upper", {length, length, length}},
                 {"periodic", {periodic, periodic, periodic}}};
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

}  // namespace fracsph::test
