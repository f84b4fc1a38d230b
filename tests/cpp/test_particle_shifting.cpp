// Particle shifting (physics/particle_shifting.hpp): the delta+-SPH shift away from crowding,
// along the surface only at a free surface.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <vector>

#include "fracsph/core/engine.hpp"
#include "fracsph/physics/particle_shifting.hpp"
#include "test_support.hpp"

using namespace fracsph;

namespace {

constexpr double kDx = 1e-3, kRho = 1000.0, kH = 2.4 * kDx;

struct Point {
  double x, y, z;
};

// A cube of (2n+1)^3 lattice sites centred on the origin, the top layers above z_top removed.
std::vector<Point> lattice(int n, int z_top) {
  std::vector<Point> p;
  for (int a = -n; a <= n; ++a)
    for (int b = -n; b <= n; ++b)
      for (int c = -n; c <= std::min(n, z_top); ++c) p.push_back({a * kDx, b * kDx, c * kDx});
  return p;
}

// The sums of particle i over every other point within h, by brute force (the engine's driver
// does the same over its lists).
std::array<double, kShiftingSums> sums_of(const std::vector<Point>& p, std::size_t i, double h = kH) {
  const WendlandC2 kernel(h);
  std::vector<double> m(p.size(), kRho * kDx * kDx * kDx), inv_rho(p.size(), 1.0 / kRho);
  const ShiftingSums eval{{kernel, m.data(), inv_rho.data()}, 1.0 / kernel.w(kDx)};
  std::array<double, kShiftingSums> sums{};
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (j == i) continue;
    const double rx = p[i].x - p[j].x, ry = p[i].y - p[j].y, rz = p[i].z - p[j].z;
    const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
    if (r >= h) continue;
    double oi[kShiftingSums], oj[kShiftingSums];
    eval(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j), rx, ry, rz, r, oi, oj);
    for (int c = 0; c < kShiftingSums; ++c) sums[c] += oi[c];
  }
  return sums;
}

ParticleShift shift_of(const std::vector<Point>& p, std::size_t i, double scale, double h = kH) {
  return particle_shift(sums_of(p, i, h).data(), scale, 1.0);
}

std::size_t index_of(const std::vector<Point>& p, double x, double y, double z) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (std::abs(p[i].x - x) < 1e-12 && std::abs(p[i].y - y) < 1e-12 && std::abs(p[i].z - z) < 1e-12) return i;
  FAIL("no such site");
  return 0;
}

}  // namespace

TEST_CASE("particle shifting: none inside a perfect lattice, B = 1 there", "[shifting]") {
  const auto p = lattice(4, 4);
  const ParticleShift s = shift_of(p, index_of(p, 0, 0, 0), kH * kDx);
  CHECK(s.region == ShiftRegion::interior);
  CHECK(s.lambda == Approx(1.0).epsilon(0.1));
  CHECK(std::abs(s.dx) + std::abs(s.dy) + std::abs(s.dz) < 1e-12 * kDx);
}

TEST_CASE("particle shifting moves a crowded particle back towards its site", "[shifting]") {
  auto p = lattice(4, 4);
  const std::size_t i = index_of(p, 0, 0, 0);
  p[i].x += 0.3 * kDx;  // towards its +x neighbour
  p[i].y -= 0.1 * kDx;
  const ParticleShift s = shift_of(p, i, kH * kDx);
  CHECK(s.region == ShiftRegion::interior);
  CHECK(s.dx < 0.0);
  CHECK(s.dy > 0.0);
  CHECK(std::abs(s.dx) > 2.0 * std::abs(s.dy));
  // A pair at 0.4 dx: each is pushed away from the other (the anti-clumping weight grows it).
  auto q = lattice(5, 5);
  const std::size_t a = index_of(q, 0, 0, 0), b = index_of(q, kDx, 0, 0);
  q[a].x += 0.3 * kDx;
  q[b].x -= 0.3 * kDx;
  CHECK(shift_of(q, a, kH * kDx).dx < 0.0);
  CHECK(shift_of(q, b, kH * kDx).dx > 0.0);
  CHECK(shift_of(q, a, kH * kDx).dx == Approx(-shift_of(q, b, kH * kDx).dx).epsilon(1e-9));
}

TEST_CASE("particle shifting at a free surface moves along it only", "[shifting]") {
  auto p = lattice(4, 0);  // the top face at z = 0, empty above
  const std::size_t i = index_of(p, 0, 0, 0);
  p[i].x += 0.2 * kDx;
  const ParticleShift s = shift_of(p, i, kH * kDx);
  CHECK(s.region == ShiftRegion::surface);
  CHECK(s.lambda > kShiftingLambdaIsolated);
  CHECK(s.lambda < kShiftingLambdaInterior);
  CHECK(s.dx < 0.0);                              // back along the surface
  CHECK(std::abs(s.dz) < 0.05 * std::abs(s.dx));  // not out of it (B's normal tilts a little)
  // The layer under a perfect surface: at h = 2.4 dx the interior (its shift ~ 0); at 3.42 dx
  // the surface's deficit reaches it, and the plain shift would push it out of the fluid.
  const auto flat = lattice(5, 0);
  const std::size_t below = index_of(flat, 0, 0, -kDx);
  const ParticleShift under = shift_of(flat, below, kH * kDx);
  CHECK(under.region == ShiftRegion::interior);
  CHECK(std::abs(under.dz) < 0.05 * kDx);  // of the surface layer's ~1.2 (scale / h = kDx)
  const ParticleShift wide = shift_of(flat, below, kH * kDx, 3.42 * kDx);
  CHECK(wide.region == ShiftRegion::surface);
  CHECK(std::abs(wide.dz) < 1e-9 * kDx);
  // A particle alone with two neighbours is left where it is.
  const std::vector<Point> few{{0, 0, 0}, {kDx, 0, 0}, {0, 0.8 * kDx, 0}};
  const ParticleShift lone = shift_of(few, 0, kH * kDx);
  CHECK(lone.region == ShiftRegion::isolated);
  CHECK(lone.dx == 0.0);
}

TEST_CASE("particle shifting is bounded to kMaxShiftOverDx dx per step", "[shifting]") {
  auto p = lattice(3, 3);
  const std::size_t i = index_of(p, 0, 0, 0);
  p[i].x += 0.45 * kDx;
  const ParticleShift s = particle_shift(sums_of(p, i).data(), 1e3 * kH * kDx, kMaxShiftOverDx * kDx);
  CHECK(std::sqrt(s.dx * s.dx + s.dy * s.dy + s.dz * s.dz) == Approx(kMaxShiftOverDx * kDx));
}

TEST_CASE("particle shifting evens out a disordered fluid and leaves its velocities alone", "[shifting]") {
  // A periodic box of jittered fluid (0.2 dx) moving at 5 cm/s: the pressure waves and the flow
  // keep it disordered; with the shift the density field (the kernel sum) becomes smoother.
  const int n = 10;
  auto run = [&](double a, std::vector<double>* velocity) {
    Json j = test::basic_case(kDx, n * kDx, true, 1e-3);
    j["physics"]["h_over_dx"] = 2.4;
    j["physics"]["particle_shifting"] = a;
    InitialParticles p = test::jittered_box(n, kDx, 0.2, 0.0, 7);
    for (std::size_t k = 0; k < p.id.size(); ++k) p.velocity[3 * k] = 0.05;
    Engine e(parse_case(j), p);
    e.run_steps(100);
    const ParticleStore& f = e.fluid();
    double mean = 0.0, var = 0.0;
    for (std::size_t k = 0; k < f.n_owned(); ++k) mean += f.rho[k];
    mean /= f.n_owned();
    for (std::size_t k = 0; k < f.n_owned(); ++k) var += (f.rho[k] - mean) * (f.rho[k] - mean);
    if (velocity)
      for (std::size_t k = 0; k < f.n_owned(); ++k) velocity->push_back(f.vx[k]);
    return std::sqrt(var / f.n_owned()) / mean;
  };
  std::vector<double> vx;
  const double plain = run(0.0, nullptr), shifted = run(2.0, &vx);
  INFO("density std / mean: " << plain << " without, " << shifted << " with the shift");
  CHECK(shifted < 0.5 * plain);
  // Shifting is a move, not a force: the momentum is the flow's (uniform 5 cm/s, conserved by
  // the pair terms to round-off).
  double total = 0.0;
  for (double v : vx) total += v;
  CHECK(total / vx.size() == Approx(0.05).epsilon(1e-9));
}

TEST_CASE("the shift's sums give j the reaction it would sum itself", "[shifting]") {
  // The driver evaluates each pair once and gives out_j to j: it must be what j's own evaluation
  // of the pair (r_ji = -r_ij, its own V) puts into out_i.
  const WendlandC2 kernel(kH);
  const double m[2] = {kRho * kDx * kDx * kDx, 0.7 * kRho * kDx * kDx * kDx},
               inv_rho[2] = {1.0 / kRho, 1.0 / (1.1 * kRho)};
  const ShiftingSums eval{{kernel, m, inv_rho}, 1.0 / kernel.w(kDx)};
  const double rx = 0.6 * kDx, ry = -0.4 * kDx, rz = 0.9 * kDx, r = std::sqrt(rx * rx + ry * ry + rz * rz);
  double oi[kShiftingSums], oj[kShiftingSums], back_i[kShiftingSums], back_j[kShiftingSums];
  eval(0, 1, rx, ry, rz, r, oi, oj);
  eval(1, 0, -rx, -ry, -rz, r, back_i, back_j);
  for (int c = 0; c < kShiftingSums; ++c) {
    CHECK(oj[c] == Approx(back_i[c]).epsilon(1e-14));
    CHECK(oi[c] == Approx(back_j[c]).epsilon(1e-14));
  }
}

TEST_CASE("particle shifting is refused out of its range", "[shifting][case]") {
  Json j = test::basic_case(kDx, 10 * kDx, true);
  j["physics"]["particle_shifting"] = -1.0;
  CHECK_THROWS_AS(parse_case(j), CaseError);
  j["physics"]["particle_shifting"] = 11.0;
  CHECK_THROWS_AS(parse_case(j), CaseError);
}
