#include <catch2/catch.hpp>

#include <cmath>

#include "fracsph/core/engine.hpp"
#include "fracsph/physics/bounce_back_holmes.hpp"
#include "test_support.hpp"

using namespace fracsph;

namespace {

// A periodic (x, y) slab: 3 wall layers below z = 0, fluid lattice above, plus optional probes.
InitialParticles slab(int n, int layers, double dx, const std::vector<std::array<double, 3>>& probes) {
  InitialParticles p;
  std::uint64_t id = 0;
  auto put = [&](double x, double y, double z, std::uint8_t kind) {
    p.position.insert(p.position.end(), {x, y, z});
    p.velocity.insert(p.velocity.end(), {0.0, 0.0, 0.0});
    p.mass.push_back(1000.0 * dx * dx * dx);
    p.density.push_back(1000.0);
    p.id.push_back(id++);
    p.kind.push_back(kind);
    p.normal.insert(p.normal.end(), {0.0, 0.0, kind ? 1.0 : 0.0});
    p.depth.push_back(kind ? -z : 0.0);
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < layers; ++k) put((i + 0.5) * dx, (j + 0.5) * dx, -(k + 0.5) * dx, 1);
      for (int k = 0; k < 8; ++k) put((i + 0.5) * dx, (j + 0.5) * dx, (k + 0.5) * dx, 0);
    }
  for (const auto& q : probes) put(q[0], q[1], q[2], 0);
  return p;
}

Json slab_case(double dx, int n) {
  Json j;
  j["physics"] = {{"dx", dx}, {"rho0", 1000.0}, {"c0", 1.0}, {"mu", 1e-3}};
  j["domain"] = {
      {"lower", {0.0, 0.0, -4 * dx}}, {"upper", {n * dx, n * dx, 20 * dx}}, {"periodic", {true, true, false}}};
  j["output"] = {{"quiet", true}};
  return j;
}

}  // namespace

TEST_CASE("solid fraction against distance to a flat wall (physics.md section 4)", "[walls]") {
  const double dx = 1e-3;
  const int n = 10;
  // Probes in a column away from the lattice columns (a hollow), well apart from each other.
  Engine e(parse_case(slab_case(dx, n)), slab(n, 3, dx, {}));
  auto phi = e.solid_fraction();
  const auto& f = e.fluid();
  double layer0 = 0, layer1 = 0;
  int c0 = 0, c1 = 0;
  for (std::size_t i = 0; i < f.n_owned(); ++i) {
    if (std::abs(f.z[i] - 0.5 * dx) < 1e-9) {
      layer0 += phi[i];
      ++c0;
    }
    if (std::abs(f.z[i] - 1.5 * dx) < 1e-9) {
      layer1 += phi[i];
      ++c1;
    }
  }
  layer0 /= c0;
  layer1 /= c1;
  // The first fluid layer (dx/2 in front of the surface) is mostly fluid; deeper layers more so.
  REQUIRE(layer0 < 0.5);
  REQUIRE(layer0 > 0.2);
  REQUIRE(layer1 < layer0);
  // phi_s of a point: the lattice sum by hand at the nominal surface over the hollow is about 1/2.
  WendlandC2 k(3.42 * dx);
  const double n0 = lattice_number_density(k, dx);
  auto phi_at = [&](double z) {
    double s = 0;
    for (int i = -5; i <= 5; ++i)
      for (int j = -5; j <= 5; ++j)
        for (int l = 0; l < 3; ++l) {
          const double rx = i * dx, ry = j * dx, rz = z + (l + 0.5) * dx;
          s += k.w(std::sqrt(rx * rx + ry * ry + rz * rz));
        }
    return s / n0;
  };
  REQUIRE(phi_at(0.0) == Approx(0.5).margin(0.03));
  REQUIRE(phi_at(-0.5 * dx) == Approx(0.709).margin(0.03));
  REQUIRE(phi_at(0.5 * dx) < 0.35);
  // The guard's "inside" threshold: the laterally averaged half-space lattice agrees with the
  // 3-layer sum at 0.5 dx inside (the 4th layer is 3 dx away), and is 1/2 at the surface.
  REQUIRE(half_space_number_density(k, dx, 0.0) / n0 == Approx(0.5).margin(0.03));
  REQUIRE(half_space_number_density(k, dx, -0.5 * dx) / n0 == Approx(phi_at(-0.5 * dx)).margin(0.02));
  REQUIRE(half_space_number_density(k, dx, -1.5 * dx) / n0 > half_space_number_density(k, dx, -0.5 * dx) / n0);
}

TEST_CASE("bounce-back moves a penetrated particle out and never moves a bulk particle", "[walls]") {
  const double dx = 1e-3;
  const int n = 8;
  // One fluid particle sunk into a hollow of the first wall layer (z = -0.5 dx).
  auto init = slab(n, 3, dx, {{4.0 * dx, 4.0 * dx, -0.5 * dx}});
  // The probe is 0.707 dx from 4 wall particles and about 1.1 dx from the fluid above it.
  Engine e(parse_case(slab_case(dx, n)), init);
  e.step();
  REQUIRE(e.bounce_backs() == 1);
  const auto& f = e.fluid();
  std::size_t probe = 0;
  for (std::size_t i = 0; i < f.n_owned(); ++i)
    if (f.id[i] == init.id.back()) probe = i;
  REQUIRE(f.z[probe] > 0.0);  // moved out by about 0.84 dx (phi_s = 0.709 at -0.5 dx)
  auto phi = e.solid_fraction();
  REQUIRE(phi[probe] <= 0.5 + 1e-9);

  Json off = slab_case(dx, n);
  off["physics"]["bounce_back"] = false;
  Engine e2(parse_case(off), init);
  e2.step();
  REQUIRE(e2.bounce_backs() == 0);
  // Without the probe the same slab is never touched by the bounce-back.
  Engine e3(parse_case(slab_case(dx, n)), slab(n, 3, dx, {}));
  e3.run_steps(50);
  REQUIRE(e3.bounce_backs() == 0);
}
