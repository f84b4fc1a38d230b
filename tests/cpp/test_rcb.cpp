#include <catch2/catch.hpp>

#include <random>

#include "fracsph/parallel/rcb.hpp"

using namespace fracsph;

namespace {

struct Cloud {
  std::vector<double> xyz, w;
};

// A tank-like cloud: a dense fluid block in one corner of a large box, plus walls far away with
// no work (weight 0), the shape of the paper's scenes.
Cloud tank_cloud(std::size_t n_fluid, std::size_t n_idle, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud c;
  for (std::size_t i = 0; i < n_fluid; ++i) {
    c.xyz.insert(c.xyz.end(), {0.3 * u(rng), 0.2 * u(rng), 0.5 * u(rng)});
    c.w.push_back(1.0);
  }
  for (std::size_t i = 0; i < n_idle; ++i) {
    c.xyz.insert(c.xyz.end(), {u(rng), u(rng), 0.0});
    c.w.push_back(0.0);
  }
  return c;
}

}  // namespace

TEST_CASE("recursive coordinate bisection balances work to 5 % and tiles the domain", "[rcb][parallel]") {
  const RcbBox domain{{0, 0, 0}, {1, 1, 1}};
  const Cloud c = tank_cloud(20000, 20000, 3);
  for (int parts = 1; parts <= 7; ++parts) {
    RcbPartition p(c.xyz, c.w, parts, domain);
    INFO("parts = " << parts);
    REQUIRE(p.parts() == parts);
    REQUIRE(p.imbalance() <= 1.05);
    double volume = 0.0;
    for (const auto& b : p.boxes())
      volume += (b.upper[0] - b.lower[0]) * (b.upper[1] - b.lower[1]) * (b.upper[2] - b.lower[2]);
    REQUIRE(volume == Approx(1.0).epsilon(1e-12));  // the boxes tile the domain
    std::size_t wrong = 0;
    for (std::size_t i = 0; i < c.w.size(); ++i) {
      const std::array<double, 3> x{c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]};
      const int o = p.owner()[i];
      wrong += !p.boxes()[static_cast<std::size_t>(o)].contains(x);
      for (int q = 0; q < parts; ++q) wrong += q != o && p.boxes()[static_cast<std::size_t>(q)].contains(x);
    }
    REQUIRE(wrong == 0);  // each point lies in its owner's box and in no other
  }
}

TEST_CASE("rcb with no work at all, or one point, still gives every part a box", "[rcb][parallel]") {
  const RcbBox domain{{-1, -1, -1}, {1, 1, 1}};
  RcbPartition none({}, {}, 4, domain);
  REQUIRE(none.boxes().size() == 4);
  REQUIRE(none.imbalance() == 1.0);
  REQUIRE(none.locate({0.5, 0.5, 0.5}) >= 0);
  RcbPartition one({0.1, 0.2, 0.3}, {1.0}, 3, domain);
  REQUIRE(one.part_weight()[static_cast<std::size_t>(one.owner()[0])] == 1.0);
  REQUIRE_THROWS_AS(RcbPartition({0.0, 0.0}, {1.0}, 2, domain), std::invalid_argument);
}
