#include "fracsph/parallel/periodic_images.hpp"

#include <cmath>

#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

void build_periodic_ghosts(ParticleStore& s, const DomainParams& domain, double cutoff) {
  s.clear_ghosts();
  const auto len = domain.length();
  std::vector<double>* coord[3] = {&s.x, &s.y, &s.z};
  for (int a = 0; a < 3; ++a) {
    if (!domain.periodic[a]) continue;
    const double lo = domain.lower[a] - cutoff, hi = domain.upper[a] + cutoff;
    const int images = static_cast<int>(std::ceil(cutoff / len[a]));
    const std::size_t n_now = s.size();
    for (std::size_t i = 0; i < n_now; ++i) {
      for (int k = -images; k <= images; ++k) {
        if (k == 0) continue;
        const double shifted = (*coord[a])[i] + k * len[a];
        if (shifted >= lo && shifted < hi) {
          std::array<double, 3> shift{0, 0, 0};
          shift[a] = k * len[a];
          s.add_ghost(static_cast<std::uint32_t>(i), shift);
        }
      }
    }
  }
}

void wrap_periodic(ParticleStore& s, const DomainParams& domain) {
  const auto len = domain.length();
  std::vector<double>* coord[3] = {&s.x, &s.y, &s.z};
  for (int a = 0; a < 3; ++a) {
    if (!domain.periodic[a]) continue;
    auto& c = *coord[a];
    for (std::size_t i = 0; i < s.n_owned(); ++i) {
      if (c[i] < domain.lower[a] || c[i] >= domain.upper[a]) {
        double w = domain.lower[a] + std::fmod(c[i] - domain.lower[a], len[a]);
        if (w < domain.lower[a]) w += len[a];
        if (w >= domain.upper[a]) w -= len[a];
        c[i] = w;
      }
    }
  }
}

}  // namespace fracsph
