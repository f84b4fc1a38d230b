// The input checks of an engine: initial particle arrays, overlaps, fluid inside walls. Each
// refuses the case with a CaseError that names the key, the value and the allowed range.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <unordered_set>
#include <vector>

#include "fracsph/core/engine.hpp"

namespace fracsph {

void Engine::validate_initial(const InitialParticles& init, bool restart) const {
  // The particle count is what most arrays say, so that the one array of another length is the
  // one named (a short mass array must not make every other array "too long").
  std::vector<std::size_t> counts{init.position.size() / 3, init.velocity.size() / 3, init.mass.size(),
                                  init.density.size(),      init.id.size(),           init.kind.size()};
  std::nth_element(counts.begin(), counts.begin() + 3, counts.end());
  const std::size_t n = counts[3];
  auto need = [&](const char* name, std::size_t got, std::size_t want) {
    if (got != want)
      throw CaseError(std::string("particles.") + name, std::to_string(got), std::to_string(want),
                      std::string("initial particle array '") + name + "' has " + std::to_string(got) +
                          " entries, expected " + std::to_string(want));
  };
  need("position", init.position.size(), 3 * n);
  need("velocity", init.velocity.size(), 3 * n);
  need("mass", init.mass.size(), n);
  need("density", init.density.size(), n);
  need("id", init.id.size(), n);
  need("kind", init.kind.size(), n);
  if (!init.normal.empty() || !init.depth.empty()) {
    need("normal", init.normal.size(), 3 * n);
    need("depth", init.depth.size(), n);
  }
  if (!init.s_sf.empty()) need("s_sf", init.s_sf.size(), n);
  const auto& d = s_.domain();
  auto bad = [&](const char* field, std::size_t i, double v, const char* allowed) {
    std::ostringstream o;
    o.precision(17);
    o << "initial particle " << i << " (id " << init.id[i] << "): " << field << " = " << v << " (allowed: " << allowed
      << ")";
    throw CaseError(std::string("particles.") + field, std::to_string(v), allowed, o.str());
  };
  std::unordered_set<std::uint64_t> ids;
  ids.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (init.kind[i] > 1) bad("kind", i, init.kind[i], "0 (fluid) or 1 (wall)");
    if (!ids.insert(init.id[i]).second) bad("id", i, static_cast<double>(init.id[i]), "unique ids");
    if (!(std::isfinite(init.mass[i]) && init.mass[i] > 0)) bad("mass", i, init.mass[i], "finite, > 0");
    if (!(std::isfinite(init.density[i]) && init.density[i] > 0)) bad("density", i, init.density[i], "finite, > 0");
    if (!init.normal.empty()) {
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(init.normal[3 * i + a])) bad("normal", i, init.normal[3 * i + a], "finite");
      if (!(std::isfinite(init.depth[i]) && init.depth[i] >= 0)) bad("depth", i, init.depth[i], "finite, >= 0");
    }
    if (!init.s_sf.empty() && !(std::isfinite(init.s_sf[i]) && init.s_sf[i] >= 0))
      bad("s_sf", i, init.s_sf[i], "finite, >= 0 N");
    for (int a = 0; a < 3; ++a) {
      const double x = init.position[3 * i + a];
      if (!std::isfinite(x)) bad("position", i, x, "finite");
      if (!std::isfinite(init.velocity[3 * i + a])) bad("velocity", i, init.velocity[3 * i + a], "finite");
      // A checkpoint may hold a particle right on an upper mirror plane (2 U - x rounds to U).
      const bool on_upper_plane = restart && d.symmetry_upper[a] && x == d.upper[a];
      if (x < d.lower[a] || (x >= d.upper[a] && !on_upper_plane)) {
        std::ostringstream o;
        o << "inside the domain [" << d.lower[a] << ", " << d.upper[a] << ") on axis " << a;
        bad("position", i, x, o.str().c_str());
      }
      // A particle on a mirror plane coincides with its own image: its mass would count twice.
      // Only at a fresh start: during a run nothing keeps fluid off a plane (a particle and its
      // image repel in proportion to their distance), so a checkpoint may hold one close to it.
      const double off_plane = 1e-2 * s_.physics().dx;
      if (!restart && ((d.symmetry_lower[a] && x - d.lower[a] < off_plane) ||
                       (d.symmetry_upper[a] && d.upper[a] - x < off_plane))) {
        std::ostringstream o;
        o << "at least 0.01 dx from the mirror plane on axis " << a
          << " (domain.symmetry_lower/upper): a particle on the plane coincides with its own image; put the lattice "
             "half a spacing off the plane";
        bad("position", i, x, o.str().c_str());
      }
    }
  }
}

void Engine::check_initial_wall_overlap() {
  // Fluid on the interstitial sites of a wall lattice passes the spacing check (0.87 dx from its
  // nearest wall particles) but sits inside the wall: refuse it by its solid fraction instead.
  std::vector<double> ns, gx, gy, gz;
  sph_.wall_proximity(ns, gx, gy, gz);
  std::unique_ptr<CaseError> error;
  for (std::size_t i = 0; i < ns.size() && !error; ++i) {
    const double phi = ns[i] / s_.lattice_n0;
    if (phi > s_.phi_inside) {
      std::ostringstream o;
      o.precision(9);
      o << "fluid particle id " << s_.fluid.id[i] << " at (" << s_.fluid.x[i] << ", " << s_.fluid.y[i] << ", "
        << s_.fluid.z[i] << ") is inside a wall at t = 0: solid fraction " << phi << " > " << s_.phi_inside
        << " (0.5 dx behind a flat wall surface); particles overlap the wall";
      error = std::make_unique<CaseError>("particles.position", std::to_string(phi),
                                          "solid fraction <= " + std::to_string(s_.phi_inside), o.str());
    }
  }
  guards_.raise_if_any(error.get());
}

void Engine::check_initial_spacing() const {
  // Two particles closer than half a lattice spacing at t = 0 (fluid in a wall, or overlapping
  // blocks) would explode on the first step: refuse the case instead.
  const double limit = 0.5 * s_.physics().dx;
  auto scan = [&](const NeighborList& list, const ParticleStore& b, const char* what) {
    for_each_listed_pair(list, s_.fluid, b, limit,
                         [&](std::size_t i, std::uint32_t j, double, double, double, double r2) {
                           const double r = std::sqrt(r2);
                           std::ostringstream o;
                           o.precision(9);
                           o << "fluid particle id " << s_.fluid.id[i] << " at (" << s_.fluid.x[i] << ", "
                             << s_.fluid.y[i] << ", " << s_.fluid.z[i] << ") is " << r / s_.physics().dx << " dx from "
                             << what << " id " << b.id[j] << " at (" << b.x[j] << ", " << b.y[j] << ", " << b.z[j]
                             << "): particles overlap at t = 0 (allowed: spacing >= 0.5 dx)";
                           throw CaseError("particles.position", std::to_string(r), ">= 0.5 dx", o.str());
                         });
  };
  std::unique_ptr<CaseError> error;
  try {
    scan(lists_.ff, s_.fluid, "fluid particle");
    scan(lists_.fw, s_.active, "wall particle");
  } catch (const CaseError& e) { error = std::make_unique<CaseError>(e); }
  guards_.raise_if_any(error.get());
}

}  // namespace fracsph
